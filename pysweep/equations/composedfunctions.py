"""The right-hand side of a composed system (an SSP of component FMUs with Model Exchange) as
Python functions for the harmonic balance, continuation and Floquet code
(``ComposedModelFunctions``), with the call shapes of ``pysweep.equations.modelfunctions.ModelFunctions``
and ``FMUModelFunctions``.

f(t, x, p) is the composed system's right-hand side (``pysweep.fmi.composition``: every unit's
states, the outputs copied to inputs in feedthrough order, every unit's derivatives), evaluated
at a whole batch of points in one compiled call (``pysweep.fmi.me_batch.UnitsEvaluator``) or, under
``PYSWEEP_NO_NATIVE``, point by point (the same FMI calls). The Jacobian ∂f/∂x is central finite
differences of the composed f (relative step ``fd_step``, h_j = fd_step·max(1, |x_j|)), so it
includes the coupling through the connections by construction (the chain rule through the
connections, evaluated numerically); time and parameter derivatives are central differences as
in ``FMUModelFunctions``. A parameter change re-initialises the components whose values change.
"""
from __future__ import annotations

import numpy as np

from pysweep.equations.fmufunctions import FMUModelFunctions
from pysweep.errors import FMICallError
from pysweep.fmi.composed_base import SSPFile
from pysweep.fmi.composition import forcing_of
from pysweep.fmi.derivatives import ComposedDerivatives
from pysweep.fmi.me_batch import units_evaluator


class ComposedModelFunctions(FMUModelFunctions):
    """ComposedModelFunctions(ssp, parameter_names=None, settable_names=None, fd_step=1e-6): the
    right-hand side of the composed system of an ``.ssp`` (module docstring). Parameters are the
    system's names (``Component.name``, or ``name`` alone where unambiguous); ``parameter_names``
    defaults to all of them, ``defaults`` are the SSP parameter set's values."""

    provides_directional = False

    def __init__(self, ssp, parameter_names=None, settable_names=None, fd_step: float = 1e-6):
        self.file = SSPFile.open(ssp)
        comp = self.composition = self.file.composition
        self.fmu_path = str(self.file.path)
        self.state_names = comp.state_names
        self.n_states = len(self.state_names)
        names = tuple(parameter_names or comp.parameter_names)
        self.parameter_names = tuple(comp.parameter(n) for n in names)
        self.settable_names = tuple(comp.parameter(n) for n in (settable_names or names) if n in names)
        self.fd_step = fd_step
        self.n_calls = 0
        self.name = comp.name
        self.forcing_frequency, self.forcing_amplitude = forcing_of(comp)
        self.defaults = {n: comp.defaults.get(n, 0.0) for n in self.parameter_names}
        self._cd = ComposedDerivatives(comp, "hbm")
        self._compiled = units_evaluator(self._cd)
        # per unit: the value references and, for each, where its value comes from (a parameter
        # vector index, or None: the SSP set's value)
        self._vr, self._source, self._fixed, self._counts = [], [], [], []
        for u in comp.units:
            names_u = list(u.values)
            self._counts.append(len(names_u))
            for n in names_u:
                self._vr.append(u.info.variables[n].vr)
                key = u.settable[n]
                self._source.append(self.parameter_names.index(key) if key in self.settable_names else -1)
                self._fixed.append(u.values[n])
        self._vr = np.array(self._vr, dtype=np.uint32)
        self._source = np.array(self._source)
        self._fixed = np.array(self._fixed, dtype=float)
        self._unit_last: list = [None] * len(comp.units)
        self._last_p = None

    def _unit_values(self, P: np.ndarray) -> np.ndarray:
        """(m, n_vr): every unit's values at each parameter vector of ``P`` (m, n_parameters)."""
        V = np.broadcast_to(self._fixed, (len(P), len(self._fixed))).copy()
        given = self._source >= 0
        V[:, given] = P[:, self._source[given]]
        return V

    def _set_parameters(self, p) -> None:
        values = self._unit_values(np.asarray(p, float)[None, :])[0]
        start = 0
        for i, count in enumerate(self._counts):
            part = values[start:start + count]
            if self._unit_last[i] is None or not np.array_equal(part, self._unit_last[i]):
                self._unit_last[i] = None
                self._cd.initialize(i, self._vr[start:start + count], np.ascontiguousarray(part))
                self._unit_last[i] = part.copy()
            start += count

    def _point(self, t, x, p):
        self._set_parameters(p)
        dx = self._cd.at(t, x)
        self.n_calls += 1
        return dx

    def _holds(self, values_row: np.ndarray) -> bool:
        start = 0
        for i, count in enumerate(self._counts):
            if self._unit_last[i] is None or not np.array_equal(values_row[start:start + count], self._unit_last[i]):
                return False
            start += count
        return True

    def _points(self, tb, xb, pb, jacobian: bool = False):
        """f (m, n) and J (m, n, n) or None at the points: in one compiled call, else (or to report
        a failure) point by point."""
        if self._compiled is not None and len(tb):
            V = self._unit_values(pb)
            n0 = self._compiled.n_rhs
            try:
                f, J = self._compiled.evaluate(tb, xb, V, self._vr, self._counts, self._holds(V[0]), bool(jacobian),
                                               self.fd_step)
                start = 0
                for i, count in enumerate(self._counts):
                    self._unit_last[i] = V[-1, start:start + count].copy()
                    start += count
                return f, J
            except FMICallError:  # the point-by-point loop repeats them: its error, or a re-instantiation
                self._unit_last = [None] * len(self._counts)
                self._cd.fresh = [False] * len(self._counts)
            finally:
                self.n_calls += self._compiled.n_rhs - n0
        f = np.array([self._point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)])
        return f, (np.array([self._jac_point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)]) if jacobian else None)

    def close(self):
        cd, self._cd = getattr(self, "_cd", None), None
        if cd is not None:
            cd.close()


def composed_functions(ssp, parameter_names=None, settable_names=None) -> ComposedModelFunctions:
    """``composed_functions(path) -> ComposedModelFunctions`` of an ``.ssp`` whose components all
    have Model Exchange (one InputError otherwise, naming the component)."""
    from pysweep.errors import InputError

    file = SSPFile.open(ssp)
    missing = [u for u in file.composition.units if "model-exchange" not in u.info.identifiers]
    if missing:
        raise InputError(f"component {missing[0].name} ({missing[0].file.path.name}) has no Model Exchange interface",
                         value=missing[0].name, rule="the harmonic balance evaluates the composed system's derivatives, "
                         "so every component needs Model Exchange", fix="use components with Model Exchange")
    return ComposedModelFunctions(ssp, parameter_names=parameter_names, settable_names=settable_names)
