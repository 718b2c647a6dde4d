"""The vehicles: their lumped definitions and one registry of what each needs.

:data:`VEHICLES` maps a vehicle's name to everything the rest of the
project asks about it: its parameter type and the paper's preset, the model
builder, the default step and road grids, the quantities the GA's genes
weigh, the parameters the Monte Carlo load scales. No other module tests a
vehicle's name: it asks the registry.

The builders :func:`quarter_car` and :func:`half_car` describe each vehicle
as a :class:`core.models.model.LumpedStructure` (masses, spring-dampers, actuator,
outputs, each value tagged with the parameter field it comes from) and
assemble it with :func:`core.models.model.assemble`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np
from pydantic import ValidationError

from core.base.errors import ModelError, ParameterError
from core.models.model import Element, LumpedStructure, StateSpaceModel, assemble, output
from core.models.params import HalfCarParams, QuarterCarParams, TimeGrid
from core.models.presets import HALF_CAR_ASSUMPTIONS, PAPER_HALF_CAR, PAPER_QUARTER_CAR

__all__ = [
    "DEFAULT_VEHICLE",
    "HALF_CAR",
    "HALF_CAR_DOFS",
    "QUARTER_CAR",
    "VEHICLES",
    "Params",
    "Vehicle",
    "VehicleName",
    "build_model",
    "half_car",
    "quarter_car",
    "vehicle",
    "vehicle_of",
    "vehicle_of_model",
]

#: The names of the vehicles, as the API and the CLI spell them.
VehicleName = Literal["quarter-car", "half-car"]
Params = QuarterCarParams | HalfCarParams

#: The two vehicles' names (other modules use these constants, never the strings).
QUARTER_CAR: VehicleName = "quarter-car"
HALF_CAR: VehicleName = "half-car"


def quarter_car(p: QuarterCarParams) -> StateSpaceModel:
    """Quarter-car of paper eqs. (1)-(3), tyre damper on velocities.

    States (eq. 3): body position ``Z2``, body velocity, working space
    ``Z2 - Z1`` and its rate. Road -> body position equals eq. (20).

    Parameters
    ----------
    p : QuarterCarParams
        Masses, stiffnesses and dampings (Table 2 in :data:`core.models.presets.PAPER_QUARTER_CAR`).

    Returns
    -------
    StateSpaceModel

    Examples
    --------
    >>> quarter_car(PAPER_QUARTER_CAR).n_states
    4
    """
    # q = [Z2 (body), Z1 (axle)]
    body, axle, ws = np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([1.0, -1.0])
    susp = Element(
        "suspension",
        p.suspension_stiffness,
        p.suspension_damping,
        ws,
        np.zeros(1),
        "suspension_stiffness",
        "suspension_damping",
    )
    tyre = Element(
        "tyre", p.tyre_stiffness, p.tyre_damping, axle, np.ones(1), "tyre_stiffness", "tyre_damping"
    )

    def out(name: str, unit: str, **kw: Any) -> Any:
        return output(name, unit, 2, 1, **kw)

    outputs = (
        out("body_position", "m", pos=body),
        out("body_velocity", "m/s", vel=body),
        out("body_acceleration", "m/s^2", acc=body),
        out("working_space", "m", pos=ws),
        out("working_space_rate", "m/s", vel=ws),
        out("tyre_deflection", "m", pos=axle, road=[-1.0]),
        out("axle_position", "m", pos=axle),
        out("actuator_force", "N", force=1.0),
    )
    structure = LumpedStructure(
        dof_names=("body", "axle"),
        masses=np.array([p.sprung_mass, p.unsprung_mass]),
        mass_params=("sprung_mass", "unsprung_mass"),
        translational=(True, True),
        elements=(susp, tyre),
        tyres=(1,),
        actuator=ws.copy(),  # +fa on the body, -fa on the axle (eqs. 1-2)
        n_roads=1,
        outputs=outputs,
        state_map=np.array(
            [[1.0, 0, 0, 0], [0, 0, 1.0, 0], [1.0, -1.0, 0, 0], [0, 0, 1.0, -1.0]], dtype=float
        ),
    )
    return assemble(
        QUARTER_CAR,
        structure,
        road_names=("road",),
        axle_positions_m=(0.0,),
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
        Table 4 with the documented assumptions (:data:`core.models.presets.PAPER_HALF_CAR`).

    Returns
    -------
    StateSpaceModel

    Notes
    -----
    The axle order is not checked: a geometry that puts the intermediate
    axle ahead of the front one (``b1 > a1 + a2``) is a valid linear model,
    and the road reaches each axle by its own position.
    """
    e = np.eye(7)
    zc, th, zb, ph, z1, z2, z3 = (e[i] for i in range(7))
    r1, r2, r3 = np.eye(3)
    front_attach = zc + p.a1 * th
    pivot = zc - p.a2 * th
    inter_attach = zb + p.b1 * ph
    rear_attach = zb - p.b2 * ph
    zero3 = np.zeros(3)

    def element(name: str, key: str, a: Any, b: Any) -> Element:
        k, c = f"{key}_stiffness", f"{key}_damping"
        return Element(name, getattr(p, k), getattr(p, c), a, b, k, c)

    elements = (
        element("front suspension", "front_suspension", front_attach - z1, zero3),
        element("pivot", "pivot", pivot - zb, zero3),
        element("intermediate suspension", "intermediate_suspension", inter_attach - z2, zero3),
        element("rear suspension", "rear_suspension", rear_attach - z3, zero3),
        element("front tyre", "front_tyre", z1, r1),
        element("intermediate tyre", "intermediate_tyre", z2, r2),
        element("rear tyre", "rear_tyre", z3, r3),
    )

    def out(name: str, unit: str, **kw: Any) -> Any:
        return output(name, unit, 7, 3, **kw)

    outputs = (
        out("body_position", "m", pos=zc),
        out("body_velocity", "m/s", vel=zc),  # V_CG
        out("body_acceleration", "m/s^2", acc=zc),
        out("pitch", "rad", pos=th),
        out("pitch_rate", "rad/s", vel=th),
        out("pitch_acceleration", "rad/s^2", acc=th),
        out("front_body_position", "m", pos=front_attach),
        out("front_body_velocity", "m/s", vel=front_attach),
        out("front_body_acceleration", "m/s^2", acc=front_attach),
        out("working_space", "m", pos=front_attach - z1),
        out("working_space_rate", "m/s", vel=front_attach - z1),
        out("working_space_intermediate", "m", pos=inter_attach - z2),
        out("working_space_rear", "m", pos=rear_attach - z3),
        out("tyre_deflection", "m", pos=z1, road=-r1),
        out("tyre_deflection_intermediate", "m", pos=z2, road=-r2),
        out("tyre_deflection_rear", "m", pos=z3, road=-r3),
        out("bogie_position", "m", pos=zb),
        out("bogie_pitch", "rad", pos=ph),
        out("actuator_force", "N", force=1.0),
    )
    structure = LumpedStructure(
        dof_names=HALF_CAR_DOFS,
        masses=np.array(
            [
                p.chassis_mass,
                p.chassis_pitch_inertia,
                p.bogie_mass,
                p.bogie_pitch_inertia,
                p.front_axle_mass,
                p.intermediate_axle_mass,
                p.rear_axle_mass,
            ]
        ),
        mass_params=(
            "chassis_mass",
            "chassis_pitch_inertia",
            "bogie_mass",
            "bogie_pitch_inertia",
            "front_axle_mass",
            "intermediate_axle_mass",
            "rear_axle_mass",
        ),
        translational=(True, False, True, False, True, True, True),
        elements=elements,
        tyres=(4, 5, 6),
        # +fa on the chassis at a1 (with moment a1 fa), -fa on the front axle
        actuator=front_attach - z1,
        n_roads=3,
        outputs=outputs,
        state_map=np.eye(14),
    )
    dofs = ("zc", "theta", "zb", "phi", "z1", "z2", "z3")
    return assemble(
        HALF_CAR,
        structure,
        road_names=("road_front", "road_intermediate", "road_rear"),
        axle_positions_m=(p.a1, -(p.a2 - p.b1), -(p.a2 + p.b2)),
        state_names=(*dofs, *(f"d{d}/dt" for d in dofs)),
    )


