"""Modal placement and the FSFB meet-specs search (issue 10)."""

from __future__ import annotations

import numpy as np
import pytest

from core.base.errors import PolePlacementError, UncontrollableError
from core.design.fsfb_search import place_for_specs
from core.design.modal import ModalPlacer, default_modes, modal_place
from core.design.spec_check import check_design
from core.models.model import StateSpaceModel, modes
from core.models.presets import PAPER_SPECS


def _left_alone(model: StateSpaceModel, moved: list[complex], K: np.ndarray) -> float:
    """Largest relative move of the open-loop poles that were not asked to move."""
    ol = np.linalg.eigvals(model.A)
    cl = np.linalg.eigvals(model.A - model.B_u @ K)
    keep = [z for z in ol if min(abs(z - m) for m in moved) > 1e-9 * abs(z)]
    return max(float(np.min(np.abs(cl - z))) / abs(z) for z in keep)


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_modal_placement_leaves_the_other_poles_in_place(
    vehicle: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # reference: the eigenvalues of A - B K by numpy; issue 10 asks 1e-8 relative
    m = qcar if vehicle == "quarter-car" else hcar
    move = default_modes(m)
    to = [-3.0 + 3.5j, -3.0 - 3.5j]
    K = modal_place(m, move, to)
    cl = np.linalg.eigvals(m.A - m.B_u @ K)
    for z in to:
        assert float(np.min(np.abs(cl - z))) <= 1e-8 * abs(z)
    assert _left_alone(m, move, K) <= 1e-8


def test_default_mode_is_the_reachable_body_mode(
    qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # quarter-car: the 0.589 Hz body mode (README "What is reproduced"); half-car: the 0.46 Hz
    # chassis mode, not the 2.03 Hz one the actuator barely reaches (issue 10)
    (q, _) = default_modes(qcar)
    assert abs(q) / (2 * np.pi) == pytest.approx(0.589, abs=1e-3)
    (h, _) = default_modes(hcar)
    assert abs(h) / (2 * np.pi) == pytest.approx(0.459, abs=1e-3)
    by_f = {round(md.frequency_hz, 2): md for md in modes(hcar)}
    assert by_f[2.03].controllability < 0.02 * by_f[0.46].controllability


def test_unreachable_and_bad_requests_are_refused(hcar: StateSpaceModel) -> None:
    dead = min(modes(hcar), key=lambda md: md.controllability)
    with pytest.raises(UncontrollableError, match="reach"):
        modal_place(hcar, [dead.pole, dead.pole.conjugate()], [-5 + 1j, -5 - 1j])
    live = default_modes(hcar)
    with pytest.raises(PolePlacementError, match="conjugate"):
        modal_place(hcar, live, [-5 + 1j, -6 - 1j])
    with pytest.raises(PolePlacementError, match="not an open-loop pole"):
        modal_place(hcar, [-1.0 + 1j, -1.0 - 1j], [-5 + 1j, -5 - 1j])
    with pytest.raises(PolePlacementError, match="repeated"):
        ModalPlacer(hcar).gains(live, [[-5.0 + 0j, -5.0 + 0j]])


def test_meet_specs_quarter_car_meets_the_paper_specs(qcar: StateSpaceModel) -> None:
    r = place_for_specs(qcar, "quarter-car", PAPER_SPECS)
    assert r.check.meets_specs and r.check.feasibility.ok
    # recheck independently of the search: the kernel on the spec scenarios
    again = check_design(qcar, "quarter-car", r.feedback.K, PAPER_SPECS)
    assert again.achieved == r.check.achieved
    assert again.achieved["overshoot_pct"] is not None
    assert again.achieved["overshoot_pct"] <= PAPER_SPECS.overshoot_pct
    assert _left_alone(qcar, r.moved, r.feedback.K) <= 1e-8


def test_formula_misses_the_specs_it_was_made_from(qcar: StateSpaceModel) -> None:
    # the paper's method as printed: the prediction ignores the road-path zeros and the
    # steady-state error of absolute-position feedback (paper-notes 4)
    r = place_for_specs(qcar, "quarter-car", PAPER_SPECS, method="formula")
    assert not r.check.meets_specs
    assert {v.spec for v in r.check.violations} >= {"steady_state_error_pct"}
