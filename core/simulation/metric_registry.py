"""One registry of every metric the engine computes: key, signal, statistic, unit, label.

Every key follows one pattern, ``<signal>_<stat>_<unit>``:
``body_accel_wk_rms_m_s2`` is the ISO 2631-1 Wk-weighted RMS (stat
``wk_rms``) of the body acceleration (signal ``body_accel``) in m/s^2. The
API, the CLI, ``reproduce --json``, the dashboard (which takes its labels and
units from ``/api/metrics``) and the tests use these keys and nothing else.

A metric *applies* to

- ``"step"``: a road step only (step response characteristics, and J in
  closed form);
- ``"any"``: any road (peaks, RMS values and the like of a signal);
- ``"loop"``: the closed loop itself, whatever the road (its steady-state
  error to a road step, its dominant pole).

Step characteristics of the body position are defined relative to the
*road step height* (the reference the body must follow), as the step plot
draws them: the overshoot is how far the body rises above the step, the
settling time is the last exit from the 2 % band around the step height.
The same quantities relative to the response's own final value (MATLAB's
``stepinfo``) are reported beside them as information (``..._final_...``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

__all__ = [
    "METRICS",
    "SIGNALS",
    "STUDY_METRICS",
    "MetricInfo",
    "Signal",
    "metric",
    "metrics_for_outputs",
    "register_metric",
]

Applies = Literal["step", "any", "loop"]


@dataclass(frozen=True)
class Signal:
    """A time signal the metrics are taken of.

    Attributes
    ----------
    name : str
        The key prefix (``body_accel``).
    output : str
        The model output it is computed from (``body_acceleration``);
        derived signals (``power``, ``tyre_load``) name their main output.
    unit : str
        The unit as a key token (``m_s2``).
    unit_text : str
        The unit for display (``m/s^2``).
    label : str
        For display (``body acceleration``).
    scale : float
        Factor from the output's unit to the signal's (rad -> deg: 180/pi).
    """

    name: str
    output: str
    unit: str
    unit_text: str
    label: str
    scale: float = 1.0


@dataclass(frozen=True)
class MetricInfo:
    """One metric: its key and what it is.

    Attributes
    ----------
    key : str
        ``<signal>_<stat>_<unit>``.
    signal, stat, unit : str
        The three parts of the key (``unit`` as a key token).
    unit_text : str
        The unit for display.
    label : str
        Short, for a table header (``RMS body accel.``).
    description : str
        What exactly it is, for a tooltip or a report.
    applies : {"step", "any", "loop"}
        See the module docstring.
    output : str
        The model output it needs (``""`` for loop metrics).
    """

    key: str
    signal: str
    stat: str
    unit: str
    unit_text: str
    label: str
    description: str
    applies: Applies
    output: str

    def to_json(self) -> dict[str, str]:
        """Plain dict."""
        return {
            "key": self.key,
            "signal": self.signal,
            "stat": self.stat,
            "unit": self.unit_text,
            "unit_token": self.unit,
            "label": self.label,
            "description": self.description,
            "applies": self.applies,
            "output": self.output,
        }


def _signals() -> tuple[Signal, ...]:
    out = [
        Signal("body_position", "body_position", "m", "m", "body position"),
        Signal("body_velocity", "body_velocity", "m_s", "m/s", "body velocity (V_CG)"),
        Signal("body_accel", "body_acceleration", "m_s2", "m/s²", "body acceleration"),
        Signal(
            "front_body_accel",
            "front_body_acceleration",
            "m_s2",
            "m/s²",
            "body acceleration at the front (actuator)",
        ),
        Signal("pitch", "pitch", "deg", "deg", "pitch", 180.0 / math.pi),
        Signal("pitch_rate", "pitch_rate", "deg_s", "deg/s", "pitch rate", 180.0 / math.pi),
        Signal("force", "actuator_force", "n", "N", "actuator force"),
        Signal(
            "power",
            "actuator_force",
            "w",
            "W",
            "actuator power (force x working-space rate, > 0 supplied)",
        ),
    ]
    for axle, sfx in (("front", ""), ("intermediate", "_intermediate"), ("rear", "_rear")):
        where = f" ({axle})"
        out += [
            Signal(f"working_space{sfx}", f"working_space{sfx}", "m", "m", f"working space{where}"),
            Signal(
                f"tyre_deflection{sfx}",
                f"tyre_deflection{sfx}",
                "m",
                "m",
                f"tyre deflection{where}",
            ),
            Signal(
                f"tyre_load{sfx}",
                f"tyre_deflection{sfx}",
                "rel",
                "× static",
                f"dynamic tyre load over the static load{where}",
            ),
        ]
    return tuple(out)


#: Every signal, by name.
SIGNALS: dict[str, Signal] = {s.name: s for s in _signals()}


def _m(
    signal: str,
    stat: str,
    label: str,
    description: str,
    *,
    applies: Applies = "any",
    unit: str | None = None,
    unit_text: str | None = None,
    output: str | None = None,
) -> MetricInfo:
    sig = SIGNALS.get(signal)
    u = unit if unit is not None else (sig.unit if sig else "")
    ut = unit_text if unit_text is not None else (sig.unit_text if sig else "")
    out = output if output is not None else (sig.output if sig else "")
    return MetricInfo(
        key=f"{signal}_{stat}_{u}",
        signal=signal,
        stat=stat,
        unit=u,
        unit_text=ut,
        label=label,
        description=description,
        applies=applies,
        output=out,
    )


def _registry() -> tuple[MetricInfo, ...]:
    step = "on a road step, "
    ref = "relative to the road step height (the reference)"
    fin = "relative to the response's own final value (MATLAB stepinfo): information"
    rows = [
        _m(
            "cost",
            "j",
            "J",
            "J of eq. (11) with the fixed evaluation weights "
            "(CostWeights): on a road step the infinite-horizon cost of the deviations from the "
            "final steady state, in closed form; on other roads the integral over the horizon",
            unit="s",
            unit_text="s",
            output="body_position",
        ),
        _m(
            "cost",
            "j_horizon",
            "J (horizon)",
            "J of eq. (11) integrated over the simulated "
            "horizon, deviations from the final steady state on a road step",
            unit="s",
            unit_text="s",
            output="body_position",
        ),
        _m(
            "body_position",
            "overshoot",
            "Mp",
            f"{step}peak rise of the body position above the step, {ref} [%]",
            applies="step",
            unit="pct",
            unit_text="%",
        ),
        _m(
            "body_position",
            "overshoot_final",
            "Mp (stepinfo)",
            f"{step}overshoot of the body position {fin} [%]",
            applies="step",
            unit="pct",
            unit_text="%",
        ),
        _m(
            "body_position",
            "settling_time",
            "Ts",
            f"{step}last time the body position leaves "
            f"the 2 % band around the step height, interpolated between samples; none if still "
            f"outside at the end [s]",
            applies="step",
            unit="s",
            unit_text="s",
        ),
        _m(
            "body_position",
            "settling_time_final",
            "Ts (stepinfo)",
            f"{step}2 % settling time {fin} [s]",
            applies="step",
            unit="s",
            unit_text="s",
        ),
        _m(
            "body_position",
            "rise_time",
            "Tr",
            f"{step}10 % to 90 % of the final value [s]",
            applies="step",
            unit="s",
            unit_text="s",
        ),
        _m(
            "body_position",
            "peak_time",
            "Tp",
            f"{step}time of the highest body position [s]",
            applies="step",
            unit="s",
            unit_text="s",
        ),
        _m(
            "body_position",
            "final",
            "final Z",
            f"{step}final value of the body position (the exact DC gain) [m]",
            applies="step",
        ),
        _m(
            "body_position",
            "steady_state_error",
            "ess",
            "steady-state error of the body "
            "position to a road step on every axle, |h - y_final| / |h|, exact from the DC gain "
            "(a property of the loop) [%]",
            applies="loop",
            unit="pct",
            unit_text="%",
        ),
        _m(
            "dominant_pole",
            "re",
            "Re(dominant pole)",
            "largest real part of the closed-loop "
            "poles, leaving out modes the actuator cannot move [1/s]",
            applies="loop",
            unit="1_s",
            unit_text="1/s",
            output="",
        ),
    ]
    for s in SIGNALS.values():
        if s.name == "power":
            rows += [
                _m("power", "peak", "peak power", "peak |actuator power| [W]"),
                _m("power", "rms", "RMS power", "RMS actuator power [W]"),
                _m(
                    "power",
                    "mean_positive",
                    "mean supplied power",
                    "mean of max(P, 0): the average power the actuator must supply [W]",
                ),
                _m("power", "mean", "mean net power", "mean of P (> 0: supplied on average) [W]"),
            ]
            continue
        if s.name.startswith("tyre_load"):
            rows += [
                _m(
                    s.name,
                    "rms",
                    f"RMS {s.label}",
                    f"RMS of the {s.label}: the spring part "
                    "k_t x deflection, over the static load [-]",
                ),
                _m(s.name, "peak", f"peak {s.label}", f"peak |{s.label}| [-]"),
                _m(
                    s.name,
                    "max",
                    f"max unloading ({s.label})",
                    f"largest unloading over the "
                    f"static load, {s.label}; above 1 the tyre would lift off [-]",
                ),
                _m(
                    s.name,
                    "liftoff_time",
                    "lift-off time",
                    f"first time the {s.label} "
                    "unloading exceeds the static load: a real tyre leaves the ground, the linear "
                    "model does not show it [s]",
                    unit="s",
                    unit_text="s",
                ),
            ]
            continue
        rows += [
            _m(s.name, "peak", f"peak {s.label}", f"peak |{s.label}| [{s.unit_text}]"),
            _m(
                s.name,
                "rms",
                f"RMS {s.label}",
                f"RMS of the {s.label}, unweighted, trapezoidal "
                f"rule over the horizon [{s.unit_text}]",
            ),
        ]
        if s.name in ("body_accel", "front_body_accel"):
            wk = "ISO 2631-1 Wk-weighted"
            rows += [
                _m(
                    s.name,
                    "wk_rms",
                    "a_w (Wk)",
                    f"{wk} RMS a_w of the {s.label} (vehicle and "
                    f"weighting filter simulated as one system) [{s.unit_text}]",
                ),
                _m(s.name, "wk_peak", "peak a_w", f"peak |a_w|, {wk} {s.label} [{s.unit_text}]"),
                _m(
                    s.name,
                    "wk_vdv",
                    "VDV",
                    f"vibration dose value (int a_w^4 dt)^(1/4), {wk} {s.label} [m/s^1.75]",
                    unit="m_s1_75",
                    unit_text="m/s^1.75",
                ),
                _m(
                    s.name,
                    "wk_mtvv",
                    "MTVV",
                    f"maximum transient vibration value, the largest "
                    f"1 s running RMS of a_w ({wk} {s.label}); none below 1 s [{s.unit_text}]",
                ),
                _m(
                    s.name,
                    "wk_crest",
                    "crest factor",
                    f"max |a_w| / a_w ({wk} {s.label}); "
                    "above 9 the RMS method may underestimate shocks (ISO 2631-1 6.3.3) [-]",
                    unit="ratio",
                    unit_text="-",
                ),
            ]
    rows.append(
        _m(
            "tyre_load_worst",
            "rms",
            "RMS tyre load (worst axle)",
            "largest over the axles of "
            "the RMS dynamic tyre load over the static load: road holding [-]",
            unit="rel",
            unit_text="× static",
            output="tyre_deflection",
        )
    )
    return tuple(rows)


#: Every metric, by key.
METRICS: dict[str, MetricInfo] = {m.key: m for m in _registry()}


def metric(key: str) -> MetricInfo:
    """The registry entry of ``key``.

    Raises
    ------
    KeyError
        An unknown key (the message lists the known ones).

    Examples
    --------
    >>> metric("body_accel_wk_rms_m_s2").signal
    'body_accel'
    """
    try:
        return METRICS[key]
    except KeyError:
        raise KeyError(f"unknown metric {key!r}; known: {sorted(METRICS)}") from None


def metrics_for_outputs(outputs: tuple[str, ...] | list[str], *, step: bool) -> tuple[str, ...]:
    """The metric keys a model with these outputs has, on a step road or another road."""
    return _metrics_for(tuple(outputs), step)


@lru_cache(maxsize=64)
def _metrics_for(outputs: tuple[str, ...], step: bool) -> tuple[str, ...]:
    """:func:`metrics_for_outputs`, once per set of outputs (every evaluation asks)."""
    have = set(outputs)
    keys = []
    for m in METRICS.values():
        if m.applies == "step" and not step:
            continue
        if m.output and m.output not in have:
            continue
        keys.append(m.key)
    return tuple(keys)


@contextmanager
def register_metric(info: MetricInfo) -> Iterator[MetricInfo]:
    """Add ``info`` to :data:`METRICS` while the ``with`` block runs (tests, plug-ins).

    A permanent metric is an entry of ``_registry()`` instead. The metric lists
    kept per set of model outputs are dropped on entry and on exit, so every
    evaluation sees the registry as it is.

    Raises
    ------
    ValueError
        A metric of that key exists already.
    """
    if info.key in METRICS:
        raise ValueError(f"metric {info.key!r} is already registered")
    METRICS[info.key] = info
    _metrics_for.cache_clear()
    try:
        yield info
    finally:
        del METRICS[info.key]
        _metrics_for.cache_clear()


#: The metrics of the plant-uncertainty studies (sensitivity, Monte Carlo), in table order.
STUDY_METRICS = (
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "cost_j_s",
    "body_accel_rms_m_s2",
    "working_space_peak_m",
    "force_peak_n",
    "body_position_steady_state_error_pct",
)
