# ruff: noqa: E501  (the lines of the generated script live in a template string)
"""Export a design as a runnable python-control script.

The script embeds the plant in physical form (with its state, road and
output names), the sensors, the controller and the scenario; builds the
plant, the controller and the closed loop as ``control.StateSpace``
objects; simulates the scenario (``control.forced_response`` for a
continuous loop; the sampled-data loop by hand for a discrete controller,
the road part again by ``forced_response``); and prints the metrics of
:mod:`core.output_feedback.loop_metrics`, one ``name = value`` line each (``repr`` of the
float, ``None`` where not applicable), computed with plain numpy exactly as
the engine does. The sensor noise is regenerated from the seed with
``numpy.random.default_rng`` in the engine's order, so the numbers agree.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.exports.description import DesignDescription, build_measurement, description_model
from core.models.iso8608 import ISO8608Road

__all__ = ["python_script"]


def _lit(a: Any) -> str:
    if a is None:
        return "None"
    return repr(np.asarray(a, dtype=float).tolist())


_TEMPLATE = r'''#!/usr/bin/env python3
"""@@NAME@@: exported by Suspension Studio.

Vehicle: @@VEHICLE@@. Controller: @@KIND@@ (@@METHOD@@).
Run:  python @@FILE@@        (needs numpy, scipy and python-control >= 0.10)

