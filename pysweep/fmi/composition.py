"""A system of component FMUs made one system: its names, its state vector and its copy schedule,
as pure data (``Composition``), from an SSP's ``SystemDescription`` (``pysweep.fmi.ssp``).

- **States**: every component's continuous states, component after component in the SSP's order,
  each in its FMU's order (the Model Exchange state vector of each unit is a slice of one vector).
- **Names**: a state, an output and a settable quantity (a parameter, or an input no connection
  feeds) is addressed as ``Component.name``, and as ``name`` alone where no other component has
  one of that kind and name (the SSP reader's rule, ``SystemDescription.resolve``). The names the
  system lists (``state_names``, ``parameter_names``) are the short ones where they are
  unambiguous: for machine + hand-arm system + absorber they are the monolithic model's names.
- **Copy schedule**: what every right-hand side does between setting the units' states and
  reading their derivatives. Each connection's output is read (``GetReal``) once all the inputs it
  depends on directly (the FMU's ``ModelStructure`` feedthrough) are written, and written into its
  input (``SetReal``) through the connection's linear transformation ``factor * y + offset``. The
  outputs are taken in levels of the feedthrough graph: level 0 depends on no connected input
  (e.g. the machine's states xH, vH), level k on outputs of levels < k; per level one read per
  unit, then one write per unit. A loop of direct feedthrough has no such order: it is refused
  (an algebraic loop, ``pysweep.fmi.ssp.check_system``).

The runtime side (``CopySchedule``: the arrays the compiled loop reads, and the same copies for the
Python reference path) follows from it; ``pysweep.fmi.composed`` integrates the system.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from pysweep.dynamics.forcing import declared_amplitude, declared_frequency
from pysweep.dynamics.protocol import finite_parameter
from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.file import FMUFile, ModelInfo, Variable
from pysweep.fmi.ssp.system import SystemDescription, algebraic_loop, check_system

ME, CS = "model-exchange", "co-simulation"


@dataclass(frozen=True)
class Unit:
    """One component: its name, FMU, state slice and what the system sets in it.

    ``states``: the FMU's state names (``ModelInfo.states``); ``offset``: where its slice starts;
    ``settable``: local name -> the system's name of every parameter and unconnected input;
    ``values``: local name -> the SSP parameter set's value (what every re-initialisation sets)."""

    name: str
    file: FMUFile
    states: tuple
    offset: int
    settable: dict
    values: dict

    @property
    def info(self):
        return self.file.info

    @property
    def n_states(self) -> int:
        return len(self.states)


READ, WRITE, STATES = 0, 1, 2  # the kinds of CopyOp (pysweep_me_copy's COPY_READ, COPY_WRITE, COPY_STATES)


@dataclass(frozen=True)
class CopyOp:
    """One entry of the copy schedule: read ``names`` (outputs) of unit ``unit`` into the buffer's
    ``slots`` (``kind`` READ: ``GetReal``; STATES: outputs that are states of the unit, taken
    from the state vector at ``states``, the value ``GetReal`` returns), or write them (inputs)
    from the slots as ``factor * value + offset`` (WRITE). ``vr``: their value references in that
    unit."""

    kind: int
    unit: int
    names: tuple
    vr: tuple
    slots: tuple
    factor: tuple = ()
    offset: tuple = ()
    states: tuple = ()

    @property
    def write(self) -> bool:
        return self.kind == WRITE

    def text(self, units) -> str:
        u = units[self.unit].name
        what = {READ: "read", WRITE: "write", STATES: "take the states"}[self.kind]
        return f"{what} {', '.join(f'{u}.{n}' for n in self.names)}"


