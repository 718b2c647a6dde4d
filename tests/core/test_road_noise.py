"""Road velocity as white noise from ISO 8608: the derivation and its convention."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.base.errors import ScenarioError
from core.models.iso8608 import ISO8608Road, class_gd_n0, synthesize
from core.models.process_noise import (
    road_noise,
    road_velocity_intensity,
    road_velocity_psd_one_sided,
)


def test_intensity_formula_class_c() -> None:
    # reference: analytic, W = 2 pi^2 n0^2 Gd(n0) v (module docstring of core.models.process_noise)
    w = road_velocity_intensity("C", 10.0)
    assert w == pytest.approx(2 * math.pi**2 * 0.1**2 * 256e-6 * 10.0, rel=1e-15)
    assert road_velocity_psd_one_sided(256e-6, 10.0) == pytest.approx(2 * w, rel=1e-15)
    # each class is 4x the previous one, linear in speed
    assert road_velocity_intensity("D", 20.0) == pytest.approx(8 * w, rel=1e-14)


@pytest.mark.parametrize(("road_class", "speed"), [("C", 10.0), ("A", 25.0), ("E", 3.0)])
def test_velocity_variance_of_a_synthesised_profile_matches_the_white_intensity(
    road_class: str, speed: float
) -> None:
    # reference: core.models.iso8608.synthesize (harmonics a_i cos(2 pi n_i x + phi)); the time
    # derivative of the profile at speed v has variance sum a_i^2 / 2 (2 pi n_i v)^2.
    # A white velocity of two-sided intensity W band-limited to |f| in [v n_min, v n_max]
    # has variance 2 W v (n_max - n_min). Equal up to the bin quadrature (dn = 1/length).
    road = ISO8608Road(road_class=road_class, length_m=400.0, speed_m_s=speed)  # type: ignore[arg-type]
    prof = synthesize(road)
    var = float(np.sum(prof.amplitude**2 / 2 * (2 * np.pi * prof.n * speed) ** 2))
    W = road_velocity_intensity(road_class, speed)
    want = 2 * W * speed * (road.n_max_cyc_m - road.n_min_cyc_m)
    assert var == pytest.approx(want, rel=1e-3)


def test_random_walk_increments_have_variance_w_dt() -> None:
    # reference: integrated white noise of intensity W: Var[w(t + dt) - w(t)] = W dt;
    # a sampled white sequence of variance W / dt summed over dt gives the same
    W = road_velocity_intensity("C", 10.0)
    dt = 1e-3
    rng = np.random.default_rng(7)
    xi = rng.standard_normal(400_000) * math.sqrt(W / dt)
    inc = xi * dt
    assert float(np.var(inc)) == pytest.approx(W * dt, rel=0.01)  # 4e5 samples: ~0.2 % sd


def test_road_noise_model(qcar: object, hcar: object) -> None:
    n = road_noise(hcar, "B", 15.0)  # type: ignore[arg-type]
    assert n.n_axles == 3 and n.model == "independent"
    np.testing.assert_allclose(n.W, road_velocity_intensity("B", 15.0) * np.eye(3), rtol=1e-15)
    assert class_gd_n0("B") == 64e-6
    with pytest.raises(ScenarioError, match="speed_m_s"):
        road_velocity_intensity("C", 0.0)
    with pytest.raises(ScenarioError, match="road_class"):
        road_velocity_intensity("Z", 10.0)
