// Plot builders: data and layout from API answers, then Plotly.react.
// Nothing here computes physics: curves are the API's samples; the
// requirement overlays are drawn from the specs the user typed.

const COLORS = { passive: "#8b949e", fsfb: "#d29922", lqr: "#8250df", ga_lqr: "#1f6feb" };
export const RUN_COLORS = ["#1f6feb", "#cf222e", "#1a7f37", "#bf8700", "#8250df", "#0a7ea4"];

function theme() {
  const dark = matchMedia("(prefers-color-scheme: dark)").matches;
  return {
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "rgba(0,0,0,0)",
    font: { color: dark ? "#e5e8ee" : "#1d2330", size: 12 },
    gridcolor: dark ? "#2d3440" : "#e3e6eb",
    forbid: dark ? "rgba(248,81,73,0.13)" : "rgba(207,34,46,0.09)",
  };
}

const CONFIG = { responsive: true, displaylogo: false, toImageButtonOptions: { format: "png", scale: 2 } };

export function colorOf(kind) {
  return COLORS[kind] || "#0a7ea4";
}

function axes(n, th, titles) {
  const layout = {};
  const gap = 0.03;
  const h = (1 - gap * (n - 1)) / n;
  titles.forEach((title, i) => {
    const k = i === 0 ? "" : String(i + 1);
    const top = 1 - i * (h + gap);
    layout[`yaxis${k}`] = { domain: [top - h, top], title: { text: title, font: { size: 11 } }, gridcolor: th.gridcolor, zeroline: false };
    layout[`xaxis${k}`] = { anchor: `y${k}`, matches: i === 0 ? undefined : "x", showticklabels: i === n - 1, gridcolor: th.gridcolor };
  });
  layout[`xaxis${n === 1 ? "" : n}`].title = { text: "time [s]" };
  return layout;
}

/**
 * Step responses of several controllers, with the spec overlays.
 * @param {HTMLElement} el
 * @param {Array<{kind: string, label: string, sim: object}>} results
 * @param {{overshoot_pct: number, settling_time_s: number, working_space_m: number}} specs
 * @param {number} amplitude road step height [m]
 */
