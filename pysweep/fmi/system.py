"""An FMU instance as a dynamical system: the FMI layer's implementation of the system interface
(``pysweep.dynamics.System``, ``Forced``) that every time-domain analysis uses (sweeps, Poincaré
maps, Lyapunov spectra), with its ensembles (``ensemble(m)``, ``pysweep.fmi.ensemble``).

``FMUSystem(fmu, interface=None, states=None)`` opens any FMI 2.0 or 3.0 FMU through the FMI
access layer (``pysweep.fmi``) and offers, in the spirit of ChaosTools'
``step!/reinit!/set_state!/set_parameter!``:

- ``configure(parameters)``: the full parameter set (replaces; names the FMU lacks are refused);
  ``set_parameters(**values)`` updates the named ones. Both take effect at the next ``reinit``.
- ``reinit(state=None, t=0.0)``: reset the FMU (re-instantiate it if the reset fails), apply the
  parameters, set the state and initialise at time ``t``. Every re-initialisation starts from a
  reset, so a point never depends on what ran before it, failed calls included.
- ``state`` / ``set_state(x)``; ``advance(dt)``; ``advance_to(t_end, max_step=None)``;
  ``record(times, out)`` writes ``[x (N), dx/dt (N)]`` at the given times into a preallocated
  array (no Python objects per step on the co-simulation path); ``read(names)``.
- ``snapshot()`` / ``restore(snapshot)``: the FMU state (co-simulation: ``GetFMUstate``,
  bit-identical continuation; model exchange: the continuous state, time and step-size memory).
- ``clone()``: another instance of the same FMU, parameters and interface; ``ensemble(m)``: m
  such instances, or (m None) runs one after another on this one, with compiled loops.

Interfaces: ``interface="co-simulation"`` steps the FMU with its own solver (``doStep``);
``"model-exchange"`` integrates the FMU's derivatives with pysweep's DOP853
(``pysweep.fmi.me``: compiled, its reference path ``pysweep.fmi.integrate``, or with event
handling for FMUs with events). Default (``interface=None``): co-simulation when the FMU's solver is
the project's own (the FMU's generationTool says pysweep) or the FMU has no Model Exchange
interface; otherwise model exchange, so that an exporter's co-simulation step (maybe fixed-step
Euler) does not decide the answer. ``interface_reason`` says which rule chose it; ``settings``
carries both into every result.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from pysweep.dynamics.forcing import declared_amplitude, declared_frequency
from pysweep.dynamics.protocol import SystemBase, finite_parameter
from pysweep.dynamics.recipe import PickledSystem
from pysweep.errors import FMICallError, InputError, PysweepError, UnknownNameError
from pysweep.fmi.ensemble import FMUClones, FMURuns
from pysweep.fmi.file import FMUFile
from pysweep.fmi.instance import open_instance
from pysweep.fmi.me import ModelExchange
from pysweep.fmi.native import address as native_address
from pysweep.fmi.native import record_loop
from pysweep.toolchain import build_fmu

CS, ME = "co-simulation", "model-exchange"


def choose_interface(info, interface: str | None = None) -> tuple[str, str]:
    """choose_interface(info, interface=None) -> (interface, reason): the rule of the module
    docstring."""
    if interface is not None:
        if interface not in (CS, ME):
            raise InputError(f"interface {interface!r} is not {CS} or {ME}", value=interface,
                             rule=f"interface = '{CS}' | '{ME}'", fix=f"--interface {CS}")
        if interface not in info.identifiers:
            raise InputError(f"the FMU has no {interface} interface (it has: {', '.join(info.interfaces)})",
                             value=interface, rule="an interface the FMU provides",
                             fix=f"--interface {info.interfaces[0]}")
        return interface, "requested"
    if CS in info.identifiers and (info.is_pysweep or ME not in info.identifiers):
        return CS, ("default: the FMU's co-simulation solver is pysweep's own" if info.is_pysweep
                    else "default: the FMU has no model-exchange interface")
    if ME in info.identifiers:
        why = ("it has no co-simulation interface" if CS not in info.identifiers else
               f"the co-simulation solver of {info.generation_tool or 'its exporter'} is not pysweep's own")
        return ME, f"default: pysweep's DOP853 on the model-exchange interface ({why})"
    raise InputError("the FMU has neither a co-simulation nor a model-exchange interface", value=None,
                     rule="an FMI 2.0/3.0 FMU with CS or ME", fix="re-export the FMU")


@dataclass(frozen=True)
class Snapshot:
    """An FMU state with the system time and the owner's id; restore it only into the instance
    that made it (``FMUSystem.restore``). ``serialized`` holds the bytes when the FMU can serialise
    its state (they can be restored into another instance of the same FMU)."""

    handle: object
    t: float
    owner: int
    serialized: bytes | None = None


@dataclass(frozen=True)
class ReinitHandles:
    """C-level handles of one co-simulation instance (``FMUSystem._reinit_handles``, for the
    compiled loops of ``pysweep.fmi.ensemble``): the addresses
    of fmi2Reset, SetupExperiment, SetReal, Enter/ExitInitializationMode, DoStep, GetReal; the
    component; the value references ``vr`` and ``values`` that ``reinit`` sets (``n_parameters``
    parameters and start values, then the N states); ``state_vr``; the tolerance (None: not
    defined); ``fresh``: instantiated and not yet initialised (no reset before its first use)."""

    functions: tuple
    component: int
    vr: np.ndarray
    values: np.ndarray
    n_parameters: int
    state_vr: np.ndarray
    tolerance: float | None
    fresh: bool


class FMUSystem(SystemBase):
    """FMUSystem(fmu, *, parameters=None, tolerance=1e-8, states=None, interface=None,
    instance_name=None)

    An FMU as a steppable system (see the module docstring).

    Keywords:
        fmu: path of a ``.fmu`` file (FMI 2.0 or 3.0, co-simulation and/or model exchange), or an
            ``FMUFile``.
        parameters: ``{name: value}``, the full parameter set applied at every ``reinit`` (names
            not given keep the FMU's start values; default none).
        tolerance: relative tolerance (FMU's ``SetupExperiment`` / ``EnterInitializationMode``;
            rtol = atol of pysweep's DOP853 for model exchange) (default 1e-8).
        states: the continuous states, in order (default: the states whose derivatives the model
            description lists, in its order). A co-simulation FMU that declares no derivatives can
            name any variable with a settable start value; the derivatives are then estimated
            from the samples. ``state_names`` is the same keyword under its older name.
        interface: "co-simulation" | "model-exchange" | None (the default rule, module docstring).
        forcing_frequency, forcing_amplitude: the names of the forcing-frequency and amplitude
            parameters (default: the ones the FMU declares, ``pysweep.dynamics.forcing``; None if
            it declares none: then an analysis needs ``omega`` or ``period``, and a sweep its
            parameter).
        instance_name: FMI instance name (default: the model identifier plus a counter).

    Attributes:
        file (``FMUFile``), info (``ModelInfo``), fmu_path, fmi_version, interface,
        interface_reason, state_names, derivative_names, parameter_names, n_states, t,
        parameters (dict of the values applied at ``reinit``), n_steps, n_reinits,
        n_reinstantiations.

    Raises:
        InputError: the file is missing or not an FMU, the interface is absent, the states cannot
            be set.
        UnknownNameError: a parameter or state name the FMU does not have.
    """

    _counter = 0

    def __init__(self, fmu, *, parameters: dict | None = None, tolerance: float = 1e-8,
                 states: list[str] | None = None, interface: str | None = None,
                 instance_name: str | None = None, state_names: list[str] | None = None,
                 forcing_frequency: str | None = None, forcing_amplitude: str | None = None):
        self.file = fmu if isinstance(fmu, FMUFile) else FMUFile(fmu)
        self.info = info = self.file.info
        self.fmu_path = self.file.path
        self.fmi_version = info.fmi_version
        self.tolerance = float(tolerance)
        if not (self.tolerance > 0 and np.isfinite(self.tolerance)):
            raise InputError(f"tolerance {tolerance!r} is not a positive number", value=tolerance,
                             rule="0 < tolerance", fix="e.g. tolerance=1e-8")
        self.interface, self.interface_reason = choose_interface(info, interface)
        self._me = self.interface == ME
        self._resolve_states(states if states is not None else state_names)
        self.parameter_names = info.settable
        self.omega_name, self.amplitude_name = self._forcing(forcing_frequency, forcing_amplitude)
        self._param_vr = {n: info.variables[n].vr for n in self.parameter_names}
        self.parameters: dict[str, float] = {}
        self.configure(parameters or {})
        FMUSystem._counter += 1
        self.instance_name = instance_name or f"{info.identifiers[self.interface]}_{FMUSystem._counter}"
        self.t = 0.0
        self.n_steps = self.n_reinits = self.n_reinstantiations = 0
        self._pkey = None
        self._inst = None
        self._instantiate()
        self.reinit()

    # ------------------------------------------------------------------ set-up
    def _resolve_states(self, names):
        info = self.info
        by_state = dict(zip(info.states, info.derivatives))
        if names is None:
            if not by_state:
                raise InputError(
                    f"{self.fmu_path.name} lists no state derivatives (ModelStructure/Derivatives)",
                    value=str(self.fmu_path),
                    rule="pysweep needs the continuous states to set and sample the state",
                    fix="name them: states=[...] (CLI --states NAME,...)")
            names = list(info.states)
        names = list(names)
        if self._me:
            if sorted(names) != sorted(info.states):
                bad = next((n for n in names if n not in by_state), None)
                if bad is not None:
                    raise UnknownNameError(bad, "state", list(info.states))
                raise InputError(f"model exchange needs all continuous states {list(info.states)}, got {names}",
                                 value=names, rule="a permutation of the FMU's continuous states",
                                 fix="omit states= (the FMU's order) or list every state")
            self._perm = np.array([info.states.index(n) for n in names])
        else:
            missing = [s for s in names if s not in by_state and s not in info.startable]
            if missing:
                raise UnknownNameError(missing[0], "state", list(by_state) or list(info.startable))
            bad = [s for s in names if info.variables[s].start is None
                   or info.variables[s].initial not in (None, "exact", "approx")]
            if bad:
                raise InputError(
                    f"the states {bad} of {self.fmu_path.name} cannot be set as start values",
                    value=bad, rule="every state needs a start value with initial='exact' or 'approx'",
                    fix="give the states start values (fixed=true in Modelica) and re-export the FMU, "
                        "or use interface='model-exchange'")
        self.state_names = tuple(names)
        self.has_derivatives = all(s in by_state for s in names)
        self.derivative_names = tuple(by_state.get(s) for s in names)
        v = info.variables
        self.state_vr = np.array([v[s].vr for s in names], dtype=np.uint32)
        self.derivative_vr = (np.array([v[d].vr for d in self.derivative_names], dtype=np.uint32)
                              if self.has_derivatives else self.state_vr.copy())  # NaN-filled on reading
        self.default_state = np.array([0.0 if v[s].start is None else float(v[s].start) for s in names])
        self._velocity_map = None

    def _forcing(self, frequency: str | None, amplitude: str | None) -> tuple:
        """The forcing-frequency and amplitude parameters: given (checked) or declared."""
        descriptions = {n: self.info.variables[n].description for n in self.parameter_names}
        out = []
        for given, declared in ((frequency, declared_frequency), (amplitude, declared_amplitude)):
            if given is not None and given not in self.parameter_names:
                raise UnknownNameError(given, "parameter", list(self.parameter_names))
            out.append(given if given is not None else declared(descriptions))
        return tuple(out)

    def _instantiate(self):
        if self._inst is not None:
            self._inst.free()
        self._inst = open_instance(self.file, self.interface, self.instance_name)
        self._fresh = True
        self._rec_vr = np.concatenate([self.state_vr, self.derivative_vr]).astype(np.uint32)
        self._state_buf = np.zeros(self.n_states)
        self._rec_buf = np.zeros(2 * self.n_states)
        if self._me:
            self._ode = ModelExchange(self._inst, self.tolerance, self.info.n_event_indicators)
            self._x = np.zeros(self.n_states)  # in FMU order

    @property
    def model_description(self):
        """fmpy's ModelDescription of the FMU (read once, by ``FMUFile``)."""
        return self.file.model_description

    @property
    def settings(self) -> dict:
        """What a result must record about how the FMU was driven."""
        return {"interface": self.interface, "interface_reason": self.interface_reason,
                "states": list(self.state_names), "fmi_version": self.fmi_version,
                "integrator": self._ode.name if self._me else "the FMU's own (doStep)",
                **({"integrator_reason": self._ode.reason} if self._me else {})}

    # ------------------------------------------------------------------ parameters
    def _checked(self, values: dict) -> dict:
        out = {}
        for name, value in values.items():
            if name not in self._param_vr:
                raise UnknownNameError(name, "parameter", list(self._param_vr))
            out[name] = finite_parameter(name, value)
        return out

    def configure(self, parameters: dict | None = None, start_values: dict | None = None) -> None:
        """configure(parameters, start_values=None): replace the full parameter set (names not
        given return to the FMU's start values) and the start values of other variables (not
        states: those are the ``reinit`` state); effective at the next ``reinit``. Raises
        UnknownNameError / InputError (non-finite) and then changes nothing."""
        checked = self._checked(dict(parameters or {}))
        starts = {}
        for name, value in (start_values or {}).items():
            if name not in self.info.startable or name in self.state_names:
                raise UnknownNameError(name, "start value", [n for n in self.info.startable
                                                             if n not in self.state_names])
            v = float(value)
            if not np.isfinite(v):
                raise InputError(f"start value {name} = {value!r} is not finite", value=value,
                                 rule="start values are finite real numbers", fix=f"e.g. --start {name}=0")
            starts[name] = v
        self.parameters, self._starts = checked, starts

    def set_parameters(self, **values: float) -> None:
        """set_parameters(**values): update the named parameters (the others keep their values);
        effective at the next ``reinit``. Errors as ``configure``."""
        self.parameters = {**self.parameters, **self._checked(values)}

    @property
    def start_values(self) -> dict:
        """The start values given to ``configure`` (other than parameters and states), a copy."""
        return dict(self._starts)

    def parameter_value(self, name: str) -> float:
        """The value a parameter has at the next ``reinit`` (set value, else the FMU's start)."""
        if name in self.parameters:
            return self.parameters[name]
        if name not in self._param_vr:
            raise UnknownNameError(name, "parameter", list(self._param_vr))
        start = self.info.variables[name].start
        return float("nan") if start is None else float(start)

    # ------------------------------------------------------------------ state
    def reinit(self, state=None, t: float = 0.0) -> None:
        """reinit(state=None, t=0.0): reset the FMU (re-instantiate it if the reset fails), apply
        ``parameters``, set ``state`` (shape (N,); default the FMU's start values) and initialise at
        time ``t``. The integrator restarts (fresh step-size selection)."""
        x = None
        if state is not None:
            x = np.asarray(state, dtype=float).reshape(-1)
            if x.shape != (self.n_states,):
                raise InputError(f"state has shape {x.shape}, the FMU has {self.n_states} states",
                                 value=x.shape, rule=f"a state is a vector of {self.n_states} values "
                                 f"({', '.join(self.state_names)})", fix="pass a vector in state order")
            if not np.isfinite(x).all():
                raise InputError("state contains non-finite values", value=x.tolist(),
                                 rule="finite state", fix="the run diverged; check the parameters")
        self._reinit_arrays()
        n_set = self._np
        if x is not None and not self._me:  # co-simulation: states are set as start values
            self._pval[n_set:] = x
            n_set += self.n_states
        t = float(t)
        if not self._fresh:
            try:
                self._inst.reset()
            except FMICallError:
                self._instantiate()
                self.n_reinstantiations += 1
        self._fresh = False
        self.t = t
        self._inst.initialize(self.tolerance, t, self._pvr.ctypes.data, self._pval.ctypes.data, n_set)
        if self._me:
            self._ode.restart()
            if x is None:
                st = self._inst.get_states(self._x.ctypes.data, self.n_states)
                self._inst.check("GetContinuousStates", st)
            else:
                self._x[self._perm] = x
        self.n_reinits += 1

    def _reinit_arrays(self) -> None:
        """The value references and values ``reinit`` sets: parameters and start values, then N
        slots for the state (co-simulation sets it with them)."""
        items = tuple(self.parameters.items()) + tuple(self._starts.items())
        if items != self._pkey:  # rebuild the value-reference/value arrays only when they change
            self._pkey = items
            self._np = len(items)
            vrs = [self.info.variables[n].vr for n, _ in items]
            self._pvr = np.array(vrs + self.state_vr.tolist(), dtype=np.uint32)
            self._pval = np.array([v for _, v in items] + [0.0] * self.n_states, dtype=float)

    def _reinit_handles(self) -> ReinitHandles | None:
        """What a compiled loop needs to ``reinit`` / ``advance`` / read ``state`` of this instance
        with the same FMI calls and arguments (``pysweep.fmi.ensemble``); None where there is no
        such path (model exchange, FMI 3.0). ``_native_done`` must follow such a loop."""
        fns = getattr(self._inst, "raw_reinit_step_read", None)
        if self._me or fns is None:
            return None
        self._reinit_arrays()
        return ReinitHandles(functions=tuple(native_address(f) for f in fns), component=self._inst.c,
                             vr=self._pvr, values=self._pval.copy(), n_parameters=self._np,
                             state_vr=self.state_vr, tolerance=self.tolerance, fresh=self._fresh)

    def _native_done(self, t: float, n_intervals: int, touched: bool = True) -> None:
        """Book-keeping after a compiled loop ran ``n_intervals`` reinit + step intervals on this
        instance, ending at ``t`` (as if ``reinit`` and ``advance_to`` had run in Python);
        ``touched``: the loop called into the instance (then the next ``reinit`` resets it)."""
        if touched:
            self._fresh = False
        self.t = float(t)
        self.n_steps += n_intervals
        self.n_reinits += n_intervals

    def set_state(self, state, t: float | None = None) -> None:
        """set_state(state, t=None): ``reinit(state, t)`` at the current time unless ``t`` given."""
        self.reinit(state, self.t if t is None else t)

    @property
    def state(self) -> np.ndarray:
        """The state vector, shape (N,), a fresh copy."""
        if self._me:
            return self._x[self._perm].copy()
        self._get(self.state_vr, self._state_buf)
        return self._state_buf.copy()

    def state_and_derivative(self) -> np.ndarray:
        """[x (N), dx/dt (N)] at the current time, shape (2N,); dx/dt is NaN if the FMU does not
        list the states' derivatives."""
        if self._me:
            dx = self._ode.rhs(self.t, self._x)
            return np.concatenate([self._x[self._perm], dx[self._perm]])
        self._get(self._rec_vr, self._rec_buf)
        out = self._rec_buf.copy()
        if not self.has_derivatives:
            out[self.n_states:] = np.nan
        return out

    def _get(self, vr: np.ndarray, out: np.ndarray) -> None:
        if self._me:  # the FMU must see the current (t, x) before its variables are read
            self._ode.rhs(self.t, self._x)
        self._inst.check("GetReal", self._inst.get_reals(vr.ctypes.data, len(vr), out.ctypes.data),
                         f"t = {self.t:.17g}")

    def read(self, names) -> np.ndarray:
        """read(names): current values of the named Real variables, shape (len(names),)."""
        vr = np.array([self.value_reference(n) for n in names], dtype=np.uint32)
        out = np.zeros(len(vr))
        self._get(vr, out)
        return out

    def write(self, names, values) -> None:
        """write(names, values): set the named Real inputs (or other settable variables) now."""
        vr = np.array([self.value_reference(n) for n in names], dtype=np.uint32)
        v = np.ascontiguousarray(values, dtype=float)
        self._inst.check("SetReal", self._inst.set_reals(vr.ctypes.data, len(vr), v.ctypes.data),
                         f"{', '.join(names)} at t = {self.t:.17g}")

    def input_slope_mode(self, names):
        """How this FMU takes the slopes of the inputs ``names`` over a step: ``"fmi2"``
        (``canInterpolateInputs``: ``write_input_slopes``), the names of the FMI 3.0 input
        variables declared as their derivatives (``write`` them), or None (inputs are held over
        each step: Model Exchange, or an FMU that declares neither)."""
        md = self.model_description
        if self.interface != "co-simulation":
            return None
        if self.fmi_version.startswith("2"):
            return "fmi2" if md.coSimulation is not None and md.coSimulation.canInterpolateInputs else None
        by_base = {v.derivative.name: v.name for v in md.modelVariables
                   if v.causality == "input" and getattr(v, "derivative", None) is not None}
        return [by_base[n] for n in names] if all(n in by_base for n in names) else None

    def write_input_slopes(self, names, slopes) -> None:
        """write_input_slopes(names, slopes): FMI 2.0 co-simulation only: the first derivatives of
        the named inputs over the next step (``fmi2SetRealInputDerivatives``, order 1), for an FMU
        that declares ``canInterpolateInputs``."""
        if not self.fmi_version.startswith("2") or self.interface != "co-simulation":
            raise FMICallError("fmi2SetRealInputDerivatives", 3, "only FMI 2.0 co-simulation takes input derivatives")
        vr = [self.value_reference(n) for n in names]
        try:
            self._inst._fmu.setRealInputDerivatives(vr, [1] * len(vr), [float(s) for s in slopes])
        except Exception as exc:  # fmpy's FMICallException
            raise FMICallError("fmi2SetRealInputDerivatives", int(getattr(exc, "status", 3)), str(exc)) from None

    def value_reference(self, name: str) -> int:
        v = self.info.variables.get(name)
        if v is None:
            raise UnknownNameError(name, "variable", list(self.info.variables))
        return v.vr

    # ------------------------------------------------------------------ stepping
    def _fail(self, exc: FMICallError):
        """Re-raise an FMU failure with where it happened; the next ``reinit`` resets."""
        raise FMICallError(exc.function, exc.status, f"{exc.message} at t = {self.t:.17g} ({self.fmu_path.name}, "
                           f"parameters {self.parameters})") from None

    def advance(self, dt: float) -> None:
        """advance(dt): from ``t`` to ``t + dt`` (dt > 0): one ``doStep`` (co-simulation) or one
        DOP853 integration (model exchange)."""
        t = self.t
        try:
            if self._me:
                self._x = self._ode.advance(self._x, t, t + dt)
            else:
                st = self._inst.do_step(t, dt)
                if st > 1:
                    self._inst.check("DoStep", st, f"from t = {t:.17g}, step {dt:.17g}")
        except FMICallError as exc:
            self._fail(exc)
        self.t = t + dt
        self.n_steps += 1

    def record(self, times, out: np.ndarray) -> None:
        """record(times, out): step to each communication point ``times[k]`` (increasing, all
        > t) and write ``[x (N), dx/dt (N)]`` there into ``out[k]``.

        ``out`` is a preallocated C-contiguous float64 array of shape (len(times), 2N). The step
        sizes are ``times[k] - times[k-1]`` so that the FMU lands on ``times[k]`` exactly.
        """
        times = self._record_times(times, out)
        n = len(times)
        if n == 0:
            return
        tl = times.tolist()
        hl = np.diff(np.concatenate([[self.t], times])).tolist()
        if min(hl) <= 0:
            raise InputError("record times must increase and lie after the current time",
                             value=(self.t, tl[0]), rule="t < times[0] < times[1] < ...",
                             fix="pass a strictly increasing time grid starting after system.t")
        dostep, getreal = self._inst.raw_do_step, self._inst.raw_get_reals
        start = self._record_me(times, out) if self._me and self._ode.record is not None else 0
        if dostep is None or getreal is None:  # model exchange, FMI 3 co-simulation
            for k in range(start, n):
                self.advance(tl[k] - self.t)
                self.t = tl[k]
                out[k] = self.state_and_derivative()
            return
        c = self._inst.c
        vr, nvr = self._rec_vr.ctypes.data, len(self._rec_vr)
        base, stride = out.ctypes.data, out.strides[0]
        t = self.t
        loop = record_loop()
        if loop is not None:  # the same calls from C (pysweep.fmi.native): no per-point Python work
            tarr = np.ascontiguousarray(times, dtype=np.float64)
            done, which = ctypes.c_size_t(0), ctypes.c_int(0)
            st = loop(native_address(dostep), native_address(getreal), c, t, tarr.ctypes.data, n, vr, nvr, base,
                      stride // 8, ctypes.byref(done), ctypes.byref(which))
            k = done.value
            try:
                if st and which.value == 0:
                    t = tl[k - 1] if k else t
                    self._inst.check("fmi2DoStep", st, f"from t = {t:.17g}, step {hl[k]:.17g}")
                elif st:
                    t = tl[k]
                    self._inst.check("fmi2GetReal", st)
                else:
                    t = tl[-1]
            except FMICallError as exc:
                self.t = t
                self._fail(exc)
            finally:
                self.t = t
                self.n_steps += n
            if not self.has_derivatives:
                N = self.n_states
                out[:, N:] = np.gradient(out[:, :N], times, axis=0, edge_order=2) if n >= 3 else np.nan
            return
        try:
            for k in range(n):
                st = dostep(c, t, hl[k], 1)
                if st:
                    self._inst.check("fmi2DoStep", st, f"from t = {t:.17g}, step {hl[k]:.17g}")
                t = tl[k]
                st = getreal(c, vr, nvr, base + k * stride)
                if st:
                    self._inst.check("fmi2GetReal", st)
        except FMICallError as exc:
            self.t = t
            self._fail(exc)
        finally:
            self.t = t
            self.n_steps += n
        if not self.has_derivatives:  # second-order differences of the samples (use many per period)
            N = self.n_states
            out[:, N:] = np.gradient(out[:, :N], times, axis=0, edge_order=2) if n >= 3 else np.nan

    def _record_me(self, times: np.ndarray, out: np.ndarray) -> int:
        """``record`` by the compiled Model Exchange loop: the number of points done (all, or those
        before the FMU asked for event mode: the rest then runs on the event path). Failures are
        raised as ``record``'s Python loop raises them."""
        x, done, error = self._ode.record(self._x, self.t, times, self._perm, out)
        self._x = x
        if done:
            self.t = float(times[done - 1])
        self.n_steps += done
        if error is None:
            return done
        exc, in_derivative = error
        if in_derivative:  # the advance to point `done` completed; its derivative failed
            self.t = float(times[done])
            self.n_steps += 1
            raise exc
        if exc.function == "CompletedIntegratorStep" and exc.status == 3:
            self._ode.switch("the FMU asks for event mode after a step")
            return done
        self._fail(exc)

    # ------------------------------------------------------------------ snapshots, clones
    def snapshot(self, serialize: bool = False) -> Snapshot:
        """snapshot(serialize=False): the FMU state and ``t``; with ``serialize`` also its bytes.
        Restore with ``restore``. Co-simulation needs canGetAndSetFMUstate."""
        if self._me and self._ode.with_events:
            raise PysweepError(f"{self.fmu_path.name} runs on the event path: its snapshot would miss the FMU's "
                               "discrete states", fix="use state / set_state (re-initialisation) instead")
        if self._me:
            data = np.concatenate([self._x, [np.nan if self._ode.h is None else self._ode.h]])
            return Snapshot(data.copy(), self.t, id(self), data.tobytes() if serialize else None)
        if not self.info.can_get_set_state.get(CS):
            raise PysweepError(f"{self.fmu_path.name} cannot get/set its FMU state",
                               fix="use state / set_state (re-initialisation) instead")
        h = self._inst.get_state()
        ser = self._inst.serialize(h) if serialize else None
        return Snapshot(h, self.t, id(self), ser)

    def restore(self, snap: Snapshot) -> None:
        """restore(snap): a snapshot of this instance (or its bytes, from another instance)."""
        if snap.owner != id(self) and snap.serialized is None:
            raise InputError("snapshot belongs to another FMU instance", value=snap.owner,
                             rule="restore a snapshot into the instance that made it",
                             fix="take it with snapshot(serialize=True) to move it between instances")
        if self._me:
            data = snap.handle if snap.owner == id(self) else np.frombuffer(snap.serialized, dtype=float)
            if data.shape != (self.n_states + 1,):
                raise InputError("the snapshot is not one of this FMU", value=data.shape,
                                 rule=f"{self.n_states} states + step size", fix="restore into a clone")
            self._x = np.array(data[:-1])
            self._ode.h = None if np.isnan(data[-1]) else float(data[-1])
        else:
            h = snap.handle if snap.owner == id(self) else self._inst.deserialize(snap.serialized)
            self._inst.set_state(h)
        self.t = snap.t
        self._fresh = False

    def clone(self, tolerance: float | None = None) -> FMUSystem:
        """clone(tolerance=None): a new instance of the same FMU with the same parameters, interface,
        states and tolerance (or the ``tolerance`` given: a Lyapunov spectrum's tolerance check)."""
        twin = FMUSystem(self.file, parameters=self.parameters,
                         tolerance=self.tolerance if tolerance is None else tolerance,
                         forcing_frequency=self.omega_name, forcing_amplitude=self.amplitude_name,
                         states=list(self.state_names), interface=self.interface)
        twin.configure(self.parameters, self._starts)
        return twin

    def ensemble(self, m: int | None = None):
        """m instances of this FMU with its configuration (``FMUClones``: twin runs), or (m None)
        any number of runs one after another on this instance (``FMURuns``: shooting), with the
        compiled loops of ``pysweep.fmi.ensemble``."""
        return FMURuns(self) if m is None else FMUClones(self, m)

    def close(self) -> None:
        """Free the FMU instance (the object is unusable afterwards)."""
        inst, self._inst = getattr(self, "_inst", None), None
        if inst is not None:
            inst.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return (f"FMUSystem({self.fmu_path.name}, {self.interface}, states={list(self.state_names)}, "
                f"t={self.t:g}, parameters={self.parameters})")

def open_system(fmu=None, *, model: str | None = None, parameters: dict | None = None,
                tolerance: float = 1e-8, interface: str | None = None, states=None,
                forcing_frequency: str | None = None) -> FMUSystem:
    """open_system(fmu=None, *, model=None, parameters=None, tolerance=1e-8, interface=None,
    states=None, forcing_frequency=None): an FMUSystem of the given FMU file, or of a model built
    with ``pysweep.toolchain.build_fmu(model)`` (one of the two must be given); for an ``.ssp`` file
    the composed system of its components (``pysweep.fmi.composed.open_composed``)."""
    if fmu is not None and str(fmu).lower().endswith(".ssp"):
        from pysweep.fmi.composed import open_composed

        return open_composed(fmu, parameters=parameters, tolerance=tolerance, interface=interface, states=states,
                             forcing_frequency=forcing_frequency)
    if fmu is None:
        if model is None:
            raise InputError("no FMU and no model given", value=None, rule="open_system(fmu) or open_system(model=...)",
                             fix="e.g. open_system(model='duffing')")
        fmu = build_fmu(model).path
    return FMUSystem(fmu, parameters=parameters, tolerance=tolerance, interface=interface, states=states,
                     forcing_frequency=forcing_frequency)


# FMU instances of this process, reused across the columns it runs; keyed by the FMU file's
# content hash (a file replaced in place gets a new instance) and the instance settings. Each work
# item configures the full parameter set, and every point re-initialises from a reset, so a column
# never depends on what this process ran before.
_WORKER_SYSTEMS: dict = {}


def worker_system(fmu: str, sha256: str, tolerance: float, interface=None, states=None,
                  forcing: tuple = (None, None), options: tuple = ()) -> FMUSystem:
    """worker_system(fmu, sha256, tolerance, interface=None, states=None) -> FMUSystem

    This process's instance of ``fmu`` for work items (chart columns, sweep points) sent to
    workers, made once and reused; refused if the file's content is no longer ``sha256``. Each
    item configures the full parameter set and every run re-initialises from a reset, so an item
    never depends on what ran before it in the process."""
    if str(fmu).lower().endswith(".ssp"):  # a system of component FMUs (pysweep.fmi.composed)
        from pysweep.fmi.composed import worker_composed

        return worker_composed(fmu, sha256, tolerance, interface, states, forcing, options)
    key = (sha256, tolerance, interface, None if states is None else tuple(states), tuple(forcing))
    system = _WORKER_SYSTEMS.get(key)
    if system is None:
        system = FMUSystem(fmu, tolerance=tolerance, interface=interface, states=states,
                           forcing_frequency=forcing[0], forcing_amplitude=forcing[1])
        if system.file.sha256 != sha256:
            system.close()
            raise InputError(f"the FMU {fmu} changed while the analysis ran", value=fmu,
                             rule="one FMU file per analysis", fix="re-run it")
        _WORKER_SYSTEMS[key] = system
    return system


@dataclass(frozen=True)
class SystemSpec:
    """What another process needs to rebuild a configured FMU system (a picklable recipe):
    ``open()`` is this process's ``worker_system`` of the FMU with the full parameter set and the
    start values applied. ``fmu`` may be an ``.ssp``: the recipe of a composed system
    (``pysweep.fmi.composed``), opened the same way, with ``options`` the settings of its
    co-simulation master (``recipe_options``: macro step, extrapolation order)."""

    fmu: str
    fmu_sha256: str
    tolerance: float
    interface: str | None
    states: tuple | None  # None: the FMU's own
    parameters: dict
    start_values: dict
    forcing: tuple = (None, None)  # the forcing-frequency and amplitude parameters
    options: tuple = ()  # (name, value) pairs of a composed system's own settings (its recipe_options)

    @classmethod
    def of(cls, system: FMUSystem) -> SystemSpec | PickledSystem:
        """The recipe of ``system``; a system without an FMU (written in Python) is its own
        (``pysweep.dynamics.recipe.PickledSystem``)."""
        if getattr(system, "file", None) is None:
            return PickledSystem.of(system)
        return cls(str(system.fmu_path), system.file.sha256, system.tolerance, system.interface,
                   tuple(system.state_names), dict(system.parameters), system.start_values,
                   (system.omega_name, system.amplitude_name),
                   tuple(sorted(getattr(system, "recipe_options", {}).items())))

    def open(self) -> FMUSystem:
        system = worker_system(self.fmu, self.fmu_sha256, self.tolerance, self.interface,
                               None if self.states is None else list(self.states), self.forcing, self.options)
        system.configure(self.parameters, self.start_values)
        return system
