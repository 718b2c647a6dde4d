// The Analysis tab: frequency response, sensitivity, Monte Carlo, comfort on
// an ISO 8608 road, actuator saturation. The view owns the inputs, the run
// buttons, the error lines, the plots and the tables; the studies
// controller makes the API calls.

import {
  plotBode,
  plotComfort,
  plotFrequency,
  plotMonteCarlo,
  plotNyquist,
  plotSaturation,
  plotTornado,
} from "../plots.js";
import { fmt, labelOf, metricLabel, metricUnit, table } from "../util.js";
import { byId, kindOptions } from "./dom.js";

/** The tornado's bars by default (the largest effects); "show all" draws every parameter. */
const TORNADO_TOP = 15;

/**
 * A change with its sign, e.g. "+21.12" or "−0.2178".
 * @param {number} v
 */
function signed(v) {
  const t = fmt(Math.abs(v));
  return v > 0 ? `+${t}` : v < 0 ? `−${t}` : t;
}

/** The studies, each with its run button and (where it has one) its error line. */
const STUDIES = {
  frequency: { button: "an-freq-run", error: null },
  sensitivity: { button: "an-sens-run", error: "an-sens-error" },
  montecarlo: { button: "an-mc-run", error: "an-mc-error" },
  comfort: { button: "an-comfort-run", error: "an-comfort-error" },
  saturation: { button: "an-sat-run", error: "an-sat-error" },
  loop: { button: "an-loop-run", error: "an-loop-error" },
};

/**
 * @typedef {object} StudyInputs the tab's inputs, as typed
 * @property {string} controller the controller kind to study
 * @property {string} changes sensitivity: the parameter changes [%]
 * @property {string} samples Monte Carlo: number of samples
 * @property {string} mcSeed Monte Carlo: seed
 * @property {string} roadClass ISO 8608 class, "A".."H"
 * @property {string} speed road speed [m/s]
 * @property {string} length road length [m]
 * @property {string} roadSeed road seed
 * @property {string} limit actuator force limit [N]
 */

