"""The architecture's rules, checked on the sources (statically: every import anywhere in a module
counts, function-level ones included).

- fmpy is imported only by the FMI access layer (``pysweep.fmi``) and by the build
  (``pysweep.toolchain``, which sits below it: FMI headers, the XSD validation of a built FMU and the
  export's reference result by FMPy as an independent importer).
- no FMI call or handle outside the FMI layer: no other module imports its instances, native
  loops or integrator, or touches an instance's functions, component or compiled-loop hooks.
- the paper's vocabulary lives in the application: no module below ``pysweep.app`` defaults a model
  to a shipped model, or anything to the paper's forcing names (Omega, omega, F).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "pysweep"

#: the packages that may import fmpy (see the module docstring)
FMPY_IMPORTERS = ("pysweep.fmi", "pysweep.toolchain")


def _module_name(path: Path) -> str:
    from pysweep.layers import module_name

    return module_name(path)


def _imports(path: Path) -> set[str]:
    from pysweep.layers import imports_of

    return imports_of(path)


def _inside(module: str, packages) -> bool:
    return any(module == p or module.startswith(p + ".") for p in packages)


def test_fmpy_only_in_the_fmi_layer_and_the_build():
    offenders = {}
    for path in PACKAGE.rglob("*.py"):
        name = _module_name(path)
        uses = sorted(m for m in _imports(path) if m == "fmpy" or m.startswith("fmpy."))
        if uses and not _inside(name, FMPY_IMPORTERS):
            offenders[name] = uses
    assert not offenders, f"fmpy imported outside {FMPY_IMPORTERS}: {offenders}"


#: the FMI layer's private modules and the names of FMI calls and handles (instances' raw functions,
#: the component, the compiled loops' hooks)
FMI_PRIVATE_MODULES = ("pysweep.fmi.instance", "pysweep.fmi.native", "pysweep.fmi.integrate", "pysweep.fmi.ensemble")
FMI_HANDLES = {"open_instance", "FMI2Instance", "FMI3Instance", "MEIntegrator", "raw_do_step", "raw_get_reals",
               "raw_me", "raw_reinit_step_read", "reinit_handles", "_reinit_handles", "native_done", "_native_done",
               "run_many", "get_reals", "set_reals", "do_step", "directional_derivative", "record_loop",
               "runs_loop", "twin_loop", "_inst", "_TwinBlocks"}


def _names(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute):
            out.add(node.attr)
        elif isinstance(node, ast.Name):
            out.add(node.id)
        elif isinstance(node, ast.ImportFrom):
            out |= {a.name for a in node.names}
    return out


def test_no_fmi_call_or_handle_outside_the_fmi_layer():
    offenders = {}
    for path in PACKAGE.rglob("*.py"):
        name = _module_name(path)
        if _inside(name, ("pysweep.fmi", "pysweep.toolchain")):
            continue
        private = sorted(m for m in _imports(path) if _inside(m, FMI_PRIVATE_MODULES))
        handles = sorted(_names(path) & FMI_HANDLES)
        if private or handles:
            offenders[name] = private + handles
    assert not offenders, f"FMI calls or handles outside pysweep.fmi: {offenders}"


def test_fmu_functions_take_an_fmi3_model_exchange_fmu():
    """One description rule: the HBM's FMU functions accept FMI 3.0 as FMUModelFunctions does."""
    import numpy as np

    from pysweep.equations.modelfunctions import fmu_functions
    from pysweep.toolchain import build_fmu

    f2, f3 = (fmu_functions(build_fmu("duffing", fmi_version=v).path) for v in (2, 3))
    try:
        p = f2.parameter_vector({"F": 0.7})
        x = np.array([0.3, -0.2])
        assert f3.state_names == f2.state_names and f3.parameter_names == f2.parameter_names
        assert np.array_equal(f3.rhs(0.4, x, p), f2.rhs(0.4, x, p))
    finally:
        f2.close()
        f3.close()


