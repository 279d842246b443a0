"""The package's layers, as data in one place, and its import graph read from the sources.

``LAYERS`` lists the floors from the bottom up, each with the modules (dotted prefixes) on it.
Data flows one way: a module imports only modules on its own floor or below
(``tests/test_architecture.py`` checks it, statically: every import anywhere in a module counts,
function-level ones included). ``python -m pysweep.layers`` prints the picture of the floors and
of the imports between them (Mermaid) that README's architecture section shows; a test keeps it
up to date.
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent

#: (floor, what it holds, module prefixes), from the bottom up
LAYERS: tuple = (
    ("base", "one exception family, versions, provenance", ("pysweep.errors", "pysweep._version",
                                                            "pysweep.provenance")),
    ("toolchain", ".mo -> FMU and the run-time C compile cache (below everything it serves)",
     ("pysweep.toolchain",)),
    ("dynamics", "the system interface: System, Ensemble, Forced", ("pysweep.dynamics",)),
    ("fmi", "the FMI access layer: the only importer of fmpy, FMUSystem and its compiled loops",
     ("pysweep.fmi",)),
    ("results", "result types, one status convention, units and names", ("pysweep.metadata", "pysweep.results")),
    ("equations", "the model's equations as functions (generated, an FMU's ME, a composed system's)",
     ("pysweep.equations",)),
    ("runner", "work items on local processes or Dask, the column store", ("pysweep.runner",)),
    ("timedomain", "sweeps, sampling, periodicity, Lyapunov spectra, input signals", ("pysweep.timedomain",)),
    ("hbm", "harmonic balance, continuation, Floquet", ("pysweep.hbm",)),
    ("charts", "Lyapunov charts, the Floquet stability chart, events located by refinement", ("pysweep.charts",)),
    ("plots", "figures", ("pysweep.plots",)),
    ("app", "the application: defaults, studies, exposure, design, paper, report, simulate",
     ("pysweep.app", "pysweep.layers")),
    ("cli", "the command line: parsing only", ("pysweep.cli", "pysweep.__main__")),
)
PUBLIC_API = "pysweep"  # the package's __init__: lazy re-exports of every floor (imports nothing eagerly)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(path: Path, known: set[str] | frozenset = frozenset()) -> set[str]:
    """Every module a source file imports (absolute imports; function-level ones included). ``from
    P import a`` names the module P.a when it is one of ``known``, and P itself for any other name
    (a name P's __init__ defines)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            named = {f"{node.module}.{a.name}" for a in node.names}
            out |= named
            if not named <= known:
                out.add(node.module)
    return out


def import_graph() -> dict[str, set[str]]:
    """{module: the package's modules it imports}."""
    mods = modules()
    return {name: {t for t in imports_of(path, set(mods)) if t in mods and t != name} for name, path in mods.items()}


def layer_of(module: str) -> int | None:
    """The floor index of ``module`` (None for the package's __init__ and for a module no floor lists)."""
    best = None
    for i, (_, _, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if module == p or module.startswith(p + "."):
                if best is None or len(p) > best[1]:
                    best = (i, len(p))
    return None if best is None else best[0]


def layer_edges(graph: dict[str, set[str]] | None = None) -> dict[tuple[int, int], int]:
    """{(floor of the importer, floor of the imported): number of module imports} between floors."""
    graph = import_graph() if graph is None else graph
    out: dict[tuple[int, int], int] = {}
    for m, deps in graph.items():
        a = layer_of(m)
        for d in deps:
            b = layer_of(d)
            if a is not None and b is not None and a != b:
                out[(a, b)] = out.get((a, b), 0) + 1
    return out


def mermaid(graph: dict[str, set[str]] | None = None) -> str:
    """The floors (bottom up) and the imports between them, as a Mermaid flowchart: an arrow from
    a floor to each floor it imports, labelled with the number of module imports (the arrows to
    ``base``, which every floor imports, are left out)."""
    graph = import_graph() if graph is None else graph
    count = {i: 0 for i in range(len(LAYERS))}
    for m in graph:
        if layer_of(m) is not None:
            count[layer_of(m)] += 1
    lines = ["flowchart BT"]
    for i, (name, what, _) in enumerate(LAYERS):
        lines.append(f'  {name}["{name}: {what} ({count[i]} modules)"]')
    for (a, b), n in sorted(layer_edges(graph).items(), key=lambda e: (-e[0][0], -e[0][1])):
        if b == 0:
            continue
        lines.append(f"  {LAYERS[a][0]} -->|{n}| {LAYERS[b][0]}")
    return "\n".join(lines)


if __name__ == "__main__":
    print("```mermaid\n" + mermaid() + "\n```")
