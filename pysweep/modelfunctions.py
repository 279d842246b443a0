"""The compiled model's equations as Python functions, generated from the Modelica source by the
front end (rumoca's ``casadi-ode`` export), never written by hand.

This module owns the evaluation of calculated parameters (bindings such as ``cH = 2*zeta1``) for
the Python side; the FMU binary evaluates the same expressions compiled to C.

Two ways to evaluate the model's right-hand side ``dx/dt = f(t, x, p)`` and its derivatives:

* :class:`ModelFunctions` (fast): the CasADi expression graph that rumoca exports is composed with
  the calculated-parameter bindings, differentiated exactly by CasADi's automatic differentiation
  (``df/dx``, ``df/dt``, ``df/dp``), and translated instruction by instruction into one straight-line
  NumPy function, so every call is vectorised over any batch shape (grids of parameters, time
  samples of a periodic orbit).
* :class:`FMUModelFunctions` (slow, generic): any FMI 2.0 Model Exchange FMU through
  ``fmi2GetDerivatives`` and ``fmi2GetDirectionalDerivative`` (central finite differences when the
  FMU does not provide it), one point at a time.

Both expose ``rhs(t, x, p)`` and ``jac_x(t, x, p)`` with the same shapes, so the HBM and Floquet code
run on either.
"""
from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass, field

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model

from pysweep.build import resolve_model
from pysweep.build.compiler import compile_model
from pysweep.errors import InputError, PysweepError, UnknownNameError
from pysweep.system import _unzip

# --------------------------------------------------------------------------------------------
# rumoca's casadi-ode module -> CasADi Function, without executing the text
# --------------------------------------------------------------------------------------------
# The module text embeds the model's variable names; a name like ``',__import__("os")...,'``
# would run code if the text were exec'd. So the text is parsed (ast.parse executes nothing), the
# names are checked, and the body of ``_build_rhs`` is interpreted statement by statement with a
# whitelist: register assignments of arithmetic on x[i], p[i], P[i], t and numbers, the math
# functions of the solve dialect, and ``out[i] = ...``. Anything else is refused.

_NAME_PART = r"[A-Za-z_][A-Za-z0-9_]*"
# The project's mangling: hierarchical (a.b) and array (x[1], x[1,2]) names are joined from
# identifier parts; nothing else (no quotes, spaces, parentheses, backslashes) is accepted.
_NAME_RE = re.compile(rf"{_NAME_PART}(?:\[\d+(?:,\d+)*\])?(?:\.{_NAME_PART}(?:\[\d+(?:,\d+)*\])?)*")


def check_identifier(name, kind: str = "variable") -> str:
    """Refuse a model variable name that is not a (dotted, indexed) identifier
    ``[A-Za-z_][A-Za-z0-9_]*`` (a Modelica quoted identifier such as ``'a b'`` or one holding
    quotes or parentheses is refused: generated code embeds the names)."""
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise InputError(f"the model's {kind} name {name!r} is not an identifier", value=name,
                         rule="model variable names are identifiers [A-Za-z_][A-Za-z0-9_]* (dotted "
                              "and indexed names allowed); quoted identifiers with other characters are "
                              "refused because generated code embeds the names",
                         fix=f"rename the {kind} in the .mo file to a plain identifier")
    return name


def check_model_names(model) -> None:
    """Check every state and parameter name of a ``CompiledModel`` (:func:`check_identifier`)."""
    for v in model.states:
        check_identifier(v.name, "state")
    for v in model.parameters:
        check_identifier(v.name, "parameter")


def _ca_table():
    import casadi as ca

    def trunc(v):
        return ca.if_else(v < 0.0, ca.ceil(v), ca.floor(v))

    funcs = {n: getattr(ca, n) for n in ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh",
                                          "tanh", "exp", "log", "log10", "sqrt", "fabs", "sign", "floor",
                                          "ceil", "atan2", "fmin", "fmax", "if_else", "fmod")}
    funcs.update(trunc=trunc, logical_and=ca.logic_and, logical_or=ca.logic_or, logic_and=ca.logic_and,
                 logic_or=ca.logic_or, logic_not=ca.logic_not, abs=ca.fabs, min=ca.fmin, max=ca.fmax)
    return funcs


class _Refused(Exception):
    def __init__(self, node, what):
        self.node, self.what = node, what


_BOILERPLATE = {"t", "x", "u", "p", "_parts", "P", "out", "xdot"}


