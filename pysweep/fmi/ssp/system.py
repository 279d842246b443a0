"""A system of connected component FMUs, as pure data, and the rules it must satisfy.

``SystemDescription`` is what an SSP file says (components, connections, parameter sets),
with each component's ``FMUInterface`` attached once its FMU is on disk. It is written by
``pysweep.fmi.ssp.ssd.write_ssp``, read back by ``pysweep.fmi.ssp.ssd.read_ssp``, and checked by
``check_system``:

- every connection joins an output to an input of two components, and its units agree;
- every input is fed by exactly one connection, or given a value by the parameter set;
- no loop of direct feedthrough (an algebraic loop no co-simulation master resolves);
- parameter names are addressed as ``Component.name``, or as ``name`` alone where only one
  component has it (``resolve``).

Each broken rule is an ``InputError`` naming the value, the rule and the fix.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.ssp.interface import SETTABLE, FMUInterface


@dataclass(frozen=True)
class Component:
    """One element of the system: an FMU under ``source`` in the SSP (``resources/X.fmu``)."""

    name: str
    source: str
    interface: FMUInterface | None = None
    description: str = ""


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector`` (an output) feeds ``end_element.end_connector`` (an input),
    through ``factor * value + offset`` (SSP LinearTransformation; 1, 0 when absent)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def start(self) -> str:
        return f"{self.start_element}.{self.start_connector}"

    @property
    def end(self) -> str:
        return f"{self.end_element}.{self.end_connector}"


@dataclass(frozen=True)
class ParameterSet:
    """Named values, ``values[component][variable]``, for parameters and unconnected inputs."""

    name: str
    values: dict = field(default_factory=dict)
    description: str = ""

    def flat(self) -> dict[str, float]:
        return {f"{c}.{n}": v for c, vs in self.values.items() for n, v in vs.items()}


@dataclass(frozen=True)
class SystemDescription:
    """A system of components (see the module docstring).

    Attributes:
        name: the system's name (the SSD's and its System element's).
        components: in the order a master steps them.
        connections: output -> input.
        parameter_sets: the first is the default (the one FMPy and libcosim apply).
        experiment: (start, stop) of the default experiment, or None.
        step_size: the macro step suggested to a fixed-step master, or None.
    """

    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    parameter_sets: tuple[ParameterSet, ...] = ()
    experiment: tuple | None = None
    step_size: float | None = None
    description: str = ""

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise UnknownNameError(name, "component", [c.name for c in self.components])

    def feeding(self, element: str, connector: str) -> list[Connection]:
        return [c for c in self.connections if (c.end_element, c.end_connector) == (element, connector)]

    @property
    def parameters(self) -> dict[str, float]:
        """The default parameter set as ``{"Component.name": value}``."""
        return self.parameter_sets[0].flat() if self.parameter_sets else {}

    def settable(self) -> dict[str, list[str]]:
        """name -> the components where ``name`` is a parameter or an unconnected input."""
        out: dict[str, list[str]] = {}
        for c in self.components:
            for p in c.interface.ports.values() if c.interface else ():
                if p.causality == "parameter" or (p.causality == "input" and not self.feeding(c.name, p.name)):
                    out.setdefault(p.name, []).append(c.name)
        return out

    def resolve(self, name: str) -> tuple[str, str]:
        """``(component, variable)`` of ``Component.name`` or of an unambiguous ``name``.

        Raises:
            InputError: the name is in several components, is a connected input or a calculated
                parameter, or the component has no such variable.
            UnknownNameError: no component has the name.
        """
        head, dot, tail = name.partition(".")
        if dot and any(c.name == head for c in self.components):
            comp = self.component(head)
            port = comp.interface.ports.get(tail) if comp.interface else None
            if port is None or port.causality not in SETTABLE:
                settable = sorted(n for n, cs in self.settable().items() if head in cs)
                if port is not None:
                    raise InputError(f"{name} is {self._kind(head, tail)}, not settable", value=name,
                                     rule="a parameter set gives values to parameters and unconnected inputs",
                                     fix=f"set one of {', '.join(settable)}")
                raise UnknownNameError(tail, f"parameter of {head}", settable)
            if port.causality == "input" and self.feeding(head, tail):
                src = self.feeding(head, tail)[0].start
                raise InputError(f"{name} is an input connected to {src}, not a parameter", value=name,
                                 rule="a connected input takes its value from the connection",
                                 fix=f"set a parameter of the component that computes {src}")
            return head, tail
        owners = self.settable().get(name, [])
        if len(owners) == 1:
            return owners[0], name
        if len(owners) > 1:
            raise InputError(f"the name {name} is ambiguous: {', '.join(f'{c}.{name}' for c in owners)}",
                             value=name, rule="a name alone addresses the one component that has it",
                             fix=f"write COMPONENT.NAME, e.g. {owners[0]}.{name}")
        found = [c.name for c in self.components if c.interface and name in c.interface.ports]
        if len(found) == 1:
            return self.resolve(f"{found[0]}.{name}")  # raises: a connected input, an output, ...
        if found:
            what = "; ".join(f"{c}.{name} is {self._kind(c, name)}" for c in found)
            raise InputError(f"{name} is not settable: {what}", value=name,
                             rule="a parameter set gives values to parameters and unconnected inputs",
                             fix=f"set one of {', '.join(sorted(self.settable()))}")
        raise UnknownNameError(name, "parameter", sorted(self.settable()))

    def _kind(self, component: str, name: str) -> str:
        port = self.component(component).interface.ports[name]
        if port.causality == "input" and self.feeding(component, name):
            return f"an input connected to {self.feeding(component, name)[0].start}"
        return f"an {port.causality}" if port.causality[0] in "aeiou" else f"a {port.causality}"


# ------------------------------------------------------------------------------------------------
# checks

def _same_unit(a: str | None, b: str | None) -> bool:
    if a == b:
        return True
    from pysweep.toolchain.annotations import base_unit

    try:
        return base_unit(a) == base_unit(b)
    except Exception:  # a unit the parser does not know: only the same text is the same unit
        return False


def check_system(system: SystemDescription, *, warn=None) -> None:
    """Check the rules of the module docstring; ``warn(message)`` receives what cannot be checked
    (a port without a unit). Raises InputError at the first broken rule."""
    names = [c.name for c in system.components]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise InputError(f"two components are named {dup}", value=dup, rule="component names are unique",
                         fix="rename one of them")
    for c in system.components:
        if c.interface is None:
            raise InputError(f"component {c.name}: its FMU {c.source} is missing", value=c.source,
                             rule="every component's FMU is in the SSP (under resources/)",
                             fix="add the FMU, or compose the system again with pysweep compose")
    by_name = {c.name: c for c in system.components}
    for conn in system.connections:
        ports = []
        for element, connector, kind in ((conn.start_element, conn.start_connector, "output"),
                                         (conn.end_element, conn.end_connector, "input")):
            comp = by_name.get(element)
            if comp is None:
                raise InputError(f"the connection {conn.start} -> {conn.end} names no component {element}",
                                 value=element, rule="connections join components of the system",
                                 fix=f"use one of {', '.join(names)}")
            port = comp.interface.ports.get(connector)
            if port is None or port.causality != kind:
                have = [p.name for p in comp.interface.ports.values() if p.causality == kind]
                what = "no variable" if port is None else f"a {port.causality}, not an {kind},"
                raise InputError(f"the connection {conn.start} -> {conn.end}: {element} has {what} named {connector}",
                                 value=f"{element}.{connector}", rule="a connection goes from an output to an input",
                                 fix=f"the {kind}s of {element} are: {', '.join(have) or 'none'}")
            ports.append(port)
        out, inp = ports
        if out.unit and inp.unit:
            if not _same_unit(out.unit, inp.unit):  # SSP converts units before a transformation; pysweep does not
                raise InputError(f"the connection {conn.start} -> {conn.end} joins unit {out.unit!r} to unit {inp.unit!r}",
                                 value=f"{out.unit} -> {inp.unit}", rule="connected ports have the same unit",
                                 fix="use components of one form (all SI or all nondimensional), or an FMU whose "
                                     f"port {inp.name} is in {out.unit}")
        elif warn is not None:
            warn(f"the connection {conn.start} -> {conn.end} is not unit-checked: "
                 f"{conn.start if not out.unit else conn.end} declares no unit")
    for ps in system.parameter_sets:
        for comp, values in ps.values.items():
            if comp not in by_name:
                raise InputError(f"the parameter set {ps.name!r} names no component {comp}", value=comp,
                                 rule="a parameter set gives values to the system's components",
                                 fix=f"use one of {', '.join(names)}")
            ports = by_name[comp].interface.ports
            bad = next((n for n in values if n not in ports or ports[n].causality not in SETTABLE), None)
            if bad is not None:
                raise InputError(f"the parameter set {ps.name!r} gives {comp}.{bad} a value, but {comp} has no "
                                 f"parameter or input {bad}", value=f"{comp}.{bad}",
                                 rule="parameter sets name parameters and inputs of the component",
                                 fix=f"remove it, or use one of {', '.join(p.name for p in by_name[comp].interface.parameters)}")
    bound = system.parameter_sets[0].values if system.parameter_sets else {}
    for c in system.components:
        for p in c.interface.inputs:
            feeds = system.feeding(c.name, p.name)
            if len(feeds) > 1:
                raise InputError(f"the input {c.name}.{p.name} is fed by {len(feeds)} connections "
                                 f"({', '.join(f.start for f in feeds)})", value=f"{c.name}.{p.name}",
                                 rule="an input takes one connection", fix="remove all but one")
            if not feeds and p.name not in bound.get(c.name, {}):
                raise InputError(f"the input {c.name}.{p.name} is connected to nothing", value=f"{c.name}.{p.name}",
                                 rule="every input is connected to an output, or given a value in the parameter set",
                                 fix=f"connect it, or give it a value (pysweep compose --set {c.name}.{p.name}=VALUE)")
    loop = algebraic_loop(system)
    if loop:
        raise InputError(f"algebraic loop: {' -> '.join(loop)}", value=loop,
                         rule="a chain of outputs that depend directly on the inputs they feed cannot close "
                              "(a co-simulation master would iterate it, and an ME composition cannot order it)",
                         fix="cut the loop at an output computed from states (e.g. couple positions and "
                             "velocities, not accelerations)")


def algebraic_loop(system: SystemDescription) -> list[str] | None:
    """A cycle of direct dependencies ``A.y -> B.u -> B.z -> ... -> A.y`` (output -> input along a
    connection, input -> output along feedthrough), as a list of port names, or None."""
    edges: dict[str, set[str]] = {}
    for conn in system.connections:
        edges.setdefault(conn.start, set()).add(conn.end)
    for c in system.components:
        for out, ins in (c.interface.feedthrough if c.interface else {}).items():
            for u in ins:
                edges.setdefault(f"{c.name}.{u}", set()).add(f"{c.name}.{out}")
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None
