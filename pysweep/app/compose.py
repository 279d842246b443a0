"""The HIM–HAS–NVAI system as connected component FMUs: machine, hand-arm system and absorber.

``compose`` builds (or takes) one FMI 2.0 FMU per component and wires them **by port name**:
every input of a component is connected to the output of the same name of another component
(``Machine.xH -> HandArm.xH``, ``HandArm.Fha -> Machine.Fha``, ``Absorber.FN -> Machine.FN``, ...).
Any FMU with the right port names can replace a shipped component (``absorber=`` a foreign
absorber), or the absorber can be left out (the machine's ``FN`` is then 0). Inputs left open
get their value in the parameter set: the machine's external force ``Fext`` (0, for a master or
a test rig to drive), and ``FN`` without an absorber. Any other open input is an error.

The parameter set holds every parameter of every component at its start value (the shipped FMUs'
start values are Table 1's: SI in the ``dimensional`` form, the scaled set in the
``nondimensional`` one) with ``parameters`` applied, addressed as ``Component.name`` or as
``name`` alone where one component has it.
"""
from __future__ import annotations

import logging
from pathlib import Path

from pysweep.errors import InputError
from pysweep.fmi.ssp.compose import checked, start_values, wire_by_name, with_parameters
from pysweep.fmi.ssp.interface import read_interface, require_usable
from pysweep.fmi.ssp.system import Component, ParameterSet, SystemDescription

log = logging.getLogger(__name__)

FORMS = ("nondimensional", "dimensional")
#: element name -> (role as the CLI spells it, Modelica class per form)
COMPONENTS = {
    "Machine": ("machine", {"nondimensional": "NVAI.Components.MachineNondimensional",
                            "dimensional": "NVAI.Components.Machine"}),
    "HandArm": ("hand-arm", {"nondimensional": "NVAI.Components.HandArmNondimensional",
                             "dimensional": "NVAI.Components.HandArm"}),
    "Absorber": ("absorber", {"nondimensional": "NVAI.Components.AbsorberNondimensional",
                              "dimensional": "NVAI.Components.Absorber"}),
}
#: the ports a component must have to play its role: (inputs, outputs)
ROLE_PORTS = {"Machine": (("Fha",), ("xH", "vH")), "HandArm": (("xH", "vH"), ("Fha",)),
              "Absorber": (("xH", "vH"), ("FN",))}
#: the machine's inputs that stay open: the system's external force (driven by a master)
EXTERNAL_INPUTS = ("Fext",)
#: the machine's input from the absorber, 0 without one
ABSORBER_FORCE = "FN"
#: the monolithic model each composition equals (tests/fmi/ssp/test_composed.py compares them through Model Exchange)
MONOLITHIC = {("nondimensional", True): "nondimensional", ("dimensional", True): "dimensional",
              ("nondimensional", False): "no-absorber", ("dimensional", False): "no-absorber-dimensional"}


def component_fmu(element: str, form: str = "nondimensional", *, cache_dir=None, fmi_version: int = 2) -> Path:
    """The shipped FMU of one component (``"Machine"``, ``"HandArm"``, ``"Absorber"``), built by
    the project's pipeline (or reused from the cache)."""
    from pysweep.toolchain import MODELICA_DIR, build_fmu

    _check_form(form)
    return build_fmu(COMPONENTS[element][1][form], mo_path=MODELICA_DIR, cache_dir=cache_dir,
                     fmi_version=fmi_version).path


def _check_form(form: str) -> None:
    if form not in FORMS:
        raise InputError(f"unknown form {form!r}", value=form, rule=f"form is one of {', '.join(FORMS)}",
                         fix="--form nondimensional (the analyses' scaled model) or --form dimensional (SI)")


def _given_fmu(path, role: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"the {role} FMU {str(path)!r} does not exist", value=str(path),
                         rule="--machine/--hand-arm/--absorber name an existing .fmu file",
                         fix="check the path, or leave the option out to use the shipped component")
    return p


def _check_role(itf, element: str, with_absorber: bool) -> None:
    inputs, outputs = ROLE_PORTS[element]
    if element == "Machine" and with_absorber:
        inputs = inputs + (ABSORBER_FORCE,)
    role = COMPONENTS[element][0]
    for names, kind, have in ((inputs, "input", itf.inputs), (outputs, "output", itf.outputs)):
        missing = [n for n in names if n not in {p.name for p in have}]
        if missing:
            raise InputError(f"the {role} FMU {itf.path.name} has no {kind} {missing[0]} (its {kind}s: "
                             f"{', '.join(p.name for p in have) or 'none'})", value=str(itf.path),
                             rule=f"the {role} has the inputs {', '.join(ROLE_PORTS[element][0])} and the outputs "
                                  f"{', '.join(ROLE_PORTS[element][1])} (components are wired by port name)",
                             fix="use an FMU with these ports (modelica/NVAI/Components/ shows them)")


