// Metrics tables shaped like the paper's Table 3 and Table 6.

function fmt(v, digits = 4) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (Math.abs(v) < 1e-9) return "0";
  if (v !== 0 && (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3)) return v.toExponential(2);
  return Number(v.toPrecision(digits)).toString();
}

function cell(text, cls, title) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  if (title) td.title = title;
  return td;
}

function table(el, head, rows) {
  const wrap = document.createElement("div");
  wrap.className = "table-wrap";
  const t = document.createElement("table");
  const thead = document.createElement("thead");
  const tr = document.createElement("tr");
  for (const h of head) {
    const th = document.createElement("th");
    th.textContent = h[0];
    if (h[1]) th.title = h[1];
    tr.append(th);
  }
  thead.append(tr);
  const tbody = document.createElement("tbody");
  for (const r of rows) tbody.append(r);
  t.append(thead, tbody);
  wrap.append(t);
  el.replaceChildren(wrap);
}

/**
 * Step metrics with pass/fail against the specs.
 * @param {HTMLElement} el
 * @param {Array<{label: string, sim: object}>} results
 * @param {object} specs
 */
export function renderStepTable(el, results, specs) {
  const checks = {
    overshoot_pct: (v) => v <= specs.overshoot_pct,
    settling_time_s: (v) => v !== null && v <= specs.settling_time_s,
    steady_state_error_pct: (v) => v <= specs.steady_state_error_pct,
  };
  const head = [
    ["model"], ["J [s]", "evaluation cost, eq. (11), fixed weights"],
    ["Mp %", "overshoot relative to the response's own final value (MATLAB stepinfo)"],
    ["Mp vs step %", "overshoot relative to the road step height"],
    ["Ts [s]", "2 % settling time"], ["ess %", "steady-state error of the body position"],
    ["peak Z2 [m]"], ["RMS accel [m/s²]", "plain RMS over the horizon (not ISO 2631 weighted)"],
    ["peak WS [m]", "peak suspension working space"], ["peak force [kN]"], ["stable"],
  ];
  const rows = results.map((r) => {
    const m = r.sim.metrics;
    const tr = document.createElement("tr");
    tr.dataset.kind = r.kind;
    tr.append(cell(r.label));
    tr.append(cell(fmt(m.cost_j)));
    for (const k of ["overshoot_pct"]) {
      const ok = m[k] !== null && checks[k](m[k]);
      tr.append(cell(fmt(m[k]), ok ? "pass" : "fail", ok ? "meets the spec" : `spec: <= ${specs.overshoot_pct} %`));
    }
    tr.append(cell(fmt(m.overshoot_ref_pct)));
    const tsOk = checks.settling_time_s(m.settling_time_s);
    tr.append(cell(m.settling_time_s === null ? "not settled" : fmt(m.settling_time_s), tsOk ? "pass" : "fail"));
    const eOk = m.steady_state_error_pct !== null && checks.steady_state_error_pct(m.steady_state_error_pct);
    tr.append(cell(fmt(m.steady_state_error_pct), eOk ? "pass" : "fail"));
    tr.append(cell(fmt(m.body_position_m_peak)));
    tr.append(cell(fmt(m.body_accel_m_s2_rms)));
    tr.append(cell(fmt(m.working_space_m_peak)));
    tr.append(cell(fmt(m.force_n_peak / 1000)));
    tr.append(cell(m.stable ? "yes" : "NO", m.stable ? "pass" : "fail"));
    return tr;
  });
  table(el, head, rows);
}

/** Half-car bump-road metrics (Table 6 and more). */
export function renderRoadTable(el, results) {
  const head = [["model"], ["V_CG rms [m/s]"], ["V_CG peak [m/s]"], ["pitch peak [deg]"], ["pitch rms [deg]"],
    ["RMS accel [m/s²]"], ["peak front WS [m]"], ["peak force [kN]"], ["J [s]"]];
  const rows = results.map((r) => {
    const m = r.sim.metrics;
    const tr = document.createElement("tr");
    tr.append(cell(r.label), cell(fmt(m.v_cg_m_s_rms)), cell(fmt(m.v_cg_m_s_peak)), cell(fmt(m.pitch_deg_peak)),
      cell(fmt(m.pitch_deg_rms)), cell(fmt(m.body_accel_m_s2_rms)), cell(fmt(m.working_space_m_peak)),
      cell(fmt(m.force_n_peak / 1000)), cell(fmt(m.cost_j)));
    return tr;
  });
  table(el, head, rows);
}

/** The GA's best: genes, K and each constraint's value with pass/fail. */
export function renderBest(el, summary) {
  el.replaceChildren();
  if (!summary) return;
  const p = document.createElement("div");
  p.textContent = `gen ${summary.generation}: fitness ${fmt(summary.best_fitness, 6)}`;
  const genes = document.createElement("div");
  genes.textContent = `genes [q1..q4, r1] = [${summary.best_genes.map((g) => fmt(g)).join(", ")}]`;
  const k = document.createElement("div");
  k.textContent = `K = [${summary.best_gain.map((g) => fmt(g)).join(", ")}]`;
  el.append(p, genes, k);
  const head = [["constraint"], ["value"], ["limit"], ["holds"]];
  const rows = summary.constraints.map((c) => {
    const tr = document.createElement("tr");
    tr.append(cell(c.name), cell(fmt(c.measured)), cell(fmt(c.limit)), cell(c.holds ? "yes" : "no", c.holds ? "pass" : "fail"));
    return tr;
  });
  const box = document.createElement("div");
  box.id = "ga-constraints";
  table(box, head, rows);
  el.append(box);
}