Plant (physical form): x' = A x + B_u u + B_w w + B_wd w', y = C x + D_u u + D_w w,
u the actuator force [N], w the road under each axle [m]. Simulated in the
shifted state x~ = x - B_wd w, where the road enters as a displacement only.
Conventions: state feedback u = -K x; output feedback xc' = Ac xc + Bc y,
u = Cc xc + Dc y; discrete u[k] = Cc xi + Dc y[k], xi[k+1] = Ac xi + Bc y[k],
u[k] applied DELAY_SAMPLES samples after y[k], y[k] seeing the force held
before t_k. Sensor noise: white, two-sided intensity V = rho^2 / 2.
"""

import math

import control
import numpy as np
from scipy import linalg

# ---- design data (embedded) -------------------------------------------------
VEHICLE = @@VEHICLE_LIT@@
PARAMS = @@PARAMS@@
STATE_NAMES = @@STATE_NAMES@@
ROAD_NAMES = @@ROAD_NAMES@@
OUTPUT_NAMES = @@OUTPUT_NAMES@@
AXLE_POSITIONS_M = @@AXLES@@
A = np.array(@@A@@)
B_U = np.array(@@B_U@@)
B_W = np.array(@@B_W@@)
B_WD = np.array(@@B_WD@@)
C = np.array(@@C@@)
D_U = np.array(@@D_U@@)
D_W = np.array(@@D_W@@)

SENSOR_NAMES = @@SENSOR_NAMES@@
CM = np.array(@@CM@@).reshape(len(SENSOR_NAMES), len(STATE_NAMES))
DM_U = np.array(@@DM_U@@).reshape(len(SENSOR_NAMES), 1)
DM_W = np.array(@@DM_W@@).reshape(len(SENSOR_NAMES), len(ROAD_NAMES))
DM_WD = np.array(@@DM_WD@@).reshape(len(SENSOR_NAMES), len(ROAD_NAMES))
NOISE_DENSITY = np.array(@@NOISE@@)  # one-sided rho [unit/sqrt(Hz)] of each sensor

CONTROLLER_KIND = @@KIND_LIT@@
K = @@K@@
AC = @@AC@@
BC = @@BC@@
CC = @@CC@@
DC = @@DC@@
BU = @@BU@@
SAMPLE_TIME_S = @@DT@@
DELAY_SAMPLES = @@DELAY@@

ROAD = @@ROAD@@
ISO_HARMONICS = @@ISO@@  # (n [cycle/m], amplitude [m], phase [rad]) of an ISO 8608 road
DURATION_S = @@DURATION@@
DT_S = @@GRID_DT@@
NOISE_SEED = @@SEED@@
MAX_FORCE_N = @@MAX_FORCE@@


def mat(a, rows, cols):
    return np.asarray(a, dtype=float).reshape(rows, cols)


# ---- road ------------------------------------------------------------------
def road_profile(t):
    """Road under each axle [m], one column per axle."""
    x = np.asarray(AXLE_POSITIONS_M, dtype=float)
    kind = ROAD["kind"]
    if kind == "step":
        return np.full((t.size, x.size), ROAD["amplitude_m"])
    if kind in ("bumps", "half_cosine"):
        s = ROAD["speed_m_s"] * t[:, None] - (ROAD["start_m"] - x[None, :])
        if kind == "bumps":
            span = ROAD["n_bumps"] * ROAD["wavelength_m"]
            on = (s >= 0) & (s <= span)
            return np.where(on, ROAD["height_m"] * np.sin(2 * np.pi * s / ROAD["wavelength_m"]), 0.0)
        on = (s >= 0) & (s <= ROAD["length_m"])
        return np.where(on, 0.5 * ROAD["height_m"] * (1 - np.cos(2 * np.pi * s / ROAD["length_m"])), 0.0)
    # ISO 8608: the same harmonics under every axle, delayed by the wheelbase, tapered ends
    n, amp, phase = (np.asarray(v, dtype=float) for v in ISO_HARMONICS)
    length, taper = ROAD["length_m"], ROAD["taper_m"]
    out = np.empty((t.size, x.size))
    for i, xi in enumerate(x):
        s = ROAD["speed_m_s"] * t - (x.max() - xi)
        z = np.zeros(t.size)
        for j in range(0, n.size, 2048):
            z += np.cos(2 * np.pi * np.outer(s, n[j:j + 2048]) + phase[j:j + 2048]) @ amp[j:j + 2048]
        win = ((s >= 0) & (s <= length)).astype(float)
        if taper > 0:
            edge = np.minimum(s, length - s)
            ramp = (edge >= 0) & (edge < taper)
            win = np.where(ramp, 0.5 * (1 - np.cos(np.pi * np.clip(edge, 0, taper) / taper)), win)
        out[:, i] = win * z
    return out


# ---- plant, controller, closed loop -----------------------------------------
n, m, p = len(STATE_NAMES), len(ROAD_NAMES), len(SENSOR_NAMES)
B_W_SHIFTED = B_W + A @ B_WD
D_W_SHIFTED = D_W + C @ B_WD


def plant():
    """The vehicle in the shifted state: inputs [roads, force], outputs the model outputs."""
    return control.ss(
        A, np.hstack([B_W_SHIFTED, B_U]), C, np.hstack([D_W_SHIFTED, D_U]),
        states=STATE_NAMES, inputs=[*ROAD_NAMES, "force"], outputs=OUTPUT_NAMES, name="plant",
    )


def controller():
    """The controller y -> u as a python-control system."""
    if CONTROLLER_KIND == "state_feedback":
        return control.ss([], [], [], -mat(K, 1, n), inputs=STATE_NAMES, outputs=["force"])
    nc = len(AC)
    args = (mat(AC, nc, nc), mat(BC, nc, p), mat(CC, 1, nc), mat(DC, 1, p))
    if CONTROLLER_KIND == "discrete":
        return control.ss(*args, SAMPLE_TIME_S, inputs=SENSOR_NAMES, outputs=["force"])
    return control.ss(*args, inputs=SENSOR_NAMES, outputs=["force"])


def closed_loop():
    """The continuous loop in [x~; xc~] with inputs [roads, sensor noise]."""
    if CONTROLLER_KIND == "state_feedback":
        Kx = mat(K, 1, n)
        KE = Kx @ B_WD
        return control.ss(A - B_U @ Kx, B_W_SHIFTED - B_U @ KE, C - D_U @ Kx,
                          D_W_SHIFTED - D_U @ KE, inputs=ROAD_NAMES, outputs=OUTPUT_NAMES)
    nc = len(AC)
    Ac, Bc, Cc, Dc = mat(AC, nc, nc), mat(BC, nc, p), mat(CC, 1, nc), mat(DC, 1, p)
    E = 1.0 / (1.0 - float((Dc @ DM_U)[0, 0]))
    # u = Ku_x x~ + Ku_c xc~ + Ku_w w + Ku_v v  (xc~ = xc - Bc DM_WD w absorbs the road velocity)
    Cy_w = CM @ B_WD + DM_W
    Ku_x, Ku_c = E * (Dc @ CM), E * Cc
    Ku_w, Ku_v = E * (Cc @ Bc @ DM_WD + Dc @ Cy_w), E * Dc
    Acl = np.block([[A + B_U @ Ku_x, B_U @ Ku_c],
                    [Bc @ (CM + DM_U @ Ku_x), Ac + Bc @ DM_U @ Ku_c]])
    Bcl = np.block([[B_W_SHIFTED + B_U @ Ku_w, B_U @ Ku_v],
                    [Ac @ Bc @ DM_WD + Bc @ (Cy_w + DM_U @ Ku_w), Bc @ (np.eye(p) + DM_U @ Ku_v)]])
    Ccl = np.hstack([C + D_U @ Ku_x, D_U @ Ku_c])
    Dcl = np.hstack([D_W_SHIFTED + D_U @ Ku_w, D_U @ Ku_v])
    return control.ss(Acl, Bcl, Ccl, Dcl, inputs=[*ROAD_NAMES, *SENSOR_NAMES], outputs=OUTPUT_NAMES)


def zoh(Am, Bm, dt):
    k = Bm.shape[1]
    M = np.zeros((Am.shape[0] + k, Am.shape[0] + k))
    M[: Am.shape[0], : Am.shape[0]] = Am * dt
    M[: Am.shape[0], Am.shape[0]:] = Bm * dt
    Ed = linalg.expm(M)
    return Ed[: Am.shape[0], : Am.shape[0]], Ed[: Am.shape[0], Am.shape[0]:]


# ---- simulation ---------------------------------------------------------------
def simulate():
    """Outputs on the grid and the final body position of a road step (or None)."""
    T = round(DURATION_S / DT_S) + 1
    t = np.arange(T, dtype=np.float64) * np.float64(DT_S)
    w = road_profile(t)
    step = ROAD["kind"] == "step"
    ib = OUTPUT_NAMES.index("body_position")
    if CONTROLLER_KIND == "state_feedback":
        cl = closed_loop()
        y = control.forced_response(cl, T=t, U=w.T).outputs
        yf = float((cl.D - cl.C @ np.linalg.solve(cl.A, cl.B))[ib] @ w[0]) if step else None
        return t, y, yf
    rho2 = NOISE_DENSITY**2 / 2.0  # V
    if CONTROLLER_KIND == "continuous":
        if NOISE_SEED is None:
            v = np.zeros((T, p))
        else:
            v = np.random.default_rng(NOISE_SEED).standard_normal((T, p)) * np.sqrt(rho2 / DT_S)
        cl = closed_loop()
        y = control.forced_response(cl, T=t, U=np.hstack([w, v]).T).outputs
        dc = cl.D[:, :m] - cl.C @ np.linalg.solve(cl.A, cl.B[:, :m])
        return t, y, (float(dc[ib] @ w[0]) if step else None)
    return sampled_data_response(t, w, rho2, step, ib)


def sampled_data_response(t, w, rho2, step, ib):
    """Continuous plant on the grid, force held over each sample and delayed."""
    N = round(SAMPLE_TIME_S / DT_S)
    T = t.size
    road_only = control.ss(A, B_W_SHIFTED, np.vstack([C, np.eye(n)]),
                           np.vstack([D_W_SHIFTED, np.zeros((n, m))]))
    Yr = control.forced_response(road_only, T=t, U=w.T).outputs
    Xr = Yr[len(OUTPUT_NAMES):].T
    ks = np.arange(0, T, N)
    wdot = np.zeros_like(w)
    wdot[1:] = (w[1:] - w[:-1]) / DT_S
    y_road = Xr[ks] @ CM.T + w[ks] @ (CM @ B_WD + DM_W).T + wdot[ks] @ DM_WD.T
    K_ = ks.size
    if NOISE_SEED is None:
        v = np.zeros((K_, p))
    else:
        v = np.random.default_rng(NOISE_SEED).standard_normal((K_, p)) * np.sqrt(rho2 / SAMPLE_TIME_S)
    nc = len(AC)
    Ac, Bc, Cc, Dc = mat(AC, nc, nc), mat(BC, nc, p), mat(CC, 1, nc), mat(DC, 1, p)
    Bu = mat(BU, nc, 1)
    PhiS, GamS = zoh(A, B_U, SAMPLE_TIME_S)
    xf, xi = np.zeros(n), np.zeros(nc)
    u_comp, u_app, Xf = np.zeros(K_), np.zeros(K_), np.empty((K_, n))
    for k in range(K_):
        Xf[k] = xf
        held_before = u_app[k - 1] if k >= 1 else 0.0
        y = y_road[k] + CM @ xf + DM_U[:, 0] * held_before + v[k]
        u = float(Cc[0] @ xi + Dc[0] @ y)
        xi = Ac @ xi + Bc @ y + Bu[:, 0] * (u - u)  # linear run: no saturation here
        u_comp[k] = u
        u_app[k] = u_comp[k - DELAY_SAMPLES] if k >= DELAY_SAMPLES else 0.0
        xf = PhiS @ xf + GamS[:, 0] * u_app[k]
    Phi1, Gam1 = zoh(A, B_U, DT_S)
    Phis, Gams = np.empty((N, n, n)), np.empty((N, n))
    Phis[0], Gams[0] = np.eye(n), 0.0
    for i in range(1, N):
        Phis[i] = Phi1 @ Phis[i - 1]
        Gams[i] = Phi1 @ Gams[i - 1] + Gam1[:, 0]
    Xfine = (np.einsum("inm,km->kin", Phis, Xf) + Gams[None] * u_app[:, None, None]).reshape(K_ * N, n)[:T]
    ufine = np.repeat(u_app, N)[:T]
    y = Yr[: len(OUTPUT_NAMES)] + C @ Xfine.T + D_U @ ufine[None]
    yf = steady_body(w[0], Ac, Bc, Cc, Dc)[ib] if step else None
    return t, y, yf


def steady_body(w0, Ac, Bc, Cc, Dc):
    """Outputs in the steady state of a constant road (sampled loop)."""
    nc = Ac.shape[0]
    Nn = n + nc + 1
    M, rhs = np.zeros((Nn, Nn)), np.zeros(Nn)
    y_w = (CM @ B_WD + DM_W) @ w0
    M[:n, :n], M[:n, -1:], rhs[:n] = A, B_U, -B_W_SHIFTED @ w0
    M[n:n + nc, :n], M[n:n + nc, n:n + nc] = Bc @ CM, Ac - np.eye(nc)
    M[n:n + nc, -1:], rhs[n:n + nc] = Bc @ DM_U, -Bc @ y_w
    M[-1, :n], M[-1, n:n + nc] = (Dc @ CM)[0], Cc[0]
    M[-1, -1], rhs[-1] = float((Dc @ DM_U)[0, 0]) - 1.0, -float((Dc @ y_w)[0])
    s = np.linalg.solve(M, rhs)
    return C @ s[:n] + D_W_SHIFTED @ w0 + D_U[:, 0] * s[-1]


# ---- metrics (plain numpy, as the engine computes them) ----------------------
def trapezoid(y, dx):
    return float(np.sum((y[1:] + y[:-1]) * dx / 2.0))


def step_response_numbers(t, y, y_final, reference):
    """Against the step height: overshoot [%], 2 % settling time [s] (None if not settled),
    steady-state error [%]."""
    h = abs(reference)
    sgn = -1.0 if reference < 0 else 1.0
    overshoot = max(0.0, (float(np.max(y * sgn)) - h) / h) * 100.0
    dev = np.abs(y - reference) - 0.02 * h
    outside = np.flatnonzero(dev > 0)
    if outside.size == 0:
        ts = 0.0
    elif outside[-1] == y.size - 1:
        ts = math.inf
    else:
        k = outside[-1]
        ts = t[k] + dev[k] / (dev[k] - dev[k + 1]) * (t[k + 1] - t[k])
    sse = abs(reference - y_final) / abs(reference) * 100.0
    return float(overshoot), (float(ts) if math.isfinite(ts) else None), float(sse)


def metrics(t, y, yf):
    out = {name: y[i] for i, name in enumerate(OUTPUT_NAMES)}
    dt = float(t[1] - t[0])
    a = out["body_acceleration"]
    res = {
        "force_peak_n": float(np.max(np.abs(out["actuator_force"]))),
        "working_space_peak_m": float(np.max(np.abs(out["working_space"]))),
        "body_accel_rms_m_s2": math.sqrt(float(np.trapezoid(a**2, dx=dt) if hasattr(np, "trapezoid") else trapezoid(a**2, dt)) / (dt * (a.size - 1))),
        "body_accel_peak_m_s2": float(np.max(np.abs(a))),
        "body_position_overshoot_pct": None,
        "body_position_settling_time_s": None,
        "body_position_steady_state_error_pct": None,
    }
    if ROAD["kind"] == "step":
        os_, ts, sse = step_response_numbers(t, out["body_position"], yf, ROAD["amplitude_m"])
        res.update(body_position_overshoot_pct=float(os_), body_position_settling_time_s=ts, body_position_steady_state_error_pct=float(sse))
    return res


def main():
    P, K_sys = plant(), controller()
    print(f"# plant: {P.nstates} states, controller: {K_sys.nstates} states"
          f"{'' if K_sys.dt in (0, None) else f', dt = {K_sys.dt} s, delay {DELAY_SAMPLES} sample(s)'}")
    if CONTROLLER_KIND != "discrete":
        poles = control.poles(closed_loop())
        print(f"# closed loop stable: {bool(np.all(poles.real < 0))}")
    t, y, yf = simulate()
    res = metrics(t, y, yf)
    for key, value in res.items():
        print(f"{key} = {value!r}")
    if res["force_peak_n"] > MAX_FORCE_N:
        print(f"# the peak force exceeds max_force_n = {MAX_FORCE_N!r} N (the linear run does not saturate)")


if __name__ == "__main__":
    main()
'''


def python_script(desc: DesignDescription, metrics: dict[str, float | None]) -> str:
    """The python-control script of a design.

    Parameters
    ----------
    desc : DesignDescription
    metrics : dict
        The engine's metrics (:func:`core.exports.description.engine_metrics`), written in
        the script's docstring for comparison.

    Returns
    -------
    str
    """
    model = description_model(desc)
    meas = build_measurement(desc, model)
    c = desc.controller
    sc = desc.scenario
    iso = "None"
    if isinstance(sc.road, ISO8608Road):
        from core.models.iso8608 import synthesize

        prof = synthesize(sc.road)
        iso = f"({_lit(prof.n)}, {_lit(prof.amplitude)}, {_lit(prof.phase)})"
    p = 0 if meas is None else meas.n_sensors
    n, mr = model.n_states, model.n_roads
    repl = {
        "@@NAME@@": desc.name.replace('"', "'"),
        "@@VEHICLE@@": desc.vehicle,
        "@@KIND@@": c.kind,
        "@@METHOD@@": c.method or "-",
        "@@FILE@@": "<this file>",
        "@@VEHICLE_LIT@@": repr(desc.vehicle),
        "@@PARAMS@@": repr(dict(desc.params)),
        "@@STATE_NAMES@@": repr(list(model.state_names)),
        "@@ROAD_NAMES@@": repr(list(model.road_names)),
        "@@OUTPUT_NAMES@@": repr(list(model.output_names)),
        "@@AXLES@@": repr(list(model.axle_positions_m)),
        "@@A@@": _lit(model.A),
        "@@B_U@@": _lit(model.B_u),
        "@@B_W@@": _lit(model.B_w),
        "@@B_WD@@": _lit(model.B_wd),
        "@@C@@": _lit(model.C),
        "@@D_U@@": _lit(model.D_u),
        "@@D_W@@": _lit(model.D_w),
        "@@SENSOR_NAMES@@": repr([] if meas is None else list(meas.names)),
        "@@CM@@": _lit(np.zeros((0, n)) if meas is None else meas.C),
        "@@DM_U@@": _lit(np.zeros((p, 1)) if meas is None else meas.D_u),
        "@@DM_W@@": _lit(np.zeros((0, mr)) if meas is None else meas.D_w),
        "@@DM_WD@@": _lit(np.zeros((0, mr)) if meas is None else meas.D_wd),
        "@@NOISE@@": _lit(np.zeros(0) if meas is None else meas.noise_density),
        "@@KIND_LIT@@": repr(c.kind),
        "@@K@@": _lit(c.K),
        "@@AC@@": _lit(c.Ac),
        "@@BC@@": _lit(c.Bc),
        "@@CC@@": _lit(c.Cc),
        "@@DC@@": _lit(c.Dc),
        "@@BU@@": _lit(c.Bu),
        "@@DT@@": repr(c.dt),
        "@@DELAY@@": repr(int(c.delay_samples)),
        "@@ROAD@@": repr(sc.road.model_dump()),
        "@@ISO@@": iso,
        "@@DURATION@@": repr(float(sc.grid.duration_s)),
        "@@GRID_DT@@": repr(float(sc.grid.dt_s)),
        "@@SEED@@": repr(sc.noise_seed),
        "@@MAX_FORCE@@": repr(float(desc.max_force_n)),
    }
    text = _TEMPLATE
    for k, v in repl.items():
        text = text.replace(k, v)
    lines = "\n".join(f"    {k} = {v!r}" for k, v in metrics.items())
    return text.replace(
        '"""\n\nimport math',
        f"\nThe engine computed for this scenario:\n{lines}\n" + '"""\n\nimport math',
        1,
    )
