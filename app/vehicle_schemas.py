"""Request bodies made exact per vehicle, so the OpenAPI document says what is valid.

Each request that names a vehicle is, in the schema, one of two objects
(``oneOf``, told apart by ``vehicle``; absent means the default vehicle):
the quarter-car's, whose ``params`` are the quarter-car's own fields with
their limits, whose gains and weights have 4 entries and whose outputs are
the quarter-car's; and the half-car's, with 14. A client generated from the
schema cannot then send a parameter, a gain length or an output name that
the vehicle does not have. The models are built from the vehicle registry
(:data:`core.models.vehicles.VEHICLES`) and the base request types of
:mod:`app.schemas`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, cast

from pydantic import BaseModel, ConfigDict, Discriminator, Field, RootModel, Tag, create_model
from pydantic.fields import FieldInfo

from app import schemas as base
from core.design import (
    DiagWeight,
    DiscreteSpec,
    FSFBSpec,
    GainEntry,
    GainSpec,
    LQGSpec,
    LQRSpec,
    PassiveSpec,
    Pole,
    SensorChoice,
    StaticOutputSpec,
    Weight,
)
from core.models import DEFAULT_VEHICLE, VEHICLES, Vehicle, sensor_catalog
from core.studies import DEFAULT_OUTPUTS, SensitivitySettings

__all__ = [
    "BODIES",
    "ComfortBody",
    "DesignBody",
    "DiscreteBody",
    "FrequencyBody",
    "LQGBody",
    "LQRBody",
    "MarginsBody",
    "MonteCarloBody",
    "PlaceBody",
    "PoleZeroBody",
    "SaturationBody",
    "SensitivityBody",
    "SimulateBody",
    "overrides",
    "overrides_model",
    "vehicle_tag",
]


def _title(v: Vehicle) -> str:
    return "".join(p.capitalize() for p in v.key.split("_"))


def overrides_model(v: Vehicle) -> type[BaseModel]:
    """The vehicle's parameter type with every field optional (unset: the preset), limits kept."""
    fields: dict[str, Any] = {}
    for name, info in v.params_type.model_fields.items():
        fields[name] = (
            cast(Any, info.annotation) | None,
            FieldInfo.merge_field_infos(info, default=None),
        )
    model: type[BaseModel] = create_model(
        f"{_title(v)}Overrides",
        __config__=ConfigDict(extra="forbid", allow_inf_nan=False),
        __doc__=f"Overrides of the {v.name}'s preset ({v.source}); unset fields keep the preset.",
        **fields,
    )
    return model


def _sized(n: int) -> dict[str, tuple[Any, Any]]:
    """Field definitions of gains, poles and weights for a model with ``n`` states."""
    row = Annotated[list[Weight], Field(min_length=n, max_length=n)]

    def exactly(what: str, default: bool = True) -> Any:
        if default:
            return Field(default=None, min_length=n, max_length=n, description=what)
        return Field(min_length=n, max_length=n, description=what)

    return {
        "K": (list[GainEntry], exactly(f"{n} entries, one per state", default=False)),
        "poles": (list[Pole] | None, exactly(f"{n} poles as [re, im]")),
        "Q": (list[row] | None, exactly(f"{n} x {n}")),
        "Q_diag": (list[DiagWeight] | None, exactly(f"{n} values >= 0")),
    }


def _controllers(v: Vehicle, *, output_feedback: bool = False) -> Any:
    """The controller specs with this vehicle's sizes (and its sensors, with output feedback)."""
    sized = _sized(v.model().n_states)
    t = _title(v)
    gain = create_model(f"GainSpec{t}", __base__=GainSpec, K=sized["K"])
    fsfb = create_model(f"FSFBSpec{t}", __base__=FSFBSpec, poles=sized["poles"])
    lqr = create_model(f"LQRSpec{t}", __base__=LQRSpec, Q=sized["Q"], Q_diag=sized["Q_diag"])
    union: Any = PassiveSpec | fsfb | lqr | gain | base.DesignRef | base.JobRef
    if output_feedback:
        of: dict[str, Any] = {
            "Q": sized["Q"],
            "Q_diag": sized["Q_diag"],
            "sensors": _sensors_field(v),
        }
        lqg = create_model(f"LQGSpec{t}", __base__=LQGSpec, **of)
        static = create_model(f"StaticOutputSpec{t}", __base__=StaticOutputSpec, **of)
        discrete = create_model(f"DiscreteSpec{t}", __base__=DiscreteSpec, **of)
        union = union | lqg | static | discrete
    return Annotated[union, Field(discriminator="kind")]


def _sensors_field(v: Vehicle) -> tuple[Any, Any]:
    """The ``sensors`` field of an output-feedback spec: this vehicle's sensor names."""
    model = v.model()
    names = [*sensor_catalog(model), *(f"state:{s}" for s in model.state_names)]
    name_type: Any = Literal[tuple(names)]
    choice = create_model(
        f"SensorChoice{_title(v)}",
        __base__=SensorChoice,
        name=(
            name_type,
            Field(
                description="A sensor of GET /api/sensors/{vehicle}, or 'state:<state name>' "
                "(an ideal sensor of one state: analysis only, needs a noise_density)"
            ),
        ),
    )
    return (
        list[choice] | None,
        Field(
            default=None,
            min_length=1,
            max_length=64,
            description="The measured signals; null: the vehicle's default set",
        ),
    )


