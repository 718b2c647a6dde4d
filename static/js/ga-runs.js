// GA-LQR runs: the job the panel's settings ask for, start jobs (several at
// once, within the server's queue limit), follow each stream generation by
// generation, cancel, restore finished runs by job id, and say which run is
// each vehicle's GA-LQR. The panel and the convergence plot show the current
// vehicle's runs only.

import { ApiError } from "./api.js";
import { GAStream } from "./stream.js";
import { labelOf, RUN_COLORS } from "./util.js";

/** Job states of a run still computing. */
const LIVE = new Set(["queued", "running", "cancelling"]);

/**
 * Generations arriving faster than this are drawn together: a fast GA streams hundreds of
 * generations a second, and one redraw each would keep the page from ever settling.
 */
const DRAW_EVERY_MS = 100;

/**
 * @typedef {object} Run one GA job as the dashboard follows it
 * @property {string} id job id
 * @property {string} vehicle
 * @property {number} seed
 * @property {string} label vehicle and seed, e.g. "QC seed 0"
 * @property {string} color
 * @property {number[]} gens
 * @property {number[]} best
 * @property {number[]} mean
 * @property {string} status queued, running, done, cancelled, failed, ...
 * @property {string} note how it ended (stop reason, error), or ""
 * @property {number} total planned generations
 * @property {object|null} last the best candidate of the last generation (or the result's)
 */

/** The GA runs of this page. */
export class GARuns {
  /**
   * @param {{api: import("./api.js").ApiClient, panel: import("./views/ga.js").GAView,
   *   plot: import("./views/convergence.js").ConvergenceView}} parts
   * @param {{vehicle: () => import("./vehicles.js").Vehicle, params: () => {values: Record<string, number>, ok: boolean},
   *   specs: () => Record<string, number>|null, onConfig: () => void, label: (vehicle: string, seed: number) => string,
   *   title: (vehicle: string) => string, onStart: () => void, onFinished: (run: Run) => void,
   *   onError: (err: Error) => void}} hooks
   *   `vehicle`, `params` and `specs` give the page's vehicle and inputs (read when a job is asked for, errors shown
   *   inline), `onConfig` runs before they are read, `label` gives a run's name, `title` a vehicle's name,
   *   `onStart` runs once the job exists, `onFinished` when a run ends done or cancelled, `onError` for problems
   *   no field can show
   */
  constructor({ api, panel, plot }, hooks) {
    this.api = api;
    this.panel = panel;
    this.plot = plot;
    this.hooks = hooks;
    /** @type {Run[]} */
    this.runs = [];
    /** @type {Map<string, GAStream>} */
    this.streams = new Map();
    this.vehicle = null;
    this.colors = 0;
    /** @type {Map<Run, object[]>} the generations recorded but not drawn yet, per run */
    this.pending = new Map();
    this.drawTimer = null;
    panel.bindStart(() => this.start());
    panel.bindCancel(() => this.cancel());
    panel.bindCancelRun((id) => this.cancel(id));
  }

  /** @returns {Run[]} the current vehicle's runs, in start order */
  shown() {
    return this.runs.filter((r) => r.vehicle === this.vehicle);
  }

  /**
   * Show a vehicle's runs (its plot axis, its panel): another vehicle's runs never show.
   * @param {string} vehicle
   */
  setVehicle(vehicle) {
    this.vehicle = vehicle;
    this.#render();
  }

  /**
   * The run that is a vehicle's GA-LQR: its latest finished run, else its latest cancelled run with a result.
   * A cancelled run never replaces a finished one.
   * @param {string} vehicle
   * @returns {Run|null}
   */
  chosen(vehicle) {
    const mine = this.runs.filter((r) => r.vehicle === vehicle).reverse();
    return mine.find((r) => r.status === "done") || mine.find((r) => r.status === "cancelled" && r.gens.length) || null;
  }

