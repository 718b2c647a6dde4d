// The pole-zero tab: the poles of the open loop and of each controller, the
// zeros of the chosen output (road under the front axle -> output), the
// specs' region, and a view control that says how many points lie outside.

import { plotPoles } from "../plots.js";
import { isOutputFeedback } from "../util.js";
import { byId, markStale } from "./dom.js";

/** The views of the map: a zoom on the dominant poles, every point linear, every point log-polar. */
const MODES = {
  dominant: "zoom on the dominant poles",
  all: "every pole and zero",
  logpolar: "log-polar (every point; angles, hence damping, exact)",
};

/** The most loops one pole-zero request carries (the API's limit). */
const MAX_LOOPS = 8;

/**
 * A label the API accepts (1-40 characters), unique among `taken`.
 * @param {string} label
 * @param {Set<string>} taken
 */
function apiLabel(label, taken) {
  let out = label.slice(0, 40);
  for (let i = 2; taken.has(out); i += 1) out = `${label.slice(0, 36)} ${i}`;
  taken.add(out);
  return out;
}

/** Open- and closed-loop poles, zeros of the chosen output, with the spec region. */
export class PolesView {
  constructor() {
    this.plot = byId("plot-poles");
    this.last = null;
    // the controls, built here (above the plot): output, view, what lies outside
    const bar = document.createElement("div");
    bar.className = "row";
    bar.id = "poles-controls";
    const outLabel = document.createElement("label");
    outLabel.textContent = "zeros of ";
    this.output = document.createElement("select");
    this.output.id = "poles-output";
    this.output.setAttribute("aria-label", "output whose zeros are drawn");
    outLabel.append(this.output);
    const modeLabel = document.createElement("label");
    modeLabel.textContent = "view ";
    this.mode = document.createElement("select");
    this.mode.id = "poles-view";
    this.mode.setAttribute("aria-label", "pole-zero view");
    for (const [value, text] of Object.entries(MODES)) this.mode.add(new Option(text, value));
    modeLabel.append(this.mode);
    this.outside = document.createElement("span");
    this.outside.id = "poles-outside";
    this.outside.className = "muted";
    this.showAll = document.createElement("button");
    this.showAll.type = "button";
    this.showAll.id = "poles-show-all";
    this.showAll.textContent = "show all";
    this.showAll.hidden = true;
    bar.append(outLabel, modeLabel, this.outside, this.showAll);
    this.plot.before(bar);
    this.output.addEventListener("change", () => this.#draw());
    this.mode.addEventListener("change", () => this.#draw());
    this.showAll.addEventListener("click", () => {
      this.mode.value = "all";
      this.#draw();
    });
    this.plot.addEventListener("plotly_relayout", () => this.#count());
  }

  /**
   * The body of POST /api/design/pole-zero for these simulations, and the loops to draw.
   * @param {{vehicle: string, params: object}} base
   * @param {object} specs the specs panel's values
   * @param {Array<{kind: string, label: string, controller: object, saved?: boolean, sim: object}>} results
   * @param {number} nStates the vehicle's state count (a state-feedback gain has one entry per state)
   * @returns {{body: object, loops: Array<object>}}
   */
  request(base, specs, results, nStates) {
    const controllers = {};
    const taken = new Set();
    const loops = [];
    for (const r of results) {
      if (r.kind === "passive") continue;
      const K = r.sim.controller?.K;
      const stateFeedback = !isOutputFeedback(r.controller?.kind) && Array.isArray(K) && K.length === nStates;
      const loop = {
        kind: r.kind,
        label: r.label,
        saved: Boolean(r.saved) || r.label.startsWith("saved: "),
        poles: r.sim.controller.closed_loop_poles,
        key: null,
      };
      if (stateFeedback && Object.keys(controllers).length < MAX_LOOPS) {
        loop.key = apiLabel(r.label, taken);
        controllers[loop.key] = { kind: "gain", K };
      }
      loops.push(loop);
    }
    return { body: { ...base, specs, controllers }, loops };
  }

  /**
   * @param {object} pz the answer of POST /api/design/pole-zero
   * @param {Array<{kind: string, label: string, saved: boolean, poles: Array<[number, number]>, key: string|null}>} loops
   */
  show(pz, loops) {
    markStale([this.plot], false);
    const keep = this.output.value;
    const names = pz.outputs.map((o, i) => [o, `${o.replaceAll("_", " ")} [${pz.output_units[i]}]`]);
    if (
      this.output.options.length !== names.length ||
      [...this.output.options].some((o, i) => o.value !== names[i][0])
    ) {
      this.output.replaceChildren(...names.map(([v, t]) => new Option(t, v)));
      this.output.value = names.some(([v]) => v === keep) ? keep : "body_position";
    }
    this.last = { pz, loops };
    this.#draw();
  }

  /** Another vehicle is shown: its poles are dimmed until the new answer. */
  clear() {
    markStale([this.plot], true);
  }

  async #draw() {
    if (!this.last) return;
    const { pz, loops } = this.last;
    const output = this.output.value || pz.outputs[0];
    const drawn = loops.map((l) => ({ ...l, zeros: l.key ? pz.loops[l.key]?.zeros[output] || [] : [] }));
    const label = this.output.selectedOptions[0]?.textContent || output;
    this.points = await plotPoles(this.plot, {
      openLoop: { poles: pz.open_loop.poles, zeros: pz.open_loop.zeros[output] || [] },
      loops: drawn,
      region: pz.spec_region,
      mode: this.mode.value,
      zerosOf: `${label}, road under the front axle`,
    });
    this.#count();
  }

  /** Say how many poles and zeros lie outside the axes shown (after a zoom too). */
  #count() {
    const fl = this.plot._fullLayout;
    if (!fl || !this.points) return;
    const [x0, x1] = fl.xaxis.range;
    const [y0, y1] = fl.yaxis.range;
    const out = (pts) => pts.filter(([x, y]) => x < x0 || x > x1 || y < y0 || y > y1).length;
    const poles = out(this.points.poles);
    const zeros = out(this.points.zeros);
    const nP = this.points.poles.length;
    const nZ = this.points.zeros.length;
    if (poles + zeros === 0) {
      this.outside.textContent = `all ${nP} poles and ${nZ} zeros in view`;
      this.showAll.hidden = true;
    } else {
      this.outside.textContent = `${poles} of ${nP} poles and ${zeros} of ${nZ} zeros outside this view`;
      this.showAll.hidden = false;
    }
    this.plot.dataset.outside = String(poles + zeros);
  }
}
