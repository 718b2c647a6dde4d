"""What the dashboard takes from /api/presets instead of copying it: GA limits, state counts."""

from __future__ import annotations

from fastapi.testclient import TestClient

from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.vehicles import half_car, quarter_car
from core.optimisation.ga.config import MAX_GENERATIONS, MAX_POPULATION, GAConfig


def test_ga_fields_carry_the_config_limits(client: TestClient) -> None:
    f = client.get("/api/presets").json()["ga"]["fields"]
    # reference: the GAConfig field declarations (core/optimisation/ga/config.py)
    assert f["population"]["minimum"] == 4 and f["population"]["maximum"] == MAX_POPULATION
    assert f["generations"]["minimum"] == 1 and f["generations"]["maximum"] == MAX_GENERATIONS
    assert f["elite_fraction"]["exclusive_minimum"] and f["elite_fraction"]["minimum"] == 0
    assert f["seed"]["value"] == GAConfig().seed == 0 and f["seed"]["maximum"] == 2**53
    # only plain numbers: nested settings and optional fields are not form fields
    assert "quarter_car" not in f and "scaling" not in f and "vehicle" not in f
    assert "stall_generations" not in f and "time_limit_s" not in f
    assert {k: v["value"] for k, v in f.items()} == {
        k: v for k, v in GAConfig().model_dump().items() if k in f
    }


def test_each_vehicle_lists_its_states_and_outputs(client: TestClient) -> None:
    p = client.get("/api/presets").json()
    # reference: the models built from the presets (eq. (3): 4 states; the 7-DOF half-car: 14)
    for key, model in (
        ("quarter_car", quarter_car(PAPER_QUARTER_CAR)),
        ("half_car", half_car(PAPER_HALF_CAR)),
    ):
        assert p[key]["state_names"] == list(model.state_names)
        assert p[key]["output_names"] == list(model.output_names)
    assert len(p["quarter_car"]["state_names"]) == 4
    assert len(p["half_car"]["state_names"]) == 14
    assert "pitch" in p["half_car"]["output_names"]
    assert "pitch" not in p["quarter_car"]["output_names"]