class _Interpreter:
    """Evaluates the whitelisted statements of ``_build_rhs`` into CasADi SX expressions."""

    def __init__(self, n_y: int, n_u: int, n_p: int, n_p_compiled: int):
        import casadi as ca

        self.ca = ca
        self.funcs = _ca_table()
        self.t = ca.SX.sym("t")
        self.x = ca.SX.sym("x", n_y)
        self.u = ca.SX.sym("u", n_u)
        self.p = ca.SX.sym("p", n_p)
        pad = n_p_compiled - n_p - n_u
        parts = [self.p, self.u] + ([ca.SX.zeros(pad)] if pad > 0 else [])
        self.P = ca.vertcat(*parts)
        self.vectors = {"x": self.x, "u": self.u, "p": self.p, "P": self.P}
        self.out = [None] * n_y
        self.env = {"t": self.t, "inf": float("inf"), "nan": float("nan"), "pi": float(np.pi)}

    def _index(self, node, size):
        if not (isinstance(node, ast.Constant) and type(node.value) is int and 0 <= node.value < size):
            raise _Refused(node, f"an index that is not an integer in [0, {size})")
        return node.value

    def expr(self, node):
        ca = self.ca
        if isinstance(node, ast.Constant):
            if type(node.value) in (int, float):
                return float(node.value)
            raise _Refused(node, f"a constant of type {type(node.value).__name__}")
        if isinstance(node, ast.Name):
            if node.id in self.env:
                return self.env[node.id]
            raise _Refused(node, f"the unknown name {node.id!r}")
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in self.vectors:
            vec = self.vectors[node.value.id]
            return vec[self._index(node.slice, vec.numel())]
        if isinstance(node, ast.BinOp):
            a, b = self.expr(node.left), self.expr(node.right)
            ops = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
                   ast.Div: lambda: a / b, ast.Pow: lambda: a ** b}
            if type(node.op) in ops:
                return ops[type(node.op)]()
            raise _Refused(node, f"the operator {type(node.op).__name__}")
        if isinstance(node, ast.UnaryOp):
            a = self.expr(node.operand)
            if isinstance(node.op, ast.USub):
                return -a
            if isinstance(node.op, ast.UAdd):
                return a
            if isinstance(node.op, ast.Not):
                return ca.logic_not(a)
            raise _Refused(node, f"the operator {type(node.op).__name__}")
        if isinstance(node, ast.Compare) and len(node.ops) == 1:
            a, b = self.expr(node.left), self.expr(node.comparators[0])
            ops = {ast.Lt: lambda: a < b, ast.LtE: lambda: a <= b, ast.Gt: lambda: a > b,
                   ast.GtE: lambda: a >= b, ast.Eq: lambda: a == b, ast.NotEq: lambda: a != b}
            if type(node.ops[0]) in ops:
                return ops[type(node.ops[0])]()
            raise _Refused(node, f"the comparison {type(node.ops[0]).__name__}")
        if isinstance(node, ast.BoolOp):
            vals = [self.expr(v) for v in node.values]
            fn = ca.logic_and if isinstance(node.op, ast.And) else ca.logic_or
            acc = vals[0]
            for v in vals[1:]:
                acc = fn(acc, v)
            return acc
        if isinstance(node, ast.IfExp):
            return ca.if_else(self.expr(node.test), self.expr(node.body), self.expr(node.orelse))
        if isinstance(node, (ast.List, ast.Tuple)):
            return [self.expr(e) for e in node.elts]
        if isinstance(node, ast.Call) and not node.keywords:
            f = node.func
            name = f.id if isinstance(f, ast.Name) else (
                f.attr if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "ca"
                else None)
            if any(isinstance(a, ast.Starred) for a in node.args):
                raise _Refused(node, "a starred argument")
            if name == "_linsolve_component":
                matrix, rhs, n, comp = (self.expr(a) for a in node.args)
                n, comp = int(n), int(comp)
                A = ca.reshape(ca.vertcat(*matrix), n, n).T
                return ca.solve(A, ca.vertcat(*rhs))[comp]
            if name in self.funcs:
                return self.funcs[name](*[self.expr(a) for a in node.args])
            raise _Refused(node, f"a call of {ast.dump(f)[:60]}")
        raise _Refused(node, f"the construct {type(node).__name__}")

    def statement(self, node):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            return  # docstring
        if isinstance(node, ast.Return):
            return  # the Function is assembled by the caller
        if isinstance(node, ast.If):
            # the only conditional of the dialect: `if _PAD > 0: _parts.append(...)` (padding,
            # done by __init__)
            if ast.unparse(node.test) == "_PAD > 0":
                return
            raise _Refused(node, "a conditional statement")
        if not (isinstance(node, ast.Assign) and len(node.targets) == 1):
            raise _Refused(node, f"the statement {type(node).__name__}")
        target = node.targets[0]
        if isinstance(target, ast.Name):
            if target.id in _BOILERPLATE:
                return  # t, x, u, p, P, out, xdot: set up by __init__ / the caller
            if target.id in self.funcs or target.id in self.vectors or target.id == "ca":
                raise _Refused(node, f"an assignment to {target.id!r}")
            self.env[target.id] = self.expr(node.value)
            return
        if isinstance(target, ast.Subscript) and isinstance(target.value, ast.Name) and target.value.id == "out":
            self.out[self._index(target.slice, len(self.out))] = self.expr(node.value)
            return
        raise _Refused(node, "an assignment target other than a name or out[i]")


