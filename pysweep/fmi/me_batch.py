"""An FMU's right-hand side (and its Jacobian) at many points in one compiled call, for the harmonic
balance on FMUs (``pysweep.equations.fmufunctions.FMUModelFunctions``: ``frf`` / ``stability --fmu``).

``points_evaluator(me)`` wraps an ``MEDerivatives`` instance (``pysweep.fmi.derivatives``) around
``pysweep_me_points`` of the compiled Model Exchange library (``pysweep.fmi.me_native``): per point,
where its parameters differ from the point before, the instance is re-initialised with them as
``MEDerivatives.initialize`` does it (the same FMI calls); then ``SetTime`` /
``SetContinuousStates`` / ``GetDerivatives`` through the FMU's function pointers, and the Jacobian
by ``GetDirectionalDerivative`` (one column per state, as the point-by-point path calls it) or by
central differences with the point-by-point path's steps and arithmetic. The values are those of
the point-by-point path. It is None without the compiled library (no C compiler,
``PYSWEEP_NO_NATIVE``): the caller's point loop is the reference path.

``units_evaluator(cd)`` does the same for a composed system (a ``ComposedDerivatives``): its units
and copy schedule in ``pysweep_me_points_units``, each unit re-initialised where its own
parameter values change, the Jacobian by central differences through the connections.
"""
from __future__ import annotations

import ctypes

import numpy as np

from pysweep.fmi.me_native import _CALLS, Control, Model, Unit, fmu_unit, me_loop

NONE, DIRECTIONAL, DIFFERENCES = 0, 1, 2
_INIT = {"2": ("fmi2Reset", "fmi2SetupExperiment", "fmi2SetReal", "fmi2EnterInitializationMode",
               "fmi2ExitInitializationMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode"),
         "3": ("fmi3Reset", None, "fmi3SetFloat64", "fmi3EnterInitializationMode", "fmi3ExitInitializationMode",
               "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode")}


def _address(dll, name):
    fn = None if name is None else getattr(dll, name, None)
    return 0 if fn is None else ctypes.cast(fn, ctypes.c_void_p).value


class PointsEvaluator:
    """PointsEvaluator(me, loop): ``evaluate`` (module docstring); ``n_rhs`` counts the right-hand
    sides evaluated, ``n_inits`` the re-initialisations."""

    def __init__(self, me, loop: dict):
        self.me, self.loop = me, loop
        self.n = me.n_states
        self._ctl = Control()
        self._inst = None
        self._work = np.zeros(3 * max(self.n, 1))
        self._done = ctypes.c_size_t(0)
        self.n_inits = 0

    @property
    def n_rhs(self) -> int:
        return self._ctl.n_rhs

    def _model(self):
        inst = self.me._inst
        if inst is not self._inst:  # made again after a failed reset: its own function pointers
            self._inst = inst
            self._units = (Unit * 1)(fmu_unit(inst))
            self._m = Model(self._units, 1, self.n)
            dll, v = inst._fmu.dll, inst.fmi_version[0]
            self._dd = _address(dll, f"fmi{v}GetDirectionalDerivative")
            self._init = np.array([_address(dll, name) for name in _INIT[v]], dtype=np.uintp)
        return self._m

    def evaluate(self, t, x, values, vr, same_first: bool, jacobian: int, fd_step: float, unknowns, knowns):
        """f (m, n) and, for ``jacobian`` DIRECTIONAL or DIFFERENCES, J (m, n, n) at the points
        (t[k], x[k]) with the parameter values ``values[k]`` (value references ``vr``; set by a
        re-initialisation where they change, and at the first point unless ``same_first``).
        Raises FMICallError; the instance then needs a re-initialisation."""
        model = self._model()
        m = len(t)
        t = np.ascontiguousarray(t, dtype=np.float64)
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(m, self.n)
        values = np.ascontiguousarray(values, dtype=np.float64).reshape(m, -1)
        vr = np.ascontiguousarray(vr, dtype=np.uint32)
        f = np.empty((m, self.n))
        J = np.empty((m, self.n, self.n)) if jacobian else np.empty((1, 1, 1))
        if jacobian == DIRECTIONAL and not self._dd:
            jacobian = DIFFERENCES
        u = np.ascontiguousarray(unknowns, dtype=np.uint32)
        k = np.ascontiguousarray(knowns, dtype=np.uint32)
        st = self.loop["points"](ctypes.byref(model), ctypes.byref(self._ctl), self._init.ctypes.data,
                                 1 if self.me._fresh else 0, 1 if same_first else 0, vr.ctypes.data, len(vr),
                                 values.ctypes.data, m, t.ctypes.data, x.ctypes.data, f.ctypes.data, J.ctypes.data,
                                 int(jacobian), self._dd, u.ctypes.data, k.ctypes.data, float(fd_step),
                                 self._work.ctypes.data, ctypes.byref(self._done))
        self.n_inits += self._ctl.n_steps
        if self._ctl.n_steps:
            self.me._fresh = False
        if st:
            c, i = self._ctl, int(self._done.value)
            detail = f"t = {float(t[i]):.17g}, x = {x[i].tolist()}" if c.call == 2 else ""
            raise self._inst.error(_CALLS[c.call], c.status, detail)
        return f, (J if jacobian else None)


