// Wires the dashboard: forms -> API -> plots and tables. No physics here:
// every number shown comes from the API.

import { ApiClient, ApiError } from "./api.js";
import { GAStream } from "./stream.js";
import { RUN_COLORS, plotGA, plotPoles, plotRoad, plotStep } from "./plots.js";
import { NumberForm } from "./views/form.js";
import { renderBest, renderRoadTable, renderStepTable } from "./views/tables.js";
import { decodeState, encodeState } from "./state.js";
import { AnalysisView } from "./views/analysis.js";

const api = new ApiClient();
const $ = (id) => document.getElementById(id);

const LABELS = { passive: "Passive", fsfb: "FSFB", lqr: "LQR", ga_lqr: "GA-LQR" };
const DEFAULT_LQR = { "quarter-car": { q: "100, 1, 62, 1", r: "1e-8" }, "half-car": { q: Array(14).fill("1").join(", "), r: "1e-8" } };

const S = {
  presets: null,
  vehicle: "quarter-car",
  forms: {},
  specsForm: null,
  gaForm: null,
  gaJob: { "quarter-car": null, "half-car": null }, // finished job id per vehicle (GA-LQR row)
  runs: [],
  stream: null,
  compare: new Set(), // saved design ids shown in the comparison
  designs: [],
  lastStep: [],
  lastRoad: [],
  lastParams: {},
  lastControllers: null,
  seq: 0,
};

// --- messages ---------------------------------------------------------------
function banner(msg, kind = "error") {
  const el = $("banner");
  el.textContent = msg || "";
  el.className = `banner ${kind === "info" ? "info" : ""}`;
  el.hidden = !msg;
}

function inline(id, msg) {
  const el = $(id);
  el.textContent = msg || "";
  el.hidden = !msg;
}

/** Put an API error where it belongs: on its field, or in the banner. */
function showError(err, where) {
  if (!(err instanceof ApiError)) {
    banner(`Unexpected error: ${err.message}`);
    console.warn(err);
    return;
  }
  let placed = false;
  for (const d of err.details) {
    const loc = d.loc.map(String);
    const i = loc.indexOf("params");
    if (i >= 0 && loc[i + 1]) placed = S.forms[S.vehicle].showError(loc[i + 1], `${loc[i + 1]}: ${d.msg}`) || placed;
  }
  if (!placed && where) {
    inline(where, err.message);
    placed = true;
  }
  if (!placed) banner(err.status >= 500 || err.status === 0 ? `Server problem: ${err.message}` : err.message);
}

// --- reading the inputs ----------------------------------------------------------
function parsePoles(text) {
  const poles = [];
  for (const [n, line] of text.split("\n").entries()) {
    const t = line.trim();
    if (!t) continue;
    const parts = t.split(/[,\s]+/).filter(Boolean).map(Number);
    if (parts.length !== 2 || !parts.every(Number.isFinite)) throw new Error(`line ${n + 1}: write "re, im" (two numbers)`);
    poles.push(parts);
  }
  return poles;
}

function parseList(text, name) {
  const vals = text.split(/[,\s]+/).filter(Boolean).map(Number);
  if (!vals.length || !vals.every(Number.isFinite)) throw new Error(`${name}: write numbers separated by commas`);
  return vals;
}

function fsfbMode() {
  return document.querySelector("input[name=fsfb-mode]:checked").value;
}

function readSpecs() {
  const { values, ok } = S.specsForm.read();
  return ok ? values : null;
}

