// The output-feedback part of the design panel: each vehicle's sensor
// catalogue (GET /api/sensors/{vehicle}), the LQG spec built on the panel's
// LQR, its design for the margins and the verdict (POST /api/design/lqg or
// /api/design/discrete), and the sensor-noise seed of the simulations. The
// fieldset is views/output_feedback.js.

import { isOutputFeedback } from "./util.js";
import { VEHICLES } from "./vehicles.js";

/** The output-feedback fieldset's state: sensor catalogues and the noise seed. */
export class OutputFeedback {
  /**
   * @param {{api: import("./api.js").ApiClient, view: import("./views/output_feedback.js").OutputFeedbackView}} parts
   * @param {{showError: (err: Error, inline?: ((msg: string) => void)|null) => void}} hooks
   *   `showError` puts a problem where it belongs (inline when given a place)
   */
  constructor({ api, view }, hooks) {
    this.api = api;
    this.view = view;
    this.hooks = hooks;
    /** @type {Record<string, object>} each vehicle's sensor catalogue */
    this.sensors = {};
    /** @type {number|null|undefined} the sensor-noise seed of the last valid read (null: no noise) */
    this.noiseSeed = undefined;
  }

  /** Fetch the sensor catalogue of every vehicle (a failure is shown; the fieldset stays empty). */
  async loadSensors() {
    this.sensors = {};
    try {
      const all = await Promise.all(VEHICLES.map((n) => this.api.sensors(n)));
      VEHICLES.forEach((n, i) => {
        this.sensors[n] = all[i];
      });
    } catch (err) {
      this.hooks.showError(err);
    }
  }

  /**
   * Offer a vehicle's sensors (when its catalogue came).
   * @param {string} name
   */
  setVehicle(name) {
    if (this.sensors[name]) this.view.setCatalog(this.sensors[name]);
  }

  /**
   * The fieldset's controller spec on the panel's LQR, and the noise seed of the simulations; problems are
   * shown inline.
   * @param {object|undefined} lqr the LQR spec of the panel (undefined when its inputs are bad)
   * @returns {object|null} the LQG (or discrete LQG) spec, null when none is designed
   */
  spec(lqr) {
    const of = this.view;
    of.showError(null);
    try {
      this.noiseSeed = of.noiseSeed();
      const lqg = lqr ? of.spec(lqr) : null;
      if (lqg) return lqg;
      if (of.values().on) of.showError("the LQG is built on the LQR: fix its weights first");
    } catch (e) {
      of.showError(e.message);
    }
    return null;
  }

  /**
   * Design the panel's LQG for its margins and verdict (null when there is none or it fails: shown inline).
   * @param {{vehicle: string, params: Record<string, number>}} base
   * @param {object|undefined} spec the spec of {@link spec}
   * @param {Record<string, number>} specs the Specs panel's values
   * @returns {Promise<object|null>}
   */
  async design(base, spec, specs) {
    if (!spec) return null;
    const { kind, ...fields } = spec;
    const body = { ...base, ...fields, noise_seed: this.noiseSeed };
    if (specs.max_force_n) body.max_force_n = specs.max_force_n;
    try {
      return await this.api.designOutputFeedback(kind, body);
    } catch (err) {
      this.hooks.showError(err, (msg) => this.view.showError(msg));
      return null;
    }
  }

  /**
   * The scenario part of a simulation body: output feedback gets the panel's noise seed.
   * @param {{controller: {kind: string}}} entry what is simulated
   * @param {object} [scenario] the scenario (default: the unit step)
   * @returns {{scenario?: object}}
   */
  scenario(entry, scenario = { road: { kind: "step" } }) {
    if (!isOutputFeedback(entry.controller.kind)) return scenario.duration_s ? { scenario } : {};
    return { scenario: { ...scenario, noise_seed: this.noiseSeed } };
  }
}
