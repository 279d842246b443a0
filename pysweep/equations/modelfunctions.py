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
* :class:`FMUModelFunctions` (slow, generic): any FMI 2.0 or 3.0 Model Exchange FMU through
  ``GetDerivatives`` and ``GetDirectionalDerivative`` (central finite differences when the
  FMU does not provide it), one point at a time.

Both expose ``rhs(t, x, p)`` and ``jac_x(t, x, p)`` with the same shapes, so the HBM and Floquet code
run on either.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from zipfile import is_zipfile

import numpy as np

from pysweep.dynamics.forcing import declared_amplitude, declared_frequency
from pysweep.equations.fmufunctions import FMUModelFunctions
from pysweep.equations.fmufunctions import ParameterLayout as _ParameterLayout
from pysweep.errors import InputError, PysweepError
from pysweep.fmi.check import read_info
from pysweep.provenance import file_sha256
from pysweep.toolchain import resolve_model
from pysweep.toolchain.calculated import evaluate_calculated
from pysweep.toolchain.compiler import compile_model
from pysweep.toolchain.safe_codegen import casadi_ode_function, check_model_names, compile_python

# rumoca's casadi-ode text is never executed: pysweep.toolchain.safe_codegen checks the model's names
# and interprets the text with an arithmetic whitelist (casadi_ode_function); calculated
# parameters are evaluated by pysweep.toolchain.calculated.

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
    exec(compile_python(src, f"<casadi_to_numpy {name}>"), namespace)
    f = namespace[name]
    f.__source__ = src
    return f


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
        forcing_frequency, forcing_amplitude: the parameters the model declares as its forcing
            (``pysweep.dynamics.forcing``), or None.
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
    forcing_frequency: str | None = None  # declared by the model (pysweep.dynamics.forcing)
    forcing_amplitude: str | None = None

    @classmethod
    def from_compiled(cls, model) -> ModelFunctions:
        """Build from a ``pysweep.toolchain.compiler.CompiledModel`` (rumoca ``casadi-ode`` module + bindings)."""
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
        descriptions = {v.name: v.description for v in model.parameters if v.settable}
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
            forcing_frequency=declared_frequency(descriptions),
            forcing_amplitude=declared_amplitude(descriptions),
        )

    @classmethod
    def from_name(cls, model: str, mo_path=None) -> ModelFunctions:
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



def fmu_functions(fmu_path, parameter_names=None, settable_names=None) -> FMUModelFunctions:
    """``fmu_functions(path) -> FMUModelFunctions``: the right-hand side of the FMU at ``path``
    through its Model Exchange interface (FMI 2.0 or 3.0), after checking (one clear
    :class:`InputError` each) that the path is an existing file, an FMU archive with a readable
    model description, and that the FMU has Model Exchange."""
    path = Path(str(fmu_path))
    if not path.is_file():
        raise InputError(f"no FMU file at {str(path)!r}", value=str(path),
                         rule="--fmu names an existing FMI 2.0/3.0 .fmu file with Model Exchange",
                         fix="fix the path, or build one with `pysweep build`")
    if not is_zipfile(path):
        raise InputError(f"{str(path)!r} is not an FMU (not a zip archive)", value=str(path),
                         rule="an FMU is a zip archive holding modelDescription.xml",
                         fix="give the path of a .fmu file")
    try:
        info = read_info(path)
    except Exception as exc:  # fmpy raises several types for a broken description
        raise InputError(f"{str(path)!r}: the model description cannot be read ({exc})", value=str(path),
                         rule="an FMU holds a valid modelDescription.xml",
                         fix="rebuild or re-export the FMU") from None
    if "model-exchange" not in info.identifiers:
        raise InputError(f"{str(path)!r} has no Model Exchange interface (FMI {info.fmi_version}, co-simulation "
                         "only)", value=str(path),
                         rule="the harmonic balance evaluates the FMU's derivatives, so it needs Model Exchange "
                              "(FMI 2.0 or 3.0)",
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
        # the file's name and hash, never the writer's absolute path (results are exchanged)
        return (f"FMU {Path(path).name} (sha256 {file_sha256(path)}, model {functions.name}): Model Exchange "
                "fmi2GetDerivatives; Jacobian by "
                f"{jac}; time and parameter derivatives by central differences")
    return f"model functions {type(functions).__name__} ({getattr(functions, 'name', '?')})"