/** Controller specs for the API from the design panel (null where the input is bad). */
function controllerSpecs(specs) {
  inline("fsfb-error", null);
  inline("lqr-error", null);
  const out = { passive: { kind: "passive" } };
  try {
    const mode = fsfbMode();
    if (mode === "paper" && S.vehicle === "quarter-car") out.fsfb = { kind: "fsfb", poles: S.presets.fsfb_poles };
    else if (mode === "typed") out.fsfb = { kind: "fsfb", poles: parsePoles($("fsfb-poles").value) };
    else out.fsfb = { kind: "fsfb", specs };
  } catch (e) {
    inline("fsfb-error", e.message);
  }
  try {
    const q = parseList($("lqr-q").value, "Q diagonal");
    const r = Number($("lqr-r").value);
    if (!Number.isFinite(r) || r <= 0) throw new Error("R must be a number > 0");
    out.lqr = { kind: "lqr", Q_diag: q, R: r };
  } catch (e) {
    inline("lqr-error", e.message);
  }
  const job = S.gaJob[S.vehicle];
  if (job) out.ga_lqr = { kind: "job", job_id: job };
  return out;
}

// --- the main update: designs, simulations, plots ------------------------------------------
let timer = null;
function scheduleUpdate() {
  clearTimeout(timer);
  timer = setTimeout(update, 150);
}

async function update() {
  const seq = ++S.seq;
  banner(null);
  const form = S.forms[S.vehicle];
  const { values, ok } = form.read();
  const specs = readSpecs();
  if (!ok || !specs) return; // inline errors are shown; nothing is sent
  const params = form.overrides(values);
  S.lastParams = params;
  const specsCtl = controllerSpecs(specs);
  S.lastControllers = specsCtl;
  writeUrl();
  try {
    const base = { vehicle: S.vehicle, params };
    const model = api.model(S.vehicle, params);
    const dominant = api.place({ ...base, specs }).catch(() => null);
    const kinds = Object.keys(specsCtl);
    const saved = [...S.compare].filter((id) => S.designs.some((d) => d.id === id && d.vehicle === S.vehicle));
    const entries = [
      ...kinds.map((k) => ({ kind: k, label: LABELS[k], controller: specsCtl[k] })),
      ...saved.map((id) => {
        const d = S.designs.find((x) => x.id === id);
        return { kind: d.controller.kind, label: `saved: ${d.name}`, controller: { kind: "design", design_id: id } };
      }),
    ];
    const step = await Promise.allSettled(entries.map((e) => api.simulate({
      ...base, controller: e.controller,
      outputs: ["body_position", "body_acceleration", "working_space", "actuator_force"],
    })));
    if (seq !== S.seq) return; // a newer edit is on its way
    const results = [];
    step.forEach((r, i) => {
      const e = entries[i];
      if (r.status === "fulfilled") results.push({ ...e, sim: r.value });
      else showError(r.reason, e.kind === "fsfb" ? "fsfb-error" : e.kind === "lqr" ? "lqr-error" : null);
    });
    S.lastStep = results;
    plotStep($("plot-step"), results, specs, 1.0);
    renderStepTable($("metrics-table"), results, specs);
    const warnings = $("warnings");
    warnings.replaceChildren(...[...new Set(results.flatMap((r) => r.sim.warnings))].map((w) => {
      const li = document.createElement("li");
      li.textContent = w;
      return li;
    }));
    renderGains(results);
    const m = await model;
    const dom = await dominant;
    let spec = null;
    if (dom && dom.requested_poles) {
      const p = dom.requested_poles.find((z) => z[1] > 0) || dom.requested_poles[0];
      const mag = Math.hypot(p[0], p[1]);
      spec = { sigma: -p[0], zeta: -p[0] / mag };
    }
    if (seq !== S.seq) return;
    plotPoles($("plot-poles"), m.open_loop_poles,
      results.filter((r) => r.kind !== "passive").map((r) => ({ kind: r.kind, label: r.label, poles: r.sim.controller.closed_loop_poles })),
      spec);
    if (!$("tab-road").hidden) await updateRoad(entries, seq);
  } catch (err) {
    showError(err);
  }
}

