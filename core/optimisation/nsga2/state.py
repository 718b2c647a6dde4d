"""The saveable state of an NSGA-II run: population, archive, hypervolume.

Plain data and pure functions; the search itself is in :mod:`core.optimisation.nsga2.algorithm`.

- :class:`Archive` holds every feasible non-dominated point found so far;
  :func:`update_archive` merges new points into it, :func:`hypervolume`
  measures it against a reference point (:func:`reference_point`).
- :class:`NSGA2State` is the whole run after a generation; ``to_json`` gives
  plain JSON types and ``from_json`` restores it exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from pymoo.indicators.hv import HV  # type: ignore[import-untyped]

from core.optimisation.nsga2.space import (
    StateError,
    decode_floats,
    encode_floats,
    rng_from_json,
    rng_to_json,
)

__all__ = [
    "STATE_VERSION",
    "Archive",
    "NSGA2State",
    "hypervolume",
    "reference_point",
    "update_archive",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

STATE_VERSION = 1


def _ints(v: Any) -> IntArray:
    return np.array(v, dtype=np.int64).reshape(-1)


# --------------------------------------------------------------------------- archive


@dataclass(frozen=True)
class Archive:
    """The feasible non-dominated points found so far, in order of discovery.

    Attributes
    ----------
    Z, X : ndarray, shape (n, n_var)
        Genes and real values.
    F : ndarray, shape (n, n_obj)
    G : ndarray, shape (n, n_constr)
    eval_id : ndarray of int, shape (n,)
        Serial number of the evaluation that produced the point (0-based over the run).
    born : ndarray of int, shape (n,)
        Generation in which it was evaluated.
    """

    Z: Array
    X: Array
    F: Array
    G: Array
    eval_id: IntArray
    born: IntArray

    @classmethod
    def empty(cls, n_var: int, n_obj: int, n_constr: int) -> Archive:
        """An archive with no point."""
        return cls(
            Z=np.zeros((0, n_var)),
            X=np.zeros((0, n_var)),
            F=np.zeros((0, n_obj)),
            G=np.zeros((0, n_constr)),
            eval_id=np.zeros(0, dtype=np.int64),
            born=np.zeros(0, dtype=np.int64),
        )

    def __len__(self) -> int:
        return int(self.eval_id.size)

    def take(self, keep: npt.NDArray[np.bool_] | IntArray) -> Archive:
        """The members selected by a mask or index array."""
        return Archive(
            Z=self.Z[keep],
            X=self.X[keep],
            F=self.F[keep],
            G=self.G[keep],
            eval_id=self.eval_id[keep],
            born=self.born[keep],
        )

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types."""
        return {
            "Z": encode_floats(self.Z),
            "X": encode_floats(self.X),
            "F": encode_floats(self.F),
            "G": encode_floats(self.G),
            "eval_id": self.eval_id.tolist(),
            "born": self.born.tolist(),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any], n_var: int, n_obj: int, n_constr: int) -> Archive:
        """Inverse of :meth:`to_json`."""
        return cls(
            Z=decode_floats(d["Z"], n_var),
            X=decode_floats(d["X"], n_var),
            F=decode_floats(d["F"], n_obj),
            G=decode_floats(d["G"], n_constr),
            eval_id=_ints(d["eval_id"]),
            born=_ints(d["born"]),
        )


def _dominates(A: Array, B: Array) -> BoolArray:
    """``out[i, j]``: A[i] Pareto-dominates B[j] (minimisation)."""
    a, b = A[:, None, :], B[None, :, :]
    return cast("BoolArray", np.all(a <= b, axis=2) & np.any(a < b, axis=2))


