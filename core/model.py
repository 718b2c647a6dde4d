"""Linear state-space models of the quarter-car and the 7-DOF half-car.

Both are assembled by one lumped-parameter builder: masses on generalised
coordinates ``q``, spring-damper elements whose deflection is a linear
combination of ``q`` and the road displacements ``w``, and one actuator
force. That gives ``M q'' + C q' + K q = F u + K_r w + C_r w'``.

The tyre dampers make the road *velocity* ``w'`` an input (paper-notes 1):
a road step sends an impulse through them. The model keeps that exactly:
it stores the physical form ``x' = A x + B_u u + B_w w + B_wd w'`` and
simulates in the shifted state ``x~ = x - B_wd w``, in which the road enters
only as a displacement (``x~' = A x~ + B_u u + (B_w + A B_wd) w``), so a road
step is an ordinary step and the physical state jumps by ``B_wd dw``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import linalg, signal

from core.errors import ModelError
from core.params import HalfCarParams, QuarterCarParams

__all__ = [
    "Mode",
    "StateSpaceModel",
    "controllability",
    "half_car",
    "modes",
    "observability",
    "quarter_car",
    "transfer_function",
]

Array = npt.NDArray[np.float64]

#: Standard gravity [m/s^2], for static tyre loads only (the linear model is about equilibrium).
GRAVITY = 9.81


@dataclass(frozen=True)
class _Element:
    """A spring-damper whose deflection is ``a . q - b . w``."""

    name: str
    stiffness: float
    damping: float
    a: Array
    b: Array


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """A linear vehicle model in physical form.

    ``x' = A x + B_u u + B_w w + B_wd w'`` and ``y = C x + D_u u + D_w w``,
    with ``u`` the actuator force [N] and ``w`` the road displacement under
    each axle [m]. Outputs never depend on ``w'``.

    Attributes
    ----------
    name : str
        ``"quarter-car"`` or ``"half-car"``.
    A, B_u, B_w, B_wd, C, D_u, D_w : ndarray
        The matrices above; shapes (n, n), (n, 1), (n, m), (n, m), (p, n),
        (p, 1), (p, m).
    state_names, road_names, output_names, output_units : tuple of str
        Names of the ``n`` states, ``m`` road inputs and ``p`` outputs.
    axle_positions_m : tuple of float
        Longitudinal position of each axle relative to the CG (forward
        positive), used to delay the road between axles.
    mass_matrix, stiffness_matrix, damping_matrix : ndarray
        The second-order form over the coordinates ``q``.
    state_map : ndarray
        ``x = state_map @ [q; q']``.
    dof_names : tuple of str
        Names of the coordinates ``q``.
    static_tyre_loads_n : tuple of float
        Static load on each tyre under gravity [N], for lift-off warnings.
    tyre_stiffness : tuple of float
        Stiffness of each tyre [N/m].
    """

    name: str
    A: Array
    B_u: Array
    B_w: Array
    B_wd: Array
    C: Array
    D_u: Array
    D_w: Array
    state_names: tuple[str, ...]
    road_names: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    axle_positions_m: tuple[float, ...]
    mass_matrix: Array
    stiffness_matrix: Array
    damping_matrix: Array
    state_map: Array
    dof_names: tuple[str, ...]
    static_tyre_loads_n: tuple[float, ...]
    tyre_stiffness: tuple[float, ...]
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(self.output_names)})

    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return int(self.A.shape[0])

    @property
    def n_roads(self) -> int:
        """Number of road inputs ``m`` (one per axle)."""
        return int(self.B_w.shape[1])

    @property
    def B_w_shifted(self) -> Array:
        """Road input matrix of the shifted state ``x~ = x - B_wd w``."""
        return self.B_w + self.A @ self.B_wd

    @property
    def D_w_shifted(self) -> Array:
        """Road feedthrough of the outputs in the shifted state."""
        return self.D_w + self.C @ self.B_wd

    def output_index(self, name: str) -> int:
        """Index of output ``name``; raises :class:`ModelError` if unknown."""
        try:
            return self._index[name]
        except KeyError:
            raise ModelError(
                f"unknown output {name!r}; {self.name} has {list(self.output_names)}"
            ) from None


def _first_order(
    masses: Array, elements: Sequence[_Element], actuator: Array, n_roads: int
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """Assemble ``M, K, C`` and the first-order matrices over ``x = [q; q']``."""
    ndof = masses.size
    M = np.diag(masses)
    K = np.zeros((ndof, ndof))
    Cd = np.zeros((ndof, ndof))
    K_r = np.zeros((ndof, n_roads))
    C_r = np.zeros((ndof, n_roads))
    for e in elements:
        K += e.stiffness * np.outer(e.a, e.a)
        Cd += e.damping * np.outer(e.a, e.a)
        K_r += e.stiffness * np.outer(e.a, e.b)
        C_r += e.damping * np.outer(e.a, e.b)
    Minv = np.diag(1.0 / masses)
    Z = np.zeros((ndof, ndof))
    A = np.block([[Z, np.eye(ndof)], [-Minv @ K, -Minv @ Cd]])
    zr = np.zeros((ndof, n_roads))
    B_u = np.concatenate([np.zeros(ndof), Minv @ actuator])[:, None]
    B_w = np.vstack([zr, Minv @ K_r])
    B_wd = np.vstack([zr, Minv @ C_r])
    return M, K, Cd, A, B_u, B_w, B_wd, K_r


class _Outputs:
    """Collects output rows over the physical state ``[q; q']``."""

    def __init__(self, A: Array, B_u: Array, B_w: Array, B_wd: Array) -> None:
        self.n = A.shape[0]
        self.ndof = self.n // 2
        self.A, self.B_u, self.B_w, self.B_wd = A, B_u, B_w, B_wd
        self.names: list[str] = []
        self.units: list[str] = []
        self.C: list[Array] = []
        self.Du: list[float] = []
        self.Dw: list[Array] = []

    def add(
        self,
        name: str,
        unit: str,
        *,
        pos: Array | None = None,
        vel: Array | None = None,
        acc: Array | None = None,
        force: float = 0.0,
        road: Array | None = None,
    ) -> None:
        """Add ``y = pos.q + vel.q' + acc.q'' + force u + road.w``."""
        c = np.zeros(self.n)
        du = force
        dw = np.zeros(self.B_w.shape[1]) if road is None else np.asarray(road, float).copy()
        if pos is not None:
            c[: self.ndof] += pos
        if vel is not None:
            c[self.ndof :] += vel
        if acc is not None:
            rows = slice(self.ndof, self.n)
            if np.any(acc @ self.B_wd[rows] != 0):
                raise ModelError(f"output {name} would depend on the road velocity")
            c += acc @ self.A[rows]
            du += float(acc @ self.B_u[rows, 0])
            dw += acc @ self.B_w[rows]
        self.names.append(name)
        self.units.append(unit)
        self.C.append(c)
        self.Du.append(du)
        self.Dw.append(dw)


def _static_tyre_loads(K: Array, weights: Array, tyres: Sequence[_Element]) -> tuple[float, ...]:
    """Tyre loads under gravity from ``K q = -weights`` (compression positive)."""
    try:
        q = np.linalg.solve(K, -weights)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - K is PD for valid params
        raise ModelError("stiffness matrix is singular: the vehicle is not supported") from exc
    return tuple(float(-t.stiffness * (t.a @ q)) for t in tyres)


def _assemble(
    name: str,
    dof_names: Sequence[str],
    masses: Sequence[float],
    translational: Sequence[bool],
    elements: Sequence[_Element],
    tyres: Sequence[_Element],
    actuator: Array,
    road_names: Sequence[str],
    axle_positions: Sequence[float],
    add_outputs: object,
    state_map: Array | None = None,
    state_names: Sequence[str] | None = None,
) -> StateSpaceModel:
    m = np.asarray(masses, float)
    M, K, Cd, A, B_u, B_w, B_wd, _ = _first_order(m, elements, actuator, len(road_names))
    outs = _Outputs(A, B_u, B_w, B_wd)
    assert callable(add_outputs)
    add_outputs(outs)
    C = np.array(outs.C)
    T = np.eye(A.shape[0]) if state_map is None else state_map
    Tinv = np.linalg.inv(T)
    names = state_names or [f"{d}" for d in dof_names] + [f"d{d}/dt" for d in dof_names]
    return StateSpaceModel(
        name=name,
        A=T @ A @ Tinv,
        B_u=T @ B_u,
        B_w=T @ B_w,
        B_wd=T @ B_wd,
        C=C @ Tinv,
        D_u=np.array(outs.Du)[:, None],
        D_w=np.array(outs.Dw),
        state_names=tuple(names),
        road_names=tuple(road_names),
        output_names=tuple(outs.names),
        output_units=tuple(outs.units),
        axle_positions_m=tuple(float(x) for x in axle_positions),
        mass_matrix=M,
        stiffness_matrix=K,
        damping_matrix=Cd,
        state_map=T,
        dof_names=tuple(dof_names),
        static_tyre_loads_n=_static_tyre_loads(K, m * np.asarray(translational) * GRAVITY, tyres),
        tyre_stiffness=tuple(t.stiffness for t in tyres),
    )


def quarter_car(p: QuarterCarParams) -> StateSpaceModel:
    """Quarter-car of paper eqs. (1)-(3), tyre damper on velocities.

    States (eq. 3): body position ``Z2``, body velocity, working space
    ``Z2 - Z1`` and its rate. Road -> body position equals eq. (20).

    Parameters
    ----------
    p : QuarterCarParams
        Masses, stiffnesses and dampings (Table 2 in :data:`core.presets.PAPER_QUARTER_CAR`).

    Returns
    -------
    StateSpaceModel

    Examples
    --------
    >>> from core.presets import PAPER_QUARTER_CAR
    >>> quarter_car(PAPER_QUARTER_CAR).n_states
    4
    """
    # q = [Z2 (body), Z1 (axle)]
    susp = _Element(
        "suspension",
        p.suspension_stiffness,
        p.suspension_damping,
        np.array([1.0, -1.0]),
        np.zeros(1),
    )
    tyre = _Element("tyre", p.tyre_stiffness, p.tyre_damping, np.array([0.0, 1.0]), np.ones(1))
    actuator = np.array([1.0, -1.0])  # +fa on the body, -fa on the axle (eqs. 1-2)

    def outputs(o: _Outputs) -> None:
        body = np.array([1.0, 0.0])
        ws = np.array([1.0, -1.0])
        o.add("body_position", "m", pos=body)
        o.add("body_velocity", "m/s", vel=body)
        o.add("body_acceleration", "m/s^2", acc=body)
        o.add("working_space", "m", pos=ws)
        o.add("working_space_rate", "m/s", vel=ws)
        o.add("tyre_deflection", "m", pos=np.array([0.0, 1.0]), road=np.array([-1.0]))
        o.add("axle_position", "m", pos=np.array([0.0, 1.0]))
        o.add("actuator_force", "N", force=1.0)

    T = np.array(
        [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]]
    )
    return _assemble(
        "quarter-car",
        ("body", "axle"),
        (p.sprung_mass, p.unsprung_mass),
        (True, True),
        (susp, tyre),
        (tyre,),
        actuator,
        ("road",),
        (0.0,),
        outputs,
        state_map=T,
        state_names=("Z2", "dZ2/dt", "Z2-Z1", "dZ2/dt-dZ1/dt"),
    )


HALF_CAR_DOFS = (
    "chassis bounce",
    "chassis pitch",
    "bogie bounce",
    "bogie pitch",
    "front axle",
    "intermediate axle",
    "rear axle",
)


def half_car(p: HalfCarParams) -> StateSpaceModel:
    """7-DOF half-car with a bogie rear axle (paper Fig. 6, Table 4).

    Coordinates: chassis bounce ``zc`` [m] and pitch ``theta`` [rad, nose
    up positive], bogie bounce ``zb`` and pitch ``phi``, front, intermediate
    and rear axle bounce. The front suspension and the actuator join the
    chassis at ``a1`` ahead of the CG to the front axle; the bogie hangs on
    a vertical pivot spring-damper ``a2`` behind the CG; the intermediate
    axle is ``b1`` ahead of and the rear axle ``b2`` behind the bogie
    centre. Each axle has its own road input.

    Parameters
    ----------
    p : HalfCarParams
        Table 4 with the documented assumptions (:data:`core.presets.PAPER_HALF_CAR`).

    Returns
    -------
    StateSpaceModel
    """
    if p.b1 >= p.a2 + p.a1 or p.b2 <= 0:
        raise ModelError("b1 must be smaller than a1 + a2 (the bogie must sit behind the front)")
    e = np.eye(7)
    zc, th, zb, ph, z1, z2, z3 = (e[i] for i in range(7))
    r1, r2, r3 = np.eye(3)
    front_attach = zc + p.a1 * th
    pivot = zc - p.a2 * th
    inter_attach = zb + p.b1 * ph
    rear_attach = zb - p.b2 * ph
    zero3 = np.zeros(3)
    tyres = (
        _Element("front tyre", p.front_tyre_stiffness, p.front_tyre_damping, z1, r1),
        _Element(
            "intermediate tyre", p.intermediate_tyre_stiffness, p.intermediate_tyre_damping, z2, r2
        ),
        _Element("rear tyre", p.rear_tyre_stiffness, p.rear_tyre_damping, z3, r3),
    )
    elements = (
        _Element(
            "front suspension",
            p.front_suspension_stiffness,
            p.front_suspension_damping,
            front_attach - z1,
            zero3,
        ),
        _Element("pivot", p.pivot_stiffness, p.pivot_damping, pivot - zb, zero3),
        _Element(
            "intermediate suspension",
            p.intermediate_suspension_stiffness,
            p.intermediate_suspension_damping,
            inter_attach - z2,
            zero3,
        ),
        _Element(
            "rear suspension",
            p.rear_suspension_stiffness,
            p.rear_suspension_damping,
            rear_attach - z3,
            zero3,
        ),
        *tyres,
    )
    actuator = front_attach - z1  # +fa on the chassis at a1 (with moment a1 fa), -fa on the axle

    def outputs(o: _Outputs) -> None:
        o.add("body_position", "m", pos=zc)
        o.add("body_velocity", "m/s", vel=zc)  # V_CG
        o.add("body_acceleration", "m/s^2", acc=zc)
        o.add("pitch", "rad", pos=th)
        o.add("pitch_rate", "rad/s", vel=th)
        o.add("pitch_acceleration", "rad/s^2", acc=th)
        o.add("front_body_position", "m", pos=front_attach)
        o.add("front_body_velocity", "m/s", vel=front_attach)
        o.add("front_body_acceleration", "m/s^2", acc=front_attach)
        o.add("working_space", "m", pos=front_attach - z1)
        o.add("working_space_rate", "m/s", vel=front_attach - z1)
        o.add("working_space_intermediate", "m", pos=inter_attach - z2)
        o.add("working_space_rear", "m", pos=rear_attach - z3)
        o.add("tyre_deflection", "m", pos=z1, road=-r1)
        o.add("tyre_deflection_intermediate", "m", pos=z2, road=-r2)
        o.add("tyre_deflection_rear", "m", pos=z3, road=-r3)
        o.add("bogie_position", "m", pos=zb)
        o.add("bogie_pitch", "rad", pos=ph)
        o.add("actuator_force", "N", force=1.0)

    masses = (
        p.chassis_mass,
        p.chassis_pitch_inertia,
        p.bogie_mass,
        p.bogie_pitch_inertia,
        p.front_axle_mass,
        p.intermediate_axle_mass,
        p.rear_axle_mass,
    )
    return _assemble(
        "half-car",
        HALF_CAR_DOFS,
        masses,
        (True, False, True, False, True, True, True),
        elements,
        tyres,
        actuator,
        ("road_front", "road_intermediate", "road_rear"),
        (p.a1, -(p.a2 - p.b1), -(p.a2 + p.b2)),
        outputs,
        state_names=(
            "zc",
            "theta",
            "zb",
            "phi",
            "z1",
            "z2",
            "z3",
            "dzc/dt",
            "dtheta/dt",
            "dzb/dt",
            "dphi/dt",
            "dz1/dt",
            "dz2/dt",
            "dz3/dt",
        ),
    )


@dataclass(frozen=True)
class Mode:
    """One oscillatory or real mode of a linear system.

    Attributes
    ----------
    pole : complex
        The eigenvalue (the upper one of a conjugate pair).
    frequency_hz : float
        Undamped natural frequency ``|pole| / 2 pi`` [Hz].
    damping_ratio : float
        ``-Re(pole) / |pole|``.
    label : str
        The coordinate with the largest kinetic-energy share in the mode.
    energy_share : float
        That coordinate's share of the mode's kinetic energy (0..1).
    """

    pole: complex
    frequency_hz: float
    damping_ratio: float
    label: str
    energy_share: float


def modes(model: StateSpaceModel, A: Array | None = None) -> list[Mode]:
    """Modes of ``A`` (default: the passive model), sorted by frequency.

    Each conjugate pair is reported once. The label names the coordinate
    that carries most of the mode's kinetic energy ``m_i |q'_i|^2``.
    """
    A = model.A if A is None else A
    lam, V = np.linalg.eig(A)
    ndof = model.mass_matrix.shape[0]
    Tinv = np.linalg.inv(model.state_map)
    masses = np.diag(model.mass_matrix)
    out: list[Mode] = []
    for i, s in enumerate(lam):
        if s.imag < 0:
            continue
        v = Tinv @ V[:, i]
        qdot = v[ndof:]
        ke = masses * np.abs(qdot) ** 2
        share = ke / ke.sum() if ke.sum() > 0 else np.full(ndof, 1.0 / ndof)
        j = int(np.argmax(share))
        mag = abs(s)
        out.append(
            Mode(
                pole=complex(s),
                frequency_hz=float(mag / (2 * np.pi)),
                damping_ratio=float(-s.real / mag) if mag > 0 else 1.0,
                label=model.dof_names[j],
                energy_share=float(share[j]),
            )
        )
    out.sort(key=lambda m: m.frequency_hz)
    return out


def _pbh(A: Array, B: Array, tol: float) -> tuple[list[complex], float]:
    """Eigenvalues failing the PBH test ``rank[A - sI, B] = n``, and the margin.

    ``A`` and the columns of ``B`` are normalised; a mode fails when the
    smallest singular value of ``[A - sI, B]`` is below ``tol``. The margin
    is the smallest of those singular values over all modes.
    """
    n = A.shape[0]
    Bn = B / np.linalg.norm(B, axis=0, keepdims=True)
    scale = max(float(np.linalg.norm(A, 2)), 1.0)
    bad: list[complex] = []
    margin = np.inf
    for s in np.linalg.eigvals(A):
        M = np.hstack([(A - s * np.eye(n)) / scale, Bn])
        sv = float(np.linalg.svd(M, compute_uv=False)[n - 1])
        margin = min(margin, sv)
        if sv < tol:
            bad.append(complex(s))
    return bad, float(margin)


@dataclass(frozen=True)
class RankReport:
    """Controllability or observability by the PBH test.

    Attributes
    ----------
    full_rank : bool
        Every mode is controllable (observable) at the tolerance.
    rank : int
        ``n`` minus the number of failing modes.
    defective_modes : list of complex
        Eigenvalues that fail the test.
    stable_defects : bool
        All failing modes are stable (stabilisable / detectable).
    margin : float
        Smallest normalised PBH singular value: how close the weakest mode
        is to losing rank (0 = exactly uncontrollable).
    tolerance : float
        The threshold below which a mode counts as failing.
    """

    full_rank: bool
    rank: int
    defective_modes: list[complex]
    stable_defects: bool
    margin: float
    tolerance: float


def _energy_scaling(model: StateSpaceModel) -> Array:
    """Similarity ``S`` to coordinates where ``|x|^2`` is twice the energy.

    PBH and ranks are then independent of the units of the states.
    """
    Kh = np.real(linalg.sqrtm(model.stiffness_matrix))
    Mh = np.sqrt(model.mass_matrix)
    return np.asarray(linalg.block_diag(Kh, Mh) @ np.linalg.inv(model.state_map))


def _report(A: Array, B: Array, tol: float) -> RankReport:
    bad, margin = _pbh(A, B, tol)
    return RankReport(
        full_rank=not bad,
        rank=A.shape[0] - len(bad),
        defective_modes=bad,
        stable_defects=all(s.real < 0 for s in bad),
        margin=margin,
        tolerance=tol,
    )


def controllability(model: StateSpaceModel, *, tol: float = 1e-9) -> RankReport:
    """PBH controllability of ``(A, B_u)`` from the actuator.

    The test runs in energy-scaled coordinates: the rank of MATLAB's
    ``ctrb`` is meaningless for stiff vehicle models, whose Krylov columns
    span many orders of magnitude.

    Examples
    --------
    >>> from core.presets import PAPER_QUARTER_CAR
    >>> controllability(quarter_car(PAPER_QUARTER_CAR)).rank
    4
    """
    S = _energy_scaling(model)
    return _report(S @ model.A @ np.linalg.inv(S), S @ model.B_u, tol)


def observability(
    model: StateSpaceModel, output: str = "body_position", *, tol: float = 1e-9
) -> RankReport:
    """PBH observability of the states from one output (dual of controllability)."""
    S = _energy_scaling(model)
    Si = np.linalg.inv(S)
    C = model.C[[model.output_index(output)]] @ Si
    return _report((S @ model.A @ Si).T, C.T, tol)


def transfer_function(
    model: StateSpaceModel, output: str = "body_position", road: int = 0
) -> tuple[Array, Array]:
    """Passive transfer function road ``road`` -> ``output``.

    Returns ``(num, den)`` in descending powers of s with ``den[0] == 1``.
    """
    i = model.output_index(output)
    num, den = signal.ss2tf(
        model.A,
        model.B_w_shifted[:, [road]],
        model.C[[i]],
        model.D_w_shifted[[i]][:, [road]],
    )
    num = np.atleast_1d(np.squeeze(num)) / den[0]
    den = den / den[0]
    # trim leading numerator zeros (ss2tf pads to the denominator degree)
    nz = np.flatnonzero(np.abs(num) > 1e-12 * np.max(np.abs(num)))
    return num[nz[0] :] if nz.size else num, den
