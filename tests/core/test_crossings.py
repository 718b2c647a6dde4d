"""The compiled level crossings equal the vectorised numpy definitions, to the bit.

Reference: the numpy formulas the kernel used before the loops were compiled
(kept here, and only here, as the reference), on random signals that cross
their levels, start above them, never reach them, stay outside their band at
the end, are flat at a crossing, or hold NaN.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from core.numerics.crossings import first_crossing, last_exit

Array = npt.NDArray[np.float64]


def _first_crossing_numpy(t: Array, y: Array, level: Array) -> Array:
    above = y >= level[:, None]
    k = np.argmax(above, axis=1)
    hit = above[np.arange(y.shape[0]), k]
    out = np.full(y.shape[0], np.inf)
    i = np.flatnonzero(hit)
    ki = k[i]
    prev = np.maximum(ki - 1, 0)
    y0, y1 = y[i, prev], y[i, ki]
    frac = np.where((ki > 0) & (y1 != y0), (level[i] - y0) / np.where(y1 != y0, y1 - y0, 1.0), 1.0)
    out[i] = np.where(ki > 0, t[prev] + frac * (t[ki] - t[prev]), t[0])
    return out


def _last_exit_numpy(t: Array, y: Array, center: Array, band: Array) -> Array:
    dev = np.abs(y - center[:, None]) - band[:, None]
    outside = dev > 0
    T = y.shape[1]
    last = T - 1 - np.argmax(outside[:, ::-1], axis=1)
    any_out = outside.any(axis=1)
    ts = np.zeros(y.shape[0])
    ok = any_out & (last < T - 1)
    i = np.flatnonzero(ok)
    k = last[i]
    d0, d1 = dev[i, k], dev[i, k + 1]
    ts[i] = t[k] + d0 / (d0 - d1) * (t[k + 1] - t[k])
    ts[any_out & (last == T - 1)] = np.inf
    return ts


def _signals(rng: np.random.Generator, N: int, T: int) -> tuple[Array, Array]:
    t = np.arange(T) * 1e-3
    decay = np.exp(-t / rng.uniform(0.1, 2.0, (N, 1)))
    y = 1.0 - decay * np.cos(rng.uniform(1, 30, (N, 1)) * t) + 1e-3 * rng.standard_normal((N, T))
    y[0, :] = 0.5  # flat: never crosses 0.9, always inside a wide band
    y[1, :10] = 0.95  # starts above the 0.9 level
    y[2, -1] = 5.0  # outside the band at the last sample
    y[3, T // 4 : T // 4 + 10] = 0.9  # flat stretch exactly at a level
    y[4, T // 2] = np.nan
    return t, y


def test_first_crossing_equals_the_numpy_definition() -> None:
    rng = np.random.default_rng(7)
    for N, T in ((8, 5001), (6, 37), (5, 2)):
        t, y = _signals(rng, N, T)
        for lvl in (0.1, 0.9, 1.0, 2.0, -1.0):
            level = np.full(N, lvl)
            np.testing.assert_array_equal(
                first_crossing(t, y, level), _first_crossing_numpy(t, y, level)
            )
        level = rng.uniform(0.0, 1.2, N)
        got = first_crossing(t, y[:, ::1], level)
        np.testing.assert_array_equal(got, _first_crossing_numpy(t, y, level))
        # a strided view (an output row of a simulated block) gives the same
        block = np.stack([y, -y], axis=1)
        np.testing.assert_array_equal(first_crossing(t, block[:, 0], level), got)


def test_last_exit_equals_the_numpy_definition() -> None:
    rng = np.random.default_rng(8)
    for N, T in ((8, 5001), (6, 37), (5, 2)):
        t, y = _signals(rng, N, T)
        for c, b in ((1.0, 0.02), (1.0, 1e-6), (0.0, 10.0), (0.5, 0.0)):
            center, band = np.full(N, c), np.full(N, b)
            np.testing.assert_array_equal(
                last_exit(t, y, center, band), _last_exit_numpy(t, y, center, band)
            )
        center, band = rng.uniform(0.5, 1.5, N), rng.uniform(0.0, 0.1, N)
        block = np.stack([y, -y], axis=1)
        np.testing.assert_array_equal(
            last_exit(t, block[:, 0], center, band), _last_exit_numpy(t, y, center, band)
        )


def test_rows_of_another_length_are_refused_by_name() -> None:
    # the compiled loops do not check their indices: the wrappers check the shapes
    t, y = _signals(np.random.default_rng(9), 6, 40)
    with pytest.raises(ValueError, match="level has shape"):
        first_crossing(t, y, np.ones(5))
    with pytest.raises(ValueError, match="band has shape"):
        last_exit(t, y, np.ones(6), np.ones(7))
    with pytest.raises(ValueError, match="expected"):
        first_crossing(t[:-1], y, np.ones(6))
