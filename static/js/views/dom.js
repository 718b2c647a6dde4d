// Element lookup for the views: the only place that reads the page by id.

/**
 * The element with this id.
 * @param {string} id
 * @returns {HTMLElement}
 * @throws {Error} when the page has no such element (a view and index.html disagree)
 */
export function byId(id) {
  const el = document.getElementById(id);
  if (!el) throw new Error(`the page has no #${id}`);
  return el;
}

/**
 * Mark what shows a result as out of date (dimmed, aria-busy) until its new answer arrives,
 * or as current again.
 * @param {HTMLElement[]} els
 * @param {boolean} stale
 */
export function markStale(els, stale) {
  for (const el of els) {
    el.classList.toggle("stale", stale);
    if (stale) el.setAttribute("aria-busy", "true");
    else el.removeAttribute("aria-busy");
  }
}

/**
 * Fill a select with one option per controller kind: its key as the value, its description as the tooltip.
 * @param {HTMLSelectElement} select
 * @param {import("../util.js").ControllerKind[]} kinds in the order to offer them
 * @param {(kind: import("../util.js").ControllerKind) => string} [text] the option's text (default: the label)
 */
export function kindOptions(select, kinds, text = (k) => k.label) {
  select.replaceChildren(
    ...kinds.map((k) => {
      const opt = document.createElement("option");
      opt.value = k.key;
      opt.textContent = text(k);
      opt.title = k.description;
      return opt;
    }),
  );
}
