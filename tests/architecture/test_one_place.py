"""ARCHITECTURE.md "One concept, one place": the rows a grep or an import can check."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _code(path: Path) -> str:
    """The source without comments and docstring examples (``>>>`` lines)."""
    lines = path.read_text().splitlines()
    return "\n".join(ln for ln in lines if not ln.lstrip().startswith(("#", ">>>", "...")))


def _hits(pattern: str, allowed: set[str]) -> list[str]:
    rx = re.compile(pattern)
    out = []
    for path in sorted((ROOT / "core").rglob("*.py")):
        rel = str(path.relative_to(ROOT))
        if rel not in allowed and rx.search(_code(path)):
            out.append(rel)
    return out


def test_the_closed_loop_matrix_is_formed_in_one_place() -> None:
    # the LQG's augmented controller (A + B_u Ku) is another matrix; the exported
    # python-control script cannot import the engine
    assert _hits(r"\.A\s*-\s*\w+\.B_u\s*@", {"core/models/loop.py"}) == []


def test_stability_is_decided_in_one_place() -> None:
    # a bare "real < 0" ignores the margin of core.numerics.stability; the Nyquist search
    # (margins) tests a real part that is not a pole's, the compiled root-locus loop
    # and the exported script cannot call the engine
    allowed = {
        "core/numerics/stability.py",
        "core/output_feedback/margins.py",
        "core/numerics/root_locus_lqr.py",
        "core/exports/python.py",
    }
    assert _hits(r"\.real\s*<\s*0", allowed) == []


def test_one_generation_loop() -> None:
    # core.optimisation.generations.GenerationLoop is the one loop of every optimiser:
    # drive() runs it in core, the service's job runner awaits its generations
    assert _hits(r"for\s+\w+\s+in\s+range\(\s*\w*\.?generations", set()) == []
    runner = (ROOT / "app" / "runner.py").read_text()
    assert "GenerationLoop(" in runner
    assert "while reason is None" not in runner and "elapsed > " not in runner


def test_controller_kinds_are_listed_in_one_place() -> None:
    from core.design.kinds import CONTROLLER_KINDS

    labels = [k.label for k in CONTROLLER_KINDS]
    assert len(set(labels)) == len(labels)
    # no other module of core spells a kind's label as a string of its own
    allowed = {
        "core/design/kinds.py",
        "core/design/feasibility.py",  # a docstring
        "core/optimisation/ga/config.py",  # a docstring
        "core/studies/paper_tables.py",  # the paper's row names, printed beside ours
    }
    hits = _hits(r"[\"']GA-LQR[\"']", allowed)
    assert hits == []


def test_the_dashboard_writes_no_kind_label_or_colour_of_its_own() -> None:
    # the page reads them from GET /api/controller-kinds (tests/browser/test_controller_kinds.py)
    from core.design.kinds import CONTROLLER_KINDS

    for path in sorted((ROOT / "static" / "js").rglob("*.js")):
        code = "\n".join(
            ln for ln in path.read_text().splitlines() if not ln.lstrip().startswith(("*", "//"))
        )
        for k in CONTROLLER_KINDS:
            assert f'"{k.label}"' not in code, (path.name, k.label)
            assert f'{k.key}: "#' not in code, (path.name, k.key)


def test_each_home_of_the_table_holds_its_concept() -> None:
    # ARCHITECTURE.md "One concept, one place": every home named there exists
    import importlib

    homes = {
        "core.models.vehicles": "VEHICLES",
        "core.simulation.metric_registry": "METRICS",
        "core.design.controllers": "design_controller",
        "core.models.loop": "closed_loop_matrix",
        "core.numerics.stability": "is_stable",
        "core.simulation.scenario": "Scenario",
        "core.engine": "SimulationSpec",
        "core.design.kinds": "CONTROLLER_KINDS",
        "app.kinds": "KINDS",
        "core.design.spec_check": "SPEC_METRICS",
        "core.design.feasibility": "assess",
        "core.models.model": "modes",
        "core.optimisation.pareto.config": "OBJECTIVES",
        "core.optimisation.generations": "GenerationLoop",
        "core.simulation.comfort": "wk_cascade",
        "core.base.memo": "LRU",
    }
    for module, name in homes.items():
        assert hasattr(importlib.import_module(module), name), (module, name)
    table = (ROOT / "ARCHITECTURE.md").read_text()
    for module, name in homes.items():
        assert f"`{module.replace('.', '/')}.py`" in table and name in table, (module, name)


def test_a_metric_is_defined_only_in_the_registry() -> None:
    assert _hits(r"MetricInfo\(", {"core/simulation/metric_registry.py"}) == []


def test_only_vehicles_js_names_a_vehicle_in_the_browser() -> None:
    for path in sorted((ROOT / "static" / "js").rglob("*.js")):
        if path.name == "vehicles.js":
            continue
        code = "\n".join(
            ln for ln in path.read_text().splitlines() if not ln.lstrip().startswith(("*", "//"))
        )
        assert '"quarter-car"' not in code and '"half-car"' not in code, path.name