@dataclass(frozen=True)
class Vehicle:
    """One vehicle and what the rest of the project needs to know about it.

    Attributes
    ----------
    name : {"quarter-car", "half-car"}
    key : str
        The name as an identifier (``quarter_car``): the field of
        :class:`core.optimisation.ga.config.GAConfig` and the key in ``/api/presets``.
    label : str
        For display.
    source : str
        Where the preset comes from.
    params_type : type
        :class:`~core.models.params.QuarterCarParams` or :class:`~core.models.params.HalfCarParams`.
    preset : QuarterCarParams | HalfCarParams
        The paper's values.
    builder : callable
        Parameters -> :class:`~core.models.model.StateSpaceModel`.
    step_grid : TimeGrid
        Default grid of the road-step test: the quarter-car 5 s on 1 ms (the
        paper's), the half-car 20 s on 2 ms (its passive step settles in
        12.8 s).
    road_grid : TimeGrid
        Default grid of the bump road (Table 5: 60 s), 5 ms.
    ga_scenario : dict
        Defaults of :class:`core.simulation.scenario.GAScenario`: the quarter-car's GA
        on the road step, the half-car's on the bump road.
    ga_constraints : dict
        Defaults of :class:`core.optimisation.ga.config.ConstraintSettings` that differ
        from the paper's: none on the quarter-car; on the half-car limits the
        paper's bump road can meet (its 0.315 m/s^2 and 0.127 m are out of
        reach of any design on 0.3 m bumps: the best of a GA run reaches
        5.58 m/s^2 and 0.33 m, the passive truck 5.61 and 0.37).
    design_outputs : tuple of 4 str
        The outputs whose squares the GA's genes ``q1..q4`` weigh: the
        quarter-car's states of eq. (3); on the half-car the same quantities
        at the front corner.
    load_params : tuple of str
        The parameters a Monte Carlo load factor scales together.
    assumptions : mapping of str to str
        What the paper does not give and the preset assumes.
    """

    name: VehicleName
    key: str
    label: str
    source: str
    params_type: type[QuarterCarParams] | type[HalfCarParams]
    preset: Params
    builder: Callable[[Any], StateSpaceModel]
    step_grid: TimeGrid
    road_grid: TimeGrid
    ga_scenario: Mapping[str, Any]
    ga_constraints: Mapping[str, Any]
    design_outputs: tuple[str, str, str, str]
    load_params: tuple[str, ...]
    assumptions: Mapping[str, str]

    def params(self, overrides: Mapping[str, float] | None = None) -> Params:
        """The preset with ``overrides`` applied, validated.

        Raises
        ------
        ParameterError
            A value out of its range or an unknown field: ``details`` has one
            entry per field, located at ``("params", field)``; the message names
            the fields and the limits.
        """
        data = {**self.preset.model_dump(), **(overrides or {})}
        try:
            return self.params_type.model_validate(data)
        except ValidationError as exc:
            details: list[dict[str, object]] = [
                {
                    "loc": ["params", *e.get("loc", ())],
                    "msg": str(e.get("msg", "")),
                    "type": str(e.get("type", "")),
                }
                for e in exc.errors(include_url=False)
            ]
            msg = "; ".join(
                f"params.{'.'.join(str(x) for x in e.get('loc', ()))}: {e.get('msg', '')}"
                for e in exc.errors(include_url=False)[:5]
            )
            raise ParameterError(msg, details=details) from None

    def model(self, params: Params | None = None) -> StateSpaceModel:
        """The state-space model of ``params`` (default the preset), cached."""
        p = self.preset if params is None else params
        if not isinstance(p, self.params_type):
            raise ModelError(f"{self.name} needs {self.params_type.__name__}")
        return _cached_model(self.name, p.model_dump_json())


