# ruff: noqa: E501  (the lines of the generated script live in a template string)
"""Export a design as a MATLAB script (Control System Toolbox).

The same steps as :mod:`core.exports.python` in MATLAB syntax: the plant
with ``ss`` (state, input and output names set), ``lqr`` to recompute an
LQR gain from its weights (printed beside the embedded ``K``, which is the
one used so that the numbers match the engine), the controller and the
closed loop with ``ss``, the scenario simulated with ``lsim`` (``'foh'``,
the engine's interpolation) or, for a discrete controller, the sampled-data
loop written out with ``expm``; then ``stepinfo`` on a road step (2 %
settling threshold) beside the project's own metric definitions, which the
script computes in plain MATLAB.

The random sensor noise cannot be the engine's (MATLAB has no PCG64): the
script draws its own with ``rng(seed)`` and ``randn``, so noisy metrics agree
only statistically; with no noise (``NOISE_SEED = []``) they agree with the
engine's to rounding. An ISO 8608 road is embedded as its harmonics, so the
road itself is the engine's.

MATLAB is not available where this is built: the script is checked by the
MATLAB parser of MISS_HIT (``miss_hit_core``) in the tests.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from core.exports.description import DesignDescription, build_measurement, description_model
from core.models.iso8608 import ISO8608Road, synthesize

__all__ = ["matlab_script"]

Array = npt.NDArray[np.float64]


def _num(x: float) -> str:
    if not math.isfinite(x):
        return "Inf" if x > 0 else ("-Inf" if x < 0 else "NaN")
    return format(float(x), ".17g")


def _m(a: Any, rows: int | None = None, cols: int | None = None) -> str:
    """A MATLAB matrix literal (``zeros(r, c)`` when empty)."""
    if a is None:
        return "[]"
    M = np.atleast_2d(np.asarray(a, dtype=float))
    if M.size == 0:
        r = M.shape[0] if rows is None else rows
        c = M.shape[1] if cols is None else cols
        return f"zeros({r}, {c})"
    body = "; ...\n    ".join(" ".join(_num(x) for x in row) for row in M)
    return "[" + body + "]"


def _cell(names: list[str]) -> str:
    return "{" + ", ".join("'" + s.replace("'", "''") + "'" for s in names) + "}"


def matlab_script(desc: DesignDescription) -> str:
    """The MATLAB script of a design (see the module docstring)."""
    model = description_model(desc)
    meas = build_measurement(desc, model)
    c = desc.controller
    sc = desc.scenario
    n, mr = model.n_states, model.n_roads
    p = 0 if meas is None else meas.n_sensors
    road = sc.road.model_dump()
    road_fields = ", ".join(
        f"'{k}', {_num(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else repr(v).replace(chr(34), chr(39))}"
        for k, v in road.items()
        if v is not None and not isinstance(v, bool)
    )
    iso = "ISO_N = []; ISO_AMP = []; ISO_PHASE = [];"
    if isinstance(sc.road, ISO8608Road):
        prof = synthesize(sc.road)
        iso = (
            f"ISO_N = {_m(prof.n[None])};\nISO_AMP = {_m(prof.amplitude[None])};\n"
            f"ISO_PHASE = {_m(prof.phase[None])};"
        )
    kind = c.kind
    nc = 0 if c.Ac is None else c.Ac.shape[0]
    lqr_part = ""
    if kind == "state_feedback" and c.Q is not None and c.R is not None:
        lqr_part = f"""
% The LQR gain recomputed by MATLAB from the design weights (u = -K x):
Q = {_m(c.Q)};
R = {_m(c.R)};
K_matlab = lqr(A, B_U, Q, R);
fprintf('%% lqr vs embedded K: max relative difference %g\\n', max(abs(K_matlab - K)) / max(abs(K)));
"""
    seed = "[]" if sc.noise_seed is None else str(int(sc.noise_seed))
    text = f"""% {desc.name.replace(chr(10), " ")}: exported by Suspension Studio (MATLAB, Control System Toolbox).
% Vehicle: {desc.vehicle}. Controller: {kind} ({c.method or "-"}).
% Plant (physical form): x' = A x + B_u u + B_w w + B_wd w', y = C x + D_u u + D_w w,
% simulated in the shifted state x~ = x - B_wd w. State feedback u = -K x;
% output feedback xc' = Ac xc + Bc y, u = Cc xc + Dc y; discrete u[k] = Cc xi + Dc y[k],
% xi[k+1] = Ac xi + Bc y[k], u[k] applied DELAY_SAMPLES later, y[k] sees the force held
% before t_k. Sensor noise: white, two-sided intensity V = rho^2 / 2, drawn here with
% MATLAB's own generator (the engine's numbers agree exactly only without noise).