@dataclass(frozen=True)
class Composition:
    """The system of ``description`` as one system (module docstring).

    Attributes:
        description: the SSP's ``SystemDescription`` (checked).
        units: the components, in the SSP's order.
        state_names: the system's state names (short where unambiguous), in state-vector order.
        parameter_names: the settable names (parameters, then unconnected inputs), short where
            unambiguous.
        owner: system name (state, parameter or output) -> (unit index, local name).
        defaults: parameter name -> its value in the SSP's default parameter set (else the FMU's
            start value).
        schedule: the copy schedule, in execution order; n_slots: the buffer it needs.
        interfaces: the FMI interfaces every component has (``model-exchange`` first).
        info: the system described as a ``ModelInfo`` (variables by the system's names), for
            everything that describes results (units, descriptions, start values).
    """

    description: SystemDescription
    units: tuple
    state_names: tuple
    parameter_names: tuple
    owner: dict
    defaults: dict
    schedule: tuple
    n_slots: int
    interfaces: tuple
    info: ModelInfo
    outputs: tuple = field(default=())

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def name(self) -> str:
        return self.description.name

    def unit_index(self, name: str) -> int:
        for i, u in enumerate(self.units):
            if u.name == name:
                return i
        raise UnknownNameError(name, "component", [u.name for u in self.units])

    def resolve(self, name: str) -> tuple[int, str]:
        """(unit index, local name) of a variable of the system: one of its names, or
        ``Component.variable`` for any variable of a component.

        Raises:
            UnknownNameError: no such variable.
        """
        if name in self.owner:
            return self.owner[name]
        head, dot, tail = name.partition(".")
        if dot and any(u.name == head for u in self.units):
            i = self.unit_index(head)
            if tail in self.units[i].info.variables:
                return i, tail
            raise UnknownNameError(tail, f"variable of {head}", list(self.units[i].info.variables))
        raise UnknownNameError(name, "variable", list(self.owner))

    def parameter(self, name: str) -> str:
        """The system's name of the parameter ``name`` (its own or ``Component.name``).

        Raises:
            InputError: an ambiguous name, a connected input, an output (the SSP reader's rules).
            UnknownNameError: no component has it.
        """
        if name in self.defaults:
            return name
        comp, var = self.description.resolve(name)
        return self.units[self.unit_index(comp)].settable[var]

    def schedule_text(self) -> list[str]:
        return [op.text(self.units) for op in self.schedule]


def _short_names(kind_names: list[tuple[str, str]]) -> dict:
    """{(component, local): system name}: the local name where it is unique among the pairs, else
    ``component.local``."""
    count: dict[str, int] = {}
    for _, n in kind_names:
        count[n] = count.get(n, 0) + 1
    return {(c, n): (n if count[n] == 1 else f"{c}.{n}") for c, n in kind_names}


def _units(system: SystemDescription, settable_names: dict) -> tuple:
    units, offset = [], 0
    values = system.parameter_sets[0].values if system.parameter_sets else {}
    for c in system.components:
        file = FMUFile(c.interface.path)
        info = file.info
        own = {n: settable_names[(c.name, n)] for n in info.settable if (c.name, n) in settable_names}
        given = values.get(c.name, {})
        vals = {}
        for n in own:
            v = given.get(n, info.variables[n].start)
            vals[n] = 0.0 if v is None else float(v)
        units.append(Unit(c.name, file, tuple(info.states), offset, own, vals))
        offset += len(info.states)
    return tuple(units)


def _levels(system: SystemDescription) -> list[list[tuple[str, str]]]:
    """The connected outputs (component, name) in levels of the feedthrough graph."""
    connected = {(c.start_element, c.start_connector) for c in system.connections}
    feeding = {(c.end_element, c.end_connector): (c.start_element, c.start_connector) for c in system.connections}
    by_name = {c.name: c for c in system.components}
    deps = {}
    for comp, out in connected:
        inputs = by_name[comp].interface.feedthrough.get(out, ())
        deps[(comp, out)] = {feeding[(comp, u)] for u in inputs if (comp, u) in feeding}
    levels, done = [], set()
    while len(done) < len(deps):
        level = sorted((k for k, d in deps.items() if k not in done and d <= done),
                       key=lambda k: ([c.name for c in system.components].index(k[0]), k[1]))
        if not level:  # check_system refuses these first; kept so that no order is ever invented
            loop = algebraic_loop(system) or sorted(f"{c}.{n}" for c, n in set(deps) - done)
            raise InputError(f"algebraic loop: {' -> '.join(loop)}", value=loop,
                             rule="outputs that feed inputs can be ordered by their direct feedthrough",
                             fix="cut the loop at an output computed from states")
        levels.append(level)
        done |= set(level)
    return levels


