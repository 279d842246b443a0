"""The right-hand side of any Model Exchange FMU (FMI 2.0 or 3.0) as Python functions, for the
harmonic balance, continuation and Floquet code (``FMUModelFunctions``), on the FMI access layer
``pysweep.fmi``. Re-exported by ``pysweep.equations.modelfunctions``, next to the generated
``ModelFunctions``, with the same call shapes.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pysweep.dynamics.forcing import declared_amplitude, declared_frequency
from pysweep.errors import FMICallError, InputError, UnknownNameError
from pysweep.fmi.derivatives import MEDerivatives
from pysweep.fmi.file import FMUFile
from pysweep.fmi.me_batch import DIFFERENCES, DIRECTIONAL, points_evaluator


class ParameterLayout:
    """Name -> index helpers shared by both right-hand-side providers (this module's FMU functions
    and ``pysweep.equations.modelfunctions.ModelFunctions``); they need the attributes ``state_names``,
    ``parameter_names``, ``settable_names`` and ``defaults``."""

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


class FMUModelFunctions(ParameterLayout):
    """``FMUModelFunctions(fmu_path)``: the right-hand side of any FMI 2.0 or 3.0 Model Exchange FMU,
    point by point through ``GetDerivatives``; ``jac_x`` through ``GetDirectionalDerivative`` when the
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
        if not Path(str(fmu_path)).is_file():
            raise InputError(f"no FMU file at {str(fmu_path)!r}", value=str(fmu_path),
                             rule="the path of an existing .fmu file with Model Exchange (FMI 2.0 or 3.0)",
                             fix="build one with pysweep.toolchain.builder.build_fmu(...) or fix the path")
        self.file = FMUFile(fmu_path)
        self.fmu_path = str(self.file.path)
        info = self.file.info
        if "model-exchange" not in info.identifiers:
            raise InputError(f"{fmu_path} has no Model Exchange interface", value=str(fmu_path),
                             rule="FMUModelFunctions needs a Model Exchange FMU (FMI 2.0 or 3.0)",
                             fix="build the FMU with Model Exchange (pysweep.toolchain.builder.build_fmu does)")
        v = info.variables
        self.state_names = info.states
        self.n_states = len(self.state_names)
        self.parameter_names = tuple(parameter_names or info.parameters)
        self.settable_names = tuple(n for n in (settable_names or self.parameter_names) if n in info.parameters)
        self.fd_step = fd_step
        self.n_calls = 0
        self._me = MEDerivatives(self.file, "hbm")
        self._compiled = points_evaluator(self._me)  # None: the point-by-point loop (the reference path)
        self.provides_directional = self._me.provides_directional
        self._deriv_vr = [v[d].vr for d in info.derivatives]
        self._state_vr = [v[n].vr for n in self.state_names]
        self._last_p = None
        self.name = info.model_name
        descriptions = {n: v[n].description for n in self.settable_names}
        self.forcing_frequency, self.forcing_amplitude = declared_frequency(descriptions), declared_amplitude(descriptions)
        # a calculated parameter has no start value: the FMU computes it and the entry is ignored
        self.defaults = {n: (v[n].start if n in v and v[n].start is not None else 0.0) for n in self.parameter_names}

    def _set_parameters(self, p):
        p = tuple(float(q) for q in p)
        if p == self._last_p:
            return
        names = list(self.settable_names)
        vrs = np.array([self.file.info.variables[n].vr for n in names], dtype=np.uint32)
        vals = np.array([p[self.parameter_names.index(n)] for n in names], dtype=float)
        self._last_p = None
        self._me.initialize(vrs, vals)
        self._last_p = p

    def _point(self, t, x, p):
        self._set_parameters(p)
        dx = self._me.at(t, x)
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

    def _points(self, tb, xb, pb, jacobian: bool = False):
        """f (m, n) and J (m, n, n) or None at the points: in one compiled call (``pysweep.fmi.me_batch``:
        the same FMU calls, the same values), else (or to report a failure) point by point."""
        if self._compiled is not None and len(tb):
            if not hasattr(self, "_settable_vr"):
                self._settable_vr = [self.file.info.variables[n].vr for n in self.settable_names]
                self._settable_index = [self.parameter_names.index(n) for n in self.settable_names]
            mode = (DIRECTIONAL if self.provides_directional else DIFFERENCES) if jacobian else 0
            n0 = self._compiled.n_rhs
            try:
                f, J = self._compiled.evaluate(tb, xb, pb[:, self._settable_index], self._settable_vr,
                                               self._last_p == tuple(float(q) for q in pb[0]), mode, self.fd_step,
                                               self._deriv_vr, self._state_vr)
                self._last_p = tuple(float(q) for q in pb[-1])
                return f, J
            except FMICallError:  # the point-by-point loop repeats them: its error, or a re-instantiation
                self._last_p, self._me._fresh = None, False
            finally:
                self.n_calls += self._compiled.n_rhs - n0
        f = np.array([self._point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)])
        return f, (np.array([self._jac_point(ti, xi, pi) for ti, xi, pi in zip(tb, xb, pb)]) if jacobian else None)

    def rhs(self, t, x, p):
        batch, tb, xb, pb = self._batch(t, x, p)
        return self._points(tb, xb, pb)[0].reshape(batch + (self.n_states,))

    def _jac_point(self, t, x, p):
        n = self.n_states
        if self.provides_directional:
            self._point(t, x, p)
            J = np.zeros((n, n))
            for j in range(n):
                J[:, j] = self._me.directional(self._deriv_vr, [self._state_vr[j]], [1.0])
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
        f, J = self._points(tb, xb, pb, jacobian=True)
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
        c = int(parameter_index)
        h = self.fd_step * np.maximum(1.0, np.abs(tb))
        ft = (self._points(tb + h, xb, pb)[0] - self._points(tb - h, xb, pb)[0]) / (2 * h[:, None])
        # relative to the value (krnl2 ~ 1e-8 needs a step of its own size), absolute at 0; the points
        # of one parameter vector are consecutive in the HBM's batches: one re-initialisation per vector
        q = pb[:, c]
        h = self.fd_step * np.where(q != 0, np.abs(q), 1.0)
        qp, qm = pb.copy(), pb.copy()
        qp[:, c] += h
        qm[:, c] -= h
        fp = (self._points(tb, xb, qp)[0] - self._points(tb, xb, qm)[0]) / (2 * h[:, None])
        n = self.n_states
        return f, J, ft.reshape(batch + (n,)), fp.reshape(batch + (n,))

    def close(self):
        me, self._me = getattr(self, "_me", None), None
        if me is not None:
            me.close()
