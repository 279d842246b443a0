"""An FMU instance as a small steppable dynamical system: the one interface every time-domain
algorithm of pysweep uses (sweeps, Poincaré maps, Lyapunov spectra).

``FMUSystem(fmu)`` loads a Co-Simulation FMU once (FMI 2.0 through direct ctypes calls into the
binary; FMI 3.0 through FMPy's ``FMU3Slave``) and offers, in the spirit of ChaosTools'
``step!/reinit!/set_state!/set_parameter!``:

- ``reinit(state=None, t=0.0)``: ``fmiReset`` → set parameters → set the states as *start values*
  → initialise at time ``t``. This is how a state is set on any FMU whose states accept start
  values; it also restarts the FMU's integrator.
- ``set_parameters(**values)``: by name; takes effect at the next ``reinit`` (``set_state`` and all
  algorithms re-initialise per point, so tunable and fixed parameters behave alike).
- ``state`` / ``set_state(x)``; ``advance(dt)`` (one ``doStep``); ``record(times, out)``: doSteps
  to the given communication points, writing the recorded variables straight into a preallocated
  numpy array (no Python objects per step); ``read(names)``.
- ``snapshot()`` / ``restore(snapshot)``: ``fmiGetFMUstate``/``fmiSetFMUstate`` (bit-identical
  continuation, integrator memory included).
- ``clone()``: another instance of the same FMU (twin runs).

The recorded vector of ``record`` is ``[states (N), their derivatives (N)]`` in state order.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from pysweep.build import build_fmu
from pysweep.errors import FMICallError, InputError, PysweepError, UnknownNameError
from pysweep.results import PeriodicOrbit

_c_double_p = ctypes.c_void_p  # we pass raw addresses

_UNZIP_CACHE: dict[tuple[str, int, int], str] = {}
_UNZIP_LOCK = threading.Lock()


def _cleanup_unzipped() -> None:
    for d in list(_UNZIP_CACHE.values()):
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup_unzipped)


def _unzip(fmu_path: Path) -> str:

    st = fmu_path.stat()
    key = (str(fmu_path.resolve()), st.st_mtime_ns, st.st_size)
    with _UNZIP_LOCK:
        d = _UNZIP_CACHE.get(key)
        if d is None or not os.path.isdir(d):
            d = extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix="pysweep-fmu-"))
            _UNZIP_CACHE[key] = d
    return d


@dataclass(frozen=True)
class Snapshot:
    """An FMU state (``fmiGetFMUstate``) with the system time and the owner's id; restore it only
    into the instance that made it (``FMUSystem.restore``). ``serialized`` holds the bytes when
    the FMU can serialise its state (they can be stored and deserialised later)."""

    handle: object
    t: float
    owner: int
    serialized: bytes | None = None


class FMUSystem:
    """FMUSystem(fmu, *, parameters=None, tolerance=1e-8, state_names=None, instance_name=None)

    A Co-Simulation FMU as a steppable system (see the module docstring).

    Keywords:
        fmu: path of a ``.fmu`` file (FMI 2.0 or 3.0 with Co-Simulation).
        parameters: ``{name: value}`` applied at every ``reinit`` (default: the FMU's start values).
        tolerance: relative tolerance passed to ``fmiSetupExperiment`` /
            ``fmi3EnterInitializationMode`` (default 1e-8).
        state_names: the continuous states, in order (default: the states of the
            ``ModelStructure/Derivatives`` list of the model description, in that order).
        instance_name: FMI instance name (default: the model identifier plus a counter).

    Attributes:
        state_names: tuple of N state names; derivative_names: tuple of N derivative names.
        parameter_names: tuple of the names ``set_parameters`` accepts.
        n_states: N. t: current time. parameters: dict of the parameters applied at ``reinit``.
        n_steps, n_reinits: cost counters (doStep calls, re-initialisations).

    Raises:
        InputError: the file is missing, is not an FMU, has no Co-Simulation interface, lists no
            state derivatives, or its states cannot be set as start values.
        UnknownNameError: a parameter name the FMU does not have.
    """

    _counter = 0

    def __init__(self, fmu, *, parameters: dict | None = None, tolerance: float = 1e-8,
                 state_names: list[str] | None = None, instance_name: str | None = None,
                 _template: FMUSystem | None = None):
        if _template is not None:
            self.fmu_path = _template.fmu_path
            self.model_description = _template.model_description
            self._unzipdir = _template._unzipdir
        else:
            self.fmu_path = Path(fmu)
            if not self.fmu_path.is_file():
                raise InputError(f"no FMU file at {str(fmu)!r}", value=str(fmu),
                                 rule="the path of an existing .fmu file",
                                 fix="build one with pysweep build / pysweep.build.builder.build_fmu, or fix the path")

            try:
                self.model_description = read_model_description(str(self.fmu_path))
            except Exception as exc:  # not a zip, no XML, XSD failure
                raise InputError(f"{str(fmu)!r} is not a readable FMU: {exc}", value=str(fmu),
                                 rule="an FMI 2.0/3.0 .fmu (zip with modelDescription.xml)",
                                 fix="check the file; `fmpy validate` reports what is wrong") from exc
            if self.model_description.coSimulation is None:
                raise InputError(
                    f"{self.fmu_path.name} has no Co-Simulation interface (FMI {self.model_description.fmiVersion},"
                    " Model Exchange only)", value=str(self.fmu_path),
                    rule="pysweep's time-domain analyses step the FMU with doStep (Co-Simulation)",
                    fix="export the model as a Co-Simulation FMU (e.g. pysweep build) ")
            self._unzipdir = _unzip(self.fmu_path)
        md = self.model_description
        self.fmi_version = md.fmiVersion
        self.tolerance = float(tolerance)
        if not (self.tolerance > 0 and np.isfinite(self.tolerance)):
            raise InputError(f"tolerance {tolerance!r} is not a positive number", value=tolerance,
                             rule="0 < tolerance", fix="e.g. tolerance=1e-8")
        self._vars = {v.name: v for v in md.modelVariables}
        self._resolve_states(state_names)
        settable = [v for v in md.modelVariables
                    if v.causality in ("parameter", "input") and v.type in ("Real", "Float64")
                    and v.variability in ("fixed", "tunable", "continuous")]
        self._param_vr = {v.name: v.valueReference for v in settable}
        self.parameter_names = tuple(self._param_vr)
        self.parameters: dict[str, float] = {}
        if _template is not None:
            self.parameters = dict(_template.parameters)
        if parameters:
            self.set_parameters(**parameters)
        FMUSystem._counter += 1
        self.instance_name = instance_name or f"{md.coSimulation.modelIdentifier}_{FMUSystem._counter}"
        self._instantiate()
        self.t = 0.0
        self.n_steps = 0
        self.n_reinits = 0
        self._initialised = False
        self.reinit()

    # ------------------------------------------------------------------ set-up
    def _resolve_states(self, state_names):
        md = self.model_description
        ders = [u.variable for u in md.derivatives]
        by_state = {d.derivative.name: d for d in ders if d.derivative is not None}
        if state_names is None:
            if not by_state:
                raise InputError(
                    f"{self.fmu_path.name} lists no state derivatives (ModelStructure/Derivatives)",
                    value=str(self.fmu_path),
                    rule="pysweep needs the continuous states and their derivatives to set and sample the state",
                    fix="pass state_names=[...] of states whose derivatives the FMU lists")
            state_names = list(by_state)
        # a co-simulation FMU need not list derivatives: any variable with a settable start value
        # may be named as a state; its time derivative is then estimated from the samples
        startable = [n for n, v in self._vars.items() if v.causality not in ("parameter", "calculatedParameter",
                     "independent") and v.start is not None and v.initial in (None, "exact", "approx")]
        missing = [s for s in state_names if s not in by_state and s not in startable]
        if missing:
            raise UnknownNameError(missing[0], "state", list(by_state) or startable)
        self.state_names = tuple(state_names)
        self.has_derivatives = all(s in by_state for s in state_names)
        self.derivative_names = tuple(by_state[s].name if s in by_state else None for s in state_names)
        self.n_states = len(state_names)
        bad = [s for s in state_names if self._vars[s].start is None
               or self._vars[s].initial not in (None, "exact", "approx")]
        if bad:
            raise InputError(
                f"the states {bad} of {self.fmu_path.name} cannot be set as start values",
                value=bad, rule="every state needs a start value with initial='exact' or 'approx'",
                fix="give the states start values (fixed=true in Modelica) and re-export the FMU")
        self.state_vr = np.array([self._vars[s].valueReference for s in state_names], dtype=np.uint32)
        self.derivative_vr = (np.array([self._vars[d].valueReference for d in self.derivative_names], dtype=np.uint32)
                              if self.has_derivatives else self.state_vr.copy())  # placeholder reads
        self.default_state = np.array([float(self._vars[s].start) for s in state_names])
        self._velocity_map = None

    def _instantiate(self):
        md = self.model_description
        if md.fmiVersion.startswith("2"):

            self._slave = FMU2Slave(guid=md.guid, unzipDirectory=self._unzipdir,
                                    modelIdentifier=md.coSimulation.modelIdentifier,
                                    instanceName=self.instance_name)
            self._slave.instantiate()
            self._c = self._slave.component
            fn = self._slave._functions

            def proto(name, *args):
                addr = ctypes.cast(fn[name], ctypes.c_void_p).value
                return ctypes.CFUNCTYPE(ctypes.c_int, *args)(addr)

            vp, sz, dbl, i = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_int
            self._doStep = proto("fmi2DoStep", vp, dbl, dbl, i)
            self._getReal = proto("fmi2GetReal", vp, vp, sz, vp)
            self._setReal = proto("fmi2SetReal", vp, vp, sz, vp)
            self._reset = proto("fmi2Reset", vp)
            self._setup = proto("fmi2SetupExperiment", vp, i, dbl, dbl, i, dbl)
            self._enter = proto("fmi2EnterInitializationMode", vp)
            self._exit = proto("fmi2ExitInitializationMode", vp)
            self._v3 = False
        elif md.fmiVersion.startswith("3"):

            self._slave = FMU3Slave(instantiationToken=md.instantiationToken, unzipDirectory=self._unzipdir,
                                    modelIdentifier=md.coSimulation.modelIdentifier,
                                    instanceName=self.instance_name)
            self._slave.instantiate()
            self._c = self._slave.instance
            self._v3 = True
        else:
            raise InputError(f"FMI version {md.fmiVersion} is not supported", value=md.fmiVersion,
                             rule="FMI 2.0 or 3.0 Co-Simulation", fix="export an FMI 2.0 Co-Simulation FMU")
        self._rec_vr = np.concatenate([self.state_vr, self.derivative_vr]).astype(np.uint32)
        self._state_buf = np.zeros(self.n_states)
        self._rec_buf = np.zeros(2 * self.n_states)
        self._state_vr_addr = self.state_vr.ctypes.data
        self._state_buf_addr = self._state_buf.ctypes.data
        self._pkey = None  # reinit's cache of the parameter value references and values

    def _check(self, function: str, status: int) -> None:
        if status > 1:  # fmi2Warning = 1 is fine
            self._initialised = False
            raise FMICallError(function, status,
                               f"{function} returned status {status} at t = {self.t:.17g} "
                               f"({self.fmu_path.name}, parameters {self.parameters})")

    # ------------------------------------------------------------------ parameters
    def set_parameters(self, **values: float) -> None:
        """set_parameters(**values): set parameters by name; effective at the next ``reinit``
        (``set_state`` re-initialises). Raises UnknownNameError for a name the FMU lacks, and
        InputError for a non-finite value."""
        for name, value in values.items():
            if name not in self._param_vr:
                raise UnknownNameError(name, "parameter", list(self._param_vr))
            v = float(value)
            if not np.isfinite(v):
                raise InputError(f"parameter {name} = {value!r} is not finite", value=value,
                                 rule="parameters are finite real numbers", fix=f"e.g. --set {name}=1.0")
            self.parameters[name] = v

    def set_parameter(self, name: str, value: float) -> None:
        """set_parameter(name, value): ``set_parameters(**{name: value})``."""
        self.set_parameters(**{name: value})

    def parameter_value(self, name: str) -> float:
        """The value a parameter has at the next ``reinit`` (set value, else the FMU's start)."""
        if name in self.parameters:
            return self.parameters[name]
        if name not in self._param_vr:
            raise UnknownNameError(name, "parameter", list(self._param_vr))
        return float(self._vars[name].start)

    # ------------------------------------------------------------------ state
    def reinit(self, state=None, t: float = 0.0) -> None:
        """reinit(state=None, t=0.0): reset the FMU, apply ``parameters``, set ``state`` (shape
        (N,); default the FMU's start values) as start values and initialise at time ``t``.
        The FMU's integrator restarts (fresh step-size selection)."""
        items = tuple(self.parameters.items())
        if items != self._pkey:  # rebuild the value-reference/value arrays only when they change
            self._pkey = items
            self._np = len(items)
            self._pvr = np.array([self._param_vr[n] for n, _ in items] + self.state_vr.tolist(), dtype=np.uint32)
            self._pval = np.array([v for _, v in items] + [0.0] * self.n_states, dtype=float)
        n_set = self._np
        if state is not None:
            x = np.asarray(state, dtype=float).reshape(-1)
            if x.shape != (self.n_states,):
                raise InputError(f"state has shape {x.shape}, the FMU has {self.n_states} states",
                                 value=x.shape, rule=f"a state is a vector of {self.n_states} values "
                                 f"({', '.join(self.state_names)})", fix="pass a vector in state order")
            if not np.isfinite(x).all():
                raise InputError("state contains non-finite values", value=x.tolist(),
                                 rule="finite state", fix="the run diverged; check the parameters")
            self._pval[n_set:] = x
            n_set += self.n_states
        t = float(t)
        if self._v3:
            s = self._slave
            if self._initialised:
                s.reset()
            if n_set:
                s.setFloat64(self._pvr[:n_set].tolist(), self._pval[:n_set].tolist())
            s.enterInitializationMode(tolerance=self.tolerance, startTime=t)
            s.exitInitializationMode()
        else:
            c = self._c
            if self._initialised:
                st = self._reset(c)
                if st > 1:
                    self._check("fmi2Reset", st)
            self._initialised = False
            st = self._setup(c, 1, self.tolerance, t, 0, 0.0)
            if st > 1:
                self._check("fmi2SetupExperiment", st)
            if n_set:
                st = self._setReal(c, self._pvr.ctypes.data, n_set, self._pval.ctypes.data)
                if st > 1:
                    self._check("fmi2SetReal", st)
            st = self._enter(c)
            if st > 1:
                self._check("fmi2EnterInitializationMode", st)
            st = self._exit(c)
            if st > 1:
                self._check("fmi2ExitInitializationMode", st)
        self._initialised = True
        self.t = t
        self.n_reinits += 1

    def set_state(self, state, t: float | None = None) -> None:
        """set_state(state, t=None): ``reinit(state, t)`` at the current time unless ``t`` given."""
        self.reinit(state, self.t if t is None else t)

    @property
    def state(self) -> np.ndarray:
        """The state vector, shape (N,), a fresh copy."""
        if self._v3:
            self._get(self.state_vr, self._state_buf)
        else:
            st = self._getReal(self._c, self._state_vr_addr, self.n_states, self._state_buf_addr)
            if st > 1:
                self._check("fmi2GetReal", st)
        return self._state_buf.copy()

    def state_and_derivative(self) -> np.ndarray:
        """[x (N), dx/dt (N)] at the current time, shape (2N,); dx/dt is NaN if the FMU does not
        list the states' derivatives."""
        self._get(self._rec_vr, self._rec_buf)
        out = self._rec_buf.copy()
        if not self.has_derivatives:
            out[self.n_states:] = np.nan
        return out

    def _get(self, vr: np.ndarray, out: np.ndarray) -> None:
        if self._v3:
            out[:] = self._slave.getFloat64(vr.tolist())
        else:
            self._check("fmi2GetReal", self._getReal(self._c, vr.ctypes.data, len(vr), out.ctypes.data))

    def read(self, names) -> np.ndarray:
        """read(names): current values of the named Real variables, shape (len(names),)."""
        vr = np.array([self.value_reference(n) for n in names], dtype=np.uint32)
        out = np.zeros(len(vr))
        self._get(vr, out)
        return out

    def value_reference(self, name: str) -> int:
        v = self._vars.get(name)
        if v is None:
            raise UnknownNameError(name, "variable", list(self._vars))
        return v.valueReference

    def state_index(self, name: str) -> int:
        """Index of a state by name (raises UnknownNameError listing the states)."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise UnknownNameError(name, "state", list(self.state_names)) from None

    # ------------------------------------------------------------------ stepping
    def advance(self, dt: float) -> None:
        """advance(dt): one ``doStep`` from ``t`` to ``t + dt`` (dt > 0)."""
        t = self.t
        if self._v3:
            self._slave.doStep(t, dt)
        else:
            st = self._doStep(self._c, t, dt, 1)
            if st:
                self._check("fmi2DoStep", st)
        self.t = t + dt
        self.n_steps += 1

    def advance_to(self, t_end: float) -> None:
        """advance_to(t_end): one ``doStep`` to exactly ``t_end`` (no-op if t_end == t)."""
        if t_end > self.t:
            self.advance(t_end - self.t)
            self.t = float(t_end)

    def record(self, times, out: np.ndarray) -> None:
        """record(times, out): doStep to each communication point ``times[k]`` (increasing, all
        > t) and write ``[x (N), dx/dt (N)]`` there into ``out[k]``.

        ``out`` is a preallocated C-contiguous float64 array of shape (len(times), 2N). The step
        sizes are ``times[k] - times[k-1]`` so that the FMU lands on ``times[k]`` exactly.
        """
        times = np.asarray(times, dtype=float)
        n = len(times)
        if out.shape != (n, 2 * self.n_states) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise InputError(f"record buffer has shape {out.shape}/{out.dtype}", value=out.shape,
                             rule=f"a C-contiguous float64 array of shape ({n}, {2 * self.n_states})",
                             fix="allocate with np.empty((len(times), 2*n_states))")
        if self._v3:
            for k in range(n):
                self.advance(times[k] - self.t)
                self.t = float(times[k])
                out[k] = self._slave.getFloat64(self._rec_vr.tolist())
            return
        c, dostep, getreal = self._c, self._doStep, self._getReal
        vr, nvr = self._rec_vr.ctypes.data, len(self._rec_vr)
        base, stride = out.ctypes.data, out.strides[0]
        tl = times.tolist()
        hl = np.diff(np.concatenate([[self.t], times])).tolist()
        if min(hl) <= 0:
            raise InputError("record times must increase and lie after the current time",
                             value=(self.t, tl[0]), rule="t < times[0] < times[1] < ...",
                             fix="pass a strictly increasing time grid starting after system.t")
        t = self.t
        try:
            for k in range(n):
                st = dostep(c, t, hl[k], 1)
                if st:
                    self._check("fmi2DoStep", st)
                t = tl[k]
                st = getreal(c, vr, nvr, base + k * stride)
                if st:
                    self._check("fmi2GetReal", st)
        finally:
            self.t = t
            self.n_steps += n
        if not self.has_derivatives:  # second-order differences of the samples (use many per period)
            N = self.n_states
            out[:, N:] = np.gradient(out[:, :N], times, axis=0, edge_order=2) if n >= 3 else np.nan

    # ------------------------------------------------------------------ snapshots, clones
    def snapshot(self, serialize: bool = False) -> Snapshot:
        """snapshot(serialize=False): the FMU state (``fmiGetFMUstate``) and ``t``; with
        ``serialize`` also its bytes. Restore with ``restore``. Needs canGetAndSetFMUstate."""
        if not self.model_description.coSimulation.canGetAndSetFMUstate:
            raise PysweepError(f"{self.fmu_path.name} cannot get/set its FMU state",
                               fix="use state / set_state (re-initialisation) instead")
        h = self._slave.getFMUstate()
        ser = bytes(self._slave.serializeFMUstate(h)) if serialize else None
        return Snapshot(h, self.t, id(self), ser)

    def restore(self, snap: Snapshot) -> None:
        """restore(snap): ``fmiSetFMUstate`` of a snapshot of this instance (or its bytes)."""
        if snap.owner != id(self):
            if snap.serialized is None:
                raise InputError("snapshot belongs to another FMU instance", value=snap.owner,
                                 rule="restore a snapshot into the instance that made it",
                                 fix="take it with snapshot(serialize=True) to move it between instances")
            h = self._slave.deSerializeFMUstate(snap.serialized)
        else:
            h = snap.handle
        self._slave.setFMUstate(h)
        self.t = snap.t
        self._initialised = True

    def clone(self) -> FMUSystem:
        """clone(): a new instance of the same FMU with the same parameters and tolerance."""
        return FMUSystem(None, tolerance=self.tolerance, state_names=list(self.state_names),
                         _template=self)

    def velocity_index(self, name: str) -> int | None:
        """Index of the state equal to d(name)/dt (e.g. ``va`` for ``xa``), found by probing the
        FMU at a random state; None if no state is that derivative."""
        if self._velocity_map is None:
            saved_t, saved = self.t, self.state
            rng = np.random.default_rng(12345)
            probes = []
            for _ in range(2):
                self.reinit(self.default_state + rng.uniform(0.5, 1.5, self.n_states), self.t)
                probes.append(self.state_and_derivative())
            self.reinit(saved, saved_t)
            n = self.n_states
            vmap = {}
            for i in range(n):
                for j in range(n):
                    if all(p[n + i] == p[j] for p in probes):
                        vmap[i] = j
                        break
            self._velocity_map = vmap
        return self._velocity_map.get(self.state_index(name))

    def close(self) -> None:
        """Free the FMU instance (the object is unusable afterwards)."""
        s = getattr(self, "_slave", None)
        if s is not None:
            try:
                s.terminate()
            except Exception:
                pass
            try:
                s.freeInstance()
            except Exception:
                pass
            self._slave = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return (f"FMUSystem({self.fmu_path.name}, states={list(self.state_names)}, t={self.t:g}, "
                f"parameters={self.parameters})")


class StroboscopicMap:
    """StroboscopicMap(system, period): the period-``period`` map of a periodically forced system,
    x_{k+1} = P(x_k), one ``doStep`` per application.

    ``step(n=1)`` advances n periods and returns the state (N,); ``orbit(n)`` returns the n
    points, shape (n, N). Time stays on the grid t0 + k·period (computed as multiples, no drift).
    """

    def __init__(self, system: FMUSystem, period: float):
        if not period > 0:
            raise InputError(f"period {period!r} is not positive", value=period, rule="period > 0",
                             fix="pass 2*pi/omega")
        self.system, self.period = system, float(period)
        self.k = 0
        self.t0 = system.t

    def step(self, n: int = 1) -> np.ndarray:
        for _ in range(n):
            self.k += 1
            self.system.advance_to(self.t0 + self.k * self.period)
        return self.system.state

    def orbit(self, n: int) -> np.ndarray:
        times = self.t0 + self.period * np.arange(self.k + 1, self.k + n + 1)
        out = np.empty((n, 2 * self.system.n_states))
        self.system.record(times, out)
        self.k += n
        return out[:, : self.system.n_states].copy()


def periodic_orbit(system: FMUSystem, x0, period: float, k: int = 1, *, t0: float = 0.0, scale=None,
                   d0: float = 1e-6, h_min: float | None = None, xtol: float = 1e-7, max_iter: int = 8):
    """periodic_orbit(system, x0, period, k=1, *, t0=0.0, scale=None, d0=1e-6, h_min=None, xtol=1e-7,
    max_iter=8) -> PeriodicOrbit

    A fixed point of the k-fold stroboscopic map P^k (x ↦ the state k·period after ``reinit(x, t0)``)
    by Newton's method (shooting), and its Floquet multipliers: the eigenvalues of the monodromy
    matrix ∂P^k/∂x, approximated by forward differences of N + 1 runs per iteration
    (x and x + δ_j e_j, δ_j = max(d0·scale_j, h_min); base and perturbed runs are re-initialised
    alike, so the integrator's errors largely cancel). Only ``reinit``/``advance_to``/``state`` are
    used: any periodically forced FMU works; ``t0`` sets the forcing phase.

    ``h_min`` (default 1e4 × the system's tolerance) bounds the differences from below: FMI 2 passes
    one tolerance, which FMUs (ours included) also apply as an absolute error bound, so a
    difference quotient with step δ carries an error ~tolerance/δ. Measured at rest (F = 0, where
    the exact multipliers are exp(λT) of the linearisation, |μ|max = 0.600194): δ = 1e-12 gives
    1.32 (a false instability), δ = 1e-6 gives 0.59921, δ ≥ 1e-4 gives 0.60016–0.60019.

    Keywords:
        x0: start guess (N,), e.g. the last stroboscopic point of a recording.
        scale: positive magnitude per state (N,) for the difference steps and the convergence test
            (default max(|x0_j|, 1e-6·‖x0‖∞), or 1 if x0 = 0).
        xtol: converged when every Newton step |dx_j| ≤ xtol·scale_j (default 1e-7).
        max_iter: Newton iterations (default 8); from the third on, a residual that has not
            halved stops the iteration (not converging).

    Returns:
        PeriodicOrbit(state, multipliers (N,) complex, sorted by modulus descending, max_modulus,
        converged, iterations, residual = max_j |P^k(x)_j − x_j| / scale_j, n_runs). Not converged
        (e.g. near a fold, where ∂P^k/∂x − I is singular, or a diverging run) is data:
        ``converged=False`` with the last iterate. The system is left at the end of the last run.
    """

    if not (period > 0 and np.isfinite(period)):
        raise InputError(f"period {period!r} is not positive", value=period, rule="period > 0",
                         fix="pass 2*pi/omega")
    k = int(k)
    if k < 1:
        raise InputError(f"k = {k} is not a whole number ≥ 1", value=k, rule="k ≥ 1", fix="k=1")
    x = np.asarray(x0, dtype=float).reshape(-1).copy()
    N = system.n_states
    if x.shape != (N,):
        raise InputError(f"x0 has shape {x.shape}, the FMU has {N} states", value=x.shape,
                         rule=f"({N},) in state order {system.state_names}", fix="pass a state vector")
    if scale is None:
        top = float(np.max(np.abs(x)))
        s = np.maximum(np.abs(x), 1e-6 * top) if top > 0 else np.ones(N)
    else:
        s = np.asarray(scale, dtype=float).reshape(-1)
        if s.shape != (N,) or not np.all(s > 0):
            raise InputError("scale must be N positive numbers", value=np.asarray(scale).tolist(),
                             rule=f"shape ({N},), every entry > 0", fix="e.g. the largest |x_j| seen")
    if h_min is None:
        h_min = 1e4 * float(getattr(system, "tolerance", 0.0))
    t_end = t0 + k * float(period)
    n_runs = 0

    def P(y):
        nonlocal n_runs
        system.reinit(y, t0)
        system.advance_to(t_end)
        n_runs += 1
        return system.state

    J = np.eye(N)
    converged, it, residual = False, 0, np.inf
    try:
        for it in range(1, max_iter + 1):
            px = P(x)
            previous, residual = residual, float(np.max(np.abs(px - x) / s))
            if it >= 3 and residual > 0.5 * previous:
                break  # not converging (no orbit nearby, or a fold where ∂P/∂x − I is singular)
            for j in range(N):
                h = max(d0 * s[j], h_min)
                e = x.copy()
                e[j] += h
                J[:, j] = (P(e) - px) / h
            if not np.all(np.isfinite(J)):
                break
            dx = np.linalg.solve(J - np.eye(N), x - px)
            x = x + dx
            if not np.all(np.isfinite(x)):
                break
            if np.all(np.abs(dx) <= xtol * s):
                converged = True
                residual = float(np.max(np.abs(P(x) - x) / s))
                break
    except (FMICallError, np.linalg.LinAlgError):
        converged = False
    mu = np.linalg.eigvals(J) if np.all(np.isfinite(J)) else np.full(N, np.nan + 0j)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return PeriodicOrbit(state=x, multipliers=mu, max_modulus=float(np.abs(mu[0])), converged=converged,
                         iterations=it, residual=residual, n_runs=n_runs, period=float(period), k=k)


def open_system(fmu=None, *, model: str | None = None, parameters: dict | None = None,
                tolerance: float = 1e-8) -> FMUSystem:
    """open_system(fmu=None, *, model=None, parameters=None, tolerance=1e-8): an FMUSystem of the
    given FMU file, or of a shipped model built with ``pysweep.build.builder.build_fmu(model)``."""
    if fmu is None:

        fmu = build_fmu(model or "nondimensional").path
    return FMUSystem(fmu, parameters=parameters, tolerance=tolerance)
