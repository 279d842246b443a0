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


#: FMUSystem's members beyond the system protocol (``pysweep.dynamics``): an FMU's description and
#: file, reads and writes of its variables by name, the input derivatives. Checked on receivers named
#: like a system (``system.read``, ``self.system.write``; ``file.read`` is a file's)
FMU_SYSTEM_MEMBERS = {"model_description", "read", "write", "write_input_slopes", "input_slope_mode", "file"}
#: uses of them outside the FMI layer, each with why it is not the System protocol's business
FMU_SYSTEM_MEMBERS_LEFT: dict[str, str] = {
    "pysweep.app.simulate": "app: `pysweep simulate` is a run of an FMU (or an SSP) as such: it reads named "
                            "outputs (system.read) and records the file's identity (system.file)",
    "pysweep.timedomain.inputs": "timedomain: the input driver of `simulate --input` drives inputs, which only "
                                 "FMU-backed systems have (FMUSystem and the composed system implement write, "
                                 "input_slope_mode; FMUSystem write_input_slopes); a System has parameters, not inputs",
    "pysweep.timedomain.variational": "timedomain: the compiled variational kernel is generated from the FMU's own "
                                      "sources and keyed by its hash (system.file.sha256); a system without a file "
                                      "takes the twin-run path",
}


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


def _system_members(source: str) -> set[str]:
    """FMU_SYSTEM_MEMBERS used in ``source``: ``model_description`` anywhere, the others on a
    receiver whose name ends in "system"."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr in FMU_SYSTEM_MEMBERS:
            receiver = ast.unparse(node.value).rsplit(".", 1)[-1].lower()
            if node.attr == "model_description" or receiver.endswith("system"):
                out.add(node.attr)
    return out


def test_the_member_check_sees_system_members_only():
    src = "def f(system, fh, self):\n    system.read(['x']); self.system.write(n, u); fh.read(); fh.write('')\n" \
          "    return twins.system.file.sha256, fmu.model_description\n"
    assert _system_members(src) == {"read", "write", "file", "model_description"}
    assert _system_members("def f(fh):\n    return fh.read(), fh.write('x'), exc.file\n") == set()


def test_no_fmi_call_or_handle_outside_the_fmi_layer():
    """The toolchain is checked too (it may import fmpy, to validate what it built, but it opens
    no instance)."""
    offenders, members = {}, {}
    for path in PACKAGE.rglob("*.py"):
        name = _module_name(path)
        if _inside(name, ("pysweep.fmi",)):
            continue
        private = sorted(m for m in _imports(path) if _inside(m, FMI_PRIVATE_MODULES))
        handles = sorted(_names(path) & FMI_HANDLES)
        if private or handles:
            offenders[name] = private + handles
        used = _system_members(path.read_text())
        if used:
            members[name] = sorted(used)
    assert not offenders, f"FMI calls or handles outside pysweep.fmi: {offenders}"
    new = {m: v for m, v in members.items() if m not in FMU_SYSTEM_MEMBERS_LEFT}
    assert not new, f"FMUSystem-only members outside pysweep.fmi (use the system protocol): {new}"
    assert set(FMU_SYSTEM_MEMBERS_LEFT) <= set(members), \
        f"no longer used, drop from FMU_SYSTEM_MEMBERS_LEFT: {set(FMU_SYSTEM_MEMBERS_LEFT) - set(members)}"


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
#: the paper's model form (``pysweep.app.defaults.MODEL``, the scaled model): no default either
PAPER_FORMS = {"nondimensional"}
#: defaults below the application that still name them, each with its owner and what to do
PAPER_DEFAULTS_LEFT: dict[str, str] = {
    "pysweep.plots.style.<module>": "plots: the wording of unit '1' in axis labels, '(nondimensional)' (SCALED), "
                                    "a kind of units, not the model's name",
    "pysweep.plots.style.physical_quantity": "plots: which of Table 1's scales (ω = Ω ω_1, x = y x_0) fits a quantity "
                                             "of the paper's scaled model; used only where the caller asks for the "
                                             "physical axes (physical=True: the paper and the CLI's shipped models)",
    "pysweep.charts.refine.<module>": "charts: SWEEP_KEYS lists the sweep functions' own keyword omega= (the "
                                      "forcing frequency's value, of any model), not a parameter name",
    "pysweep.charts.lyapunov_chart._check_grid": "charts: the chart's axes are named F and Omega (its dataset's "
                                                 "dimensions), whatever the model's names",
    "pysweep.charts.lyapunov_chart._column_dataset": "charts: the same dimension names F and Omega",
}


def _strings(node):
    """The string constants of ``node``: a constant, or the items of a tuple/list/set of constants."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
    return []


