// The Analysis tab: frequency response, sensitivity, Monte Carlo, comfort on
// an ISO 8608 road, actuator saturation. Each study is one API call.

import { ApiError } from "../api.js";
import { colorOf } from "../plots.js";

const $ = (id) => document.getElementById(id);
const CONFIG = { responsive: true, displaylogo: false };

function fmt(v) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (Math.abs(v) < 1e-9) return "0";
  if (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3) return v.toExponential(2);
  return Number(v.toPrecision(4)).toString();
}

function table(el, head, rows) {
  const t = document.createElement("table");
  const tr = document.createElement("tr");
  for (const h of head) {
    const th = document.createElement("th");
    th.textContent = h;
    tr.append(th);
  }
  const thead = document.createElement("thead");
  thead.append(tr);
  const tbody = document.createElement("tbody");
  for (const r of rows) {
    const row = document.createElement("tr");
    for (const c of r) {
      const td = document.createElement("td");
      td.textContent = c;
      row.append(td);
    }
    tbody.append(row);
  }
  t.append(thead, tbody);
  const wrap = document.createElement("div");
  wrap.className = "table-wrap";
  wrap.append(t);
  el.replaceChildren(wrap);
}

function layout(extra) {
  const dark = matchMedia("(prefers-color-scheme: dark)").matches;
  return { paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: "rgba(0,0,0,0)",
    font: { color: dark ? "#e5e8ee" : "#1d2330", size: 12 }, margin: { l: 70, r: 10, t: 30, b: 45 },
    legend: { orientation: "h", y: 1.12 }, ...extra };
}

function numbers(text, name) {
  const v = text.split(/[,\s]+/).filter(Boolean).map(Number);
  if (!v.length || !v.every(Number.isFinite)) throw new Error(`${name}: numbers separated by commas`);
  return v;
}

export class AnalysisView {
  /**
   * @param {import("../api.js").ApiClient} api
   * @param {() => {vehicle: string, params: object, controllers: Record<string, object>}} context
   */
  constructor(api, context) {
    this.api = api;
    this.context = context;
    $("an-freq-run").addEventListener("click", () => this.run("an-freq-run", null, () => this.frequency()));
    $("an-sens-run").addEventListener("click", () => this.run("an-sens-run", "an-sens-error", () => this.sensitivity()));
    $("an-sens-metric").addEventListener("change", () => this.lastSens && this.tornado(this.lastSens));
    $("an-mc-run").addEventListener("click", () => this.run("an-mc-run", "an-mc-error", () => this.montecarlo()));
    $("an-comfort-run").addEventListener("click", () => this.run("an-comfort-run", "an-comfort-error", () => this.comfort()));
    $("an-sat-run").addEventListener("click", () => this.run("an-sat-run", "an-sat-error", () => this.saturation()));
  }

  async run(button, errorId, fn) {
    const b = $(button);
    b.disabled = true;
    const old = b.textContent;
    b.textContent = "running…";
    if (errorId) { $(errorId).hidden = true; }
    try {
      await fn();
    } catch (err) {
      const msg = err instanceof ApiError || err instanceof Error ? err.message : String(err);
      if (errorId) {
        $(errorId).textContent = msg;
        $(errorId).hidden = false;
      } else {
        document.getElementById("banner").textContent = msg;
        document.getElementById("banner").hidden = false;
      }
    } finally {
      b.disabled = false;
      b.textContent = old;
    }
  }

  chosen() {
    const ctx = this.context();
    const kind = $("an-controller").value;
    const c = ctx.controllers[kind];
    if (!c) throw new Error(kind === "ga_lqr" ? "run a GA on this vehicle first" : `no ${kind} design: check its inputs`);
    return { ctx, kind, controller: c };
  }

