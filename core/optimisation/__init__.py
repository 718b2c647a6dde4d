"""Optimisers as pure steps over a JSON-serialisable state: the generation loop they share
(:func:`drive`), a generation evaluated in chunks, and the three optimisers as
subpackages: :mod:`core.optimisation.ga` (GA-LQR), :mod:`core.optimisation.nsga2`
(the algorithm) and :mod:`core.optimisation.pareto` (the Pareto design of LQR weights).

This is the package's public face; each subpackage has its own.
"""

from __future__ import annotations

from core.optimisation import ga, nsga2, pareto
from core.optimisation.chunking import RowsEvaluator, concat_rows, split_rows
from core.optimisation.generations import Driven, GenerationLoop, drive

__all__ = [
    "Driven",
    "GenerationLoop",
    "RowsEvaluator",
    "concat_rows",
    "drive",
    "ga",
    "nsga2",
    "pareto",
    "split_rows",
]
