// Every Plotly call of the dashboard: data and layout from API answers, then
// Plotly.react (or extendTraces for a growing GA run). Nothing here computes
// physics: curves are the API's samples; the requirement overlays are drawn
// from the specs the user typed.

import { colorOf, fmt, labelOf, metricLabel, SPEC_COLOR, scalesPlots, styleOf, theme } from "./util.js";

const CONFIG = { responsive: true, displaylogo: false, toImageButtonOptions: { format: "png", scale: 2 } };

function axes(n, th, titles) {
  const layout = {};
  const gap = 0.03;
  const h = (1 - gap * (n - 1)) / n;
  titles.forEach((title, i) => {
    const k = i === 0 ? "" : String(i + 1);
    const top = 1 - i * (h + gap);
    layout[`yaxis${k}`] = {
      domain: [top - h, top],
      title: { text: title, font: { size: 11 } },
      gridcolor: th.gridcolor,
      zeroline: false,
    };
    layout[`xaxis${k}`] = {
      anchor: `y${k}`,
      matches: i === 0 ? undefined : "x",
      showticklabels: i === n - 1,
      gridcolor: th.gridcolor,
    };
  });
  layout[`xaxis${n === 1 ? "" : n}`].title = { text: "time [s]" };
  return layout;
}

/**
 * The look of each design of a comparison, saved designs numbered in their order.
 * @param {Array<{kind: string, label: string, saved?: boolean}>} entries
 */
function savedStyles(entries) {
  let n = 0;
  return entries.map((e) => {
    const st = styleOf(e, n);
    if (st.saved) n += 1;
    return st;
  });
}

/**
 * Whether a plot is phone-narrow (a plot drawn in a hidden tab has no width yet: the window's then).
 * @param {HTMLElement} el
 */
function narrowPlot(el) {
  return (el.clientWidth || window.innerWidth) < 600;
}

/**
 * Step responses of several controllers, with the spec overlays.
 * @param {HTMLElement} el
 * @param {Array<{kind: string, label: string, sim: object}>} results
 * @param {{overshoot_pct: number, settling_time_s: number, working_space_m: number}} specs
 * @param {number} amplitude road step height [m]
 */
export function plotStep(el, results, specs, amplitude, allInRange = false) {
  const th = theme();
  const rows = [
    ["body_position", "body position [m]"],
    ["body_acceleration", "body accel. [m/s²]"],
    ["working_space", "working space [m]"],
    ["actuator_force", "force [N]"],
  ];
  const data = [];
  const styles = savedStyles(results);
  results.forEach((r, j) => {
    const ok = scalesPlots(r.sim.feasibility);
    const name = ok ? r.label : `${r.label} (infeasible)`;
    const st = styles[j];
    rows.forEach(([output], i) => {
      const k = i === 0 ? "" : String(i + 1);
      data.push({
        x: r.sim.t,
        y: r.sim.outputs[output],
        type: "scattergl",
        mode: "lines",
        name,
        legendgroup: r.label,
        showlegend: i === 0,
        opacity: ok ? 1 : 0.55,
        line: { color: st.color, width: st.saved ? 2 : 1.6, dash: st.saved ? st.dash : ok ? "solid" : "dot" },
        xaxis: `x${k}`,
        yaxis: `y${k}`,
        hovertemplate: `${r.label}: %{y:.4g}<extra></extra>`,
      });
    });
  });
  const tEnd = results.length ? results[0].sim.t[results[0].sim.t.length - 1] : 5;
  const h = amplitude;
  const top = h * (1 + specs.overshoot_pct / 100);
  const big = Math.abs(h) * 10;
  const shapes = [
    // forbidden: above the overshoot bound
    {
      type: "rect",
      xref: "x",
      yref: "y",
      x0: 0,
      x1: tEnd,
      y0: top,
      y1: top + big,
      fillcolor: th.forbid,
      line: { width: 0 },
      layer: "below",
    },
    // forbidden after Ts: outside the 2 % band around the step height
    {
      type: "rect",
      xref: "x",
      yref: "y",
      x0: specs.settling_time_s,
      x1: tEnd,
      y0: h * 1.02,
      y1: top,
      fillcolor: th.forbid,
      line: { width: 0 },
      layer: "below",
    },
    {
      type: "rect",
      xref: "x",
      yref: "y",
      x0: specs.settling_time_s,
      x1: tEnd,
      y0: h * 0.98 - big,
      y1: h * 0.98,
      fillcolor: th.forbid,
      line: { width: 0 },
      layer: "below",
    },
    {
      type: "line",
      xref: "x",
      yref: "y",
      x0: specs.settling_time_s,
      x1: specs.settling_time_s,
      y0: 0,
      y1: top,
      line: { dash: "dot", width: 1, color: th.spec },
    },
  ];
  const layout = {
    ...axes(
      4,
      th,
      rows.map((r) => r[1]),
    ),
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    // on a phone the legend wraps to two lines: room above the first plot, anchored at its foot
    margin: { l: 70, r: 10, t: narrowPlot(el) ? 60 : 30, b: 40 },
    legend: { orientation: "h", y: 1.02, yanchor: "bottom" },
    shapes,
    annotations: [
      {
        xref: "x",
        yref: "y",
        x: tEnd,
        y: top,
        xanchor: "right",
        yanchor: "bottom",
        showarrow: false,
        text: `Mp ${specs.overshoot_pct} %, Ts ${specs.settling_time_s} s`,
        font: { size: 10, color: th.spec },
        bgcolor: th.labelbg,
      },
    ],
  };
  // the axes scale to the feasible designs (all of them with allInRange)
  const scaled = results.filter((r) => allInRange || scalesPlots(r.sim.feasibility));
  rows.forEach(([output], i) => {
    const ys = scaled.flatMap((r) => {
      const y = r.sim.outputs[output] || [];
      return y.length ? [Math.min(...y), Math.max(...y)] : [];
    });
    if (!ys.length) return;
    const lo = Math.min(0, ...ys);
    const hi = Math.max(i === 0 ? top : 0, ...ys);
    const pad = hi > lo ? hi - lo : 1;
    layout[i === 0 ? "yaxis" : `yaxis${i + 1}`].range = [lo - 0.05 * pad, hi + 0.08 * pad];
  });
  return Plotly.react(el, data, layout, CONFIG);
}

