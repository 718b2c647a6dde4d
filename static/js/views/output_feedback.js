// The output-feedback part of the controllers panel: the sensors a truck
// can carry (with their noise densities), the process noise (ISO 8608 road),
// continuous or discrete time (sample rate, delay, method), the noise seed,
// and the answer of the design: margins beside the full-state LQR, the
// feasibility verdict, and what sampling costs. Every number shown comes
// from the API (POST /api/design/lqg or /api/design/discrete).

import { cell, fmt, labelOf, metricLabel, table } from "../util.js";
import { byId } from "./dom.js";

/**
 * The comparison label of an LQG designed in this fieldset: the kind's label, with the sample
 * rate when it runs on an ECU (e.g. "LQG 200 Hz").
 * @param {{kind: string, sample_rate_hz?: number}|null|undefined} spec a controller spec of the API
 * @returns {string}
 */
export function outputFeedbackLabel(spec) {
  const lqg = labelOf("lqg");
  return spec?.kind === "discrete" ? `${lqg} ${fmt(spec.sample_rate_hz)} Hz` : lqg;
}

/**
 * @typedef {object} OutputFeedbackInputs what the fieldset holds, as typed
 * @property {boolean} on whether an LQG is designed
 * @property {Array<{name: string, density: string}>} sensors the ticked sensors, their densities as typed (blank: default)
 * @property {string} roadClass ISO 8608 class of the process noise
 * @property {string} speed vehicle speed [m/s]
 * @property {string} time "continuous" or "discrete"
 * @property {string} rate sample rate [Hz]
 * @property {string} delay computation delay [samples]
 * @property {string} method "dlqr", "tustin" or "zoh"
 * @property {string} seed sensor-noise seed (blank: no noise)
 */