async function updateRoad(entries, seq) {
  const bump = S.presets.bump_road.fields;
  const road = { kind: "bumps" };
  for (const k of ["height_m", "wavelength_m", "speed_m_s", "start_m", "n_bumps"]) road[k] = bump[k].value;
  const outputs = S.vehicle === "half-car" ? ["body_velocity", "pitch"] : ["body_velocity"];
  // Fig. 8 compares passive and active suspensions; FSFB from specs on the
  // 14-state half-car is ill-conditioned and would dwarf the others
  const shown = entries.filter((e) => S.vehicle === "quarter-car" || e.kind !== "fsfb" || e.controller.kind === "design");
  const settled = await Promise.allSettled(shown.map((e) => api.simulate({
    vehicle: S.vehicle, params: S.lastParams, controller: e.controller, outputs,
    scenario: { road, duration_s: S.presets.bump_road.duration_s, dt_s: 0.005 },
  }).then((sim) => ({ ...e, sim }))));
  if (seq !== S.seq) return;
  const results = settled.filter((r) => r.status === "fulfilled").map((r) => r.value);
  for (const r of results) if (!r.sim.outputs.pitch) r.sim.outputs.pitch = r.sim.outputs.body_velocity.map(() => 0);
  S.lastRoad = results;
  plotRoad($("plot-road"), results);
  renderRoadTable($("road-table"), results);
}

function renderGains(results) {
  const el = $("gains");
  el.replaceChildren();
  for (const r of results) {
    if (r.kind === "passive") continue;
    const div = document.createElement("div");
    const c = r.sim.controller;
    div.textContent = `${r.label}: K = [${c.K.map((k) => Number(k.toPrecision(5))).join(", ")}]`;
    div.title = `closed-loop poles: ${c.closed_loop_poles.map((p) => `${p[0].toFixed(3)}${p[1] >= 0 ? "+" : ""}${p[1].toFixed(3)}j`).join(", ")}`;
    el.append(div);
  }
}

// --- GA ----------------------------------------------------------------------------------
function gaConfig() {
  const { values, ok } = S.gaForm.read();
  if (!ok) return null;
  const { values: pv, ok: pok } = S.forms[S.vehicle].read();
  if (!pok) return null;
  const cfg = {
    vehicle: S.vehicle,
    population: Math.round(values.population),
    generations: Math.round(values.generations),
    elite_fraction: values.elite_fraction,
    crossover_fraction: values.crossover_fraction,
    mutation_fraction: values.mutation_fraction,
    seed: Math.round(values.seed),
  };
  cfg[S.vehicle === "quarter-car" ? "quarter_car" : "half_car"] = pv;
  return cfg;
}

async function startGA() {
  inline("save-error", null);
  const cfg = gaConfig();
  if (!cfg) return;
  let job;
  try {
    job = await api.startJob(cfg);
  } catch (err) {
    const placed = err instanceof ApiError && err.details.some((d) => S.gaForm.showError(String(d.loc[d.loc.length - 1]), d.msg));
    if (!placed) showError(err, null);
    return;
  }
  const run = { id: job.id, vehicle: cfg.vehicle, label: `${cfg.vehicle === "half-car" ? "HC" : "QC"} seed ${cfg.seed}`,
    color: RUN_COLORS[S.runs.length % RUN_COLORS.length], gens: [], best: [], mean: [], status: job.status, total: cfg.generations };
  S.runs.push(run);
  plotGA($("plot-ga"), S.runs);
  renderRuns();
  $("ga-progress").max = cfg.generations;
  $("ga-progress").value = 0;
  $("ga-cancel").disabled = false;
  $("ga-start").disabled = true;
  $("ga-status").textContent = `job ${job.id.slice(0, 8)} ${job.status}`;
  showTab("ga");
  watch(run);
}

