"""Linear lumped-parameter vehicle models in state-space form.

A vehicle is masses on generalised coordinates ``q``, spring-damper
elements whose deflection is a linear combination of ``q`` and the road
displacements ``w``, and one actuator force. That gives
``M q'' + C q' + K q = F u + K_r w + C_r w'``. :class:`LumpedStructure`
holds those parts with the name of the parameter each value comes from, and
assembles the state space of one model or of a whole batch of rescaled
models (sensitivity and Monte Carlo studies) in one vectorised pass. The two
vehicles themselves are defined in :mod:`core.models.vehicles`.

The tyre dampers make the road *velocity* ``w'`` an input (paper-notes 1):
a road step sends an impulse through them. The model keeps that exactly:
it stores the physical form ``x' = A x + B_u u + B_w w + B_wd w'`` and
simulates in the shifted state ``x~ = x - B_wd w``, in which the road enters
only as a displacement (``x~' = A x~ + B_u u + (B_w + A B_wd) w``), so a road
step is an ordinary step and the physical state jumps by ``B_wd dw``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import linalg, signal

from core.base.errors import ModelError, ScenarioError
from core.base.memo import LRU, digest
from core.numerics.stability import is_stable

__all__ = [
    "Element",
    "LumpedStructure",
    "Mode",
    "OutputDef",
    "PlantBatch",
    "RankReport",
    "StateSpaceModel",
    "assemble",
    "controllability",
    "energy_scaling",
    "modes",
    "observability",
    "output",
    "transfer_function",
]

Array = npt.NDArray[np.float64]

#: Standard gravity [m/s^2], for static tyre loads only (the linear model is about equilibrium).
GRAVITY = 9.81


@dataclass(frozen=True, eq=False)
class Element:
    """A spring-damper whose deflection is ``a . q - b . w``.

    Attributes
    ----------
    name : str
    stiffness, damping : float
        [N/m], [N s/m].
    a : ndarray, shape (ndof,)
        Deflection per generalised coordinate.
    b : ndarray, shape (m,)
        Deflection per road input (subtracted).
    stiffness_param, damping_param : str or None
        The parameter field each value comes from (for rescaled families).
    """

    name: str
    stiffness: float
    damping: float
    a: Array
    b: Array
    stiffness_param: str | None = None
    damping_param: str | None = None


@dataclass(frozen=True, eq=False)
class OutputDef:
    """An output ``y = pos.q + vel.q' + acc.q'' + force u + road.w`` with its unit."""

    name: str
    unit: str
    pos: Array
    vel: Array
    acc: Array
    force: float
    road: Array


@dataclass(frozen=True, eq=False)
class PlantBatch:
    """Physical-form matrices of ``N`` models (leading axis), as :class:`StateSpaceModel`."""

    A: Array
    B_u: Array
    B_w: Array
    B_wd: Array
    C: Array
    D_u: Array
    D_w: Array

    @property
    def size(self) -> int:
        """Number of models ``N``."""
        return int(self.A.shape[0])