def _schedule(system: SystemDescription, units: tuple) -> tuple[tuple, int]:
    index = {u.name: i for i, u in enumerate(units)}
    slots: dict[tuple, int] = {}
    ops = []
    for level in _levels(system):
        for comp in [u.name for u in units]:
            unit = units[index[comp]]
            vars_ = unit.info.variables
            state_vr = {vars_[n].vr: k for k, n in enumerate(unit.states)}
            outs = [n for c, n in level if c == comp]
            for kind, names in ((STATES, [n for n in outs if vars_[n].vr in state_vr]),
                                (READ, [n for n in outs if vars_[n].vr not in state_vr])):
                if names:
                    for n in names:
                        slots[(comp, n)] = len(slots)
                    ops.append(CopyOp(kind, index[comp], tuple(names), tuple(vars_[n].vr for n in names),
                                      tuple(slots[(comp, n)] for n in names),
                                      states=tuple(unit.offset + state_vr[vars_[n].vr] for n in names)
                                      if kind == STATES else ()))
        fed = [c for c in system.connections if (c.start_element, c.start_connector) in set(level)]
        for comp in [u.name for u in units]:
            conns = [c for c in fed if c.end_element == comp]
            if conns:
                vars_ = units[index[comp]].info.variables
                ops.append(CopyOp(WRITE, index[comp], tuple(c.end_connector for c in conns),
                                  tuple(vars_[c.end_connector].vr for c in conns),
                                  tuple(slots[(c.start_element, c.start_connector)] for c in conns),
                                  tuple(float(c.factor) for c in conns), tuple(float(c.offset) for c in conns)))
    return tuple(ops), len(slots)


def _variable(name: str, v: Variable, index: int, start=None) -> Variable:
    return Variable(name, index, v.causality, v.variability, v.initial, v.start if start is None else start, v.type,
                    v.unit, v.description)


def _info(system: SystemDescription, units: tuple, names: dict, interfaces: tuple) -> ModelInfo:
    """The system as a ``ModelInfo``: its variables under the system's names (value references
    are positions, not an FMU's)."""
    states, parameters, inputs, outputs, variables = [], [], [], [], {}
    for kind in ("state", "parameter", "input", "output"):
        for u in units:
            info = u.info
            local = {"state": info.states, "parameter": info.parameters, "input": info.inputs,
                     "output": info.outputs}[kind]
            for n in local:
                key = names.get((kind, u.name, n))
                if key is None or key in variables:
                    continue
                start = u.values.get(n) if kind in ("parameter", "input") else None
                variables[key] = _variable(key, info.variables[n], len(variables), start)
                {"state": states, "parameter": parameters, "input": inputs, "output": outputs}[kind].append(key)
    derivatives = []
    for s in states:
        d = f"der({s})"
        i, n = names["owner"][s]
        dv = units[i].info.variables[units[i].info.derivatives[units[i].info.states.index(n)]]
        variables[d] = _variable(d, dv, len(variables))
        derivatives.append(d)
    return ModelInfo(fmi_version="SSP 1.0", model_name=system.name, generation_tool="pysweep composition",
                     token="", identifiers={i: system.name for i in interfaces},
                     can_get_set_state={i: False for i in interfaces},
                     can_serialize_state={i: False for i in interfaces}, variables=variables, states=tuple(states),
                     derivatives=tuple(derivatives), parameters=tuple(parameters), inputs=tuple(inputs),
                     outputs=tuple(outputs), startable=(), n_event_indicators=0)