# --- layers, function size, one status convention, the picture -----------------------------------

def test_every_module_is_on_a_floor_and_imports_nothing_above_it():
    from pysweep.layers import LAYERS, PUBLIC_API, import_graph, layer_of

    graph = import_graph()
    unplaced = sorted(m for m in graph if m != PUBLIC_API and layer_of(m) is None)
    assert not unplaced, f"modules on no floor of pysweep.layers.LAYERS: {unplaced}"
    up = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {d} ({LAYERS[layer_of(d)][0]})"
          for m, deps in sorted(graph.items()) for d in sorted(deps)
          if m != PUBLIC_API and d != PUBLIC_API and layer_of(d) > layer_of(m)]
    assert not up, "imports up a floor:\n" + "\n".join(up)



def _cycles(graph):
    """The import cycles of ``graph`` (strongly connected components of more than one module), by
    Tarjan's algorithm, iteratively."""
    index, low, on, stack, out = {}, {}, set(), [], []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_modules():
    """Also within a floor (``from pysweep.plots import style`` names the module style, not the
    package's __init__; ``from pysweep.fmi import FMUFile`` names the __init__)."""
    from pysweep.layers import import_graph

    assert not _cycles(import_graph()), _cycles(import_graph())


#: the paper's forcing names: no default below the application layer may be one of them
PAPER_NAMES = {"Omega", "omega", "F"}
#: defaults below the application that still name them, each with its owner and what to do
PAPER_DEFAULTS_LEFT: dict[str, str] = {
    "pysweep.plots.timedomain._omega_of": "plots: a result without settings['omega_name'] (an older store) is "
                                          "titled with its 'Omega' parameter; drop the guess once stores carry the name",
}