/** Sensors, noise, timing; the LQG's margins and verdict. */
export class OutputFeedbackView {
  constructor() {
    this.on = byId("ofb-on");
    this.sensorBox = byId("ofb-sensors");
    this.roadClass = byId("ofb-road-class");
    this.speed = byId("ofb-speed");
    this.times = [...byId("ofb").querySelectorAll("input[name=ofb-time]")];
    this.discreteRow = byId("ofb-discrete");
    this.rate = byId("ofb-rate");
    this.delay = byId("ofb-delay");
    this.method = byId("ofb-method");
    this.seed = byId("ofb-seed");
    this.error = byId("ofb-error");
    this.result = byId("ofb-result");
    this.onChange = () => {};
    for (const r of this.times) r.addEventListener("change", () => this.#showTiming());
    this.#showTiming();
  }

  /** @param {() => void} handler called after any change of the inputs */
  bindChange(handler) {
    this.onChange = handler;
    const inputs = [this.on, this.roadClass, this.speed, this.rate, this.delay, this.method, this.seed, ...this.times];
    for (const el of inputs) el.addEventListener("change", handler);
  }

  /**
   * Offer a vehicle's sensors (GET /api/sensors/{vehicle}): a box per sensor, the default set ticked,
   * the density field's placeholder its default with the source in the tooltip.
   * @param {{sensors: Record<string, {unit: string, noise_density: number, source: string,
   *   road_velocity_feedthrough: boolean}>, default: string[]}} catalog
   */
  setCatalog(catalog) {
    const rows = Object.entries(catalog.sensors).map(([name, s]) => {
      const row = document.createElement("div");
      row.className = "row ofb-sensor";
      row.style.justifyContent = "space-between";
      row.style.margin = "2px 0";
      const label = document.createElement("label");
      label.className = "inline";
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.value = name;
      cb.checked = catalog.default.includes(name);
      cb.setAttribute("aria-label", `sensor ${name}`);
      cb.addEventListener("change", () => this.onChange());
      label.append(cb, ` ${name.replaceAll("_", " ")}`);
      const dens = document.createElement("input");
      dens.type = "text";
      dens.style.width = "7em";
      dens.placeholder = fmt(s.noise_density, 3);
      dens.title = `noise density [${s.unit}/√Hz], blank: ${s.source}${
        s.road_velocity_feedthrough ? " (sees the road velocity through the tyre damper)" : ""
      }`;
      dens.setAttribute("aria-label", `noise density of ${name}`);
      dens.dataset.sensor = name;
      dens.addEventListener("change", () => this.onChange());
      row.append(label, dens);
      return row;
    });
    this.sensorBox.replaceChildren(...rows);
  }

  /** @returns {OutputFeedbackInputs} */
  values() {
    const sensors = [...this.sensorBox.querySelectorAll("input[type=checkbox]")]
      .filter((cb) => cb.checked)
      .map((cb) => ({
        name: cb.value,
        density: this.sensorBox.querySelector(`input[data-sensor="${cb.value}"]`).value.trim(),
      }));
    return {
      on: this.on.checked,
      sensors,
      roadClass: this.roadClass.value,
      speed: this.speed.value,
      time: this.times.find((r) => r.checked).value,
      rate: this.rate.value,
      delay: this.delay.value,
      method: this.method.value,
      seed: this.seed.value.trim(),
    };
  }

  /**
   * The controller spec for the API, built on the LQR spec of the panel (null when off).
   * @param {{Q_diag: number[], R: number}} lqr
   * @returns {object|null}
   * @throws {Error} naming the input that is not valid
   */
  spec(lqr) {
    const v = this.values();
    if (!v.on) return null;
    if (!v.sensors.length) throw new Error("choose at least one sensor");
    const sensors = v.sensors.map((s) => {
      if (!s.density) return { name: s.name };
      const d = Number(s.density);
      if (!Number.isFinite(d) || d <= 0) throw new Error(`${s.name}: the noise density must be a number > 0`);
      return { name: s.name, noise_density: d };
    });
    const speed = Number(v.speed);
    if (!Number.isFinite(speed) || speed <= 0.1 || speed > 60) throw new Error("speed must be in (0.1, 60] m/s");
    const spec = { kind: "lqg", Q_diag: lqr.Q_diag, R: lqr.R, sensors, road_class: v.roadClass, speed_m_s: speed };
    if (v.time === "continuous") return spec;
    const rate = Number(v.rate);
    const delay = Number(v.delay);
    if (!Number.isFinite(rate) || rate < 1 || rate > 100000) throw new Error("sample rate must be in [1, 100000] Hz");
    if (!Number.isInteger(delay) || delay < 0 || delay > 20)
      throw new Error("delay must be a whole number of samples, 0-20");
    return { ...spec, kind: "discrete", sample_rate_hz: rate, delay_samples: delay, method: v.method };
  }

  /**
   * The sensor-noise seed of the simulations (null: no noise).
   * @returns {number|null}
   * @throws {Error} when it is not a whole number >= 0
   */
  noiseSeed() {
    const s = this.values().seed;
    if (!s) return null;
    const n = Number(s);
    if (!Number.isInteger(n) || n < 0) throw new Error("noise seed: a whole number >= 0, or blank for no noise");
    return n;
  }

  /**
   * The comparison label of the designed controller.
   * @param {object} spec the spec of {@link spec}
   * @returns {string}
   */
  label(spec) {
    return outputFeedbackLabel(spec);
  }

  /** @param {string|null} msg the problem, or null */
  showError(msg) {
    this.error.textContent = msg || "";
    this.error.hidden = !msg;
  }

  /**
   * The design answer: margins of the LQR and the LQG (and static output feedback), the verdict,
   * and for a discrete design what sampling and the delay cost.
   * @param {object|null} ans the answer of POST /api/design/lqg or /api/design/discrete (null: clear)
   */
  showResult(ans) {
    if (!ans) {
      this.result.replaceChildren();
      return;
    }
    const rows = [this.#marginRow("LQR (full state)", ans.lqr.margins, true)];
    const name = outputFeedbackLabel({ kind: ans.kind, sample_rate_hz: ans.controller.sample_rate_hz });
    rows.push(this.#marginRow(name, ans.margins, ans.stable));
    const sof = ans.static_output_feedback;
    if (sof?.margins) rows.push(this.#marginRow("static u = -F y", sof.margins, sof.stable));
    const box = document.createElement("div");
    box.id = "ofb-margins";
    table(
      box,
      [
        ["loop at the plant input"],
        ["GM up", "gain margin: the smallest factor above 1 that destabilises (∞: none)"],
        ["GM down", "the largest factor below 1 that destabilises"],
        ["PM [deg]", "phase margin"],
        ["delay margin", "extra delay the loop tolerates (samples: exact, for a discrete loop)"],
        ["stable"],
      ],
      rows,
    );
    const verdict = document.createElement("div");
    verdict.id = "ofb-feasibility";
    const f = ans.feasibility;
    verdict.className = f.ok ? "pass" : "fail";
    verdict.textContent = f.ok ? "feasible" : `not feasible: ${f.issues.map((i) => i.message).join("; ")}`;
    const notes = document.createElement("div");
    notes.className = "muted";
    const est = ans.estimator.error_poles;
    const slow =
      est &&
      (ans.estimator.error_poles_time === "discrete"
        ? `|z| ${fmt(Math.hypot(...est[0]), 7)}`
        : `${fmt(est[0][0])} 1/s`);
    notes.textContent = `K = [${ans.K.map((k) => fmt(k)).join(", ")}]; ${ans.controller.n_states} controller states${
      slow ? `; slowest estimator pole ${slow}` : ""
    }`;
    const parts = [box, verdict, notes];
    if (ans.continuous) {
      const deg = document.createElement("div");
      deg.id = "ofb-degradation";
      const drows = Object.entries(ans.continuous.degradation).map(([k, d]) => [
        metricLabel(k),
        fmt(d.continuous),
        fmt(d.discrete),
        d.change_pct === null ? "–" : `${fmt(d.change_pct, 3)} %`,
      ]);
      table(deg, ["step metric", "continuous", name, "change"], drows);
      parts.push(deg);
    }
    this.result.replaceChildren(...parts);
  }

  #marginRow(label, m, stable) {
    const tr = document.createElement("tr");
    const inf = (v, f) => (v === null || v === undefined ? "∞" : f(v));
    const delay =
      m.delay_margin_samples !== null && m.delay_margin_samples !== undefined
        ? `${m.delay_margin_samples} samples`
        : inf(m.delay_margin_s, (v) => `${fmt(v * 1e3)} ms`);
    tr.append(
      cell(label),
      cell(inf(m.gain_margin, (v) => `${fmt(v)} (${fmt(20 * Math.log10(v), 3)} dB)`)),
      cell(m.lower_gain_margin ? fmt(m.lower_gain_margin) : "0"),
      cell(inf(m.phase_margin_deg, (v) => fmt(v))),
      cell(delay),
      cell(stable ? "yes" : "NO", stable ? "pass" : "fail"),
    );
    return tr;
  }

  #showTiming() {
    this.discreteRow.hidden = this.times.find((r) => r.checked).value !== "discrete";
  }
}
