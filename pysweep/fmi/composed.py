"""A system of connected component FMUs (an SSP file) as one dynamical system: the components'
Model Exchange interfaces integrated as one ODE (``ComposedSystem``), with the system interface of
``pysweep.dynamics`` (``System``, ``Ensemble``, ``Forced``), so that every time-domain analysis
runs on it unchanged.

The right-hand side at (t, x): every unit gets t and its slice of x (``SetTime`` /
``SetContinuousStates``); the copy schedule (``pysweep.fmi.composition``) reads the outputs that
feed inputs and writes those inputs in the order of the feedthrough graph; then every unit's
derivatives are read. There is no approximation in the coupling: with the components of
``pysweep compose`` it is the monolithic model's right-hand side term for term, and the
integration is the one of ``FMUSystem``'s Model Exchange interface: DOP853 at rtol = atol =
tolerance, in C (``pysweep.fmi.me_native``, the copy schedule inside the loop; the units fused
into one library with it from their sources when they are pysweep's FMI 2.0 FMUs,
``pysweep.fmi.fused``, else called through their binaries) or, with
``PYSWEEP_NO_NATIVE`` set or without a C compiler, scipy's DOP853 from Python (the reference path,
the same FMI calls). Components with event indicators are refused (no event handling across
components); an FMU that asks for event mode after a step fails the run, saying so.

``open_composed(ssp)`` chooses the interface: Model Exchange when every component has it (exact),
else the co-simulation master of ``pysweep.fmi.composed_cs`` (a stated macro step and input
extrapolation). ``pysweep.fmi.composed_base.SSPFile`` is the SSP read once per content (its ``Composition``, its
``ModelInfo``); ``worker_composed`` is a worker process's reused instance, which
``pysweep.fmi.system.SystemSpec`` opens for an ``.ssp`` as it does for an FMU.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pysweep.errors import FMICallError, InputError, PysweepError, UnknownNameError
from pysweep.fmi.composed_base import ComposedBase, SSPFile
from pysweep.fmi.composed_cs import CoSimulatedSystem
from pysweep.fmi.composition import CS, ME, CopySchedule, units_rhs
from pysweep.fmi.fused import FusedLibrary, fused_library, mismatch
from pysweep.fmi.integrate import MEIntegrator
from pysweep.fmi.me_native import NativeMEIntegrator, me_loop

FUSED_NAME = ("pysweep DOP853 (compiled, scipy's algorithm; the units fused from their sources), "
              "rtol = atol = tolerance")


class ComposedReference(MEIntegrator):
    """The reference path of a composed system: scipy's DOP853 (``MEIntegrator``) on the right-hand
    side of module docstring, evaluated from Python with the same FMI calls as the compiled loop."""

    def __init__(self, instances, schedule: CopySchedule, tolerance: float):
        self.instances, self.schedule, self.tolerance = list(instances), schedule, float(tolerance)
        self.instance = self  # MEIntegrator.advance asks it for completed_step()
        self.offsets = np.cumsum([0] + [i.n_states for i in self.instances]).tolist()
        self.n = self.offsets[-1]
        self._x = np.zeros(self.n)
        self._dx = np.zeros(self.n)
        self.h = None
        self.n_rhs = 0

    def rhs(self, t: float, x) -> np.ndarray:
        self._x[:] = x
        units_rhs(self.instances, self.offsets, self.schedule, t, self._x, self._dx)
        self.n_rhs += 1
        return self._dx.copy()

    def completed_step(self) -> bool:
        for inst in self.instances:
            if inst.completed_step():
                return True
        return False


@dataclass(frozen=True)
class ComposedSnapshot:
    """The state of a composed system (its state vector and step-size memory, ``handle``), the time
    and the owner's id; ``serialized``: the same as bytes, to restore into a clone."""

    handle: object
    t: float
    owner: int
    serialized: bytes | None = None


REFERENCE = "pysweep DOP853 (scipy), rtol = atol = tolerance, on the composed right-hand side"