/** The Analysis tab. */
export class AnalysisView {
  constructor() {
    this.buttons = {};
    this.errors = {};
    for (const [name, s] of Object.entries(STUDIES)) {
      this.buttons[name] = byId(s.button);
      this.errors[name] = s.error ? byId(s.error) : null;
    }
    this.inputs = {
      controller: byId("an-controller"),
      changes: byId("an-sens-changes"),
      metric: byId("an-sens-metric"),
      samples: byId("an-mc-n"),
      mcSeed: byId("an-mc-seed"),
      roadClass: byId("an-road-class"),
      speed: byId("an-road-speed"),
      length: byId("an-road-length"),
      roadSeed: byId("an-road-seed"),
      limit: byId("an-sat-limit"),
    };
    this.plots = {
      frequency: byId("plot-freq"),
      tornado: byId("plot-tornado"),
      montecarlo: byId("plot-mc"),
      comfort: byId("plot-comfort"),
    };
    this.tables = {
      montecarlo: byId("an-mc-table"),
      comfort: byId("an-comfort-table"),
      saturation: byId("an-sat-table"),
    };
    this.summary = byId("an-mc-summary");
    this.plots.bode = byId("plot-bode");
    this.plots.nyquist = byId("plot-nyquist");
    this.tables.loop = byId("an-loop-table");
    this.lastSens = null;
    this.paramLabels = {};
    this.inputs.metric.addEventListener("change", () => this.lastSens && this.#drawTornado());
    // the tornado's own controls: the change shown, and top 15 or all
    const bar = document.createElement("div");
    bar.className = "row";
    const pctLabel = document.createElement("label");
    pctLabel.textContent = "bars at ± ";
    this.sensPct = document.createElement("select");
    this.sensPct.id = "an-sens-pct";
    this.sensPct.setAttribute("aria-label", "parameter change the bars show");
    pctLabel.append(this.sensPct);
    this.sensAll = document.createElement("button");
    this.sensAll.type = "button";
    this.sensAll.id = "an-sens-all";
    this.sensAll.hidden = true;
    this.tornadoAll = false;
    this.sensCount = document.createElement("span");
    this.sensCount.id = "an-sens-count";
    this.sensCount.className = "muted";
    bar.append(pctLabel, this.sensAll, this.sensCount);
    this.plots.tornado.before(bar);
    this.sensPct.addEventListener("change", () => this.#drawTornado());
    this.sensAll.addEventListener("click", () => {
      this.tornadoAll = !this.tornadoAll;
      this.#drawTornado();
    });
    // the saturation study's plot, above its table
    this.plots.saturation = document.createElement("div");
    this.plots.saturation.id = "plot-sat";
    this.plots.saturation.className = "plot";
    this.tables.saturation.before(this.plots.saturation);
    this.satNotes = document.createElement("ul");
    this.satNotes.id = "an-sat-notes";
    this.satNotes.className = "warnings";
    this.tables.saturation.after(this.satNotes);
  }

  /**
   * The display names of the plant parameters (the tornado's rows).
   * @param {Record<string, string>} labels parameter name -> label
   */
  setParamLabels(labels) {
    this.paramLabels = labels || {};
  }

  /**
   * Offer the controllers the studies can analyse, in the API's order (labels and tooltips from it).
   * @param {import("../util.js").ControllerKind[]} kinds
   * @param {string} [selected] the kind chosen at first (default: the first)
   */
  setControllers(kinds, selected) {
    kindOptions(this.inputs.controller, kinds);
    if (selected) this.inputs.controller.value = selected;
  }

  /** @param {(study: string) => void} handler called with the study whose button was pressed */
  bindRun(handler) {
    for (const [name, b] of Object.entries(this.buttons)) b.addEventListener("click", () => handler(name));
  }

  /** @returns {StudyInputs} */
  values() {
    const out = {};
    for (const [k, el] of Object.entries(this.inputs)) out[k] = el.value;
    return out;
  }

  /**
   * Mark a study as running (its button says so and cannot be pressed twice) or done.
   * @param {string} study
   * @param {boolean} running
   */
  setRunning(study, running) {
    const b = this.buttons[study];
    b.disabled = running;
    if (running) {
      b.dataset.label = b.textContent;
      b.textContent = "running…";
    } else {
      b.textContent = b.dataset.label;
    }
  }

  /**
   * Show a study's problem on its error line.
   * @param {string} study
   * @param {string|null} msg
   * @returns {boolean} false when the study has no error line (show it elsewhere)
   */
  showError(study, msg) {
    const el = this.errors[study];
    if (!el) return false;
    el.textContent = msg || "";
    el.hidden = !msg;
    return true;
  }

  /** @param {object} fr the answer of POST /api/analysis/frequency */
  showFrequency(fr) {
    plotFrequency(this.plots.frequency, fr);
  }

  /** @param {object} s the answer of POST /api/analysis/sensitivity (drawn for the chosen metric) */
  showSensitivity(s) {
    this.lastSens = s;
    // the changes run with both signs; the smallest by default (the paper's ±10 %)
    const mags = [...new Set(s.changes_pct.map((c) => Math.abs(c)))].sort((a, b) => a - b);
    const both = mags.filter((m) => s.changes_pct.includes(m) && s.changes_pct.includes(-m));
    const options = both.length ? both : mags;
    const keep = Number(this.sensPct.value);
    this.sensPct.replaceChildren(...options.map((m) => new Option(`${fmt(m)} %`, String(m))));
    this.sensPct.value = String(options.includes(keep) ? keep : options[0]);
    this.#drawTornado();
  }

  #drawTornado() {
    const s = this.lastSens;
    const label = (p) => this.paramLabels[p] || p.replaceAll("_", " ");
    const { shown, total } = plotTornado(this.plots.tornado, s, this.inputs.metric.value, {
      pct: Number(this.sensPct.value),
      limit: this.tornadoAll ? null : TORNADO_TOP,
      label,
    });
    this.sensAll.hidden = total <= TORNADO_TOP;
    this.sensAll.textContent = this.tornadoAll ? `top ${TORNADO_TOP} only` : `show all ${total}`;
    this.sensCount.textContent =
      shown < total
        ? `the ${shown} largest effects of ${total} parameters`
        : `${total} parameters, largest effect first`;
  }

  /**
   * @param {object} m the answer of POST /api/analysis/montecarlo
   * @param {Record<string, {limit: number, label: string}>} [limits] metric key -> the spec on it
   */
  showMonteCarlo(m, limits = {}) {
    this.summary.textContent = `${m.n_stable} of ${m.n_samples} closed loops stable (${fmt(100 * m.fraction_stable)} %)`;
    plotMonteCarlo(this.plots.montecarlo, m, limits);
    const keys = Object.keys(m.stats);
    const rows = keys.map((k) => {
      const st = m.stats[k];
      return [
        metricLabel(k),
        fmt(m.nominal[k]),
        fmt(st.median),
        fmt(st.p05),
        fmt(st.p95),
        fmt(st.min),
        fmt(st.max),
        limits[k] ? fmt(limits[k].limit) : "",
      ];
    });
    table(
      this.tables.montecarlo,
      ["metric", "nominal", "median", "5th pct", "95th pct", "min", "max", "spec limit"],
      rows,
    );
  }

  /** @param {Array<{k: string, r: object}>} res controller kind and the answer of POST /api/analysis/comfort, passive first */
  showComfort(res) {
    plotComfort(this.plots.comfort, res);
    const head = [
      "model",
      "a_w (Wk) [m/s²]",
      "plain RMS [m/s²]",
      "VDV [m/s^1.75]",
      "MTVV [m/s²]",
      "crest factor",
      "ISO 2631 band",
    ];
    const rows = res.map(({ k, r }) => {
      const c = r.comfort;
      const values = [
        c.body_accel_wk_rms_m_s2,
        c.body_accel_rms_m_s2,
        c.body_accel_wk_vdv_m_s1_75,
        c.body_accel_wk_mtvv_m_s2,
        c.body_accel_wk_crest_ratio,
      ];
      return [labelOf(k), ...values.map((v) => fmt(v)), c.band_labels.join(" / ")];
    });
    table(this.tables.comfort, head, rows);
  }

  /**
   * @param {object} s the answer of POST /api/analysis/saturation
   * @param {number} limit the force limit [N]
   * @param {{kind: string, label: string}} [who] the controller studied
   */
  showSaturation(s, limit, who = { kind: "lqr", label: labelOf("lqr") }) {
    if (s.series) plotSaturation(this.plots.saturation, s, who.label, who.kind);
    const keys = Object.keys(s.linear);
    const rows = keys.map((k) => {
      // a percentage metric changes by points (pp); any other by a relative change
      let change = "–";
      if (metricUnit(k) === "%") change = s.change[k] === null ? "–" : `${signed(s.change[k])} pp`;
      else if (s.change_pct[k] !== null) change = `${signed(s.change_pct[k])} %`;
      return [metricLabel(k), fmt(s.linear[k]), fmt(s.limited[k]), change];
    });
    rows.push(["time saturated [% of the horizon]", "0", fmt(100 * s.fraction_saturated), ""]);
    table(this.tables.saturation, ["metric", "unlimited", `limited to ${fmt(limit)} N`, "change"], rows);
    this.satNotes.replaceChildren(
      ...s.notes.map((n) => {
        const li = document.createElement("li");
        li.textContent = `${who.label}: ${n}`;
        return li;
      }),
    );
  }

  /** @param {{loops: Record<string, {kind: string, time: string|null, margins: object|null}>}} ans
   *   the answer of POST /api/design/margins */
  showLoop(ans) {
    plotBode(this.plots.bode, ans.loops);
    plotNyquist(this.plots.nyquist, ans.loops);
    const inf = (v, f = fmt) => (v === null || v === undefined ? "∞" : f(v));
    const rows = Object.entries(ans.loops).map(([label, l]) => {
      const m = l.margins;
      if (!m) return [label, "no loop", "", "", "", ""];
      const delay =
        m.delay_margin_samples !== null
          ? `${m.delay_margin_samples} samples`
          : inf(m.delay_margin_s, (v) => `${fmt(v * 1e3)} ms`);
      return [
        `${label} (${l.time})`,
        inf(m.gain_margin_db, (v) => `${fmt(v, 3)} dB`),
        m.lower_gain_margin ? fmt(m.lower_gain_margin) : "0",
        inf(m.phase_margin_deg),
        delay,
        m.closed_loop_stable ? "yes" : "NO",
      ];
    });
    table(this.tables.loop, ["loop", "GM up", "GM down (factor)", "PM [deg]", "delay margin", "stable"], rows);
  }
}
