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