STATE_NAMES = {_cell(list(model.state_names))};
ROAD_NAMES = {_cell(list(model.road_names))};
OUTPUT_NAMES = {_cell(list(model.output_names))};
AXLE_POSITIONS_M = {_m(np.array(model.axle_positions_m)[None])};
A = {_m(model.A)};
B_U = {_m(model.B_u)};
B_W = {_m(model.B_w)};
B_WD = {_m(model.B_wd)};
C = {_m(model.C)};
D_U = {_m(model.D_u)};
D_W = {_m(model.D_w)};

SENSOR_NAMES = {_cell([] if meas is None else list(meas.names))};
CM = {_m(None if meas is None else meas.C, 0, n)};
DM_U = {_m(None if meas is None else meas.D_u, 0, 1)};
DM_W = {_m(None if meas is None else meas.D_w, 0, mr)};
DM_WD = {_m(None if meas is None else meas.D_wd, 0, mr)};
NOISE_DENSITY = {_m(None if meas is None else meas.noise_density[None], 1, 0)};

CONTROLLER_KIND = '{kind}';
K = {_m(c.K)};
AC = {_m(c.Ac, nc, nc)};
BC = {_m(c.Bc, nc, p)};
CC = {_m(c.Cc, 1, nc)};
DC = {_m(c.Dc, 1, p)};
SAMPLE_TIME_S = {_num(c.dt) if c.dt is not None else "[]"};
DELAY_SAMPLES = {int(c.delay_samples)};

ROAD = struct({road_fields});
{iso}
DURATION_S = {_num(sc.grid.duration_s)};
DT_S = {_num(sc.grid.dt_s)};
NOISE_SEED = {seed};
MAX_FORCE_N = {_num(desc.max_force_n)};
{lqr_part}
n = numel(STATE_NAMES); m = numel(ROAD_NAMES); p = numel(SENSOR_NAMES);
B_W_SHIFTED = B_W + A * B_WD;
D_W_SHIFTED = D_W + C * B_WD;

% ---- plant and controller -----------------------------------------------------
plant = ss(A, [B_W_SHIFTED, B_U], C, [D_W_SHIFTED, D_U]);
plant.StateName = STATE_NAMES;
plant.InputName = [ROAD_NAMES, {{'force'}}];
plant.OutputName = OUTPUT_NAMES;
if strcmp(CONTROLLER_KIND, 'state_feedback')
    controller = ss(-K);
elseif strcmp(CONTROLLER_KIND, 'discrete')
    controller = ss(AC, BC, CC, DC, SAMPLE_TIME_S);
else
    controller = ss(AC, BC, CC, DC);
end

T = round(DURATION_S / DT_S) + 1;
t = (0:T - 1)' * DT_S;
w = road_profile(t, ROAD, AXLE_POSITIONS_M, ISO_N, ISO_AMP, ISO_PHASE);
V = NOISE_DENSITY .^ 2 / 2;
is_step = strcmp(ROAD.kind, 'step');
ib = find(strcmp(OUTPUT_NAMES, 'body_position'));
y_final = [];

% ---- closed loop and simulation ----------------------------------------------
if strcmp(CONTROLLER_KIND, 'state_feedback')
    KE = K * B_WD;
    cl = ss(A - B_U * K, B_W_SHIFTED - B_U * KE, C - D_U * K, D_W_SHIFTED - D_U * KE);
    y = lsim(cl, w, t, zeros(n, 1), 'foh');
    if is_step
        dc = dcgain(cl);
        y_final = dc(ib, :) * w(1, :)';
    end