/** Log-polar coordinates of s: the angle kept (so damping rays stay exact), the distance log10(1 + |s|). */
function logPolar([re, im]) {
  const r = Math.hypot(re, im);
  if (r === 0) return [0, 0];
  const k = Math.log10(1 + r) / r;
  return [re * k, im * k];
}

/**
 * Pole-zero map: open-loop and closed-loop poles, the zeros of one output, the specs' region
 * (left of the settling line sigma = 4/Ts, inside the damping rays of zeta from Mp), with equal
 * scales on both axes.
 * @param {HTMLElement} el
 * @param {{openLoop: {poles: Array<[number, number]>, zeros: Array<[number, number]>},
 *   loops: Array<{kind: string, label: string, saved?: boolean, poles: Array<[number, number]>, zeros: Array<[number, number]>}>,
 *   region: {sigma_1_s: number, zeta: number}|null, mode: "dominant"|"all"|"logpolar", zerosOf: string}} d
 *   `region` from POST /api/design/pole-zero; `zerosOf` names the output whose zeros are drawn
 * @returns {Promise<{poles: Array<[number, number]>, zeros: Array<[number, number]>}>} the points as drawn (plot coordinates)
 */
export async function plotPoles(el, d) {
  const th = theme();
  const lp = d.mode === "logpolar";
  const map = lp ? logPolar : (p) => p;
  const drawnPoles = [];
  const drawnZeros = [];
  const data = [];
  const add = (pts, name, marker, group, kindOf, isZero) => {
    const xy = pts.map(map);
    (isZero ? drawnZeros : drawnPoles).push(...xy);
    data.push({
      x: xy.map((p) => p[0]),
      y: xy.map((p) => p[1]),
      customdata: pts,
      mode: "markers",
      type: "scatter",
      name,
      legendgroup: group,
      marker,
      hovertemplate: `${name}<br>%{customdata[0]:.4g} %{customdata[1]:+.4g}j<extra>${kindOf}</extra>`,
    });
  };
  const grey = colorOf("passive");
  add(d.openLoop.poles, "open loop", { symbol: "x", size: 10, color: grey }, "open", "pole", false);
  if (d.openLoop.zeros.length) {
    add(
      d.openLoop.zeros,
      "open loop zeros",
      { symbol: "circle-open", size: 10, color: grey, line: { width: 2 } },
      "open",
      "zero",
      true,
    );
  }
  let savedIndex = 0;
  for (const l of d.loops) {
    const st = styleOf(l, savedIndex);
    if (st.saved) savedIndex += 1;
    const line = { width: 2 };
    add(
      l.poles,
      l.label,
      { symbol: st.saved ? `${st.symbol}-open` : "x", size: st.saved ? 11 : 10, color: st.color, line },
      l.label,
      "pole",
      false,
    );
    if (l.zeros.length) {
      add(
        l.zeros,
        `${l.label} zeros`,
        { symbol: st.saved ? "square-open" : "circle-open", size: 10, color: st.color, line },
        l.label,
        "zero",
        true,
      );
    }
  }
  const all = [...drawnPoles, ...drawnZeros];
  // the view: a box around the dominant poles and the spec pair, or around every point,
  // widened to the plot's own aspect so that equal scales keep the box in view
  let xr;
  let yr;
  const margin = { l: 60, r: 10, t: 20, b: 70 };
  el.style.height = "600px"; // the div sizes the plot (responsive); equal scales want height
  const w = Math.max(100, (el.clientWidth || 800) - margin.l - margin.r);
  const h = Math.max(100, (el.clientHeight || 420) - margin.t - margin.b);
  if (d.mode === "dominant") {
    const slow = [d.openLoop.poles, ...d.loops.map((l) => l.poles)]
      .flat()
      .sort((a, b) => b[0] - a[0])
      .slice(0, 4);
    const spec = d.region ? d.region.sigma_1_s / d.region.zeta : 1; // |s| of the spec pair
    const R = 1.6 * Math.max(spec, ...slow.map((p) => Math.hypot(p[0], p[1])));
    yr = [-R, R];
    const width = Math.max(1.15 * R, (2 * R * w) / h);
    xr = [0.3 * R - width, 0.3 * R];
  } else {
    const xs = all.map((p) => p[0]);
    const ys = all.map((p) => Math.abs(p[1]));
    const lo = Math.min(-1, ...xs);
    const hi = Math.max(0, ...xs);
    const ymax = Math.max(1, ...ys);
    const pad = 0.06 * Math.max(hi - lo, 2 * ymax);
    xr = [lo - pad, hi + pad];
    yr = [-ymax - pad, ymax + pad];
    // widen the short side to the plot's aspect (centred), so Plotly need not
    const sx = (xr[1] - xr[0]) / w;
    const sy = (yr[1] - yr[0]) / h;
    if (sx > sy) yr = [(-sx * h) / 2, (sx * h) / 2];
    else {
      const extra = sy * w - (xr[1] - xr[0]);
      xr = [xr[0] - extra / 2, xr[1] + extra / 2];
    }
  }
  const shapes = [];
  const annotations = [];
  const big = 4 * Math.max(Math.abs(xr[0]), Math.abs(xr[1]), Math.abs(yr[0]), Math.abs(yr[1]));
  if (d.region) {
    const s = d.region.sigma_1_s;
    const zeta = d.region.zeta;
    const slope = Math.sqrt(1 - zeta ** 2) / zeta; // |Im| / |Re| on a damping ray
    const specLine = { dash: "dot", color: th.spec, width: 1.2 };
    if (lp) {
      // the rays keep their angle; the settling line Re = -sigma becomes a curve
      const ang = Math.atan(slope);
      const R = big;
      for (const sign of [1, -1]) {
        shapes.push({
          type: "line",
          x0: 0,
          y0: 0,
          x1: -R * Math.cos(ang),
          y1: sign * R * Math.sin(ang),
          line: specLine,
        });
      }
      const curve = [];
      for (let i = -60; i <= 60; i += 1)
        curve.push(logPolar([-s, Math.sign(i) * 10 ** (Math.abs(i) / 15 - 1) * (i ? 1 : 0)]));
      shapes.push({ type: "path", path: `M ${curve.map((p) => `${p[0]} ${p[1]}`).join(" L ")}`, line: specLine });
      // rings of |s| (the distance is log-scaled): where 1, 10, 100, 1000 [1/s] lie
      const rMax = Math.max(Math.abs(xr[0]), yr[1]);
      for (const r of [1, 10, 100, 1000, 10000]) {
        const q = Math.log10(1 + r);
        if (q > 1.2 * rMax) break;
        shapes.push({
          type: "circle",
          x0: -q,
          x1: q,
          y0: -q,
          y1: q,
          line: { color: th.gridcolor, width: 1 },
          layer: "below",
        });
        annotations.push({
          x: -q * Math.SQRT1_2,
          y: q * Math.SQRT1_2,
          text: `|s| = ${r}`,
          showarrow: false,
          font: { size: 9, color: th.muted },
          xanchor: "right",
        });
      }
    } else {
      shapes.push({
        type: "rect",
        x0: -s,
        x1: big,
        y0: -big,
        y1: big,
        fillcolor: th.forbid,
        line: { width: 0 },
        layer: "below",
      });
      for (const sign of [1, -1]) {
        const x = -big;
        shapes.push({
          type: "path",
          path: `M 0 0 L ${x} ${sign * -x * slope} L ${x} ${sign * big * 4} L 0 ${sign * big * 4} Z`,
          fillcolor: th.forbid,
          line: { width: 0 },
          layer: "below",
        });
        shapes.push({ type: "line", x0: 0, y0: 0, x1: x, y1: sign * -x * slope, line: specLine });
      }
      shapes.push({ type: "line", x0: -s, x1: -s, y0: -big, y1: big, line: specLine });
    }
    annotations.push({
      xref: "paper",
      yref: "paper",
      x: 0.01,
      y: 0.99,
      xanchor: "left",
      yanchor: "top",
      showarrow: false,
      bgcolor: th.labelbg,
      font: { size: 11, color: th.spec },
      text: `σ = ${s.toFixed(3)} 1/s (4/Ts), ζ = ${zeta.toFixed(3)} (Mp)`,
    });
  }
  const axis = (title) => ({
    title: { text: title },
    gridcolor: th.gridcolor,
    zerolinecolor: th.gridcolor,
    showticklabels: !lp,
    showgrid: !lp,
  });
  const layout = {
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    margin,
    xaxis: { ...axis(lp ? "Re (log-polar: distance log10(1+|s|))" : "Re [1/s]"), range: xr },
    yaxis: { ...axis(lp ? "Im (log-polar)" : "Im [rad/s]"), range: yr, scaleanchor: "x", scaleratio: 1 },
    shapes,
    annotations,
    hovermode: "closest",
    // the title above the items (it is long): the items wrap within a phone's width
    legend: { orientation: "h", y: -0.2, title: { text: `zeros (○): ${d.zerosOf}`, font: { size: 11 }, side: "top" } },
    uirevision: d.mode,
  };
  await Plotly.react(el, data, layout, CONFIG);
  return { poles: drawnPoles, zeros: drawnZeros };
}

