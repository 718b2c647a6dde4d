"""Exports: python-control script, C99, MATLAB, JSON."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.design.methods import design_lqr
from core.exports.description import (
    DesignDescription,
    ExportError,
    Scenario,
    describe,
    description_from_json,
    design_json,
    engine_metrics,
    identifier,
)
from core.exports.files import export_design
from core.models.iso8608 import ISO8608Road
from core.models.model import StateSpaceModel
from core.models.params import BumpRoad, StepRoad, TimeGrid
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.output_feedback.discrete import design_discrete, sampled_data_response
from core.output_feedback.lqg import design_lqg, static_output_feedback

Q_MILD = np.diag([1.0, 1.0, 1.0, 0.1])


@pytest.fixture(scope="module")
def qdesigns(qcar: StateSpaceModel) -> dict[str, object]:
    lqr = design_lqr(qcar, Q_MILD, 1e-8)
    lqg = design_lqg(qcar, lqr)
    return {
        "lqr": lqr,
        "lqg": lqg,
        "static": static_output_feedback(qcar, lqr),
        "dlqr": design_discrete(qcar, lqr, continuous=lqg),
        "tustin": design_discrete(qcar, lqr, continuous=lqg, method="tustin", delay_samples=2),
    }


def _desc(
    model: StateSpaceModel,
    ctrl: object,
    road: object,
    seed: int | None = 3,
    duration: float = 4.0,
    name: str = "test design",
) -> DesignDescription:
    params = PAPER_QUARTER_CAR if model.n_states == 4 else PAPER_HALF_CAR
    sc = Scenario(road, TimeGrid(duration_s=duration, dt_s=1e-3), seed)  # type: ignore[arg-type]
    return describe(name, model, params, ctrl, sc, max_force_n=2e4)  # type: ignore[arg-type]


def _run_script(text: str, tmp_path: Path) -> dict[str, float | None]:
    path = tmp_path / "design.py"
    path.write_text(text)
    out = subprocess.run(
        [sys.executable, str(path)], capture_output=True, text=True, timeout=240, check=True
    )
    got: dict[str, float | None] = {}
    for line in out.stdout.splitlines():
        m = re.fullmatch(r"(\w+) = (.*)", line)
        if m:
            got[m.group(1)] = None if m.group(2) == "None" else float(m.group(2))
    return got


def _same(got: dict[str, float | None], want: dict[str, float | None], rtol: float) -> None:
    assert set(got) == set(want)
    for k, v in want.items():
        if v is None:
            assert got[k] is None, k
        else:
            assert got[k] == pytest.approx(v, rel=rtol), k


@pytest.mark.parametrize(
    ("kind", "road", "seed"),
    [
        ("lqr", StepRoad(amplitude_m=0.1), None),
        ("lqg", ISO8608Road(length_m=40.0), 3),
        ("static", BumpRoad(height_m=0.05, wavelength_m=7, speed_m_s=10, start_m=5), 3),
        ("dlqr", StepRoad(amplitude_m=0.1), 5),
    ],
)
def test_python_script_prints_the_engines_metrics(
    qcar: StateSpaceModel,
    qdesigns: dict[str, object],
    kind: str,
    road: object,
    seed: int | None,
    tmp_path: Path,
) -> None:
    # reference: core.exports.description.engine_metrics (foh_trajectories / the sampled loop); the
    # script runs python-control's forced_response in a fresh interpreter
    d = _desc(qcar, qdesigns[kind], road, seed)
    (text,) = export_design(d, "python").values()
    _same(_run_script(text, tmp_path), engine_metrics(d), 1e-9)


def test_python_script_of_a_half_car_discrete_design(hcar: StateSpaceModel, tmp_path: Path) -> None:
    # reference: core.exports.description.engine_metrics on the 7-DOF model
    lqr = design_lqr(hcar, np.eye(14) * 1e3, 1e-7)
    d = _desc(hcar, design_discrete(hcar, lqr), StepRoad(amplitude_m=0.05), 2, duration=3.0)
    (text,) = export_design(d, "python").values()
    _same(_run_script(text, tmp_path), engine_metrics(d), 1e-9)


def test_json_round_trip_rebuilds_the_design(
    qcar: StateSpaceModel, qdesigns: dict[str, object]
) -> None:
    # reference: the engine metrics of the original description
    for kind in ("lqr", "static", "dlqr"):
        d = _desc(qcar, qdesigns[kind], StepRoad(amplitude_m=0.1), 1, duration=2.0)
        (text,) = export_design(d, "json").values()
        back = description_from_json(text)
        assert engine_metrics(back) == engine_metrics(d)
        assert design_json(back)["controller"] == design_json(d)["controller"]


def _compile(files: dict[str, str], harness: str, tmp: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc/gcc) on this machine: the C export is not compiled")
    for fn, txt in files.items():
        (tmp / fn).write_text(txt)
    (tmp / "harness.c").write_text(harness)
    src = [str(tmp / "harness.c")] + [str(tmp / f) for f in files if f.endswith(".c")]
    exe = tmp / "harness"
    subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-o", str(exe), *src],
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def _harness(pre: str) -> str:
    P = pre.upper()
    return f"""#include <stdio.h>
