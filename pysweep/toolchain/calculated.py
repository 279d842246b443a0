"""Parameter values of a compiled model: settable overrides applied, calculated parameters
evaluated from their bindings (the bindings are compiled by the front end as a helper model whose
casadi-ode text is interpreted by ``pysweep.toolchain.safe_codegen``, never executed)."""
from __future__ import annotations

import math

import numpy as np

from pysweep.errors import UnknownNameError
from pysweep.toolchain.safe_codegen import SafeModule, casadi_module, check_model_names


def exec_casadi_module(source: str, name: str) -> SafeModule:
    """Kept name: the module's ``.rhs`` Function, built by ``safe_codegen.casadi_module`` (a
    whitelist interpreter; nothing of the text is executed)."""
    return casadi_module(source, name)


def evaluate_calculated(model, overrides: dict[str, float]) -> dict[str, float]:
    """All parameter values of ``model`` with ``overrides`` applied to the settable ones and the
    calculated ones evaluated from their bindings.

    Raises:
        UnknownNameError: an override names no parameter, or a calculated one.
        InputError: a model variable name is not an identifier, or the generated module holds a
            construct outside the arithmetic whitelist.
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
        calc = casadi_module(model.casadi_calc_source, model.identifier + "__calc").rhs
        n_out = len(model.calc_targets)
        for _ in range(model.calc_depth):
            out = np.asarray(calc(0.0, np.zeros(n_out), np.zeros(0), p)).reshape(-1)
            for (kind, index), value in zip(model.calc_targets, out):
                if kind == "parameter":
                    p[index] = value
    return {n: float(v) for n, v in zip(names, p) if not math.isnan(v)}
