// Multi-objective (NSGA-II) runs of the Pareto tab: start a job, follow its
// stream generation by generation into the front and hypervolume plots, put
// the reference designs on the same axes, pick a front point as a design and
// save it with its provenance (job, generation, index).

import { ApiError } from "./api.js";
import { GAStream } from "./stream.js";
import { isOutputFeedback, labelOf } from "./util.js";

/** Saved designs drawn as references at most (the evaluate route takes 32 designs). */
const MAX_SAVED = 28;

/** Generations arriving faster than this are drawn together (the latest front, once). */
const DRAW_EVERY_MS = 100;

/**
 * @typedef {object} ParetoRun one NSGA-II job as the tab follows it
 * @property {string} id job id
 * @property {string} vehicle
 * @property {object} cfg the configuration it was started with
 * @property {number} total planned generations
 * @property {number[]} gens
 * @property {number[]} hv the archive's hypervolume per generation
 * @property {number[]} fhv the front's hypervolume per generation
 * @property {object|null} last the summary of the last generation drawn (a pick refers to it)
 * @property {object|null} latest the summary of the last generation delivered
 * @property {string} status
 */

/**
 * @typedef {object} Context what the run needs from the rest of the page
 * @property {string} vehicle
 * @property {string} presetKey the vehicle's key in a run's configuration
 * @property {Record<string, number>|null} params the parameter values (null when one is bad)
 * @property {Record<string, number>|null} specs the specs (null when one is bad)
 * @property {Record<string, object>} controllers the design panel's controller specs by kind
 * @property {Array<{id: string, name: string, vehicle: string, controller: {kind: string}}>} designs saved designs
 */

/** The Pareto tab's runs. */
export class ParetoRuns {
  /**
   * @param {{api: import("./api.js").ApiClient, view: import("./views/pareto.js").ParetoView}} parts
   * @param {{context: () => Context, onPick: (entry: {kind: string, label: string, controller: object, vehicle: string}) => void,
   *   onSaved: (design: object) => void, onError: (err: Error) => void}} hooks
   *   `onPick` gets the picked point as a comparison entry, `onSaved` the saved design
   */
  constructor({ api, view }, hooks) {
    this.api = api;
    this.view = view;
    this.hooks = hooks;
    this.options = null;
    /** @type {ParetoRun|null} */
    this.run = null;
    this.stream = null;
    this.references = [];
    this.picked = null; // {point, generation, jobId}
    this.seen = []; // the generations delivered, in order (the browser tests read it)
    this.refSeq = 0;
    this.drawTimer = null;
    view.bindStart(() => this.start());
    view.bindCancel(() => this.cancel());
    view.bindPick((index) => this.pick(index));
    view.bindSave((name) => this.save(name));
    view.bindProblem(() => {
      if (!this.run) this.refreshReferences();
    });
  }

  /** Load what a run can be asked for and show the empty tab. */
  async init() {
    try {
      this.options = await this.api.paretoOptions();
    } catch (err) {
      this.hooks.onError(err);
      return;
    }
    this.view.setOptions(this.options);
    this.view.showHypervolume([], [], []);
  }

  /** @returns {boolean} whether a run is computing */
  get running() {
    return Boolean(this.run && (this.run.status === "queued" || this.run.status === "running"));
  }

  /**
   * The run's configuration from the tab and the page (null when an input is bad).
   * @returns {object|null}
   */
  config() {
    if (!this.options) return null;
    const ctx = this.hooks.context();
    const form = this.view.read();
    if (!form.ok || !ctx.params || !ctx.specs) return null;
    const cfg = {
      vehicle: ctx.vehicle,
      objectives: form.objectives,
      population: Math.round(form.values.population),
      generations: Math.round(form.values.generations),
      seed: Math.round(form.values.seed),
      constraints: {
        specs: ctx.specs,
        step_specs: form.stepSpecs ? Object.keys(this.options.step_specs) : [],
      },
      scenario: this.options.scenarios[form.scenario].scenario,
    };
    cfg[ctx.presetKey] = ctx.params;
    return cfg;
  }

  /** Start a run from the tab's settings and follow it. */
  async start() {
    const cfg = this.config();
    if (!cfg) return;
    this.stream?.close();
    let answer;
    try {
      answer = await this.api.startPareto(cfg);
    } catch (err) {
      const onField = (d) => this.view.showFieldError(String(d.loc[d.loc.length - 1]), d.msg);
      const placed = err instanceof ApiError && err.details.some(onField);
      if (!placed) this.view.showError(err.message);
      return;
    }
    this.run = {
      id: answer.id,
      vehicle: cfg.vehicle,
      cfg,
      total: cfg.generations,
      gens: [],
      hv: [],
      fhv: [],
      last: null,
      latest: null,
      status: answer.status,
    };
    this.picked = null;
    this.seen = [];
    this.view.setRunning(true, cfg.generations);
    this.view.setStatus(`Pareto front: job ${answer.id.slice(0, 8)} ${answer.status}`);
    this.view.showHypervolume([], [], []);
    this.refreshReferences();
    this.#watch(this.run);
  }