def _literal(node, kind):
    try:
        value = ast.literal_eval(node)
    except ValueError as exc:
        raise _Refused(node, f"a non-literal {kind}") from exc
    return value


def casadi_ode_function(source: str, name: str = "model"):
    """``casadi_ode_function(source, name) -> casadi.Function rhs(t, x, u, p) -> xdot``, built from
    the text of rumoca's ``casadi-ode`` module without executing it (see the comment above):
    module-level constants are read as literals, the variable names are checked
    (:func:`check_identifier`), and the body of ``_build_rhs`` is interpreted with a whitelist of
    arithmetic constructs.

    Raises:
        InputError: the text holds a construct outside the whitelist, or a name that is not an
            identifier (the message names it and its line).
    """
    import casadi as ca

    try:
        tree = ast.parse(source, filename=f"<rumoca casadi-ode {name}>")
    except SyntaxError as exc:
        raise InputError(f"the generated casadi-ode module of {name} does not parse: {exc.msg} (line {exc.lineno})",
                         value=exc.lineno, rule="the front end's output is valid Python",
                         fix="check the model's variable names (plain identifiers)") from exc
    consts, build = {}, None
    try:
        for node in tree.body:
            if isinstance(node, (ast.Import, ast.ImportFrom)) or (
                    isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)):
                continue  # not executed
            if isinstance(node, ast.FunctionDef):
                if node.name == "_build_rhs":
                    build = node
                elif node.name != "_linsolve_component":  # provided natively by the interpreter
                    raise _Refused(node, f"the function definition {node.name!r}")
                continue
            if isinstance(node, ast.If):
                if ast.unparse(node.test) != "__name__ == '__main__'":
                    raise _Refused(node, "a module-level conditional")
                continue  # the module's self-test, not executed
            if isinstance(node, ast.Assign):
                targets = [t.id for t in node.targets if isinstance(t, ast.Name)]
                if len(targets) != len(node.targets):
                    raise _Refused(node, "a module-level assignment to something other than a name")
                if targets[0] in ("N_Y", "N_U", "N_P", "N_P_COMPILED"):
                    consts[targets[0]] = _literal(node.value, "size")
                elif targets[0] in ("STATE_NAMES", "INPUT_NAMES", "PARAM_NAMES"):
                    names = _literal(node.value, "list of names")
                    if not (isinstance(names, list) and all(isinstance(s, str) for s in names)):
                        raise _Refused(node, f"{targets[0]} that is not a list of strings")
                    for s in names:
                        check_identifier(s, {"STATE_NAMES": "state", "INPUT_NAMES": "input",
                                             "PARAM_NAMES": "parameter"}[targets[0]])
                # other module-level assignments (the dialect's math aliases, defaults, _PAD,
                # rhs = _build_rhs()) are not executed: the interpreter has its own table
                continue
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
                continue
            raise _Refused(node, f"the module-level statement {type(node).__name__}")
        sizes = [consts.get(k) for k in ("N_Y", "N_U", "N_P")]
        if build is None or not all(type(s) is int and 0 <= s < 10**6 for s in sizes):
            raise _Refused(tree, "a module without _build_rhs or without integer N_Y, N_U, N_P")
        n_pc = consts.get("N_P_COMPILED", sizes[2])
        if not (type(n_pc) is int and 0 <= n_pc < 10**6):
            raise _Refused(tree, "a non-integer N_P_COMPILED")
        interp = _Interpreter(sizes[0], sizes[1], sizes[2], n_pc)
        for node in build.body:
            interp.statement(node)
    except _Refused as r:
        line = getattr(r.node, "lineno", "?")
        raise InputError(f"the generated casadi-ode module of {name} holds {r.what} (line {line}); refused",
                         value=line, rule="only scalar arithmetic on the model's states, parameters and time "
                                          "is accepted from generated code (it is never executed)",
                         fix="check the model's variable names (plain identifiers) and equations") from None
    missing = [i for i, e in enumerate(interp.out) if e is None]
    if missing:
        raise InputError(f"the generated casadi-ode module of {name} leaves outputs {missing} unset",
                         value=missing, rule="every state derivative is assigned",
                         fix="check the model's equations")
    xdot = ca.vertcat(*[ca.SX(e) for e in interp.out]) if interp.out else ca.SX.zeros(0)
    return ca.Function("rhs", [interp.t, interp.x, interp.u, interp.p], [xdot], ["t", "x", "u", "p"], ["xdot"])


class _SafeModule:
    """What the old ``exec`` of the module was used for: ``.rhs``, the Function."""

    def __init__(self, rhs):
        self.rhs = rhs


def _exec_casadi_module(source: str, name: str) -> _SafeModule:
    """Compatibility name (tests, benchmarks): the casadi-ode module's ``rhs`` built by
    :func:`casadi_ode_function`, never by ``exec``."""
    return _SafeModule(casadi_ode_function(source, name))


