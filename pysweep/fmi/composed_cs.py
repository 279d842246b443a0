"""A co-simulation master for an SSP whose components are stepped through their own co-simulation
interfaces (``CoSimulatedSystem``): what runs when a component has no Model Exchange, and the
measure of what co-simulation costs in accuracy (against ``pysweep.fmi.composed.ComposedSystem``).

The scheme, stated (every result's ``settings`` carries it):

- **Macro step** h (``macro_step``; default the SSP's suggested step, ``pysweep compose
  --step-size``): every component steps from t to t + h (``doStep``), Jacobi-style, with its
  inputs set at t. The last step before an ``advance_to`` target is shortened to land on it.
- **Exchange at every communication point**: the copy schedule of ``pysweep.fmi.composition``
  (outputs read and inputs written in the order of the feedthrough graph), so that an output with
  direct feedthrough (e.g. the hand-arm system's ``Fha``, which depends on ``xH``, ``vH``) is read
  after its inputs have their values at that time, not the previous step's.
- **Input extrapolation** of order p (``extrapolation``, default 1): over [t_k, t_k + h] each input
  follows the polynomial through its values at the last p + 1 communication points, extrapolated.
  A component that can interpolate inputs (FMI 2.0 ``canInterpolateInputs``, pysweep's own glue
  included) gets its derivatives, ``fmi2SetRealInputDerivatives`` of order 1 (and 2 for p = 2),
  and integrates the polynomial; an FMI 3.0 component that provides intermediate update for its
  connected inputs (``providesIntermediateUpdate``, the inputs ``intermediateUpdate="true"``, as
  pysweep's FMI 3.0 glue declares them) is instantiated with the callback and given the
  polynomial's value before each of its right-hand sides inside ``fmi3DoStep`` (the same
  coupling error, called from Python: about twice the cost per macro step); any other component
  holds the polynomial's value at the step's midpoint t_k + h/2, which integrates a linear input
  exactly on average. p = 0 holds u(t_k) (what FMPy's and libcosim's
  fixed-step masters do): the coupling error is O(h). With p ≥ 1 it is O(h²) (the first step,
  with no history, holds; measured: ``tests/fmi/ssp/test_composed_cs.py``).

States: the components' declared continuous states (``ModelStructure`` derivatives), set as
start values at ``reinit``. A component that declares none (e.g. a PythonFMU) keeps an internal
state pysweep cannot set: such a system runs from its start values (``reinit()``), and
``reinit(state)`` is refused.
"""
from __future__ import annotations

import ctypes
import functools
import math
import zipfile

import numpy as np

from pysweep.errors import FMICallError, InputError, UnknownNameError
from pysweep.fmi.composed_base import ComposedBase
from pysweep.fmi.composition import CS, CopySchedule
from pysweep.fmi.instance import _proto

EXTRAPOLATION_ORDERS = (0, 1, 2)


def extrapolation_derivatives(times, values, order: int) -> list[np.ndarray]:
    """The derivatives (1st, 2nd, ...) at ``times[-1]`` of the polynomial of degree ``order``
    through the last ``order + 1`` points (Newton's divided differences); ``values`` (m, n)."""
    t = np.asarray(times[-(order + 1):], float)
    u = np.asarray(values[-(order + 1):], float)
    if order == 0:
        return []
    d1 = (u[-1] - u[-2]) / (t[-1] - t[-2])
    if order == 1:
        return [d1]
    d0 = (u[-2] - u[-3]) / (t[-2] - t[-3])
    second = (d1 - d0) / (t[-1] - t[-3])  # f[t0, t1, t2]
    # p(t) = u2 + d1 (t - t2) + second (t - t2)(t - t1): p'(t2) = d1 + second (t2 - t1), p'' = 2 second
    return [d1 + second * (t[-1] - t[-2]), 2 * second]