def compose(*, form: str = "nondimensional", machine=None, hand_arm=None, absorber=None,
            with_absorber: bool = True, parameters: dict | None = None, step_size: float | None = None,
            name: str | None = None, cache_dir=None) -> SystemDescription:
    """The system of machine, hand-arm system and (``with_absorber``) absorber.

    Args:
        form: ``"nondimensional"`` (the scaled components, what the analyses run on) or
            ``"dimensional"`` (SI); the shipped components of that form are used for each role
            not given as a file.
        machine, hand_arm, absorber: FMUs to use instead (any tool's): FMI 2.0 co-simulation (what
            FMPy's and libcosim's SSP runners execute) or Model Exchange (FMI 2.0 or 3.0: what
            pysweep's composition integrates; such an SSP runs in pysweep only, with a warning).
        with_absorber: False leaves the absorber out.
        parameters: ``{"Component.name" or "name": value}`` over the parameter set.
        step_size: the macro step suggested to fixed-step masters (default: the machine's
            DefaultExperiment output step).
        name: the system's name (default ``HIM-HAS-NVAI`` or ``HIM-HAS``).

    Raises:
        InputError: a missing FMU, an FMU with neither FMI 2.0 co-simulation nor Model Exchange, an absorber file together
            with ``with_absorber=False``, unit-mismatched ports, an open input, an algebraic loop,
            or an unknown or ambiguous parameter name.
    """
    _check_form(form)
    if absorber is not None and not with_absorber:
        raise InputError("an absorber FMU was given together with 'no absorber'", value=str(absorber),
                         rule="--absorber FILE and --no-absorber exclude each other", fix="drop one of them")
    if step_size is not None and not (step_size > 0 and step_size < float("inf")):
        raise InputError(f"step size {step_size!r} is not positive", value=step_size, rule="0 < step size",
                         fix="e.g. --step-size 0.01")
    given = {"Machine": machine, "HandArm": hand_arm, "Absorber": absorber}
    elements = ["Machine", "HandArm"] + (["Absorber"] if with_absorber else [])
    paths = {e: _given_fmu(given[e], COMPONENTS[e][0]) if given[e] is not None else None for e in elements}
    components = []
    for e in elements:
        role, classes = COMPONENTS[e]
        path = paths[e] or component_fmu(e, form, cache_dir=cache_dir)
        itf = read_interface(path)
        not_for_masters = require_usable(itf, role)
        _check_role(itf, e, with_absorber)
        if not_for_masters:
            log.warning("%s: the SSP runs in pysweep's Model Exchange composition (--ssp), not in FMPy's or "
                        "libcosim's SSP runners", not_for_masters)
        what = f"{role}: {classes[form]}" if paths[e] is None else f"{role}: {itf.model_name} ({itf.generation_tool or 'unknown tool'})"
        components.append(Component(e, f"resources/{e}.fmu", itf, what))
    connections = wire_by_name(components)
    values = start_values(components)
    fed = {(c.end_element, c.end_connector) for c in connections}
    mach = components[0]
    open_ok = set(EXTERNAL_INPUTS) | (set() if with_absorber else {ABSORBER_FORCE})
    for p in mach.interface.inputs:
        if p.name in open_ok and ("Machine", p.name) not in fed:
            values["Machine"][p.name] = 0.0 if p.start is None else p.start
    set_name = "Table 1 (scaled)" if form == "nondimensional" else "Table 1 (SI)"
    foreign = [c.name for c in components if paths[c.name] is not None]
    description = (f"{set_name} values of the shipped components" + (f"; the start values of {', '.join(foreign)}"
                   if foreign else ""))
    system = SystemDescription(
        name=name or ("HIM-HAS-NVAI" if with_absorber else "HIM-HAS"), components=tuple(components),
        connections=tuple(connections), parameter_sets=(ParameterSet(set_name, values, description),),
        experiment=mach.interface.experiment[:2] if mach.interface.experiment else None,
        step_size=step_size or (mach.interface.experiment[2] if mach.interface.experiment else None),
        description=f"machine, hand-arm system{' and absorber' if with_absorber else ''} ({form}), "
                    "composed by pysweep",
    )
    return checked(with_parameters(system, parameters))