@dataclass(frozen=True, eq=False)
class LumpedStructure:
    """The lumped parts of a vehicle and the parameter behind each value.

    Attributes
    ----------
    dof_names : tuple of str
        The generalised coordinates ``q``.
    masses : ndarray, shape (ndof,)
        Mass or inertia on each coordinate [kg or kg m^2].
    mass_params : tuple of str or None
        The parameter field behind each mass.
    translational : tuple of bool
        Coordinates that gravity loads (for the static tyre loads).
    elements : tuple of Element
        Every spring-damper, tyres included.
    tyres : tuple of int
        Indices into ``elements`` of the tyres, in axle order.
    actuator : ndarray, shape (ndof,)
        Generalised force of a unit actuator force.
    n_roads : int
    outputs : tuple of OutputDef
    state_map : ndarray, shape (2 ndof, 2 ndof)
        ``x = state_map @ [q; q']``.
    """

    dof_names: tuple[str, ...]
    masses: Array
    mass_params: tuple[str | None, ...]
    translational: tuple[bool, ...]
    elements: tuple[Element, ...]
    tyres: tuple[int, ...]
    actuator: Array
    n_roads: int
    outputs: tuple[OutputDef, ...]
    state_map: Array

    @property
    def ndof(self) -> int:
        """Number of generalised coordinates."""
        return int(self.masses.size)

    @property
    def parameters(self) -> tuple[str, ...]:
        """Every parameter field a mass, stiffness or damping comes from, in order."""
        names: list[str] = [p for p in self.mass_params if p is not None]
        for e in self.elements:
            names += [p for p in (e.stiffness_param, e.damping_param) if p is not None]
        return tuple(dict.fromkeys(names))

    @property
    def mass_parameters(self) -> tuple[str, ...]:
        """The parameters behind masses and inertias."""
        return tuple(dict.fromkeys(p for p in self.mass_params if p is not None))

    @property
    def stiffness_parameters(self) -> tuple[str, ...]:
        """The parameters behind stiffnesses."""
        return tuple(dict.fromkeys(e.stiffness_param for e in self.elements if e.stiffness_param))

    @property
    def damping_parameters(self) -> tuple[str, ...]:
        """The parameters behind dampings."""
        return tuple(dict.fromkeys(e.damping_param for e in self.elements if e.damping_param))

    def nominal_values(self) -> tuple[Array, Array, Array]:
        """Masses (ndof,), stiffnesses (E,) and dampings (E,) as built."""
        k = np.array([e.stiffness for e in self.elements])
        c = np.array([e.damping for e in self.elements])
        return self.masses.copy(), k, c

    def scaled_values(
        self, factors: Mapping[str, npt.ArrayLike], n: int
    ) -> tuple[Array, Array, Array]:
        """Masses (N, ndof), stiffnesses (N, E), dampings (N, E) with parameters scaled.

        Parameters
        ----------
        factors : mapping of parameter name to array (N,)
            Factor on the nominal value of each named parameter; the others
            stay nominal.
        n : int
            Batch size ``N``.

        Raises
        ------
        ScenarioError
            An unknown parameter, or a factor that is not finite and > 0.
        """
        known = set(self.parameters)
        unknown = [p for p in factors if p not in known]
        if unknown:
            raise ScenarioError(
                f"parameters: {unknown} are not masses, stiffnesses or dampings of this "
                f"vehicle; choose from {list(self.parameters)}"
            )
        f = {p: np.broadcast_to(np.asarray(v, dtype=float), (n,)) for p, v in factors.items()}
        for p, v in f.items():
            if not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ScenarioError(f"{p}: factors must be finite and > 0")
        m0, k0, c0 = self.nominal_values()
        ones = np.ones(n)

        def col(value: float, param: str | None) -> Array:
            out: Array = value * f[param] if param in f else value * ones
            return out

        m = np.stack([col(v, p) for v, p in zip(m0, self.mass_params, strict=True)], axis=1)
        k = np.stack(
            [col(v, e.stiffness_param) for v, e in zip(k0, self.elements, strict=True)], axis=1
        )
        c = np.stack(
            [col(v, e.damping_param) for v, e in zip(c0, self.elements, strict=True)], axis=1
        )
        return m, k, c

    def second_order(self, m: Array, k: Array, c: Array) -> tuple[Array, Array, Array, Array]:
        """``M``, ``K``, ``C`` (N, ndof, ndof) and ``C_r`` over a batch of values."""
        a = np.stack([e.a for e in self.elements])  # (E, ndof)
        b = np.stack([e.b for e in self.elements])  # (E, m)
        M = np.einsum("ni,ij->nij", m, np.eye(self.ndof))
        K = np.einsum("ne,ei,ej->nij", k, a, a)
        Cd = np.einsum("ne,ei,ej->nij", c, a, a)
        Cr = np.einsum("ne,ei,ej->nij", c, a, b)
        return M, K, Cd, Cr

    def batch(self, m: Array, k: Array, c: Array) -> PlantBatch:
        """The physical-form matrices of ``N`` models with these masses and elements.

        Parameters
        ----------
        m : ndarray, shape (N, ndof)
        k, c : ndarray, shape (N, E)
            Stiffness and damping of every element.

        Returns
        -------
        PlantBatch
            In the state coordinates of :attr:`state_map`.
        """
        N, ndof = m.shape
        a = np.stack([e.a for e in self.elements])
        b = np.stack([e.b for e in self.elements])
        _, K, Cd, Cr = self.second_order(m, k, c)
        Kr = np.einsum("ne,ei,ej->nij", k, a, b)
        minv = 1.0 / m
        n = 2 * ndof
        A = np.zeros((N, n, n))
        A[:, :ndof, ndof:] = np.eye(ndof)
        A[:, ndof:, :ndof] = -minv[:, :, None] * K
        A[:, ndof:, ndof:] = -minv[:, :, None] * Cd
        B_u = np.zeros((N, n, 1))
        B_u[:, ndof:, 0] = minv * self.actuator[None]
        B_w = np.zeros((N, n, self.n_roads))
        B_w[:, ndof:] = minv[:, :, None] * Kr
        B_wd = np.zeros((N, n, self.n_roads))
        B_wd[:, ndof:] = minv[:, :, None] * Cr
        acc = np.stack([o.acc for o in self.outputs])  # (p, ndof)
        low = slice(ndof, n)
        C = (
            np.concatenate(
                [np.stack([o.pos for o in self.outputs]), np.stack([o.vel for o in self.outputs])],
                axis=1,
            )[None]
            + acc[None] @ A[:, low]
        )
        D_u = np.array([o.force for o in self.outputs])[None, :, None] + acc[None] @ B_u[:, low]
        D_w = np.stack([o.road for o in self.outputs])[None] + acc[None] @ B_w[:, low]
        T = self.state_map
        Ti = np.linalg.inv(T)
        return PlantBatch(
            A=T @ A @ Ti,
            B_u=T @ B_u,
            B_w=T @ B_w,
            B_wd=T @ B_wd,
            C=C @ Ti,
            D_u=D_u,
            D_w=D_w,
        )

    def scaled(self, factors: Mapping[str, npt.ArrayLike], n: int) -> PlantBatch:
        """:meth:`batch` of ``n`` models with the named parameters scaled by ``factors``."""
        return self.batch(*self.scaled_values(factors, n))


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """A linear vehicle model in physical form.

    ``x' = A x + B_u u + B_w w + B_wd w'`` and ``y = C x + D_u u + D_w w``,
    with ``u`` the actuator force [N] and ``w`` the road displacement under
    each axle [m]. Outputs never depend on ``w'``.

    Attributes
    ----------
    name : str
        The vehicle's name in :data:`core.models.vehicles.VEHICLES`.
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
    structure : LumpedStructure
        The lumped parts the matrices were assembled from.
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
    structure: LumpedStructure
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(self.output_names)})

    @cached_property
    def fingerprint(self) -> bytes:
        """A 16-byte digest of every matrix, name and constant of the model.

        Two models with equal fingerprints give equal answers: a key for results
        computed from the model alone (:mod:`core.design.spec_check`'s rows, its modes).
        """
        skip = {"_index", "structure", "fingerprint"}  # structure: what the matrices came from
        return digest(getattr(self, f.name) for f in fields(self) if f.name not in skip)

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

    def scaled(self, factors: Mapping[str, npt.ArrayLike], n: int) -> PlantBatch:
        """A batch of ``n`` models with the named parameters scaled (no model rebuilt).

        Parameters
        ----------
        factors : mapping of parameter name to array (n,)
            Factor on the nominal value; unnamed parameters stay nominal.
        n : int
            Batch size.

        Returns
        -------
        PlantBatch
            Factors of one give this model's matrices.

        Raises
        ------
        ScenarioError
            An unknown parameter or a factor that is not finite and > 0.
        """
        return self.structure.scaled(factors, n)

    def has_output(self, name: str) -> bool:
        """Whether the model has output ``name``."""
        return name in self._index

    def to_control(self) -> Any:
        """The model as a ``control.StateSpace`` in the shifted state ``x~ = x - B_wd w``.

        Inputs are the actuator force then the road under each axle (a
        displacement, so ordinary simulation of a road step is exact); the
        outputs are the model's. The states are named ``x~`` of the physical
        ones: the physical state is ``x~ + B_wd w``.

        Examples
        --------
        >>> from core.models.vehicles import quarter_car
        >>> from core.models.presets import PAPER_QUARTER_CAR
        >>> sys = quarter_car(PAPER_QUARTER_CAR).to_control()
        >>> sys.ninputs, sys.noutputs, sys.nstates
        (2, 8, 4)
        """
        import control

        return control.ss(
            self.A,
            np.hstack([self.B_u, self.B_w_shifted]),
            self.C,
            np.hstack([self.D_u, self.D_w_shifted]),
            inputs=["actuator_force", *self.road_names],
            outputs=list(self.output_names),
            states=[f"{s}~" for s in self.state_names],
            name=self.name,
        )


def _static_tyre_loads(K: Array, weights: Array, tyres: Sequence[Element]) -> tuple[float, ...]:
    """Tyre loads under gravity from ``K q = -weights`` (compression positive)."""
    try:
        q = np.linalg.solve(K, -weights)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - K is PD for valid params
        raise ModelError("stiffness matrix is singular: the vehicle is not supported") from exc
    return tuple(float(-t.stiffness * (t.a @ q)) for t in tyres)


def output(
    name: str,
    unit: str,
    ndof: int,
    n_roads: int,
    *,
    pos: npt.ArrayLike | None = None,
    vel: npt.ArrayLike | None = None,
    acc: npt.ArrayLike | None = None,
    force: float = 0.0,
    road: npt.ArrayLike | None = None,
) -> OutputDef:
    """An :class:`OutputDef` with zero coefficients where none are given."""

    def vec(x: npt.ArrayLike | None, size: int) -> Array:
        return np.zeros(size) if x is None else np.asarray(x, dtype=float).copy()

    return OutputDef(
        name, unit, vec(pos, ndof), vec(vel, ndof), vec(acc, ndof), float(force), vec(road, n_roads)
    )


def assemble(
    name: str,
    structure: LumpedStructure,
    *,
    road_names: Sequence[str],
    axle_positions_m: Sequence[float],
    state_names: Sequence[str] | None = None,
) -> StateSpaceModel:
    """The state-space model of a lumped structure (its nominal values).

    Raises
    ------
    ModelError
        An output that would depend on the road velocity ``w'``.
    """
    m, k, c = structure.nominal_values()
    pb = structure.batch(m[None], k[None], c[None])
    M, K, Cd, Cr = (x[0] for x in structure.second_order(m[None], k[None], c[None]))
    ndof = structure.ndof
    for o in structure.outputs:
        if np.any((o.acc / m) @ Cr != 0):
            raise ModelError(f"output {o.name} would depend on the road velocity")
    dof = structure.dof_names
    names = state_names or [*dof, *(f"d{d}/dt" for d in dof)]
    weights = m * np.asarray(structure.translational, dtype=float) * GRAVITY
    tyres = [structure.elements[i] for i in structure.tyres]
    assert len(names) == 2 * ndof
    return StateSpaceModel(
        name=name,
        A=pb.A[0],
        B_u=pb.B_u[0],
        B_w=pb.B_w[0],
        B_wd=pb.B_wd[0],
        C=pb.C[0],
        D_u=pb.D_u[0],
        D_w=pb.D_w[0],
        state_names=tuple(names),
        road_names=tuple(road_names),
        output_names=tuple(o.name for o in structure.outputs),
        output_units=tuple(o.unit for o in structure.outputs),
        axle_positions_m=tuple(float(x) for x in axle_positions_m),
        mass_matrix=M,
        stiffness_matrix=K,
        damping_matrix=Cd,
        state_map=structure.state_map,
        dof_names=tuple(dof),
        static_tyre_loads_n=_static_tyre_loads(K, weights, tyres),
        tyre_stiffness=tuple(t.stiffness for t in tyres),
        structure=structure,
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
    controllability : float
        Modal controllability from the actuator, in [0, 1]: the cosine of the
        angle between the mode's left eigenvector and the actuator column in
        energy-scaled coordinates (:func:`energy_scaling`). Moving a mode
        takes a gain of order ``shift / controllability``. NaN for modes of a
        given ``A`` other than the model's.
    body_participation : float
        The mode's share of the body position's response to a road step on
        every axle, ``|c_j b_j / pole_j|`` in modal coordinates normalised over
        the modes (a pair counts both poles). NaN as above.
    """

    pole: complex
    frequency_hz: float
    damping_ratio: float
    label: str
    energy_share: float
    controllability: float = float("nan")
    body_participation: float = float("nan")

    def to_json(self) -> dict[str, object]:
        """Plain dict; the pole as ``[re, im]``, NaN as None."""

        def num(x: float) -> float | None:
            return None if not np.isfinite(x) else float(x)

        return {
            "pole": [self.pole.real, self.pole.imag],
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "energy_share": self.energy_share,
            "controllability": num(self.controllability),
            "body_participation": num(self.body_participation),
        }


#: The passive modes of recent models (every controller answer carries them).
_OWN_MODES: LRU[bytes, tuple[Mode, ...]] = LRU(64)


def modes(model: StateSpaceModel, A: Array | None = None) -> list[Mode]:
    """Modes of ``A`` (default: the passive model), sorted by frequency.

    Each conjugate pair is reported once. The label names the coordinate
    that carries most of the mode's kinetic energy ``m_i |q'_i|^2``.
    """
    if A is None:
        own = _OWN_MODES.get_or_compute(model.fingerprint, lambda: tuple(_modes(model, None)))
        return list(own)
    return _modes(model, A)


def _modes(model: StateSpaceModel, A: Array | None) -> list[Mode]:
    own = A is None
    A = model.A if A is None else A
    lam, V = np.linalg.eig(A)
    ndof = model.mass_matrix.shape[0]
    Tinv = np.linalg.inv(model.state_map)
    masses = np.diag(model.mass_matrix)
    ctrb = np.full(lam.size, np.nan)
    part = np.full(lam.size, np.nan)
    if own:
        W = np.linalg.inv(V)
        S = _energy_scaling(model)
        Bz = S @ model.B_u[:, 0]
        Wz = W @ np.linalg.inv(S)
        ctrb = np.abs(Wz @ Bz) / (np.linalg.norm(Wz, axis=1) * np.linalg.norm(Bz))
        c = model.C[model.output_index("body_position")] @ V
        bw = W @ model.B_w_shifted.sum(axis=1)
        raw = np.abs(c * bw / np.where(np.abs(lam) > 0, lam, 1.0))
        part = raw / raw.sum() if raw.sum() > 0 else raw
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
        pair = part[i] * (2.0 if s.imag > 0 else 1.0)  # the conjugate's share is the same
        out.append(
            Mode(
                pole=complex(s),
                frequency_hz=float(mag / (2 * np.pi)),
                damping_ratio=float(-s.real / mag) if mag > 0 else 1.0,
                label=model.dof_names[j],
                energy_share=float(share[j]),
                controllability=float(ctrb[i]),
                body_participation=float(pair),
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


def energy_scaling(model: StateSpaceModel) -> Array:
    """The similarity ``S`` to energy-scaled coordinates ``z = S x`` (``|z|^2`` = 2 energy).

    Controllability, observability and modal controllability
    (:mod:`core.design.modal`) are computed there, independent of the states' units.
    """
    return _energy_scaling(model)


def _energy_scaling(model: StateSpaceModel) -> Array:
    """Similarity ``S`` to coordinates where ``|x|^2`` is twice the energy.

    PBH and ranks are then independent of the units of the states.
    """
    # K is symmetric positive definite: its square root from the eigendecomposition
    lam, V = np.linalg.eigh(model.stiffness_matrix)
    Kh = (V * np.sqrt(np.maximum(lam, 0.0))) @ V.T
    Mh = np.sqrt(model.mass_matrix)
    return np.asarray(linalg.block_diag(Kh, Mh) @ np.linalg.inv(model.state_map))


def _report(A: Array, B: Array, tol: float) -> RankReport:
    bad, margin = _pbh(A, B, tol)
    return RankReport(
        full_rank=not bad,
        rank=A.shape[0] - len(bad),
        defective_modes=bad,
        stable_defects=bool(is_stable(np.asarray(bad, dtype=complex))),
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
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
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
