"""The engine's layering, checked on the real import graph (grimp, as import-linter reads it).

References: the contracts in pyproject.toml ``[tool.importlinter]`` and the
layer table of ARCHITECTURE.md. Each check is also shown failing on a
deliberate violation, so that it cannot pass vacuously.
"""

from __future__ import annotations

import ast
import collections
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _layers() -> list[list[str]]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layered,) = [c for c in cfg["contracts"] if c["type"] == "layers"]
    return [[f"core.{p.strip()}" for p in layer.split("|")] for layer in layered["layers"]]


def _graph(root: Path = ROOT) -> grimp.ImportGraph:
    sys.path.insert(0, str(root))
    try:
        return grimp.build_graph("core", cache_dir=None)
    finally:
        sys.path.remove(str(root))


def _adjacency(graph: grimp.ImportGraph) -> dict[str, set[str]]:
    return {
        m: {i for i in graph.find_modules_directly_imported_by(m) if i.startswith("core")}
        for m in graph.modules
        if m.startswith("core")
    }


def cycles(adj: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in adj.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for m in sorted(adj):
        if m not in index:
            visit(m)
    return out


def upward(adj: dict[str, set[str]], layers: list[list[str]]) -> list[tuple[str, str]]:
    """Imports from a layer to one above it or beside it (``a | b`` siblings are independent)."""
    rank = {p: len(layers) - i for i, layer in enumerate(layers) for p in layer}

    def top(m: str) -> str | None:
        parts = m.split(".")
        return ".".join(parts[:2]) if len(parts) > 1 else None

    bad = []
    for m, deps in adj.items():
        lm = top(m)
        for d in deps:
            ld = top(d)
            if lm and ld and lm != ld and rank[ld] >= rank[lm]:
                bad.append((m, d))
    return sorted(bad)


def test_core_has_no_cycle_and_no_upward_import() -> None:
    adj = _adjacency(_graph())
    assert cycles(adj) == []
    assert upward(adj, _layers()) == []


def test_the_checks_fail_on_a_deliberate_cycle_and_upward_import() -> None:
    graph = _graph()
    graph.add_import(importer="core.base.errors", imported="core.engine")  # upward
    graph.add_import(importer="core.models.params", imported="core.models.vehicles")  # cycle
    adj = _adjacency(graph)
    assert ("core.base.errors", "core.engine") in upward(adj, _layers())
    assert any({"core.models.params", "core.models.vehicles"} <= set(c) for c in cycles(adj))


def test_every_core_module_is_in_a_layer_and_few_stand_alone() -> None:
    # the bound: at most 12 top-level modules outside the packages
    loose = [p.stem for p in (ROOT / "core").glob("*.py") if p.stem != "__init__"]
    assert len(loose) <= 12, loose
    layered = {p.removeprefix("core.") for layer in _layers() for p in layer}
    packages = {p.name for p in (ROOT / "core").iterdir() if (p / "__init__.py").exists()}
    assert packages | set(loose) == layered


def test_no_two_public_functions_or_classes_of_core_share_a_name() -> None:
    homes: dict[str, list[str]] = collections.defaultdict(list)
    for path in sorted((ROOT / "core").rglob("*.py")):
        if path.name == "__init__.py":
            continue
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("_"):
                homes[node.name].append(str(path.relative_to(ROOT)))
    assert {n: h for n, h in homes.items() if len(h) > 1} == {}


def _lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run(
        [str(exe), "--config", str(root / "pyproject.toml"), "--no-cache"],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
    )


def test_import_linter_keeps_the_contracts() -> None:
    run = _lint_imports(ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.count("KEPT") == 4


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        ("core/base/errors.py", "import core.engine", "core is layered: no upward import"),
        (
            "core/models/params.py",
            "import core.models.vehicles",
            "no cycle between the modules of any package of core",
        ),
        ("app/cli.py", "import core.models.vehicles", "app imports core only through each"),
        ("core/models/model.py", "import fastapi", "core does no I/O"),
    ],
)
def test_import_linter_breaks_on_a_deliberate_violation(
    tmp_path: Path, module: str, line: str, contract: str
) -> None:
    for part in ("core", "app"):
        shutil.copytree(ROOT / part, tmp_path / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    target = tmp_path / module
    target.write_text(target.read_text() + f"\n{line}  # deliberate\n")
    run = _lint_imports(tmp_path)
    assert run.returncode != 0
    broken = run.stdout.split("Broken contracts", 1)[1]
    assert contract in broken, run.stdout


def test_the_contributing_guide_lists_every_module_of_each_package() -> None:
    # docs/contributing.md "Layout": a newcomer finds where a thing goes from that table
    import re

    rows = {
        m.group(1): set(re.findall(r"`(\w+)`", m.group(2)))
        for m in re.finditer(
            r"^\| \[`(core\.\w+)`\]\([^)]*\) \| (.*) \|$",
            (ROOT / "docs" / "contributing.md").read_text(),
            re.M,
        )
    }
    for pkg, listed in rows.items():
        folder = ROOT / pkg.replace(".", "/")
        modules = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
        subpackages = {p.name for p in folder.iterdir() if (p / "__init__.py").exists()}
        assert modules | subpackages == listed - {"core"}, pkg
    assert len(rows) >= 9
