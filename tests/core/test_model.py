"""Models: eq. (20), modes, controllability, half-car physics."""

from __future__ import annotations

import numpy as np
import pytest

from core.design.methods import passive
from core.models.loop import closed_loop
from core.models.model import (
    StateSpaceModel,
    controllability,
    modes,
    observability,
    transfer_function,
)
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.vehicles import half_car, quarter_car
from core.numerics.foh import foh_trajectories


def _sig(x: float, digits: int = 4) -> float:
    return float(f"{x:.{digits - 1}e}")


def test_eq20_coefficients_to_four_significant_digits(qcar: StateSpaceModel) -> None:
    # reference: paper eq. (20), printed to 4 significant digits
    num, den = transfer_function(qcar, "body_position")
    assert [_sig(c) for c in num] == [24.13, 7062.0, 20830.0]
    assert [_sig(c) for c in den] == [1.0, 50.69, 1732.0, 7062.0, 20830.0]


def test_eq20_numerator_is_analytic(qcar: StateSpaceModel) -> None:
    # reference: eqs. (1)-(2) by hand, road -> Z2 numerator
    # (C1 C2 s^2 + (C1 K2 + C2 K1) s + K1 K2) / (M1 M2)
    p = PAPER_QUARTER_CAR
    m = p.sprung_mass * p.unsprung_mass
    want = [
        p.tyre_damping * p.suspension_damping / m,
        (p.tyre_damping * p.suspension_stiffness + p.suspension_damping * p.tyre_stiffness) / m,
        p.tyre_stiffness * p.suspension_stiffness / m,
    ]
    num, den = transfer_function(qcar)
    np.testing.assert_allclose(num, want, rtol=1e-10)
    assert den[0] == 1.0


def test_quarter_car_modes_match_paper_notes(qcar: StateSpaceModel) -> None:
    # reference: paper-notes "What reproduces exactly": 0.59 Hz (zeta 0.57), 6.2 Hz (zeta 0.60)
    body, hop = modes(qcar)
    assert body.label == "body" and hop.label == "axle"
    assert body.frequency_hz == pytest.approx(0.589, abs=1e-3)
    assert body.damping_ratio == pytest.approx(0.571, abs=1e-3)
    assert hop.frequency_hz == pytest.approx(6.209, abs=1e-3)
    assert hop.damping_ratio == pytest.approx(0.596, abs=1e-3)
    # the poles themselves: -2.111 +/- 3.038j and -23.233 +/- 31.340j
    assert body.pole == pytest.approx(complex(-2.1112, 3.0381), abs=1e-4)
    assert hop.pole == pytest.approx(complex(-23.2335, 31.3397), abs=1e-4)


def test_quarter_car_controllable_and_observable(qcar: StateSpaceModel) -> None:
    # reference: paper, "ctrb and obsv" assure controllable and observable; paper-notes rank 4
    assert controllability(qcar).rank == 4
    assert observability(qcar, "body_position").rank == 4


def test_uncontrollable_plant_is_detected() -> None:
    # reference: analytic; a mode the actuator does not touch (a decoupled
    # oscillator s^2 + 0.4 s + 4, poles -0.2 +/- sqrt(3.96) j) fails the PBH test
    q = quarter_car(PAPER_QUARTER_CAR)
    A = np.zeros((6, 6))
    A[:4, :4] = q.A
    A[4:, 4:] = [[0.0, 1.0], [-4.0, -0.4]]
    B = np.vstack([q.B_u, np.zeros((2, 1))])
    from core.models.model import _report

    rep = _report(A, B, 1e-9)
    assert rep.rank == 4
    assert rep.stable_defects
    np.testing.assert_allclose(
        sorted(z.imag for z in rep.defective_modes), [-np.sqrt(3.96), np.sqrt(3.96)], rtol=1e-9
    )


def test_half_car_at_rest_stays_at_rest(hcar: StateSpaceModel) -> None:
    # reference: analytic (zero input, zero state)
    cl = closed_loop(hcar, passive(hcar).K)
    w = np.zeros((2001, 3))
    Y = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, 1e-3)
    assert np.all(Y == 0.0)


def test_half_car_undamped_energy_is_conserved() -> None:
    # reference: analytic; with every damper at zero, 1/2 q'Mq + 1/2 q'Kq is constant
    undamped = PAPER_HALF_CAR.model_copy(
        update={k: 0.0 for k in type(PAPER_HALF_CAR).model_fields if k.endswith("_damping")}
    )
    m = half_car(undamped)
    assert np.all(np.real(np.linalg.eigvals(m.A)) == pytest.approx(0.0, abs=1e-6))
    n = m.n_states
    x0 = np.zeros(n)
    x0[:7] = [0.05, 0.01, 0.02, -0.01, 0.03, 0.0, -0.02]  # displacements [m, rad]
    x0[7:] = [0.1, 0.0, 0.0, 0.2, -0.3, 0.1, 0.0]  # velocities
    X = foh_trajectories(
        m.A[None],
        np.zeros((1, n, 1)),
        np.eye(n)[None],
        np.zeros((1, n, 1)),
        np.zeros((10_001, 1)),
        1e-3,
        x0=x0[None],
    )[0]
    q, qd = X[:7], X[7:]
    E = 0.5 * np.einsum("ik,ij,jk->k", qd, m.mass_matrix, qd) + 0.5 * np.einsum(
        "ik,ij,jk->k", q, m.stiffness_matrix, q
    )
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-6


def test_half_car_modes_are_plausible(hcar: StateSpaceModel) -> None:
    # reference: issue 2 (body bounce and pitch about 0.5-3 Hz, wheel hop about
    # 5-15 Hz) and paper-notes' scratch model (about 0.46, 2.0, 4.7, 6.4, 8.8 Hz)
    ms = modes(hcar)
    by_label = {md.label: md for md in ms}
    assert 0.4 <= by_label["chassis pitch"].frequency_hz <= 3.0
    assert 0.4 <= by_label["chassis bounce"].frequency_hz <= 3.0
    for axle in ("front axle", "intermediate axle", "rear axle"):
        assert 4.5 <= by_label[axle].frequency_hz <= 15.0, axle
    freqs = [md.frequency_hz for md in ms[:5]]
    np.testing.assert_allclose(freqs, [0.46, 2.03, 4.69, 6.35, 8.84], atol=0.02)
    assert all(md.damping_ratio > 0 for md in ms)


def test_half_car_static_loads_carry_the_weight(hcar: StateSpaceModel) -> None:
    # reference: statics; tyre loads add up to m_v g with m_v = 22 225 kg (Table 4)
    assert sum(hcar.static_tyre_loads_n) == pytest.approx(22_225 * 9.81, rel=1e-9)
    assert all(load > 0 for load in hcar.static_tyre_loads_n)


def test_half_car_front_is_weakly_controllable_not_uncontrollable(hcar: StateSpaceModel) -> None:
    # reference: PBH in energy coordinates; only the antisymmetric bogie axle hop
    # (4.69 Hz) is (numerically) out of reach of the front actuator
    rep = controllability(hcar)
    assert rep.rank == 12
    assert rep.stable_defects
    assert all(abs(abs(z.imag) / (2 * np.pi) - 4.69) < 0.01 for z in rep.defective_modes)


def test_unknown_output_names_the_choices(qcar: StateSpaceModel) -> None:
    with pytest.raises(ValueError, match="unknown output 'pitch'.*body_position"):
        qcar.output_index("pitch")
