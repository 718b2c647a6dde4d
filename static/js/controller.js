// The dashboard's design-and-compare core: reads the design panel, designs
// every controller, simulates them on the step (and the road when its tab is
// shown) and hands the answers to the views. The panels' and tabs' own state
// lives in their controllers, which main.js builds and wires to this one: the
// GA runs (ga-runs.js), the Pareto runs (pareto-runs.js), the analysis
// studies (studies.js), the output-feedback fieldset (output-feedback.js),
// the saved designs (saved-designs.js) and the URL (url-sync.js). No physics
// here and no element lookups: every number shown comes from the API, every
// element belongs to a view.

import { placeError } from "./errors.js";
import { GARuns } from "./ga-runs.js";
import { simulateRoad } from "./road-runs.js";
import { controllerKinds, countNumbers, isOutputFeedback, labelOf, parseNumbers, parsePoles } from "./util.js";
import { DEFAULT_VEHICLE, VEHICLES, vehicle } from "./vehicles.js";

const STEP_OUTPUTS = ["body_position", "body_acceleration", "working_space", "actuator_force"];
const STEP_HEIGHT_M = 1.0; // the API's unit road step
const EDIT_DELAY_MS = 150;

/**
 * @typedef {object} Parts the panels' and tabs' controllers the core works with
 * @property {import("./ga-runs.js").GARuns} ga
 * @property {import("./output-feedback.js").OutputFeedback} ofb
 * @property {import("./saved-designs.js").SavedDesigns} saved
 * @property {import("./url-sync.js").UrlSync} urlSync
 * @property {import("./studies.js").Studies} studies
 * @property {import("./pareto-runs.js").ParetoRuns} pareto
 */

/** Designs and compares the controllers: the state of the design panel and of the step, poles and road tabs. */
export class Controller {
  /**
   * @param {{api: import("./api.js").ApiClient, presets: object, views: import("./main.js").Views,
   *   parts: (core: Controller) => Parts}} deps
   *   `presets` is the answer of GET /api/presets; `parts` builds the panels' and tabs' controllers wired to
   *   this one (main.js)
   */
  constructor({ api, presets, views, parts }) {
    this.api = api;
    this.presets = presets;
    this.v = views;
    this.vehicles = Object.fromEntries(VEHICLES.map((n) => [n, vehicle(presets, n)]));
    this.vehicle = DEFAULT_VEHICLE;
    this.choices = {}; // the controller panel's inputs per vehicle, kept while another vehicle is shown
    this.lastStep = [];
    this.lastParams = {};
    this.lastControllers = null;
    this.seq = 0;
    this.timer = null;
    this.picked = null; // a front point of the Pareto tab, in the comparison
    const p = parts(this);
    this.ga = p.ga;
    this.ofb = p.ofb;
    this.saved = p.saved;
    this.urlSync = p.urlSync;
    this.studies = p.studies;
    this.pareto = p.pareto;
  }

  /** The current vehicle's description. */
  get current() {
    return this.vehicles[this.vehicle];
  }

  /** The saved designs (GET /api/designs), as last listed. */
  get designs() {
    return this.saved.designs;
  }

  /** Bind the views, restore what the URL asks for, and show the first results. */
  async start() {
    const v = this.v;
    const later = () => this.scheduleUpdate();
    v.controllers.set({ poles: this.presets.fsfb_poles.map((p) => `${p[0]}, ${p[1]}`).join("\n") });
    await this.ofb.loadSensors();
    this.setVehicle(DEFAULT_VEHICLE);
    v.outputFeedback.bindChange(later);
    v.params.bindChange(later);
    v.specs.bindChange(later);
    v.controllers.bindChange(later);
    v.page.bindVehicle((name) => {
      this.setVehicle(name);
      later();
    });
    v.page.bindReset(() => {
      v.params.reset(this.vehicle);
      v.specs.reset();
      later();
    });
    v.tabs.bindTab((name) => this.showTab(name));
    v.step.bindShowInfeasible(() => {
      const specs = v.specs.read();
      if (specs && this.lastStep.length) v.step.show(this.lastStep, specs, STEP_HEIGHT_M, v.step.showInfeasible());
    });

    await this.pareto.init();

    await this.saved.refreshDesigns();
    const shown = await this.urlSync.follow();
    if (!shown) await this.update();
    this.writeUrl(); // the URL now says what is on screen (a dead or corrupt link is cleared)
    v.page.markReady();
  }

  // --- the main update: designs, simulations, plots ----------------------------------------