#include "{pre}.h"
int main(void)
{{
    {pre}_state s;
    double y[{P}_N_MEASUREMENTS];
    size_t j;
    {pre}_init(&s);
    for (;;) {{
        for (j = 0; j < {P}_N_MEASUREMENTS; ++j) {{
            if (scanf("%lf", &y[j]) != 1) {{
                return 0;
            }}
        }}
        printf("%.17g\\n", {pre}_step(&s, y));
    }}
}}
"""


def _feed(exe: Path, Y: np.ndarray) -> np.ndarray:
    inp = "\n".join(" ".join(format(v, ".17g") for v in row) for row in Y)
    out = subprocess.run([str(exe)], input=inp, capture_output=True, text=True, check=True)
    return np.array([float(x) for x in out.stdout.split()])


@pytest.mark.parametrize("car", ["qcar", "hcar"])
def test_c_export_compiles_and_matches_the_engine(
    car: str, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    # reference: the engine's discrete controller (SampledLaw.run) on the measurements of
    # the engine's sampled loop (core.output_feedback.discrete.sampled_data_response): the
    # compiled C
    # gives
    # the same forces within 1e-12; both equal the loop's own forces to rounding
    model: StateSpaceModel = request.getfixturevalue(car)
    if model.n_states == 4:
        lqr = design_lqr(model, Q_MILD, 1e-8)
    else:
        lqr = design_lqr(model, np.eye(14) * 1e3, 1e-7)
    ctrl = design_discrete(model, lqr)
    road = BumpRoad(height_m=0.05, wavelength_m=7.0, speed_m_s=10.0, start_m=2.0, n_bumps=1)
    r = sampled_data_response(model, ctrl, road, TimeGrid(duration_s=4.0, dt_s=1e-3), seed=9)
    d = _desc(model, ctrl, road, 9, name="ECU front LQG")
    files = export_design(d, "c")
    pre = identifier(d.name)
    assert set(files) == {f"{pre}.h", f"{pre}.c"}
    assert "static const double AC" in files[f"{pre}.c"]
    exe = _compile(files, _harness(pre), tmp_path)
    u = _feed(exe, r.measurements)
    ref = ctrl.run(r.measurements, max_force_n=d.max_force_n)
    scale = float(np.max(np.abs(r.forces)))
    assert scale < d.max_force_n  # no saturation in this run
    np.testing.assert_allclose(u, ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(ref, r.forces, rtol=0, atol=1e-9 * scale)


def test_c_export_saturates_like_the_engine(
    qcar: StateSpaceModel, qdesigns: dict[str, object], tmp_path: Path
) -> None:
    # reference: SampledLaw.run with the same saturation and anti-windup column Bu
    ctrl = qdesigns["dlqr"]
    road = StepRoad(amplitude_m=0.1)
    r = sampled_data_response(qcar, ctrl, road, TimeGrid(duration_s=2.0, dt_s=1e-3), seed=1)  # type: ignore[arg-type]
    d = _desc(qcar, ctrl, road)
    d = DesignDescription(**{**d.__dict__, "max_force_n": 300.0})
    exe = _compile(export_design(d, "c"), _harness(identifier(d.name)), tmp_path)
    u = _feed(exe, r.measurements)
    ref = ctrl.run(r.measurements, max_force_n=300.0)  # type: ignore[attr-defined]
    assert np.max(np.abs(ref)) == 300.0  # it saturates
    np.testing.assert_allclose(u, ref, rtol=0, atol=1e-12 * 300.0)


def test_c_export_of_a_static_gain(
    qcar: StateSpaceModel, qdesigns: dict[str, object], tmp_path: Path
) -> None:
    # reference: u = -K x on the state sequence, saturated
    d = _desc(qcar, qdesigns["lqr"], StepRoad(amplitude_m=0.1))
    exe = _compile(export_design(d, "c"), _harness(identifier(d.name)), tmp_path)
    X = np.random.default_rng(0).standard_normal((50, 4)) * 1e-3
    K = qdesigns["lqr"].K  # type: ignore[attr-defined]
    np.testing.assert_allclose(
        _feed(exe, X), np.clip(-(X @ K.T)[:, 0], -2e4, 2e4), rtol=0, atol=1e-12 * 2e4
    )


def test_c_export_refuses_a_continuous_dynamic_controller(
    qcar: StateSpaceModel, qdesigns: dict[str, object]
) -> None:
    with pytest.raises(ExportError, match="discretise"):
        export_design(_desc(qcar, qdesigns["lqg"], StepRoad(amplitude_m=0.1)), "c")
    with pytest.raises(ExportError, match="format"):
        export_design(_desc(qcar, qdesigns["lqr"], StepRoad(amplitude_m=0.1)), "pdf")  # type: ignore[arg-type]


def _matlab_parse(text: str, name: str = "design.m") -> None:
    """Parse with MISS_HIT's MATLAB parser; raises its error on bad syntax."""
    mh_errors = pytest.importorskip(
        "miss_hit_core.errors", reason="miss_hit_core (the MATLAB parser) is not installed"
    )
    from miss_hit_core import config, m_language, m_lexer, m_parser

    mh = mh_errors.Message_Handler("debug")
    mh.register_file(name)
    lexer = m_lexer.MATLAB_Lexer(m_language.MATLAB_Latest_Language(), mh, text, name)
    m_parser.MATLAB_Parser(mh, lexer, config.Config()).parse_file()
    assert mh.errors == 0


@pytest.mark.parametrize("kind", ["lqr", "lqg", "static", "tustin"])
def test_matlab_export_parses(
    qcar: StateSpaceModel, qdesigns: dict[str, object], kind: str
) -> None:
    # reference: MISS_HIT's MATLAB grammar (MATLAB itself is not available); a broken
    # script is refused by the same check (negative control)
    road = ISO8608Road(length_m=20.0) if kind == "lqg" else StepRoad(amplitude_m=0.1)
    d = _desc(qcar, qdesigns[kind], road)
    ((fn, text),) = export_design(d, "matlab").items()
    assert fn.endswith(".m")
    for word in ("ss(", "lsim(", "stepinfo(", "'foh'"):
        assert word in text
    if kind == "lqr":
        assert "lqr(A, B_U, Q, R)" in text
    _matlab_parse(text, fn)
    from miss_hit_core import errors

    with pytest.raises(errors.Error):
        _matlab_parse(text.replace("end\n", "", 1), fn)