class ComposedSystem(ComposedBase):
    """ComposedSystem(ssp, *, parameters=None, tolerance=1e-8, states=None,
    forcing_frequency=None, forcing_amplitude=None, instance_name=None)

    The components of an SSP integrated as one ODE through their Model Exchange interfaces (module
    docstring). The system interface of ``FMUSystem`` (``configure``, ``set_parameters``,
    ``reinit``, ``advance``, ``advance_to``, ``record``, ``state``, ``state_and_derivative``,
    ``read``, ``write``, ``snapshot``/``restore``, ``clone``, ``ensemble``) with the system's names
    (``pysweep.fmi.composition``): parameters as ``Component.name`` or ``name`` alone where only
    one component has it.

    Keywords:
        ssp: path of the ``.ssp`` (or an ``SSPFile``).
        parameters: ``{name: value}`` over the SSP's default parameter set (applied at every
            ``reinit``).
        tolerance: rtol = atol of the DOP853 integration (default 1e-8).
        states: the state order (a permutation of the system's states; default the composition's).
        forcing_frequency, forcing_amplitude: as ``FMUSystem`` (default: the ones the components
            declare).

    Raises:
        InputError: the SSP breaks a rule of ``pysweep.fmi.ssp.check_system``, a component has no
            Model Exchange interface or declares event indicators.
        UnknownNameError: a parameter or state name the system does not have.
    """

    interface = ME

    def __init__(self, ssp, *, parameters: dict | None = None, tolerance: float = 1e-8, states=None,
                 forcing_frequency: str | None = None, forcing_amplitude: str | None = None,
                 instance_name: str | None = None, interface: str | None = None):
        self._open_file(ssp)
        comp = self.composition
        if interface not in (None, ME):
            raise InputError(f"ComposedSystem integrates Model Exchange interfaces, not {interface!r}",
                             value=interface, rule="interface='model-exchange' (or open_composed(..., interface=...))",
                             fix="pysweep.fmi.composed.open_composed(ssp, interface='co-simulation')")
        missing = [u.name for u in comp.units if ME not in u.info.identifiers]
        if missing:
            raise InputError(f"component {missing[0]} ({comp.units[comp.unit_index(missing[0])].file.path.name}) has no "
                             "Model Exchange interface", value=missing[0],
                             rule="the Model Exchange composition integrates every component's derivatives",
                             fix="use the co-simulation master (interface='co-simulation', --interface co-simulation)")
        self.tolerance = float(tolerance)
        if not (self.tolerance > 0 and np.isfinite(self.tolerance)):
            raise InputError(f"tolerance {tolerance!r} is not a positive number", value=tolerance,
                             rule="0 < tolerance", fix="e.g. tolerance=1e-8")
        self.interface_reason = ("every component has Model Exchange: their derivatives integrated as one ODE, "
                                 "outputs copied to inputs in feedthrough order (exact coupling)")
        self._set_states(states)
        self.parameter_names = comp.parameter_names
        self.omega_name, self.amplitude_name = self._forcing(forcing_frequency, forcing_amplitude)
        self.parameters: dict[str, float] = {}
        self.configure(parameters or {})
        self.instance_name = instance_name or comp.name
        self.t = 0.0
        self.n_steps = self.n_reinits = self.n_reinstantiations = 0
        self._schedule = CopySchedule(comp)
        self._instantiate_units()
        self._make_integrator()
        self.reinit()

    # ------------------------------------------------------------------ set-up
    def _set_states(self, names) -> None:
        comp = self.composition
        if names is None:
            names = list(comp.state_names)
        names = list(names)
        if sorted(names) != sorted(comp.state_names):
            bad = next((n for n in names if n not in comp.state_names), None)
            if bad is not None:
                raise UnknownNameError(bad, "state", list(comp.state_names))
            raise InputError(f"a composed system needs all its states {list(comp.state_names)}, got {names}",
                             value=names, rule="a permutation of the system's states",
                             fix="omit states= (the composition's order) or list every state")
        self.state_names = tuple(names)
        self._perm = np.array([comp.state_names.index(n) for n in names])
        self.derivative_names = tuple(f"der({n})" for n in names)
        default = []
        for n in names:
            i, local = comp.owner[n]
            start = comp.units[i].info.variables[local].start
            default.append(0.0 if start is None else float(start))
        self.default_state = np.array(default)
        self._x = np.zeros(comp.n_states)
        self._velocity_map = None

    def _instantiate_units(self) -> None:
        """The units' instances: from the fused library (``pysweep.fmi.fused``) when it builds and
        instantiates, else from their binaries (the reason kept for the settings)."""
        comp = self.composition
        native = not os.environ.get("PYSWEEP_NO_NATIVE") and me_loop() is not None
        self._fused = (fused_library(comp.units, self._schedule.ops) if native else
                       FusedLibrary(None, reason="the compiled loop is not used"))
        if self._fused.available:
            why = mismatch(comp.units, self._fused, [self._unit_values(i) for i in range(len(comp.units))])
            if why is not None:
                self._fused = FusedLibrary(None, reason=why)
        if self._fused.available:
            try:
                for i in range(len(comp.units)):
                    self._instantiate(i)
                return
            except FMICallError as exc:
                self._fused = FusedLibrary(None, reason=f"a unit of the fused library does not instantiate: {exc}")
        for i in range(len(comp.units)):
            self._instantiate(i)

    def _unit_library(self, i: int) -> tuple | None:
        return self._fused.unit(i)

    def _make_integrator(self) -> None:
        """The compiled loop over the units with the copy schedule (the units fused into it when
        they are, ``pysweep.fmi.fused``), else the reference path."""
        loop = None if os.environ.get("PYSWEEP_NO_NATIVE") else me_loop()
        why = ("PYSWEEP_NO_NATIVE is set" if os.environ.get("PYSWEEP_NO_NATIVE") else
               "the compiled loop is unavailable (no C compiler)")
        if self._fused.available:
            self._ode = NativeMEIntegrator(self._insts[0], self.tolerance, self._fused.loop, instances=self._insts,
                                           schedule=self._schedule, schedule_compiled=True)
            self._ode.name = FUSED_NAME
            self._ode_reason = "the compiled DOP853 loop with the units fused from their sources (pysweep.fmi.fused)"
            return
        if loop is not None:
            try:
                self._ode = NativeMEIntegrator(self._insts[0], self.tolerance, loop, instances=self._insts,
                                               schedule=self._schedule)
                self._ode_reason = ("the compiled DOP853 loop with the copy schedule, the units through their "
                                    f"binaries ({self._fused.reason})")
                return
            except PysweepError as exc:  # a function the loop calls is missing
                why = exc.message
        self._ode = ComposedReference(self._insts, self._schedule, self.tolerance)
        self._ode_reason = f"{why}: the reference path"

    @property
    def settings(self) -> dict:
        comp = self.composition
        return {"interface": self.interface, "interface_reason": self.interface_reason,
                "states": list(self.state_names), "fmi_version": self.fmi_version,
                "integrator": getattr(self._ode, "name", REFERENCE), "integrator_reason": self._ode_reason,
                "system": comp.name, "components": {u.name: u.file.path.name for u in comp.units},
                "connections": [f"{c.start} -> {c.end}" for c in comp.description.connections],
                "copy_schedule": comp.schedule_text()}

    # ------------------------------------------------------------------ state
    def reinit(self, state=None, t: float = 0.0) -> None:
        """reinit(state=None, t=0.0): reset every component (re-instantiate one whose reset fails),
        set its parameters (the SSP's set with ``parameters`` on top), initialise it at ``t`` and
        set the state (default: the components' start values). The integrator restarts."""
        x = None
        if state is not None:
            x = np.asarray(state, dtype=float).reshape(-1)
            if x.shape != (self.n_states,):
                raise InputError(f"state has shape {x.shape}, the system has {self.n_states} states", value=x.shape,
                                 rule=f"a state is a vector of {self.n_states} values ({', '.join(self.state_names)})",
                                 fix="pass a vector in state order")
            if not np.isfinite(x).all():
                raise InputError("state contains non-finite values", value=x.tolist(), rule="finite state",
                                 fix="the run diverged; check the parameters")
        t = float(t)
        remade = False
        for i in range(len(self.composition.units)):
            if not self._fresh[i]:
                try:
                    self._insts[i].reset()
                except FMICallError:
                    self._instantiate(i)
                    self.n_reinstantiations += 1
                    remade = True
            self._fresh[i] = False
            vr, vals = self._unit_values(i)
            self._insts[i].initialize(self.tolerance, t, vr.ctypes.data, vals.ctypes.data, len(vr))
        if remade:
            self._make_integrator()
        self.t = t
        self._ode.restart()
        if x is None:
            for i, unit in enumerate(self.composition.units):
                part = np.zeros(unit.n_states)
                self._insts[i].check("GetContinuousStates", self._insts[i].get_states(part.ctypes.data, unit.n_states))
                self._x[unit.offset:unit.offset + unit.n_states] = part
        else:
            self._x[self._perm] = x
        self.n_reinits += 1

    def set_state(self, state, t: float | None = None) -> None:
        self.reinit(state, self.t if t is None else t)

    @property
    def state(self) -> np.ndarray:
        return self._x[self._perm].copy()

    def state_and_derivative(self) -> np.ndarray:
        dx = self._ode.rhs(self.t, self._x)
        return np.concatenate([self._x[self._perm], dx[self._perm]])

    def read(self, names) -> np.ndarray:
        """read(names): the current values of variables of the system (its names, or
        ``Component.variable``), with every unit at (t, x) and its inputs from the connections."""
        where = [self.composition.resolve(n) for n in names]
        self._ode.rhs(self.t, self._x)
        out = np.zeros(len(where))
        for k, (i, local) in enumerate(where):
            out[k] = self._insts[i].read([self.composition.units[i].info.variables[local].vr])[0]
        return out

    # ------------------------------------------------------------------ stepping
    def _fail(self, exc: FMICallError):
        raise FMICallError(exc.function, exc.status, f"{exc.message} at t = {self.t:.17g} ({self.fmu_path.name}, "
                           f"parameters {self.parameters})") from None

    def advance(self, dt: float) -> None:
        t = self.t
        try:
            self._x = self._ode.advance(self._x, t, t + dt)
        except FMICallError as exc:
            self._fail(exc)
        self.t = t + dt
        self.n_steps += 1

    def record(self, times, out: np.ndarray) -> None:
        """record(times, out): as ``FMUSystem.record``: ``[x (N), dx/dt (N)]`` at each time."""
        times = self._record_times(times, out)
        n = len(times)
        if n == 0:
            return
        if min(np.diff(np.concatenate([[self.t], times]))) <= 0:
            raise InputError("record times must increase and lie after the current time", value=(self.t, times[0]),
                             rule="t < times[0] < times[1] < ...", fix="pass a strictly increasing time grid")
        if isinstance(self._ode, NativeMEIntegrator):
            x, done, error = self._ode.record(self._x, self.t, times, self._perm, out)
            self._x = x
            if done:
                self.t = float(times[done - 1])
            self.n_steps += done
            if error is not None:
                exc, in_derivative = error
                if in_derivative:
                    self.t = float(times[done])
                    self.n_steps += 1
                    raise exc
                self._fail(exc)
            return
        for k, tk in enumerate(times.tolist()):
            self.advance(tk - self.t)
            self.t = tk
            out[k] = self.state_and_derivative()

    # ------------------------------------------------------------------ snapshots, clones
    def snapshot(self, serialize: bool = False) -> ComposedSnapshot:
        data = np.concatenate([self._x, [np.nan if self._ode.h is None else self._ode.h]])
        return ComposedSnapshot(data.copy(), self.t, id(self), data.tobytes() if serialize else None)

    def restore(self, snap) -> None:
        if snap.owner != id(self) and snap.serialized is None:
            raise InputError("snapshot belongs to another system", value=snap.owner,
                             rule="restore a snapshot into the system that made it",
                             fix="take it with snapshot(serialize=True) to move it between systems")
        data = snap.handle if snap.owner == id(self) else np.frombuffer(snap.serialized, dtype=float)
        if data.shape != (self.composition.n_states + 1,):
            raise InputError("the snapshot is not one of this system", value=data.shape,
                             rule=f"{self.n_states} states + step size", fix="restore into a clone")
        self._x = np.array(data[:-1])
        self._ode.h = None if np.isnan(data[-1]) else float(data[-1])
        self.t = snap.t

    def clone(self) -> ComposedSystem:
        return ComposedSystem(self.file, parameters=self.parameters, tolerance=self.tolerance,
                              states=list(self.state_names), forcing_frequency=self.omega_name,
                              forcing_amplitude=self.amplitude_name)

    def __repr__(self) -> str:
        return (f"ComposedSystem({self.fmu_path.name}, {', '.join(u.name for u in self.composition.units)}, "
                f"t={self.t:g}, parameters={self.parameters})")