def update_archive(archive: Archive, cand: Archive) -> tuple[Archive, IntArray, IntArray]:
    """Merge candidate points into the archive, keeping it non-dominated.

    A candidate enters unless an archive member or another candidate
    dominates it or has exactly its objectives (the earlier point is kept:
    archive members before candidates, candidates in order). Archive members
    dominated by an entering candidate leave. Callers pass only feasible
    points with finite objectives.

    Parameters
    ----------
    archive : Archive
    cand : Archive
        The new points, in the same layout.

    Returns
    -------
    archive : Archive
        The kept members in their order, then the entering candidates.
    added, removed : ndarray of int
        ``eval_id`` of the entering candidates and of the members that left.

    Examples
    --------
    >>> e = Archive.empty(1, 2, 0)
    >>> def pts(F, ids):
    ...     F = np.array(F, dtype=float)
    ...     n = len(F)
    ...     return Archive(np.zeros((n, 1)), np.zeros((n, 1)), F, np.zeros((n, 0)),
    ...                    np.array(ids), np.zeros(n, dtype=np.int64))
    >>> a, add, rem = update_archive(e, pts([[1, 2], [2, 1], [2, 2]], [0, 1, 2]))
    >>> a.eval_id.tolist(), add.tolist()
    ([0, 1], [0, 1])
    >>> a, add, rem = update_archive(a, pts([[0.5, 2], [1, 2]], [3, 4]))
    >>> a.eval_id.tolist(), add.tolist(), rem.tolist()
    ([1, 3], [3], [0])
    """
    if len(cand) == 0:
        return archive, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    C = cand.F
    ok = np.ones(len(cand), dtype=bool)
    if len(archive):
        # weakly dominated (<= in every objective) by an archive member: out
        ok &= ~np.any(np.all(archive.F[:, None, :] <= C[None, :, :], axis=2), axis=0)
    idx = np.flatnonzero(ok)
    Cs = C[idx]
    dom = _dominates(Cs, Cs)
    same = np.all(Cs[:, None, :] == Cs[None, :, :], axis=2)
    earlier_same = np.triu(same, k=1)  # [i, j], i < j: j repeats i
    keep = ~(np.any(dom, axis=0) | np.any(earlier_same, axis=0))
    entering = idx[keep]
    new = cand.take(entering)
    if len(archive) and len(new):
        gone = np.any(_dominates(new.F, archive.F), axis=0)
    else:
        gone = np.zeros(len(archive), dtype=bool)
    kept = archive.take(~gone)
    merged = Archive(
        Z=np.concatenate([kept.Z, new.Z]),
        X=np.concatenate([kept.X, new.X]),
        F=np.concatenate([kept.F, new.F]),
        G=np.concatenate([kept.G, new.G]),
        eval_id=np.concatenate([kept.eval_id, new.eval_id]),
        born=np.concatenate([kept.born, new.born]),
    )
    return merged, new.eval_id.copy(), archive.eval_id[gone].copy()


# --------------------------------------------------------------------------- hypervolume


def reference_point(F: Array, margin: float) -> Array:
    """The automatic reference point of an archive's objectives ``F``.

    ``nadir + margin * span`` per objective, with ``span = nadir - ideal``, or
    ``|nadir|`` where that is 0, or 1 where both are 0.

    Examples
    --------
    >>> reference_point(np.array([[0.0, 2.0], [1.0, 0.0]]), 0.1).tolist()
    [1.1, 2.2]
    >>> reference_point(np.array([[0.0, -2.0]]), 0.5).tolist()
    [0.5, -1.0]
    """
    ideal, nadir = F.min(axis=0), F.max(axis=0)
    span = nadir - ideal
    span = np.where(span > 0, span, np.abs(nadir))
    span = np.where(span > 0, span, 1.0)
    return cast("Array", nadir + margin * span)


def hypervolume(F: Array, ref_point: Array) -> float:
    """Hypervolume dominated by ``F`` up to ``ref_point`` (pymoo's ``HV``; 0 when empty).

    Points that do not strictly dominate the reference point add nothing.

    Examples
    --------
    >>> hypervolume(np.array([[0.0, 1.0], [1.0, 0.0], [3.0, 0.0]]), np.array([2.0, 2.0]))
    3.0
    """
    if F.shape[0] == 0:
        return 0.0
    return float(HV(ref_point=np.asarray(ref_point, dtype=float)).do(F))


# --------------------------------------------------------------------------- state


