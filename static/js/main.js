// The composition root: loads what the page is built from (presets, metric
// registry, controller kinds), builds the API client, the URL state, the
// views and the controllers, wires them to each other and starts the
// dashboard. Nothing else happens here.

import { ApiClient } from "./api.js";
import { Controller } from "./controller.js";
import { GARuns } from "./ga-runs.js";
import { OutputFeedback } from "./output-feedback.js";
import { ParetoRuns } from "./pareto-runs.js";
import { SavedDesigns } from "./saved-designs.js";
import { UrlState } from "./state.js";
import { Studies } from "./studies.js";
import { UrlSync } from "./url-sync.js";
import { setControllerKinds, setMetrics } from "./util.js";
import { VEHICLES, vehicle } from "./vehicles.js";
import { AnalysisView } from "./views/analysis.js";
import { ControllersView } from "./views/controllers.js";
import { ConvergenceView } from "./views/convergence.js";
import { DesignsView } from "./views/designs.js";
import { GAView } from "./views/ga.js";
import { collapsePanelsWhenNarrow } from "./views/layout.js";
import { OutputFeedbackView } from "./views/output_feedback.js";
import { PageView } from "./views/page.js";
import { ParamsView } from "./views/params.js";
import { ParetoView } from "./views/pareto.js";
import { PolesView } from "./views/poles.js";
import { RoadView } from "./views/road.js";
import { SpecsView } from "./views/specs.js";
import { StepView } from "./views/step.js";
import { TabsView } from "./views/tabs.js";

/**
 * Samples per simulated series the plots ask for: about two per pixel of a wide plot. The
 * server keeps each bucket's minimum and maximum, so peaks survive; metrics are always those
 * of the full grid, and the exports ask for every sample (max_points: null).
 */
const PLOT_POINTS = 2000;

const api = new ApiClient();
api.simulateDefaults = { max_points: PLOT_POINTS };
const page = new PageView();
let controller = null;

// hooks for the browser tests
window.studio = {
  dropStream: () => controller?.dropStream(),
  get state() {
    return controller;
  },
};

/**
 * @typedef {object} Views the views of the page, one per panel or tab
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

/**
 * What the page is built from, asked for once at start; a failure names what could not be loaded.
 * @returns {Promise<{presets: object, metrics: object, kinds: import("./util.js").ControllerKind[]}>}
 */
async function loadStart() {
  const load = (what, request) =>
    request.catch((err) => {
      throw new Error(`Cannot load ${what} from the API: ${err.message}`);
    });
  const [presets, registry, kinds] = await Promise.all([
    load("the presets", api.presets()),
    load("the metric registry", api.metrics()),
    load("the controller kinds", api.controllerKinds()),
  ]);
  // every list of controllers on the page is built from the kinds: none would leave it empty
  if (!kinds?.kinds?.length) throw new Error("Cannot load the controller kinds from the API: it lists none");
  return { presets, metrics: registry.metrics, kinds: kinds.kinds };
}

/**
 * The panels' and tabs' controllers, wired to the design-and-compare core and to each other.
 * @param {Controller} core
 * @param {Views} views
 * @returns {import("./controller.js").Parts}
 */
function parts(core, views) {
  const showError = (err, inline) => core.showError(err, inline);
  const screen = () => ({ vehicle: core.vehicle, params: core.lastParams, step: core.lastStep });
  const ofb = new OutputFeedback({ api, view: views.outputFeedback }, { showError });
  const ga = new GARuns(
    { api, panel: views.ga, plot: views.convergence },
    {
      vehicle: () => core.current,
      params: () => views.params.read(core.vehicle),
      specs: () => views.specs.read(),
      onConfig: () => views.designs.showSaveError(null),
      label: (name, seed) => `${core.vehicles[name]?.short ?? name} seed ${seed}`,
      title: (name) => views.page.vehicleLabel(name),
      onStart: () => core.showTab("ga"),
      onFinished: (run) => {
        core.writeUrl();
        if (run.vehicle === core.vehicle) core.scheduleUpdate();
      },
      onError: showError,
    },
  );
  const saved = new SavedDesigns(
    { api, view: views.designs, specs: views.specs, page: views.page, sources: core.savedKinds() },
    {
      screen,
      controllers: (specs) => core.controllerSpecs(specs),
      show: (d) => {
        core.setVehicle(d.vehicle);
        views.params.reset(d.vehicle);
        views.params.set(d.vehicle, d.params);
      },
      update: () => core.update(),
      scheduleUpdate: () => core.scheduleUpdate(),
      writeUrl: () => core.writeUrl(),
      showError,
    },
  );
  const urlSync = new UrlSync(
    { url: new UrlState(), views, ga, designs: saved },
    {
      screen,
      vehicle: () => core.current,
      setVehicle: (name) => core.setVehicle(name),
      showTab: (name) => core.showTab(name),
    },
  );
  const studies = new Studies({
    api,
    view: views.analysis,
    kinds: core.designedKinds("state_feedback"),
    context: () => ({
      vehicle: core.vehicle,
      params: core.lastParams,
      controllers: core.lastControllers || {},
      specs: views.specs.read(),
      specScenarios: core.lastStep.find((r) => r.sim.spec_check)?.sim.spec_check.spec_scenarios,
    }),
    onError: (msg) => views.page.showBanner(msg),
  });
  const pareto = new ParetoRuns(
    { api, view: views.pareto },
    {
      // what the runs need from the page (values null where an input is bad)
      context: () => {
        const { values, ok } = views.params.read(core.vehicle);
        return {
          vehicle: core.vehicle,
          presetKey: core.current.presetKey,
          params: ok ? values : null,
          specs: views.specs.read(),
          controllers: core.lastControllers || {},
          designs: saved.designs,
        };
      },
      onPick: (entry) => {
        core.picked = entry;
        core.scheduleUpdate();
      },
      onSaved: async (d) => {
        await saved.added(d);
        core.scheduleUpdate();
        pareto.refreshReferences();
      },
      onError: showError,
    },
  );
  return { ga, ofb, saved, urlSync, studies, pareto };
}

async function main() {
  collapsePanelsWhenNarrow();
  api.onBusy = (busy) => page.setBusy(busy);
  let start;
  try {
    start = await loadStart();
  } catch (err) {
    page.showBanner(err.message); // nothing can be shown without them: say so, and stop
    return;
  }
  const { presets } = start;
  setMetrics(start.metrics);
  setControllerKinds(start.kinds);
  const views = {
    page,
    params: new ParamsView(VEHICLES.map((name) => vehicle(presets, name))),
    specs: new SpecsView(presets.specs.fields),
    controllers: new ControllersView(),
    ga: new GAView(presets.ga.fields),
    designs: new DesignsView(),
    tabs: new TabsView(),
    step: new StepView(),
    poles: new PolesView(),
    convergence: new ConvergenceView(),
    road: new RoadView(),
    analysis: new AnalysisView(),
    pareto: new ParetoView(),
    outputFeedback: new OutputFeedbackView(),
  };
  controller = new Controller({ api, presets, views, parts: (core) => parts(core, views) });
  await controller.start();
}

main();