  /** @returns {string[]} the ids of the finished (done or cancelled) runs, for the URL */
  finishedIds() {
    return this.runs.filter((r) => r.status === "done" || r.status === "cancelled").map((r) => r.id);
  }

  /**
   * The name of a vehicle's GA-LQR in the comparison: with its vehicle and seed, and "cancelled" when it is.
   * @param {Run} run
   * @returns {string}
   */
  static nameOf(run) {
    return `${labelOf("ga_lqr")} (${run.label}${run.status === "cancelled" ? ", cancelled" : ""})`;
  }

  /**
   * The job the panel's settings ask for on the current vehicle, with its parameters and the Specs panel's
   * constraints (F1-F5).
   * @returns {{cfg: object, label: string}|null} null when an input is bad (shown inline)
   */
  config() {
    this.hooks.onConfig();
    const { values, ok } = this.panel.read();
    if (!ok) return null;
    const { values: params, ok: paramsOk } = this.hooks.params();
    if (!paramsOk) return null;
    const veh = this.hooks.vehicle();
    const cfg = {
      vehicle: veh.name,
      population: Math.round(values.population),
      generations: Math.round(values.generations),
      elite_fraction: values.elite_fraction,
      crossover_fraction: values.crossover_fraction,
      mutation_fraction: values.mutation_fraction,
      seed: Math.round(values.seed),
    };
    const specs = this.hooks.specs();
    if (!specs) return null;
    cfg.specs = specs; // the run's constraints follow the Specs panel (F1-F5)
    cfg[veh.presetKey] = params;
    return { cfg, label: `${veh.short} seed ${cfg.seed}` };
  }

