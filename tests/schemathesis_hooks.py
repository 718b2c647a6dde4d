"""Schemathesis hooks: the request rules JSON Schema cannot express (README "API rules").

The OpenAPI document states every single-field limit; these rules tie fields
together, or tie a request to the model its parameters build, so no JSON
Schema keyword can say them. Positive test cases (schema-valid data that the
service must accept) that break one of them are not sent: the service answers
them with a 422 naming the rule, as documented. Negative cases are untouched.

- **step height**: a road step's ``amplitude_m`` is non-zero (a single-field
  rule, but JSON Schema says it only with ``not``, from which schemathesis
  cannot generate cases below the document root).
- **grid points**: ``duration_s / dt_s + 1 <= max_sim_points`` (100 001 by
  default) for every simulated scenario (a multi-objective run's too, and its
  designs x points per batch within ``max_ga_samples``) (a discrete controller's grid step
  divides its sample period); for a comfort study the duration is
  the ISO road's ``(length + wheelbase) / speed``.
- **GA size**: a GA scenario has at most 2 000 000 points (every grid's limit), and population x
  points <= ``max_ga_samples`` per generation.
- **LQR weights**: exactly one of ``Q`` and ``Q_diag`` (JSON Schema's
  ``oneOf`` says it, but below the document root schemathesis cannot negate
  it); ``Q`` positive semidefinite (its symmetric part).
- **poles**: explicit poles come in complete conjugate pairs, each pole once
  (one actuator places each pole once); the plant must be able to place them
  (a pole placement the model cannot achieve accurately, or that would move
  a mode the actuator cannot reach, is answered 422 by name).
- **modes**: the modes to move are open-loop poles of the model the request's
  parameters build, within the actuator's reach.
- **explicit gains**: the closed loop must stay within the simulator's bound
  (``|x| <= 1e12``; a gain of 1e11 on a 1 kg mass does not), else 422 "the
  response diverged", and must not be singular (a pole at the origin has no
  steady state).
- **LQR solvable**: the Riccati equation of ``Q``, ``R`` on the model must
  have a stabilising solution (no Hamiltonian eigenvalue on the imaginary axis).
- **FSFB from specs**: the search moves oscillatory modes; a model whose
  chosen mode is real (a suspension of 1 N/m) needs explicit poles.
- **stable loops for studies**: the comfort and saturation studies need a
  stable linear closed loop (an undamped model is not); so does a simulated
  output-feedback controller (an LQG of weights 1e12 / 1e-13 whose
  composition is numerically unstable diverges, "the response diverged").
- **sensors**: each sensor is listed once; an ideal sensor ``state:<name>``
  needs its ``noise_density``; the sensors must give a Kalman filter whose
  error is stable (a mode they cannot see through their noise, e.g. the
  body's height seen only by a 1e6 m/sqrt(Hz) sensor, has an error pole at
  the origin).
- **ref_point**: a multi-objective run's reference point has one entry per
  objective; each variable's lower bound (given or default) is at most its
  upper bound, and above 0 when the variables are log-scaled.
- **cost weights**: at least one of the cost weights of J is positive (a
  multi-objective evaluation's ``problem`` included).
- **provenance**: a stored design's free-form ``provenance`` holds finite
  numbers and integers within 64 bits (what JSON storage keeps exactly).

Loaded by ``schemathesis.toml`` (``hooks = "tests.schemathesis_hooks"``) when
``st run`` is started from the repository root, and by the test that runs the
CLI (tests/app/test_schemathesis_cli.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import schemathesis

from app.schemas import unstorable_reason
from app.settings import Settings
from core.base.errors import EngineError
from core.design.methods import validate_weights
from core.models.params import grid_points
from core.optimisation.ga.config import GAConfig

_SETTINGS = Settings()


def _vehicle_model(body: dict[str, Any]) -> tuple[Any, Any] | None:
    from core.engine import resolve

    raw = body.get("params") or {}
    params = {k: x for k, x in raw.items() if x is not None} if isinstance(raw, dict) else None
    try:
        v, _, model = resolve(body.get("vehicle") or "quarter-car", params or None)
    except (EngineError, ValueError):
        return None  # bad parameters are the server's to refuse by name
    return v, model


def _grid_rule(path: str, body: dict[str, Any]) -> str | None:
    from core.models.iso8608 import ISO8608Road, road_duration_s
    from core.simulation.scenario import ScenarioSpec

    vm = _vehicle_model(body)
    if vm is None:
        return None
    v, model = vm
    scen = body.get("scenario")
    if isinstance(scen, dict):
        try:
            duration, dt = ScenarioSpec.model_validate(scen).values(v, model)
        except (EngineError, ValueError):
            return None
        if grid_points(duration, dt) > _SETTINGS.max_sim_points:
            return "grid points"
    if path.endswith("/analysis/comfort"):
        try:
            road = ISO8608Road.model_validate(body.get("iso_road") or {})
        except ValueError:
            return None
        dt = body.get("dt_s") or 1e-3
        duration = road_duration_s(road, model.axle_positions_m)
        if grid_points(duration, float(dt)) > _SETTINGS.max_sim_points:
            return "grid points"
    return None


def _ga_rule(body: dict[str, Any]) -> str | None:
    try:
        cfg = GAConfig.model_validate(body)
    except ValueError as exc:
        return "GA size" if "points" in str(exc) else None
    sc = cfg.effective_scenario
    if cfg.population * grid_points(sc.duration_s, sc.dt_s) > _SETTINGS.max_ga_samples:
        return "GA size"
    return None


def _controllers(body: dict[str, Any]) -> list[dict[str, Any]]:
    """Every controller spec in a body (simulate, designs, analysis: one or a mapping)."""
    out: list[dict[str, Any]] = []
    for key in ("controller", "controllers"):
        c = body.get(key)
        if isinstance(c, dict) and "kind" in c:
            out.append(c)
        elif isinstance(c, dict):
            out.extend(x for x in c.values() if isinstance(x, dict))
    return out


def _lqr_rule(spec: dict[str, Any]) -> str | None:
    Q = spec.get("Q")
    if not isinstance(Q, list) or not Q:
        return None
    try:
        Qa = np.array(Q, dtype=float)
        validate_weights(Qa, np.array([[1.0]]), Qa.shape[0])
    except (EngineError, ValueError):
        return "LQR weights"
    return None


def _place_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    from core.design.controllers import FSFBSpec, design_controller

    vm = _vehicle_model(body)
    if vm is None:
        return None
    _, model = vm
    clean = {k: v for k, v in _engine_spec({**spec, "kind": "fsfb"}).items() if k != "kind"}
    try:
        fsfb = FSFBSpec(kind="fsfb", **clean)
    except ValueError:
        return None  # not a valid spec: the server names the field
    try:
        design_controller(model, fsfb)
    except (EngineError, ValueError):
        if spec.get("poles") is not None:
            return "poles"
        return "modes" if spec.get("modes") is not None else "FSFB from specs"
    return None


def _gain_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    """An explicit gain's closed loop must stay within the simulator's bound (|x| <= 1e12)."""
    from core.base.errors import SimulationError
    from core.engine import SimulationSpec, run_simulation

    vm = _vehicle_model(body)
    if vm is None or not isinstance(spec.get("K"), list):
        return None
    v, _ = vm
    raw = body.get("params") or {}
    params = {k: x for k, x in raw.items() if x is not None} if isinstance(raw, dict) else None
    try:
        run_simulation(
            SimulationSpec(vehicle=v.name, params=params or None, controller=spec, outputs=[])
        )
    except SimulationError:
        return "gain"
    except EngineError as exc:  # e.g. a singular closed loop: no steady state
        return "gain" if tuple(exc.loc or ())[:1] == ("controller",) else None
    except ValueError:
        return None
    return None


def _model_and_spec(body: dict[str, Any], spec: dict[str, Any]) -> tuple[Any, Any] | None:
    """The request's model and ``spec`` as the engine reads it, or None if either is invalid."""
    from core.engine import SimulationSpec

    vm = _vehicle_model(body)
    if vm is None:
        return None
    v, model = vm
    try:
        c = SimulationSpec.model_validate(
            {"vehicle": v.name, "controller": _engine_spec(spec)}
        ).controller
    except (EngineError, ValueError):
        return None  # not a valid spec: the server names the field
    return model, c