class IntermediateInputs:
    """FMI 3.0 intermediate update of one component: inside ``fmi3DoStep``, before each evaluation
    of its right-hand side at t, the FMU calls back and its connected inputs are set to the master's
    extrapolation polynomial at t (``fmi3SetFloat64``). A failure inside the callback (which cannot
    raise through the FMU) is kept and raised after the step."""

    def __init__(self, vr):
        self.vr = np.ascontiguousarray(vr, dtype=np.uint32)
        self.values = np.zeros(len(self.vr))
        self.inst = self.t0 = self.u0 = None
        self.derivatives: list = []
        self.status = 0
        self.callback = fmi3_intermediate_update_callback(self._call)

    def keywords(self) -> dict:
        return {"intermediateUpdate": self.callback, "requiredIntermediateVariables": [int(v) for v in self.vr]}

    def _call(self, env, t, set_requested, get_allowed, finished, can_return_early, early_return, early_time):
        if not set_requested or self.u0 is None or self.inst is None:
            return
        tau = t - self.t0
        u = self.u0 + (self.derivatives[0] * tau if self.derivatives else 0.0)
        if len(self.derivatives) > 1:
            u = u + 0.5 * self.derivatives[1] * tau * tau
        self.values[:] = u
        st = self.inst.set_reals(self.vr.ctypes.data, len(self.vr), self.values.ctypes.data)
        self.status = max(self.status, st)


@functools.lru_cache(maxsize=64)
def intermediate_inputs(path) -> frozenset:
    """The variables an FMI 3.0 FMU declares ``intermediateUpdate="true"`` (FMPy's reader skips the
    attribute), read from its modelDescription.xml."""
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    variables = root.find("ModelVariables")
    return frozenset(v.get("name") for v in (variables if variables is not None else ())
                     if v.get("intermediateUpdate") == "true")


def fmi3_intermediate_update_callback(fn):
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback

    return fmi3IntermediateUpdateCallback(fn)