def _owners(tree):
    """(name of the innermost function or class, or "<module>", node) of every node of ``tree``."""
    stack = [("<module>", tree)]
    while stack:
        owner, node = stack.pop()
        yield owner, node
        inner = node.name if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) else owner
        stack.extend((inner, child) for child in ast.iter_child_nodes(node))


def _defaults(tree):
    """(owner, the name defaulted or compared, the string) of every string constant in ``tree`` that
    stands for a default or a guess: an argument default, a class field's default, an ``x or "..."``
    fallback, a ``.get(key, "...")`` fallback, an argparse ``default=``, a plain assignment
    (``name = "..."`` or a tuple of strings), and a comparison (``x == "..."``, ``x in ("...", ...)``)."""
    for owner, node in _owners(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = [*zip(pos[len(pos) - len(a.defaults):], a.defaults), *zip(a.kwonlyargs, a.kw_defaults)]
            yield from ((node.name, arg.arg, v) for arg, d in pairs if d is not None for v in _strings(d))
        elif isinstance(node, ast.BoolOp) and isinstance(node.op, ast.Or):
            yield from ((owner, ast.unparse(node.values[0]), v) for d in node.values[1:] for v in _strings(d))
        elif isinstance(node, ast.Call):
            if isinstance(node.func, ast.Attribute) and node.func.attr in ("get", "pop", "setdefault") \
                    and len(node.args) >= 2:
                yield from ((owner, ast.unparse(node.args[0]), v) for v in _strings(node.args[1]))
            yield from ((owner, f"{k.arg}=", v) for k in node.keywords if k.arg == "default"
                        for v in _strings(k.value))
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            yield from ((owner, ast.unparse(t), v) for t in targets for v in _strings(node.value))
        elif isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            named = next((ast.unparse(s) for s in sides if not _strings(s)), "?")
            yield from ((owner, named, v) for s in sides for v in _strings(s))


def _paper_defaults(source: str, shipped) -> list[str]:
    """The defaults and guesses of ``source`` that name the paper's model, form or forcing names."""
    return [f"{owner}: {name} -> {value!r}" for owner, name, value in _defaults(ast.parse(source))
            if (value in shipped and "model" in name.lower()) or value in PAPER_NAMES | PAPER_FORMS]


#: one synthetic line per pattern the check must see
_SYNTHETIC = {
    "argument default": "def f(x='F'):\n    pass\n",
    "keyword default": "def f(*, form='nondimensional'):\n    pass\n",
    "class field": "class C:\n    name: str = 'Omega'\n",
    "or fallback": "def f(x):\n    return x or 'omega'\n",
    "get fallback": "def f(s):\n    return s.get('parameter', 'F')\n",
    "comparison": "def f(name):\n    return name == 'Omega'\n",
    "membership": "def f(name):\n    return name in ('Omega', 'omega')\n",
    "argparse default": "def f(p):\n    p.add_argument('--x', default='F')\n",
    "plain assignment": "KIND = 'nondimensional'\n",
    "tuple assignment": "NAMES = ('Omega', 'w')\n",
    "model default": "def build(model='duffing'):\n    pass\n",
}


@pytest.mark.parametrize("pattern", sorted(_SYNTHETIC))
def test_the_paper_default_check_sees_each_pattern(pattern):
    assert _paper_defaults(_SYNTHETIC[pattern], {"duffing"}), f"{pattern} not seen: {_SYNTHETIC[pattern]!r}"


def test_the_paper_default_check_passes_generic_code():
    generic = ("def f(x, name=None, kind='auto'):\n    v = x or 'w'\n    return name == 'w' and x.get('k', 'v')\n"
               "MODEL_DOC = 'a model'\n")
    assert _paper_defaults(generic, {"duffing"}) == []


def test_no_paper_default_below_the_application():
    """The library takes the model and the forcing names from its arguments or from the model's own
    declarations; only ``pysweep.app`` (``pysweep.app.defaults``) and the command line fall back to
    the paper's model and names, or compare with them."""
    from pysweep.layers import LAYERS, layer_of
    from pysweep.toolchain import MODELS

    app = next(i for i, (floor, _, _) in enumerate(LAYERS) if floor == "app")
    shipped = set(MODELS) | {name for _, name in MODELS.values()}
    found = {}
    for path in PACKAGE.rglob("*.py"):
        module = _module_name(path)
        if layer_of(module) is None or layer_of(module) >= app:
            continue
        for hit in _paper_defaults(path.read_text(), shipped):
            owner, _, what = hit.partition(": ")
            found.setdefault(f"{module}.{owner}", []).append(what)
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
