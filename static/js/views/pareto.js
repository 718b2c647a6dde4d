// The Pareto tab: the settings of a multi-objective (NSGA-II) run, its
// front growing live with the reference designs on the same axes, the
// hypervolume per generation, and the design picked from the front.

import { plotFront, plotHypervolume } from "../plots.js";
import { fmt, metricLabel } from "../util.js";
import { byId } from "./dom.js";
import { NumberForm } from "./form.js";

/** The run settings this tab edits with a number form, with their labels. */
const LABELS = { population: "Population", generations: "Generations", seed: "Seed" };

/** The objectives picked by default: x, y, z ("" for none). */
const DEFAULT_AXES = ["comfort", "travel", ""];

/**
 * @typedef {object} FrontPicture what the front plot shows
 * @property {string[]} keys the objectives' metric keys (2 or 3)
 * @property {Array<{index: number, objectives: number[], feasibility: {ok: boolean, issues: Array<{code: string, message: string}>}}>} front
 * @property {Array<{objectives: number[]|null, violated: string[]}>} infeasible
 * @property {Array<{label: string, kind: string, objectives: Array<number|null>, feasible: boolean}>} references
 * @property {number|null} picked the picked front point's index
 */

/** The Pareto tab. */
export class ParetoView {
  constructor() {
    this.axes = [0, 1, 2].map((i) => byId(`pareto-obj-${i}`));
    this.scenario = byId("pareto-scenario");
    this.stepSpecs = byId("pareto-step-specs");
    this.formRoot = byId("pareto-form");
    this.form = null;
    this.start = byId("pareto-start");
    this.cancel = byId("pareto-cancel");
    this.progress = byId("pareto-progress");
    this.status = byId("pareto-status");
    this.error = byId("pareto-error");
    this.plot = byId("plot-pareto");
    this.refs = byId("pareto-refs");
    this.hv = byId("plot-hv");
    this.pickedBox = byId("pareto-picked");
    this.pickedInfo = byId("pareto-picked-info");
    this.name = byId("pareto-design-name");
    this.save = byId("pareto-save");
    this.saveError = byId("pareto-save-error");
    this.onPick = () => {};
    this.clickBound = false;
  }

  /**
   * Fill the selects and the form from GET /api/pareto/options.
   * @param {{objectives: Array<{name: string, key: string, what: string}>, scenarios: Record<string, {label: string}>, fields: Record<string, object>}} options
   */
  setOptions(options) {
    this.axes.forEach((sel, i) => {
      const items = options.objectives.map((o) => {
        const opt = document.createElement("option");
        opt.value = o.name;
        opt.textContent = metricLabel(o.key);
        opt.title = o.what;
        return opt;
      });
      if (i === 2) {
        const none = document.createElement("option");
        none.value = "";
        none.textContent = "(none: 2 objectives)";
        items.unshift(none);
      }
      sel.replaceChildren(...items);
      sel.value = DEFAULT_AXES[i];
    });
    this.scenario.replaceChildren(
      ...Object.entries(options.scenarios).map(([name, s]) => {
        const opt = document.createElement("option");
        opt.value = name;
        opt.textContent = s.label;
        return opt;
      }),
    );
    this.form = new NumberForm(this.formRoot, options.fields, { only: Object.keys(LABELS), labels: LABELS });
  }

  /** @param {() => void} handler called by "Start NSGA-II" */
  bindStart(handler) {
    this.start.addEventListener("click", handler);
  }

  /** @param {() => void} handler called by "Cancel" */
  bindCancel(handler) {
    this.cancel.addEventListener("click", handler);
  }

  /** @param {(index: number) => void} handler called with the index of the front point clicked */
  bindPick(handler) {
    this.onPick = handler;
  }

  /** @param {(name: string) => void} handler called by "Save design" with the trimmed name */
  bindSave(handler) {
    this.save.addEventListener("click", () => handler(this.name.value.trim()));
  }

  /** @param {() => void} handler called when the objectives or the road change */
  bindProblem(handler) {
    for (const el of [...this.axes, this.scenario, this.stepSpecs]) el.addEventListener("change", handler);
  }