def _qc(p: Any) -> StateSpaceModel:
    return quarter_car(p)


def _hc(p: Any) -> StateSpaceModel:
    return half_car(p)


VEHICLES: dict[str, Vehicle] = {
    QUARTER_CAR: Vehicle(
        name=QUARTER_CAR,
        key="quarter_car",
        label="Quarter-car (2-DOF)",
        source="paper Table 2",
        params_type=QuarterCarParams,
        preset=PAPER_QUARTER_CAR,
        builder=_qc,
        step_grid=TimeGrid(duration_s=5.0, dt_s=1e-3),
        road_grid=TimeGrid(duration_s=60.0, dt_s=5e-3),
        ga_scenario={"kind": "step"},
        ga_constraints={},
        design_outputs=("body_position", "body_velocity", "working_space", "working_space_rate"),
        load_params=("sprung_mass",),
        assumptions={},
    ),
    HALF_CAR: Vehicle(
        name=HALF_CAR,
        key="half_car",
        label="Half-car (7-DOF, bogie)",
        source="paper Table 4 (decoded, paper-notes 12) + assumptions",
        params_type=HalfCarParams,
        preset=PAPER_HALF_CAR,
        builder=_hc,
        step_grid=TimeGrid(duration_s=20.0, dt_s=2e-3),
        road_grid=TimeGrid(duration_s=60.0, dt_s=5e-3),
        ga_scenario={"kind": "bumps", "duration_s": 60.0, "dt_s": 5e-3},
        # measured (README "GA-LQR"): about the passive truck on the bump road (5.61 m/s^2,
        # 0.366 m, rounded up); F3 at
        # the weakly reachable 2.03 Hz chassis mode (Re -0.265); F4 10 %
        ga_constraints={
            "rms_accel_limit_m_s2": 5.7,
            "working_space_limit_m": 0.37,
            "dominant_real_max": -0.25,
            "steady_state_error_limit": 0.10,
        },
        design_outputs=(
            "front_body_position",
            "front_body_velocity",
            "working_space",
            "working_space_rate",
        ),
        load_params=("chassis_mass", "chassis_pitch_inertia"),
        assumptions=HALF_CAR_ASSUMPTIONS,
    ),
}

