// The road tab's simulations: the paper's bump road (Table 5) for every
// controller the comparison holds, and which of them are left off and why.
// The plot and table are views/road.js.

/** The outputs the road plot draws (those the vehicle has). */
const ROAD_OUTPUTS = ["body_velocity", "pitch"];
const ROAD_DT_S = 0.005;

/**
 * @typedef {object} RoadRequest what the bump road is simulated for
 * @property {import("./api.js").ApiClient} api
 * @property {object} bumpRoad the `bump_road` of GET /api/presets
 * @property {import("./vehicles.js").Vehicle} vehicle
 * @property {Record<string, number>} params parameter overrides
 * @property {Array<{kind: string, label: string, controller: object}>} entries the comparison's controllers
 * @property {(entry: object, scenario: object) => {scenario?: object}} scenario the scenario part of a body
 *   (output feedback adds its noise seed)
 */

/**
 * Simulate the bump road for the entries the road plot compares.
 * @param {RoadRequest} req
 * @returns {Promise<{results: Array<object>, left: Array<{label: string, reason: string}>}>} the simulated
 *   entries (each with its `sim`), and those left off with the reason
 */
export async function simulateRoad({ api, bumpRoad, vehicle: veh, params, entries, scenario: scenarioOf }) {
  // the road kind is required by the API (discriminated roads): without it every road run is a 422
  const road = { kind: "bumps", ...Object.fromEntries(Object.entries(bumpRoad.fields).map(([k, f]) => [k, f.value])) };
  const outputs = ROAD_OUTPUTS.filter((o) => veh.outputNames.includes(o));
  const shown = entries.filter((e) => veh.roadFsfb || e.kind !== "fsfb" || e.controller.kind === "design");
  const scenario = { road, duration_s: bumpRoad.duration_s, dt_s: ROAD_DT_S };
  const settled = await Promise.allSettled(
    shown.map((e) =>
      api
        .simulate({ vehicle: veh.name, params, controller: e.controller, outputs, ...scenarioOf(e, scenario) })
        .then((sim) => ({ ...e, sim })),
    ),
  );
  const left = entries
    .filter((e) => !shown.includes(e))
    .map((e) => ({ label: e.label, reason: veh.roadFsfbReason || "not simulated on this road" }));
  settled.forEach((r, i) => {
    if (r.status === "rejected") left.push({ label: shown[i].label, reason: r.reason?.message || String(r.reason) });
  });
  return { results: settled.filter((r) => r.status === "fulfilled").map((r) => r.value), left };
}
