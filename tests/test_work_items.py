"""Work items are dataclasses and workers report failure one way (issue 24).

Every function the package submits to the runner (``pysweep.runner.execution``: ``run_columns``,
``call``, ``start``, ``submit``, ``submit_many``, and the optimiser's ``BatchEvaluator``, which
relays its task to ``run_columns``) is found in the source, imported and checked:

* its work item (first parameter) is annotated with a frozen, module-level dataclass (so it is
  picklable and typed), never a dict, tuple or list;
* it returns no dict carrying "status" or "message" (a failure comes back as a typed result with
  success/status/message; a store that keeps a dict converts at the edge, ``as_dict()``).

The same checker finds both violations in a synthetic module, so the test can fail."""
from __future__ import annotations

import ast
import dataclasses
import importlib
import sys
import types
import typing
from pathlib import Path

import pysweep

PACKAGE = Path(pysweep.__file__).parent
RUNNER = "pysweep.runner.execution"
#: the runner's entry points that send their first argument, a module-level function, to the executor
SUBMITTERS = {"run_columns", "call", "start", "submit", "submit_many"}
#: classes that relay their first argument (a task) to a submitter, as ``self.task``
RELAYS = {"BatchEvaluator": "pysweep.app.optimise"}
FAILURE_KEYS = {"status", "message"}
#: tasks the package is known to submit (the checker must find them all: it cannot pass vacuously)
KNOWN_TASKS = {"stability_block", "chart_onset_task", "evaluate_design", "verify_design", "_td_column",
               "_refine_jumps_task", "_refined_onset_task", "_phase_task", "render", "_frf", "chart_column",
               "point_spectrum", "bifurcation_task", "deferred_sweeps"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    return ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)


def _submitted(tree: ast.Module) -> list[tuple[int, ast.expr]]:
    """(line, first argument) of every call of a runner submitter (imported from the runner) or
    of a relay class."""
    imported = {alias.asname or alias.name for node in ast.walk(tree)
                if isinstance(node, ast.ImportFrom) and node.module == RUNNER
                for alias in node.names if alias.name in SUBMITTERS}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.args and (
                node.func.id in imported or node.func.id in RELAYS):
            found.append((node.lineno, node.args[0]))
    return found


def _is_relayed(tree: ast.Module, argument: ast.expr) -> bool:
    """``self.task`` inside a relay class."""
    if not (isinstance(argument, ast.Attribute) and isinstance(argument.value, ast.Name)
            and argument.value.id == "self" and argument.attr == "task"):
        return False
    return any(isinstance(c, ast.ClassDef) and c.name in RELAYS and any(n is argument for n in ast.walk(c))
               for c in ast.walk(tree))


def _item_problem(fn) -> str | None:
    """Why ``fn``'s work item is not a frozen module-level dataclass (None: it is)."""
    names = fn.__code__.co_varnames[:fn.__code__.co_argcount]
    if not names:
        return "takes no work item"
    hints = typing.get_type_hints(fn)
    if names[0] not in hints:
        return f"its work item {names[0]!r} is not annotated"
    hint = hints[names[0]]
    options = [a for a in typing.get_args(hint) if a is not type(None)] if isinstance(
        hint, types.UnionType) or typing.get_origin(hint) is typing.Union else [hint]
    for t in options:
        origin = typing.get_origin(t) or t
        if origin in (dict, tuple, list) or not (isinstance(t, type) and dataclasses.is_dataclass(t)):
            return f"its work item is a {t!r}, not a dataclass"
        if not t.__dataclass_params__.frozen:
            return f"its work item {t.__name__} is not frozen"
        if "<locals>" in t.__qualname__ or getattr(importlib.import_module(t.__module__), t.__name__, None) is not t:
            return f"its work item {t.__name__} is not module-level (not picklable)"
    return None


def _key(node: ast.expr) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _failure_dicts(fn_node: ast.FunctionDef) -> list[str]:
    """Where ``fn_node`` builds a dict carrying status/message or converts a result ``.as_dict()``."""
    found = []
    for node in ast.walk(fn_node):
        if isinstance(node, ast.Dict) and FAILURE_KEYS & {_key(k) for k in node.keys if k is not None}:
            found.append(f"line {node.lineno}: a dict literal with status/message")
        elif isinstance(node, ast.Call) and (
                (isinstance(node.func, ast.Name) and node.func.id == "dict")
                or (isinstance(node.func, ast.Attribute) and node.func.attr == "update")) and (
                FAILURE_KEYS & {k.arg for k in node.keywords}):
            found.append(f"line {node.lineno}: dict(...)/update(...) with status/message")
        elif isinstance(node, ast.Subscript) and isinstance(node.ctx, ast.Store) and _key(node.slice) in FAILURE_KEYS:
            found.append(f"line {node.lineno}: [{_key(node.slice)!r}] = ...")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "as_dict":
            found.append(f"line {node.lineno}: .as_dict() (a typed result is converted at the edge, not here)")
    return found


