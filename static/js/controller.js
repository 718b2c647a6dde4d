// The dashboard's controller: reads the views' inputs, asks the API, and
// hands the answers back to the views. No physics here and no element
// lookups: every number shown comes from the API, every element belongs to a
// view.

import { ApiError } from "./api.js";
import { fullResults, stepCsv, stepJson } from "./export.js";
import { GARuns } from "./ga-runs.js";
import { ParetoRuns } from "./pareto-runs.js";
import { Studies } from "./studies.js";
import { countNumbers, labelOf, parseNumbers, parsePoles } from "./util.js";
import { DEFAULT_VEHICLE, VEHICLES, vehicle } from "./vehicles.js";
import { OUTPUT_FEEDBACK_KINDS } from "./views/output_feedback.js";

const STEP_OUTPUTS = ["body_position", "body_acceleration", "working_space", "actuator_force"];
const STEP_HEIGHT_M = 1.0; // the API's unit road step
const ROAD_OUTPUTS = ["body_velocity", "pitch"]; // those the vehicle has
const ROAD_DT_S = 0.005;
const EDIT_DELAY_MS = 150;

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
 * @property {import("./views/tradeoff.js").TradeoffView} tradeoff
 * @property {import("./views/output_feedback.js").OutputFeedbackView} outputFeedback
 */

/** Wires the views to the API: designs, simulations, GA runs, saved designs, the URL. */
export class Controller {
  /**
   * @param {{api: import("./api.js").ApiClient, url: import("./state.js").UrlState, presets: object, views: Views}} parts
   *   `presets` is the answer of GET /api/presets
   */
  constructor({ api, url, presets, views }) {
    this.api = api;
    this.url = url;
    this.presets = presets;
    this.v = views;
    this.vehicles = Object.fromEntries(VEHICLES.map((n) => [n, vehicle(presets, n)]));
    this.vehicle = DEFAULT_VEHICLE;
    this.choices = {}; // the controller panel's inputs per vehicle, kept while another vehicle is shown
    this.compare = new Set(); // saved design ids shown in the comparison
    this.designs = [];
    this.lastStep = [];
    this.lastParams = {};
    this.lastControllers = null;
    this.seq = 0;
    this.timer = null;
    this.ga = new GARuns(
      { api, panel: views.ga, plot: views.convergence },
      {
        config: () => this.gaConfig(),
        label: (name, seed) => `${this.vehicles[name]?.short ?? name} seed ${seed}`,
        title: (name) => this.#vehicleTitle(name),
        onStart: () => this.showTab("ga"),
        onFinished: (run) => {
          this.writeUrl();
          if (run.vehicle === this.vehicle) this.scheduleUpdate();
        },
        onError: (err) => this.showError(err),
      },
    );
    this.studies = new Studies({
      api,
      view: views.analysis,
      context: () => ({
        vehicle: this.vehicle,
        params: this.lastParams,
        controllers: this.lastControllers || {},
        specs: this.v.specs.read(),
        specScenarios: this.lastStep.find((r) => r.sim.spec_check)?.sim.spec_check.spec_scenarios,
      }),
      onError: (msg) => views.page.showBanner(msg),
    });
    this.picked = null; // a front point of the Trade-off tab, in the comparison
    this.pareto = new ParetoRuns(
      { api, view: views.tradeoff },
      {
        context: () => this.paretoContext(),
        onPick: (entry) => {
          this.picked = entry;
          this.scheduleUpdate();
        },
        onSaved: async (d) => {
          this.compare.add(d.id);
          await this.refreshDesigns();
          this.scheduleUpdate();
          this.pareto.refreshReferences();
        },
        onError: (err) => this.showError(err),
      },
    );
  }

  /** What the Trade-off tab's runs need from the page (values null where an input is bad). */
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