/**
 * GA convergence: best and mean fitness of each run (two traces per run, in run order).
 * @param {HTMLElement} el
 * @param {Array<{label: string, color: string, status: string, total: number, gens: number[], best: number[],
 *   mean: number[]}>} runs one vehicle's runs
 * @param {string} [title] the vehicle they belong to
 */
export function plotGA(el, runs, title = "") {
  const th = theme();
  const data = [];
  runs.forEach((run) => {
    const name = `${run.label}${run.status === "cancelled" ? " (cancelled)" : ""}`; // vehicle and seed
    // copies: extendTraces appends to the plot's own arrays, not to the run's record
    data.push({
      x: [...run.gens],
      y: [...run.best],
      mode: "lines+markers",
      type: "scatter",
      name: `${name} best`,
      legendgroup: run.label,
      line: { color: run.color },
      marker: { size: 4 },
    });
    data.push({
      x: [...run.gens],
      y: [...run.mean],
      mode: "lines",
      type: "scatter",
      name: `${name} mean`,
      legendgroup: run.label,
      line: { color: run.color, dash: "dot", width: 1 },
    });
  });
  const planned = Math.max(1, ...runs.map((r) => r.total || 0));
  const narrow = narrowPlot(el);
  const layout = {
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    margin: { l: 70, r: 10, t: narrow ? 56 : 40, b: 45 },
    // on a phone the title takes two lines and the legend goes below the plot
    title: {
      text: `${labelOf("ga_lqr")} runs:${narrow ? "<br>" : " "}${title}${runs.length ? "" : " (none yet)"}`,
      x: 0,
      xref: "paper",
    },
    // one vehicle per axis; the legend beside (or below) the plot, not over it
    legend: narrow
      ? { orientation: "h", x: 0, y: -0.25, yanchor: "top" }
      : { orientation: "v", x: 1.02, xanchor: "left", y: 1, yanchor: "top" },
    // fixed to the planned generations: a growing run does not rescale it
    xaxis: { title: { text: "generation" }, range: [0, planned], autorange: false, gridcolor: th.gridcolor },
    // every log tick written out in full ("60", not the digit "6")
    yaxis: { title: { text: "fitness (J + penalties)" }, type: "log", tickformat: "~g", gridcolor: th.gridcolor },
  };
  return Plotly.react(el, data, layout, CONFIG);
}