elseif strcmp(CONTROLLER_KIND, 'continuous')
    if isempty(NOISE_SEED)
        v = zeros(T, p);
    else
        rng(NOISE_SEED);
        v = randn(T, p) .* sqrt(V / DT_S);
    end
    E = 1 / (1 - DC * DM_U);
    Cy_w = CM * B_WD + DM_W;
    Ku_x = E * (DC * CM); Ku_c = E * CC;
    Ku_w = E * (CC * BC * DM_WD + DC * Cy_w); Ku_v = E * DC;
    Acl = [A + B_U * Ku_x, B_U * Ku_c; BC * (CM + DM_U * Ku_x), AC + BC * DM_U * Ku_c];
    Bcl = [B_W_SHIFTED + B_U * Ku_w, B_U * Ku_v; ...
           AC * BC * DM_WD + BC * (Cy_w + DM_U * Ku_w), BC * (eye(p) + DM_U * Ku_v)];
    Ccl = [C + D_U * Ku_x, D_U * Ku_c];
    Dcl = [D_W_SHIFTED + D_U * Ku_w, D_U * Ku_v];
    cl = ss(Acl, Bcl, Ccl, Dcl);
    y = lsim(cl, [w, v], t, zeros(size(Acl, 1), 1), 'foh');
    if is_step
        dc = Dcl(:, 1:m) - Ccl * (Acl \\ Bcl(:, 1:m));
        y_final = dc(ib, :) * w(1, :)';
    end
else
    [y, y_final] = sampled_data_response(t, w, V, A, B_U, B_W_SHIFTED, C, D_U, D_W_SHIFTED, ...
        B_WD, CM, DM_U, DM_W, DM_WD, AC, BC, CC, DC, SAMPLE_TIME_S, DELAY_SAMPLES, ...
        NOISE_SEED, is_step, ib);
end

% ---- metrics ------------------------------------------------------------------
force = y(:, strcmp(OUTPUT_NAMES, 'actuator_force'));
ws = y(:, strcmp(OUTPUT_NAMES, 'working_space'));
acc = y(:, strcmp(OUTPUT_NAMES, 'body_acceleration'));
fprintf('force_peak_n = %.17g\\n', max(abs(force)));
fprintf('working_space_peak_m = %.17g\\n', max(abs(ws)));
fprintf('body_accel_rms_m_s2 = %.17g\\n', sqrt(trapz(t, acc .^ 2) / (t(end) - t(1))));
fprintf('body_accel_peak_m_s2 = %.17g\\n', max(abs(acc)));
if is_step
    body = y(:, ib);
    [os_pct, ts, sse] = project_step_numbers(t, body, y_final, ROAD.amplitude_m);
    fprintf('body_position_overshoot_pct = %.17g\\n', os_pct);
    fprintf('body_position_settling_time_s = %.17g\\n', ts);
    fprintf('body_position_steady_state_error_pct = %.17g\\n', sse);
    S = stepinfo(body, t, y_final, 'SettlingTimeThreshold', 0.02);
    fprintf('%% stepinfo: Overshoot %.6g %%, SettlingTime %.6g s (its own definitions)\\n', ...
        S.Overshoot, S.SettlingTime);
end
if max(abs(force)) > MAX_FORCE_N
    fprintf('%% the peak force exceeds max_force_n = %g N (the linear run does not saturate)\\n', ...
        MAX_FORCE_N);
end

% ---- local functions -------------------------------------------------------------
function w = road_profile(t, ROAD, x, iso_n, iso_amp, iso_phase)
    T = numel(t);
    w = zeros(T, numel(x));
    switch ROAD.kind
        case 'step'
            w(:) = ROAD.amplitude_m;
        case 'bumps'
            for i = 1:numel(x)
                s = ROAD.speed_m_s * t - (ROAD.start_m - x(i));
                on = (s >= 0) & (s <= ROAD.n_bumps * ROAD.wavelength_m);
                w(on, i) = ROAD.height_m * sin(2 * pi * s(on) / ROAD.wavelength_m);
            end
        case 'half_cosine'
            for i = 1:numel(x)
                s = ROAD.speed_m_s * t - (ROAD.start_m - x(i));
                on = (s >= 0) & (s <= ROAD.length_m);
                w(on, i) = 0.5 * ROAD.height_m * (1 - cos(2 * pi * s(on) / ROAD.length_m));
            end
        otherwise % iso8608: embedded harmonics, delayed per axle, tapered ends
            for i = 1:numel(x)
                s = ROAD.speed_m_s * t - (max(x) - x(i));
                z = zeros(T, 1);
                for j = 1:2048:numel(iso_n)
                    jj = j:min(j + 2047, numel(iso_n));
                    z = z + cos(2 * pi * s * iso_n(jj) + iso_phase(jj)) * iso_amp(jj)';
                end
                win = double((s >= 0) & (s <= ROAD.length_m));
                edge = min(s, ROAD.length_m - s);
                ramp = (edge >= 0) & (edge < ROAD.taper_m);
                win(ramp) = 0.5 * (1 - cos(pi * edge(ramp) / ROAD.taper_m));
                w(:, i) = win .* z;
            end
    end
