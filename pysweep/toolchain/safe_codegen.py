"""Text derived from a model file, used without executing it.

A ``.mo`` file is input, never code. Three things read text that comes from it:

* ``check_identifier``: every variable name must be a (dotted, indexed) identifier
  ``[A-Za-z_][A-Za-z0-9_]*``; generated code (C, XML, rumoca's casadi-ode Python) embeds the
  names, and a Modelica quoted identifier such as ``',__import__("os").system(...),'`` would
  otherwise become code.
* ``constant_value``: a parameter's constant binding (``8/3``, ``2*10^-3``) evaluated in floating
  point by a walk over a whitelisted AST (numbers, + - * / ^, unary signs): bounded size, no integer
  powers (``10^(10^10)`` overflows at once instead of building a 10^10-digit integer), non-finite
  results refused.
* ``casadi_ode_function``: rumoca's ``casadi-ode`` module turned into a CasADi ``Function``
  without ``exec``: module constants read as literals, names checked, and the body of
  ``_build_rhs`` interpreted statement by statement with a whitelist of scalar arithmetic on
  ``x[i]``, ``p[i]``, ``P[i]``, ``t`` and numbers, the solve dialect's math functions, and
  ``out[i] = ...``. (The interpreter is helper G's from ``pysweep/equations/modelfunctions.py``, moved here
  so that the build's calculated parameters and the HBM functions share one.)
"""
from __future__ import annotations

import ast
import math
import os
import re
import threading

from pysweep.errors import InputError

# CPython 3.11.7 can raise "SystemError: AST constructor recursion depth mismatch" when two threads
# build ASTs at once (python/cpython gh-106905; the paper's task graph parses model code on client
# threads): every parse and compile of pysweep goes through this lock
_AST_LOCK = threading.Lock()


def _new_lock_in_child() -> None:  # a fork (the front end's limits) while another thread held it
    global _AST_LOCK
    _AST_LOCK = threading.Lock()


os.register_at_fork(after_in_child=_new_lock_in_child)


_SPURIOUS = "AST constructor recursion depth mismatch"
AST_RETRIES = 3


def parse_python(source: str, **keywords) -> ast.AST:
    """ast.parse(source, **keywords), one thread at a time (see _AST_LOCK). The lock covers pysweep's
    parses only: Python 3.11's traceback formatting also parses (its carets), in whatever thread logs
    an error, so gh-106905's spurious SystemError can still reach a parse here. It says nothing about
    the source (the depth counter is shared between threads), so the parse is repeated, up to
    AST_RETRIES times."""
    for _ in range(AST_RETRIES):
        try:
            with _AST_LOCK:
                return ast.parse(source, **keywords)
        except SystemError as exc:
            if _SPURIOUS not in str(exc):
                raise
    with _AST_LOCK:
        return ast.parse(source, **keywords)


def compile_python(source: str, filename: str, mode: str = "exec"):
    """compile(source, filename, mode), one thread at a time (see _AST_LOCK)."""
    with _AST_LOCK:
        return compile(source, filename, mode)

_NAME_PART = r"[A-Za-z_][A-Za-z0-9_]*"
# The project's mangling: hierarchical (a.b) and array (x[1], x[1,2]) names are joined from
# identifier parts; nothing else (no quotes, spaces, parentheses, backslashes) is accepted.
_NAME_RE = re.compile(rf"{_NAME_PART}(?:\[\d+(?:,\d+)*\])?(?:\.{_NAME_PART}(?:\[\d+(?:,\d+)*\])?)*")


def is_identifier(name) -> bool:
    return isinstance(name, str) and _NAME_RE.fullmatch(name) is not None


def check_identifier(name, kind: str = "variable") -> str:
    """Refuse a model variable name that is not a (dotted, indexed) identifier
    ``[A-Za-z_][A-Za-z0-9_]*`` (a Modelica quoted identifier such as ``'a b'`` or one holding
    quotes or parentheses is refused: generated code embeds the names)."""
    if not is_identifier(name):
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


# --------------------------------------------------------------------------------------------
# constant bindings
# --------------------------------------------------------------------------------------------

MAX_CONSTANT_CHARS = 2000
MAX_CONSTANT_NODES = 400


class ConstantError(ValueError):
    """A constant expression that is arithmetic but has no finite float value (overflow, 0/0, a
    negative number to a fractional power) or is too large to evaluate; ``reason`` says which."""

    def __init__(self, text: str, reason: str):
        self.text, self.reason = text, reason
        super().__init__(f"{text}: {reason}")


def _float_pow(a: float, b: float) -> float:
    # math.pow, unlike **, never returns a complex number and raises on overflow
    return math.pow(a, b)


_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: _float_pow}


def constant_value(text: str | None) -> float | None:
    """The float value of ``text`` if it is a constant arithmetic expression (numbers, ``+ - * /``,
    ``^`` or ``**``, parentheses, unary signs), else ``None`` (it names something: not a constant).

    Every intermediate is a float (exponents are bounded by the float range: ``10^(10^10)`` is an
    overflow, found in microseconds). At most ``MAX_CONSTANT_CHARS`` characters and
    ``MAX_CONSTANT_NODES`` syntax nodes.

    Raises:
        ConstantError: arithmetic without a finite value, or an expression over the size limits.
    """
    if text is None:
        return None
    text = text.strip()
    if len(text) > MAX_CONSTANT_CHARS:
        raise ConstantError(text[:60] + "...", f"longer than {MAX_CONSTANT_CHARS} characters")
    try:
        tree = parse_python(text.replace("^", "**"), mode="eval")
    except (SyntaxError, RecursionError, MemoryError, ValueError):
        return None
    nodes = list(ast.walk(tree))
    allowed = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.USub, ast.UAdd, *_BINARY)
    if not all(isinstance(n, allowed) for n in nodes):
        return None
    if any(isinstance(n, ast.Constant) and type(n.value) not in (int, float) for n in nodes):
        return None  # a string or boolean: not arithmetic
    if len(nodes) > MAX_CONSTANT_NODES:
        raise ConstantError(text, f"more than {MAX_CONSTANT_NODES} terms")

    def value(node) -> float:
        if isinstance(node, ast.Expression):
            return value(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)  # big integer literals overflow here, not later
        if isinstance(node, ast.UnaryOp):
            v = value(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        return _BINARY[type(node.op)](value(node.left), value(node.right))

    try:
        result = value(tree)
    except OverflowError:
        raise ConstantError(text, "the value overflows the float range (|x| > 1.8e308)") from None
    except ZeroDivisionError:
        raise ConstantError(text, "division by zero") from None
    except ValueError:
        raise ConstantError(text, "no real value (a negative number to a fractional power)") from None
    except RecursionError:
        raise ConstantError(text, "nested too deeply") from None
    if not math.isfinite(result):
        raise ConstantError(text, f"the value is {result}, not a finite number")
    return result


# --------------------------------------------------------------------------------------------
# rumoca casadi-ode module -> CasADi Function, never executed
# --------------------------------------------------------------------------------------------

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
        self.env = {"t": self.t, "inf": float("inf"), "nan": float("nan"), "pi": math.pi}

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
        tree = parse_python(source, filename=f"<rumoca casadi-ode {name}>")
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


class SafeModule:
    """What the old ``exec`` of the module was used for: ``.rhs``, the Function."""

    def __init__(self, rhs):
        self.rhs = rhs


def casadi_module(source: str, name: str) -> SafeModule:
    """The casadi-ode module's ``rhs`` (as ``.rhs``) built by :func:`casadi_ode_function`, never
    by ``exec``."""
    return SafeModule(casadi_ode_function(source, name))
