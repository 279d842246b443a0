"""Signals that drive an FMU's inputs over a run: a table from a CSV file, interpolated linearly,
or an expression of the time ``t`` (read by a small parser, never evaluated as code).

    --input Fext=force.csv              CSV with a header: time first, then the input's column
                                        (named like the input, or the only one; or FILE.csv:COLUMN)
    --input "Fext=100*sin(1.6903*t)"    + - * / ^ (or **) %, numbers, t, pi, e and the functions
                                        sin cos tan exp log log10 sqrt abs tanh sinh cosh arcsin
                                        arccos arctan floor ceil sign step (1 for x >= 0),
                                        min(a, b), max(a, b)
    --input Fext=2.5                    a constant

``InputDriver`` applies the signals to a running ``FMUSystem``: at every communication point
t_k, before the outputs there are read, it sets u(t_k); an FMU whose co-simulation interface can interpolate inputs (FMI 2.0
``canInterpolateInputs``, or FMI 3.0 input variables declared as the inputs' derivatives) also
gets the slope (u(t_k+1) − u(t_k))/(t_k+1 − t_k), so that it integrates the linear interpolant
(second order in the step); otherwise the input is held over each step (first order), as every
co-simulation master holds it. Model exchange holds it over each output interval too, and so
does a composed system (an SSP, ``pysweep.fmi.composed``), whose open inputs (the machine's
``Fext``) are driven the same way.
"""
from __future__ import annotations

import ast
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pysweep.errors import InputError, UnknownNameError
from pysweep.toolchain.safe_codegen import parse_python

MAX_EXPRESSION_CHARS = 1000
MAX_EXPRESSION_NODES = 400
MAX_TABLE_ROWS = 10_000_000

_UNARY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log, "log10": np.log10,
          "sqrt": np.sqrt, "abs": np.abs, "tanh": np.tanh, "sinh": np.sinh, "cosh": np.cosh,
          "arcsin": np.arcsin, "arccos": np.arccos, "arctan": np.arctan, "floor": np.floor, "ceil": np.ceil,
          "sign": np.sign, "step": lambda x: np.where(x >= 0, 1.0, 0.0)}
_BINARY = {"min": np.minimum, "max": np.maximum}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_OPERATORS = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide,
              ast.Pow: np.power, ast.Mod: np.mod}


def _bad(text: str, why: str) -> InputError:
    return InputError(f"the input signal {text!r} is not a valid expression: {why}", value=text,
                      rule="an expression of t with numbers, + - * / ^ %, pi, e and the functions "
                           + ", ".join([*_UNARY, *_BINARY]),
                      fix='e.g. --input "Fext=100*sin(1.6903*t)", or a CSV file: --input Fext=force.csv')


def _check_tree(node, text: str) -> None:
    """Every node of the parsed expression is on the whitelist (names, calls and operators)."""
    count = 0
    for n in ast.walk(node):
        count += 1
        if isinstance(n, (ast.Expression, ast.Load, *_OPERATORS, ast.USub, ast.UAdd)):
            continue
        if isinstance(n, ast.BinOp):
            if type(n.op) not in _OPERATORS:
                raise _bad(text, f"the operator {type(n.op).__name__} is not allowed")
        elif isinstance(n, ast.UnaryOp):
            if not isinstance(n.op, (ast.USub, ast.UAdd)):
                raise _bad(text, f"the operator {type(n.op).__name__} is not allowed")
        elif isinstance(n, ast.Constant):
            if isinstance(n.value, bool) or not isinstance(n.value, (int, float)):
                raise _bad(text, f"{n.value!r} is not a number")
        elif isinstance(n, ast.Name):
            if n.id != "t" and n.id not in _CONSTANTS and n.id not in _UNARY and n.id not in _BINARY:
                raise _bad(text, f"unknown name {n.id!r}")
        elif isinstance(n, ast.Call):
            name = n.func.id if isinstance(n.func, ast.Name) else None
            arity = 1 if name in _UNARY else 2 if name in _BINARY else None
            if arity is None:
                raise _bad(text, f"{ast.unparse(n.func)}(...) is not one of the functions")
            if n.keywords or len(n.args) != arity:
                raise _bad(text, f"{name}(...) takes {arity} argument{'s' if arity > 1 else ''}")
        else:
            raise _bad(text, f"{type(n).__name__} is not allowed")
    if count > MAX_EXPRESSION_NODES:
        raise _bad(text, f"more than {MAX_EXPRESSION_NODES} terms")


