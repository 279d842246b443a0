"""Parameter values of a compiled model: settable overrides applied, calculated parameters
evaluated from their bindings (the bindings are compiled by the front end as a helper model)."""
from __future__ import annotations

import math
import types

import numpy as np

from pysweep.errors import UnknownNameError


def exec_casadi_module(source: str, name: str) -> types.ModuleType:
    module = types.ModuleType(name)
    exec(compile(source, f"<rumoca casadi-ode {name}>", "exec"), module.__dict__)
    return module


def evaluate_calculated(model, overrides: dict[str, float]) -> dict[str, float]:
    """All parameter values of ``model`` with ``overrides`` applied to the settable ones and the
    calculated ones evaluated from their bindings.

    Raises:
        UnknownNameError: an override names no parameter, or a calculated one.
    """
    names = model.parameter_names
    settable = [v.name for v in model.parameters if v.settable]
    for key in overrides:
        if key not in settable:
            raise UnknownNameError(key, "settable parameter", settable)
    p = np.array([0.0 if v.value is None else v.value for v in model.parameters])
    for key, val in overrides.items():
        p[names.index(key)] = float(val)
    if model.casadi_calc_source:
        calc = exec_casadi_module(model.casadi_calc_source, model.identifier + "__calc").rhs
        n_out = len(model.calc_targets)
        for _ in range(model.calc_depth):
            out = np.asarray(calc(0.0, np.zeros(n_out), np.zeros(0), p)).reshape(-1)
            for (kind, index), value in zip(model.calc_targets, out):
                if kind == "parameter":
                    p[index] = value
    return {n: float(v) for n, v in zip(names, p) if not math.isnan(v)}
