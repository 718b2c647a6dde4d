// The dashboard's design-and-compare core: reads the design panel, designs
// every controller, simulates them on the step (and the road when its tab is
// shown) and hands the answers to the views. The panels' and tabs' own state
// lives in their controllers, which this one builds: the GA runs
// (ga-runs.js), the Pareto runs (pareto-runs.js), the analysis studies
// (studies.js), the output-feedback fieldset (output-feedback.js), the saved
// designs (saved-designs.js) and the URL (url-sync.js). No physics here and
// no element lookups: every number shown comes from the API, every element
// belongs to a view.

import { ApiError } from "./api.js";
import { GARuns } from "./ga-runs.js";
import { OutputFeedback } from "./output-feedback.js";
import { ParetoRuns } from "./pareto-runs.js";
import { SavedDesigns } from "./saved-designs.js";
import { Studies } from "./studies.js";
import { UrlSync } from "./url-sync.js";
import { controllerKinds, countNumbers, isOutputFeedback, labelOf, parseNumbers, parsePoles } from "./util.js";
import { DEFAULT_VEHICLE, VEHICLES, vehicle } from "./vehicles.js";

const STEP_OUTPUTS = ["body_position", "body_acceleration", "working_space", "actuator_force"];
const STEP_HEIGHT_M = 1.0; // the API's unit road step
const ROAD_OUTPUTS = ["body_velocity", "pitch"]; // those the vehicle has
const ROAD_DT_S = 0.005;
const EDIT_DELAY_MS = 150;

/**
 * The kinds the design panel saves (keys of {@link Controller#controllerSpecs}), in the API's order: its
 * state-feedback designs but the passive truck (no controller), and the output-feedback fieldset's LQG
 * (continuous or discrete, under "lqg").
 * @returns {import("./util.js").ControllerKind[]}
 */
function savedKinds() {
  return controllerKinds().filter((k) => k.key !== "passive" && (k.family === "state_feedback" || k.key === "lqg"));
}

/**
 * @typedef {object} Views the views main.js built
 * @property {import("./views/page.js").PageView} page
 * @property {import("./views/params.js").ParamsView} params
 * @property {import("./views/specs.js").SpecsView} specs
 * @property {import("./views/controllers.js").ControllersView} controllers
 * @property {import("./views/ga.js").GAView} ga
 * @property {import("./views/designs.js").DesignsView} designs
 * @property {import("./views/tabs.js").TabsView} tabs
 * @property {import("./views/step.js").StepView} step
 * @property {import("./views/poles.js").PolesView} poles
 * @property {import("./views/convergence.js").ConvergenceView} convergence
 * @property {import("./views/road.js").RoadView} road
 * @property {import("./views/analysis.js").AnalysisView} analysis
 * @property {import("./views/pareto.js").ParetoView} pareto
 * @property {import("./views/output_feedback.js").OutputFeedbackView} outputFeedback
 */

/** Designs and compares the controllers; wires the panels' and tabs' controllers to each other. */
export class Controller {
  /**
   * @param {{api: import("./api.js").ApiClient, url: import("./state.js").UrlState, presets: object, views: Views}} parts
   *   `presets` is the answer of GET /api/presets
   */
  constructor({ api, url, presets, views }) {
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
    const showError = (err, inline) => this.showError(err, inline);
    const screen = () => ({ vehicle: this.vehicle, params: this.lastParams, step: this.lastStep });
    this.ofb = new OutputFeedback({ api, view: views.outputFeedback }, { showError });
    this.ga = new GARuns(
      { api, panel: views.ga, plot: views.convergence },
      {
        vehicle: () => this.current,
        params: () => views.params.read(this.vehicle),
        specs: () => views.specs.read(),
        onConfig: () => views.designs.showSaveError(null),
        label: (name, seed) => `${this.vehicles[name]?.short ?? name} seed ${seed}`,
        title: (name) => views.page.vehicleLabel(name),
        onStart: () => this.showTab("ga"),
        onFinished: (run) => {
          this.writeUrl();
          if (run.vehicle === this.vehicle) this.scheduleUpdate();
        },
        onError: showError,
      },
    );
    this.saved = new SavedDesigns(
      { api, view: views.designs, specs: views.specs, page: views.page, sources: savedKinds() },
      {
        screen,
        controllers: (specs) => this.controllerSpecs(specs),
        show: (d) => {
          this.setVehicle(d.vehicle);
          views.params.reset(d.vehicle);
          views.params.set(d.vehicle, d.params);
        },
        update: () => this.update(),
        scheduleUpdate: () => this.scheduleUpdate(),
        writeUrl: () => this.writeUrl(),
        showError,
      },
    );
    this.urlSync = new UrlSync(
      { url, views, ga: this.ga, designs: this.saved },
      { screen, vehicle: () => this.current, setVehicle: (name) => this.setVehicle(name), showTab: (t) => this.showTab(t) },
    );
    this.studies = new Studies({
      api,
      view: views.analysis,
      context: () => ({
        vehicle: this.vehicle,
        params: this.lastParams,
        controllers: this.lastControllers || {},
        specs: views.specs.read(),
        specScenarios: this.lastStep.find((r) => r.sim.spec_check)?.sim.spec_check.spec_scenarios,
      }),
      onError: (msg) => views.page.showBanner(msg),
    });
    this.picked = null; // a front point of the Pareto tab, in the comparison
    this.pareto = new ParetoRuns(
      { api, view: views.pareto },
      {
        context: () => this.paretoContext(),
        onPick: (entry) => {
          this.picked = entry;
          this.scheduleUpdate();
        },
        onSaved: async (d) => {
          await this.saved.added(d);
          this.scheduleUpdate();
          this.pareto.refreshReferences();
        },
        onError: showError,
      },
    );
  }