def _evaluate(node, t: np.ndarray) -> np.ndarray:
    if isinstance(node, ast.Expression):
        return _evaluate(node.body, t)
    if isinstance(node, ast.Constant):
        return np.full_like(t, float(node.value))
    if isinstance(node, ast.Name):
        return t if node.id == "t" else np.full_like(t, _CONSTANTS[node.id])
    if isinstance(node, ast.UnaryOp):
        v = _evaluate(node.operand, t)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        return _OPERATORS[type(node.op)](_evaluate(node.left, t), _evaluate(node.right, t))
    fn = _UNARY.get(node.func.id) or _BINARY[node.func.id]
    return fn(*[_evaluate(a, t) for a in node.args])


@dataclass(frozen=True)
class Signal:
    """u(t): ``values(t)`` on an array of times; defined on ``domain`` (start, end)."""

    text: str
    domain: tuple = (-math.inf, math.inf)

    def values(self, t) -> np.ndarray:  # pragma: no cover - every signal overrides it
        raise NotImplementedError

    def check_covers(self, name: str, start: float, stop: float) -> None:
        lo, hi = self.domain
        if start < lo or stop > hi:
            raise InputError(f"the input {name}'s signal {self.text!r} covers t = {lo:g} to {hi:g}, the run "
                             f"{start:g} to {stop:g}", value=self.text, rule="a table is not extrapolated",
                             fix="extend the table to the run, or shorten the run (--stop-time)")