  /** Bind the views, restore what the URL asks for, and show the first results. */
  async start() {
    const v = this.v;
    const later = () => this.scheduleUpdate();
    v.controllers.set({ poles: this.presets.fsfb_poles.map((p) => `${p[0]}, ${p[1]}`).join("\n") });
    await this.#loadSensors();
    this.setVehicle(DEFAULT_VEHICLE);
    v.outputFeedback.bindChange(later);
    v.designs.bindDesignExport((id, format) => this.exportDesign(id, format));
    v.params.bindChange(later);
    v.specs.bindChange(later);
    v.controllers.bindChange(later);
    v.ga.bindChange(() => this.writeUrl());
    v.page.bindVehicle((name) => {
      this.setVehicle(name);
      later();
    });
    v.page.bindReset(() => {
      v.params.reset(this.vehicle);
      v.specs.reset();
      later();
    });
    v.designs.bindSave((name, source) => this.saveDesign(name, source));
    v.designs.bindCompare((id, shown) => {
      if (shown) this.compare.add(id);
      else this.compare.delete(id);
      later();
    });
    v.designs.bindLoad((id) => this.loadDesign(id));
    v.designs.bindDelete((id) => this.deleteDesign(id));
    v.designs.bindExport((format) => this.exportStep(format));
    v.tabs.bindTab((name) => this.showTab(name));
    v.step.bindShowInfeasible(() => {
      const specs = v.specs.read();
      if (specs && this.lastStep.length) v.step.show(this.lastStep, specs, STEP_HEIGHT_M, v.step.showInfeasible());
    });

    await this.pareto.init();

    await this.refreshDesigns();
    const link = this.url.read();
    const notes = [];
    if (link.unreadable) notes.push("This link's screen state (#s=) is corrupt and could not be read");
    let shown = false;
    if (link.design) {
      shown = await this.loadDesign(link.design);
      if (!shown) notes.push(`The linked design was not found (${link.design}); it may have been deleted`);
    } else if (link.state) {
      notes.push(...(await this.applyState(link.state)));
    }
    if (notes.length) {
      const preset = link.state ? "" : ": showing the paper's preset";
      v.page.showNotice(`${notes.join(". ")}${preset}.`);
    }
    if (!shown) await this.update();
    this.writeUrl(); // the URL now says what is on screen (a dead or corrupt link is cleared)
    v.page.markReady();
  }