#: The vehicle a request means when it names none.
DEFAULT_VEHICLE: VehicleName = QUARTER_CAR


def vehicle(name: str) -> Vehicle:
    """The registry entry of ``name``.

    Raises
    ------
    ModelError
        An unknown vehicle.

    Examples
    --------
    >>> vehicle("half-car").key
    'half_car'
    """
    try:
        return VEHICLES[name]
    except KeyError:
        raise ModelError(f"unknown vehicle {name!r}; choose from {list(VEHICLES)}") from None


def vehicle_of(params: Params) -> Vehicle:
    """The vehicle whose parameter type ``params`` is."""
    for v in VEHICLES.values():
        if isinstance(params, v.params_type):
            return v
    raise ModelError(f"no vehicle takes {type(params).__name__}")


def vehicle_of_model(model: StateSpaceModel) -> Vehicle:
    """The vehicle ``model`` is a model of (its builder names it).

    Examples
    --------
    >>> vehicle_of_model(vehicle("half-car").model()).name
    'half-car'
    """
    return vehicle(model.name)


@lru_cache(maxsize=64)
def _cached_model(name: str, params_json: str) -> StateSpaceModel:
    v = VEHICLES[name]
    return v.builder(v.params_type.model_validate_json(params_json))


def build_model(params: Params) -> StateSpaceModel:
    """The model of ``params`` (quarter-car or half-car, by its type), cached.

    Models are immutable, so one build serves every request with the same
    parameters.
    """
    return vehicle_of(params).model(params)