/**
 * Append generations to run `index` of {@link plotGA}, in one redraw.
 * @param {HTMLElement} el
 * @param {number} index
 * @param {Array<{generation: number, best_fitness: number, mean_fitness: number}>} summaries in order
 */
export function extendGA(el, index, summaries) {
  const gens = summaries.map((s) => s.generation);
  const y = [summaries.map((s) => s.best_fitness), summaries.map((s) => s.mean_fitness)];
  return Plotly.extendTraces(el, { x: [gens, gens.slice()], y }, [2 * index, 2 * index + 1]);
}

/**
 * Where something happens on a road run: from just before the road leaves zero to when every
 * drawn signal has settled within 2 % of its peak (display only: the samples are the API's).
 * @param {Array<{sim: object}>} results
 * @param {string[]} outputs
 * @returns {[number, number]|null} null when nothing moves
 */
export function activeWindow(results, outputs) {
  if (!results.length) return null;
  const t = results[0].sim.t;
  let first = Number.POSITIVE_INFINITY;
  let last = Number.NEGATIVE_INFINITY;
  const scan = (y, tt) => {
    const peak = Math.max(...y.map(Math.abs));
    if (!(peak > 0)) return;
    const i0 = y.findIndex((v) => Math.abs(v) > 0.02 * peak);
    let i1 = y.length - 1;
    while (i1 > 0 && Math.abs(y[i1]) <= 0.02 * peak) i1 -= 1;
    first = Math.min(first, tt[i0]);
    last = Math.max(last, tt[i1]);
  };
  for (const y of Object.values(results[0].sim.road)) scan(y, t);
  for (const r of results) for (const o of outputs) if (r.sim.outputs[o]) scan(r.sim.outputs[o], r.sim.t);
  if (!Number.isFinite(first)) return null;
  const pad = Math.max(0.5, 0.1 * (last - first));
  return [Math.max(t[0], first - pad), Math.min(t[t.length - 1], last + pad)];
}

/**
 * Bump road: the excitation under each axle (Fig. 7), CG velocity and, where the vehicle has
 * it, pitch (Fig. 8).
 * @param {HTMLElement} el
 * @param {Array<{kind: string, label: string, saved?: boolean, sim: object}>} results
 * @param {{pitch: boolean, range: [number, number]|null}} opts `pitch`: draw the pitch subplot;
 *   `range`: the time span shown (null: all of it)
 */
export function plotRoad(el, results, opts = { pitch: true, range: null }) {
  const th = theme();
  const rows = ["road [m]", "V_CG [m/s]", ...(opts.pitch ? ["pitch [deg]"] : [])];
  const data = [];
  if (results.length) {
    const r0 = results[0].sim;
    const dashes = ["solid", "dash", "dot"];
    for (const [i, [name, y]] of Object.entries(r0.road).entries()) {
      data.push({
        x: r0.t,
        y,
        type: "scattergl",
        mode: "lines",
        name: name === "road" ? "road" : name.replace("road_", "road: ").concat(" axle"),
        line: { dash: dashes[i % 3], width: 1.4, color: i ? th.muted : th.font.color },
      });
    }
  }
  const styles = savedStyles(results);
  results.forEach((r, j) => {
    const st = styles[j];
    const line = { color: st.color, width: st.saved ? 2 : 1.4, dash: st.dash };
    data.push({
      x: r.sim.t,
      y: r.sim.outputs.body_velocity,
      type: "scattergl",
      mode: "lines",
      name: r.label,
      legendgroup: r.label,
      line,
      xaxis: "x2",
      yaxis: "y2",
    });
    if (opts.pitch && r.sim.outputs.pitch) {
      data.push({
        x: r.sim.t,
        y: r.sim.outputs.pitch.map((v) => (v * 180) / Math.PI),
        type: "scattergl",
        mode: "lines",
        name: r.label,
        legendgroup: r.label,
        showlegend: false,
        line,
        xaxis: "x3",
        yaxis: "y3",
      });
    }
  });
  const layout = {
    ...axes(rows.length, th, rows),
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    margin: { l: 70, r: 10, t: narrowPlot(el) ? 60 : 30, b: 40 },
    legend: { orientation: "h", y: 1.02, yanchor: "bottom" },
  };
  if (opts.range) layout.xaxis.range = [...opts.range];
  else layout.xaxis.autorange = true;
  return Plotly.react(el, data, layout, CONFIG);
}

// --- the Analysis tab ---------------------------------------------------------------

const ANALYSIS_CONFIG = { responsive: true, displaylogo: false };

/**
 * Axis defaults of the current theme for every axis of a layout (a Plotly template reaches the
 * axes a grid makes too), so no plot keeps Plotly's white grid on a dark page.
 * @param {ReturnType<typeof theme>} th
 */
function themedTemplate(th) {
  const ax = { gridcolor: th.gridcolor, zerolinecolor: th.gridcolor, linecolor: th.gridcolor };
  return { layout: { xaxis: ax, yaxis: ax } };
}

