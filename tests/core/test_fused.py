"""The fused simulate-and-accumulate path against the trajectory path it replaces."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from scipy import linalg

from core.base.errors import ScenarioError, SimulationError
from core.models.loop import ClosedLoop, stack_closed_loops
from core.models.model import StateSpaceModel
from core.models.params import StepRoad
from core.models.presets import PAPER_BUMP_ROAD
from core.models.roads import road_profile
from core.numerics.batch_lqr import lqr_batch
from core.numerics.foh import discretize_foh, foh_trajectories
from core.numerics.statistics import rms
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import ga_problem, weights_from_genes
from core.simulation import fused
from core.simulation.comfort import wk_weighted_output
from core.simulation.evaluation import SETTLING_BAND, _step_metrics
from core.simulation.fused import SimStats, fused_statistics

RTOL = 1e-9  # issue 16: the fused and the trajectory paths agree within 1e-9 relative

ROWS = {
    "quarter-car": ("body_position", "body_acceleration", "working_space", "actuator_force"),
    "half-car": ("body_position", "pitch", "body_acceleration", "working_space", "actuator_force"),
}


def _loops(vehicle: str, model: StateSpaceModel, n: int = 120) -> ClosedLoop:
    """``n`` random stabilising LQR gains (the GA's weights) and the passive suspension."""
    p = ga_problem(GAConfig(vehicle=vehicle))
    genes = np.random.default_rng(16).uniform(p.lo, p.hi, (n, 5))
    Q, R = weights_from_genes(p, genes)
    sol = lqr_batch(model.A, model.B_u, Q, R)
    assert sol.ok.all()
    K = np.concatenate([sol.K, np.zeros((1, 1, model.n_states))])
    return stack_closed_loops(model, K)


def _grid(vehicle: str, road: str, model: StateSpaceModel) -> tuple[np.ndarray, float]:
    dt = 1e-3 if vehicle == "quarter-car" else 5e-3
    horizon = 5.0 if road == "step" else 10.0
    t = np.arange(round(horizon / dt) + 1) * dt
    profile = StepRoad(amplitude_m=1.0) if road == "step" else PAPER_BUMP_ROAD
    return road_profile(profile, t, model.axle_positions_m), dt


def _close(a: np.ndarray, b: np.ndarray, scale: np.ndarray, name: str) -> None:
    """``|a - b| <= RTOL * scale`` (the row's peak: a maximum near zero is no relative scale)."""
    err = np.abs(a - b) / np.where(scale > 0, scale, 1.0)
    assert float(np.max(err)) <= RTOL, (name, float(np.max(err)))


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
@pytest.mark.parametrize("road", ["step", "bumps"])
def test_fused_equals_trajectory_path(
    vehicle: str, road: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: foh_trajectories (itself held to control.forced_response at 1e-9) and the
    # reductions of core.numerics.lyapunov on its stored trajectories
    model = qcar if vehicle == "quarter-car" else hcar
    cl = _loops(vehicle, model)
    rows = [model.output_index(r) for r in ROWS[vehicle]]
    C, D = cl.C[:, rows], cl.D[:, rows]
    w, dt = _grid(vehicle, road, model)
    T = w.shape[0]
    t = np.arange(T) * dt
    Y = foh_trajectories(cl.A, cl.B, C, D, w, dt)
    if road == "step":
        # the body position settles to its DC value: step metrics as core.simulation.response does
        yf = (D[:, 0] - np.einsum("kn,kn...->k...", C[:, 0], np.linalg.solve(cl.A, cl.B))) @ w[0]
        band = SETTLING_BAND * np.abs(yf)
    else:
        # a bump road settles back to zero: step_metrics' band is then 2 % of the peak
        yf = np.zeros(Y.shape[0])
        band = SETTLING_BAND * np.max(np.abs(Y[:, 0]), axis=1)
    sgn = np.where(yf < 0, -1.0, 1.0)
    levels = np.stack([0.1 * np.abs(yf), 0.9 * np.abs(yf)], axis=1)
    st = fused_statistics(
        cl.A, cl.B, C, D, w, dt, step_row=0, center=yf, band=band, levels=levels,
        level_sign=sgn, keep=[1, 0],
    )  # fmt: skip
    scale = np.max(np.abs(Y), axis=2)
    _close(st.peak_abs, scale, scale, "peak_abs")
    _close(st.max, Y.max(axis=2), scale, "max")
    _close(st.min, Y.min(axis=2), scale, "min")
    # the first maximum: the sample there equals the maximum (ties at a plateau may differ)
    at_max = np.take_along_axis(Y, st.argmax[..., None], axis=2)[..., 0]
    at_min = np.take_along_axis(Y, st.argmin[..., None], axis=2)[..., 0]
    _close(at_max, Y.max(axis=2), scale, "Y[argmax]")
    _close(at_min, Y.min(axis=2), scale, "Y[argmin]")
    np.testing.assert_allclose(st.rms, rms(Y, dt), rtol=RTOL, atol=0)
    np.testing.assert_allclose(st.sq_integral, np.trapezoid(Y**2, dx=dt, axis=2), rtol=RTOL, atol=0)
    assert st.duration_s == pytest.approx(dt * (T - 1), rel=1e-15)
    # the kernel's characteristics relative to the final value (MATLAB stepinfo's)
    keys = {
        "body_position_settling_time_final_s",
        "body_position_rise_time_s",
        "body_position_overshoot_final_pct",
    }
    sm = _step_metrics(t, Y[:, 0], yf, 1.0, keys)
    assert st.settling_time_s is not None and st.level_time_s is not None
    np.testing.assert_allclose(
        st.settling_time_s, sm["body_position_settling_time_final_s"], rtol=RTOL, atol=0
    )
    if road == "step":
        rise = st.level_time_s[:, 1] - st.level_time_s[:, 0]
        np.testing.assert_allclose(rise, sm["body_position_rise_time_s"], rtol=RTOL, atol=1e-12)
        top = np.where(sgn > 0, st.max[:, 0], -st.min[:, 0])
        overshoot = np.maximum(0.0, (top - np.abs(yf)) / np.abs(yf)) * 100.0
        np.testing.assert_allclose(
            overshoot, sm["body_position_overshoot_final_pct"], rtol=RTOL, atol=1e-10
        )
    assert st.trajectories is not None and st.keep == (1, 0)
    _close(st.trajectories, Y[:, [1, 0]], scale[:, [1, 0], None], "trajectories")


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
@pytest.mark.parametrize("road", ["step", "bumps"])
def test_wk_rows_equal_wk_weighted_output(
    vehicle: str, road: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: core.simulation.comfort.wk_weighted_output, one candidate at a time
    model = qcar if vehicle == "quarter-car" else hcar
    n = 12
    p = ga_problem(GAConfig(vehicle=vehicle))
    genes = np.random.default_rng(3).uniform(p.lo, p.hi, (n, 5))
    sol = lqr_batch(model.A, model.B_u, *weights_from_genes(p, genes))
    cl = stack_closed_loops(model, sol.K)
    names = ("body_acceleration", "actuator_force")
    rows = [model.output_index(r) for r in names]
    w, dt = _grid(vehicle, road, model)
    st = fused_statistics(cl.A, cl.B, cl.C[:, rows], cl.D[:, rows], w, dt, wk_rows=[0, 1], keep=[2])
    assert st.peak_abs.shape == (n, 4)
    for j, name in enumerate(names):
        ref = np.array([wk_weighted_output(model, sol.K[i], w, dt, output=name) for i in range(n)])
        scale = np.max(np.abs(ref), axis=1)
        _close(st.peak_abs[:, 2 + j], scale, scale, f"Wk peak {name}")
        np.testing.assert_allclose(st.rms[:, 2 + j], rms(ref, dt), rtol=RTOL, atol=0)
        if j == 0:
            assert st.trajectories is not None
            _close(st.trajectories[:, 0], ref, scale[:, None], "Wk trajectory")


def test_analytic_first_order_lag() -> None:
    # reference: y = 1 - exp(-t): settling ln(50), rise ln(9), int_0^T y^2 in closed form
    A, B = np.array([[[-1.0]]]), np.array([[[1.0]]])
    C, D = np.array([[[1.0]]]), np.zeros((1, 1, 1))
    dt, T = 1e-3, 10_001
    st = fused_statistics(
        A, B, C, D, np.ones((T, 1)), dt, step_row=0, center=[1.0], band=[0.02],
        levels=[[0.1, 0.9]],
    )  # fmt: skip
    assert st.settling_time_s is not None and st.level_time_s is not None
    # linear interpolation of a smooth curve: error O(dt^2)
    assert st.settling_time_s[0] == pytest.approx(np.log(50.0), abs=1e-6)
    assert st.level_time_s[0, 1] - st.level_time_s[0, 0] == pytest.approx(np.log(9.0), abs=1e-6)
    Tf = dt * (T - 1)
    exact = Tf - 2 * (1 - np.exp(-Tf)) + 0.5 * (1 - np.exp(-2 * Tf))
    assert st.sq_integral[0, 0] == pytest.approx(exact, rel=1e-6)  # trapezoid: O(dt^2)
    assert st.max[0, 0] == pytest.approx(1 - np.exp(-Tf), rel=1e-12)
    assert st.argmax[0, 0] == T - 1 and st.argmin[0, 0] == 0


def test_settling_never_outside_and_still_outside() -> None:
    # reference: core.numerics.lyapunov.step_metrics' rule: 0 if never outside, inf if outside at
    # the end
    A, B = np.array([[[-1.0]], [[-0.1]]]), np.array([[[1.0]], [[0.1]]])
    C, D = np.ones((2, 1, 1)), np.zeros((2, 1, 1))
    st = fused_statistics(
        A, B, C, D, np.ones((2001, 1)), 1e-3, step_row=0, center=[1.0, 1.0], band=[5.0, 0.02],
        levels=[[2.0], [0.05]],
    )  # fmt: skip
    assert st.settling_time_s is not None and st.level_time_s is not None
    assert st.settling_time_s[0] == 0.0
    assert st.settling_time_s[1] == np.inf
    assert st.level_time_s[0, 0] == np.inf  # never reaches 2
    # y = 1 - exp(-0.1 t) reaches 0.05 at -10 ln(0.95)
    assert st.level_time_s[1, 0] == pytest.approx(-10 * np.log(0.95), abs=1e-7)


def test_groups_initial_state_and_short_runs(qcar: StateSpaceModel) -> None:
    # reference: foh_trajectories from the same initial state; more candidates than one group,
    # and an input whose constant stretches are shorter than the doubling threshold
    cl = _loops("quarter-car", qcar, n=fused._GROUP + 7)
    N = cl.A.shape[0]
    rng = np.random.default_rng(5)
    x0 = rng.normal(0, 0.05, (N, qcar.n_states))
    t = np.arange(3001) * 1e-3
    w = np.where((t > 0.2) & (t < 0.5), 0.1, 0.0)[:, None]
    w[1000:1010] = 0.03  # a 10-sample constant stretch: stepped, not blocked
    w[1500:1600, 0] = np.linspace(0, 0.05, 100)
    Y = foh_trajectories(cl.A, cl.B, cl.C, cl.D, w, 1e-3, x0=x0)
    st = fused_statistics(cl.A, cl.B, cl.C, cl.D, w, 1e-3, x0=x0)
    scale = np.max(np.abs(Y), axis=2)
    _close(st.peak_abs, scale, scale, "peak_abs")
    np.testing.assert_allclose(st.rms, rms(Y, 1e-3), rtol=RTOL, atol=0)


def test_memory_does_not_grow_with_the_horizon(qcar: StateSpaceModel) -> None:
    # reference: the trajectories of foh_trajectories would need N x p x T doubles
    cl = _loops("quarter-car", qcar, n=40)
    peaks = []
    for horizon in (5.0, 60.0):
        T = round(horizon / 1e-3) + 1
        w = np.ones((T, 1))
        tracemalloc.start()
        fused_statistics(
            cl.A, cl.B, cl.C, cl.D, w, 1e-3, step_row=0, center=np.ones(41), band=0.02 * np.ones(41)
        )
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        peaks[-1] -= w.nbytes  # the input itself is the caller's
    trajectories_60s = 41 * 8 * 60_001 * 8
    assert peaks[1] <= 1.1 * peaks[0] + 64 * 1024
    assert peaks[1] < 0.1 * trajectories_60s


def test_batched_expm_agrees_with_scipy(qcar: StateSpaceModel, hcar: StateSpaceModel) -> None:
    # reference: scipy.linalg.expm (through core.numerics.foh.discretize_foh)
    for vehicle, model, dt in (("quarter-car", qcar, 1e-3), ("half-car", hcar, 5e-3)):
        cl = _loops(vehicle, model, n=30)
        ours = fused._discretize_foh(cl.A, cl.B, dt)
        ref = discretize_foh(cl.A, cl.B, dt)
        for a, b in zip(ours, ref, strict=True):
            # 1e-14 of the largest entry: the property fused._expm documents (balanced, the
            # half-car needs one squaring at 5 ms, the quarter-car none); 4.6e-15 seen
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14 * np.abs(b).max())
    # two Pade-13 scaling-and-squaring codes each err by ~ k eps kappa_exp(M) per squaring
    # (Higham, Functions of Matrices, 10.3; scipy's expm_cond is kappa_exp), normwise: an
    # elementwise 1e-13 is not a bound (1.3e-14 relative, 11 kappa eps, seen here)
    M = np.random.default_rng(0).normal(size=(5, 6, 6))
    ours, ref = fused._expm(M), linalg.expm(M)
    eps = np.finfo(float).eps
    for a, b, m in zip(ours, ref, M, strict=True):
        s = max(np.ceil(np.log2(np.abs(m).sum(axis=0).max() / 5.37)), 0)  # squarings
        bound = 4 * (s + 1) * m.shape[0] * linalg.expm_cond(m) * eps * np.linalg.norm(b)
        assert np.linalg.norm(a - b) <= bound


def test_bad_input_names_the_field() -> None:
    A, B = np.array([[[-1.0]]]), np.array([[[1.0]]])
    C, D = np.array([[[1.0]]]), np.zeros((1, 1, 1))
    w = np.ones((100, 1))
    with pytest.raises(ScenarioError, match="shapes disagree"):
        fused_statistics(A, B, C, np.zeros((1, 2, 1)), w, 1e-3)
    with pytest.raises(ScenarioError, match="non-finite"):
        fused_statistics(A, B, C, D, np.full((100, 1), np.nan), 1e-3)
    with pytest.raises(ScenarioError, match="dt"):
        fused_statistics(A, B, C, D, w, 0.0)
    with pytest.raises(ScenarioError, match="wk_rows"):
        fused_statistics(A, B, C, D, w, 1e-3, wk_rows=[1])
    with pytest.raises(ScenarioError, match="keep"):
        fused_statistics(A, B, C, D, w, 1e-3, keep=[1])
    with pytest.raises(ScenarioError, match="step_row"):
        fused_statistics(A, B, C, D, w, 1e-3, band=[0.1])
    with pytest.raises(ScenarioError, match="center"):
        fused_statistics(A, B, C, D, w, 1e-3, step_row=0, center=[1.0, 2.0])
    with pytest.raises(ScenarioError, match="band"):
        fused_statistics(A, B, C, D, w, 1e-3, step_row=0, band=[-1.0])


def test_divergence_is_reported() -> None:
    # reference: foh_trajectories raises the same SimulationError
    A, B = np.array([[[5.0]]]), np.array([[[1.0]]])
    C, D = np.array([[[1.0]]]), np.zeros((1, 1, 1))
    with pytest.raises(SimulationError, match="diverged"):
        fused_statistics(A, B, C, D, np.ones((20_001, 1)), 1e-3)


def test_result_type() -> None:
    A, B = np.array([[[-1.0]]]), np.array([[[1.0]]])
    C, D = np.array([[[1.0]]]), np.zeros((1, 1, 1))
    st = fused_statistics(A, B, C, D, np.ones((11, 1)), 0.1)
    assert isinstance(st, SimStats)
    assert st.settling_time_s is None and st.level_time_s is None and st.trajectories is None
    assert st.argmax.dtype == np.int64 and st.peak_abs.shape == (1, 1)


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
@pytest.mark.parametrize("road", ["step", "bumps"])
def test_kernel_fused_path_equals_trajectory_path(
    vehicle: str, road: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: the kernel's own trajectory path (full foh_trajectories trajectories reduced by
    # reduce_outputs); issue 16 asks every metric to agree within 1e-9 relative on 100+ loops
    from core.models.params import TimeGrid
    from core.simulation.evaluation import evaluate

    model = qcar if vehicle == "quarter-car" else hcar
    cl = _loops(vehicle, model)
    profile = StepRoad(amplitude_m=0.1) if road == "step" else PAPER_BUMP_ROAD
    grid = TimeGrid(
        duration_s=5.0 if road == "step" else 10.0,
        dt_s=1e-3 if vehicle == "quarter-car" else 5e-3,
    )
    keep = ("body_acceleration",)
    fast = evaluate(model, cl, profile, grid, keep=keep, path="fused")
    slow = evaluate(model, cl, profile, grid, keep=keep, path="trajectory")
    assert cl.A.shape[0] >= 100
    assert set(fast.values) == set(slow.values) and len(fast.values) > 20
    for k, a in fast.values.items():
        b = slow.values[k]
        assert np.array_equal(np.isnan(a), np.isnan(b)), k
        assert np.array_equal(np.isinf(a), np.isinf(b)), k
        ok = np.isfinite(b)
        # a maximum near zero is no relative scale: the metric's largest value is
        scale = max(float(np.max(np.abs(b[ok]), initial=0.0)), 1e-300)
        err = np.abs(a[ok] - b[ok]) / np.maximum(np.abs(b[ok]), scale * 1e-6)
        assert float(np.max(err, initial=0.0)) <= RTOL, (k, float(np.max(err, initial=0.0)))
    for o in keep:  # relative to each trajectory's peak, as in _close
        for got, ref in ((fast.outputs[o], slow.outputs[o]), (fast.weighted[o], slow.weighted[o])):
            _close(got, ref, np.max(np.abs(ref), axis=1, keepdims=True), o)


def test_untracked_statistics_leave_the_tracked_ones_unchanged(qcar: StateSpaceModel) -> None:
    # reference: the same call tracking everything; what is tracked is computed the same way
    # whatever else is, so the two agree bit for bit (and the untracked indices say so)
    cl = _loops("quarter-car", qcar, n=40)
    rows = [qcar.output_index(r) for r in ROWS["quarter-car"]]
    w, dt = _grid("quarter-car", "step", qcar)
    args = (cl.A, cl.B, cl.C[:, rows], cl.D[:, rows], w, dt)
    yf = np.full(cl.A.shape[0], 1.0)
    common = {"step_row": 0, "center": yf, "band": 0.02 * yf, "wk_rows": [1]}
    full = fused_statistics(*args, **common)  # type: ignore[arg-type]
    part = fused_statistics(*args, indices=False, **common)  # type: ignore[arg-type]
    for name in ("peak_abs", "max", "min", "sq_integral", "settling_time_s"):
        assert np.array_equal(getattr(part, name), getattr(full, name)), name
    assert (part.argmax == -1).all() and (part.argmin == -1).all()
    assert (full.argmax >= 0).all()


def _signal_scale(values: dict[str, np.ndarray], key: str) -> float:
    """The size of the signal a metric is taken of, where it is not the metric's own.

    A mean of the power (or of its positive part) sums samples of size ``power_peak_w``
    to a value up to 1e4 times smaller (0.2 W of a half-car's step, peaks of kW): an ulp
    of each sample is ``eps * power_peak_w`` in the mean, not ``eps * |mean|`` (2.4e-13
    relative to the mean seen). Every other metric is its own scale (0 adds nothing).
    """
    if key.startswith("power_mean"):
        return float(np.max(np.abs(values["power_peak_w"])))
    return 0.0


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_a_metric_subset_equals_the_full_evaluation(
    vehicle: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: the fused path with every metric (held to the trajectory path above); a
    # subset tracks less in the compiled loops (no extreme indices without the peak time, no
    # level crossings without the rise time), and each
    # value it computes is the same: the GA's set, and each metric on its own. 1e-14: a
    # subset simulates fewer output rows, and numpy's batched products of another shape may
    # round the first and last samples one ulp apart (so it did before rows were left untracked);
    # a power mean's ulps are those of the power's peak (_signal_scale)
    from core.models.params import TimeGrid
    from core.simulation.evaluation import evaluate

    model = qcar if vehicle == "quarter-car" else hcar
    cl = _loops(vehicle, model, n=24)
    p = ga_problem(GAConfig(vehicle=vehicle))
    grid = TimeGrid(duration_s=3.0, dt_s=1e-3 if vehicle == "quarter-car" else 5e-3)
    for road in (StepRoad(amplitude_m=0.1), PAPER_BUMP_ROAD):
        every = evaluate(model, cl, road, grid).values
        subsets = [list(p.metric_keys), *([k] for k in every)]
        for keys in subsets:
            some = evaluate(model, cl, road, grid, metrics=keys).values
            for k in keys:
                if k in every:
                    np.testing.assert_allclose(
                        some[k],
                        every[k],
                        rtol=1e-14,
                        atol=1e-14 * _signal_scale(every, k),
                        err_msg=k,
                    )


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_the_trajectory_path_computes_each_statistic_as_alone(
    vehicle: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: the trajectory path asked for one metric at a time. Asked for all at once
    # it computes each signal and statistic once (the Wk crest factor from the kept weighted
    # peak and RMS, a tyre load's five metrics from one load signal) and the peaks and RMS
    # values of the simulated rows in one pass each; the values are the same. 1e-12: one
    # metric alone simulates other rows (without the Wk cascade's states, say), which rounds
    # the trajectories an ulp apart, and an overshoot (peak - 1) / 1 amplifies that 15-fold;
    # a statistic of the wrong signal or row would differ in the first digits; a power mean
    # errs by ulps of the power's peak, up to 1e4 times the mean (_signal_scale)
    from core.models.params import TimeGrid
    from core.simulation.evaluation import evaluate

    model = qcar if vehicle == "quarter-car" else hcar
    cl = _loops(vehicle, model, n=6)
    dt = 1e-3 if vehicle == "quarter-car" else 5e-3
    # 9 s of the bump road: its bumps start at 5 s
    for road, T in ((StepRoad(amplitude_m=0.1), 3.0), (PAPER_BUMP_ROAD, 9.0)):
        grid = TimeGrid(duration_s=T, dt_s=dt)
        every = evaluate(model, cl, road, grid, path="trajectory").values
        assert len(every) >= 30 and np.all(every["body_accel_wk_vdv_m_s1_75"] > 0)
        for k in every:
            alone = evaluate(model, cl, road, grid, metrics=[k], path="trajectory").values[k]
            np.testing.assert_allclose(
                alone, every[k], rtol=1e-12, atol=1e-12 * _signal_scale(every, k), err_msg=k
            )