  /**
   * The settings, checked (errors shown inline).
   * @returns {{values: Record<string, number>, objectives: string[], scenario: string, stepSpecs: boolean, ok: boolean}}
   */
  read() {
    this.showError(null);
    const { values, ok } = this.form ? this.form.read() : { values: {}, ok: false };
    const objectives = this.axes.map((s) => s.value).filter(Boolean);
    let good = ok;
    if (new Set(objectives).size !== objectives.length) {
      this.showError("pick different objectives for the axes");
      good = false;
    }
    return { values, objectives, scenario: this.scenario.value, stepSpecs: this.stepSpecs.checked, ok: good };
  }

  /**
   * @param {string} field
   * @param {string} message
   * @returns {boolean} whether the tab has that field
   */
  showFieldError(field, message) {
    return this.form ? this.form.showError(field, message) : false;
  }

  /** @param {string|null} msg a problem of the run's settings, or null */
  showError(msg) {
    this.error.textContent = msg || "";
    this.error.hidden = !msg;
  }

  /**
   * @param {boolean} running
   * @param {number} [generations] planned generations (when starting)
   */
  setRunning(running, generations) {
    if (running) {
      this.progress.max = Math.max(1, generations);
      this.progress.value = 0;
    }
    this.cancel.disabled = !running;
    this.start.disabled = running;
  }

  /** @param {number} generation the last generation done */
  setProgress(generation) {
    this.progress.value = generation;
  }

  /** @param {string} text */
  setStatus(text) {
    this.status.textContent = text;
  }

  /** @param {FrontPicture} picture */
  showFront(picture) {
    const done = plotFront(this.plot, {
      axes: picture.keys.map(metricLabel),
      front: picture.front,
      infeasible: picture.infeasible,
      references: picture.references.filter((r) => r.feasible && r.objectives.every((v) => v !== null)),
      picked: picture.picked,
    });
    const off = picture.references.filter((r) => !r.feasible || r.objectives.some((v) => v === null));
    this.refs.textContent = off.length
      ? `Not drawn (they break a constraint of the run): ${off.map((r) => r.label).join(", ")}`
      : "";
    if (!this.clickBound) {
      this.clickBound = true;
      Promise.resolve(done).then(() => {
        this.plot.on("plotly_click", (ev) => {
          const idx = ev.points?.[0]?.customdata;
          if (typeof idx === "number") this.onPick(idx);
        });
      });
    }
  }

  /**
   * @param {number[]} gens
   * @param {number[]} archive the archive's hypervolume per generation
   * @param {number[]} front the front's hypervolume per generation
   */
  showHypervolume(gens, archive, front) {
    plotHypervolume(this.hv, gens, archive, front);
  }

  /**
   * The picked design: objectives, gain, feasibility; the save row.
   * @param {{index: number, eval_id: number, objectives: number[], gain: number[], genes: number[], feasibility: {ok: boolean, issues: Array<{message: string}>}}} point
   * @param {{keys: string[], generation: number, jobId: string}} where
   */
  showPicked(point, where) {
    this.pickedBox.hidden = false;
    this.showSaveError(null);
    const lines = [
      `job ${where.jobId.slice(0, 8)}, generation ${where.generation}, front point #${point.index} (evaluation ${point.eval_id})`,
      ...where.keys.map((k, i) => `${metricLabel(k)}: ${fmt(point.objectives[i])}`),
      `genes [q1 q2 q3 q4 r1] = [${point.genes.map((g) => fmt(g)).join(", ")}]`,
      `K = [${point.gain.map((k) => fmt(k, 5)).join(", ")}]`,
      point.feasibility.ok
        ? "feasibility: ok"
        : `feasibility: ${point.feasibility.issues.map((i) => i.message).join("; ")}`,
    ];
    this.pickedInfo.replaceChildren(
      ...lines.map((t) => {
        const div = document.createElement("div");
        div.textContent = t;
        return div;
      }),
    );
    if (!this.name.value) this.name.value = `NSGA-II #${point.index} gen ${where.generation}`;
  }

  /** @param {string|null} msg the save's problem, or null */
  showSaveError(msg) {
    this.saveError.textContent = msg || "";
    this.saveError.hidden = !msg;
  }
}
