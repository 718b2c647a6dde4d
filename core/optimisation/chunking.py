"""A population evaluated in chunks: splitting the candidates, joining their results.

An evaluation of a batch of candidates (the GA's
:class:`core.optimisation.ga.fitness.GAFitness`, NSGA-II's
:class:`core.optimisation.pareto.problem.Batch`) is
row-independent: candidate ``i``'s numbers do not depend on which other
candidates share its batch (tested bit for bit). So a generation may be
evaluated in chunks on several workers (:meth:`app.executors.DaskExecutor.fan_out`)
and joined back, in order, to exactly the whole batch's result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

__all__ = ["RowsEvaluator", "concat_rows", "split_rows"]

T = TypeVar("T")

#: What evaluates a batch of candidates (rows) into a row-indexed result.
RowsEvaluator = Callable[[npt.NDArray[np.float64]], T]


def split_rows(rows: npt.ArrayLike, n_chunks: int) -> list[npt.NDArray[np.float64]]:
    """``rows`` (N, g) in ``n_chunks`` consecutive chunks of sizes differing by at most one.

    Examples
    --------
    >>> [c.shape[0] for c in split_rows(np.zeros((10, 5)), 3)]
    [4, 3, 3]
    """
    a = np.asarray(rows, dtype=float)
    if n_chunks < 1:
        raise ValueError(f"n_chunks must be at least 1, not {n_chunks}")
    return [c for c in np.array_split(a, min(n_chunks, max(a.shape[0], 1))) if c.shape[0]]


def _join(values: Sequence[Any], name: str) -> Any:
    first = values[0]
    if isinstance(first, np.ndarray):
        return np.concatenate(values, axis=0)
    if isinstance(first, dict):
        return {k: _join([v[k] for v in values], f"{name}.{k}") for k in first}
    raise TypeError(f"field {name!r} is neither an array nor a dict of arrays")


def concat_rows(parts: Sequence[T]) -> T:
    """The chunks' results joined along the candidate axis, in order.

    ``parts`` are instances of one frozen dataclass whose fields are arrays
    with the candidates on the leading axis (or dicts of such arrays).

    Examples
    --------
    >>> from core.optimisation.pareto.problem import Batch
    >>> b = Batch(*(np.zeros((2, 1)),) * 4, ok=np.ones(2, bool), stable=np.ones(2, bool))
    >>> concat_rows([b, b]).F.shape
    (4, 1)
    """
    if not parts:
        raise ValueError("no chunks to join")
    first = parts[0]
    if len(parts) == 1:
        return first
    cls = type(first)
    if not dataclasses.is_dataclass(first) or any(type(p) is not cls for p in parts):
        raise TypeError("chunks must be instances of one dataclass")
    fields = {
        f.name: _join([getattr(p, f.name) for p in parts], f.name)
        for f in dataclasses.fields(first)
    }
    out: T = cls(**fields)
    return out