def evaluate_calculated(model, overrides: dict[str, float]) -> dict[str, float]:
    """All parameter values of ``model`` with ``overrides`` applied to the settable ones and the
    calculated ones evaluated from their bindings (like ``pysweep.build.calculated``, but with the
    bindings' module interpreted by :func:`casadi_ode_function`, never executed).

    Raises:
        UnknownNameError: an override names no parameter, or a calculated one.
        InputError: a model variable name is not an identifier.
    """
    check_model_names(model)
    names = model.parameter_names
    settable = [v.name for v in model.parameters if v.settable]
    for key in overrides:
        if key not in settable:
            raise UnknownNameError(key, "settable parameter", settable)
    p = np.array([0.0 if v.value is None else v.value for v in model.parameters])
    for key, val in overrides.items():
        p[names.index(key)] = float(val)
    if model.casadi_calc_source:
        calc = casadi_ode_function(model.casadi_calc_source, model.identifier + "__calc")
        n_out = len(model.calc_targets)
        for _ in range(model.calc_depth):
            out = np.asarray(calc(0.0, np.zeros(n_out), np.zeros(0), p)).reshape(-1)
            for (kind, index), value in zip(model.calc_targets, out):
                if kind == "parameter":
                    p[index] = value
    return {n: float(v) for n, v in zip(names, p) if not math.isnan(v)}


# --------------------------------------------------------------------------------------------
# CasADi SX function -> vectorised NumPy function
# --------------------------------------------------------------------------------------------

def _op_table():
    import casadi as ca

    binary = {
        ca.OP_ADD: "({a} + {b})", ca.OP_SUB: "({a} - {b})", ca.OP_MUL: "({a} * {b})",
        ca.OP_DIV: "({a} / {b})", ca.OP_POW: "_np.power({a}, {b})",
        ca.OP_CONSTPOW: "_np.power({a}, {b})", ca.OP_ATAN2: "_np.arctan2({a}, {b})",
        ca.OP_FMIN: "_np.minimum({a}, {b})", ca.OP_FMAX: "_np.maximum({a}, {b})",
        ca.OP_LT: "_np.less({a}, {b}).astype(float)", ca.OP_LE: "_np.less_equal({a}, {b}).astype(float)",
        ca.OP_EQ: "_np.equal({a}, {b}).astype(float)", ca.OP_NE: "_np.not_equal({a}, {b}).astype(float)",
        ca.OP_AND: "_np.logical_and({a}, {b}).astype(float)", ca.OP_OR: "_np.logical_or({a}, {b}).astype(float)",
        ca.OP_FMOD: "_np.fmod({a}, {b})", ca.OP_COPYSIGN: "_np.copysign({a}, {b})",
        ca.OP_IF_ELSE_ZERO: "_np.where({a} != 0, {b}, 0.0)",
    }
    unary = {
        ca.OP_ASSIGN: "{a}", ca.OP_NEG: "(-{a})", ca.OP_EXP: "_np.exp({a})", ca.OP_LOG: "_np.log({a})",
        ca.OP_SQRT: "_np.sqrt({a})", ca.OP_SQ: "({a} * {a})", ca.OP_TWICE: "(2.0 * {a})",
        ca.OP_SIN: "_np.sin({a})", ca.OP_COS: "_np.cos({a})", ca.OP_TAN: "_np.tan({a})",
        ca.OP_ASIN: "_np.arcsin({a})", ca.OP_ACOS: "_np.arccos({a})", ca.OP_ATAN: "_np.arctan({a})",
        ca.OP_NOT: "_np.logical_not({a}).astype(float)", ca.OP_FLOOR: "_np.floor({a})",
        ca.OP_CEIL: "_np.ceil({a})", ca.OP_FABS: "_np.abs({a})", ca.OP_SIGN: "_np.sign({a})",
        ca.OP_INV: "(1.0 / {a})", ca.OP_SINH: "_np.sinh({a})", ca.OP_COSH: "_np.cosh({a})",
        ca.OP_TANH: "_np.tanh({a})", ca.OP_ASINH: "_np.arcsinh({a})", ca.OP_ACOSH: "_np.arccosh({a})",
        ca.OP_ATANH: "_np.arctanh({a})",
    }
    return binary, unary


