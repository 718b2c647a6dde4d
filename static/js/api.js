// One API client: every endpoint the dashboard uses, one error path.

/** An error answer of the API, with the server's message and details. */
export class ApiError extends Error {
  /**
   * @param {number} status HTTP status (0 when the server could not be reached)
   * @param {string} message readable message from the server
   * @param {Array<{loc: Array<string|number>, msg: string}>} details field errors
   */
  constructor(status, message, details = []) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.details = details;
  }

  /** The field names the server complained about (last element of each loc). */
  fields() {
    return this.details.map((d) => String(d.loc[d.loc.length - 1]));
  }
}

const TOKEN_KEY = "studio-token";

/** Token for a server that requires one (asked once, kept for the session). */
export function authToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}

export class ApiClient {
  constructor(base = "") {
    this.base = base;
    this.pending = 0;
    /** @type {(busy: boolean) => void} */
    this.onBusy = () => {};
  }

  async request(method, path, body) {
    const headers = { "content-type": "application/json" };
    const token = authToken();
    if (token) headers.authorization = `Bearer ${token}`;
    this.pending += 1;
    this.onBusy(true);
    let res;
    try {
      res = await fetch(this.base + path, {
        method,
        headers,
        body: body === undefined ? undefined : JSON.stringify(body),
      });
    } catch (err) {
      throw new ApiError(0, `cannot reach the server (${err.message})`);
    } finally {
      this.pending -= 1;
      this.onBusy(this.pending > 0);
    }
    if (res.status === 401 && !this._asked) {
      this._asked = true;
      const t = window.prompt("This server needs an access token:");
      if (t) {
        sessionStorage.setItem(TOKEN_KEY, t);
        return this.request(method, path, body);
      }
    }
    if (res.status === 204) return null;
    let data = null;
    const text = await res.text();
    try {
      data = text ? JSON.parse(text) : null;
    } catch {
      data = null;
    }
    if (!res.ok) {
      const e = data && data.error;
      throw new ApiError(
        res.status,
        e ? e.message : `HTTP ${res.status} ${res.statusText}`,
        (e && e.details) || [],
      );
    }
    return data;
  }

  presets() { return this.request("GET", "/api/presets"); }
  model(vehicle, params) { return this.request("POST", `/api/models/${vehicle}`, { params }); }
  place(body) { return this.request("POST", "/api/design/place", body); }
  lqr(body) { return this.request("POST", "/api/design/lqr", body); }
  simulate(body) { return this.request("POST", "/api/simulate", body); }
  startJob(config) { return this.request("POST", "/api/ga/jobs", config); }
  job(id) { return this.request("GET", `/api/ga/jobs/${encodeURIComponent(id)}`); }
  cancelJob(id) { return this.request("POST", `/api/ga/jobs/${encodeURIComponent(id)}/cancel`); }
  designs() { return this.request("GET", "/api/designs?limit=200"); }
  design(id) { return this.request("GET", `/api/designs/${encodeURIComponent(id)}`); }
  saveDesign(body) { return this.request("POST", "/api/designs", body); }
  analysis(kind, body) { return this.request("POST", `/api/analysis/${kind}`, body); }
  deleteDesign(id) { return this.request("DELETE", `/api/designs/${encodeURIComponent(id)}`); }
}
