"""The generation loop every optimiser runs: start or resume, step until a stop criterion.

One driver for the GA (:mod:`core.optimisation.ga.algorithm`), NSGA-II
(:mod:`core.optimisation.nsga2.algorithm`) and the
Pareto study built on it (:mod:`core.optimisation.pareto.run`): they differ in their
states and steps, not in when they stop or whom they tell.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, Literal, TypeVar

__all__ = ["Driven", "GenerationLoop", "drive"]

S = TypeVar("S")
G = TypeVar("G")


@dataclass(frozen=True)
class Driven(Generic[S, G]):
    """What :func:`drive` returns: the last state, every summary, why it stopped, how long."""

    state: S
    history: list[G]
    stop_reason: str
    seconds: float


class GenerationLoop(Generic[S, G]):
    """The generation loop's bookkeeping: what to run next, and when to stop.

    Every optimiser's loop is this one, whoever runs the generations:
    :func:`drive` calls the steps itself; the service's job runner awaits
    them in its executor (``app/runner.py``). Between generations the checks
    are made in this order: each of ``checks`` (the first reason it returns
    stops the loop), then each ``(limit_s, reason)`` of ``limits`` against the
    seconds since the loop started.

    Parameters
    ----------
    finished : callable, optional
        The optimiser's own criterion on a state: a reason or None. A step may
        also return its reason with its state (:meth:`done`).
    state : optional
        Resume from this state instead of starting (generation 0 is not run).
    checks : sequence of callables, optional
        ``() -> str | None``: for example ``"cancelled"``.
    limits : sequence of (float, str), optional
        Wall-time limits and the reason each gives.

    Examples
    --------
    >>> loop = GenerationLoop(lambda s: "generations" if s >= 2 else None)
    >>> while (what := loop.next()) is not None:
    ...     loop.done(0 if what == "start" else loop.state + 1, what)
    >>> loop.state, loop.reason, loop.generations
    (2, 'generations', 3)
    """

    def __init__(
        self,
        finished: Callable[[S], str | None] | None = None,
        *,
        state: S | None = None,
        checks: Sequence[Callable[[], str | None]] = (),
        limits: Sequence[tuple[float, str]] = (),
    ) -> None:
        self._finished = finished
        self._checks = tuple(checks)
        self._limits = tuple(limits)
        self._t0 = time.perf_counter()
        self.state: S | None = state
        self.last: G | None = None
        self.generations = 0
        self.reason: str | None = None
        self._started = state is not None
        if self._started and finished is not None:
            self.reason = finished(state)  # type: ignore[arg-type]

    @property
    def seconds(self) -> float:
        """Seconds since the loop started."""
        return time.perf_counter() - self._t0

    def next(self) -> Literal["start", "advance"] | None:
        """``"start"`` (run generation 0), ``"advance"`` (run one more from :attr:`state`),
        or None: stopped, :attr:`reason` says why."""
        if self.reason is not None:
            return None
        if not self._started:
            return "start"
        for check in self._checks:
            why = check()
            if why is not None:
                self.reason = why
                return None
        elapsed = self.seconds
        for limit, why in self._limits:
            if elapsed > limit:
                self.reason = why
                return None
        return "advance"

    def done(self, state: S, summary: G, reason: str | None = None) -> None:
        """Record a generation: its state, its summary and, if the step says so, why it stops."""
        self._started = True
        self.state, self.last = state, summary
        self.generations += 1
        if reason is None and self._finished is not None:
            reason = self._finished(state)
        self.reason = reason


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
    stop = should_stop
    loop: GenerationLoop[S, G] = GenerationLoop(
        finished,
        state=state,
        checks=() if stop is None else (lambda: "cancelled" if stop() else None,),
        limits=() if time_limit_s is None else ((time_limit_s, "time_limit"),),
    )
    history: list[G] = []
    while (what := loop.next()) is not None:
        nxt, summ = start() if what == "start" else advance(loop.state)  # type: ignore[arg-type]
        history.append(summ)
        loop.done(nxt, summ)
        if on_generation:
            on_generation(summ)
    assert loop.reason is not None and loop.state is not None
    return Driven(loop.state, history, loop.reason, loop.seconds)
