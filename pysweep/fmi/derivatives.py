"""The right-hand side of an FMU's Model Exchange interface at given points, for the equations
layer (``pysweep.equations.fmufunctions.FMUModelFunctions``: harmonic balance on any ME FMU): parameters set
before initialisation, then ``SetTime`` / ``SetContinuousStates`` / ``GetDerivatives`` per point,
and directional derivatives where the FMU provides them. Every FMI call and handle stays here."""
from __future__ import annotations

import numpy as np

from pysweep.errors import FMICallError
from pysweep.fmi.file import FMUFile
from pysweep.fmi.instance import open_instance


class MEDerivatives:
    """MEDerivatives(fmu_file, name="hbm"): one Model Exchange instance of ``fmu_file``, evaluated
    point by point. ``initialize(vr, values)`` sets the values (parameters) and initialises, from a
    reset (a re-instantiation if the reset fails) unless the instance is fresh; ``at(t, x)`` is
    dx/dt (a new array); ``directional(unknowns, knowns, seed)`` is ∂unknowns/∂knowns · seed."""

    def __init__(self, fmu_file: FMUFile, name: str = "hbm"):
        self.file, self.name = fmu_file, name
        self.n_states = len(fmu_file.info.states)
        self.provides_directional = bool(fmu_file.model_description.modelExchange.providesDirectionalDerivative)
        self._x = np.zeros(self.n_states)
        self._dx = np.zeros(self.n_states)
        self._open()

    def _open(self) -> None:
        self._inst = open_instance(self.file, "model-exchange", self.name)
        self._settime, self._setx, self._getdx = self._inst.raw_me
        self._fresh = True

    def initialize(self, vr: np.ndarray, values: np.ndarray) -> None:
        # set before initialisation so that fixed and tunable parameters alike are accepted; every
        # change starts from a reset (re-instantiation if the reset fails), whatever failed before
        if not self._fresh:
            try:
                self._inst.reset()
            except FMICallError:
                self._inst.free()
                self._open()
        self._fresh = False
        self._inst.initialize(None, 0.0, vr.ctypes.data, values.ctypes.data, len(vr))

    def at(self, t: float, x) -> np.ndarray:
        c, inst = self._inst.c, self._inst
        self._x[:] = x
        st = self._settime(c, float(t))
        if st > 1:
            inst.check("SetTime", st)
        st = self._setx(c, self._x.ctypes.data, self.n_states)
        if st > 1:
            inst.check("SetContinuousStates", st)
        st = self._getdx(c, self._dx.ctypes.data, self.n_states)
        if st > 1:
            inst.check("GetDerivatives", st, f"t = {float(t):.17g}, x = {self._x.tolist()}")
        return self._dx.copy()

    def directional(self, unknowns, knowns, seed) -> np.ndarray:
        return self._inst.directional_derivative(unknowns, knowns, seed)

    def close(self) -> None:
        inst, self._inst = getattr(self, "_inst", None), None
        if inst is not None:
            inst.free()


class ComposedDerivatives:
    """ComposedDerivatives(composition, name="hbm"): the right-hand side of a composed system
    (``pysweep.fmi.composition``) at given points, for the equations layer
    (``pysweep.equations.composedfunctions``): one Model Exchange instance per component,
    ``initialize(i, vr, values)`` re-initialises component i with its values (from a reset, a
    re-instantiation if the reset fails, unless fresh), ``at(t, x)`` is dx/dt of the whole system
    (every unit's states, the copy schedule, every unit's derivatives)."""

    def __init__(self, composition, name: str = "hbm"):
        from pysweep.fmi.composition import CopySchedule

        self.composition, self.name = composition, name
        self.schedule = CopySchedule(composition)
        self.n_states = composition.n_states
        self.offsets = [u.offset for u in composition.units]
        self._x = np.zeros(self.n_states)
        self._dx = np.zeros(self.n_states)
        self.instances = [None] * len(composition.units)
        self.fresh = [True] * len(composition.units)
        for i in range(len(composition.units)):
            self._open(i)

    def _open(self, i: int) -> None:
        unit = self.composition.units[i]
        if self.instances[i] is not None:
            self.instances[i].free()
        self.instances[i] = open_instance(unit.file, "model-exchange", f"{self.name}_{unit.name}")
        self.fresh[i] = True

    def initialize(self, i: int, vr: np.ndarray, values: np.ndarray) -> None:
        if not self.fresh[i]:
            try:
                self.instances[i].reset()
            except FMICallError:
                self._open(i)
        self.fresh[i] = False
        self.instances[i].initialize(None, 0.0, vr.ctypes.data, values.ctypes.data, len(vr))

    def at(self, t: float, x) -> np.ndarray:
        from pysweep.fmi.composition import units_rhs

        self._x[:] = x
        units_rhs(self.instances, self.offsets, self.schedule, float(t), self._x, self._dx)
        return self._dx.copy()

    def close(self) -> None:
        insts, self.instances = getattr(self, "instances", []), []
        for inst in insts:
            if inst is not None:
                inst.free()