def _lqr_solvable_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    """The LQR of ``spec`` on the request's model: a stabilising Riccati solution exists."""
    from core.design.controllers import design_controller

    mc = _model_and_spec(body, spec)
    if mc is None:
        return None
    try:
        design_controller(*mc)
    except (EngineError, ValueError):
        return "LQR weights"
    return None


def _engine_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` with only the fields of its controller kind (a route body has more)."""
    from core.design import controllers as cs

    cls = {
        "lqr": cs.LQRSpec,
        "gain": cs.GainSpec,
        "fsfb": cs.FSFBSpec,
        "lqg": cs.LQGSpec,
        "static_output": cs.StaticOutputSpec,
        "discrete": cs.DiscreteSpec,
    }.get(str(spec.get("kind")))
    if cls is None:
        return spec
    return {k: x for k, x in spec.items() if k in cls.model_fields}


def _design(model: Any, spec: Any) -> bool:
    """Design ``spec`` on ``model`` (state or output feedback); its closed loop is stable."""
    from core.design.controllers import OUTPUT_FEEDBACK_KINDS, design_controller
    from core.numerics.stability import is_stable
    from core.output_feedback.designs import design_output_feedback

    if spec.kind in OUTPUT_FEEDBACK_KINDS:
        return bool(design_output_feedback(model, spec).stable)
    return bool(is_stable(design_controller(model, spec).closed_loop_poles))


def _stable_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    """A study's controller closes a stable loop on the request's model."""
    mc = _model_and_spec(body, spec)
    if mc is None:
        return None
    try:
        stable = _design(*mc)
    except (EngineError, ValueError):
        return None  # the server names it
    return None if stable else "stable loops for studies"


def _sensor_rule(spec: dict[str, Any]) -> str | None:
    sensors = [s for s in spec.get("sensors") or [] if isinstance(s, dict)]
    names = [str(s.get("name", "")) for s in sensors]
    if len(set(names)) < len(names):
        return "sensors"  # each sensor once
    for name, sensor in zip(names, sensors, strict=True):
        if name.startswith("state:") and sensor.get("noise_density") is None:
            return "sensors"
    return None


def _pareto_rule(body: dict[str, Any], n_designs: int | None = None) -> str | None:
    from core.optimisation.pareto.config import ParetoVariables

    var = body.get("variables")
    if isinstance(var, dict):
        try:  # an absent bound is its default: a lower of 6811 is above the default upper
            ParetoVariables.model_validate({k: x for k, x in var.items() if x is not None})
        except ValueError as exc:
            if "lower[" in str(exc):
                return "variable bounds"
    ref = body.get("ref_point")
    objectives = body.get("objectives") or ["comfort", "travel"]
    if isinstance(ref, list) and isinstance(objectives, list) and len(ref) != len(objectives):
        return "ref_point"
    return _pareto_size_rule(body, n_designs)


def _pareto_size_rule(body: dict[str, Any], n_designs: int | None) -> str | None:
    """The run's scenario grid and designs x points of a batch, as the service checks them."""
    from app.errors import ApiError
    from app.limits import check_pareto_scenario
    from core.optimisation.pareto.config import ParetoConfig

    try:
        cfg = ParetoConfig.model_validate(body)
    except ValueError:
        return None  # the server names the field
    try:
        check_pareto_scenario(_SETTINGS, cfg, cfg.population if n_designs is None else n_designs)
    except ApiError:
        return "grid points"
    except (EngineError, ValueError):
        return None
    return None


def _one_q_rule(spec: dict[str, Any]) -> str | None:
    """An LQR's weights: exactly one of ``Q`` and ``Q_diag`` (an explicit null is absent)."""
    if spec.get("kind") in ("lqr", "lqg", "static_output", "discrete") and (
        spec.get("Q") is None
    ) == (spec.get("Q_diag") is None):
        return "LQR weights"
    return None


def _spec_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    rule = _one_q_rule(spec)
    if rule:
        return rule
    kind = spec.get("kind")
    if kind == "lqr":
        return _lqr_rule(spec) or _lqr_solvable_rule(body, spec)
    if kind == "fsfb":
        return _place_rule(body, spec)
    if kind == "gain":
        return _gain_rule(body, spec)
    if kind in ("lqg", "static_output", "discrete"):
        lqr = {"kind": "lqr", **{k: spec[k] for k in ("Q", "Q_diag", "R") if k in spec}}
        return (
            _sensor_rule(spec)
            or _lqr_rule(spec)
            or _lqr_solvable_rule(body, lqr)
            or _sample_rate_rule(body, spec)
            or _filter_rule(body, spec)
        )
    return None


def _filter_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    """The sensors (with their noise) give a Kalman filter with a stable error on the model."""
    from core.output_feedback.estimation import EstimatorError

    mc = None if spec.get("kind") == "static_output" else _model_and_spec(body, spec)
    if mc is None:
        return None
    try:
        _design(*mc)
    except EstimatorError:
        return "sensors"
    except (EngineError, ValueError):
        return None
    return None


def _sample_rate_rule(body: dict[str, Any], spec: dict[str, Any]) -> str | None:
    """A discrete controller's grid (a step dividing its period) fits ``max_sim_points``."""
    from core.design.controllers import DiscreteSpec
    from core.design.spec_check import spec_scenarios
    from core.output_feedback.designs import sampled_dt

    rate = spec.get("sample_rate_hz")
    if spec.get("kind") != "discrete" or not isinstance(rate, int | float) or rate <= 0:
        return None
    vm = _vehicle_model(body)
    if vm is None:
        return None
    v, model = vm
    try:  # only its rate matters to the grid
        d = DiscreteSpec(kind="discrete", Q_diag=[1.0] * model.n_states, R=1.0, sample_rate_hz=rate)
    except ValueError:
        return None
    for sc in spec_scenarios(v.name).values():
        dt = sampled_dt(d, sc.grid.dt_s, given=False)
        if grid_points(sc.grid.duration_s, dt) > _SETTINGS.max_sim_points:
            return "grid points"
    return None


def _cost_rule(body: dict[str, Any]) -> str | None:
    problem = body.get("problem")  # a multi-objective evaluation's weights are its problem's
    for w in (
        body.get("cost_weights"),
        problem.get("cost_weights") if isinstance(problem, dict) else None,
    ):
        if isinstance(w, dict) and w and all(x == 0 for x in w.values() if x is not None):
            return "cost weights"
    return None


def _zero_step(obj: Any) -> bool:
    """A road step of height 0 anywhere in the body."""
    if isinstance(obj, dict):
        if obj.get("kind") == "step" and obj.get("amplitude_m") == 0:
            return True
        return any(_zero_step(v) for v in obj.values())
    if isinstance(obj, list):
        return any(_zero_step(v) for v in obj)
    return False


def documented_rule_broken(path: str, body: Any) -> str | None:
    """The documented cross-field rule ``body`` breaks on operation ``path``, or None."""
    if not isinstance(body, dict):
        return None
    try:
        if _zero_step(body):
            return "step height"
        if unstorable_reason(body.get("provenance")) is not None:
            return "provenance"
        return _cost_rule(body) or _rule(path, body)
    except Exception:  # a hook never fails a case: the server answers it
        return None


def _rule(path: str, body: dict[str, Any]) -> str | None:
    if path.endswith("/ga/jobs"):
        return _ga_rule(body)
    if path.endswith("/pareto/jobs"):
        return _pareto_rule(body)
    if path.endswith("/pareto/evaluate") and isinstance(body.get("problem"), dict):
        ctl = body.get("controllers")
        n = (len(ctl) if isinstance(ctl, dict) else 0) + (3 if body.get("references", True) else 0)
        rule = _pareto_rule(body["problem"], max(n, 1))
        if rule:
            return rule
    if path.endswith("/design/lqr"):
        lqr = {**body, "kind": "lqr"}
        return _one_q_rule(lqr) or _lqr_rule(body) or _lqr_solvable_rule(body, lqr)
    if path.endswith("/design/place"):
        return _place_rule(body, body)
    if path.endswith(("/design/lqg", "/design/discrete")):
        kind = "discrete" if path.endswith("discrete") else "lqg"
        return _spec_rule(body, {**body, "kind": kind})
    rule = _grid_rule(path, body)
    if rule:
        return rule
    study = path.endswith(("/analysis/comfort", "/analysis/saturation"))
    for spec in _controllers(body):
        # an output-feedback loop is simulated as designed: an unstable one (LQR and
        # filter stable, their composition not, at extreme weights) diverges
        stable = study or spec.get("kind") in ("lqg", "static_output", "discrete")
        rule = _spec_rule(body, spec) or (_stable_rule(body, spec) if stable else None)
        if rule:
            return rule
    return None


@schemathesis.hook
def filter_case(ctx: Any, case: Any) -> bool:
    """Keep every case except positive ones that break a documented cross-field rule."""
    meta = getattr(case, "meta", None)
    mode = getattr(getattr(meta, "generation", None), "mode", None)
    if str(mode) != "positive" and getattr(mode, "value", None) != "positive":
        return True
    body = getattr(case, "body", None)
    return documented_rule_broken(case.operation.path, body) is None