  /** What the Pareto tab's runs need from the page (values null where an input is bad). */
  paretoContext() {
    const { values, ok } = this.v.params.read(this.vehicle);
    return {
      vehicle: this.vehicle,
      presetKey: this.current.presetKey,
      params: ok ? values : null,
      specs: this.v.specs.read(),
      controllers: this.lastControllers || {},
      designs: this.designs,
    };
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
          this.api.simulate({ ...base, controller: e.controller, outputs: STEP_OUTPUTS, specs, ...this.ofb.scenario(e) }),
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

  /** Simulate the bump road for the entries the road plot compares. */
  async #updateRoad(entries, seq) {
    const bumps = this.presets.bump_road;
    // the road kind is required by the API (discriminated roads): without it every road run is a 422
    const road = { kind: "bumps", ...Object.fromEntries(Object.entries(bumps.fields).map(([k, f]) => [k, f.value])) };
    const veh = this.current;
    const outputs = ROAD_OUTPUTS.filter((o) => veh.outputNames.includes(o));
    const shown = entries.filter((e) => veh.roadFsfb || e.kind !== "fsfb" || e.controller.kind === "design");
    const scenario = { road, duration_s: bumps.duration_s, dt_s: ROAD_DT_S };
    const settled = await Promise.allSettled(
      shown.map((e) =>
        this.api
          .simulate({
            vehicle: this.vehicle,
            params: this.lastParams,
            controller: e.controller,
            outputs,
            ...this.ofb.scenario(e, scenario),
          })
          .then((sim) => ({ ...e, sim })),
      ),
    );
    if (seq !== this.seq) return;
    const left = entries
      .filter((e) => !shown.includes(e))
      .map((e) => ({ label: e.label, reason: veh.roadFsfbReason || "not simulated on this road" }));
    settled.forEach((r, i) => {
      if (r.status === "rejected") left.push({ label: shown[i].label, reason: r.reason?.message || String(r.reason) });
    });
    this.v.road.show(
      settled.filter((r) => r.status === "fulfilled").map((r) => r.value),
      { vehicle: veh, left },
    );
  }

  /**
   * Controller specs for the API from the design panel; a kind is missing where its input is bad (shown inline).
   * @param {Record<string, number>} specs
   * @returns {Record<string, object>}
   */
  controllerSpecs(specs) {
    const c = this.v.controllers;
    const inputs = c.values();
    c.showFsfbError(null);
    c.showLqrError(null);
    const out = { passive: { kind: "passive" } };
    try {
      if (inputs.fsfbMode === "paper" && this.current.paperPoles) {
        out.fsfb = { kind: "fsfb", poles: this.presets.fsfb_poles };
      } else if (inputs.fsfbMode === "typed") out.fsfb = { kind: "fsfb", poles: parsePoles(inputs.poles) };
      else out.fsfb = { kind: "fsfb", specs, method: inputs.fsfbMethod };
    } catch (e) {
      c.showFsfbError(e.message);
    }
    try {
      const q = parseNumbers(inputs.q, "Q diagonal");
      const r = Number(inputs.r);
      if (!Number.isFinite(r) || r <= 0) throw new Error("R must be a number > 0");
      out.lqr = { kind: "lqr", Q_diag: q, R: r };
    } catch (e) {
      c.showLqrError(e.message);
    }
    const lqg = this.ofb.spec(out.lqr);
    if (lqg) out.lqg = lqg;
    const run = this.ga.chosen(this.vehicle);
    if (run) out.ga_lqr = { kind: "job", job_id: run.id };
    return out;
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
   * Put an error where it belongs: on its parameter field, inline, or in the banner.
   * @param {Error} err
   * @param {((msg: string) => void)|null} [inline] shows the message next to the input it concerns
   */
  showError(err, inline = null) {
    const page = this.v.page;
    if (!(err instanceof ApiError)) {
      page.showBanner(`Unexpected error: ${err.message}`);
      console.warn(err);
      return;
    }
    let placed = false;
    for (const d of err.details) {
      const loc = d.loc.map(String);
      const i = loc.indexOf("params");
      const field = i >= 0 ? loc[i + 1] : undefined;
      const label = field && this.v.params.label(this.vehicle, field);
      if (field) placed = this.v.params.showError(this.vehicle, field, `${label}: ${d.msg}`) || placed;
    }
    if (!placed && inline) {
      inline(err.message);
      placed = true;
    }
    if (!placed) {
      page.showBanner(err.status >= 500 || err.status === 0 ? `Server problem: ${err.message}` : err.message);
    }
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