function analysisLayout(extra) {
  const th = theme();
  return {
    template: themedTemplate(th),
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    modebar: { bgcolor: "rgba(0,0,0,0)", color: th.muted, activecolor: th.font.color },
    margin: { l: 70, r: 10, t: 30, b: 45 },
    legend: { orientation: "h", y: 1.12 },
    ...extra,
  };
}

/**
 * Frequency response: one log-log subplot per output, a curve per controller, dotted lines at the modes.
 * @param {HTMLElement} el
 * @param {{outputs: string[], units: Record<string, string>, frequencies_hz: number[],
 *   controllers: Record<string, {magnitude: Record<string, number[]>, modes: Array<{frequency_hz: number}>}>}} fr
 *   the answer of POST /api/analysis/frequency
 */
export function plotFrequency(el, fr) {
  const outs = fr.outputs;
  const data = [];
  const shapes = [];
  const gap = 0.04;
  const h = (1 - gap * (outs.length - 1)) / outs.length;
  const lay = {};
  outs.forEach((o, i) => {
    const k = i === 0 ? "" : String(i + 1);
    const top = 1 - i * (h + gap);
    lay[`yaxis${k}`] = {
      domain: [top - h, top],
      type: "log",
      title: { text: `${o.replaceAll("_", " ")} [${fr.units[o]}]`, font: { size: 10 } },
    };
    lay[`xaxis${k}`] = {
      anchor: `y${k}`,
      type: "log",
      matches: i ? "x" : undefined,
      showticklabels: i === outs.length - 1,
      title: i === outs.length - 1 ? { text: "frequency [Hz]" } : undefined,
    };
    for (const [label, c] of Object.entries(fr.controllers)) {
      data.push({
        x: fr.frequencies_hz,
        y: c.magnitude[o],
        mode: "lines",
        type: "scatter",
        name: labelOf(label),
        legendgroup: label,
        showlegend: i === 0,
        line: { color: colorOf(label) },
        xaxis: `x${k}`,
        yaxis: `y${k}`,
      });
    }
  });
  const fLo = fr.frequencies_hz[0];
  const fHi = fr.frequencies_hz[fr.frequencies_hz.length - 1];
  for (const [label, c] of Object.entries(fr.controllers)) {
    for (const m of c.modes) {
      if (m.frequency_hz < fLo || m.frequency_hz > fHi) continue;
      shapes.push({
        type: "line",
        xref: "x",
        yref: "paper",
        x0: m.frequency_hz,
        x1: m.frequency_hz,
        y0: 0,
        y1: 1,
        line: { dash: "dot", width: 1, color: colorOf(label) },
      });
    }
  }
  el.style.height = "560px"; // the div sizes the plot (responsive)
  return Plotly.react(el, data, analysisLayout({ ...lay, shapes }), ANALYSIS_CONFIG);
}

/**
 * The tornado's bars: each parameter's change of `metric` at -pct and +pct, sorted by the larger
 * effect (display only: the metric values are the API's cases).
 * @param {{cases: Array<{parameter: string, change_pct: number, stable: boolean, metrics: Record<string, number|null>}>,
 *   nominal: Record<string, number|null>}} s the answer of POST /api/analysis/sensitivity
 * @param {string} metric
 * @param {number} pct the change magnitude [%]
 * @returns {Array<{parameter: string, down: number|null, up: number|null, effect: number}>} largest effect first
 */
export function tornadoBars(s, metric, pct) {
  const nominal = s.nominal[metric];
  const by = new Map();
  for (const c of s.cases) {
    if (Math.abs(Math.abs(c.change_pct) - pct) > 1e-9) continue;
    const e = by.get(c.parameter) || { parameter: c.parameter, down: null, up: null };
    const v = c.stable && c.metrics[metric] !== null && nominal !== null ? c.metrics[metric] - nominal : null;
    if (c.change_pct < 0) e.down = v;
    else e.up = v;
    by.set(c.parameter, e);
  }
  return [...by.values()]
    .map((e) => ({ ...e, effect: Math.max(Math.abs(e.down ?? 0), Math.abs(e.up ?? 0)) }))
    .sort((x, y) => y.effect - x.effect);
}

/**
 * Tornado of one metric: its change when each parameter goes down or up by `pct`.
 * @param {HTMLElement} el
 * @param {object} s the answer of POST /api/analysis/sensitivity
 * @param {string} metric
 * @param {{pct: number, limit: number|null, label: (p: string) => string}} opts `limit`: the bars drawn
 *   (largest first; null: all); `label`: a parameter's display name
 * @returns {{shown: number, total: number}}
 */
export function plotTornado(el, s, metric, opts) {
  const all = tornadoBars(s, metric, opts.pct);
  const bars = (opts.limit ? all.slice(0, opts.limit) : all).reverse();
  const names = bars.map((b) => opts.label(b.parameter));
  const pct = fmt(opts.pct);
  const data = [
    {
      type: "bar",
      orientation: "h",
      y: names,
      x: bars.map((b) => b.down),
      name: `−${pct} %`,
      marker: { color: "#1f6feb" },
      hovertemplate: `%{y} −${pct} %: %{x:.4g}<extra></extra>`,
    },
    {
      type: "bar",
      orientation: "h",
      y: names,
      x: bars.map((b) => b.up),
      name: `+${pct} %`,
      marker: { color: "#cf222e" },
      hovertemplate: `%{y} +${pct} %: %{x:.4g}<extra></extra>`,
    },
  ];
  el.style.height = `${Math.max(300, 22 * bars.length + 100)}px`;
  const title = `change of ${metricLabel(metric)} from nominal ${fmt(s.nominal[metric])}`;
  Plotly.react(
    el,
    data,
    analysisLayout({
      barmode: "overlay",
      margin: { l: 230, r: 10, t: 30, b: 45 },
      xaxis: { title: { text: title } },
      yaxis: { automargin: true },
    }),
    ANALYSIS_CONFIG,
  );
  return { shown: bars.length, total: all.length };
}

