"""The package's import graph: no circle, every arrow pointing down the layers of docs/design.md.

The graph is read with ``ast`` from the sources, every import counted: at the top of a
module, inside functions (the late imports) and under ``if TYPE_CHECKING:``. A worker
process is checked in a subprocess: it must not load what it never needs.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("orchestrator",)
"""The packages whose import graphs must be free of circles (each on its own, and all together)."""

# docs/design.md, "The orchestrator's layers": lowest first. A module may import its own layer
# and the layers below it, never one above; orchestrator.results.schema is a leaf that the study
# layer may import (prepare recognises a results folder by its manifest's name before anything
# is written), so it imports the base layer and the leaf writer results.atomic only.
LAYERS = (
    ("base", ("orchestrator.errors", "orchestrator.tables", "orchestrator.paths")),
    ("system", ("orchestrator.system", "orchestrator.systems")),
    ("engine", ("orchestrator.engine",)),
    ("study", ("orchestrator.study",)),
    ("results", ("orchestrator.results",)),
    ("run", ("orchestrator.run",)),
    ("front", ("orchestrator.api", "orchestrator.cli", "orchestrator")),
)
EXCEPTIONS = {("study", "orchestrator.results.schema")}
LEAVES = {"orchestrator.results.schema": {"orchestrator.results.atomic"}, "orchestrator.results.atomic": set()}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(packages: tuple[str, ...]) -> dict[str, set[str]]:
    """Module -> the modules of ``packages`` it imports (anywhere in its body)."""
    modules = {_module_name(p): p for package in packages for p in (ROOT / package).rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node)
                # "from . import executors" imports a module; "from .x import name" a name of x.
                names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base for alias in node.names]
            else:
                continue
            for name in names:
                while name and name not in modules:  # "import a.b.c" of a name inside a module: that module
                    name = name.rpartition(".")[0]
                if name and name != module:
                    targets.add(name)
        graph[module] = targets
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state and (found := visit(target)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return None


def _layer(module: str) -> int:
    best = None
    for rank, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[1]:
                    best = (rank, len(prefix))
    assert best is not None, f"{module} is in no layer of LAYERS; expected every module in one (docs/design.md)"
    return best[0]


def test_find_cycle_names_a_circle_and_accepts_a_tree() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_import_graph_counts_late_and_type_checking_imports() -> None:
    graph = import_graph(("orchestrator",))
    assert "orchestrator.run.executors" in graph["orchestrator.run.session"]  # imported inside open_session
    assert "orchestrator.study.sweep" in graph["orchestrator.run.worker"]  # under TYPE_CHECKING only


@pytest.mark.parametrize("packages", [*((p,) for p in PACKAGES), PACKAGES])
def test_no_import_circle(packages: tuple[str, ...]) -> None:
    cycle = find_cycle(import_graph(packages))
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_every_import_points_down_the_layers() -> None:
    wrong = []
    for module, targets in import_graph(("orchestrator",)).items():
        rank = _layer(module)
        for target in targets:
            if target == "orchestrator" and module != "orchestrator":
                wrong.append(f"{module} -> {target} (the package's __init__ imports every layer)")
            elif _layer(target) > rank and (LAYERS[rank][0], target) not in EXCEPTIONS:
                wrong.append(f"{module} ({LAYERS[rank][0]}) -> {target} ({LAYERS[_layer(target)][0]})")
    assert not wrong, "imports pointing up the layers:\n" + "\n".join(sorted(wrong))


def test_the_leaves_a_lower_layer_may_import_import_only_the_base() -> None:
    graph = import_graph(("orchestrator",))
    for leaf, allowed in LEAVES.items():
        beyond = {t for t in graph[leaf] if _layer(t) != 0 and t not in allowed}
        assert not beyond, f"{leaf} imports {sorted(beyond)}; expected only the base layer and {sorted(allowed)}"


def test_a_worker_process_loads_no_builder_no_pythonfmu_and_no_analysis_stack() -> None:
    heavy = ("pythonfmu", "pythonfmu3", "fmus", "controllers", "pandas", "pyarrow", "dask", "distributed", "scipy",
             "matplotlib")
    probe = ("import sys; import orchestrator.run.worker; "
             f"print(sorted(m for m in sys.modules if m.partition('.')[0] in {heavy!r}))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout == "[]\n", f"a worker process imports {done.stdout.strip()}; expected none of {heavy}"
