"""The interface of one component FMU, as pure data: its ports (inputs, outputs, settable
parameters) with units and start values, and which outputs depend on which inputs directly.

Read from the FMU's model description (through ``pysweep.fmi.FMUFile``, the one reader of FMU
files). ``feedthrough`` comes from ``ModelStructure``: an output lists the inputs among its
dependencies (FMI 2.0 ``Outputs/Unknown``, FMI 3.0 ``Output``); an output that declares no
dependencies is taken to depend on every input (what the standard says it means).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pysweep.errors import InputError

#: causalities a system description may give a value (SSP parameter sets)
SETTABLE = ("parameter", "input")


@dataclass(frozen=True)
class Port:
    """One variable of a component that the system sees."""

    name: str
    causality: str  # "input" | "output" | "parameter" | "calculatedParameter"
    unit: str | None
    start: float | None
    description: str = ""


@dataclass(frozen=True)
class FMUInterface:
    """What a system needs to know about one component FMU.

    Attributes:
        path: the FMU file.
        model_name, fmi_version, generation_tool: from its model description.
        interfaces: ``("co-simulation", "model-exchange")`` or a part of it.
        ports: name -> Port, in description order (inputs, outputs and parameters only).
        feedthrough: output name -> the inputs it depends on directly (empty: through states only).
        experiment: (start, stop, step or None) of its DefaultExperiment, or None.
        can_interpolate_inputs: its co-simulation interface takes input derivatives.
    """

    path: Path
    model_name: str
    fmi_version: str
    generation_tool: str
    interfaces: tuple[str, ...]
    ports: dict
    feedthrough: dict
    experiment: tuple | None = None
    can_interpolate_inputs: bool = False

    def _of(self, *causalities) -> tuple[Port, ...]:
        return tuple(p for p in self.ports.values() if p.causality in causalities)

    @property
    def inputs(self) -> tuple[Port, ...]:
        return self._of("input")

    @property
    def outputs(self) -> tuple[Port, ...]:
        return self._of("output")

    @property
    def parameters(self) -> tuple[Port, ...]:
        """The parameters a parameter set may give a value (causality ``parameter``)."""
        return self._of("parameter")


def _unit(v) -> str | None:
    unit = getattr(v, "unit", None)
    if not unit and getattr(v, "declaredType", None) is not None:
        unit = getattr(v.declaredType, "unit", None)
    return unit or None


def _start(v) -> float | None:
    try:
        return None if v.start is None else float(v.start)
    except (TypeError, ValueError):
        return None


def read_interface(path) -> FMUInterface:
    """The ``FMUInterface`` of the FMU at ``path``.

    Raises:
        InputError: no file, or not a readable FMI 2.0/3.0 FMU (from ``pysweep.fmi.FMUFile``).
    """
    from pysweep.fmi.file import FMUFile

    fmu = FMUFile(path)
    md = fmu.model_description
    ports = {}
    for v in md.modelVariables:
        if v.causality in ("input", "output", "parameter", "calculatedParameter") and v.type in ("Real", "Float64"):
            if v.causality == "parameter" and v.variability not in ("fixed", "tunable"):
                continue
            ports[v.name] = Port(v.name, v.causality, _unit(v), _start(v), v.description or "")
    inputs = [n for n, p in ports.items() if p.causality == "input"]
    feedthrough = {}
    for unknown in md.outputs:
        name = unknown.variable.name
        if name not in ports:
            continue
        deps = unknown.dependencies
        feedthrough[name] = tuple(inputs) if deps is None else tuple(d.name for d in deps if d.name in inputs)
    for p in ports.values():  # an output not listed in ModelStructure: the standard's default, all inputs
        if p.causality == "output" and p.name not in feedthrough:
            feedthrough[p.name] = tuple(inputs)
    exp = md.defaultExperiment
    experiment = None
    if exp is not None and exp.stopTime is not None:
        experiment = (float(exp.startTime or 0.0), float(exp.stopTime),
                      None if exp.stepSize is None else float(exp.stepSize))
    cs = md.coSimulation
    return FMUInterface(
        path=fmu.path, model_name=md.modelName or "", fmi_version=str(md.fmiVersion),
        generation_tool=md.generationTool or "", interfaces=fmu.info.interfaces, ports=ports,
        feedthrough=feedthrough, experiment=experiment,
        can_interpolate_inputs=bool(cs is not None and getattr(cs, "canInterpolateInputs", False)),
    )


def require_usable(interface: FMUInterface, role: str) -> str | None:
    """A component of an SSP is FMI 2.0 co-simulation (what FMPy's and libcosim's SSP runners
    execute) or has Model Exchange (what pysweep's composition integrates,
    ``pysweep.fmi.composed``). Returns None, or why FMPy and libcosim cannot run it; raises
    InputError when neither can."""
    try:
        require_co_simulation(interface, role)
        return None
    except InputError as exc:
        if "model-exchange" not in interface.interfaces:
            raise
        return exc.message


def require_co_simulation(interface: FMUInterface, role: str) -> None:
    """The SSP runners of FMPy and libcosim need FMI 2.0 co-simulation components."""
    if "co-simulation" not in interface.interfaces:
        raise InputError(f"the {role} FMU {interface.path.name} has no co-simulation interface",
                         value=str(interface.path), rule="an SSP component is an FMI 2.0 co-simulation FMU "
                         "(what FMPy's and libcosim's SSP runners execute)",
                         fix="export the component with co-simulation")
    if not interface.fmi_version.startswith("2"):
        raise InputError(f"the {role} FMU {interface.path.name} is FMI {interface.fmi_version}",
                         value=interface.fmi_version, rule="SSP components are FMI 2.0 here: FMPy's SSP runner "
                         "runs FMI 1.0/2.0 only and libcosim 0.0.6 crashes on FMI 3.0",
                         fix="export it as FMI 2.0 (pysweep build --fmi-version 2)")
