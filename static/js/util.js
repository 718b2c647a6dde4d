// Shared helpers of the dashboard, in one place: number formatting, input
// parsing, the plot theme and colours, and the table builder. No API calls
// and no element lookups; the only state is what the API said at start (the
// metric registry and the controller kinds: their labels, colours, families).

/** @type {Record<string, {label: string, unit: string, description: string}>} */
let METRICS = {};

/**
 * Keep the engine's metric registry (GET /api/metrics): labels and units come from it.
 * @param {Record<string, {label: string, unit: string, description: string}>} registry
 */
export function setMetrics(registry) {
  METRICS = registry || {};
}

/**
 * A metric's label with its unit, e.g. "a_w (Wk) [m/s²]" (the key itself if unknown).
 * @param {string} key a metric key such as "body_accel_wk_rms_m_s2"
 * @returns {string}
 */
export function metricLabel(key) {
  const m = METRICS[key];
  if (!m) return key;
  return m.unit && m.unit !== "-" ? `${m.label} [${m.unit}]` : m.label;
}

/**
 * A metric's unit ("-" when it has none, "" when unknown).
 * @param {string} key
 * @returns {string}
 */
export function metricUnit(key) {
  return METRICS[key]?.unit ?? "";
}

/**
 * What a metric is, for a tooltip.
 * @param {string} key
 * @returns {string}
 */
export function metricDescription(key) {
  return METRICS[key]?.description ?? key;
}

/** Feasibility issues that make a design's curves meaningless for scaling a plot. */
const SEVERE = new Set(["unstable", "ill_conditioned", "force_limit"]);

/**
 * Whether a design may set a plot's axis range: its verdict has no instability, no
 * ill-conditioned gain and no force beyond the limit (a tyre lift-off is reported,
 * but on the paper's bump road even the passive truck has one).
 * @param {{ok: boolean, issues: Array<{code: string}>}|undefined|null} feasibility
 * @returns {boolean}
 */
export function scalesPlots(feasibility) {
  if (!feasibility) return true;
  return !feasibility.issues.some((i) => SEVERE.has(i.code));
}

/**
 * @typedef {object} ControllerKind one controller kind, as GET /api/controller-kinds lists it
 * @property {string} key the `kind` of its spec in the API, e.g. "lqr"
 * @property {string} label its name on the page, e.g. "LQR"
 * @property {string} colour its line colour (CSS hex)
 * @property {"state_feedback"|"output_feedback"} family whether it reads the whole state or only sensors
 * @property {string} description one line for a tooltip
 */

/** @type {ControllerKind[]} every controller kind, in the order the page lists them */
let KINDS = [];
/** @type {Map<string, ControllerKind>} */
let KIND_BY_KEY = new Map();

/**
 * Keep the API's controller kinds (GET /api/controller-kinds): every label, colour, family and
 * list of kinds on the page comes from them.
 * @param {ControllerKind[]} kinds
 */
export function setControllerKinds(kinds) {
  KINDS = [...(kinds || [])];
  KIND_BY_KEY = new Map(KINDS.map((k) => [k.key, k]));
}

/**
 * The controller kinds in page order, all of them or those of one family.
 * @param {"state_feedback"|"output_feedback"} [family]
 * @returns {ControllerKind[]}
 */
export function controllerKinds(family) {
  return family ? KINDS.filter((k) => k.family === family) : [...KINDS];
}

/**
 * Whether a controller spec's kind reads only sensors (LQG, static output feedback, discrete LQG).
 * @param {string|undefined} kind
 * @returns {boolean}
 */
export function isOutputFeedback(kind) {
  return KIND_BY_KEY.get(kind)?.family === "output_feedback";
}

/**
 * The display name of a controller kind.
 * @param {string} kind e.g. "fsfb"
 * @returns {string} e.g. "FSFB" (the kind itself when it has no label)
 */
export function labelOf(kind) {
  return KIND_BY_KEY.get(kind)?.label || kind;
}

/**
 * A number for a table: `digits` significant digits, an exponent when very large or small, "–" when missing.
 * @param {number|null|undefined} v
 * @param {number} [digits]
 * @returns {string}
 */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (Math.abs(v) < 1e-9) return "0";
  if (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3) return v.toExponential(2);
  return Number(v.toPrecision(digits)).toString();
}

/**
 * Numbers separated by commas or blanks.
 * @param {string} text
 * @param {string} name what the list is, for the error message
 * @returns {number[]}
 * @throws {Error} when the list is empty or holds something that is not a finite number
 */
export function parseNumbers(text, name) {
  const vals = text
    .split(/[,\s]+/)
    .filter(Boolean)
    .map(Number);
  if (!vals.length || !vals.every(Number.isFinite)) throw new Error(`${name}: write numbers separated by commas`);
  return vals;
}

/**
 * The length of a number list, 0 when it cannot be read.
 * @param {string} text
 * @returns {number}
 */
export function countNumbers(text) {
  try {
    return parseNumbers(text, "").length;
  } catch {
    return 0;
  }
}

/**
 * Poles typed one "re, im" per line (blank lines skipped).
 * @param {string} text
 * @returns {Array<[number, number]>}
 * @throws {Error} naming the first line that is not two numbers
 */