  /** Follow a run's stream into the plots. */
  #watch(run) {
    this.stream = new GAStream(run.id, {
      onGeneration: (s) => {
        if (this.run !== run) return;
        this.seen.push(s.generation);
        run.gens.push(s.generation);
        run.hv.push(s.hypervolume);
        run.fhv.push(s.front_hypervolume);
        run.latest = s;
        run.status = "running";
        this.drawTimer ??= setTimeout(() => this.#drawLatest(), DRAW_EVERY_MS);
      },
      onStatus: (msg) => this.view.setStatus(msg),
      onTerminal: (t) => {
        if (this.run !== run) return;
        if (this.drawTimer !== null) {
          clearTimeout(this.drawTimer);
          this.#drawLatest(); // the generations still waiting, before the final word
        }
        run.status = t.status;
        if (t.result?.best && t.result.best.generation !== run.last?.generation) {
          run.last = t.result.best; // the final front, if its generation message was missed
          this.draw();
        }
        this.view.setRunning(false);
        const why = `${t.stop_reason ? ` (${t.stop_reason})` : ""}${t.error ? `: ${t.error}` : ""}`;
        this.view.setStatus(`Pareto front: run ${t.status}${why}; click a point of the front to make it a design`);
      },
    });
  }

  /** Draw the current run's latest generation delivered: its front, the hypervolume so far, the progress. */
  #drawLatest() {
    this.drawTimer = null;
    const run = this.run;
    const s = run?.latest;
    if (!run || !s) return;
    run.last = s;
    this.draw();
    this.view.showHypervolume(run.gens, run.hv, run.fhv);
    this.view.setProgress(s.generation);
    this.view.setStatus(
      `Pareto front at generation ${s.generation} / ${run.total}: ${s.front.length} designs, ` +
        `${s.n_feasible} of ${s.population_size} feasible`,
    );
  }

  /** Draw the last front with the references and the picked point. */
  draw() {
    const run = this.run;
    const keys = run?.last ? run.last.objectives.map((o) => o.key) : this.#keys(this.config()?.objectives || []);
    this.view.showFront({
      keys,
      front: run?.last?.front || [],
      infeasible: run?.last?.infeasible || [],
      references: this.references,
      picked: this.picked && this.picked.jobId === run?.id ? this.picked.point.index : null,
    });
  }

  #keys(names) {
    const by = Object.fromEntries((this.options?.objectives || []).map((o) => [o.name, o.key]));
    return names.map((n) => by[n]).filter(Boolean);
  }

  /** Ask the server to stop the run. */
  async cancel() {
    if (!this.run) return;
    try {
      await this.api.cancelJob(this.run.id);
      this.view.setStatus("cancelling…");
    } catch (err) {
      this.hooks.onError(err);
    }
  }

  /**
   * Make a front point of the last generation shown a design of the comparison.
   * @param {number} index the point's index in that front
   */
  pick(index) {
    const run = this.run;
    const point = run?.last?.front.find((p) => p.index === index);
    if (!point) return;
    this.picked = { point, generation: run.last.generation, jobId: run.id, vehicle: run.vehicle };
    this.view.showPicked(point, {
      keys: run.last.objectives.map((o) => o.key),
      generation: run.last.generation,
      jobId: run.id,
    });
    this.draw();
    this.hooks.onPick({
      kind: "nsga2",
      label: `NSGA-II #${index} (gen ${run.last.generation})`,
      controller: { kind: "gain", K: point.gain, origin: "lqr" },
      vehicle: run.vehicle,
    });
  }

  /**
   * Save the picked design with its provenance, on the run's vehicle and parameters.
   * @param {string} name
   */
  async save(name) {
    const view = this.view;
    view.showSaveError(null);
    const p = this.picked;
    if (!p) return view.showSaveError("click a point of the front first");
    if (!name) return view.showSaveError("give the design a name");
    const run = this.run;
    const presetKey = this.hooks.context().presetKey;
    const objectives = Object.fromEntries(run.last.objectives.map((o, i) => [o.name, p.point.objectives[i]]));
    try {
      const d = await this.api.saveDesign({
        name,
        vehicle: p.vehicle,
        params: run.cfg[presetKey],
        controller: { kind: "gain", K: p.point.gain, origin: "lqr" },
        provenance: {
          source: "nsga2",
          job_id: p.jobId,
          generation: p.generation,
          index: p.point.index,
          eval_id: p.point.eval_id,
          seed: run.cfg.seed,
          objectives,
        },
      });
      this.hooks.onSaved(d);
    } catch (err) {
      view.showSaveError(err.message);
    }
  }

  /** Measure the design panel's controllers and the saved designs on the run's (or the tab's) problem. */
  async refreshReferences() {
    const problem = this.run?.cfg || this.config();
    if (!problem) return;
    const seq = ++this.refSeq;
    const ctx = this.hooks.context();
    // the front is of state-feedback gains on the kernel: output-feedback designs (LQG,
    // discrete) are not measured on it (the API refuses them)
    const entries = Object.entries(ctx.controllers)
      .filter(([, controller]) => !isOutputFeedback(controller.kind))
      .map(([kind, controller]) => ({ label: labelOf(kind), kind, controller }));
    const saved = ctx.designs
      .filter((d) => d.vehicle === problem.vehicle && !isOutputFeedback(d.controller_spec?.kind))
      .slice(0, MAX_SAVED);
    for (const d of saved) {
      entries.push({
        label: `saved: ${d.name}`,
        kind: d.controller.kind,
        controller: { kind: "design", design_id: d.id },
      });
    }
    // one request per design: one that cannot be made (bad poles) leaves the others drawn
    const settled = await Promise.allSettled(
      entries.map((e) =>
        this.api.paretoEvaluate({ problem, controllers: { [e.kind]: e.controller } }).then((r) => ({
          ...e,
          ...Object.values(r.designs)[0],
        })),
      ),
    );
    if (seq !== this.refSeq) return;
    this.references = settled.filter((s) => s.status === "fulfilled").map((s) => s.value);
    this.draw();
  }

  /** Drop the stream as a network failure would (the browser tests use it). */
  dropStream() {
    this.stream?.drop();
  }
}
