"""Decision-variable space, typed errors and the exact JSON codec of the NSGA-II engine.

- :class:`VariableSpace` maps the genes the operators work on (``Z``) to the
  values the problem sees (``X``): identity for linear variables,
  ``X = 10**Z`` for log-scaled ones (bounds snapped exactly).
- :func:`encode_floats` / :func:`decode_floats`: JSON has no infinity or NaN;
  non-finite floats travel as the strings ``"inf"``, ``"-inf"``, ``"nan"``,
  finite ones as floats (which Python's ``json`` round-trips exactly).
- PCG64 states with their 128-bit integers as decimal strings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import numpy.typing as npt

__all__ = [
    "NSGA2Error",
    "ProblemOutputError",
    "StateError",
    "VariableBoundsError",
    "VariableSpace",
    "decode_floats",
    "encode_floats",
    "rng_from_json",
    "rng_from_state",
    "rng_to_json",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


class NSGA2Error(ValueError):
    """Base of the NSGA-II engine's errors (a ``ValueError``)."""


class VariableBoundsError(NSGA2Error):
    """Decision-variable bounds or scaling flags are not admissible."""


class ProblemOutputError(NSGA2Error):
    """A problem's ``evaluate`` returned arrays of the wrong shape or type."""


class StateError(NSGA2Error):
    """A saved state does not fit the problem or configuration it is resumed with."""


# --------------------------------------------------------------------------- JSON floats


def encode_floats(a: npt.ArrayLike) -> Any:
    """Nested lists of floats; non-finite entries as ``"inf"``, ``"-inf"``, ``"nan"``.

    Finite floats stay floats: Python's ``json`` (and orjson) write the
    shortest repr, which reads back bit for bit.

    Examples
    --------
    >>> encode_floats([1.5, float("inf"), -float("inf")])
    [1.5, 'inf', '-inf']
    """
    arr = np.asarray(a, dtype=float)
    if bool(np.all(np.isfinite(arr))):
        return arr.tolist()
    out = arr.astype(object)
    out[np.isnan(arr)] = "nan"
    out[arr == np.inf] = "inf"
    out[arr == -np.inf] = "-inf"
    return out.tolist()


def _decode_scalar(v: Any) -> float:
    if isinstance(v, str):
        if v not in _NON_FINITE:
            raise StateError(f"float field holds the string {v!r}; only inf, -inf, nan allowed")
        return _NON_FINITE[v]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise StateError(f"float field holds {v!r} of type {type(v).__name__}")
    return float(v)


def decode_floats(v: Any, width: int | None = None) -> Array:
    """Inverse of :func:`encode_floats`; with ``width``, a matrix of that many columns.

    Examples
    --------
    >>> decode_floats(["inf", 2.0]).tolist()
    [inf, 2.0]
    >>> decode_floats([], width=3).shape
    (0, 3)
    """

    def walk(x: Any) -> Any:
        if isinstance(x, list):
            return [walk(y) for y in x]
        return _decode_scalar(x)

    arr = np.array(walk(v), dtype=float)
    if width is None:
        return arr
    if arr.ndim == 1 and arr.size == 0:
        return arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise StateError(f"expected rows of {width} floats, got an array of shape {arr.shape}")
    return arr


def _ints(v: Any) -> IntArray:
    return np.array(v, dtype=np.int64).reshape(-1)


def rng_to_json(state: dict[str, Any]) -> dict[str, Any]:
    """PCG64 state with its 128-bit integers as decimal strings (exact in any JSON reader)."""
    inner = state["state"]
    return {**state, "state": {"state": str(inner["state"]), "inc": str(inner["inc"])}}