  /** Update soon (edits in quick succession make one update). */
  scheduleUpdate() {
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.update(), EDIT_DELAY_MS);
  }

  /** Design every controller, simulate the step (and the road when its tab is shown), and show the results. */
  async update() {
    const seq = ++this.seq;
    const v = this.v;
    v.page.showBanner(null);
    const { values, ok } = v.params.read(this.vehicle);
    const specs = v.specs.read();
    if (!ok || !specs) return; // inline errors are shown; nothing is sent
    const params = v.params.overrides(this.vehicle, values);
    this.lastParams = params;
    const controllers = this.controllerSpecs(specs);
    this.lastControllers = controllers;
    this.writeUrl();
    try {
      const base = { vehicle: this.vehicle, params };
      const entries = this.#entries(controllers);
      const ofb = this.ofb.design(base, controllers.lqg, specs);
      const step = await Promise.allSettled(
        entries.map((e) =>
          this.api.simulate({
            ...base,
            controller: e.controller,
            outputs: STEP_OUTPUTS,
            specs,
            ...this.ofb.scenario(e),
          }),
        ),
      );
      const ofbAnswer = await ofb;
      if (seq !== this.seq) return; // a newer edit is on its way
      v.outputFeedback.showResult(ofbAnswer);
      const results = [];
      step.forEach((r, i) => {
        const e = entries[i];
        if (r.status === "fulfilled") results.push({ ...e, sim: r.value });
        else this.showError(r.reason, this.#inline(e.kind));
      });
      this.lastStep = results;
      v.step.show(results, specs, STEP_HEIGHT_M, v.step.showInfeasible());
      v.controllers.showGains(results);
      // the pole-zero map: poles, zeros and the specs' own region (POST /api/design/pole-zero)
      const { body: pzBody, loops } = v.poles.request(base, specs, results, this.current.stateNames.length);
      const pz = await this.api.poleZero(pzBody);
      if (seq !== this.seq) return;
      v.poles.show(pz, loops);
      if (v.tabs.shown("road")) await this.#updateRoad(entries, seq);
    } catch (err) {
      this.showError(err);
    }
  }

  /** The controllers to simulate: the design panel's, the Pareto pick, then the saved designs ticked for this vehicle. */
  #entries(controllers) {
    const saved = this.saved.compared(this.vehicle);
    const picked = this.picked?.vehicle === this.vehicle ? [this.picked] : [];
    const ga = this.ga.chosen(this.vehicle);
    const label = (kind, c) => {
      if (kind === "lqg") return this.v.outputFeedback.label(c);
      if (kind === "ga_lqr" && ga) return GARuns.nameOf(ga); // names the vehicle and seed it came from
      return labelOf(kind);
    };
    return [
      ...Object.entries(controllers).map(([kind, controller]) => ({
        kind,
        label: label(kind, controller),
        controller,
      })),
      ...picked,
      ...saved.map((d) => ({
        kind: d.controller.kind,
        label: `saved: ${d.name}`,
        saved: true,
        // a saved output-feedback design is simulated from its own spec
        controller: isOutputFeedback(d.controller_spec?.kind) ? d.controller_spec : { kind: "design", design_id: d.id },
      })),
    ];
  }

  /** Simulate the bump road for the entries the road plot compares (road-runs.js), and show it. */
  async #updateRoad(entries, seq) {
    const veh = this.current;
    const { results, left } = await simulateRoad({
      api: this.api,
      bumpRoad: this.presets.bump_road,
      vehicle: veh,
      params: this.lastParams,
      entries,
      scenario: (e, scenario) => this.ofb.scenario(e, scenario),
    });
    if (seq !== this.seq) return;
    this.v.road.show(results, { vehicle: veh, left });
  }

  /**
   * How the design panel builds each kind it designs, in design order (the LQG is built on the LQR): the
   * kind's spec for the API, or null when there is none (a bad input is shown inline; a GA-LQR needs a
   * finished run). The kinds the page offers follow from it; their labels, colours and order are the API's.
   * @type {Record<string, (inputs: import("./views/controllers.js").ControllerInputs, specs: Record<string, number>,
   *   out: Record<string, object>) => object|null>}
   */
  #designers = {
    passive: () => ({ kind: "passive" }),
    fsfb: (inputs, specs) => {
      const c = this.v.controllers;
      c.showFsfbError(null);
      try {
        if (inputs.fsfbMode === "paper" && this.current.paperPoles) {
          return { kind: "fsfb", poles: this.presets.fsfb_poles };
        }
        if (inputs.fsfbMode === "typed") return { kind: "fsfb", poles: parsePoles(inputs.poles) };
        return { kind: "fsfb", specs, method: inputs.fsfbMethod };
      } catch (e) {
        c.showFsfbError(e.message);
        return null;
      }
    },
    lqr: (inputs) => {
      const c = this.v.controllers;
      c.showLqrError(null);
      try {
        const q = parseNumbers(inputs.q, "Q diagonal");
        const r = Number(inputs.r);
        if (!Number.isFinite(r) || r <= 0) throw new Error("R must be a number > 0");
        return { kind: "lqr", Q_diag: q, R: r };
      } catch (e) {
        c.showLqrError(e.message);
        return null;
      }
    },
    // the output-feedback fieldset's design, continuous or discrete (kind "lqg" or "discrete")
    lqg: (_inputs, _specs, out) => this.ofb.spec(out.lqr),
    ga_lqr: () => {
      const run = this.ga.chosen(this.vehicle);
      return run ? { kind: "job", job_id: run.id } : null;
    },
  };

  /**
   * Controller specs for the API from the design panel; a kind is missing where its input is bad (shown inline).
   * @param {Record<string, number>} specs
   * @returns {Record<string, object>}
   */
  controllerSpecs(specs) {
    const inputs = this.v.controllers.values();
    const out = {};
    for (const [kind, design] of Object.entries(this.#designers)) {
      const spec = design(inputs, specs, out);
      if (spec) out[kind] = spec;
    }
    return out;
  }

  /**
   * The kinds the design panel designs (the keys of {@link Controller#controllerSpecs}), in the API's order.
   * @param {"state_feedback"|"output_feedback"} [family] only those of this family
   * @returns {import("./util.js").ControllerKind[]}
   */
  designedKinds(family) {
    return controllerKinds(family).filter((k) => Object.hasOwn(this.#designers, k.key));
  }

  /** @returns {import("./util.js").ControllerKind[]} the kinds a design can be saved as: the passive truck has no controller */
  savedKinds() {
    return this.designedKinds().filter((k) => k.key !== "passive");
  }

  // --- messages ------------------------------------------------------------------------------

  /** Where a controller kind's problems are shown inline (null: nowhere of its own). */
  #inline(kind) {
    const c = this.v.controllers;
    if (kind === "fsfb") return (msg) => c.showFsfbError(msg);
    if (kind === "lqr") return (msg) => c.showLqrError(msg);
    if (kind === "lqg") return (msg) => this.v.outputFeedback.showError(msg);
    return null;
  }

  /**
   * Put an error where it belongs: on its parameter field, inline, or in the banner (errors.js).
   * @param {Error} err
   * @param {((msg: string) => void)|null} [inline] shows the message next to the input it concerns
   */
  showError(err, inline = null) {
    placeError(this.v, this.vehicle, err, inline);
  }

  // --- URL, vehicle and tabs -----------------------------------------------------------------

  /** Keep what is on screen in the URL (url-sync.js). */
  writeUrl() {
    this.urlSync.write();
  }

  /** Drop the latest GA stream as a network failure would (the browser tests use it). */
  dropStream() {
    this.ga.dropStream();
  }

  /**
   * Switch the vehicle: its form, LQR weights that fit its state count, the FSFB modes it offers.
   * @param {string} name
   */
  setVehicle(name) {
    const c = this.v.controllers;
    if (this.shownVehicle && this.shownVehicle !== name) {
      this.choices[this.shownVehicle] = c.values();
      this.#clearResults(); // the other vehicle's numbers never show under this one's name
    }
    this.shownVehicle = name;
    this.vehicle = name;
    const veh = this.current;
    this.v.page.setVehicle(name);
    this.v.params.show(name);
    const kept = this.choices[name];
    if (kept) {
      c.set(kept); // its own choices, as left (FSFB mode, method, poles, Q, R)
    } else {
      if (countNumbers(c.values().q) !== veh.stateNames.length) c.set(veh.lqr);
      if (veh.paperPoles) c.set({ fsfbMode: "paper" }); // the first visit: its own default
    }
    c.allowPaperPoles(veh.paperPoles);
    this.ga.setVehicle(name); // its own GA runs and result, never the other vehicle's
    this.ofb.setVehicle(name);
  }

  /** Drop the shown results (another vehicle's) until the next update answers. */
  #clearResults() {
    this.seq += 1; // an answer still on its way is for the other vehicle: dropped
    this.lastStep = [];
    this.v.step.clear();
    this.v.road.clear();
    this.v.poles.clear();
    this.v.controllers.showGains([]);
  }

  /** @param {string} name the tab to show; the road tab simulates when shown */
  showTab(name) {
    this.v.tabs.show(name);
    this.writeUrl();
    if (name === "road") this.scheduleUpdate();
    if (name === "pareto") this.pareto.refreshReferences();
  }
}