/**
 * Monte Carlo spread of each metric: a box (5th-95th percentile, min-max whiskers) per metric,
 * each on its own axis with its unit, the nominal design's value and the spec's limit.
 * @param {HTMLElement} el
 * @param {{stats: Record<string, {p05: number, median: number, p95: number, min: number, max: number}>, nominal: Record<string, number>}} m
 *   the answer of POST /api/analysis/montecarlo
 * @param {Record<string, {limit: number, label: string}>} [limits] metric key -> the spec on it
 */
export function plotMonteCarlo(el, m, limits = {}) {
  const th = theme();
  const keys = Object.keys(m.stats);
  const data = [];
  const shapes = [];
  const annotations = [];
  const lay = { grid: { rows: 1, columns: keys.length, pattern: "independent", xgap: 0.5 }, showlegend: true };
  keys.forEach((k, i) => {
    const ax = i ? String(i + 1) : "";
    const st = m.stats[k];
    lay[`yaxis${ax}`] = { title: { text: metricLabel(k), font: { size: 10 } }, automargin: true };
    lay[`xaxis${ax}`] = { showticklabels: false };
    const base = { xaxis: `x${ax}`, yaxis: `y${ax}` };
    if (st.median === null) {
      annotations.push({
        xref: `x${ax} domain`,
        yref: `y${ax} domain`,
        x: 0.5,
        y: 0.5,
        showarrow: false,
        text: "no value<br>in any sample",
        font: { size: 10, color: th.muted },
      });
    } else {
      data.push({
        ...base,
        type: "box",
        name: metricLabel(k),
        x: [k],
        q1: [st.p05],
        median: [st.median],
        q3: [st.p95],
        lowerfence: [st.min],
        upperfence: [st.max],
        showlegend: false,
        marker: { color: "#1f6feb" },
        hovertemplate: `${metricLabel(k)}<extra></extra>`,
      });
    }
    if (m.nominal[k] !== null && m.nominal[k] !== undefined) {
      data.push({
        ...base,
        type: "scatter",
        mode: "markers",
        x: [k],
        y: [m.nominal[k]],
        name: "nominal design",
        legendgroup: "nominal",
        showlegend: !data.some((t) => t.legendgroup === "nominal"),
        marker: { symbol: "line-ew-open", size: 34, line: { width: 2.5, color: th.font.color }, color: th.font.color },
        hovertemplate: `nominal: %{y:.4g}<extra>${metricLabel(k)}</extra>`,
      });
    }
    const spec = limits[k];
    if (spec) {
      shapes.push({
        type: "line",
        xref: `x${ax} domain`,
        yref: `y${ax}`,
        x0: 0,
        x1: 1,
        y0: spec.limit,
        y1: spec.limit,
        line: { color: th.spec, dash: "dash", width: 1.5 },
      });
      data.push({
        ...base,
        type: "scatter",
        mode: "lines",
        x: [k, k],
        y: [spec.limit, spec.limit],
        name: "spec limit",
        legendgroup: "spec",
        showlegend: !data.some((t) => t.legendgroup === "spec"),
        line: { color: th.spec, dash: "dash" },
        hovertemplate: `${spec.label}: %{y:.4g}<extra></extra>`,
      });
    }
  });
  el.style.height = "380px";
  return Plotly.react(
    el,
    data,
    analysisLayout({ ...lay, shapes, annotations, margin: { l: 60, r: 10, t: 40, b: 20 } }),
    ANALYSIS_CONFIG,
  );
}

/** The colour of the road in the comfort plot: no controller has it. */
const ROAD_COLOR = "#1a7f37";

/**
 * Comfort on a random road: the road under the front axle and the Wk-weighted acceleration of each controller.
 * @param {HTMLElement} el
 * @param {Array<{k: string, r: {t: number[], road: number[], a_w: number[]}}>} res
 *   controller kind and the answer of POST /api/analysis/comfort, passive first
 */
export function plotComfort(el, res) {
  const data = [
    {
      x: res[0].r.t,
      y: res[0].r.road,
      type: "scattergl",
      mode: "lines",
      name: "road under the front axle [m]",
      line: { color: ROAD_COLOR, width: 1 },
      yaxis: "y2",
    },
  ];
  for (const { k, r } of res) {
    data.push({
      x: r.t,
      y: r.a_w,
      type: "scattergl",
      mode: "lines",
      name: `${labelOf(k)}: a_w (Wk)`,
      line: { color: colorOf(k), width: 1.2 },
    });
  }
  return Plotly.react(
    el,
    data,
    analysisLayout({
      xaxis: { title: { text: "time [s]" } },
      yaxis: { title: { text: "weighted accel. a_w [m/s²]" }, domain: [0, 0.62] },
      yaxis2: { title: { text: "road [m]" }, domain: [0.7, 1] },
    }),
    ANALYSIS_CONFIG,
  );
}

/**
 * Saturation on the step: each kept output, linear (no limit) against limited, and the limit.
 * @param {HTMLElement} el
 * @param {{force_limit_n: number, series: {t: number[], outputs: Record<string, {linear: number[], limited: number[]}>}}} s
 *   the answer of POST /api/analysis/saturation
 * @param {string} label the controller's display name
 * @param {string} kind its kind (the colour)
 */