def casadi_to_numpy(function, name: str = "f"):
    """``casadi_to_numpy(function) -> callable``: translate a CasADi SX ``Function`` into straight-line
    NumPy code, vectorised over a batch.

    The returned callable takes one array per CasADi input, each of shape ``(n_i, *batch)`` (component
    first; any batch shapes that broadcast together), and returns one array per output of shape
    ``(rows, cols, *batch)`` (dense; structural zeros filled in). Each CasADi instruction becomes one
    NumPy expression, so results equal CasADi's own evaluation to rounding.

    Raises:
        PysweepError: the function uses an operation with no NumPy counterpart here (calls, maps,
            linear solves); expand it to SX first.
    """
    import casadi as ca

    binary, unary = _op_table()
    fn = function if function.is_a("SXFunction") else function.expand()
    # The code is generated from the Function's instruction list, not from model text: only
    # register numbers, indices and templates from _op_table appear in it; constants are passed in.
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise InputError(f"function name {name!r} is not an identifier", value=name,
                         rule="[A-Za-z_][A-Za-z0-9_]*", fix="use a plain name")
    consts: list[float] = []
    lines = [f"def {name}(*_inputs):", "    _b = _np.broadcast_shapes(*[_i.shape[1:] for _i in _inputs])"]
    out_shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
    out_nz = [fn.sparsity_out(i).get_triplet() for i in range(fn.n_out())]
    for i, (r, c) in enumerate(out_shapes):
        lines.append(f"    _o{i} = _np.zeros(({r}, {c}) + _b)")
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins = fn.instruction_input(k)
        outs = fn.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{outs[0]} = _inputs[{ins[0]}][{ins[1]}]")
        elif op == ca.OP_OUTPUT:
            o, nz = outs
            rows, cols = out_nz[o]
            lines.append(f"    _o{o}[{rows[nz]}, {cols[nz]}] = w{ins[0]}")
        elif op == ca.OP_CONST:
            consts.append(float(fn.instruction_constant(k)))
            lines.append(f"    w{outs[0]} = _c[{len(consts) - 1}]")
        elif op in binary:
            lines.append(f"    w{outs[0]} = " + binary[op].format(a=f"w{ins[0]}", b=f"w{ins[1]}"))
        elif op in unary:
            lines.append(f"    w{outs[0]} = " + unary[op].format(a=f"w{ins[0]}"))
        else:
            raise PysweepError(f"CasADi operation code {op} has no NumPy translation",
                               value=op, rule="only scalar SX arithmetic and math functions are translated",
                               fix="expand the function to SX (Function.expand) or extend _op_table")
    lines.append("    return (" + "".join(f"_o{i}, " for i in range(fn.n_out())) + ")")
    src = "\n".join(lines)
    namespace = {"_np": np, "_c": consts}
    exec(compile(src, f"<casadi_to_numpy {name}>", "exec"), namespace)
    f = namespace[name]
    f.__source__ = src
    return f


class _ParameterLayout:
    """Name -> index helpers shared by both right-hand-side providers (they need the attributes
    ``state_names``, ``parameter_names``, ``settable_names`` and ``defaults``)."""

    def parameter_index(self, name: str) -> int:
        """Index of the settable parameter ``name`` in the parameter vector."""
        if name not in self.settable_names:
            raise UnknownNameError(name, "settable parameter", list(self.settable_names))
        return self.parameter_names.index(name)

    def state_index(self, name: str) -> int:
        if name not in self.state_names:
            raise UnknownNameError(name, "state", list(self.state_names))
        return self.state_names.index(name)

    def parameter_vector(self, overrides: dict | None = None) -> np.ndarray:
        """``(n_parameters,)`` vector of ``defaults`` with ``overrides`` (settable names) applied."""
        p = np.array([self.defaults.get(n, 0.0) for n in self.parameter_names])
        for key, val in (overrides or {}).items():
            p[self.parameter_index(key)] = float(val)
        return p


