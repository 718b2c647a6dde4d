"""ISO 8608 random road profiles."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import signal

from core.models.iso8608 import (
    MAX_HARMONICS,
    ROAD_CLASSES,
    ISO8608Road,
    axle_roads,
    band_rms,
    class_gd_n0,
    class_limits,
    displacement_psd,
    road_duration_s,
    synthesize,
)
from core.models.model import StateSpaceModel


def test_class_values() -> None:
    # reference: ISO 8608 Table 1 geometric means, Gd(n0) = 16e-6 * 4^k m^3 (paper-notes)
    expected = [16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6, 65536e-6, 262144e-6]
    assert [class_gd_n0(c) for c in ROAD_CLASSES] == pytest.approx(expected, rel=1e-15)
    assert class_limits("B") == pytest.approx((32e-6, 128e-6), rel=1e-15)
    assert displacement_psd(0.1, 256e-6) == pytest.approx(256e-6, rel=1e-15)
    assert displacement_psd(1.0, 256e-6) == pytest.approx(2.56e-6, rel=1e-15)


def test_psd_matches_gd_across_the_band() -> None:
    # reference: Gd(n) = Gd(n0) (n/n0)^-2 (ISO 8608). Welch PSD averaged over 16 seeds,
    # then over 1/3-octave bands (as ISO 8608 Annex C classifies a measured road):
    # each band within 10 % of the theory from 0.05 to 3 cycle/m
    L, dx = 1000.0, 0.1  # band up to 4 cycle/m, below the 5 cycle/m Nyquist frequency
    x = np.arange(round(L / dx)) * dx
    psd = []
    for seed in range(16):
        road = ISO8608Road(road_class="D", length_m=L, seed=seed, n_max_cyc_m=4.0)
        f, P = signal.welch(synthesize(road).elevation(x), fs=1 / dx, nperseg=2048)
        psd.append(P)
    P = np.mean(psd, axis=0)
    G = displacement_psd(np.maximum(f, 1e-9), class_gd_n0("D"))
    edges = 0.05 * 2 ** (np.arange(0, 19) / 3)
    edges[-1] = 3.0
    for a, b in itertools.pairwise(edges):
        sel = (f >= a) & (f < b)
        assert sel.any()
        assert np.mean(P[sel]) / np.mean(G[sel]) == pytest.approx(1.0, abs=0.10), (a, b)


def test_rms_matches_the_band_integral() -> None:
    # reference: sigma^2 = int Gd dn = Gd(n0) n0^2 (1/n_min - 1/n_max) (ISO 8608)
    road = ISO8608Road(road_class="C", length_m=500.0, n_min_cyc_m=0.02, n_max_cyc_m=4.0)
    theory = (256e-6 * 0.01 * (1 / 0.02 - 1 / 4.0)) ** 0.5
    assert road.rms_m == pytest.approx(theory, rel=1e-14)
    assert band_rms(256e-6, 0.02, 4.0) == pytest.approx(theory, rel=1e-14)
    prof = synthesize(road)
    assert prof.variance_m2**0.5 == pytest.approx(theory, rel=1e-12)  # bin powers are exact
    # a realisation's sample RMS over its length (bin width 1/length): within 2 %
    x = np.arange(50001) * 0.01
    sample = [
        float(np.sqrt(np.mean(synthesize(road.model_copy(update={"seed": s})).elevation(x) ** 2)))
        for s in range(8)
    ]
    assert np.mean(sample) == pytest.approx(theory, rel=0.02)


def test_fast_uniform_sum_equals_direct_sum() -> None:
    # reference: z(x) = sum a_i cos(2 pi n_i x + phi_i) evaluated term by term
    prof = synthesize(ISO8608Road(length_m=100.0, seed=5))
    x = 3.7 + np.arange(4001) * 0.025
    direct = (prof.amplitude[None] * np.cos(2 * np.pi * np.outer(x, prof.n) + prof.phase)).sum(1)
    assert np.max(np.abs(prof.elevation(x) - direct)) <= 1e-12 * np.max(np.abs(direct))
    shuffled = x[::-1].copy()  # not a grid in increasing order: direct path
    assert np.max(np.abs(prof.elevation(shuffled) - direct[::-1])) <= 1e-12


def test_same_seed_same_profile_and_no_global_state() -> None:
    # reference: numpy Generator (PCG64) seeded per road; numpy's global state unused
    road = ISO8608Road(seed=42, length_m=100.0)
    np.random.seed(1)  # noqa: NPY002 - the legacy global state, on purpose
    a = synthesize(road).phase
    np.random.seed(2)  # noqa: NPY002
    np.random.random(10)  # noqa: NPY002
    b = synthesize(road).phase
    assert np.array_equal(a, b)
    assert not np.array_equal(a, synthesize(road.model_copy(update={"seed": 43})).phase)


def test_every_axle_sees_the_same_profile_delayed(hcar: StateSpaceModel) -> None:
    # reference: eqs. (22)-(24) convention (paper-notes 14): axle i reaches the road
    # (x_front - x_i) / v after the front axle
    road = ISO8608Road(road_class="B", speed_m_s=12.0, length_m=60.0, seed=1)
    t = np.arange(6001) * 1e-3
    x = np.array(hcar.axle_positions_m)
    w = axle_roads(road, t, hcar.axle_positions_m)
    prof = synthesize(road)
    for i, xi in enumerate(x):
        tau = (x.max() - xi) / road.speed_m_s
        front_later = axle_roads(prof, t - tau, (0.0,))[:, 0]
        assert np.max(np.abs(w[:, i] - front_later)) <= 1e-12
        assert np.all(w[t < tau, i] == 0.0)  # the rear axles are still before the road
    s = road.speed_m_s * t
    inner = (s > road.taper_m) & (s < road.length_m - road.taper_m)
    assert np.max(np.abs(w[inner, 0] - prof.elevation(s[inner]))) <= 1e-12
    assert w[0, 0] == 0.0  # the taper starts from zero: no step
    assert road_duration_s(road, hcar.axle_positions_m) == pytest.approx(
        (60.0 + x.max() - x.min()) / 12.0
    )


def test_validation_names_the_field_and_limit() -> None:
    # a band given high to low is the same band (an interval); an empty band is a flat road
    swapped = ISO8608Road(n_min_cyc_m=1.0, n_max_cyc_m=0.5)
    assert (swapped.n_min_cyc_m, swapped.n_max_cyc_m) == (0.5, 1.0)
    assert swapped == ISO8608Road(n_min_cyc_m=0.5, n_max_cyc_m=1.0)
    flat = synthesize(ISO8608Road(n_min_cyc_m=0.5, n_max_cyc_m=0.5, length_m=20.0))
    assert flat.road.rms_m == 0.0 and np.all(flat.amplitude == 0.0)  # analytic: no band
    # a taper longer than half the profile is cut to half (documented on the field)
    cut = synthesize(ISO8608Road(length_m=10.0, taper_m=6.0))
    assert cut.taper(np.array([5.0]))[0] == pytest.approx(1.0)
    with pytest.raises(ValidationError, match="speed_m_s"):
        ISO8608Road(speed_m_s=0.0)
    with pytest.raises(ValidationError, match="road_class"):
        ISO8608Road(road_class="Z")
    with pytest.raises(ValidationError, match="length_m"):
        ISO8608Road(length_m=float("nan"))
    # the default harmonics are capped (the bins then wider than 1/length_m)
    assert ISO8608Road(length_m=20_000.0, n_max_cyc_m=100.0).harmonics == MAX_HARMONICS
    with pytest.raises(ValidationError, match="extra"):
        ISO8608Road(colour="grey")  # type: ignore[call-arg]
    assert ISO8608Road(length_m=100.0, n_harmonics=50).harmonics == 50
    js = synthesize(ISO8608Road(length_m=20.0)).to_json()
    json.dumps(js, allow_nan=False)
    assert js["rms_m"] == pytest.approx(js["rms_theory_m"], rel=1e-12)