export function plotSaturation(el, s, label, kind) {
  const th = theme();
  const outs = Object.keys(s.series.outputs);
  const units = { body_position: "m", working_space: "m", actuator_force: "N" };
  const titles = outs.map((o) => `${o.replaceAll("_", " ")} [${units[o] || "-"}]`);
  const lay = axes(outs.length, th, titles);
  const data = [];
  const color = colorOf(kind);
  outs.forEach((o, i) => {
    const k = i === 0 ? "" : String(i + 1);
    const o2 = s.series.outputs[o];
    const base = { x: s.series.t, type: "scatter", mode: "lines", xaxis: `x${k}`, yaxis: `y${k}`, showlegend: i === 0 };
    data.push({
      ...base,
      y: o2.linear,
      name: `${label}, unlimited`,
      legendgroup: "lin",
      line: { color, width: 1.4, dash: "dot" },
    });
    data.push({
      ...base,
      y: o2.limited,
      name: `${label}, limited to ${fmt(s.force_limit_n)} N`,
      legendgroup: "lim",
      line: { color, width: 2 },
    });
  });
  const fi = outs.indexOf("actuator_force");
  const shapes =
    fi < 0
      ? []
      : [1, -1].map((sign) => ({
          type: "line",
          xref: `x${fi ? fi + 1 : ""} domain`,
          yref: `y${fi ? fi + 1 : ""}`,
          x0: 0,
          x1: 1,
          y0: sign * s.force_limit_n,
          y1: sign * s.force_limit_n,
          line: { color: th.spec, dash: "dash", width: 1 },
        }));
  el.style.height = "520px";
  return Plotly.react(
    el,
    data,
    analysisLayout({ ...lay, shapes, margin: { l: 70, r: 10, t: 40, b: 40 } }),
    ANALYSIS_CONFIG,
  );
}

/** The front's colour, and the grey of designs that break a constraint or carry an issue. */
const FRONT_COLOR = "#1f6feb";
const GREY = "#8b949e";

/**
 * The Pareto front of a multi-objective run, with the reference designs on the same axes:
 * one panel for 2 objectives, the three pairs side by side for 3. Each front point carries
 * its index as `customdata` (what a click picks).
 * @param {HTMLElement} el
 * @param {{axes: string[], front: Array<{index: number, objectives: number[], feasibility: {ok: boolean}}>,
 *   infeasible: Array<{objectives: number[]|null}>, references: Array<{label: string, kind: string, objectives: number[]}>,
 *   picked: number|null}} d `axes` the objectives' titles
 */
export function plotFront(el, d) {
  const th = theme();
  const n = d.axes.length;
  const pairs =
    n === 2
      ? [[0, 1]]
      : [
          [0, 1],
          [0, 2],
          [1, 2],
        ];
  const good = d.front.filter((p) => p.feasibility.ok);
  const flagged = d.front.filter((p) => !p.feasibility.ok);
  const infeasible = d.infeasible.filter((p) => p.objectives);
  const picked = d.front.filter((p) => p.index === d.picked);
  const data = [];
  const layout = {
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    margin: { l: 70, r: 10, t: 30, b: 55 },
    legend: { orientation: "h", y: 1.08 },
    hovermode: "closest",
    uirevision: d.axes.join("|"),
  };
  pairs.forEach(([i, j], k) => {
    const ax = k === 0 ? "" : String(k + 1);
    const w = 1 / pairs.length;
    layout[`xaxis${ax}`] = {
      title: { text: d.axes[i], font: { size: 11 } },
      gridcolor: th.gridcolor,
      zeroline: false,
      domain: [k * w + (k ? 0.05 : 0), (k + 1) * w - (k < pairs.length - 1 ? 0.02 : 0)],
      anchor: `y${ax}`,
    };
    layout[`yaxis${ax}`] = {
      title: { text: d.axes[j], font: { size: 11 } },
      gridcolor: th.gridcolor,
      zeroline: false,
      anchor: `x${ax}`,
    };
    const base = { type: "scatter", xaxis: `x${ax}`, yaxis: `y${ax}`, showlegend: k === 0 };
    const xy = (pts) => ({ x: pts.map((p) => p.objectives[i]), y: pts.map((p) => p.objectives[j]) });
    const hover = `${d.axes[i]}: %{x:.4g}<br>${d.axes[j]}: %{y:.4g}`;
    data.push({
      ...base,
      ...xy(infeasible),
      mode: "markers",
      name: "breaks a constraint",
      legendgroup: "infeasible",
      marker: { color: GREY, size: 5, opacity: 0.45 },
      hovertemplate: `${hover}<extra>infeasible</extra>`,
    });
    data.push({
      ...base,
      ...xy(flagged),
      mode: "markers",
      name: "front, feasibility issue",
      legendgroup: "flagged",
      customdata: flagged.map((p) => p.index),
      marker: { color: GREY, size: 8, symbol: "circle-open", line: { width: 1.5 } },
      hovertemplate: `#%{customdata}<br>${hover}<extra>feasibility issue</extra>`,
    });
    data.push({
      ...base,
      ...xy(good),
      mode: "markers",
      name: "front (NSGA-II)",
      legendgroup: "front",
      customdata: good.map((p) => p.index),
      marker: { color: FRONT_COLOR, size: 8 },
      hovertemplate: `#%{customdata}<br>${hover}<extra>front</extra>`,
    });
    for (const r of d.references) {
      data.push({
        ...base,
        x: [r.objectives[i]],
        y: [r.objectives[j]],
        mode: "markers+text",
        text: [r.label],
        textposition: "top right",
        textfont: { size: 11, color: colorOf(r.kind) },
        name: r.label,
        legendgroup: `ref-${r.label}`,
        marker: { color: colorOf(r.kind), size: 12, symbol: "diamond", line: { width: 1, color: th.font.color } },
        hovertemplate: `${r.label}<br>${hover}<extra></extra>`,
      });
    }
    data.push({
      ...base,
      ...xy(picked),
      mode: "markers",
      name: "picked",
      legendgroup: "picked",
      hoverinfo: "skip",
      marker: { color: SPEC_COLOR, size: 17, symbol: "circle-open", line: { width: 2.5 } },
    });
  });
  return Plotly.react(el, data, layout, CONFIG);
}