@dataclass(frozen=True)
class ModelFunctions(_ParameterLayout):
    """``ModelFunctions.from_compiled(model)``: the model's right-hand side and its exact derivatives
    as vectorised NumPy functions, generated from the compiled Modelica model.

    Conventions (shapes): ``t`` broadcastable to ``batch``; ``x`` of shape ``(*batch, n_states)``;
    ``p`` a full settable-parameter vector of shape ``(*batch, n_parameters)`` or ``(n_parameters,)``
    in ``parameter_names`` order (calculated parameters are recomputed from their bindings inside the
    functions, so derivatives with respect to a settable parameter include the chain rule through
    the bindings; the entries of calculated parameters are ignored).

    Attributes:
        name: Modelica class name.
        state_names, parameter_names: as in the compiled model.
        settable_names: the parameters a user may set.
        defaults: default value of every parameter (calculated ones evaluated).
    """

    name: str
    state_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    settable_names: tuple[str, ...]
    defaults: dict
    _all: object = field(repr=False)
    _rhs: object = field(repr=False)
    _jx: object = field(repr=False)
    casadi_function: object = field(repr=False)

    @classmethod
    def from_compiled(cls, model) -> ModelFunctions:
        """Build from a ``pysweep.build.compiler.CompiledModel`` (rumoca ``casadi-ode`` module + bindings)."""
        import casadi as ca

        check_model_names(model)  # before anything reads the generated text
        rhs = casadi_ode_function(model.casadi_rhs_source, model.identifier)
        n_x = len(model.states)
        n_p = len(model.parameters)
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", n_x)
        p = ca.SX.sym("p", n_p)
        entries = [p[i] for i in range(n_p)]
        if model.casadi_calc_source:
            calc = casadi_ode_function(model.casadi_calc_source, model.identifier + "__calc")
            n_out = len(model.calc_targets)
            # Substitute the bindings symbolically, as many passes as the dependency depth.
            for _ in range(model.calc_depth):
                out = calc(0.0, ca.SX.zeros(n_out), ca.SX.zeros(0), ca.vertcat(*entries))
                for j, (kind, index) in enumerate(model.calc_targets):
                    if kind == "parameter":
                        entries[index] = out[j]
        full_p = ca.vertcat(*entries)
        f = rhs(t, x, ca.SX.zeros(0), full_p)
        jx = ca.jacobian(f, x)
        jt = ca.jacobian(f, t)
        jp = ca.jacobian(f, p)
        all_fn = ca.Function("all", [t, x, p], [f, jx, jt, jp])
        rhs_fn = ca.Function("rhs", [t, x, p], [f])
        jx_fn = ca.Function("jx", [t, x, p], [f, jx])
        defaults = evaluate_calculated(model, {})
        return cls(
            name=model.name,
            state_names=tuple(model.state_names),
            parameter_names=tuple(model.parameter_names),
            settable_names=tuple(v.name for v in model.parameters if v.settable),
            defaults=defaults,
            _all=casadi_to_numpy(all_fn, "all_"),
            _rhs=casadi_to_numpy(rhs_fn, "rhs_"),
            _jx=casadi_to_numpy(jx_fn, "jx_"),
            casadi_function=all_fn,
        )

    @classmethod
    def from_name(cls, model: str = "nondimensional", mo_path=None) -> ModelFunctions:
        """Compile a shipped model (``nondimensional``, ``duffing``, ...) or a class in ``mo_path``."""

        path, cls_name = resolve_model(model, mo_path)
        return cls.from_compiled(compile_model(path, cls_name))

    # ---- parameters ----
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    # ---- evaluation ----
    @staticmethod
    def _inputs(t, x, p):
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        t = np.asarray(t, dtype=float)
        return t[None], np.moveaxis(x, -1, 0), np.moveaxis(p, -1, 0)

    def rhs(self, t, x, p) -> np.ndarray:
        """``rhs(t, x, p) -> (*batch, n_states)``: dx/dt = f(t, x, p)."""
        (f,) = self._rhs(*self._inputs(t, x, p))
        return np.moveaxis(f[:, 0], 0, -1)

    def rhs_and_jac(self, t, x, p) -> tuple[np.ndarray, np.ndarray]:
        """``rhs_and_jac(t, x, p) -> (f (*batch, n), df/dx (*batch, n, n))``, exact (CasADi AD)."""
        f, jx = self._jx(*self._inputs(t, x, p))
        return np.moveaxis(f[:, 0], 0, -1), np.moveaxis(jx, (0, 1), (-2, -1))

    def jac_x(self, t, x, p) -> np.ndarray:
        """``jac_x(t, x, p) -> (*batch, n, n)``: df/dx."""
        return self.rhs_and_jac(t, x, p)[1]

    def all_derivatives(self, t, x, p):
        """``-> (f (*b, n), df/dx (*b, n, n), df/dt (*b, n), df/dp (*b, n, n_parameters))``."""
        f, jx, jt, jp = self._all(*self._inputs(t, x, p))
        return (np.moveaxis(f[:, 0], 0, -1), np.moveaxis(jx, (0, 1), (-2, -1)),
                np.moveaxis(jt[:, 0], 0, -1), np.moveaxis(jp, (0, 1), (-2, -1)))

    def derivatives(self, t, x, p, parameter_index: int):
        """``derivatives(t, x, p, c) -> (f, df/dx, df/dt (*b, n), df/dp_c (*b, n))`` (exact): what the
        continuation in parameter ``c`` needs (the interface :class:`FMUModelFunctions` shares)."""
        f, jx, jt, jp = self.all_derivatives(t, x, p)
        return f, jx, jt, jp[..., int(parameter_index)]


