// The view's state in the URL, and only here: `#s=` holds what is on screen
// (base64url-encoded JSON: no code, no eval) and is rewritten after every
// change, `#design=<id>` is an incoming link to a saved design (the page
// turns it into `#s=` once the design is on screen).

/**
 * Encode a state object for the URL.
 * @param {object} obj
 * @returns {string} base64url without padding
 */
export function encodeState(obj) {
  const bytes = new TextEncoder().encode(JSON.stringify(obj));
  let bin = "";
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

/**
 * Decode what {@link encodeState} wrote.
 * @param {string} text
 * @returns {object}
 * @throws {Error} when the text is not an encoded object
 */
export function decodeState(text) {
  const b64 = text.replace(/-/g, "+").replace(/_/g, "/");
  const bin = atob(b64 + "===".slice((b64.length + 3) % 4));
  const bytes = Uint8Array.from(bin, (c) => c.charCodeAt(0));
  const obj = JSON.parse(new TextDecoder().decode(bytes));
  if (typeof obj !== "object" || obj === null) throw new Error("not a state");
  return obj;
}

/**
 * @typedef {object} ScreenState what the URL keeps of the screen (missing parts are undefined)
 * @property {string} [vehicle]
 * @property {Record<string, number>} [params] parameter overrides of the vehicle
 * @property {Record<string, number>} [specs]
 * @property {string} [fsfbMode] "paper", "specs" or "typed"
 * @property {string} [fsfbMethod] from specs: "meet_specs" or "formula"
 * @property {string} [poles] the typed poles as text
 * @property {string} [q] the LQR Q diagonal as text
 * @property {string} [r] the LQR R as text
 * @property {string[]} [gaRuns] the finished GA runs' job ids (their curves and the GA-LQR come back)
 * @property {string[]} [compare] saved design ids in the comparison
 * @property {string} [tab] the tab on screen
 * @property {Record<string, number>} [ga] the GA panel's settings (population, generations, seed, ...)
 */

/** Tab names older links may hold, and the tab each is now. */
const TAB_ALIASES = new Map([["tradeoff", "pareto"]]);

const str = (v) => (typeof v === "string" ? v : undefined);
const obj = (v) => (v && typeof v === "object" && !Array.isArray(v) ? v : undefined);
const strs = (v) => (Array.isArray(v) ? v.filter((x) => typeof x === "string") : undefined);

/** The URL's hash: reads and writes the screen state and design links. */
export class UrlState {
  /**
   * @param {Location} [loc]
   * @param {History} [hist]
   */
  constructor(loc = location, hist = history) {
    this.loc = loc;
    this.hist = hist;
  }

  /**
   * What the URL asks for.
   * @returns {{design?: string, state?: ScreenState, unreadable?: boolean}}
   *   a design id, a screen state, `unreadable` for a corrupt `#s=`, or nothing
   */
  read() {
    const h = this.loc.hash;
    if (h.startsWith("#design=")) return { design: decodeURIComponent(h.slice(8)) };
    if (!h.startsWith("#s=")) return {};
    let st;
    try {
      st = decodeState(h.slice(3));
    } catch {
      return { unreadable: true };
    }
    return {
      state: {
        vehicle: str(st.v),
        params: obj(st.p),
        specs: obj(st.s),
        fsfbMode: str(st.m),
        fsfbMethod: str(st.fm),
        poles: str(st.poles),
        q: str(st.q),
        r: str(st.r),
        // older links kept one job per vehicle ({vehicle: id}): those are runs too
        gaRuns: strs(st.gr) ?? strs(Object.values(obj(st.ga) || {})),
        compare: strs(st.c),
        tab: TAB_ALIASES.get(st.t) ?? str(st.t),
        ga: obj(st.g),
      },
    };
  }

  /**
   * Keep the screen in the URL (a `#design=` link is replaced too: later edits must survive a reload).
   * @param {ScreenState} s
   */
  write(s) {
    const st = {
      v: s.vehicle,
      p: s.params,
      s: s.specs,
      m: s.fsfbMode,
      fm: s.fsfbMethod,
      poles: s.poles,
      q: s.q,
      r: s.r,
      gr: s.gaRuns,
      c: s.compare,
      t: s.tab,
      g: s.ga,
    };
    this.hist.replaceState(null, "", `#s=${encodeState(st)}`);
  }
}