/**
 * Hypervolume per generation: of the archive (every feasible non-dominated design so far,
 * never decreasing) and of the generation's front, against the run's reference point.
 * @param {HTMLElement} el
 * @param {number[]} gens
 * @param {number[]} archive
 * @param {number[]} front
 */
export function plotHypervolume(el, gens, archive, front) {
  const th = theme();
  const data = [
    { x: [...gens], y: [...archive], type: "scatter", mode: "lines+markers", name: "archive", marker: { size: 4 } },
    {
      x: [...gens],
      y: [...front],
      type: "scatter",
      mode: "lines",
      name: "front of the generation",
      line: { dash: "dot", width: 1 },
    },
  ];
  const layout = {
    paper_bgcolor: th.paper_bgcolor,
    plot_bgcolor: th.plot_bgcolor,
    font: th.font,
    margin: { l: 70, r: 10, t: 20, b: 45 },
    legend: { orientation: "h", y: 1.15 },
    xaxis: { title: { text: "generation" }, gridcolor: th.gridcolor },
    yaxis: { title: { text: "hypervolume" }, gridcolor: th.gridcolor, exponentformat: "e" },
  };
  return Plotly.react(el, data, layout, CONFIG);
}

// --- the loop at the plant input (output feedback, issue 13) --------------------------

/**
 * Bode plot of the loop transfer of each controller: magnitude [dB] and phase [deg] over frequency.
 * @param {HTMLElement} el
 * @param {Record<string, {kind: string, time: string|null, margins: {bode: {frequency_hz: number[],
 *   magnitude_db: number[], phase_deg: number[]}}|null}>} loops the `loops` of POST /api/design/margins
 *   (label -> loop; the colour is the kind's, a discrete loop dashed)
 */
export function plotBode(el, loops) {
  const data = [];
  for (const [label, l] of Object.entries(loops)) {
    if (!l.margins) continue;
    const b = l.margins.bode;
    const line = { color: colorOf(l.kind), width: 1.5, dash: l.time === "discrete" ? "dash" : "solid" };
    data.push({
      x: b.frequency_hz,
      y: b.magnitude_db,
      type: "scatter",
      mode: "lines",
      name: label,
      legendgroup: label,
      line,
    });
    data.push({
      x: b.frequency_hz,
      y: b.phase_deg,
      type: "scatter",
      mode: "lines",
      name: label,
      legendgroup: label,
      showlegend: false,
      line,
      xaxis: "x2",
      yaxis: "y2",
    });
  }
  // from 0.01 Hz (the data reach far lower, where nothing happens) to the highest frequency
  const fMax = Math.max(1, ...Object.values(loops).map((l) => (l.margins ? l.margins.bode.frequency_hz.at(-1) : 1)));
  const lay = analysisLayout({
    yaxis: { domain: [0.54, 1], title: { text: "|L| [dB]" } },
    xaxis: { type: "log", showticklabels: false, range: [-2, Math.log10(fMax)] },
    yaxis2: { domain: [0, 0.46], title: { text: "phase of L [deg]" } },
    xaxis2: { type: "log", anchor: "y2", matches: "x", title: { text: "frequency [Hz]" } },
    shapes: [
      {
        type: "line",
        xref: "paper",
        yref: "y",
        x0: 0,
        x1: 1,
        y0: 0,
        y1: 0,
        line: { dash: "dot", width: 1, color: SPEC_COLOR },
      },
    ],
  });
  el.style.height = "520px";
  return Plotly.react(el, data, lay, ANALYSIS_CONFIG);
}

/**
 * Nyquist plot of each loop transfer (and its mirror for negative frequencies), with the critical point -1.
 * @param {HTMLElement} el
 * @param {Record<string, {kind: string, margins: {bode: {re: number[], im: number[]}}|null}>} loops
 */
export function plotNyquist(el, loops) {
  const data = [];
  for (const [label, l] of Object.entries(loops)) {
    if (!l.margins) continue;
    const b = l.margins.bode;
    const color = colorOf(l.kind);
    data.push({
      x: b.re,
      y: b.im,
      type: "scatter",
      mode: "lines",
      name: label,
      legendgroup: label,
      line: { color, width: 1.5 },
    });
    data.push({
      x: b.re,
      y: b.im.map((v) => (v === null ? null : -v)),
      type: "scatter",
      mode: "lines",
      name: label,
      legendgroup: label,
      showlegend: false,
      line: { color, width: 1, dash: "dot" },
      hoverinfo: "skip",
    });
  }
  data.push({
    x: [-1],
    y: [0],
    type: "scatter",
    mode: "markers",
    name: "-1",
    marker: { symbol: "x", size: 10, color: SPEC_COLOR },
  });
  const circle = { type: "circle", xref: "x", yref: "y", x0: -1, x1: 1, y0: -1, y1: 1 };
  const lay = analysisLayout({
    xaxis: { title: { text: "Re L" }, range: [-3, 2], zeroline: true },
    yaxis: { title: { text: "Im L" }, range: [-2.5, 2.5], scaleanchor: "x", zeroline: true },
    shapes: [{ ...circle, line: { dash: "dot", width: 1, color: "#8b949e" } }],
  });
  el.style.height = "480px";
  return Plotly.react(el, data, lay, ANALYSIS_CONFIG);
}