class FMUModelFunctions(_ParameterLayout):
    """``FMUModelFunctions(fmu_path)``: the right-hand side of any FMI 2.0 Model Exchange FMU, point by
    point through ``fmi2GetDerivatives``; ``jac_x`` through ``fmi2GetDirectionalDerivative`` when the
    FMU declares ``providesDirectionalDerivative``, else central finite differences (relative step
    ``fd_step``, default 1e-6).

    Same call shapes and parameter helpers as :class:`ModelFunctions` (``parameter_vector``,
    ``parameter_index``, ``state_index``, ``derivatives``), so :class:`pysweep.hbm.residual.HBMProblem`,
    the continuation and the Floquet code run on it unchanged; it loops over the batch in Python
    (slow: ≈ 11 µs per right-hand side, ≈ 150 µs per Jacobian by differences on this model).
    Parameters are given as a full vector in ``parameter_names`` order (default the FMU's
    ``causality="parameter"`` variables; pass ``ModelFunctions``'s names to share its vectors);
    only the settable ones are set in the FMU. ``defaults`` are the FMU's start values.
    Derivatives with respect to time and to a parameter (``derivatives``) are central differences
    (relative step ``fd_step``); a parameter change re-initialises the FMU, so the calculated
    parameters follow their bindings inside the FMU.
    """

    def __init__(self, fmu_path, parameter_names=None, settable_names=None, fd_step: float = 1e-6):

        self.fmu_path = str(fmu_path)
        from pathlib import Path

        if not Path(self.fmu_path).is_file():
            raise InputError(f"no FMU file at {self.fmu_path!r}", value=self.fmu_path,
                             rule="the path of an existing FMI 2.0 .fmu file with Model Exchange",
                             fix="build one with pysweep.build.builder.build_fmu(...) or fix the path")
        md = read_model_description(self.fmu_path)
        if md.modelExchange is None:
            raise InputError(f"{fmu_path} has no Model Exchange interface", value=str(fmu_path),
                             rule="FMUModelFunctions needs an FMI 2.0 Model Exchange FMU",
                             fix="build the FMU with Model Exchange (pysweep.build.builder.build_fmu does)")
        self._vr = {v.name: v.valueReference for v in md.modelVariables}
        self.state_names = tuple(d.variable.derivative.name for d in md.derivatives)
        self.n_states = len(self.state_names)
        self.parameter_names = tuple(parameter_names or [v.name for v in md.modelVariables
                                                          if v.causality == "parameter"])
        tunable = {v.name for v in md.modelVariables if v.causality == "parameter"}
        self.settable_names = tuple(n for n in (settable_names or self.parameter_names) if n in tunable)
        self.provides_directional = bool(md.modelExchange.providesDirectionalDerivative)
        self.fd_step = fd_step
        self.n_calls = 0

        unzip = _unzip(Path(self.fmu_path))
        self._fmu = FMU2Model(guid=md.guid, unzipDirectory=unzip,
                              modelIdentifier=md.modelExchange.modelIdentifier, instanceName="hbm")
        self._fmu.instantiate()
        self._fmu.setupExperiment(startTime=0.0)
        self._deriv_vr = [d.variable.valueReference for d in md.derivatives]
        self._state_vr = [self._vr[n] for n in self.state_names]
        self._last_p = None
        self.name = md.modelName
        starts = {v.name: v.start for v in md.modelVariables}
        self.defaults = {}
        for n in self.parameter_names:
            try:
                self.defaults[n] = float(starts.get(n))
            except (TypeError, ValueError):
                self.defaults[n] = 0.0  # calculated parameter: the FMU computes it, the entry is ignored

    def _set_parameters(self, p):
        p = tuple(float(v) for v in p)
        if p == self._last_p:
            return
        names = list(self.settable_names)
        vrs = [self._vr[n] for n in names]
        vals = [p[self.parameter_names.index(n)] for n in names]
        # Set in initialisation mode so that fixed and tunable parameters alike are accepted.
        self._fmu.reset()
        self._fmu.setupExperiment(startTime=0.0)
        self._fmu.setReal(vrs, vals)
        self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()
        self._fmu.enterContinuousTimeMode()
        self._last_p = p

    def _point(self, t, x, p):
        self._set_parameters(p)
        self._fmu.setTime(float(t))
        self._fmu.setContinuousStates(np.ascontiguousarray(x, dtype=float).ctypes.data_as(
            __import__("ctypes").POINTER(__import__("ctypes").c_double)), self.n_states)
        dx = np.zeros(self.n_states)
        self._fmu.getDerivatives(dx.ctypes.data_as(__import__("ctypes").POINTER(__import__("ctypes").c_double)),
                                 self.n_states)
        self.n_calls += 1
        return dx

    def _batch(self, t, x, p):
        x = np.asarray(x, float)
        p = np.asarray(p, float)
        batch = np.broadcast_shapes(np.shape(t), x.shape[:-1], p.shape[:-1])
        tb = np.broadcast_to(t, batch).reshape(-1)
        xb = np.broadcast_to(x, batch + x.shape[-1:]).reshape(-1, x.shape[-1])
        pb = np.broadcast_to(p, batch + p.shape[-1:]).reshape(-1, p.shape[-1])
        return batch, tb, xb, pb

    def rhs(self, t, x, p):
        batch, tb, xb, pb = self._batch(t, x, p)
        out = np.array([self._point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)])
        return out.reshape(batch + (self.n_states,))

    def _jac_point(self, t, x, p):
        n = self.n_states
        if self.provides_directional:
            self._point(t, x, p)
            J = np.zeros((n, n))
            for j in range(n):
                J[:, j] = self._fmu.getDirectionalDerivative(self._deriv_vr, [self._state_vr[j]], [1.0])
            return J
        J = np.zeros((n, n))
        for j in range(n):
            h = self.fd_step * max(1.0, abs(x[j]))
            xp = np.array(x, float)
            xp[j] += h
            xm = np.array(x, float)
            xm[j] -= h
            J[:, j] = (self._point(t, xp, p) - self._point(t, xm, p)) / (2 * h)
        return J

    def rhs_and_jac(self, t, x, p):
        batch, tb, xb, pb = self._batch(t, x, p)
        f = np.array([self._point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)])
        J = np.array([self._jac_point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)])
        n = self.n_states
        return f.reshape(batch + (n,)), J.reshape(batch + (n, n))

    def jac_x(self, t, x, p):
        return self.rhs_and_jac(t, x, p)[1]

    def derivatives(self, t, x, p, parameter_index: int):
        """``derivatives(t, x, p, c) -> (f, df/dx, df/dt (*b, n), df/dp_c (*b, n))``; df/dt and
        df/dp_c by central differences (time step ``fd_step``·max(1, |t|), parameter step
        ``fd_step``·|value|, or ``fd_step`` at 0)."""
        f, J = self.rhs_and_jac(t, x, p)
        batch, tb, xb, pb = self._batch(t, x, p)
        ft = np.empty((len(tb), self.n_states))
        fp = np.empty((len(tb), self.n_states))
        c = int(parameter_index)
        for k, (ti, xi, pi) in enumerate(zip(tb, xb, pb)):
            h = self.fd_step * max(1.0, abs(ti))
            ft[k] = (self._point(ti + h, xi, pi) - self._point(ti - h, xi, pi)) / (2 * h)
        # group by parameter vector so that each perturbed vector re-initialises the FMU once
        for key in {tuple(q) for q in pb}:
            q = np.array(key)
            sel = np.nonzero(np.all(pb == q, axis=1))[0]
            # relative to the value (krnl2 ~ 1e-8 needs a step of its own size), absolute at 0
            h = self.fd_step * (abs(q[c]) if q[c] != 0 else 1.0)
            qp, qm = q.copy(), q.copy()
            qp[c] += h
            qm[c] -= h
            up = np.array([self._point(tb[k], xb[k], qp) for k in sel])
            dn = np.array([self._point(tb[k], xb[k], qm) for k in sel])
            fp[sel] = (up - dn) / (2 * h)
        n = self.n_states
        return f, J, ft.reshape(batch + (n,)), fp.reshape(batch + (n,))

    def close(self):
        try:
            self._fmu.terminate()
            self._fmu.freeInstance()
        except Exception:  # pragma: no cover
            pass


