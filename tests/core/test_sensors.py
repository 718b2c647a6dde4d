"""Sensors: rows from the physical form, road-velocity feedthrough, noise defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.models.model import StateSpaceModel
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.sensors import (
    ACCELEROMETER_DENSITY,
    SensorError,
    SensorSpec,
    full_state_sensors,
    measurement,
    noise_intensity,
    sensor_catalog,
)


@pytest.mark.parametrize("car", ["qcar", "hcar"])
def test_sensors_that_are_model_outputs_have_the_models_rows(
    car: str, request: pytest.FixtureRequest
) -> None:
    # reference: the model's own output rows (core.models.model._Outputs), built independently
    model: StateSpaceModel = request.getfixturevalue(car)
    names = [n for n in sensor_catalog(model) if n in model.output_names]
    assert len(names) >= 2
    m = measurement(model, names)
    rows = [model.output_index(n) for n in names]
    # a sensor's row is acc @ (T^-1 A T)[rows] @ T^-1 (core.models.sensors._row): three
    # products of n-term sums, each exact to gamma_n of the *unsigned* products (Higham,
    # Accuracy and Stability, 3.5), with acc a selector or lever arms of a few metres.
    # A fixed atol (1e-12 once) is below one ulp of the half-car's 1.1e4 entries; 8 n eps
    # of |T^-1||A||T||T^-1| holds on any BLAS (5.7e-13 seen, 1.8e-4 of the bound)
    T = model.state_map
    Ti = np.abs(np.linalg.inv(T))
    gamma = 8 * model.n_states * np.finfo(float).eps
    scale_c = float((Ti @ np.abs(model.A) @ np.abs(T) @ Ti).max())
    np.testing.assert_allclose(m.C, model.C[rows], rtol=0, atol=gamma * scale_c)
    scale_u = float((Ti @ np.abs(model.B_u)).max())
    np.testing.assert_allclose(m.D_u, model.D_u[rows], rtol=0, atol=gamma * scale_u)
    scale_w = float((Ti @ np.abs(model.B_w)).max()) + 1.0  # + the road's own coefficient
    np.testing.assert_allclose(m.D_w, model.D_w[rows], rtol=0, atol=gamma * scale_w)
    assert not np.any(m.D_wd)


def test_quarter_car_axle_acceleration_is_paper_eq_2(qcar: StateSpaceModel) -> None:
    # reference: paper eq. (2) with the tyre damper on velocities (paper-notes 1):
    # M1 Z1'' = K2 (Z2 - Z1) + C2 (Z2' - Z1') - fa - K1 (Z1 - Zr) - C1 (Z1' - Zr')
    p = PAPER_QUARTER_CAR
    m = measurement(qcar, ["axle_acceleration"])
    M1 = p.unsprung_mass
    assert m.D_wd[0, 0] == pytest.approx(p.tyre_damping / M1, rel=1e-12)
    assert m.D_w[0, 0] == pytest.approx(p.tyre_stiffness / M1, rel=1e-12)
    assert m.D_u[0, 0] == pytest.approx(-1.0 / M1, rel=1e-12)
    # states (Z2, Z2', Z2 - Z1, Z2' - Z1'): Z1 = Z2 - ws, Z1' = Z2' - wsr
    want = np.array(
        [
            -p.tyre_stiffness / M1,
            -p.tyre_damping / M1,
            (p.suspension_stiffness + p.tyre_stiffness) / M1,
            (p.suspension_damping + p.tyre_damping) / M1,
        ]
    )
    np.testing.assert_allclose(m.C[0], want, rtol=1e-12)
    assert m.feeds_road_velocity.tolist() == [True]


def test_half_car_axle_accelerometers_see_their_own_road_velocity(hcar: StateSpaceModel) -> None:
    # reference: c_t / m of each axle (tyre damper on that axle's road only)
    p = PAPER_HALF_CAR
    names = ["front_axle_acceleration", "intermediate_axle_acceleration", "rear_axle_acceleration"]
    m = measurement(hcar, names)
    want = np.diag(
        [
            p.front_tyre_damping / p.front_axle_mass,
            p.intermediate_tyre_damping / p.intermediate_axle_mass,
            p.rear_tyre_damping / p.rear_axle_mass,
        ]
    )
    np.testing.assert_allclose(m.D_wd, want, rtol=1e-12, atol=0)


def test_noise_defaults_and_convention(qcar: StateSpaceModel) -> None:
    # reference: ADXL356/357 data sheet 80 ug/sqrt(Hz); V = rho^2 / 2 (two-sided)
    assert pytest.approx(80e-6 * 9.80665, rel=1e-15) == ACCELEROMETER_DENSITY
    m = measurement(qcar, ["body_acceleration", SensorSpec("working_space", 3e-6)])
    np.testing.assert_allclose(m.noise_density, [ACCELEROMETER_DENSITY, 3e-6], rtol=1e-15)
    np.testing.assert_allclose(np.diag(m.V), noise_intensity(m.noise_density), rtol=1e-15)
    assert m.V[1, 1] == pytest.approx(4.5e-12, rel=1e-12)
    assert m.sources[1] == "given by the user"
    assert all(isinstance(v["source"], str) for v in sensor_catalog(qcar).values())


def test_ideal_state_sensors(qcar: StateSpaceModel) -> None:
    m = measurement(qcar, full_state_sensors(qcar, 1e-3))
    np.testing.assert_array_equal(m.C, np.eye(4))
    assert m.kinds == ("ideal",) * 4


@pytest.mark.parametrize(
    ("sensors", "match"),
    [
        (["nope"], "unknown"),
        (["working_space", "working_space"], "twice"),
        ([SensorSpec("working_space", 0.0)], "finite and > 0"),
        ([SensorSpec("working_space", math.nan)], "finite and > 0"),
        ([SensorSpec("working_space", 5e-324)], "below the limit 1e-12"),
        ([SensorSpec("working_space", 2e6)], "exceeds the limit 1e\\+06"),
        (["state:Z2"], "needs a noise_density"),
        (["state:zz"], "unknown state"),
        ([], "at least one"),
    ],
)
def test_bad_sensors_are_refused(qcar: StateSpaceModel, sensors: list[object], match: str) -> None:
    with pytest.raises(SensorError, match=match):
        measurement(qcar, sensors)  # type: ignore[arg-type]