def points_evaluator(me) -> PointsEvaluator | None:
    """The compiled evaluator of ``me`` (an ``MEDerivatives``), or None (the point-by-point path)."""
    loop = me_loop()
    return None if loop is None else PointsEvaluator(me, loop)


class UnitsEvaluator(PointsEvaluator):
    """UnitsEvaluator(derivatives, loop): ``PointsEvaluator.evaluate`` for a composed system
    (``pysweep.fmi.derivatives.ComposedDerivatives``): its units and copy schedule in
    ``pysweep_me_points_units``, each unit re-initialised where its own values change; the
    Jacobian by central differences through the copy schedule (``DIFFERENCES``) or none."""

    def __init__(self, derivatives, loop: dict):
        super().__init__(derivatives, loop)
        self.cd, self._insts = derivatives, None

    def _model(self):
        insts = list(self.cd.instances)
        if insts != self._insts:  # made again after a failed reset: their own function pointers
            self._insts = insts
            self._units = (Unit * len(insts))(*(fmu_unit(inst, off) for inst, off in zip(insts, self.cd.offsets)))
            self._m = Model(self._units, len(insts), self.n)
            self.cd.schedule.attach(self._m)
            self._init = np.array([_address(inst._fmu.dll, name) for inst in insts
                                   for name in _INIT[inst.fmi_version[0]]], dtype=np.uintp)
        return self._m

    def evaluate(self, t, x, values, vr, n_vr_unit, same_first: bool, jacobian: int, fd_step: float):
        """f (m, n) and, for ``jacobian`` DIFFERENCES, J (m, n, n) at the points (t[k], x[k]) with
        the units' parameter values ``values[k]`` (value references ``vr``, unit u owning
        ``n_vr_unit[u]`` of them in turn). Raises FMICallError; the units then need a
        re-initialisation."""
        model = self._model()
        m = len(t)
        t = np.ascontiguousarray(t, dtype=np.float64)
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(m, self.n)
        values = np.ascontiguousarray(values, dtype=np.float64).reshape(m, -1)
        vr = np.ascontiguousarray(vr, dtype=np.uint32)
        counts = np.ascontiguousarray(n_vr_unit, dtype=np.uintp)
        fresh = np.array([1 if f else 0 for f in self.cd.fresh], dtype=np.intc)
        f = np.empty((m, self.n))
        J = np.empty((m, self.n, self.n)) if jacobian else np.empty((1, 1, 1))
        none = np.zeros(1, dtype=np.uint32)
        st = self.loop["points_units"](ctypes.byref(model), ctypes.byref(self._ctl), self._init.ctypes.data,
                                       fresh.ctypes.data, 1 if same_first else 0, vr.ctypes.data, counts.ctypes.data,
                                       len(vr), values.ctypes.data, m, t.ctypes.data, x.ctypes.data, f.ctypes.data,
                                       J.ctypes.data, DIFFERENCES if jacobian else NONE, None, none.ctypes.data,
                                       none.ctypes.data, float(fd_step), self._work.ctypes.data,
                                       ctypes.byref(self._done))
        self.n_inits += self._ctl.n_steps
        self.cd.fresh = [bool(v) for v in fresh]
        if st:
            c, i = self._ctl, int(self._done.value)
            detail = f"t = {float(t[i]):.17g}, x = {x[i].tolist()}" if c.call == 2 else ""
            raise self._insts[c.unit].error(_CALLS[c.call], c.status, detail)
        return f, (J if jacobian else None)


def units_evaluator(derivatives) -> UnitsEvaluator | None:
    """The compiled evaluator of a ``ComposedDerivatives``, or None (the point-by-point path)."""
    loop = me_loop()
    return None if loop is None else UnitsEvaluator(derivatives, loop)
