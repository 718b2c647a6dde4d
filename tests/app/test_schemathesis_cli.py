"""Issue 14: the schemathesis CLI, every check and every phase, finds nothing.

Runs exactly the issue's command against a real ``suspension-studio serve``:
``st run <base>/openapi.json --checks all --phases examples,coverage,fuzzing,
stateful --max-examples 30 --seed 7``, from the repository root, where
``schemathesis.toml`` loads the hooks that hold the documented cross-field
rules (tests/schemathesis_hooks.py).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.schemathesis_hooks import documented_rule_broken

from .conftest import Server

ROOT = Path(__file__).resolve().parents[2]


def test_the_hook_rules_refuse_what_the_service_refuses() -> None:
    # each documented rule, with a body the service answers 422 for (checked in test_limits
    # and test_api) and its mended twin
    assert (
        documented_rule_broken("/api/simulate", {"scenario": {"duration_s": 200, "dt_s": 1e-3}})
        == "grid points"
    )
    assert documented_rule_broken("/api/simulate", {"scenario": {"duration_s": 50}}) is None
    assert documented_rule_broken("/api/ga/jobs", {"population": 2000, "scenario": {
        "kind": "step", "duration_s": 600, "dt_s": 1e-3}}) == "GA size"  # fmt: skip
    assert documented_rule_broken("/api/ga/jobs", {"population": 50}) is None
    bad_q = [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]  # eigenvalue -1
    assert documented_rule_broken("/api/design/lqr", {"Q": bad_q, "R": 1}) == "LQR weights"
    assert documented_rule_broken("/api/design/place", {"poles": [[-1, 0]] * 4}) == "poles"
    assert (
        documented_rule_broken("/api/design/place", {"poles": [[-1, 0], [-2, 0], [-3, 0], [-4, 0]]})
        is None
    )


def test_sensors_once_and_a_problem_s_cost_weights_are_rules_the_service_keeps(
    client: TestClient,
) -> None:
    # two rules the CLI's generated cases found undocumented (2026-12-21): the service
    # answers 422 naming the field; the hooks now name the rule, and pass the mended twin
    sensors = [{"name": "body_acceleration"}, {"name": "body_acceleration"}]
    body = {"controller": {"kind": "static_output", "Q_diag": [1.0] * 4, "R": 1e-6,
                           "sensors": sensors}}  # fmt: skip
    assert documented_rule_broken("/api/simulate", body) == "sensors"
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 422 and "listed twice" in r.json()["error"]["message"]
    body["controller"]["sensors"] = sensors[:1]
    assert documented_rule_broken("/api/simulate", body) is None
    zero = {"q1_force": 0.0, "q2_position": 0.0, "q3_velocity": 0.0}
    body = {"controllers": {}, "problem": {"cost_weights": zero, "population": 8}}
    assert documented_rule_broken("/api/pareto/evaluate", body) == "cost weights"
    r = client.post("/api/pareto/evaluate", json=body)
    assert r.status_code == 422
    assert r.json()["error"]["details"][0]["loc"] == ["body", "problem", "cost_weights"]
    body["problem"]["cost_weights"] = {**zero, "q2_position": 1.0}
    assert documented_rule_broken("/api/pareto/evaluate", body) is None


def test_a_provenance_integer_beyond_64_bits_is_a_rule_the_service_keeps(
    client: TestClient,
) -> None:
    # found by the CLI's stateful phase (2026-12-21): a 35-digit integer in a design's
    # provenance is schema-valid, and the service answers it 422 naming the field
    body = {"name": "d", "controller": {"kind": "passive"},
            "provenance": {"run": [[10602950490752051844421485955383296], {"ok": 1}]}}  # fmt: skip
    assert documented_rule_broken("/api/designs", body) == "provenance"
    r = client.post("/api/designs", json=body)
    assert r.status_code == 422
    assert r.json()["error"]["details"][0]["loc"] == ["body", "provenance"]
    assert "64 bits" in r.json()["error"]["message"]
    body["provenance"]["run"][0] = [2**64 - 1, -(2**63)]  # the bounds themselves are kept
    assert documented_rule_broken("/api/designs", body) is None
    r = client.post("/api/designs", json=body)
    assert r.status_code == 201, r.text
    got = client.get(f"/api/designs/{r.json()['id']}").json()["provenance"]
    assert got["run"][0] == [2**64 - 1, -(2**63)]


#: The st run's own limit. It took 435 s in one CI run and over 850 s in another on this
#: shared 2-core machine, whose speed moves by up to 2x within the hour (README, Speed).
ST_TIMEOUT_S = 1500


@pytest.mark.long  # make test-long (CI)
@pytest.mark.timeout(ST_TIMEOUT_S + 100)
def test_schemathesis_cli_reports_no_failure(tmp_path: Path) -> None:
    srv = Server(f"sqlite:///{tmp_path / 'st.db'}")
    try:
        st = Path(sys.executable).with_name("st")
        cmd = [
            str(st), "run", f"{srv.url}/openapi.json", "--checks", "all",
            "--phases", "examples,coverage,fuzzing,stateful",
            "--max-examples", "30", "--seed", "7",
        ]  # fmt: skip
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        t0 = time.monotonic()
        try:
            run = subprocess.run(
                cmd, cwd=ROOT, capture_output=True, text=True, timeout=ST_TIMEOUT_S, env=env
            )
        except subprocess.TimeoutExpired as exc:  # say how far it got
            raw = exc.stdout or ""
            out = raw if isinstance(raw, str) else raw.decode(errors="replace")
            raise AssertionError(f"st ran over {ST_TIMEOUT_S} s:\n{out[-6000:]}") from None
    finally:
        srv.kill(signal.SIGTERM)
    print(f"st took {time.monotonic() - t0:.0f} s")
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]
    assert "failures" not in run.stdout.splitlines()[-1], run.stdout[-3000:]
