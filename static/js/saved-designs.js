// The saved designs: the list (GET /api/designs), which of them the
// comparison shows, save / load / delete, and the exports (the step responses
// as CSV or JSON, a saved design as code). The panel is views/designs.js.

import { ApiError } from "./api.js";
import { fullResults, stepCsv, stepJson } from "./export.js";
import { labelOf } from "./util.js";

/**
 * @typedef {object} Screen what a save or an export takes from the page
 * @property {string} vehicle the vehicle on screen
 * @property {Record<string, number>} params the parameter overrides of the last update
 * @property {Array<{kind: string, label: string, controller: object, sim: object}>} step the last step responses
 */

/** The saved designs and the comparison's choice of them. */
export class SavedDesigns {
  /**
   * @param {{api: import("./api.js").ApiClient, view: import("./views/designs.js").DesignsView,
   *   specs: import("./views/specs.js").SpecsView, page: import("./views/page.js").PageView,
   *   sources: import("./util.js").ControllerKind[]}} parts
   *   `sources` are the design panel's kinds that can be saved (the save menu offers them)
   * @param {{screen: () => Screen, controllers: (specs: Record<string, number>) => Record<string, object>,
   *   show: (design: object) => void, update: () => Promise<void>, scheduleUpdate: () => void,
   *   writeUrl: () => void, showError: (err: Error, inline?: ((msg: string) => void)|null) => void}} hooks
   *   `controllers` gives the design panel's controller specs, `show` puts a design's vehicle and parameters
   *   on screen, `update` redraws now, `scheduleUpdate` soon, `showError` puts a problem where it belongs
   */
  constructor({ api, view, specs, page, sources }, hooks) {
    this.api = api;
    this.view = view;
    this.specs = specs;
    this.page = page;
    this.hooks = hooks;
    /** @type {Array<{id: string, name: string, vehicle: string, controller: {kind: string}}>} */
    this.designs = [];
    /** @type {Set<string>} the saved design ids shown in the comparison */
    this.compare = new Set();
    view.setSources(sources);
    view.bindDesignExport((id, format) => this.exportDesign(id, format));
    view.bindSave((name, source) => this.saveDesign(name, source));
    view.bindCompare((id, shown) => {
      if (shown) this.compare.add(id);
      else this.compare.delete(id);
      hooks.scheduleUpdate();
    });
    view.bindLoad((id) => this.loadDesign(id));
    view.bindDelete((id) => this.deleteDesign(id));
    view.bindExport((format) => this.exportStep(format));
  }

  /**
   * The saved designs of a vehicle in the comparison, in the order they were ticked.
   * @param {string} vehicle
   */
  compared(vehicle) {
    return [...this.compare]
      .map((id) => this.designs.find((d) => d.id === id && d.vehicle === vehicle))
      .filter(Boolean);
  }

  /**
   * Put a link's comparison back: the ids still saved join it, and the list shows them ticked.
   * @param {string[]} ids
   * @returns {string[]} the ids no longer saved
   */
  restore(ids) {
    const known = new Set(this.designs.map((d) => d.id));
    for (const id of ids) if (known.has(id)) this.compare.add(id);
    this.view.showDesigns(this.designs, this.compare);
    return ids.filter((id) => !known.has(id));
  }

  /**
   * Show a design saved elsewhere (e.g. from the Pareto tab) in the comparison, and list it.
   * @param {{id: string}} d
   */
  async added(d) {
    this.compare.add(d.id);
    await this.refreshDesigns();
  }

  /** Fetch the saved designs and list them. */
  async refreshDesigns() {
    try {
      this.designs = (await this.api.designs()).items;
    } catch (err) {
      this.hooks.showError(err);
      return;
    }
    this.view.showDesigns(this.designs, this.compare);
  }

  /**
   * Save one of the design panel's controllers with the current parameters, and show it in the comparison.
   * @param {string} name
   * @param {string} source controller kind, e.g. "fsfb", "lqr", "ga_lqr" or "lqg"
   */
  async saveDesign(name, source) {
    const view = this.view;
    const inline = (msg) => view.showSaveError(msg);
    inline(null);
    if (!name) return inline("give the design a name");
    const specs = this.specs.read();
    if (!specs) return;
    const controller = this.hooks.controllers(specs)[source];
    if (!controller) {
      const why = {
        ga_lqr: "run a GA on this vehicle first",
        lqg: "tick “design an LQG” and choose its sensors first",
      };
      return inline(why[source] || "fix the controller inputs first");
    }
    try {
      const { vehicle, params } = this.hooks.screen();
      const d = await this.api.saveDesign({ name, vehicle, params, controller });
      this.compare.add(d.id);
      await this.refreshDesigns();
      this.hooks.scheduleUpdate(); // the URL follows: the comparison now holds the design
    } catch (err) {
      this.hooks.showError(err, inline);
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
      if (!(err instanceof ApiError && err.status === 404)) this.hooks.showError(err);
      return false;
    }
    this.hooks.show(d);
    this.compare.add(d.id);
    await this.refreshDesigns();
    await this.hooks.update(); // writes the URL: later edits survive a reload
    this.page.showBanner(`Loaded design "${d.name}" (${d.vehicle}, ${labelOf(d.controller.kind)})`, "info");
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
      this.hooks.writeUrl(); // the link no longer names the deleted design
      this.hooks.scheduleUpdate();
    } catch (err) {
      this.hooks.showError(err);
    }
  }

  /**
   * Offer the last step responses as a file.
   * @param {"csv"|"json"} format
   */
  async exportStep(format) {
    const { vehicle, step: rs } = this.hooks.screen();
    if (!rs.length) return;
    const name = `suspension-step-${vehicle}`;
    const specs = this.specs.read();
    try {
      // the plots hold decimated series: the files get every sample, asked for again
      const full = await fullResults(this.api, vehicle, specs, rs);
      if (format === "csv") this.view.download(`${name}.csv`, stepCsv(full), "text/csv");
      else this.view.download(`${name}.json`, stepJson({ vehicle, specs, results: full }), "application/json");
    } catch (err) {
      this.hooks.showError(err);
    }
  }

  /**
   * Download a saved design as code (one file, or the C header and source).
   * @param {string} id
   * @param {"python"|"matlab"|"c"|"json"} format
   */
  async exportDesign(id, format) {
    const view = this.view;
    view.showSaveError(null);
    try {
      const ans = await this.api.exportDesign(id, format);
      for (const f of ans.files) view.download(f.name, f.text, f.media_type);
    } catch (err) {
      this.hooks.showError(err, (msg) => view.showSaveError(msg));
    }
  }
}
