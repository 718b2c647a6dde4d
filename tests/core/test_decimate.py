"""Min/max decimation of plotted series (core.simulation.decimate)."""

from __future__ import annotations

import numpy as np
import pytest

from core.base.errors import EngineError
from core.simulation.decimate import MIN_POINTS, minmax_indices


def test_short_series_are_kept_whole() -> None:
    assert np.array_equal(minmax_indices([np.arange(50.0)], MIN_POINTS), np.arange(50))


def test_every_bucket_extreme_and_the_global_peaks_survive() -> None:
    rng = np.random.default_rng(0)
    t = np.linspace(0, 10, 20_001)
    # a narrow spike (one sample) that a stride would miss, on noise
    a = np.sin(3 * t) + 0.01 * rng.standard_normal(t.size)
    a[12_345] = 5.0
    b = np.exp(-t) * np.cos(20 * t)
    i = minmax_indices([a, b], 600)
    assert i.size <= 600
    assert i[0] == 0 and i[-1] == t.size - 1
    assert np.all(np.diff(i) > 0)
    assert 12_345 in i  # the spike, by construction the global maximum of a
    assert b[i].min() == b.min() and b[i].max() == b.max()


def test_a_monotone_series_keeps_its_bucket_edges() -> None:
    # min and max of a rising ramp are a bucket's ends: the union is ~2 per bucket,
    # so the bisection uses nearly all the budget
    i = minmax_indices([np.linspace(0, 1, 10_000)], 1000)
    assert 900 <= i.size <= 1000


def test_bad_arguments_name_max_points() -> None:
    with pytest.raises(EngineError, match="max_points must be at least 100") as e:
        minmax_indices([np.zeros(10)], 10)
    assert e.value.loc == ("max_points",)
    with pytest.raises(EngineError, match="one time grid"):
        minmax_indices([np.zeros(10), np.zeros(11)], 200)