  async frequency() {
    const ctx = this.context();
    const controllers = {};
    for (const [k, c] of Object.entries(ctx.controllers)) if (k !== "passive") controllers[k] = c;
    const fr = await this.api.analysis("frequency", { vehicle: ctx.vehicle, params: ctx.params, controllers });
    const outs = fr.outputs;
    const data = [];
    const shapes = [];
    const gap = 0.04;
    const h = (1 - gap * (outs.length - 1)) / outs.length;
    const lay = {};
    outs.forEach((o, i) => {
      const k = i === 0 ? "" : String(i + 1);
      const top = 1 - i * (h + gap);
      lay[`yaxis${k}`] = { domain: [top - h, top], type: "log", title: { text: `${o} [${fr.units[o]}]`, font: { size: 10 } } };
      lay[`xaxis${k}`] = { anchor: `y${k}`, type: "log", matches: i ? "x" : undefined, showticklabels: i === outs.length - 1,
        title: i === outs.length - 1 ? { text: "frequency [Hz]" } : undefined };
      for (const [label, c] of Object.entries(fr.controllers)) {
        data.push({ x: fr.frequencies_hz, y: c.magnitude[o], mode: "lines", type: "scatter", name: label,
          legendgroup: label, showlegend: i === 0, line: { color: colorOf(label) }, xaxis: `x${k}`, yaxis: `y${k}` });
      }
    });
    for (const [label, c] of Object.entries(fr.controllers)) {
      for (const m of c.modes) {
        if (m.frequency_hz < fr.frequencies_hz[0] || m.frequency_hz > fr.frequencies_hz[fr.frequencies_hz.length - 1]) continue;
        shapes.push({ type: "line", xref: "x", yref: "paper", x0: m.frequency_hz, x1: m.frequency_hz, y0: 0, y1: 1,
          line: { dash: "dot", width: 1, color: colorOf(label) } });
      }
    }
    $("plot-freq").style.height = "560px"; // the div sizes the plot (responsive)
    Plotly.react($("plot-freq"), data, layout({ ...lay, shapes }), CONFIG);
  }

  async sensitivity() {
    const { ctx, controller } = this.chosen();
    const changes = numbers($("an-sens-changes").value, "changes");
    const s = await this.api.analysis("sensitivity", { vehicle: ctx.vehicle, params: ctx.params, controller,
      settings: { changes_pct: changes } });
    this.lastSens = s;
    this.tornado(s);
  }

  tornado(s) {
    const metric = $("an-sens-metric").value;
    const bars = [...(s.tornado[metric] || [])].reverse();
    const names = bars.map((b) => b.parameter);
    const data = [
      { type: "bar", orientation: "h", y: names, x: bars.map((b) => b.low_change), name: "lower", marker: { color: "#1f6feb" },
        text: bars.map((b) => (b.low_at_pct === null ? "" : `${b.low_at_pct} %`)), hovertemplate: "%{y}: %{x:.4g} at %{text}<extra></extra>" },
      { type: "bar", orientation: "h", y: names, x: bars.map((b) => b.high_change), name: "higher", marker: { color: "#cf222e" },
        text: bars.map((b) => (b.high_at_pct === null ? "" : `${b.high_at_pct} %`)), hovertemplate: "%{y}: %{x:.4g} at %{text}<extra></extra>" },
    ];
    $("plot-tornado").style.height = `${Math.max(300, 22 * bars.length + 90)}px`;
    Plotly.react($("plot-tornado"), data, layout({ barmode: "overlay", margin: { l: 190, r: 10, t: 30, b: 45 },
      xaxis: { title: { text: `change of ${s.metric_labels[metric] || metric} from nominal ${fmt(s.nominal[metric])}` } } }), CONFIG);
  }

