"""Per-generation summaries of an NSGA-II run, JSON-serialisable."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from core.optimisation.nsga2.space import decode_floats, encode_floats

__all__ = ["NSGA2GenerationSummary", "PointSet"]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class PointSet:
    """Points with their origin, objectives, constraints and feasibility.

    Attributes
    ----------
    eval_id : ndarray of int, shape (n,)
        Serial number of the evaluation that produced each point.
    born : ndarray of int, shape (n,)
        Generation in which it was evaluated.
    X : ndarray, shape (n, n_var)
        Real decision values (what the problem saw).
    F : ndarray, shape (n, n_obj)
    G : ndarray, shape (n, n_constr)
    cv : ndarray, shape (n,)
        Total constraint violation (0 where feasible).
    """

    eval_id: IntArray
    born: IntArray
    X: Array
    F: Array
    G: Array
    cv: Array

    @property
    def feasible(self) -> BoolArray:
        """No violation."""
        return self.cv <= 0.0

    def __len__(self) -> int:
        return int(self.eval_id.size)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (non-finite floats as strings)."""
        return {
            "eval_id": self.eval_id.tolist(),
            "born": self.born.tolist(),
            "X": encode_floats(self.X),
            "F": encode_floats(self.F),
            "G": encode_floats(self.G),
            "cv": encode_floats(self.cv),
            "feasible": self.feasible.tolist(),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> PointSet:
        """Inverse of :meth:`to_json` (``feasible`` is recomputed from ``cv``)."""
        X = decode_floats(d["X"])
        n = len(d["eval_id"])

        def mat(v: Any) -> Array:
            a = decode_floats(v)
            return a.reshape(n, -1) if n else a.reshape(0, 0)

        return cls(
            eval_id=np.array(d["eval_id"], dtype=np.int64),
            born=np.array(d["born"], dtype=np.int64),
            X=X.reshape(n, -1) if n else X.reshape(0, 0),
            F=mat(d["F"]),
            G=mat(d["G"]),
            cv=decode_floats(d["cv"]).reshape(-1),
        )


@dataclass(frozen=True)
class NSGA2GenerationSummary:
    """What one generation produced; JSON-serialisable through :meth:`to_json`.

    Attributes
    ----------
    generation, evaluations : int
    population_size, n_offspring, n_feasible : int
        Members, offspring evaluated this generation (the whole population at
        generation 0), feasible members.
    front_index : list of int
        Population indices of the current non-dominated set (rank 0 under
        constraint domination: the feasible non-dominated members, or, when no
        member is feasible, those of least violation).
    front : PointSet
        Those members.
    archive_size : int
    archive_added : PointSet
        Points that entered the archive this generation.
    archive_removed : list of int
        ``eval_id`` of the archive points that left it (dominated by a newcomer).
    hypervolume : float
        Of the archive, against ``ref_point`` (0 while no reference is fixed).
    hypervolume_normalised : float or None
    ref_point : list of float or None
    extra : dict
        Free for callers (gains, metrics per point); copied into the JSON.
    """

    generation: int
    evaluations: int
    population_size: int
    n_offspring: int
    n_feasible: int
    front_index: list[int]
    front: PointSet
    archive_size: int
    archive_added: PointSet
    archive_removed: list[int]
    hypervolume: float
    hypervolume_normalised: float | None
    ref_point: list[float] | None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A plain dict (JSON types only)."""
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "population_size": self.population_size,
            "n_offspring": self.n_offspring,
            "n_feasible": self.n_feasible,
            "front_index": list(self.front_index),
            "front": self.front.to_json(),
            "archive_size": self.archive_size,
            "archive_added": self.archive_added.to_json(),
            "archive_removed": list(self.archive_removed),
            "hypervolume": self.hypervolume,
            "hypervolume_normalised": self.hypervolume_normalised,
            "ref_point": None if self.ref_point is None else encode_floats(self.ref_point),
            "extra": dict(self.extra),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> NSGA2GenerationSummary:
        """Inverse of :meth:`to_json`."""
        ref = d["ref_point"]
        return cls(
            generation=int(d["generation"]),
            evaluations=int(d["evaluations"]),
            population_size=int(d["population_size"]),
            n_offspring=int(d["n_offspring"]),
            n_feasible=int(d["n_feasible"]),
            front_index=[int(i) for i in d["front_index"]],
            front=PointSet.from_json(d["front"]),
            archive_size=int(d["archive_size"]),
            archive_added=PointSet.from_json(d["archive_added"]),
            archive_removed=[int(i) for i in d["archive_removed"]],
            hypervolume=float(d["hypervolume"]),
            hypervolume_normalised=(
                None if d["hypervolume_normalised"] is None else float(d["hypervolume_normalised"])
            ),
            ref_point=None if ref is None else decode_floats(ref).tolist(),
            extra=dict(d.get("extra", {})),
        )