def check_source(source: str, module) -> tuple[set[str], dict[str, list[str]]]:
    """(names of the tasks submitted, {task or call site: problems}) of one module's source,
    ``module`` its imported namespace."""
    tree = ast.parse(source)
    defs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    tasks, problems = set(), {}
    for line, argument in _submitted(tree):
        if _is_relayed(tree, argument):
            continue
        if not (isinstance(argument, ast.Name) and callable(getattr(module, argument.id, None))):
            problems[f"{module.__name__}:{line}"] = [f"submits {ast.unparse(argument)}, not a module-level function"]
            continue
        fn = getattr(module, argument.id)
        tasks.add(fn.__name__)
        why = [w for w in [_item_problem(fn)] if w]
        fn_module = importlib.import_module(fn.__module__) if fn.__module__ != module.__name__ else None
        node = defs.get(fn.__name__) if fn_module is None else next(
            (n for n in ast.parse(Path(fn_module.__file__).read_text()).body
             if isinstance(n, ast.FunctionDef) and n.name == fn.__name__), None)
        if node is not None:
            why += _failure_dicts(node)
        returned = getattr(fn, "__annotations__", {}).get("return")
        if returned is dict or returned == "dict":
            why.append("returns a bare dict (a typed result with success/status/message, or dict[str, ResultType])")
        if why:
            problems[f"{fn.__module__}.{fn.__name__}"] = why
    return tasks, problems


def _package_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        name = _module_name(path)
        if name.startswith("pysweep.runner"):
            continue  # the runner's own relays pass on what they are given
        source = path.read_text()
        if RUNNER not in source and not any(r in source for r in RELAYS):
            continue
        yield source, importlib.import_module(name)


def test_every_submitted_task_takes_a_dataclass_and_returns_no_failure_dict():
    tasks, problems = set(), {}
    for source, module in _package_modules():
        found, bad = check_source(source, module)
        tasks |= found
        problems.update(bad)
    assert not problems, f"work items that are not dataclasses, or failure dicts from workers: {problems}"
    assert KNOWN_TASKS <= tasks, f"the checker missed submitted tasks: {KNOWN_TASKS - tasks}"


def test_relays_submit_their_task():
    """A relay class hands ``self.task`` to the runner (so its callers' tasks are checked above)."""
    for cls, module in RELAYS.items():
        tree = ast.parse(Path(importlib.import_module(module).__file__).read_text())
        assert any(_is_relayed(tree, arg) for _, arg in _submitted(tree)), cls


SYNTHETIC = '''
from dataclasses import dataclass

from pysweep.runner.execution import call, run_columns


@dataclass
class Loose:
    x: float


@dataclass(frozen=True)
class Frozen:
    x: float

    def as_dict(self):
        return {"x": self.x}


def dict_task(item: dict) -> dict:
    out = {"value": item["x"], "status": 0}
    out["message"] = "ok"
    return out


def tuple_task(item: tuple):
    a, b = item
    return dict(value=a + b, message="ok")


def converting_task(item: Frozen):
    return Frozen(item.x).as_dict()


def loose_task(item: Loose):
    return item.x


def bare_task(item):
    return item


def run():
    run_columns(dict_task, [(0, {"x": 1.0})], on_result=print)
    call(tuple_task, (1.0, 2.0))
    call(loose_task, Loose(1.0))
    call(converting_task, Frozen(1.0))
    call(bare_task, 1.0)
    call(lambda item: item, 1.0)
'''


def test_the_checker_finds_a_synthetic_violation():
    module = types.ModuleType("pysweep_synthetic_tasks")
    sys.modules[module.__name__] = module
    try:
        exec(compile(SYNTHETIC, "<synthetic>", "exec", dont_inherit=True), module.__dict__)
        tasks, problems = check_source(SYNTHETIC, module)
    finally:
        del sys.modules[module.__name__]
    assert tasks == {"dict_task", "tuple_task", "loose_task", "bare_task", "converting_task"}
    dict_task = problems[f"{module.__name__}.dict_task"]
    assert any("not a dataclass" in p for p in dict_task)
    assert any("dict literal" in p for p in dict_task) and any("['message']" in p for p in dict_task)
    assert any("returns a bare dict" in p for p in dict_task)
    assert any("not a dataclass" in p for p in problems[f"{module.__name__}.tuple_task"])
    assert any("dict(...)" in p for p in problems[f"{module.__name__}.tuple_task"])
    assert problems[f"{module.__name__}.loose_task"] == ["its work item Loose is not frozen"]
    assert problems[f"{module.__name__}.bare_task"] == ["its work item 'item' is not annotated"]
    assert [p.split(": ", 1)[1] for p in problems[f"{module.__name__}.converting_task"]] == [
        ".as_dict() (a typed result is converted at the edge, not here)"]
    assert [p for p in problems.values() if "lambda" in p[0]] == [["submits lambda item: item, not a module-level "
                                                                   "function"]]