def vehicle_tag(value: Any) -> str:
    """Which vehicle's body a request is (absent: the default vehicle)."""
    if isinstance(value, dict):
        tag = value.get("vehicle", DEFAULT_VEHICLE)
    else:
        tag = getattr(value, "vehicle", DEFAULT_VEHICLE)
    return tag if isinstance(tag, str) else ""


def _variant(
    cls: type[BaseModel], v: Vehicle, controller: Any, *, outputs: str | None = None
) -> type[BaseModel]:
    """``cls`` narrowed to vehicle ``v``."""
    default = v.name == DEFAULT_VEHICLE
    vehicle_field: Any = (
        (Literal[v.name], Field(default=v.name)) if default else (Literal[v.name], Field())
    )
    fields: dict[str, Any] = {
        "vehicle": vehicle_field,
        "params": (
            overrides_model(v) | None,
            Field(default=None, description="Parameter overrides"),
        ),
    }
    out_names: Any = Literal[tuple(v.model().output_names)]
    sized = _sized(v.model().n_states)
    for name in ("poles", "Q", "Q_diag"):  # the pole-placement and LQR requests' own fields
        if name in cls.model_fields:
            fields[name] = sized[name]
    if "sensors" in cls.model_fields:  # the output-feedback design requests: this vehicle's
        fields["sensors"] = _sensors_field(v)
    if "controller" in cls.model_fields:
        info = cls.model_fields["controller"]
        if info.is_required():
            fields["controller"] = (controller, Field())
        else:
            fields["controller"] = (
                controller,
                Field(default_factory=lambda: PassiveSpec(kind="passive")),
            )
    if "controllers" in cls.model_fields:
        label = Annotated[str, Field(min_length=1, max_length=40)]
        fields["controllers"] = (
            dict[label, controller],
            Field(default_factory=dict, max_length=8, description="Label -> controller"),
        )
    if "settings" in cls.model_fields:  # the sensitivity study: this vehicle's parameters
        names: Any = Literal[tuple(v.model().structure.parameters)]
        settings = create_model(
            f"SensitivitySettings{_title(v)}",
            __base__=SensitivitySettings,
            parameters=(
                tuple[names, ...] | None,
                Field(default=None, description="Plant parameters to vary (default: all)"),
            ),
        )
        fields["settings"] = (settings, Field(default_factory=settings))
    if outputs == "optional":
        fields["outputs"] = (
            list[out_names] | None,
            Field(default=None, max_length=32, description="Outputs to return (default: all)"),
        )
    elif outputs == "list":
        fields["outputs"] = (
            list[out_names],
            Field(default_factory=lambda: list(DEFAULT_OUTPUTS), min_length=1, max_length=16),
        )
    model: type[BaseModel] = create_model(f"{cls.__name__}{_title(v)}", __base__=cls, **fields)
    return model


def _union(
    cls: type[BaseModel], *, outputs: str | None = None, output_feedback: bool = False
) -> Any:
    """A root model that is one of ``cls``'s per-vehicle variants (``.root`` is the request).

    With ``output_feedback`` its controllers include the output-feedback specs.
    """
    variants: list[Any] = []
    for v in VEHICLES.values():
        controller = _controllers(v, output_feedback=output_feedback)
        variants.append(Annotated[_variant(cls, v, controller, outputs=outputs), Tag(v.name)])
    union = variants[0]
    for extra in variants[1:]:
        union = union | extra
    root: type[BaseModel] = create_model(
        f"{cls.__name__}Body",
        __base__=RootModel[Annotated[union, Discriminator(vehicle_tag)]],  # type: ignore[valid-type]
        __doc__=cls.__doc__,
    )
    return root


SimulateBody = _union(base.SimulateRequest, outputs="optional", output_feedback=True)
DesignBody = _union(base.DesignCreate, output_feedback=True)
PlaceBody = _union(base.PlaceRequest)
LQRBody = _union(base.LQRRequest)
FrequencyBody = _union(base.FrequencyRequest, outputs="list")
SensitivityBody = _union(base.SensitivityRequest)
MonteCarloBody = _union(base.MonteCarloRequest)
ComfortBody = _union(base.ComfortRequest)
SaturationBody = _union(base.SaturationRequest)
LQGBody = _union(base.LQGRequest)
DiscreteBody = _union(base.DiscreteRequest)
MarginsBody = _union(base.MarginsRequest, output_feedback=True)
PoleZeroBody = _union(base.PoleZeroRequest)

#: The per-vehicle bodies, by base request type (for tests and documentation).
BODIES: dict[str, Any] = {
    "simulate": SimulateBody,
    "designs": DesignBody,
    "place": PlaceBody,
    "lqr": LQRBody,
    "frequency": FrequencyBody,
    "sensitivity": SensitivityBody,
    "montecarlo": MonteCarloBody,
    "comfort": ComfortBody,
    "saturation": SaturationBody,
    "lqg": LQGBody,
    "discrete": DiscreteBody,
    "margins": MarginsBody,
    "pole_zero": PoleZeroBody,
}


def overrides(params: BaseModel | dict[str, float] | None) -> dict[str, float] | None:
    """A body's parameter overrides as the engine takes them (only the fields set)."""
    if params is None or isinstance(params, dict):
        return params
    return {k: float(v) for k, v in params.model_dump(exclude_none=True).items()}
