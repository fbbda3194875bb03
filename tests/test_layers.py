"""The package's import graph: no circle, every arrow pointing down the layers of docs/design.md.

The graph is read with ``ast`` from the sources, every import counted: at the top of a
module, inside functions (the late imports) and under ``if TYPE_CHECKING:``. A worker
process is checked in a subprocess: it must not load what it never needs.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from imports import ROOT, find_cycle, import_graph

PACKAGES = ("orchestrator", "controllers", "fmus")
"""The packages whose import graphs must be free of circles (each on its own, and all together)."""

# docs/design.md, "The orchestrator's layers": lowest first. A module may import its own layer
# and the layers below it, never one above; orchestrator.results.schema is a leaf that the plan
# layer may import (prepare recognises a results folder by its manifest's name before anything
# is written), so it imports the base layer and the leaf writer results.atomic only.
LAYERS = (
    ("base", ("orchestrator.errors", "orchestrator.tables", "orchestrator.paths")),
    ("system", ("orchestrator.system",)),
    ("engine", ("orchestrator.engine",)),
    ("plan", ("orchestrator.plan",)),
    ("results", ("orchestrator.results",)),
    ("execution", ("orchestrator.execution",)),
    ("front", ("orchestrator.api", "orchestrator.cli", "orchestrator")),
)
EXCEPTIONS = {("plan", "orchestrator.results.schema")}
LEAVES = {"orchestrator.results.schema": {"orchestrator.results.atomic"}, "orchestrator.results.atomic": set()}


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
    assert "orchestrator.execution.executors" in graph["orchestrator.execution.session"]  # imported inside open_session
    assert "orchestrator.plan.sweep" in graph["orchestrator.execution.worker"]  # under TYPE_CHECKING only
    assert "fmus.slave" in import_graph(("fmus",))["fmus.fmi"]  # and in the FMU kit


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


WRAPPERS = ("fmus.fmi", "fmus.fmi3", "fmus.native.fmi3")
"""The FMU wrapper modules: pythonfmu's and pythonfmu3's registration kits, the FMI 3.0 twin's description writer."""


def test_the_builders_import_no_fmu_wrapper() -> None:
    # Issue 27 part 5: the build layer knows the FMU sources and the runtime, not one wrapper (late imports too).
    graph = import_graph(("fmus", "controllers"))
    for builder in ("fmus.build", "fmus.builder.scripts", "fmus.builder.archive", "fmus.builder.binary",
                    "fmus.native.build"):
        assert builder in graph, f"{builder} is not in the import graph: the list of builders is stale"
        reached, todo = set(), [builder]
        while todo:
            for target in graph.get(todo.pop(), ()):
                if target not in reached:
                    reached.add(target)
                    todo.append(target)
        assert not reached & set(WRAPPERS), f"{builder} imports {sorted(reached & set(WRAPPERS))}; expected no wrapper"


def test_a_worker_process_loads_no_builder_no_pythonfmu_and_no_analysis_stack() -> None:
    heavy = ("pythonfmu", "pythonfmu3", "fmus", "controllers", "pandas", "pyarrow", "dask", "distributed", "scipy",
             "matplotlib")
    probe = ("import sys; import orchestrator.execution.worker; "
             f"print(sorted(m for m in sys.modules if m.partition('.')[0] in {heavy!r}))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout == "[]\n", f"a worker process imports {done.stdout.strip()}; expected none of {heavy}"


@pytest.mark.parametrize(("received", "valid"), [
    ("thta0", ("theta0", "x0", "omega0", "v0", "theta")),
    ("alpha3", ("alpha1", "alpha2", "beta1", "alpha_bar")),
    ("zzz", ("theta0", "x0")),
])
def test_the_two_did_you_means_suggest_the_same_names(received: str, valid: tuple[str, ...]) -> None:
    """controllers and orchestrator may not import each other: each owns one did-you-mean, over the same difflib call."""
    import re

    from controllers.errors import closest
    from orchestrator.errors import unknown_name

    suggested = str(unknown_name("variable", received, valid))
    ours = re.findall(r"'([^']+)'", closest(received, valid))
    theirs = re.findall(r"'([^']+)'", suggested.split("did you mean", 1)[1]) if "did you mean" in suggested else []
    assert ours == theirs and (ours or received == "zzz")