def compose_system(system: SystemDescription) -> Composition:
    """The ``Composition`` of a system of component FMUs (module docstring).

    Raises:
        InputError: a rule of ``pysweep.fmi.ssp.check_system`` is broken (a missing FMU,
            unit-mismatched ports, an unconnected input, an algebraic loop, ...), or a component
            declares event indicators (a composed system is integrated without event handling).
    """
    check_system(system)
    settable = system.settable()
    short_settable = {}
    for name, owners in settable.items():
        for comp in owners:
            short_settable[(comp, name)] = name if len(owners) == 1 else f"{comp}.{name}"
    units = _units(system, short_settable)
    for u in units:
        if u.info.n_event_indicators:
            raise InputError(f"component {u.name} ({u.file.path.name}) declares {u.info.n_event_indicators} event "
                             "indicators", value=u.name,
                             rule="a composed system is integrated as one ODE without event handling",
                             fix="run that component's FMU on its own (--fmu), or use an absorber without events")
    state_names = _short_names([(u.name, s) for u in units for s in u.states])
    output_names = _short_names([(u.name, o) for u in units for o in u.info.outputs])
    owner = {}
    names: dict = {}
    for i, u in enumerate(units):
        for s in u.states:
            owner[state_names[(u.name, s)]] = (i, s)
            names[("state", u.name, s)] = state_names[(u.name, s)]
        for local, name in u.settable.items():
            owner.setdefault(name, (i, local))
            names[("parameter" if local in u.info.parameters else "input", u.name, local)] = name
        for o in u.info.outputs:
            owner.setdefault(output_names[(u.name, o)], (i, o))
            names[("output", u.name, o)] = output_names[(u.name, o)]
    names["owner"] = owner
    interfaces = tuple(i for i in (ME, CS) if all(i in u.info.identifiers for u in units))
    schedule, n_slots = _schedule(system, units)
    info = _info(system, units, names, interfaces)
    defaults = {u.settable[n]: v for u in units for n, v in u.values.items()}
    ordered = tuple(n for n in info.parameters + info.inputs)
    return Composition(system, units, tuple(state_names[(u.name, s)] for u in units for s in u.states), ordered,
                       owner, defaults, schedule, n_slots, interfaces, info, tuple(info.outputs))


def forcing_of(composition: Composition) -> tuple[str | None, str | None]:
    """The forcing-frequency and amplitude parameters the components declare (``pysweep.dynamics.forcing``)."""
    descriptions = {n: composition.info.variables[n].description for n in composition.parameter_names}
    return declared_frequency(descriptions), declared_amplitude(descriptions)


def checked_parameters(composition: Composition, values: dict) -> dict:
    """``{system name: float}`` of ``{any name of a parameter: value}`` (``Composition.parameter``).

    Raises:
        InputError: a non-finite value, or two names of one parameter with different values (and
            the errors of ``Composition.parameter``).
    """
    out: dict[str, float] = {}
    given: dict[str, str] = {}
    for name, value in values.items():
        key = composition.parameter(name)
        v = finite_parameter(name, value)
        if key in out and out[key] != v:
            raise InputError(f"{given[key]} and {name} name the same parameter with two values", value=name,
                             rule="one value per parameter", fix=f"give {key} once")
        out[key], given[key] = v, name
    return out


def write_variables(composition: Composition, instances, names, values, t: float) -> None:
    """Set variables of the components (unconnected inputs, ...) by the system's names now."""
    for name, value in zip(names, np.atleast_1d(np.asarray(values, dtype=float))):
        i, local = composition.resolve(name)
        inst = instances[i]
        vr = np.array([composition.units[i].info.variables[local].vr], dtype=np.uint32)
        v = np.array([value])
        inst.check("SetReal", inst.set_reals(vr.ctypes.data, 1, v.ctypes.data), f"{name} at t = {t:.17g}")