end

function [os_pct, ts, sse] = project_step_numbers(t, y, y_final, reference)
    % the project's definitions, against the step height h: the peak's rise above h,
    % the last exit of the 2 % band around h interpolated between samples, and the
    % steady-state error |h - y_final| / |h|
    h = abs(reference);
    sgn = 1; if reference < 0, sgn = -1; end
    os_pct = max(0, (max(y * sgn) - h) / h) * 100;
    dev = abs(y - reference) - 0.02 * h;
    k = find(dev > 0, 1, 'last');
    if isempty(k)
        ts = 0;
    elseif k == numel(y)
        ts = Inf;
    else
        ts = t(k) + dev(k) / (dev(k) - dev(k + 1)) * (t(k + 1) - t(k));
    end
    sse = abs(reference - y_final) / abs(reference) * 100;
end

function [y, y_final] = sampled_data_response(t, w, V, A, B_U, B_WS, C, D_U, D_WS, B_WD, CM, DM_U, ...
        DM_W, DM_WD, AC, BC, CC, DC, Ts, d, seed, is_step, ib)
    % continuous plant on the grid, force held over each sample period and delayed
    dt = t(2) - t(1);
    N = round(Ts / dt);
    T = numel(t); n = size(A, 1); m = size(B_WS, 2); p = size(CM, 1); nc = size(AC, 1);
    road_only = ss(A, B_WS, [C; eye(n)], [D_WS; zeros(n, m)]);
    Yr = lsim(road_only, w, t, zeros(n, 1), 'foh');
    Xr = Yr(:, size(C, 1) + 1:end);
    ks = 1:N:T;
    K_ = numel(ks);
    wdot = [zeros(1, m); diff(w) / dt];
    y_road = Xr(ks, :) * CM' + w(ks, :) * (CM * B_WD + DM_W)' + wdot(ks, :) * DM_WD';
    if isempty(seed)
        v = zeros(K_, p);
    else
        rng(seed);
        v = randn(K_, p) .* sqrt(V / Ts);
    end
    M1 = expm([A, B_U; zeros(1, n + 1)] * Ts);
    PhiS = M1(1:n, 1:n); GamS = M1(1:n, n + 1);
    xf = zeros(n, 1); xi = zeros(nc, 1);
    u_comp = zeros(K_, 1); u_app = zeros(K_, 1); Xf = zeros(K_, n);
    for k = 1:K_
        Xf(k, :) = xf';
        held_before = 0;
        if k > 1, held_before = u_app(k - 1); end
        yk = y_road(k, :)' + CM * xf + DM_U * held_before + v(k, :)';
        u = CC * xi + DC * yk;
        xi = AC * xi + BC * yk;
        u_comp(k) = u;
        if k > d, u_app(k) = u_comp(k - d); end
        xf = PhiS * xf + GamS * u_app(k);
    end
    M2 = expm([A, B_U; zeros(1, n + 1)] * dt);
    Phi1 = M2(1:n, 1:n); Gam1 = M2(1:n, n + 1);
    Xfine = zeros(K_ * N, n);
    for k = 1:K_
        x = Xf(k, :)';
        for i = 1:N
            Xfine((k - 1) * N + i, :) = x';
            x = Phi1 * x + Gam1 * u_app(k);
        end
    end
    Xfine = Xfine(1:T, :);
    ufine = repelem(u_app, N); ufine = ufine(1:T);
    y = Yr(:, 1:size(C, 1)) + Xfine * C' + ufine * D_U';
    y_final = [];
    if is_step
        w0 = w(1, :)';
        Nn = n + nc + 1; M = zeros(Nn); rhs = zeros(Nn, 1);
        y_w = (CM * B_WD + DM_W) * w0;
        M(1:n, 1:n) = A; M(1:n, end) = B_U; rhs(1:n) = -B_WS * w0;
        M(n + 1:n + nc, 1:n) = BC * CM; M(n + 1:n + nc, n + 1:n + nc) = AC - eye(nc);
        M(n + 1:n + nc, end) = BC * DM_U; rhs(n + 1:n + nc) = -BC * y_w;
        M(end, 1:n) = DC * CM; M(end, n + 1:n + nc) = CC;
        M(end, end) = DC * DM_U - 1; rhs(end) = -DC * y_w;
        s = M \\ rhs;
        yss = C * s(1:n) + D_WS * w0 + D_U * s(end);
        y_final = yss(ib);
    end
end
"""
    return text
