"""The generation loop every optimiser runs: start or resume, step until a stop criterion.

One driver for the GA (:mod:`core.optimisation.ga.algorithm`), NSGA-II
(:mod:`core.optimisation.nsga2.algorithm`) and the
Pareto study built on it (:mod:`core.optimisation.pareto.run`): they differ in their
states and steps, not in when they stop or whom they tell.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["Driven", "drive"]

S = TypeVar("S")
G = TypeVar("G")


@dataclass(frozen=True)
class Driven(Generic[S, G]):
    """What :func:`drive` returns: the last state, every summary, why it stopped, how long."""

    state: S
    history: list[G]
    stop_reason: str
    seconds: float


def drive(
    start: Callable[[], tuple[S, G]],
    advance: Callable[[S], tuple[S, G]],
    finished: Callable[[S], str | None],
    *,
    state: S | None = None,
    on_generation: Callable[[G], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    time_limit_s: float | None = None,
) -> Driven[S, G]:
    """Run generations from ``start()`` (or from ``state``) until one of the criteria holds.

    Parameters
    ----------
    start : callable
        Generation 0: ``() -> (state, summary)``; not called when resuming.
    advance : callable
        One generation: ``state -> (state, summary)``.
    finished : callable
        The optimiser's own criterion: a reason ("generations", ...) or None.
    state : optional
        Resume from this state instead of starting.
    on_generation : callable, optional
        Called with each summary as it completes (progress, streaming).
    should_stop : callable, optional
        Checked between generations: "cancelled".
    time_limit_s : float, optional
        Checked between generations: "time_limit".

    Examples
    --------
    >>> r = drive(lambda: (0, "g0"), lambda s: (s + 1, f"g{s + 1}"),
    ...           lambda s: "generations" if s >= 2 else None)
    >>> r.state, r.history, r.stop_reason
    (2, ['g0', 'g1', 'g2'], 'generations')
    """
    t0 = time.perf_counter()
    history: list[G] = []
    if state is None:
        state, summ = start()
        history.append(summ)
        if on_generation:
            on_generation(summ)
    reason = finished(state)
    while reason is None:
        if should_stop is not None and should_stop():
            reason = "cancelled"
            break
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            reason = "time_limit"
            break
        state, summ = advance(state)
        history.append(summ)
        if on_generation:
            on_generation(summ)
        reason = finished(state)
    return Driven(state, history, reason, time.perf_counter() - t0)