def open_composed(ssp, *, interface: str | None = None, **keywords):
    """The system of an SSP: ``ComposedSystem`` (Model Exchange) when every component has Model
    Exchange and ``interface`` is None or ``"model-exchange"``; the co-simulation master
    (``pysweep.fmi.composed_cs.CoSimulatedSystem``, keywords ``macro_step``, ``extrapolation``,
    ``input_derivatives``)
    when asked for or when a component has no Model Exchange."""
    file = ssp if isinstance(ssp, SSPFile) else SSPFile.open(ssp)
    if interface not in (None, ME, CS):
        raise InputError(f"interface {interface!r} is not {CS} or {ME}", value=interface,
                         rule=f"interface = '{CS}' | '{ME}'", fix=f"--interface {ME}")
    if interface == CS or (interface is None and ME not in file.composition.interfaces):
        return CoSimulatedSystem(file, **keywords)
    given = [k for k in ("macro_step", "extrapolation", "input_derivatives") if keywords.get(k) is not None]
    if given:
        raise InputError(f"{given[0]} is a setting of the co-simulation master, not of the Model Exchange composition",
                         value=given[0], rule="macro_step, extrapolation, input_derivatives go with "
                         "interface='co-simulation'", fix="pass interface='co-simulation', or drop them")
    return ComposedSystem(file, **{k: v for k, v in keywords.items()
                                   if k not in ("macro_step", "extrapolation", "input_derivatives")})


# composed systems of this process, reused across work items (as pysweep.fmi.system's FMU instances)
_WORKER: dict = {}


def worker_composed(ssp: str, sha256: str, tolerance: float, interface=None, states=None,
                    forcing: tuple = (None, None), options: tuple = ()):
    """This process's system of the SSP ``ssp`` for work items (as ``pysweep.fmi.system.worker_system``
    for an FMU), made once and reused; refused if the file's content is no longer ``sha256``.
    ``options``: (name, value) pairs of the co-simulation master's settings."""
    key = (sha256, tolerance, interface, None if states is None else tuple(states), tuple(forcing), tuple(options))
    system = _WORKER.get(key)
    if system is None:
        system = open_composed(ssp, interface=interface, tolerance=tolerance, states=states,
                               forcing_frequency=forcing[0], forcing_amplitude=forcing[1], **dict(options))
        if system.file.sha256 != sha256:
            system.close()
            raise InputError(f"the SSP {ssp} changed while the analysis ran", value=ssp,
                             rule="one SSP file per analysis", fix="re-run it")
        _WORKER[key] = system
    return system