  /** @param {string} name @returns {string} the vehicle's name as the menu shows it */
  #vehicleTitle(name) {
    return this.v.page.vehicleLabel(name);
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
      const ofb = this.#designOutputFeedback(base, controllers.lqg, specs);
      const step = await Promise.allSettled(
        entries.map((e) =>
          this.api.simulate({ ...base, controller: e.controller, outputs: STEP_OUTPUTS, specs, ...this.#noise(e) }),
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

  /** The controllers to simulate: the design panel's, then the saved designs ticked for this vehicle. */
  #entries(controllers) {
    const saved = [...this.compare]
      .map((id) => this.designs.find((d) => d.id === id && d.vehicle === this.vehicle))
      .filter(Boolean);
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
        controller: OUTPUT_FEEDBACK_KINDS.has(d.controller_spec?.kind)
          ? d.controller_spec
          : { kind: "design", design_id: d.id },
      })),
    ];
  }

  /** The scenario part of a simulation body: output feedback gets the panel's noise seed. */
  #noise(entry, scenario = { road: { kind: "step" } }) {
    if (!OUTPUT_FEEDBACK_KINDS.has(entry.controller.kind)) return scenario.duration_s ? { scenario } : {};
    return { scenario: { ...scenario, noise_seed: this.noiseSeed } };
  }

  /**
   * Design the panel's LQG for its margins and verdict (null when there is none or it fails: shown inline).
   * @returns {Promise<object|null>}
   */
  async #designOutputFeedback(base, spec, specs) {
    if (!spec) return null;
    const { kind, ...fields } = spec;
    const body = { ...base, ...fields, noise_seed: this.noiseSeed };
    if (specs.max_force_n) body.max_force_n = specs.max_force_n;
    try {
      return await this.api.designOutputFeedback(kind, body);
    } catch (err) {
      this.showError(err, (msg) => this.v.outputFeedback.showError(msg));
      return null;
    }
  }

  /** The sensor catalogue of every vehicle (GET /api/sensors/{vehicle}). */
  async #loadSensors() {
    this.sensors = {};
    try {
      const all = await Promise.all(VEHICLES.map((n) => this.api.sensors(n)));
      VEHICLES.forEach((n, i) => {
        this.sensors[n] = all[i];
      });
    } catch (err) {
      this.showError(err);
    }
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
            ...this.#noise(e, scenario),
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
    const of = this.v.outputFeedback;
    of.showError(null);
    try {
      this.noiseSeed = of.noiseSeed();
      const lqg = out.lqr ? of.spec(out.lqr) : null;
      if (lqg) out.lqg = lqg;
      else if (of.values().on) of.showError("the LQG is built on the LQR: fix its weights first");
    } catch (e) {
      of.showError(e.message);
    }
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

  // --- GA ------------------------------------------------------------------------------------

  /** The GA job to start from the panel and the current vehicle's parameters (null when an input is bad). */
  gaConfig() {
    this.v.designs.showSaveError(null);
    const { values, ok } = this.v.ga.read();
    if (!ok) return null;
    const { values: params, ok: paramsOk } = this.v.params.read(this.vehicle);
    if (!paramsOk) return null;
    const cfg = {
      vehicle: this.vehicle,
      population: Math.round(values.population),
      generations: Math.round(values.generations),
      elite_fraction: values.elite_fraction,
      crossover_fraction: values.crossover_fraction,
      mutation_fraction: values.mutation_fraction,
      seed: Math.round(values.seed),
    };
    const specs = this.v.specs.read();
    if (!specs) return null;
    cfg.specs = specs; // the run's constraints follow the Specs panel (F1-F5)
    cfg[this.current.presetKey] = params;
    return { cfg, label: `${this.current.short} seed ${cfg.seed}` };
  }

  /** Drop the latest GA stream as a network failure would (the browser tests use it). */
  dropStream() {
    this.ga.dropStream();
  }

  // --- saved designs -------------------------------------------------------------------------

  /** Fetch the saved designs and list them. */
  async refreshDesigns() {
    try {
      this.designs = (await this.api.designs()).items;
    } catch (err) {
      this.showError(err);
      return;
    }
    this.v.designs.showDesigns(this.designs, this.compare);
  }

  /**
   * Save one of the design panel's controllers with the current parameters, and show it in the comparison.
   * @param {string} name
   * @param {string} source controller kind: "fsfb", "lqr" or "ga_lqr"
   */
  async saveDesign(name, source) {
    const view = this.v.designs;
    const inline = (msg) => view.showSaveError(msg);
    inline(null);
    if (!name) return inline("give the design a name");
    const specs = this.v.specs.read();
    if (!specs) return;
    const controller = this.controllerSpecs(specs)[source];
    if (!controller) {
      const why = {
        ga_lqr: "run a GA on this vehicle first",
        lqg: "tick “design an LQG” and choose its sensors first",
      };
      return inline(why[source] || "fix the controller inputs first");
    }
    try {
      const d = await this.api.saveDesign({ name, vehicle: this.vehicle, params: this.lastParams, controller });
      this.compare.add(d.id);
      await this.refreshDesigns();
      this.scheduleUpdate(); // the URL follows: the comparison now holds the design
    } catch (err) {
      this.showError(err, inline);
    }
  }

  /**
   * Put a saved design's vehicle and parameters on screen, with the design in the comparison.
   * @param {string} id
   * @returns {Promise<boolean>} whether the design was found (a missing one is not an error here: the caller says so)
   */
  async loadDesign(id) {
    let d;
    try {
      d = await this.api.design(id);
    } catch (err) {
      if (!(err instanceof ApiError && err.status === 404)) this.showError(err);
      return false;
    }
    this.setVehicle(d.vehicle);
    this.v.params.reset(d.vehicle);
    this.v.params.set(d.vehicle, d.params);
    this.compare.add(d.id);
    await this.refreshDesigns();
    await this.update(); // writes the URL: later edits survive a reload
    this.v.page.showBanner(`Loaded design "${d.name}" (${d.vehicle}, ${labelOf(d.controller.kind)})`, "info");
    return true;
  }

  /**
   * Delete a saved design.
   * @param {string} id
   */
  async deleteDesign(id) {
    try {
      await this.api.deleteDesign(id);
      this.compare.delete(id);
      await this.refreshDesigns();
      this.writeUrl(); // the link no longer names the deleted design
      this.scheduleUpdate();
    } catch (err) {
      this.showError(err);
    }
  }

  /**
   * Offer the last step responses as a file.
   * @param {"csv"|"json"} format
   */
  async exportStep(format) {
    const rs = this.lastStep;
    if (!rs.length) return;
    const name = `suspension-step-${this.vehicle}`;
    const specs = this.v.specs.read();
    try {
      // the plots hold decimated series: the files get every sample, asked for again
      const full = await fullResults(this.api, this.vehicle, specs, rs);
      if (format === "csv") this.v.designs.download(`${name}.csv`, stepCsv(full), "text/csv");
      else
        this.v.designs.download(
          `${name}.json`,
          stepJson({ vehicle: this.vehicle, specs, results: full }),
          "application/json",
        );
    } catch (err) {
      this.showError(err);
    }
  }

  /**
   * Download a saved design as code (one file, or the C header and source).
   * @param {string} id
   * @param {"python"|"matlab"|"c"|"json"} format
   */
  async exportDesign(id, format) {
    const view = this.v.designs;
    view.showSaveError(null);
    try {
      const ans = await this.api.exportDesign(id, format);
      for (const f of ans.files) view.download(f.name, f.text, f.media_type);
    } catch (err) {
      this.showError(err, (msg) => view.showSaveError(msg));
    }
  }

  // --- URL state, vehicle and tabs -----------------------------------------------------------

  /** Keep what is on screen in the URL: inputs, comparison, tab, GA settings and finished runs. */
  writeUrl() {
    const c = this.v.controllers.values();
    this.url.write({
      vehicle: this.vehicle,
      params: this.lastParams,
      specs: this.v.specs.values(),
      fsfbMode: c.fsfbMode,
      fsfbMethod: c.fsfbMethod,
      poles: c.poles,
      q: c.q,
      r: c.r,
      gaRuns: this.ga.finishedIds(),
      compare: [...this.compare],
      tab: this.v.tabs.current(),
      ga: this.v.ga.values(),
    });
  }

  /**
   * Put a state read from the URL on screen.
   * @param {import("./state.js").ScreenState} st
   * @returns {Promise<string[]>} what of it could not be shown, in words (empty: all of it)
   */
  async applyState(st) {
    const notes = [];
    if (st.vehicle !== undefined && !VEHICLES.includes(st.vehicle)) notes.push(`The link names no known vehicle`);
    this.setVehicle(VEHICLES.includes(st.vehicle) ? st.vehicle : DEFAULT_VEHICLE);
    this.v.params.set(this.vehicle, st.params || {});
    this.v.specs.set(st.specs || {});
    const c = this.v.controllers;
    c.set({ fsfbMode: st.fsfbMode, fsfbMethod: st.fsfbMethod, poles: st.poles, q: st.q, r: st.r });
    c.allowPaperPoles(this.current.paperPoles);
    if (st.ga) this.v.ga.set(st.ga);
    const known = new Set(this.designs.map((d) => d.id));
    const gone = (st.compare || []).filter((id) => !known.has(id));
    for (const id of st.compare || []) if (known.has(id)) this.compare.add(id);
    if (gone.length) {
      notes.push(`${gone.length} saved design${gone.length > 1 ? "s" : ""} of the link no longer exist`);
    }
    this.v.designs.showDesigns(this.designs, this.compare);
    if (st.gaRuns?.length) {
      const missing = await this.ga.restore(st.gaRuns);
      if (missing.length)
        notes.push(`${missing.length} GA run${missing.length > 1 ? "s" : ""} of the link were not found`);
    }
    if (st.tab && this.v.tabs.has(st.tab)) this.showTab(st.tab);
    return notes;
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
    if (this.sensors?.[name]) this.v.outputFeedback.setCatalog(this.sensors[name]);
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
    if (name === "tradeoff") this.pareto.refreshReferences();
  }
}
