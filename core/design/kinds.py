"""The controller kinds: their keys, labels and colours, in one place.

Every list of controller kinds (the API's discriminated specs, the
dashboard's choices, labels and line colours) is read from
:data:`CONTROLLER_KINDS`; the dashboard gets it from
``GET /api/controller-kinds``. Adding a kind is one entry here, its spec in
:mod:`core.design.controllers` and its design function (see
docs/contributing.md).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any, Literal

__all__ = [
    "CONTROLLER_KINDS",
    "ControllerKindInfo",
    "controller_kind",
    "controller_kinds_json",
    "register_controller_kind",
]

Family = Literal["state_feedback", "output_feedback"]


@dataclass(frozen=True)
class ControllerKindInfo:
    """One controller kind as users see it.

    Attributes
    ----------
    key : str
        The ``kind`` of its spec in the API (``"lqr"``).
    label : str
        Its name on the page and in exports (``"LQR"``).
    colour : str
        Its line colour in the plots (CSS hex).
    family : {"state_feedback", "output_feedback"}
        Whether it reads the whole state or only sensors.
    description : str
        One line for a tooltip.
    """

    key: str
    label: str
    colour: str
    family: Family
    description: str


#: Every controller kind, in the order the page lists them.
CONTROLLER_KINDS: list[ControllerKindInfo] = [
    ControllerKindInfo("passive", "Passive", "#8b949e", "state_feedback", "no actuator force"),
    ControllerKindInfo(
        "fsfb", "FSFB", "#d29922", "state_feedback", "pole placement from the specs"
    ),
    ControllerKindInfo("lqr", "LQR", "#8250df", "state_feedback", "LQR on the typed weights"),
    ControllerKindInfo(
        "ga_lqr", "GA-LQR", "#1f6feb", "state_feedback", "LQR whose weights a GA tuned"
    ),
    ControllerKindInfo(
        "lqg", "LQG", "#0a7ea4", "output_feedback", "Kalman filter on the sensors + LQR"
    ),
    ControllerKindInfo(
        "static_output",
        "static output feedback",
        "#bf8700",
        "output_feedback",
        "a constant gain on the sensors",
    ),
    ControllerKindInfo(
        "discrete", "discrete LQG", "#1a7f37", "output_feedback", "LQG at the ECU's rate"
    ),
]


def controller_kind(key: str) -> ControllerKindInfo:
    """The kind named ``key``.

    Raises
    ------
    KeyError
        No such kind; the message lists the known ones.

    Examples
    --------
    >>> controller_kind("ga_lqr").label
    'GA-LQR'
    """
    for k in CONTROLLER_KINDS:
        if k.key == key:
            return k
    known = ", ".join(k.key for k in CONTROLLER_KINDS)
    raise KeyError(f"controller kind must be one of {known}; got {key!r}")


def controller_kinds_json() -> list[dict[str, Any]]:
    """Every kind as plain JSON (the answer of ``GET /api/controller-kinds``)."""
    return [asdict(k) for k in CONTROLLER_KINDS]


@contextmanager
def register_controller_kind(info: ControllerKindInfo) -> Iterator[ControllerKindInfo]:
    """List ``info`` among the kinds while the ``with`` block runs (tests, plug-ins).

    A permanent kind is an entry of :data:`CONTROLLER_KINDS` instead.

    Raises
    ------
    ValueError
        A kind of that key is already listed.
    """
    if any(k.key == info.key for k in CONTROLLER_KINDS):
        raise ValueError(f"controller kind {info.key!r} is already registered")
    CONTROLLER_KINDS.append(info)
    try:
        yield info
    finally:
        CONTROLLER_KINDS.remove(info)