export function parsePoles(text) {
  const poles = [];
  for (const [n, line] of text.split("\n").entries()) {
    const t = line.trim();
    if (!t) continue;
    const parts = t
      .split(/[,\s]+/)
      .filter(Boolean)
      .map(Number);
    if (parts.length !== 2 || !parts.every(Number.isFinite)) {
      throw new Error(`line ${n + 1}: write "re, im" (two numbers)`);
    }
    poles.push(parts);
  }
  return poles;
}

// --- theme ------------------------------------------------------------------

/** The line colour of what is not a controller kind of the API (e.g. a point picked on the Pareto front). */
const OTHER_COLOR = "#0a7ea4";

/** Colours of the GA runs, in the order the runs start. */
export const RUN_COLORS = ["#1f6feb", "#cf222e", "#1a7f37", "#bf8700", "#8250df", "#0a7ea4"];

/** The colour of the spec overlays' lines and labels. */
export const SPEC_COLOR = "#cf222e";

/**
 * The line colour of a controller kind.
 * @param {string} kind
 * @returns {string} a CSS colour
 */
export function colorOf(kind) {
  return KIND_BY_KEY.get(kind)?.colour || OTHER_COLOR;
}

/** The dashes and pole markers of saved designs, in the order they are listed (live designs: solid, "x"). */
const SAVED_DASHES = ["dash", "dashdot", "longdash", "longdashdot", "5px,2px,1px,2px"];
const SAVED_SYMBOLS = ["triangle-up", "star", "cross", "square", "pentagon"];

/**
 * How a design's curves and markers look: the kind's colour; a saved design is dashed and
 * carries a marker of its own, so it never hides under its live counterpart.
 * @param {{kind: string, label: string, saved?: boolean}} entry
 * @param {number} savedIndex its position among the saved designs shown (ignored when live)
 * @returns {{color: string, dash: string, symbol: string, saved: boolean}}
 */
export function styleOf(entry, savedIndex = 0) {
  const saved = Boolean(entry.saved) || entry.label.startsWith("saved: ");
  if (!saved) return { color: colorOf(entry.kind), dash: "solid", symbol: "x", saved };
  const i = savedIndex % SAVED_DASHES.length;
  return { color: colorOf(entry.kind), dash: SAVED_DASHES[i], symbol: SAVED_SYMBOLS[i], saved };
}

/**
 * Plot colours for the current colour scheme (light or dark).
 * @returns {{paper_bgcolor: string, plot_bgcolor: string, font: {color: string, size: number}, gridcolor: string,
 *   forbid: string, spec: string, labelbg: string, muted: string}}
 */
export function theme() {
  const dark = matchMedia("(prefers-color-scheme: dark)").matches;
  return {
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "rgba(0,0,0,0)",
    font: { color: dark ? "#e5e8ee" : "#1d2330", size: 12 },
    gridcolor: dark ? "#2d3440" : "#e3e6eb",
    forbid: dark ? "rgba(248,81,73,0.13)" : "rgba(207,34,46,0.09)",
    // the spec overlays' lines and labels: a lighter red on dark, on a backdrop of the page's colour
    spec: dark ? "#ff7b72" : SPEC_COLOR,
    labelbg: dark ? "rgba(13,17,23,0.75)" : "rgba(255,255,255,0.75)",
    muted: dark ? "#8b949e" : "#656d76",
  };
}

// --- tables -----------------------------------------------------------------

/**
 * A table cell with plain text (never HTML).
 * @param {string} text
 * @param {string} [cls] class, e.g. "pass" or "fail"
 * @param {string} [title] tooltip
 * @returns {HTMLTableCellElement}
 */
export function cell(text, cls, title) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  if (title) td.title = title;
  return td;
}

/**
 * Replace the children of `el` with a scrolling table.
 * @param {HTMLElement} el
 * @param {Array<string|[string, string?]>} head column titles, or [title, tooltip]
 * @param {Array<HTMLTableRowElement|Array<string|HTMLTableCellElement>>} rows rows, or their cells
 */
export function table(el, head, rows) {
  const wrap = document.createElement("div");
  wrap.className = "table-wrap";
  const t = document.createElement("table");
  const thead = document.createElement("thead");
  const tr = document.createElement("tr");
  for (const h of head) {
    const [text, title] = Array.isArray(h) ? h : [h];
    const th = document.createElement("th");
    th.textContent = text;
    if (title) th.title = title;
    tr.append(th);
  }
  thead.append(tr);
  const tbody = document.createElement("tbody");
  for (const r of rows) {
    if (!Array.isArray(r)) {
      tbody.append(r);
      continue;
    }
    const row = document.createElement("tr");
    for (const c of r) row.append(typeof c === "string" ? cell(c) : c);
    tbody.append(row);
  }
  t.append(thead, tbody);
  wrap.append(t);
  // a table wider than its panel scrolls inside it: say so, and keep the first column in view
  const hint = document.createElement("div");
  hint.className = "table-hint muted";
  hint.textContent = "more columns: scroll the table sideways →";
  hint.hidden = true;
  const check = () => {
    const scrolls = wrap.scrollWidth > wrap.clientWidth + 1;
    wrap.classList.toggle("scrolls", scrolls);
    hint.hidden = !scrolls || wrap.scrollLeft + wrap.clientWidth >= wrap.scrollWidth - 1;
  };
  wrap.addEventListener("scroll", check, { passive: true });
  if (typeof ResizeObserver !== "undefined") new ResizeObserver(check).observe(wrap);
  el.replaceChildren(wrap, hint);
  check();
}