function watch(run) {
  const idx = S.runs.indexOf(run);
  S.stream = new GAStream(run.id, {
    onGeneration: (s) => {
      run.gens.push(s.generation);
      run.best.push(s.best_fitness);
      run.mean.push(s.mean_fitness);
      Plotly.extendTraces($("plot-ga"), { x: [[s.generation], [s.generation]], y: [[s.best_fitness], [s.mean_fitness]] }, [2 * idx, 2 * idx + 1]);
      $("ga-progress").value = s.generation;
      $("ga-status").textContent = `generation ${s.generation} / ${run.total}`;
      renderBest($("ga-best"), s);
    },
    onStatus: (msg) => { $("ga-status").textContent = msg; },
    onTerminal: (t) => {
      run.status = t.status;
      $("ga-cancel").disabled = true;
      $("ga-start").disabled = false;
      $("ga-status").textContent = `${t.status}${t.stop_reason ? ` (${t.stop_reason})` : ""}${t.error ? `: ${t.error}` : ""}`;
      if (t.result && t.result.best) renderBest($("ga-best"), t.result.best);
      renderRuns();
      if (t.status === "done" || t.status === "cancelled") {
        S.gaJob[run.vehicle] = run.id;
        writeUrl();
        if (run.vehicle === S.vehicle) scheduleUpdate();
      }
    },
  });
}

function renderRuns() {
  const el = $("ga-runs");
  el.replaceChildren(...S.runs.map((r) => {
    const div = document.createElement("div");
    div.className = "run-row";
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = r.color;
    const t = document.createElement("span");
    t.textContent = `${r.label}: ${r.status}, ${r.gens.length} generations`;
    div.append(sw, t);
    return div;
  }));
}

// --- designs ----------------------------------------------------------------------------
async function refreshDesigns() {
  try {
    S.designs = (await api.designs()).items;
  } catch (err) {
    showError(err);
    return;
  }
  const list = $("design-list");
  list.replaceChildren(...S.designs.map((d) => {
    const li = document.createElement("li");
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.checked = S.compare.has(d.id);
    cb.title = "compare";
    cb.setAttribute("aria-label", `compare ${d.name}`);
    cb.addEventListener("change", () => {
      if (cb.checked) S.compare.add(d.id); else S.compare.delete(d.id);
      scheduleUpdate();
    });
    const name = document.createElement("span");
    name.textContent = `${d.name} (${d.vehicle}, ${LABELS[d.controller.kind] || d.controller.kind})`;
    name.title = `Mp ${d.metrics.overshoot_pct?.toFixed(2)} %, Ts ${d.metrics.settling_time_s?.toFixed(3)} s, J ${d.metrics.cost_j?.toFixed(4)}`;
    const load = document.createElement("button");
    load.type = "button";
    load.textContent = "Load";
    load.addEventListener("click", () => loadDesign(d.id));
    const del = document.createElement("button");
    del.type = "button";
    del.textContent = "✕";
    del.title = "delete";
    del.addEventListener("click", async () => {
      try {
        await api.deleteDesign(d.id);
        S.compare.delete(d.id);
        await refreshDesigns();
        scheduleUpdate();
      } catch (err) {
        showError(err);
      }
    });
    li.append(cb, name, load, del);
    return li;
  }));
}

async function saveDesign() {
  inline("save-error", null);
  const name = $("design-name").value.trim();
  if (!name) {
    inline("save-error", "give the design a name");
    return;
  }
  const specs = readSpecs();
  if (!specs) return;
  const ctl = controllerSpecs(specs)[$("design-source").value];
  if (!ctl) {
    inline("save-error", $("design-source").value === "ga_lqr" ? "run a GA on this vehicle first" : "fix the controller inputs first");
    return;
  }
  try {
    const d = await api.saveDesign({ name, vehicle: S.vehicle, params: S.lastParams, controller: ctl });
    S.compare.add(d.id);
    await refreshDesigns();
    history.replaceState(null, "", `#design=${d.id}`);
    scheduleUpdate();
  } catch (err) {
    showError(err, "save-error");
  }
}

async function loadDesign(id) {
  let d;
  try {
    d = await api.design(id);
  } catch (err) {
    showError(err);
    return;
  }
  setVehicle(d.vehicle);
  S.forms[d.vehicle].set(d.params);
  S.compare.add(d.id);
  await refreshDesigns();
  history.replaceState(null, "", `#design=${d.id}`);
  await update();
  banner(`Loaded design "${d.name}" (${d.vehicle}, ${LABELS[d.controller.kind] || d.controller.kind})`, "info");
}