@dataclass
class NSGA2State:
    """The whole state of an NSGA-II run after a generation.

    Attributes
    ----------
    generation : int
        0 = the evaluated initial population (pymoo's ``n_gen`` 1).
    evaluations : int
        Problem evaluations so far (also the next ``eval_id``).
    Z, X : ndarray, shape (N, n_var)
        Population genes (what the operators see) and real values (what the problem saw).
    F : ndarray, shape (N, n_obj)
    G : ndarray, shape (N, n_constr)
        Inequality constraints, feasible where ``G <= 0``.
    cv : ndarray, shape (N,)
        Total violation ``sum(max(G, 0))``; ``inf`` where G holds NaN or F is
        not all finite. Feasible iff ``cv == 0``.
    rank : ndarray of int, shape (N,)
        Front index under constraint domination: the feasible members'
        non-dominated rank, then the infeasible ones ranked by ``cv`` after them.
    crowding : ndarray, shape (N,)
        Crowding distance within the member's front, as the survival computed
        it (``inf`` at a front's extremes); NaN for infeasible members.
    eval_id, born : ndarray of int, shape (N,)
        Evaluation serial number and generation of evaluation of each member.
    archive : Archive
    ref_point : ndarray or None, shape (n_obj,)
        Hypervolume reference point, fixed once set (see :mod:`core.optimisation.nsga2.algorithm`).
    box_lower : ndarray or None, shape (n_obj,)
        The archive's ideal point when the reference was fixed; the
        normalised hypervolume divides by ``prod(ref_point - box_lower)``.
    hv_history : list of float
        Archive hypervolume after each generation 0..generation.
    rng_state : dict
        ``Generator.bit_generator.state`` (PCG64).
    last_offspring : int
        Offspring produced in the last generation (0: mating exhausted).
    log : tuple of bool
        Per-variable log10 flag the run was started with.
    extras : dict
        Not saved: free for callers' caches (per-point metrics, gains).
    """

    generation: int
    evaluations: int
    Z: Array
    X: Array
    F: Array
    G: Array
    cv: Array
    rank: IntArray
    crowding: Array
    eval_id: IntArray
    born: IntArray
    archive: Archive
    ref_point: Array | None
    box_lower: Array | None
    hv_history: list[float]
    rng_state: dict[str, Any]
    last_offspring: int
    log: tuple[bool, ...]
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return int(self.Z.shape[1])

    @property
    def n_obj(self) -> int:
        """Number of objectives."""
        return int(self.F.shape[1])

    @property
    def n_constr(self) -> int:
        """Number of inequality constraints."""
        return int(self.G.shape[1])

    @property
    def feasible(self) -> BoolArray:
        """Members with no violation."""
        return self.cv <= 0.0

    @property
    def hypervolume(self) -> float:
        """The archive's hypervolume after this generation."""
        return self.hv_history[-1]

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types; every float round-trips exactly through ``json``."""
        return {
            "version": STATE_VERSION,
            "generation": self.generation,
            "evaluations": self.evaluations,
            "n_var": self.n_var,
            "n_obj": self.n_obj,
            "n_constr": self.n_constr,
            "log": list(self.log),
            "population": {
                "Z": encode_floats(self.Z),
                "X": encode_floats(self.X),
                "F": encode_floats(self.F),
                "G": encode_floats(self.G),
                "cv": encode_floats(self.cv),
                "rank": self.rank.tolist(),
                "crowding": encode_floats(self.crowding),
                "eval_id": self.eval_id.tolist(),
                "born": self.born.tolist(),
            },
            "archive": self.archive.to_json(),
            "ref_point": None if self.ref_point is None else encode_floats(self.ref_point),
            "box_lower": None if self.box_lower is None else encode_floats(self.box_lower),
            "hv_history": encode_floats(self.hv_history),
            "rng_state": rng_to_json(self.rng_state),
            "last_offspring": self.last_offspring,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> NSGA2State:
        """Inverse of :meth:`to_json`.

        Raises
        ------
        StateError
            Unknown version, missing key or an entry of the wrong type.
        """
        try:
            if d["version"] != STATE_VERSION:
                raise StateError(f"state version {d['version']!r} is not {STATE_VERSION}")
            nv, no, nc = int(d["n_var"]), int(d["n_obj"]), int(d["n_constr"])
            p = d["population"]
            ref = d["ref_point"]
            box = d["box_lower"]
            return cls(
                generation=int(d["generation"]),
                evaluations=int(d["evaluations"]),
                Z=decode_floats(p["Z"], nv),
                X=decode_floats(p["X"], nv),
                F=decode_floats(p["F"], no),
                G=decode_floats(p["G"], nc),
                cv=decode_floats(p["cv"]).reshape(-1),
                rank=_ints(p["rank"]),
                crowding=decode_floats(p["crowding"]).reshape(-1),
                eval_id=_ints(p["eval_id"]),
                born=_ints(p["born"]),
                archive=Archive.from_json(d["archive"], nv, no, nc),
                ref_point=None if ref is None else decode_floats(ref).reshape(-1),
                box_lower=None if box is None else decode_floats(box).reshape(-1),
                hv_history=[float(v) for v in decode_floats(d["hv_history"]).reshape(-1)],
                rng_state=rng_from_json(d["rng_state"]),
                last_offspring=int(d["last_offspring"]),
                log=tuple(bool(b) for b in d["log"]),
            )
        except StateError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise StateError(f"not an NSGA-II state: {type(exc).__name__}: {exc}") from exc