@dataclass(frozen=True)
class ExpressionSignal(Signal):
    tree: ast.Expression = field(default=None, repr=False, compare=False)

    def values(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        with np.errstate(all="ignore"):
            v = np.asarray(_evaluate(self.tree, t), dtype=float)
        bad = ~np.isfinite(v)
        if bad.any():
            raise InputError(f"the input signal {self.text!r} is not finite at t = {t[bad][0]:.6g}", value=self.text,
                             rule="an input signal is finite over the run", fix="change the expression")
        return v


@dataclass(frozen=True)
class TableSignal(Signal):
    times: np.ndarray = field(default=None, repr=False, compare=False)
    table: np.ndarray = field(default=None, repr=False, compare=False)

    def values(self, t) -> np.ndarray:
        return np.interp(np.atleast_1d(np.asarray(t, dtype=float)), self.times, self.table)


def parse_expression(text: str) -> ExpressionSignal:
    """An ``ExpressionSignal`` from ``text`` (the module docstring's grammar), or InputError."""
    text = text.strip()
    if not text or len(text) > MAX_EXPRESSION_CHARS:
        raise _bad(text, "empty" if not text else f"longer than {MAX_EXPRESSION_CHARS} characters")
    try:  # ^ is the power, binding tighter than * as in Modelica (Python's ^ would bind looser)
        tree = parse_python(text.replace("^", "**"), mode="eval")
    except (SyntaxError, ValueError, RecursionError) as exc:
        raise _bad(text, f"cannot be read ({getattr(exc, 'msg', exc)})") from None
    _check_tree(tree, text)
    signal = ExpressionSignal(text=text, tree=tree)
    signal.values(np.array([0.0]))  # fails now, not mid-run, on e.g. log(0)
    return signal


def read_table(path, column: str | None, name: str) -> TableSignal:
    """The column ``column`` (default: the one named ``name``, or the only value column) of a CSV
    file whose first column is the time, strictly increasing."""
    path = Path(path)
    text = f"{path}{':' + column if column else ''}"
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the input table {str(path)!r} ({getattr(exc, 'strerror', None) or exc})",
                         value=str(path), rule="a readable UTF-8 CSV file", fix="check the path") from None
    if len(rows) < 3 or len(rows) > MAX_TABLE_ROWS:
        raise InputError(f"the input table {str(path)!r} has {max(len(rows) - 1, 0)} rows", value=str(path),
                         rule=f"a header and 2 to {MAX_TABLE_ROWS} rows of numbers", fix="check the file")
    header = [h.strip().strip('"') for h in rows[0]]
    wanted = column or (name if name in header[1:] else (header[1] if len(header) == 2 else None))
    if wanted not in header[1:]:
        raise InputError(f"the input table {str(path)!r} has no column {wanted or name!r} (its columns: "
                         f"{', '.join(header[1:])})", value=str(path), rule="time first, then a column named like "
                         "the input (or the only one, or FILE.csv:COLUMN)", fix=f"e.g. --input {name}={path}:{header[-1]}")
    j = header.index(wanted)
    try:
        data = np.array([[float(r[0]), float(r[j])] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError):
        raise InputError(f"the input table {str(path)!r} holds a value that is not a number", value=str(path),
                         rule="every row is numbers", fix="check the file") from None
    if not np.all(np.isfinite(data)) or not np.all(np.diff(data[:, 0]) > 0):
        raise InputError(f"the input table {str(path)!r} has non-finite values or times that do not increase",
                         value=str(path), rule="finite values at strictly increasing times", fix="check the file")
    return TableSignal(text=text, domain=(float(data[0, 0]), float(data[-1, 0])), times=data[:, 0].copy(),
                       table=data[:, 1].copy())


def parse_signal(spec: str, name: str = "u") -> Signal:
    """A signal from ``FILE.csv``, ``FILE.csv:COLUMN`` or an expression of t."""
    spec = spec.strip()
    file, sep, column = spec.rpartition(":")
    if sep and file.lower().endswith(".csv"):
        return read_table(file, column.strip() or None, name)
    if spec.lower().endswith(".csv"):
        return read_table(spec, None, name)
    return parse_expression(spec)


def parse_inputs(items) -> dict[str, Signal]:
    """``["NAME=SPEC", ...]`` (the ``--input`` option) -> {name: Signal}."""
    out: dict[str, Signal] = {}
    for item in items or []:
        name, sep, spec = item.partition("=")
        name = name.strip()
        if not sep or not name or not spec.strip():
            raise InputError(f"--input {item!r} is not of the form NAME=SIGNAL", value=item,
                             rule="NAME=FILE.csv, NAME=FILE.csv:COLUMN or NAME=EXPRESSION of t",
                             fix='e.g. --input "Fext=100*sin(1.6903*t)"')
        if name in out:
            raise InputError(f"--input {name} is given twice", value=name, rule="one signal per input",
                             fix="drop one of them")
        out[name] = parse_signal(spec, name)
    return out


class InputDriver:
    """InputDriver(system, signals, start_time, stop_time): sets the signals on ``system``'s
    inputs at each communication point (see the module docstring).

    Raises:
        UnknownNameError: a name that is not an input of the FMU.
        InputError: a parameter named as an input, or a table that does not cover the run.
    """

    def __init__(self, system, signals: dict[str, Signal], start_time: float, stop_time: float):
        info = system.info
        for name, signal in signals.items():
            if name not in info.inputs:
                if name in info.parameters:
                    raise InputError(f"{name} is a parameter of {system.fmu_path.name}, not an input",
                                     value=name, rule="--input drives inputs (causality input)",
                                     fix=f"--set {name}=VALUE")
                raise UnknownNameError(name, "input", list(info.inputs))
            if name in system.parameters:
                raise InputError(f"the input {name} is given a value and a signal", value=name,
                                 rule="an input is set (--set) or driven (--input), not both", fix="drop one of them")
            signal.check_covers(name, start_time, stop_time)
        self.system, self.signals = system, dict(signals)
        self.names = list(signals)
        self.slopes = system.input_slope_mode(self.names)  # "fmi2", FMI 3.0 derivative inputs, or None: held
        self.interpolates = self.slopes is not None
        self.slope_names = self.slopes if isinstance(self.slopes, list) else []

    def _values(self, t: float) -> np.ndarray:
        return np.array([self.signals[n].values(t)[0] for n in self.names])

    def step(self, t0: float, t1: float) -> None:
        """At the communication point ``t0`` (before the outputs are read and the FMU steps to
        ``t1``): u(t0), and the slope over [t0, t1] if the FMU takes it."""
        u0 = self._values(t0)
        self.system.write(self.names, u0)
        if self.interpolates and t1 > t0:
            slope = (self._values(t1) - u0) / (t1 - t0)
            if isinstance(self.slopes, str):  # FMI 2.0: fmi2SetRealInputDerivatives, first order
                self.system.write_input_slopes(self.names, slope)
            else:  # FMI 3.0: the input variables declared as the driven inputs' derivatives
                self.system.write(self.slope_names, slope)

    @property
    def settings(self) -> dict:
        return {"inputs": {n: s.text for n, s in self.signals.items()},
                "input_interpolation": "linear (the FMU integrates the slope over each step)" if self.interpolates
                else "held over each step"}
