// The Analysis tab's controller: reads the study inputs, makes one API call
// per study (two for comfort: passive and the chosen controller) and hands
// the answers to the view.

import { isOutputFeedback, labelOf, parseNumbers } from "./util.js";
import { vehicle } from "./vehicles.js";
import { outputFeedbackLabel } from "./views/output_feedback.js";

/**
 * @typedef {object} StudyContext what the studies run on: the design panel's current state
 * @property {string} vehicle
 * @property {Record<string, number>} params parameter overrides
 * @property {Record<string, object>} controllers controller specs by kind (a kind is missing when its input is bad)
 * @property {Record<string, number>|null} [specs] the specs panel's values
 * @property {Record<string, {scenario: string, metric: string}>} [specScenarios] where each spec is judged
 *   (the `spec_scenarios` of a simulation's `spec_check`)
 */

/** Runs the analysis studies. */
export class Studies {
  /**
   * @param {{api: import("./api.js").ApiClient, view: import("./views/analysis.js").AnalysisView,
   *   kinds: import("./util.js").ControllerKind[], context: () => StudyContext, onError: (msg: string) => void}} parts
   *   `kinds` are the controllers the tab offers (the design panel's state-feedback ones), `onError` shows a
   *   problem of a study that has no error line of its own
   */
  constructor({ api, view, kinds, context, onError }) {
    this.api = api;
    this.view = view;
    this.context = context;
    this.onError = onError;
    // the tab opens on a designed controller: the passive truck has none
    view.setControllers(kinds, kinds.find((k) => k.key !== "passive")?.key);
    view.bindRun((study) => this.run(study));
  }

  /**
   * Run one study, with its button disabled meanwhile and its problem shown where it belongs.
   * @param {"frequency"|"sensitivity"|"montecarlo"|"comfort"|"saturation"|"loop"} study
   */
  async run(study) {
    const v = this.view;
    v.setRunning(study, true);
    v.showError(study, null);
    try {
      await this.#studies[study](v.values());
    } catch (err) {
      const msg = err instanceof Error ? err.message : String(err);
      if (!v.showError(study, msg)) this.onError(msg);
    } finally {
      v.setRunning(study, false);
    }
  }

  /** The controller the tab studies, and the request body it shares. */
  #chosen(inputs) {
    const ctx = this.context();
    const kind = inputs.controller;
    const c = ctx.controllers[kind];
    if (!c) {
      throw new Error(
        kind === "ga_lqr" ? "run a GA on this vehicle first" : `no ${labelOf(kind)} design: check its inputs`,
      );
    }
    return { ctx, controller: c, base: { vehicle: ctx.vehicle, params: ctx.params, controller: c } };
  }

  #studies = {
    frequency: () => this.#frequency(),
    sensitivity: (i) => this.#sensitivity(i),
    montecarlo: (i) => this.#montecarlo(i),
    comfort: (i) => this.#comfort(i),
    saturation: (i) => this.#saturation(i),
    loop: () => this.#loop(),
  };

  async #frequency() {
    const ctx = this.context();
    const controllers = {};
    // road -> output responses are of state feedback; output feedback is in the loop study
    for (const [k, c] of Object.entries(ctx.controllers)) {
      if (k !== "passive" && !isOutputFeedback(c.kind)) controllers[k] = c;
    }
    this.view.showFrequency(
      await this.api.analysis("frequency", { vehicle: ctx.vehicle, params: ctx.params, controllers }),
    );
  }

  async #sensitivity(inputs) {
    const { ctx, base } = this.#chosen(inputs);
    const changes = parseNumbers(inputs.changes, "changes");
    const [answer] = await Promise.all([
      this.api.analysis("sensitivity", { ...base, settings: { changes_pct: changes } }),
      this.#paramLabels(ctx.vehicle),
    ]);
    this.view.showSensitivity(answer);
  }

  /** The display names of the vehicle's parameters, from GET /api/presets (fetched once). */
  async #paramLabels(vehicleName) {
    this.presets ??= await this.api.presets();
    const fields = vehicle(this.presets, vehicleName).fields || {};
    const labels = {};
    for (const [name, f] of Object.entries(fields)) labels[name] = f.description.replace(/\s*\[[^\]]*\]/g, "").trim();
    this.view.setParamLabels(labels);
  }

  async #montecarlo(inputs) {
    const { ctx, base } = this.#chosen(inputs);
    const uncertainty = { n_samples: Number(inputs.samples), seed: Number(inputs.mcSeed) };
    const answer = await this.api.analysis("montecarlo", { ...base, uncertainty });
    this.view.showMonteCarlo(answer, this.#stepLimits(ctx));
  }

  /**
   * The specs judged on the unit step (the scenario of the studies), by the metric they bound:
   * where the spec lines of the Monte Carlo boxes go.
   * @param {StudyContext} ctx
   * @returns {Record<string, {limit: number, label: string}>}
   */
  #stepLimits(ctx) {
    const out = {};
    const where = ctx.specScenarios || {};
    for (const [spec, limit] of Object.entries(ctx.specs || {})) {
      const s = where[spec];
      if (s?.scenario === "step" && typeof limit === "number") out[s.metric] = { limit, label: `spec ${spec}` };
    }
    return out;
  }

  async #comfort(inputs) {
    const ctx = this.context();
    const road = {
      road_class: inputs.roadClass,
      speed_m_s: Number(inputs.speed),
      length_m: Number(inputs.length),
      seed: Number(inputs.roadSeed),
    };
    const kinds = ["passive", inputs.controller].filter((k, i, a) => a.indexOf(k) === i && ctx.controllers[k]);
    const res = await Promise.all(
      kinds.map((k) =>
        this.api
          .analysis("comfort", {
            vehicle: ctx.vehicle,
            params: ctx.params,
            controller: ctx.controllers[k],
            iso_road: road,
          })
          .then((r) => ({ k, r })),
      ),
    );
    this.view.showComfort(res);
  }

  async #saturation(inputs) {
    const { base } = this.#chosen(inputs);
    const limit = Number(inputs.limit);
    if (!Number.isFinite(limit) || limit <= 0) throw new Error("limit must be a force > 0 N");
    const answer = await this.api.analysis("saturation", { ...base, force_limit_n: limit });
    this.view.showSaturation(answer, limit, { kind: inputs.controller, label: labelOf(inputs.controller) });
  }

  /** Margins, Bode and Nyquist of every designed controller's loop at the plant input. */
  async #loop() {
    const ctx = this.context();
    const controllers = {};
    for (const [k, c] of Object.entries(ctx.controllers)) {
      if (k === "passive") continue;
      const label = isOutputFeedback(c.kind) ? outputFeedbackLabel(c) : labelOf(k);
      controllers[label] = c;
    }
    if (!Object.keys(controllers).length) throw new Error("design a controller first");
    this.view.showLoop(await this.api.margins({ vehicle: ctx.vehicle, params: ctx.params, controllers }));
  }
}
