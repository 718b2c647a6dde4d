"""Job kinds: what the runner can run, one registry entry per optimiser.

A job is a sequence of pure steps over a JSON state: an initial call that
builds generation 0, then one call per generation, each returning the next
state, the generation's summary and, once the run is over, why it stopped.
Those calls are *worker functions*: top-level functions of
:mod:`app.worker` taking and returning JSON-able values only, so that any
executor can run them (a spawn process pool pickles them by name, Dask ships
them to other machines). The runner, the store, the stream and the job
routes are the same for every kind; a job row carries its kind (``ga`` by
default).

Registering a kind (``nsga2`` for instance) takes its config model and two
worker functions::

    # app/worker.py
    def nsga2_initial(config_json: str) -> WorkerResult:
        cfg = NSGA2Config.model_validate_json(config_json)
        state, summary = nsga2.start_nsga2(problem_for(cfg), cfg)
        return state.to_json(), summary.to_json(), nsga2.nsga2_finished(state, cfg)

    def nsga2_step(config_json: str, state: dict[str, Any]) -> WorkerResult:
        cfg = NSGA2Config.model_validate_json(config_json)
        state = NSGA2State.from_json(state)
        nxt, summary = nsga2.step_nsga2(state, problem_for(cfg), cfg)
        return nxt.to_json(), summary.to_json(), nsga2.nsga2_finished(nxt, cfg)

    # app/kinds.py
    register(JobKind("nsga2", NSGA2Config, worker.nsga2_initial, worker.nsga2_step,
                     check=limits.check_nsga2_config))

and a route that calls ``runner.submit(config, kind="nsga2")``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from app import worker
from app.worker import WorkerResult
from core.optimisation.ga import GAConfig

if TYPE_CHECKING:
    from app.settings import Settings

__all__ = ["DEFAULT_KIND", "KINDS", "JobKind", "UnknownKindError", "get_kind", "register"]

#: The kind of a job stored before kinds existed, and of ``POST /api/ga/jobs``.
DEFAULT_KIND = "ga"


class UnknownKindError(KeyError):
    """No job kind of that name is registered in this process."""


@dataclass(frozen=True)
class JobKind:
    """One optimiser the runner can run.

    Attributes
    ----------
    name : str
        Stored in ``jobs.kind`` and answered as ``kind`` (at most 20 characters).
    config_model : type of pydantic BaseModel
        Validates the stored config (``model_validate``) and serialises it
        for the workers (``model_dump_json``). Its ``seed``, ``vehicle``,
        ``generations`` and ``time_limit_s`` fields are read when present.
    initial : callable ``(config_json) -> (state, summary, stop_reason)``
        Worker function: generation 0.
    step : callable ``(config_json, state) -> (state, summary, stop_reason)``
        Worker function: the next generation; ``stop_reason`` is None while
        the run goes on, else why it stops (``"generations"``, ``"stall"``...).
    check : callable ``(settings, config) -> None``, optional
        The service's limits, checked on submit and resume (raises a
        ``ValueError`` subclass or ``ApiError`` naming the field and the limit).
    """

    name: str
    config_model: type[BaseModel]
    initial: Callable[[str], WorkerResult]
    step: Callable[[str, dict[str, Any]], WorkerResult]
    check: Callable[[Settings, Any], None] | None = None

    def __post_init__(self) -> None:
        if not self.name or len(self.name) > 20:
            raise ValueError(f"a job kind name has 1 to 20 characters, not {self.name!r}")

    @staticmethod
    def seed(config: BaseModel) -> int:
        """The run's seed (0 when the config has none)."""
        return int(getattr(config, "seed", 0) or 0)

    @staticmethod
    def vehicle(config: BaseModel) -> str:
        """The vehicle name stored with the job (``-`` when the config has none)."""
        return str(getattr(config, "vehicle", "-"))[:20]

    @staticmethod
    def time_limit_s(config: BaseModel) -> float | None:
        """The run's own wall-time limit, if its config has one."""
        v = getattr(config, "time_limit_s", None)
        return None if v is None else float(v)


KINDS: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    """Add (or replace) a job kind; returns it."""
    KINDS[kind.name] = kind
    return kind


def get_kind(name: str | None) -> JobKind:
    """The registered kind ``name`` (``None`` is the default kind).

    Raises
    ------
    UnknownKindError
        No such kind here (a newer replica may have stored it).

    Examples
    --------
    >>> get_kind("ga").config_model.__name__
    'GAConfig'
    """
    try:
        return KINDS[name or DEFAULT_KIND]
    except KeyError:
        raise UnknownKindError(
            f"job kind {name!r} is not known to this server (known: {sorted(KINDS)})"
        ) from None


def _check_ga(settings: Settings, config: Any) -> None:
    from app import limits

    limits.check_ga_config(settings, config)


register(JobKind(DEFAULT_KIND, GAConfig, worker.ga_initial, worker.ga_step, check=_check_ga))


#: The multi-objective design (NSGA-II over LQR weights, :mod:`core.optimisation.pareto.run`).
NSGA2_KIND = "nsga2"


def _check_nsga2(settings: Settings, config: Any) -> None:
    from app import limits

    limits.check_nsga2_config(settings, config)


def _register_nsga2() -> JobKind:
    from core.optimisation.pareto import ParetoConfig

    kind = JobKind(
        NSGA2_KIND, ParetoConfig, worker.nsga2_initial, worker.nsga2_step, check=_check_nsga2
    )
    return register(kind)


_register_nsga2()