def fmu_functions(fmu_path, parameter_names=None, settable_names=None) -> FMUModelFunctions:
    """``fmu_functions(path) -> FMUModelFunctions``: the right-hand side of the FMU at ``path``
    through its Model Exchange interface, after checking (one clear :class:`InputError` each) that
    the path is an existing file, an FMU archive with a readable model description, and that the
    FMU has Model Exchange."""
    from pathlib import Path
    from zipfile import is_zipfile

    path = Path(str(fmu_path))
    if not path.is_file():
        raise InputError(f"no FMU file at {str(path)!r}", value=str(path),
                         rule="--fmu names an existing FMI 2.0 .fmu file with Model Exchange",
                         fix="fix the path, or build one with `pysweep build`")
    if not is_zipfile(path):
        raise InputError(f"{str(path)!r} is not an FMU (not a zip archive)", value=str(path),
                         rule="an FMU is a zip archive holding modelDescription.xml",
                         fix="give the path of a .fmu file")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises several types for a broken description
        raise InputError(f"{str(path)!r}: the model description cannot be read ({exc})", value=str(path),
                         rule="an FMU holds a valid modelDescription.xml",
                         fix="rebuild or re-export the FMU") from None
    if md.fmiVersion != "2.0" or md.modelExchange is None:
        raise InputError(f"{str(path)!r} has no FMI 2.0 Model Exchange interface (FMI {md.fmiVersion}, "
                         f"{'co-simulation only' if md.modelExchange is None else 'ME'})", value=str(path),
                         rule="the harmonic balance evaluates the FMU's derivatives, so it needs FMI 2.0 "
                              "Model Exchange",
                         fix="export the FMU with Model Exchange (pysweep build does), or use --model/--mo")
    return FMUModelFunctions(str(path), parameter_names=parameter_names, settable_names=settable_names)


def describe_equations(functions) -> str:
    """One line saying which equations an HBM result was computed from (stored in its settings)."""
    if isinstance(functions, ModelFunctions):
        return (f"model {functions.name}: generated from the Modelica source (rumoca casadi-ode, "
                "interpreted; exact derivatives by CasADi AD)")
    path = getattr(functions, "fmu_path", None)
    if path is not None:
        jac = ("fmi2GetDirectionalDerivative" if getattr(functions, "provides_directional", False)
               else "central differences")
        return (f"FMU {path} (model {functions.name}): Model Exchange fmi2GetDerivatives; Jacobian by "
                f"{jac}; time and parameter derivatives by central differences")
    return f"model functions {type(functions).__name__} ({getattr(functions, 'name', '?')})"