class CopySchedule:
    """The copy schedule of a composition at run time: the arrays the compiled loop reads
    (``attach``), and the same copies from Python (``run``, the reference path). With
    ``from_states`` False the outputs that are states are read through ``GetReal`` too (a
    co-simulation master has no state vector of its own)."""

    def __init__(self, composition: Composition, from_states: bool = True):
        self.ops = tuple(op if from_states or op.kind != STATES else CopyOp(READ, op.unit, op.names, op.vr, op.slots)
                         for op in composition.schedule)
        self.buffer = np.zeros(max(composition.n_slots, 1))
        self._arrays = []
        copies = []
        from pysweep.fmi.me_native import Copy

        for op in self.ops:
            vr = np.array(op.vr, dtype=np.uint32)
            slot = np.array(op.slots, dtype=np.uintp)
            state = np.array(op.states or [0] * len(op.vr), dtype=np.uintp)
            factor = np.array(op.factor or [1.0] * len(op.vr), dtype=float)
            offset = np.array(op.offset or [0.0] * len(op.vr), dtype=float)
            values = np.zeros(len(op.vr))
            self._arrays.append((vr, slot, state, factor, offset, values))
            copies.append(Copy(op.kind, op.unit, len(op.vr), vr.ctypes.data, slot.ctypes.data, state.ctypes.data,
                               factor.ctypes.data, offset.ctypes.data, values.ctypes.data))
        self._copies = (Copy * max(len(copies), 1))(*copies)
        self.n = len(copies)
        self._addresses = [(a[0].ctypes.data, a[-1].ctypes.data) for a in self._arrays]

    def attach(self, model) -> None:
        """Give the compiled loop's model (``pysweep.fmi.me_native.Model``) this schedule."""
        model.copies = ctypes.cast(self._copies, ctypes.POINTER(type(self._copies[0])))
        model.n_copies = self.n
        model.buffer = self.buffer.ctypes.data

    def write_ops(self) -> list:
        return [op for op in self.ops if op.write]

    def written(self) -> list:
        """The values the last ``run`` wrote, one array per write entry (``write_ops``)."""
        return [a[-1] for op, a in zip(self.ops, self._arrays) if op.write]

    def run(self, instances, t: float, x: np.ndarray | None) -> None:
        """The copies from Python at (t, x), as the compiled loop makes them (the same FMI calls
        and arithmetic); raises the FMU's FMICallError."""
        for op, (vr, slot, state, factor, offset, values), (vr_a, values_a) in zip(self.ops, self._arrays,
                                                                                  self._addresses):
            inst = instances[op.unit]
            if op.kind == STATES:
                self.buffer[slot] = x[state]
            elif op.write:
                values[:] = factor * self.buffer[slot] + offset
                st = inst.set_reals(vr_a, len(vr), values_a)
                if st > 1:
                    inst.check("SetReal", st, f"inputs {', '.join(op.names)} at t = {t:.17g}")
            else:
                st = inst.get_reals(vr_a, len(vr), values_a)
                if st > 1:
                    inst.check("GetReal", st, f"outputs {', '.join(op.names)} at t = {t:.17g}")
                self.buffer[slot] = values


def units_rhs(instances, offsets, schedule: CopySchedule, t: float, x: np.ndarray, dx: np.ndarray) -> None:
    """dx = f(t, x) of the units from Python, with the FMI calls of the compiled loop's
    ``model_rhs`` in its order (``SetTime`` / ``SetContinuousStates`` of every unit, the copy
    schedule, ``GetDerivatives`` of every unit); ``x``, ``dx``: C-contiguous float64 arrays of the
    system's length. Raises the FMU's FMICallError."""
    for inst, o in zip(instances, offsets):
        settime, setx, _ = inst.raw_me
        st = settime(inst.c, t)
        if st > 1:
            inst.check("SetTime", st, f"t = {t:.17g}")
        st = setx(inst.c, x.ctypes.data + 8 * o, inst.n_states)
        if st > 1:
            inst.check("SetContinuousStates", st, f"t = {t:.17g}")
    schedule.run(instances, t, x)
    for inst, o in zip(instances, offsets):
        st = inst.raw_me[2](inst.c, dx.ctypes.data + 8 * o, inst.n_states)
        if st > 1:
            inst.check("GetDerivatives", st, f"t = {t:.17g}, x = {x.tolist()}")