class CoSimulatedSystem(ComposedBase):
    """CoSimulatedSystem(ssp, *, parameters=None, tolerance=1e-8, macro_step=None, extrapolation=1,
    input_derivatives=True, states=None, forcing_frequency=None, forcing_amplitude=None)

    ``input_derivatives`` False: every component holds the extrapolated midpoint value, even one
    that could take input derivatives (the fallback, for comparison).

    The components of an SSP coupled by the fixed-step master of the module docstring, with the
    system interface (``reinit``, ``advance_to``, ``record``, ``state``, ``read``, ...) of
    ``pysweep.fmi.composed.ComposedSystem``.

    Raises:
        InputError: a component without FMI co-simulation, a macro step that is not positive, an
            extrapolation order not in 0, 1, 2.
    """

    interface = CS

    def __init__(self, ssp, *, parameters: dict | None = None, tolerance: float = 1e-8, macro_step=None,
                 extrapolation: int = 1, input_derivatives: bool = True, states=None,
                 forcing_frequency: str | None = None, forcing_amplitude: str | None = None,
                 instance_name: str | None = None, interface: str | None = None):
        self._open_file(ssp)
        comp = self.composition
        missing = [u.name for u in comp.units if CS not in u.info.identifiers]
        if missing:
            raise InputError(f"component {missing[0]} has no co-simulation interface", value=missing[0],
                             rule="the co-simulation master steps every component's doStep",
                             fix="use the Model Exchange composition (interface='model-exchange')")
        h = comp.description.step_size if macro_step is None else macro_step
        if h is None or not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise InputError(f"macro step {h!r} is not a positive number", value=h, rule="0 < macro_step",
                             fix="macro_step=0.01, or compose the SSP with --step-size")
        if extrapolation not in EXTRAPOLATION_ORDERS:
            raise InputError(f"extrapolation order {extrapolation!r} is not 0, 1 or 2", value=extrapolation,
                             rule="0 (hold), 1 (linear) or 2 (quadratic)", fix="extrapolation=1")
        self.macro_step, self.extrapolation, self.tolerance = float(h), int(extrapolation), float(tolerance)
        self.input_derivatives = bool(input_derivatives)
        self._setters = self._setter_insts = self._writes = None
        self.state_names = tuple(states or comp.state_names)
        if sorted(self.state_names) != sorted(comp.state_names):
            bad = next((n for n in self.state_names if n not in comp.state_names), self.state_names[0])
            raise UnknownNameError(bad, "state", list(comp.state_names))
        self._perm = np.array([comp.state_names.index(n) for n in self.state_names], dtype=int)
        self.derivative_names = tuple(f"der({n})" for n in self.state_names)
        self.has_derivatives = True
        self.parameter_names = comp.parameter_names
        self.omega_name, self.amplitude_name = self._forcing(forcing_frequency, forcing_amplitude)
        self.default_state = np.array([self._start(n) for n in self.state_names])
        self.hidden_state = [u.name for u in comp.units if not u.states and u.info.startable]
        self.parameters: dict = {}
        self.configure(parameters or {})
        self.schedule = CopySchedule(comp, from_states=False)
        self.t, self.n_steps, self.n_reinits, self.n_macro_steps = 0.0, 0, 0, 0
        self._intermediate = [None] * len(comp.units)
        for i in range(len(comp.units)):
            self._instantiate(i)
        self._history: list = []
        self.reinit()

    # ------------------------------------------------------------------ set-up
    def _start(self, name: str) -> float:
        i, local = self.composition.owner[name]
        v = self.composition.units[i].info.variables[local].start
        return 0.0 if v is None else float(v)

    @property
    def recipe_options(self) -> dict:
        """The settings a worker process needs to open the same master (``SystemSpec.options``)."""
        return {"macro_step": self.macro_step, "extrapolation": self.extrapolation,
                "input_derivatives": self.input_derivatives}

    def _mode(self, i: int) -> str:
        """How unit i's inputs follow the extrapolation: "derivatives" (FMI 2.0 canInterpolateInputs),
        "intermediate" (FMI 3.0 intermediate update, its connected inputs declared for it) or
        "midpoint" (held at the polynomial's midpoint value)."""
        unit = self.composition.units[i]
        cs = unit.file.model_description.coSimulation
        if not self.input_derivatives or cs is None:
            return "midpoint"
        if unit.info.fmi_version.startswith("2"):
            return "derivatives" if cs.canInterpolateInputs else "midpoint"
        fed = [n for op in self.schedule.write_ops() if op.unit == i for n in op.names]
        ok = bool(getattr(cs, "providesIntermediateUpdate", False)) and set(fed) <= intermediate_inputs(unit.file.path)
        return "intermediate" if ok and fed else "midpoint"

    def _interpolates(self, i: int) -> bool:
        return self._mode(i) == "derivatives"

    def _instantiate(self, i: int) -> None:
        """As ComposedBase's, and an FMI 3.0 unit that takes intermediate updates gets its callback."""
        if self._mode(i) != "intermediate":
            self._intermediate[i] = None
            super()._instantiate(i)
            return
        from pysweep.fmi.instance import FMI3Instance

        unit = self.composition.units[i]
        if self._insts[i] is not None:
            self._insts[i].free()
        hook = IntermediateInputs([v for op in self.schedule.write_ops() if op.unit == i for v in op.vr])
        inst = FMI3Instance.__new__(FMI3Instance)
        inst.instantiate_keywords = hook.keywords()
        ComposedBase._counter += 1
        inst.__init__(unit.file, CS, f"{unit.name}_{ComposedBase._counter}")
        hook.inst = inst
        self._insts[i], self._intermediate[i], self._fresh[i] = inst, hook, True

    @property
    def _input_derivatives(self) -> list:
        """Per unit: fmi2SetRealInputDerivatives (a ctypes prototype), or None (midpoint hold)."""
        if self._setters is None or len(self._setters) != len(self._insts) or self._setter_insts != self._insts:
            vp, sz = ctypes.c_void_p, ctypes.c_size_t
            self._setters = [_proto(inst._fmu.dll, "fmi2SetRealInputDerivatives", vp, vp, sz, vp, vp)
                             if self._interpolates(i) else None for i, inst in enumerate(self._insts)]
            self._setter_insts = list(self._insts)
        return self._setters

    @property
    def settings(self) -> dict:
        comp = self.composition
        words = {"derivatives": "input derivatives (fmi2SetRealInputDerivatives)",
                 "intermediate": "the polynomial at each right-hand side (FMI 3.0 intermediate update)",
                 "midpoint": "held at the extrapolated midpoint value"}
        how = {u.name: words[self._mode(i)] for i, u in enumerate(comp.units)}
        return {"interface": CS, "interface_reason": self.interface_reason, "states": list(self.state_names),
                "fmi_version": self.fmi_version, "integrator": "each component's own (doStep)",
                "master": "fixed-step Jacobi, exchange in feedthrough order at every communication point",
                "macro_step": self.macro_step, "extrapolation_order": self.extrapolation,
                "input_extrapolation": how if self.extrapolation else "held over each macro step",
                "system": comp.name, "components": {u.name: u.file.path.name for u in comp.units},
                "connections": [f"{c.start} -> {c.end}" for c in comp.description.connections],
                "copy_schedule": [op.text(comp.units) for op in self.schedule.ops]}

    @property
    def interface_reason(self) -> str:
        missing = [u.name for u in self.composition.units if "model-exchange" not in u.info.identifiers]
        return (f"{', '.join(missing)} {'has' if len(missing) == 1 else 'have'} no Model Exchange: the co-simulation "
                f"master" if missing else "requested: the co-simulation master") + (
                f" (macro step {self.macro_step:g}, input extrapolation of order {self.extrapolation})")

    # ------------------------------------------------------------------ state
    def reinit(self, state=None, t: float = 0.0) -> None:
        """reinit(state=None, t=0.0): every component reset (re-instantiated if that fails), its
        parameters and its states (as start values) set, initialised at ``t`` with the
        tolerance; then the exchange at ``t``. The extrapolation history restarts."""
        comp = self.composition
        x = self.default_state.copy() if state is None else np.asarray(state, dtype=float).reshape(-1)
        if x.shape != (len(self.state_names),) or not np.isfinite(x).all():
            raise InputError(f"state {x.tolist()} is not {len(self.state_names)} finite values", value=x.shape,
                             rule=f"a state is a vector of ({', '.join(self.state_names)})", fix="pass a finite vector")
        if state is not None and self.hidden_state:
            raise InputError(f"the state of {', '.join(self.hidden_state)} cannot be set: it declares no continuous "
                             "states (ModelStructure/Derivatives)", value=self.hidden_state,
                             rule="a co-simulated system is re-initialised at a state only if every component "
                                  "declares its states", fix="run it from its start values (reinit())")
        xs = np.zeros(comp.n_states)
        xs[self._perm] = x
        for i, unit in enumerate(comp.units):
            if not self._fresh[i]:
                try:
                    self._insts[i].reset()
                except FMICallError:
                    self._instantiate(i)
            self._fresh[i] = False
            vr, vals = self._unit_values(i)  # the parameters, then the states as start values
            vr_a = np.concatenate([vr, [unit.info.variables[s].vr for s in unit.states]]).astype(np.uint32)
            val_a = np.concatenate([vals, xs[unit.offset:unit.offset + unit.n_states]])
            self._insts[i].initialize(self.tolerance, float(t), vr_a.ctypes.data, val_a.ctypes.data, len(vr_a))
        self.t = float(t)
        self._history = []
        self._exchange()
        self.n_reinits += 1

    def _exchange(self) -> None:
        """The copy schedule at the current time; the values written are the history's next row."""
        self.schedule.run(self._insts, self.t, None)
        self._history.append((self.t, [vals.copy() for vals in self.schedule.written()]))
        del self._history[:-3]

    def _extrapolate(self, h: float) -> None:
        """Before a step of size h: each unit's inputs as the extrapolation polynomial (module docstring)."""
        order = min(self.extrapolation, len(self._history) - 1)
        if order == 0:
            return
        times = [t for t, _ in self._history]
        setters = self._input_derivatives
        for k, (op, vr, orders) in enumerate(self._write_arrays()):
            values = [rows[k] for _, rows in self._history]
            derivs = extrapolation_derivatives(times, values, order)
            inst, setter, hook = self._insts[op.unit], setters[op.unit], self._intermediate[op.unit]
            if hook is not None:  # FMI 3.0: the FMU asks for the inputs inside doStep
                hook.t0, hook.u0, hook.derivatives = self.t, np.array(values[-1]), derivs
            elif setter is not None:
                for o, d in enumerate(derivs, start=1):
                    arr = np.ascontiguousarray(d, dtype=float)
                    st = setter(inst.c, vr.ctypes.data, len(vr), orders[o - 1].ctypes.data, arr.ctypes.data)
                    if st > 1:
                        inst.check("fmi2SetRealInputDerivatives", st, f"order {o} at t = {self.t:.17g}")
            else:
                u = np.ascontiguousarray(values[-1] + derivs[0] * (h / 2) + (derivs[1] * h * h / 8 if order == 2 else 0.0))
                st = inst.set_reals(vr.ctypes.data, len(vr), u.ctypes.data)
                if st > 1:
                    inst.check("SetReal", st, f"extrapolated inputs at t = {self.t:.17g}")

    def _write_arrays(self) -> list:
        """(write entry, its value references, its derivative orders 1 and 2), made once."""
        if self._writes is None:
            self._writes = [(op, np.ascontiguousarray(op.vr, dtype=np.uint32),
                             (np.full(len(op.vr), 1, dtype=np.intc), np.full(len(op.vr), 2, dtype=np.intc)))
                            for op in self.schedule.write_ops()]
        return self._writes

    def _step(self, h: float) -> None:
        for hook in self._intermediate:  # a step without history holds the inputs
            if hook is not None:
                hook.u0 = None
        self._extrapolate(h)
        t = self.t
        for inst, hook in zip(self._insts, self._intermediate):
            st = inst.do_step(t, h)
            if hook is not None and hook.status > 1:
                st, hook.status = hook.status, 0
            if st > 1:
                raise FMICallError("DoStep", st, f"{inst.error('DoStep', st).message} from t = {t:.17g}, step {h:.17g} "
                                   f"({self.fmu_path.name}, parameters {self.parameters})")
        self.t = t + h
        self.n_macro_steps += 1
        self._exchange()

    def advance(self, dt: float) -> None:
        self.advance_to(self.t + dt)

    def advance_to(self, t_end: float, max_step: float | None = None) -> None:
        """Macro steps of h from ``t`` to exactly ``t_end`` (the last one shortened)."""
        t_end = float(t_end)
        while t_end - self.t > 1e-12 * max(1.0, abs(t_end)):
            h = min(self.macro_step, t_end - self.t)
            if t_end - (self.t + h) < 1e-9 * self.macro_step:
                h = t_end - self.t
            self._step(h)
        self.t = t_end if abs(self.t - t_end) <= 1e-9 * max(1.0, abs(t_end)) else self.t
        self.n_steps += 1

    @property
    def state(self) -> np.ndarray:
        return self._read_units("states")[self._perm]

    def _read_units(self, what: str) -> np.ndarray:
        out = []
        for inst, unit in zip(self._insts, self.composition.units):
            names = unit.states if what == "states" else unit.info.derivatives
            out.append(inst.read([unit.info.variables[n].vr for n in names]))
        return np.concatenate(out) if out else np.zeros(0)

    def state_and_derivative(self) -> np.ndarray:
        return np.concatenate([self.state, self._read_units("derivatives")[self._perm]])

    def record(self, times, out: np.ndarray) -> None:
        times = np.asarray(times, dtype=float)
        if out.shape != (len(times), 2 * self.n_states):
            raise InputError(f"record buffer has shape {out.shape}", value=out.shape,
                             rule=f"({len(times)}, {2 * self.n_states})", fix="np.empty((len(times), 2*n_states))")
        for k, tk in enumerate(times.tolist()):
            self.advance_to(tk)
            out[k] = self.state_and_derivative()

    def read(self, names) -> np.ndarray:
        out = np.zeros(len(names))
        for k, name in enumerate(names):
            i, local = self.composition.resolve(name)
            out[k] = self._insts[i].read([self.composition.units[i].info.variables[local].vr])[0]
        return out

    def clone(self) -> CoSimulatedSystem:
        return CoSimulatedSystem(self.file, parameters=self.parameters, tolerance=self.tolerance,
                                 macro_step=self.macro_step, extrapolation=self.extrapolation,
                                 input_derivatives=self.input_derivatives, states=list(self.state_names),
                                 forcing_frequency=self.omega_name, forcing_amplitude=self.amplitude_name)

    def __repr__(self) -> str:
        return (f"CoSimulatedSystem({self.fmu_path.name}, h = {self.macro_step:g}, order {self.extrapolation}, "
                f"t={self.t:g}, parameters={self.parameters})")

