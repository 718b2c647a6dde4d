// The saved designs panel: save (name + which controller), the list with
// compare / load / delete, and the exports.

import { labelOf } from "../util.js";
import { byId, kindOptions } from "./dom.js";

/** The export formats of a saved design: button text and the API's format. */
const EXPORTS = [
  ["py", "python", "python-control script"],
  ["m", "matlab", "MATLAB script (ss, lsim, stepinfo)"],
  ["C", "c", "C99 header and source of the discrete controller"],
  ["json", "json", "everything needed to rebuild the design"],
];

/** Saved designs: save row, list, exports. */
export class DesignsView {
  constructor() {
    this.name = byId("design-name");
    this.source = byId("design-source");
    this.save = byId("design-save");
    this.error = byId("save-error");
    this.list = byId("design-list");
    this.csv = byId("export-csv");
    this.json = byId("export-json");
    this.onCompare = () => {};
    this.onLoad = () => {};
    this.onDelete = () => {};
    this.onExportDesign = () => {};
  }

  /**
   * Offer the controllers that can be saved, in the API's order: each kind's label (an output-feedback
   * one says so) and its description as the tooltip; the first is chosen.
   * @param {import("../util.js").ControllerKind[]} kinds
   */
  setSources(kinds) {
    kindOptions(this.source, kinds, (k) => (k.family === "output_feedback" ? `${k.label} (output feedback)` : k.label));
  }

  /** @param {(id: string, format: "python"|"matlab"|"c"|"json") => void} handler called by a design's export buttons */
  bindDesignExport(handler) {
    this.onExportDesign = handler;
  }

  /** @param {(name: string, source: string) => void} handler called by "Save" with the trimmed name and the controller kind */
  bindSave(handler) {
    this.save.addEventListener("click", () => handler(this.name.value.trim(), this.source.value));
  }

  /** @param {(format: "csv"|"json") => void} handler called by the export buttons */
  bindExport(handler) {
    this.csv.addEventListener("click", () => handler("csv"));
    this.json.addEventListener("click", () => handler("json"));
  }

  /** @param {(id: string, shown: boolean) => void} handler called when a compare box is ticked or cleared */
  bindCompare(handler) {
    this.onCompare = handler;
  }

  /** @param {(id: string) => void} handler called by a design's "Load" */
  bindLoad(handler) {
    this.onLoad = handler;
  }

  /** @param {(id: string) => void} handler called by a design's delete button */
  bindDelete(handler) {
    this.onDelete = handler;
  }

  /** @param {string|null} msg the save's problem, or null */
  showSaveError(msg) {
    this.error.textContent = msg || "";
    this.error.hidden = !msg;
  }

  /**
   * @param {Array<{id: string, name: string, vehicle: string, controller: {kind: string}, metrics: object}>} designs
   * @param {Set<string>} compared the ids in the comparison
   */
  showDesigns(designs, compared) {
    this.list.replaceChildren(...designs.map((d) => this.#item(d, compared.has(d.id))));
  }

  #item(d, compared) {
    const li = document.createElement("li");
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.checked = compared;
    cb.title = "compare";
    cb.setAttribute("aria-label", `compare ${d.name}`);
    cb.addEventListener("change", () => this.onCompare(d.id, cb.checked));
    const name = document.createElement("span");
    const kind = labelOf(d.controller.kind);
    name.textContent = `${d.name} (${d.vehicle}, ${kind})`;
    const m = d.metrics;
    const mp = m.body_position_overshoot_pct;
    const ts = m.body_position_settling_time_s;
    name.title = `Mp ${mp?.toFixed(2)} %, Ts ${ts === null ? "not settled" : `${ts?.toFixed(3)} s`}, J ${m.cost_j_s?.toFixed(4)}`;
    const load = document.createElement("button");
    load.type = "button";
    load.textContent = "Load";
    load.addEventListener("click", () => this.onLoad(d.id));
    const del = document.createElement("button");
    del.type = "button";
    del.textContent = "✕";
    del.title = "delete";
    del.setAttribute("aria-label", `delete ${d.name}`);
    del.addEventListener("click", () => {
      // deleting cannot be undone: ask first
      if (window.confirm(`Delete the saved design "${d.name}" (${d.vehicle})? This cannot be undone.`))
        this.onDelete(d.id);
    });
    const exports = document.createElement("div");
    exports.className = "exports row";
    exports.style.flexBasis = "100%";
    exports.style.margin = "0 0 2px 22px";
    // an ECU runs a discrete controller: a continuous dynamic one has no C export
    const continuous = d.controller.kind === "lqg";
    for (const [text, format, what] of EXPORTS) {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = text;
      b.dataset.format = format;
      b.title = `export: ${what}`;
      b.setAttribute("aria-label", `export ${d.name} as ${format}`);
      if (format === "c" && continuous) {
        b.disabled = true;
        b.title = "C needs a discrete controller: design the LQG as discrete (ECU) and save that";
      }
      b.addEventListener("click", () => this.onExportDesign(d.id, format));
      exports.append(b);
    }
    li.style.flexWrap = "wrap";
    li.append(cb, name, load, del, exports);
    return li;
  }

  /**
   * Offer a file to the user.
   * @param {string} name file name
   * @param {string} text contents
   * @param {string} type MIME type
   */
  download(name, text, type) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([text], { type }));
    a.download = name;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }
}