export function plotStep(el, results, specs, amplitude) {
  const th = theme();
  const rows = [
    ["body_position", "body position [m]"],
    ["body_acceleration", "body accel. [m/s²]"],
    ["working_space", "working space [m]"],
    ["actuator_force", "force [N]"],
  ];
  const data = [];
  results.forEach((r) => {
    rows.forEach(([name], i) => {
      const k = i === 0 ? "" : String(i + 1);
      data.push({
        x: r.sim.t, y: r.sim.outputs[name], type: "scattergl", mode: "lines",
        name: r.label, legendgroup: r.label, showlegend: i === 0,
        line: { color: colorOf(r.kind), width: 1.6 }, xaxis: `x${k}`, yaxis: `y${k}`,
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
    { type: "rect", xref: "x", yref: "y", x0: 0, x1: tEnd, y0: top, y1: top + big, fillcolor: th.forbid, line: { width: 0 }, layer: "below" },
    // forbidden after Ts: outside the 2 % band around the step height
    { type: "rect", xref: "x", yref: "y", x0: specs.settling_time_s, x1: tEnd, y0: h * 1.02, y1: top, fillcolor: th.forbid, line: { width: 0 }, layer: "below" },
    { type: "rect", xref: "x", yref: "y", x0: specs.settling_time_s, x1: tEnd, y0: h * 0.98 - big, y1: h * 0.98, fillcolor: th.forbid, line: { width: 0 }, layer: "below" },
    { type: "line", xref: "x", yref: "y", x0: specs.settling_time_s, x1: specs.settling_time_s, y0: 0, y1: top, line: { dash: "dot", width: 1, color: "#cf222e" } },
  ];
  const layout = {
    ...axes(4, th, rows.map((r) => r[1])),
    paper_bgcolor: th.paper_bgcolor, plot_bgcolor: th.plot_bgcolor, font: th.font,
    margin: { l: 70, r: 10, t: 30, b: 40 }, legend: { orientation: "h", y: 1.06 },
    shapes,
    annotations: [{ xref: "x", yref: "y", x: tEnd, y: top, xanchor: "right", yanchor: "bottom", showarrow: false,
      text: `Mp ${specs.overshoot_pct} %, Ts ${specs.settling_time_s} s`, font: { size: 10, color: "#cf222e" } }],
  };
  const allY = results.flatMap((r) => [Math.min(...r.sim.outputs.body_position), Math.max(...r.sim.outputs.body_position)]);
  if (allY.length) {
    const lo = Math.min(0, ...allY);
    const hi = Math.max(top, ...allY);
    layout.yaxis.range = [lo - 0.05 * (hi - lo), hi + 0.08 * (hi - lo)];
  }
  return Plotly.react(el, data, layout, CONFIG);
}

/**
 * Pole-zero map: open-loop and closed-loop poles, damping rays, settling line.
 * @param {HTMLElement} el
 * @param {Array<[number, number]>} openLoop
 * @param {Array<{kind: string, label: string, poles: Array<[number, number]>}>} loops
 * @param {{sigma: number, zeta: number}|null} spec dominant-pair requirement
 */
export function plotPoles(el, openLoop, loops, spec) {
  const th = theme();
  const all = [...openLoop, ...loops.flatMap((l) => l.poles)];
  // zoom on the dominant region: the slowest poles set the view
  const reals = all.map((p) => p[0]).sort((a, b) => b - a);
  const focus = reals.slice(0, Math.min(4, reals.length));
  const xmin = Math.min(-5, 1.6 * Math.min(...focus, spec ? -spec.sigma : -1));
  const ymax = Math.max(5, 1.3 * Math.max(...all.filter((p) => p[0] >= xmin).map((p) => Math.abs(p[1]))));
  const data = [{
    x: openLoop.map((p) => p[0]), y: openLoop.map((p) => p[1]), mode: "markers", type: "scatter",
    name: "open loop", marker: { symbol: "x", size: 10, color: colorOf("passive") },
  }];
  loops.forEach((l) => data.push({
    x: l.poles.map((p) => p[0]), y: l.poles.map((p) => p[1]), mode: "markers", type: "scatter",
    name: l.label, marker: { symbol: "circle-open", size: 10, line: { width: 2 }, color: colorOf(l.kind) },
  }));
  const shapes = [];
  if (spec) {
    const s = spec.sigma;
    const slope = Math.sqrt(1 - spec.zeta ** 2) / spec.zeta; // |Im| / |Re| on the ray
    // forbidden: right of the settling line
    shapes.push({ type: "rect", x0: -s, x1: 1, y0: -ymax, y1: ymax, fillcolor: th.forbid, line: { width: 0 }, layer: "below" });
    // forbidden: outside the damping cone (above and below the rays)
    for (const sign of [1, -1]) {
      const x = xmin;
      shapes.push({ type: "path", path: `M 0 0 L ${x} ${sign * -x * slope} L ${x} ${sign * ymax * 4} L 0 ${sign * ymax * 4} Z`,
        fillcolor: th.forbid, line: { width: 0 }, layer: "below" });
      shapes.push({ type: "line", x0: 0, y0: 0, x1: x, y1: sign * -x * slope, line: { dash: "dot", color: "#cf222e", width: 1 } });
    }
    shapes.push({ type: "line", x0: -s, x1: -s, y0: -ymax, y1: ymax, line: { dash: "dot", color: "#cf222e", width: 1 } });
  }
  const layout = {
    paper_bgcolor: th.paper_bgcolor, plot_bgcolor: th.plot_bgcolor, font: th.font,
    margin: { l: 60, r: 10, t: 20, b: 45 },
    xaxis: { title: { text: "Re [1/s]" }, range: [xmin, Math.max(1, -0.05 * xmin)], gridcolor: th.gridcolor, zerolinecolor: th.gridcolor },
    yaxis: { title: { text: "Im [rad/s]" }, range: [-ymax, ymax], gridcolor: th.gridcolor, zerolinecolor: th.gridcolor },
    shapes, legend: { orientation: "h", y: 1.08 },
    annotations: spec ? [{ x: -spec.sigma, y: ymax, yanchor: "top", xanchor: "left", showarrow: false, font: { size: 10, color: "#cf222e" },
      text: `σ = ${spec.sigma.toFixed(3)} (Ts), ζ = ${spec.zeta.toFixed(3)} (Mp)` }] : [],
  };
  return Plotly.react(el, data, layout, CONFIG);
}

/** Empty convergence plot. */
export function plotGA(el, runs) {
  const th = theme();
  const data = [];
  runs.forEach((run) => {
    // copies: extendTraces appends to the plot's own arrays, not to the run's record
    data.push({ x: [...run.gens], y: [...run.best], mode: "lines+markers", type: "scatter", name: `${run.label} best`,
      line: { color: run.color }, marker: { size: 4 } });
    data.push({ x: [...run.gens], y: [...run.mean], mode: "lines", type: "scatter", name: `${run.label} mean`,
      line: { color: run.color, dash: "dot", width: 1 } });
  });
  const layout = {
    paper_bgcolor: th.paper_bgcolor, plot_bgcolor: th.plot_bgcolor, font: th.font,
    margin: { l: 60, r: 10, t: 20, b: 45 }, legend: { orientation: "h", y: 1.1 },
    xaxis: { title: { text: "generation" }, gridcolor: th.gridcolor },
    yaxis: { title: { text: "fitness (J + penalties)" }, type: "log", gridcolor: th.gridcolor },
  };
  return Plotly.react(el, data, layout, CONFIG);
}

/**
 * Bump road: the excitation under each axle (Fig. 7), CG velocity and pitch (Fig. 8).
 * @param {HTMLElement} el
 * @param {Array<{kind: string, label: string, sim: object}>} results
 */
export function plotRoad(el, results) {
  const th = theme();
  const rows = ["road [m]", "V_CG [m/s]", "pitch [deg]"];
  const data = [];
  if (results.length) {
    const r0 = results[0].sim;
    const dashes = ["solid", "dash", "dot"];
    Object.entries(r0.road).forEach(([name, y], i) => data.push({
      x: r0.t, y, type: "scattergl", mode: "lines", name: name.replace("road_", "axle: "), line: { dash: dashes[i % 3], width: 1.4 },
    }));
  }
  results.forEach((r) => {
    data.push({ x: r.sim.t, y: r.sim.outputs.body_velocity, type: "scattergl", mode: "lines", name: r.label,
      legendgroup: r.label, line: { color: colorOf(r.kind), width: 1.4 }, xaxis: "x2", yaxis: "y2" });
    data.push({ x: r.sim.t, y: r.sim.outputs.pitch.map((v) => (v * 180) / Math.PI), type: "scattergl", mode: "lines",
      name: r.label, legendgroup: r.label, showlegend: false, line: { color: colorOf(r.kind), width: 1.4 }, xaxis: "x3", yaxis: "y3" });
  });
  const layout = { ...axes(3, th, rows), paper_bgcolor: th.paper_bgcolor, plot_bgcolor: th.plot_bgcolor, font: th.font,
    margin: { l: 70, r: 10, t: 30, b: 40 }, legend: { orientation: "h", y: 1.06 } };
  return Plotly.react(el, data, layout, CONFIG);
}
