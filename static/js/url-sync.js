// The screen and the URL kept in step: what is on screen is written to the
// URL after every change, and the link the page was opened with (a saved
// design, or a screen state) is put back on screen at start. The encoding is
// state.js's.

import { DEFAULT_VEHICLE, VEHICLES } from "./vehicles.js";

/**
 * @typedef {object} UrlViews the views whose inputs the URL keeps
 * @property {import("./views/page.js").PageView} page
 * @property {import("./views/params.js").ParamsView} params
 * @property {import("./views/specs.js").SpecsView} specs
 * @property {import("./views/controllers.js").ControllersView} controllers
 * @property {import("./views/ga.js").GAView} ga
 * @property {import("./views/tabs.js").TabsView} tabs
 */

/** Writes the screen to the URL and puts a link's screen back. */
export class UrlSync {
  /**
   * @param {{url: import("./state.js").UrlState, views: UrlViews, ga: import("./ga-runs.js").GARuns,
   *   designs: import("./saved-designs.js").SavedDesigns}} parts
   * @param {{screen: () => {vehicle: string, params: Record<string, number>},
   *   vehicle: () => import("./vehicles.js").Vehicle, setVehicle: (name: string) => void,
   *   showTab: (name: string) => void}} hooks
   *   `screen` gives the vehicle on screen and the parameter overrides of the last update, `vehicle` its
   *   description
   */
  constructor({ url, views, ga, designs }, hooks) {
    this.url = url;
    this.v = views;
    this.ga = ga;
    this.designs = designs;
    this.hooks = hooks;
    views.ga.bindChange(() => this.write());
  }

  /** Keep what is on screen in the URL: inputs, comparison, tab, GA settings and finished runs. */
  write() {
    const c = this.v.controllers.values();
    const { vehicle, params } = this.hooks.screen();
    this.url.write({
      vehicle,
      params,
      specs: this.v.specs.values(),
      fsfbMode: c.fsfbMode,
      fsfbMethod: c.fsfbMethod,
      poles: c.poles,
      q: c.q,
      r: c.r,
      gaRuns: this.ga.finishedIds(),
      compare: [...this.designs.compare],
      tab: this.v.tabs.current(),
      ga: this.v.ga.values(),
    });
  }

  /**
   * Follow the link the page was opened with (the saved designs are listed already): a design is loaded, a
   * screen state applied; what could not be shown is said in the notice.
   * @returns {Promise<boolean>} whether a design was put on screen (its results are shown)
   */
  async follow() {
    const link = this.url.read();
    const notes = [];
    if (link.unreadable) notes.push("This link's screen state (#s=) is corrupt and could not be read");
    let shown = false;
    if (link.design) {
      shown = await this.designs.loadDesign(link.design);
      if (!shown) notes.push(`The linked design was not found (${link.design}); it may have been deleted`);
    } else if (link.state) {
      notes.push(...(await this.apply(link.state)));
    }
    if (notes.length) {
      const preset = link.state ? "" : ": showing the paper's preset";
      this.v.page.showNotice(`${notes.join(". ")}${preset}.`);
    }
    return shown;
  }

  /**
   * Put a state read from the URL on screen.
   * @param {import("./state.js").ScreenState} st
   * @returns {Promise<string[]>} what of it could not be shown, in words (empty: all of it)
   */
  async apply(st) {
    const notes = [];
    if (st.vehicle !== undefined && !VEHICLES.includes(st.vehicle)) notes.push(`The link names no known vehicle`);
    this.hooks.setVehicle(VEHICLES.includes(st.vehicle) ? st.vehicle : DEFAULT_VEHICLE);
    const veh = this.hooks.vehicle();
    this.v.params.set(veh.name, st.params || {});
    this.v.specs.set(st.specs || {});
    const c = this.v.controllers;
    c.set({ fsfbMode: st.fsfbMode, fsfbMethod: st.fsfbMethod, poles: st.poles, q: st.q, r: st.r });
    c.allowPaperPoles(veh.paperPoles);
    if (st.ga) this.v.ga.set(st.ga);
    const gone = this.designs.restore(st.compare || []);
    if (gone.length) {
      notes.push(`${gone.length} saved design${gone.length > 1 ? "s" : ""} of the link no longer exist`);
    }
    if (st.gaRuns?.length) {
      const missing = await this.ga.restore(st.gaRuns);
      if (missing.length)
        notes.push(`${missing.length} GA run${missing.length > 1 ? "s" : ""} of the link were not found`);
    }
    if (st.tab && this.v.tabs.has(st.tab)) this.hooks.showTab(st.tab);
    return notes;
  }
}