def _defaults(tree):
    """(function or class, the name defaulted, its default) of every string constant given as an
    argument default, a dataclass field's default or an ``x or "..."`` fallback in ``tree``."""
    for owner in ast.walk(tree):
        if isinstance(owner, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = owner.args
            pos = a.posonlyargs + a.args
            pairs = [*zip(pos[len(pos) - len(a.defaults):], a.defaults), *zip(a.kwonlyargs, a.kw_defaults)]
            yield from ((owner.name, arg.arg, d.value) for arg, d in pairs if isinstance(d, ast.Constant))
        elif isinstance(owner, ast.ClassDef):
            yield from ((owner.name, ast.unparse(f.target), f.value.value) for f in owner.body
                        if isinstance(f, ast.AnnAssign) and isinstance(f.value, ast.Constant))
        if isinstance(owner, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(owner):
                if isinstance(node, ast.BoolOp) and isinstance(node.op, ast.Or):
                    yield from ((owner.name, ast.unparse(node.values[0]), v.value) for v in node.values[1:]
                                if isinstance(v, ast.Constant))


def test_no_paper_default_below_the_application():
    """The library takes the model and the forcing names from its arguments or from the model's own
    declarations; only ``pysweep.app`` (``pysweep.app.defaults``) and the command line fall back to
    the paper's model and names."""
    from pysweep.layers import LAYERS, layer_of
    from pysweep.toolchain import MODELS

    app = next(i for i, (floor, _, _) in enumerate(LAYERS) if floor == "app")
    shipped = set(MODELS) | {name for _, name in MODELS.values()}
    found = {}
    for path in PACKAGE.rglob("*.py"):
        module = _module_name(path)
        if layer_of(module) is None or layer_of(module) >= app:
            continue
        for owner, name, value in _defaults(ast.parse(path.read_text())):
            if (value in shipped and "model" in name.lower()) or value in PAPER_NAMES:
                found.setdefault(f"{module}.{owner}", []).append(f"{name} -> {value!r}")
    new = {k: v for k, v in found.items() if k not in PAPER_DEFAULTS_LEFT}
    assert not new, f"the paper's model or names as defaults below pysweep.app (move them to pysweep.app.defaults): {new}"
    assert set(PAPER_DEFAULTS_LEFT) <= set(found), \
        f"no longer defaulted, drop from PAPER_DEFAULTS_LEFT: {set(PAPER_DEFAULTS_LEFT) - set(found)}"


def test_the_library_builds_no_default_model():
    from pysweep.errors import InputError
    from pysweep.toolchain import build_fmu, resolve_model

    for call in (lambda: build_fmu(), lambda: resolve_model(None), lambda: build_fmu(model="")):
        with pytest.raises(InputError, match="no model given"):
            call()


#: functions over the caps, each with its owner and what to do (none of pysweep's own analyses)
MAX_LINES, MAX_PARAMETERS = 120, 16
OVER_THE_CAPS: dict[str, str] = {}


def _functions():
    for path in PACKAGE.rglob("*.py"):
        module = _module_name(path)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
                if a.args and a.args[0].arg in ("self", "cls"):
                    n -= 1
                yield f"{module}.{node.name}", node.end_lineno - node.lineno + 1, n


def test_no_function_over_120_lines_or_16_parameters():
    over = {name: (lines, n) for name, lines, n in _functions()
            if (lines > MAX_LINES or n > MAX_PARAMETERS) and name not in OVER_THE_CAPS}
    assert not over, f"functions over {MAX_LINES} lines or {MAX_PARAMETERS} parameters (lines, parameters): {over}"
    named = {name for name, lines, n in _functions() if lines > MAX_LINES or n > MAX_PARAMETERS}
    assert set(OVER_THE_CAPS) <= named, f"no longer over the caps, drop from OVER_THE_CAPS: {set(OVER_THE_CAPS) - named}"


def _result_types():
    """(module.Class, {member: annotation or "property"}) of every dataclass with a success, status
    or message member."""
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ClassDef) or not any(
                    (isinstance(d, ast.Call) and getattr(d.func, "id", None) == "dataclass")
                    or getattr(d, "id", None) == "dataclass" for d in node.decorator_list):
                continue
            members = {}
            for item in node.body:
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    members[item.target.id] = ast.unparse(item.annotation)
                elif isinstance(item, ast.FunctionDef) and any(getattr(d, "id", None) == "property"
                                                               for d in item.decorator_list):
                    members[item.name] = "property"
            if {"success", "status", "message"} & set(members):
                yield f"{_module_name(path)}.{node.name}", members


def test_one_status_convention():
    """Every result type carries success (bool), status (int) and message (str), scipy's way."""
    bad = {}
    for name, members in _result_types():
        missing = [m for m in ("success", "status", "message") if m not in members]
        wrong = {m: members[m] for m, want in (("success", "bool"), ("status", "int"), ("message", "str"))
                 if m in members and members[m] not in (want, "property")}
        if missing or wrong:
            bad[name] = {"missing": missing, "wrong type": wrong}
    assert not bad, f"result types off the convention: {bad}"
    assert len(list(_result_types())) >= 15


def test_status_is_never_compared_with_a_string():
    from pysweep.results import Status

    with pytest.raises(TypeError, match="is an int"):
        _ = Status.OK == "ok"
    with pytest.raises(TypeError):
        _ = Status.FAILED != "failed"
    assert Status.OK == 0 and f"{Status.NOT_RUN}" == "not run" and Status.of("unconverged") is Status.UNCONVERGED


def test_readme_shows_the_current_picture_of_the_layers():
    from pysweep.layers import mermaid

    readme = (PACKAGE.parent / "README.md").read_text()
    blocks = re.findall(r"^```mermaid\n(.*?)^```$", readme, flags=re.S | re.M)
    assert len(blocks) == 1 and blocks[0] == mermaid() + "\n", (
        "README's architecture picture is out of date (or its fences are broken): replace it with the output "
        "of `python -m pysweep.layers`")
    assert readme.count("```") % 2 == 0, "README has an unbalanced code fence"
