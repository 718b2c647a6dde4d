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

/** The client of the service's JSON API: one method per endpoint; errors are thrown as {@link ApiError}. */
export class ApiClient {
  /** @param {string} [base] URL prefix of the API (same origin by default) */
  constructor(base = "") {
    this.base = base;
    this.pending = 0;
    /** @type {(busy: boolean) => void} */
    this.onBusy = () => {};
    /** Fields every simulation request gets unless it sets them itself. */
    this.simulateDefaults = {};
  }

  /**
   * One request: JSON in and out, the token when the server asked for one, the busy count.
   * @param {string} method
   * @param {string} path
   * @param {object} [body]
   * @returns {Promise<any>} the decoded answer (null for 204)
   * @throws {ApiError} for an error answer or an unreachable server
   */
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
      const e = data?.error;
      throw new ApiError(res.status, e ? e.message : `HTTP ${res.status} ${res.statusText}`, e?.details || []);
    }
    return data;
  }

  /** GET /api/metrics: every metric's key, label, unit and description. */
  metrics() {
    return this.request("GET", "/api/metrics");
  }

  /**
   * GET /api/controller-kinds: every controller kind (key, label, colour, family, description) in page order.
   * @returns {Promise<{kinds: import("./util.js").ControllerKind[]}>}
   */
  controllerKinds() {
    return this.request("GET", "/api/controller-kinds");
  }

  /** GET /api/presets: parameter sets, fields with units and limits, state names. */
  presets() {
    return this.request("GET", "/api/presets");
  }

  /** POST /api/models/{vehicle}: matrices, names, open-loop poles of the model. */
  model(vehicle, params) {
    return this.request("POST", `/api/models/${vehicle}`, { params });
  }

  /** POST /api/design/place: FSFB by pole placement. */
  place(body) {
    return this.request("POST", "/api/design/place", body);
  }

  /** POST /api/design/pole-zero: poles, zeros of road -> each output, and the specs' region. */
  poleZero(body) {
    return this.request("POST", "/api/design/pole-zero", body);
  }

  /** POST /api/design/lqr: an LQR design. */
  lqr(body) {
    return this.request("POST", "/api/design/lqr", body);
  }

  /** POST /api/simulate: one controller on one scenario; samples and metrics. */
  simulate(body) {
    // the client's defaults (main.js: max_points for the plots) first; the body may override them
    return this.request("POST", "/api/simulate", { ...this.simulateDefaults, ...body });
  }

  /** POST /api/ga/jobs: start a GA-LQR run. */
  startJob(config) {
    return this.request("POST", "/api/ga/jobs", config);
  }

  /** GET /api/ga/jobs/{id}: a run's status and result. */
  job(id) {
    return this.request("GET", `/api/ga/jobs/${encodeURIComponent(id)}`);
  }

  /** POST /api/ga/jobs/{id}/cancel: stop a run between generations. */
  cancelJob(id) {
    return this.request("POST", `/api/ga/jobs/${encodeURIComponent(id)}/cancel`);
  }

  /** GET /api/designs: the saved designs (first 200). */
  designs() {
    return this.request("GET", "/api/designs?limit=200");
  }

  /** GET /api/designs/{id}: one saved design. */
  design(id) {
    return this.request("GET", `/api/designs/${encodeURIComponent(id)}`);
  }

  /** POST /api/designs: save a design. */
  saveDesign(body) {
    return this.request("POST", "/api/designs", body);
  }

  /** POST /api/analysis/{kind}: one study (frequency, sensitivity, montecarlo, comfort, saturation). */
  analysis(kind, body) {
    return this.request("POST", `/api/analysis/${kind}`, body);
  }

  /** DELETE /api/designs/{id}. */
  deleteDesign(id) {
    return this.request("DELETE", `/api/designs/${encodeURIComponent(id)}`);
  }

  /** GET /api/pareto/options: objectives, named scenarios, step specs, defaults of a multi-objective run. */
  paretoOptions() {
    return this.request("GET", "/api/pareto/options");
  }

  /** POST /api/pareto/jobs: start a multi-objective (NSGA-II) run; follow it on the job stream. */
  startPareto(config) {
    return this.request("POST", "/api/pareto/jobs", config);
  }

  /** POST /api/pareto/evaluate: designs measured on a run's objectives and constraints. */
  paretoEvaluate(body) {
    return this.request("POST", "/api/pareto/evaluate", body);
  }

  /** GET /api/sensors/{vehicle}: the sensors a truck can carry, default set, noise defaults. */
  sensors(vehicle) {
    return this.request("GET", `/api/sensors/${vehicle}`);
  }

  /**
   * POST /api/design/lqg or /api/design/discrete: an output-feedback design with its margins and verdict.
   * @param {"lqg"|"discrete"} kind
   * @param {object} body
   */
  designOutputFeedback(kind, body) {
    return this.request("POST", `/api/design/${kind === "discrete" ? "discrete" : "lqg"}`, body);
  }

  /** POST /api/design/margins: margins at the plant input, Bode and Nyquist data, per controller. */
  margins(body) {
    return this.request("POST", "/api/design/margins", body);
  }

  /**
   * GET /api/designs/{id}/export: a saved design as python, matlab, c or json files.
   * @param {string} id
   * @param {"python"|"matlab"|"c"|"json"} format
   */
  exportDesign(id, format) {
    return this.request("GET", `/api/designs/${encodeURIComponent(id)}/export?format=${format}`);
  }
}