def rng_from_json(state: dict[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`rng_to_json`."""
    inner = state["state"]
    return {**state, "state": {"state": int(inner["state"]), "inc": int(inner["inc"])}}


def rng_from_state(state: dict[str, Any]) -> np.random.Generator:
    """A fresh ``Generator`` positioned at ``state`` (a PCG64 state dict)."""
    if state.get("bit_generator") != "PCG64":
        raise StateError(
            f"rng_state.bit_generator must be 'PCG64', got {state.get('bit_generator')!r}"
        )
    bg = np.random.PCG64()
    bg.state = cast("Any", state)
    return np.random.Generator(bg)


# --------------------------------------------------------------------------- variable space


def _log10_where(x: Array, log: BoolArray) -> Array:
    out = np.array(x, dtype=float)
    out[log] = np.log10(x[log])
    return out


@dataclass(frozen=True)
class VariableSpace:
    """Bounds of the decision variables and which of them are searched in log10.

    Attributes
    ----------
    xl, xu : ndarray, shape (n_var,)
        Bounds of the real values the problem sees.
    log : ndarray of bool, shape (n_var,)
        True where the operators work on ``log10(x)``.
    names : tuple of str
        Variable names, used in error messages.
    """

    xl: Array
    xu: Array
    log: BoolArray
    names: tuple[str, ...]

    @classmethod
    def of(
        cls,
        xl: npt.ArrayLike,
        xu: npt.ArrayLike,
        log: Sequence[bool] | None = None,
        names: Sequence[str] | None = None,
    ) -> VariableSpace:
        """Validated space: finite bounds, ``xl <= xu``, positive bounds where log-scaled.

        Parameters
        ----------
        xl, xu : array_like, shape (n_var,)
            Lower and upper bounds (real values).
        log : sequence of bool, optional
            Per-variable log10 flag; default all linear.
        names : sequence of str, optional
            Variable names; default ``x0, x1, ...``.

        Returns
        -------
        VariableSpace

        Raises
        ------
        VariableBoundsError
            Bounds not 1-D of one length, not finite, ``xl > xu``, a log-scaled
            variable with a bound <= 0, or ``log``/``names`` of another length.

        Examples
        --------
        >>> s = VariableSpace.of([1e-2, 0.0], [1e3, 1.0], log=[True, False], names=["q", "a"])
        >>> s.zl.tolist(), s.zu.tolist()
        ([-2.0, 0.0], [3.0, 1.0])
        >>> VariableSpace.of([0.0], [1.0], log=[True], names=["r1"])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        core.optimisation.nsga2.space.VariableBoundsError: log-scaled variable 'r1' (index 0)...
        """
        lo = np.array(xl, dtype=float)
        hi = np.array(xu, dtype=float)
        if lo.ndim != 1 or hi.shape != lo.shape or lo.size == 0:
            raise VariableBoundsError(
                f"xl and xu must be 1-D of one length >= 1, got shapes {lo.shape} and {hi.shape}"
            )
        n = lo.size
        nm = tuple(names) if names is not None else tuple(f"x{i}" for i in range(n))
        if len(nm) != n:
            raise VariableBoundsError(f"names has {len(nm)} entries, n_var is {n}")
        flags = np.zeros(n, dtype=bool) if log is None else np.array(log, dtype=bool)
        if flags.shape != (n,):
            raise VariableBoundsError(f"log has {flags.size} entries, n_var is {n}")
        for i in range(n):
            if not (math.isfinite(lo[i]) and math.isfinite(hi[i])):
                raise VariableBoundsError(
                    f"variable {nm[i]!r} (index {i}) needs finite bounds, "
                    f"got xl={lo[i]}, xu={hi[i]}"
                )
            if lo[i] > hi[i]:
                raise VariableBoundsError(
                    f"variable {nm[i]!r} (index {i}) has xl={lo[i]} > xu={hi[i]}"
                )
            if flags[i] and not lo[i] > 0:
                raise VariableBoundsError(
                    f"log-scaled variable {nm[i]!r} (index {i}) needs positive bounds, "
                    f"got xl={lo[i]}, xu={hi[i]}"
                )
        lo.setflags(write=False)
        hi.setflags(write=False)
        flags.setflags(write=False)
        return cls(xl=lo, xu=hi, log=flags, names=nm)

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return int(self.xl.size)

    @property
    def zl(self) -> Array:
        """Lower bounds of the genes (``log10(xl)`` where log-scaled)."""
        return _log10_where(self.xl, self.log)

    @property
    def zu(self) -> Array:
        """Upper bounds of the genes (``log10(xu)`` where log-scaled)."""
        return _log10_where(self.xu, self.log)

    def to_real(self, Z: npt.ArrayLike) -> Array:
        """Genes -> the values the problem sees.

        Linear variables pass unchanged (bit for bit). Log-scaled ones are
        ``10**z``, with a gene on its bound mapped exactly onto the real bound
        and the result clipped into ``[xl, xu]`` (``10**log10(x)`` may be 1 ulp off).

        Examples
        --------
        >>> s = VariableSpace.of([1e-3], [1e2], log=[True])
        >>> s.to_real([[-3.0], [0.5], [2.0]]).ravel().tolist()[::2]
        [0.001, 100.0]
        """
        z = np.array(Z, dtype=float)
        if not bool(self.log.any()):
            return z
        x = z.copy()
        cols = np.flatnonzero(self.log)
        zl, zu = self.zl[cols], self.zu[cols]
        xl, xu = self.xl[cols], self.xu[cols]
        zc = z[..., cols]
        xc = np.clip(np.power(10.0, zc), xl, xu)
        xc = np.where(zc <= zl, xl, xc)
        xc = np.where(zc >= zu, xu, xc)
        x[..., cols] = xc
        return x

    def to_genes(self, X: npt.ArrayLike) -> Array:
        """Real values -> genes (``log10`` where log-scaled); bounds map onto gene bounds.

        Examples
        --------
        >>> s = VariableSpace.of([1e-3, -1.0], [1e2, 1.0], log=[True, False])
        >>> s.to_genes([[1e-3, 0.25]]).tolist()
        [[-3.0, 0.25]]
        """
        x = np.array(X, dtype=float)
        if not bool(self.log.any()):
            return x
        z = x.copy()
        cols = np.flatnonzero(self.log)
        with np.errstate(divide="ignore", invalid="ignore"):
            zc = np.log10(x[..., cols])
        zc = np.where(x[..., cols] <= self.xl[cols], self.zl[cols], zc)
        zc = np.where(x[..., cols] >= self.xu[cols], self.zu[cols], zc)
        z[..., cols] = zc
        return z