// --- export ----------------------------------------------------------------------------
function download(name, text, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

function exportCSV() {
  const rs = S.lastStep;
  if (!rs.length) return;
  const cols = ["t"];
  const series = [rs[0].sim.t];
  for (const r of rs) for (const [k, v] of Object.entries(r.sim.outputs)) {
    cols.push(`${r.label} ${k} [${r.sim.units[k]}]`);
    series.push(v);
  }
  const lines = [cols.map((c) => `"${c}"`).join(",")];
  for (let i = 0; i < series[0].length; i++) lines.push(series.map((s) => s[i]).join(","));
  download(`suspension-step-${S.vehicle}.csv`, lines.join("\n"), "text/csv");
}

function exportJSON() {
  const body = {
    vehicle: S.vehicle, params: S.lastParams, specs: readSpecs(),
    results: S.lastStep.map((r) => ({ label: r.label, kind: r.kind, controller: r.sim.controller, metrics: r.sim.metrics, t: r.sim.t, outputs: r.sim.outputs })),
  };
  download(`suspension-step-${S.vehicle}.json`, JSON.stringify(body), "application/json");
}

// --- URL state ----------------------------------------------------------------------------
function writeUrl() {
  if (location.hash.startsWith("#design=")) return; // a saved design's URL stays put
  const specs = S.specsForm.read().values;
  const st = {
    v: S.vehicle, p: S.lastParams, s: specs, m: fsfbMode(), poles: $("fsfb-poles").value,
    q: $("lqr-q").value, r: $("lqr-r").value, ga: S.gaJob, c: [...S.compare],
  };
  history.replaceState(null, "", `#s=${encodeState(st)}`);
}

function readUrl() {
  const h = location.hash;
  if (h.startsWith("#design=")) return { design: decodeURIComponent(h.slice(8)) };
  if (h.startsWith("#s=")) {
    try {
      return { state: decodeState(h.slice(3)) };
    } catch {
      banner("The link's design state could not be read; showing the paper's preset.", "info");
    }
  }
  return {};
}

function applyState(st) {
  setVehicle(st.v || "quarter-car");
  S.forms[S.vehicle].set(st.p || {});
  S.specsForm.set(st.s || {});
  const mode = document.querySelector(`input[name=fsfb-mode][value="${st.m}"]`);
  if (mode) mode.checked = true;
  if (typeof st.poles === "string") $("fsfb-poles").value = st.poles;
  if (typeof st.q === "string") $("lqr-q").value = st.q;
  if (typeof st.r === "string") $("lqr-r").value = st.r;
  if (st.ga) S.gaJob = { ...S.gaJob, ...st.ga };
  for (const id of st.c || []) S.compare.add(id);
}

// --- vehicle and tabs ------------------------------------------------------------------
function setVehicle(v) {
  S.vehicle = v;
  $("vehicle").value = v;
  for (const [k, f] of Object.entries(S.forms)) f.root.hidden = k !== v;
  const d = DEFAULT_LQR[v];
  if (parseListSafe($("lqr-q").value) !== (v === "quarter-car" ? 4 : 14)) {
    $("lqr-q").value = d.q;
    $("lqr-r").value = d.r;
  }
  const paper = document.querySelector("input[name=fsfb-mode][value=paper]");
  paper.disabled = v !== "quarter-car";
  if (v !== "quarter-car" && paper.checked) document.querySelector("input[name=fsfb-mode][value=specs]").checked = true;
}

function parseListSafe(text) {
  try {
    return parseList(text, "").length;
  } catch {
    return 0;
  }
}

function showTab(name) {
  for (const b of document.querySelectorAll(".tabs button")) b.setAttribute("aria-selected", String(b.dataset.tab === name));
  for (const t of document.querySelectorAll(".tab")) t.hidden = t.id !== `tab-${name}`;
  window.dispatchEvent(new Event("resize")); // Plotly sizes hidden plots on show
  if (name === "road") scheduleUpdate();
}

// --- start --------------------------------------------------------------------------------
async function init() {
  api.onBusy = (b) => { $("busy").hidden = !b; };
  try {
    S.presets = await api.presets();
  } catch (err) {
    banner(`Cannot load the presets: ${err.message}`);
    return;
  }
  const qForm = document.createElement("form");
  qForm.id = "params-quarter";
  qForm.className = "fields";
  const hForm = document.createElement("form");
  hForm.id = "params-half";
  hForm.className = "fields";
  $("params-form").replaceWith(qForm, hForm);
  S.forms["quarter-car"] = new NumberForm(qForm, S.presets.quarter_car.fields);
  S.forms["half-car"] = new NumberForm(hForm, S.presets.half_car.fields);
  S.specsForm = new NumberForm($("specs-form"), S.presets.specs.fields);
  const ga = S.presets.ga.defaults;
  const gaFields = {
    population: { value: ga.population, description: "Population", unit: "", minimum: 4, maximum: 2000 },
    generations: { value: ga.generations, description: "Generations", unit: "", minimum: 1, maximum: 1000 },
    elite_fraction: { value: ga.elite_fraction, description: "Elitist selection", unit: "", minimum: 0, maximum: 1, exclusive_minimum: true },
    crossover_fraction: { value: ga.crossover_fraction, description: "Crossover", unit: "", minimum: 0, maximum: 1 },
    mutation_fraction: { value: ga.mutation_fraction, description: "Mutation (1 gene)", unit: "", minimum: 0, maximum: 1 },
    seed: { value: ga.seed, description: "Seed", unit: "", minimum: 0, maximum: 2 ** 53 },
  };
  S.gaForm = new NumberForm($("ga-form"), gaFields);
  $("fsfb-poles").value = S.presets.fsfb_poles.map((p) => `${p[0]}, ${p[1]}`).join("\n");
  setVehicle("quarter-car");

  for (const f of Object.values(S.forms)) f.bindChange(scheduleUpdate);
  S.specsForm.bindChange(scheduleUpdate);
  $("vehicle").addEventListener("change", () => { setVehicle($("vehicle").value); scheduleUpdate(); });
  $("reset-preset").addEventListener("click", () => { S.forms[S.vehicle].reset(); S.specsForm.reset(); scheduleUpdate(); });
  $("design-btn").addEventListener("click", update);
  for (const r of document.querySelectorAll("input[name=fsfb-mode]")) r.addEventListener("change", scheduleUpdate);
  $("fsfb-poles").addEventListener("change", () => {
    document.querySelector("input[name=fsfb-mode][value=typed]").checked = true;
    scheduleUpdate();
  });
  $("lqr-q").addEventListener("change", scheduleUpdate);
  $("lqr-r").addEventListener("change", scheduleUpdate);
  $("ga-start").addEventListener("click", startGA);
  $("ga-cancel").addEventListener("click", async () => {
    const run = S.runs[S.runs.length - 1];
    if (!run) return;
    try {
      await api.cancelJob(run.id);
      $("ga-status").textContent = "cancelling…";
    } catch (err) {
      showError(err);
    }
  });
  $("design-save").addEventListener("click", saveDesign);
  $("export-csv").addEventListener("click", exportCSV);
  $("export-json").addEventListener("click", exportJSON);
  for (const b of document.querySelectorAll(".tabs button")) b.addEventListener("click", () => showTab(b.dataset.tab));
  plotGA($("plot-ga"), S.runs);
  new AnalysisView(api, () => ({ vehicle: S.vehicle, params: S.lastParams, controllers: S.lastControllers || {} }));

  await refreshDesigns();
  const url = readUrl();
  if (url.design) {
    await loadDesign(url.design);
  } else {
    if (url.state) applyState(url.state);
    await update();
  }
  document.body.dataset.ready = "true";
}

// hooks for the browser tests
window.studio = {
  dropStream: () => S.stream && S.stream.drop(),
  state: S,
};

init();
