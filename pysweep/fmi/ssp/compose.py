"""Systems of component FMUs, generically: wire them by port name, give every parameter its start
value, apply changes addressed as ``Component.name`` (or ``name`` alone where one component has
it), check the system and warn where ports declare no units. The project's own composition (the
machine, hand-arm system and absorber, with the paper's parameter sets) is the application's:
``pysweep.app.compose``.
"""
from __future__ import annotations

import logging
import math
from dataclasses import replace

from pysweep.errors import InputError
from pysweep.fmi.ssp.system import Component, Connection, ParameterSet, SystemDescription, check_system

log = logging.getLogger(__name__)


def wire_by_name(components: list[Component]) -> list[Connection]:
    """Connect every input to the one output of the same name elsewhere (none: left open).

    Raises:
        InputError: two components offer an output an input could take.
    """
    connections = []
    for c in components:
        for port in c.interface.inputs:
            sources = [d for d in components if d is not c and port.name in {p.name for p in d.interface.outputs}]
            if len(sources) > 1:
                raise InputError(f"the input {c.name}.{port.name} could take the output {port.name} of "
                                 f"{' or '.join(d.name for d in sources)}", value=f"{c.name}.{port.name}",
                                 rule="components are wired by port name, each input to one output",
                                 fix="use components whose outputs have distinct names")
            if sources:
                connections.append(Connection(sources[0].name, port.name, c.name, port.name))
    return connections


def start_values(components: list[Component]) -> dict[str, dict[str, float]]:
    """{component: {parameter: start value}} of every parameter that declares one."""
    return {c.name: {p.name: p.start for p in c.interface.parameters if p.start is not None} for c in components}


def with_parameters(system: SystemDescription, parameters: dict | None) -> SystemDescription:
    """``system`` with its (one) parameter set changed by ``{"Component.name" or "name": value}``;
    the set's description lists the changes.

    Raises:
        InputError: an unknown or ambiguous name, or a value that is not finite.
    """
    if not parameters:
        return system
    (pset,) = system.parameter_sets
    changed = {c: dict(v) for c, v in pset.values.items()}
    for key, value in parameters.items():
        comp, var = system.resolve(key)
        if not math.isfinite(float(value)):
            raise InputError(f"{key} = {value!r} is not finite", value=value, rule="parameter values are finite",
                             fix=f"e.g. --set {key}=1.0")
        changed[comp][var] = float(value)
    changes = ", ".join(f"{c}.{n} = {v:g}" for c, vs in changed.items() for n, v in vs.items()
                        if pset.values[c].get(n) != v)
    return replace(system, parameter_sets=(ParameterSet(pset.name, changed, f"{pset.description}; changed: {changes}"),))


def checked(system: SystemDescription) -> SystemDescription:
    """``system`` after ``check_system``, with one warning per component whose ports declare no
    units (after the checks: a refused system reports its one error only)."""
    check_system(system)
    unchecked = sorted({c.name for c in system.components for p in c.interface.ports.values()
                        if p.causality in ("input", "output") and not p.unit})
    for name in unchecked:
        log.warning("%s (%s) declares ports without units: its connections are not unit-checked", name,
                    system.component(name).interface.path.name)
    return system