  /** Start a job from the panel's settings and follow it; other runs go on. */
  async start() {
    const job = this.config();
    if (!job) return;
    const { cfg, label } = job;
    let answer;
    try {
      answer = await this.api.startJob(cfg);
    } catch (err) {
      const onField = (d) => {
        const field = String(d.loc[d.loc.length - 1]);
        return this.panel.showError(field, `${this.panel.label(field)}: ${d.msg}`);
      };
      const placed = err instanceof ApiError && err.details.some(onField);
      if (!placed) {
        // e.g. 429: the server's queue limit is reached; the runs already going are not touched
        this.panel.setStatus(err.status === 429 ? `not started: ${err.message}` : `not started`);
        this.hooks.onError(err);
      }
      return;
    }
    const run = this.#add({
      id: answer.id,
      vehicle: cfg.vehicle,
      seed: cfg.seed,
      label,
      status: answer.status,
      total: cfg.generations,
    });
    this.#render();
    this.hooks.onStart();
    this.#watch(run);
  }

  /**
   * Bring back finished runs by job id (from a link); those the server no longer has are reported.
   * @param {string[]} ids
   * @returns {Promise<string[]>} the ids not found
   */
  async restore(ids) {
    const missing = [];
    const jobs = await Promise.all(ids.map((id) => this.api.job(id).catch(() => null)));
    jobs.forEach((j, i) => {
      if (!j || this.runs.some((r) => r.id === j.id)) {
        if (!j) missing.push(ids[i]);
        return;
      }
      const run = this.#add({
        id: j.id,
        vehicle: j.vehicle,
        seed: j.seed,
        label: this.hooks.label(j.vehicle, j.seed),
        status: j.status,
        total: j.generations_total ?? j.config?.generations ?? j.history.length,
      });
      for (const s of j.history) this.#record(run, s);
      run.note = this.#note(j);
      if (j.result?.best) run.last = j.result.best;
      if (LIVE.has(j.status)) this.#watch(run, run.gens.length);
    });
    this.#render();
    return missing;
  }

  /**
   * Ask the server to stop a run: the given one, or the current vehicle's latest live run.
   * @param {string} [id]
   */
  async cancel(id) {
    const run = id
      ? this.runs.find((r) => r.id === id)
      : this.shown()
          .reverse()
          .find((r) => LIVE.has(r.status));
    if (!run) return;
    try {
      await this.api.cancelJob(run.id);
      // the stream's terminal message may have come first: never undo "cancelled"
      if (LIVE.has(run.status)) run.status = "cancelling";
      this.#render();
    } catch (err) {
      this.hooks.onError(err);
    }
  }

  /** Drop the latest run's connection as a network failure would (the browser tests use it). */
  dropStream() {
    const last = this.runs[this.runs.length - 1];
    if (last) this.streams.get(last.id)?.drop();
  }

  #add(fields) {
    const run = {
      gens: [],
      best: [],
      mean: [],
      note: "",
      last: null,
      color: RUN_COLORS[this.colors++ % RUN_COLORS.length],
      ...fields,
    };
    this.runs.push(run);
    return run;
  }

  #record(run, s) {
    run.gens.push(s.generation);
    run.best.push(s.best_fitness);
    run.mean.push(s.mean_fitness);
    run.last = s;
  }

  /** How a job ended, once: the stop reason only when it says more than the status. */
  #note(t) {
    const parts = [];
    if (t.stop_reason && t.stop_reason !== t.status) parts.push(t.stop_reason);
    if (t.error) parts.push(t.error);
    return parts.join(": ");
  }

  /** Follow a run's stream into the panel and the plot. */
  #watch(run, since = 0) {
    const stream = new GAStream(
      run.id,
      {
        onGeneration: (s) => {
          if (run.status === "queued") run.status = "running";
          this.#record(run, s);
          if (run.vehicle !== this.vehicle) return; // another vehicle's run: recorded, not shown
          const waiting = this.pending.get(run);
          if (waiting) waiting.push(s);
          else this.pending.set(run, [s]);
          this.drawTimer ??= setTimeout(() => this.#drawPending(), DRAW_EVERY_MS);
        },
        onStatus: (msg) => {
          if (run.vehicle === this.vehicle && this.#focus() === run) this.panel.setStatus(`${run.label}: ${msg}`);
        },
        onTerminal: (t) => {
          run.status = t.status;
          run.note = this.#note(t);
          if (t.result?.best) run.last = t.result.best;
          this.streams.delete(run.id);
          this.#render();
          if (t.status === "done" || t.status === "cancelled") this.hooks.onFinished(run);
        },
      },
      since,
    );
    this.streams.set(run.id, stream);
  }

  /** The run the panel details: the current vehicle's latest live run, else its latest run. */
  #focus() {
    const mine = this.shown().reverse();
    return mine.find((r) => LIVE.has(r.status)) || mine[0] || null;
  }

  /** Draw the generations that came since the last draw: one plot update, one panel update. */
  #drawPending() {
    this.drawTimer = null;
    const shown = this.shown();
    for (const [run, summaries] of this.pending) this.plot.extend(shown.indexOf(run), summaries);
    this.pending.clear();
    this.#renderPanel();
  }

  #render() {
    // a full redraw shows every recorded generation: nothing is left to append
    this.pending.clear();
    this.plot.show(this.shown(), this.vehicle ? this.hooks.title(this.vehicle) : "");
    this.#renderPanel();
  }

  #renderPanel() {
    const shown = this.shown();
    const focus = this.#focus();
    const panel = this.panel;
    panel.showRuns(shown, LIVE);
    panel.setCancellable(shown.some((r) => LIVE.has(r.status)));
    if (!focus) {
      panel.setProgress(0, 1);
      panel.setStatus("");
      panel.showBest(null);
      return;
    }
    const n = focus.gens.length ? focus.gens[focus.gens.length - 1] : 0;
    panel.setProgress(n, focus.total);
    panel.setStatus(
      LIVE.has(focus.status)
        ? `${focus.label}: ${focus.status === "cancelling" ? "cancelling…" : `generation ${n} / ${focus.total}`}`
        : `${focus.label}: ${focus.status}${focus.note ? ` (${focus.note})` : ""}`,
    );
    panel.showBest(focus.last);
  }
}
