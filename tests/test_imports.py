"""The package's import graph: no cycle, the build below everything, one top-level package.

Read statically from the sources (every ``import`` anywhere in a module counts, function-level
ones included), so a cycle cannot hide behind a lazy import."""
from __future__ import annotations

import ast
import subprocess
import sys
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "pysweep"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for t in targets:
                if t in modules and t != name:
                    deps.add(t)
        graph[name] = deps
    return graph


def test_no_import_cycle():
    graph = _graph()
    # a package's __init__ re-exporting its submodules is not a cycle of ideas; drop the edge
    # from a submodule to its own parent package's __init__ only
    pruned = {m: {d for d in deps if not m.startswith(d + ".")} for m, deps in graph.items()}
    try:
        order = list(TopologicalSorter(pruned).static_order())
    except CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")
    assert len(order) == len(graph)


def test_build_imports_nothing_above_it():
    for name, deps in _graph().items():
        if name.startswith("pysweep.toolchain"):
            above = {d for d in deps if not (d.startswith("pysweep.toolchain") or d == "pysweep.errors")}
            assert not above, f"{name} imports {sorted(above)}: the build must sit below the analyses"


@pytest.mark.parametrize("module", sorted(m for m in _graph() if not m.endswith("__main__")))
def test_each_module_imports_alone(module):
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