  async montecarlo() {
    const { ctx, controller } = this.chosen();
    const n = Number($("an-mc-n").value);
    const seed = Number($("an-mc-seed").value);
    const m = await this.api.analysis("montecarlo", { vehicle: ctx.vehicle, params: ctx.params, controller,
      uncertainty: { n_samples: n, seed } });
    $("an-mc-summary").textContent = `${m.n_stable} of ${m.n_samples} closed loops stable (${fmt(100 * m.fraction_stable)} %)`;
    const keys = Object.keys(m.stats);
    const data = keys.map((k, i) => {
      const st = m.stats[k];
      return { type: "box", name: k, x: [k], q1: [st.p05], median: [st.median], q3: [st.p95],
        lowerfence: [st.min], upperfence: [st.max], nominal: m.nominal[k], xaxis: `x${i ? i + 1 : ""}`, yaxis: `y${i ? i + 1 : ""}` };
    });
    const lay = { grid: { rows: 1, columns: keys.length, pattern: "independent" }, showlegend: false };
    Plotly.react($("plot-mc"), data, layout(lay), CONFIG);
    table($("an-mc-table"), ["metric", "nominal", "median", "5th pct", "95th pct", "min", "max"],
      keys.map((k) => [m.metric_labels[k] || k, fmt(m.nominal[k]), fmt(m.stats[k].median), fmt(m.stats[k].p05),
        fmt(m.stats[k].p95), fmt(m.stats[k].min), fmt(m.stats[k].max)]));
  }

  async comfort() {
    const ctx = this.context();
    const road = { road_class: $("an-road-class").value, speed_m_s: Number($("an-road-speed").value),
      length_m: Number($("an-road-length").value), seed: Number($("an-road-seed").value) };
    const kinds = ["passive", $("an-controller").value].filter((k, i, a) => a.indexOf(k) === i && ctx.controllers[k]);
    const res = await Promise.all(kinds.map((k) => this.api.analysis("comfort", { vehicle: ctx.vehicle, params: ctx.params,
      controller: ctx.controllers[k], iso_road: road }).then((r) => ({ k, r }))));
    const data = [{ x: res[0].r.t, y: res[0].r.road, type: "scattergl", mode: "lines", name: "road under the front axle [m]",
      line: { color: "#8b949e", width: 1 }, yaxis: "y2" }];
    for (const { k, r } of res) {
      data.push({ x: r.t, y: r.a_w, type: "scattergl", mode: "lines", name: `${k}: a_w (Wk)`, line: { color: colorOf(k), width: 1.2 } });
    }
    Plotly.react($("plot-comfort"), data, layout({ xaxis: { title: { text: "time [s]" } },
      yaxis: { title: { text: "weighted accel. a_w [m/s²]" }, domain: [0, 0.62] },
      yaxis2: { title: { text: "road [m]" }, domain: [0.7, 1] } }), CONFIG);
    table($("an-comfort-table"), ["model", "a_w (Wk) [m/s²]", "plain RMS [m/s²]", "VDV [m/s^1.75]", "MTVV [m/s²]", "crest factor", "ISO 2631 band"],
      res.map(({ k, r }) => {
        const c = r.comfort;
        return [k, fmt(c.weighted_rms_m_s2), fmt(c.rms_m_s2), fmt(c.vdv_m_s1_75), fmt(c.mtvv_m_s2), fmt(c.crest_factor), c.band_labels.join(" / ")];
      }));
  }

  async saturation() {
    const { ctx, controller } = this.chosen();
    const limit = Number($("an-sat-limit").value);
    if (!Number.isFinite(limit) || limit <= 0) throw new Error("limit must be a force > 0 N");
    const s = await this.api.analysis("saturation", { vehicle: ctx.vehicle, params: ctx.params, controller, force_limit_n: limit });
    const keys = Object.keys(s.linear);
    const rows = keys.map((k) => [s.labels[k] || k, fmt(s.linear[k]), fmt(s.limited[k]), s.change_pct[k] === null ? "–" : `${fmt(s.change_pct[k])} %`]);
    rows.push(["time saturated [% of the horizon]", "0", fmt(100 * s.fraction_saturated), ""]);
    table($("an-sat-table"), ["metric", "linear", `limited to ${fmt(limit)} N`, "change"], rows);
  }
}
