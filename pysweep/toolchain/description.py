"""modelDescription.xml (FMI 2.0 and 3.0), documentation/index.html and the generated C
(model_glue.c, model_config.h) from a CompiledModel.

Value references follow fmu/common/model.h (both FMI versions):
states 0..N-1, derivatives N..2N-1, parameters 2N..2N+P-1 (the inputs are the last entries of p),
computed outputs 2N+P..2N+P+Y-1, and in FMI 3.0 the independent variable ``time`` at 2N+P+Y.
The FMI 2.0 ModelVariables list is in value-reference order, so a variable's index is its value
reference + 1.

Units: every unit a variable uses is declared with its SI ``BaseUnit`` (``"1"`` is dimensionless)
and the display units the model's ``displayUnit`` attributes name (``mm`` for displacements).
``DefaultExperiment`` is the model's ``experiment`` annotation; the FMU's default tolerance (the
one it uses when an importer sets none) is the same number, written into model_config.h.
``ModelStructure`` lists outputs, derivatives and initial unknowns with their dependencies, taken
from the structural sparsity of the compiled right-hand side (CasADi).
"""
from __future__ import annotations

import html
import math
import re
import uuid
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import casadi as ca

from pysweep.errors import ModelicaError
from pysweep.toolchain.annotations import Experiment, base_unit
from pysweep.toolchain.calculated import exec_casadi_module
from pysweep.toolchain.compiler import RUMOCA_VERSION, CompiledModel
from pysweep.toolchain.untrusted import paragraphs_from_html

# the categories fmi2_glue.c logs under
FMI_LOG_CATEGORIES = ("logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                      "logStatusFatal", "logFmiCall", "logIntegrator", "logAll")


def model_guid(model: CompiledModel, build_hash: str) -> str:
    return "{" + str(uuid.UUID(build_hash[:32])) + "}"


def _fmt(x: float) -> str:
    return repr(float(x))


@dataclass(frozen=True)
class Layout:
    """Value references of one compiled model (see the module docstring)."""

    n_states: int
    n_params: int
    n_outputs: int

    def state(self, i: int) -> int:
        return i

    def derivative(self, i: int) -> int:
        return self.n_states + i

    def parameter(self, j: int) -> int:
        return 2 * self.n_states + j

    def output(self, k: int) -> int:
        return 2 * self.n_states + self.n_params + k

    @property
    def time(self) -> int:
        return 2 * self.n_states + self.n_params + self.n_outputs


def layout(model: CompiledModel) -> Layout:
    return Layout(len(model.states), len(model.parameters), len(model.outputs))


@dataclass(frozen=True)
class Structure:
    """Dependencies (as value references) of the derivatives, outputs and initial unknowns."""

    derivatives: tuple[tuple[int, ...], ...]
    outputs: dict[int, tuple[int, ...]]
    initial: dict[int, tuple[int, ...] | None]  # None: depends on all knowns


def _nonzero_columns(expr, sym) -> list[int]:
    sp = ca.jacobian(expr, sym).sparsity()
    return sorted({c for _, c in zip(*sp.get_triplet(), strict=True)}) if sp.nnz() else []


def model_structure(model: CompiledModel) -> Structure:
    """Structural dependencies of the FMU's unknowns, from the compiled CasADi right-hand side.

    Derivatives and outputs depend on states and inputs (the FMI knowns of those sections);
    initial unknowns on states, inputs and independent parameters (calculated parameters
    substituted by their bindings).
    """
    lay = layout(model)
    n, npar = lay.n_states, lay.n_params
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p", npar)
    entries = [p[j] for j in range(npar)]
    if model.casadi_calc_source:
        calc = exec_casadi_module(model.casadi_calc_source, model.identifier + "__calc").rhs
        for _ in range(model.calc_depth):
            out = calc(0.0, ca.SX.zeros(len(model.calc_targets)), ca.SX.zeros(0), ca.vertcat(*entries))
            for j, (kind, index) in enumerate(model.calc_targets):
                if kind == "parameter":
                    entries[index] = out[j]
    full_p = ca.vertcat(*entries) if npar else ca.SX.zeros(0)
    rhs = exec_casadi_module(model.casadi_rhs_source, model.identifier).rhs
    f = rhs(t, x, ca.SX.zeros(0), full_p)
    inputs = [j for j, v in enumerate(model.parameters) if v.kind == "input"]
    settable = [j for j, v in enumerate(model.parameters) if v.settable]
    known_rt = ca.vertcat(x, *[p[j] for j in inputs])
    rt_vrs = [lay.state(i) for i in range(n)] + [lay.parameter(j) for j in inputs]
    known_init = ca.vertcat(x, *[p[j] for j in settable])
    init_vrs = [lay.state(i) for i in range(n)] + [lay.parameter(j) for j in settable]

    def deps(expr, known, vrs) -> tuple[int, ...]:
        return tuple(sorted(vrs[c] for c in _nonzero_columns(expr, known)))

    derivatives = tuple(deps(f[i], known_rt, rt_vrs) for i in range(n))
    y = None
    if model.outputs:
        out_fn = exec_casadi_module(model.casadi_out_source, model.identifier + "__out").rhs
        y = out_fn(t, ca.SX.zeros(len(model.outputs)), ca.SX.zeros(0), ca.vertcat(full_p, x, f))
    outputs: dict[int, tuple[int, ...]] = {}
    for i, s in enumerate(model.states):
        if s.name in model.output_states:
            outputs[lay.state(i)] = (lay.state(i),)
    for k in range(len(model.outputs)):
        outputs[lay.output(k)] = deps(y[k], known_rt, rt_vrs)
    # an approx state is an initial unknown, not a known: then the derivatives' and outputs'
    # initial dependencies are declared as "all knowns" (no dependencies attribute)
    any_start_expr = any(_approx_state(model, s) for s in model.states)
    initial: dict[int, tuple[int, ...] | None] = {}
    for i in range(n):
        initial[lay.derivative(i)] = None if any_start_expr else deps(f[i], known_init, init_vrs)
        if model.states[i].expression:
            initial[lay.state(i)] = None
        elif _approx_state(model, model.states[i]):
            initial[lay.state(i)] = ()  # its start value, as given
    for k in range(len(model.outputs)):
        initial[lay.output(k)] = None if any_start_expr else deps(y[k], known_init, init_vrs)
    for j, v in enumerate(model.parameters):
        if not v.settable:
            initial[lay.parameter(j)] = deps(entries[j], known_init, init_vrs)
    return Structure(derivatives, outputs, dict(sorted(initial.items())))


def _approx_state(model: CompiledModel, s) -> bool:
    """``initial="approx"`` for a state whose start is an expression (computed at initialization)
    and for a state that is an output. The latter keeps its start value as given (it may be set
    before initialization); it is declared approx, not exact, because an output with
    initial="exact" is re-exported unchanged by co-simulation containers in which it is no longer
    a state (fmu-manipulation-toolbox 2.0 then writes an invalid ModelStructure)."""
    return bool(s.expression) or s.name in model.output_states


# ------------------------------------------------------------------------------------------------
# units

def _units(model: CompiledModel) -> dict[str, list[tuple[str, float]]]:
    """unit -> its display units (name, factor) among the model's variables."""
    used: dict[str, list[tuple[str, float]]] = {}
    for v in (*model.states, *model.parameters, *model.outputs):
        unit = getattr(v, "unit", None)
        if not unit:
            continue
        used.setdefault(unit, [])
        du = getattr(v, "display_unit", None)
        if du and du != unit and du not in [d for d, _ in used[unit]]:
            b_u, f_u = base_unit(unit)
            b_d, f_d = base_unit(du)
            if b_u != b_d:
                raise ModelicaError(f"displayUnit {du!r} of {v.name} is not a unit of {unit!r}")
            used[unit].append((du, f_u / f_d))
    for s in model.states:
        du = _derivative_unit(s.unit)
        if du:
            used.setdefault(du, [])
    return dict(sorted(used.items()))


def _unit_definitions(model: CompiledModel, indent: str = "  ") -> list[str]:
    units = _units(model)
    if not units:
        return []
    out = [f"{indent}<UnitDefinitions>"]
    for name, displays in units.items():
        exps, factor = base_unit(name)
        attrs = "".join(f' {k}="{v}"' for k, v in exps.items())
        if factor != 1.0:
            attrs += f' factor="{_fmt(factor)}"'
        out.append(f"{indent}  <Unit name={quoteattr(name)}>")
        out.append(f"{indent}    <BaseUnit{attrs}/>")
        out += [f'{indent}    <DisplayUnit name={quoteattr(d)} factor="{_fmt(fac)}"/>' for d, fac in displays]
        out.append(f"{indent}  </Unit>")
    out.append(f"{indent}</UnitDefinitions>")
    return out


def _unit_attrs(v) -> str:
    unit = getattr(v, "unit", None)
    s = f" unit={quoteattr(unit)}" if unit else ""
    du = getattr(v, "display_unit", None)
    if unit and du and du != unit:
        s += f" displayUnit={quoteattr(du)}"
    return s


def _experiment_xml(exp: Experiment) -> str:
    step = f' stepSize="{_fmt(exp.step_size)}"' if exp.step_size else ""
    return (f'  <DefaultExperiment startTime="{_fmt(exp.start_time)}" stopTime="{_fmt(exp.stop_time)}" '
            f'tolerance="{exp.tolerance:g}"{step}/>')


def _param_value(p) -> float:
    return 0.0 if p.value is None or math.isnan(p.value) else p.value


def _deps_attr(deps: tuple[int, ...] | None, to_ref) -> str:
    if deps is None:
        return ""
    return f' dependencies="{" ".join(str(to_ref(d)) for d in deps)}"'


# ------------------------------------------------------------------------------------------------
# FMI 2.0

def model_description_xml(
    model: CompiledModel,
    guid: str,
    source_files: list[str],
    *,
    version: str,
    experiment: Experiment | None = None,
) -> str:
    """The FMI 2.0 modelDescription.xml (Model Exchange + Co-Simulation)."""
    exp = experiment or Experiment()
    lay = layout(model)
    n = lay.n_states
    structure = model_structure(model)
    srcs = "".join(f'\n      <File name="{f}"/>' for f in source_files if f.endswith(".c"))
    caps = (
        'canGetAndSetFMUstate="true" canSerializeFMUstate="true" '
        'providesDirectionalDerivative="true" canNotUseMemoryManagementFunctions="false"'
    )
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="2.0"',
        f"  modelName={quoteattr(model.name)}",
        f"  guid={quoteattr(guid)}",
        f"  description={quoteattr(model.description)}",
        f"  generationTool={quoteattr(f'pysweep {version} (rumoca {RUMOCA_VERSION} front end)')}",
        '  variableNamingConvention="structured"',
        '  numberOfEventIndicators="0">',
        f'  <ModelExchange modelIdentifier="{model.identifier}" {caps}>',
        f"    <SourceFiles>{srcs}\n    </SourceFiles>",
        "  </ModelExchange>",
        f'  <CoSimulation modelIdentifier="{model.identifier}" {caps}',
        # with inputs, fmi2SetRealInputDerivatives interpolates them within fmi2DoStep (glue_core.c)
        '    canHandleVariableCommunicationStepSize="true" '
        f'canInterpolateInputs="{"true" if model.inputs else "false"}"',
        '    maxOutputDerivativeOrder="0" canRunAsynchronuously="false">',
        f"    <SourceFiles>{srcs}\n    </SourceFiles>",
        "  </CoSimulation>",
    ]
    out += _unit_definitions(model)
    out.append("  <LogCategories>")
    out += [f'    <Category name="{c}"/>' for c in FMI_LOG_CATEGORIES]
    out.append("  </LogCategories>")
    out.append(_experiment_xml(exp))
    out.append("  <ModelVariables>")
    for i, s in enumerate(model.states):
        start = 0.0 if s.value is None else s.value
        initial = "approx" if _approx_state(model, s) else "exact"
        causality = "output" if s.name in model.output_states else "local"
        out.append(
            f"    <ScalarVariable name={quoteattr(s.name)} valueReference=\"{lay.state(i)}\" "
            f'causality="{causality}" variability="continuous" initial="{initial}" '
            f"description={quoteattr(s.description)}>"
            f'<Real{_unit_attrs(s)} start="{_fmt(start)}"/></ScalarVariable>'
        )
    for i, s in enumerate(model.states):
        unit = _derivative_unit(s.unit)
        out.append(
            f"    <ScalarVariable name={quoteattr(f'der({s.name})')} valueReference=\"{lay.derivative(i)}\" "
            f'causality="local" variability="continuous" initial="calculated" '
            f"description={quoteattr(f'time derivative of {s.name}')}>"
            f'<Real{f" unit={quoteattr(unit)}" if unit else ""} derivative="{i + 1}"/></ScalarVariable>'
        )
    for j, p in enumerate(model.parameters):
        desc = p.description + (f" (= {p.expression})" if p.expression else "")
        vr = lay.parameter(j)
        if p.kind == "input":
            out.append(
                f"    <ScalarVariable name={quoteattr(p.name)} valueReference=\"{vr}\" "
                f'causality="input" variability="continuous" '
                f"description={quoteattr(desc)}><Real{_unit_attrs(p)} start=\"{_fmt(_param_value(p))}\"/></ScalarVariable>"
            )
        elif p.settable:
            out.append(
                f"    <ScalarVariable name={quoteattr(p.name)} valueReference=\"{vr}\" "
                f'causality="parameter" variability="tunable" initial="exact" '
                f"description={quoteattr(desc)}><Real{_unit_attrs(p)} start=\"{_fmt(_param_value(p))}\"/></ScalarVariable>"
            )
        else:
            out.append(
                f"    <ScalarVariable name={quoteattr(p.name)} valueReference=\"{vr}\" "
                f'causality="calculatedParameter" variability="tunable" initial="calculated" '
                f"description={quoteattr(desc)}><Real{_unit_attrs(p)}/></ScalarVariable>"
            )
    for k, o in enumerate(model.outputs):
        out.append(
            f"    <ScalarVariable name={quoteattr(o.name)} valueReference=\"{lay.output(k)}\" "
            f'causality="output" variability="continuous" initial="calculated" '
            f"description={quoteattr(o.description)}><Real{_unit_attrs(o)}/></ScalarVariable>"
        )
    out.append("  </ModelVariables>")
    index = lambda vr: vr + 1  # noqa: E731 - ModelVariables are in value-reference order
    out.append("  <ModelStructure>")
    if structure.outputs:
        out.append("    <Outputs>")
        out += [f'      <Unknown index="{index(vr)}"{_deps_attr(d, index)}/>' for vr, d in structure.outputs.items()]
        out.append("    </Outputs>")
    out.append("    <Derivatives>")
    out += [f'      <Unknown index="{index(lay.derivative(i))}"{_deps_attr(structure.derivatives[i], index)}/>'
            for i in range(n)]
    out.append("    </Derivatives>")
    out.append("    <InitialUnknowns>")
    out += [f'      <Unknown index="{index(vr)}"{_deps_attr(d, index)}/>' for vr, d in structure.initial.items()]
    out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _derivative_unit(unit: str | None) -> str | None:
    """Unit of der(v) for the units the models use (``m`` -> ``m/s``, ``m/s`` -> ``m/s2``)."""
    if not unit:
        return None
    if unit == "1":
        return "1"
    return {"m": "m/s", "m/s": "m/s2", "rad": "rad/s"}.get(unit)


# ------------------------------------------------------------------------------------------------
# FMI 3.0

def model_description_xml3(
    model: CompiledModel,
    token: str,
    *,
    version: str,
    experiment: Experiment | None = None,
) -> str:
    """The FMI 3.0 modelDescription.xml (Model Exchange + Co-Simulation), same value references as
    FMI 2.0 plus ``time`` (causality independent) after the outputs."""
    exp = experiment or Experiment()
    lay = layout(model)
    n = lay.n_states
    structure = model_structure(model)
    common = 'canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false"'
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription",
        '  fmiVersion="3.0"',
        f"  modelName={quoteattr(model.name)}",
        f"  instantiationToken={quoteattr(token)}",
        f"  description={quoteattr(model.description)}",
        f"  generationTool={quoteattr(f'pysweep {version} (rumoca {RUMOCA_VERSION} front end)')}",
        '  variableNamingConvention="structured">',
        f'  <ModelExchange modelIdentifier="{model.identifier}" {common} needsCompletedIntegratorStep="false"/>',
        f'  <CoSimulation modelIdentifier="{model.identifier}" {common}',
        '    canHandleVariableCommunicationStepSize="true" hasEventMode="false" maxOutputDerivativeOrder="0"',
        # with inputs, the importer may set them in intermediate update (FMI 3.0's interpolation)
        f'    providesIntermediateUpdate="{"true" if model.inputs else "false"}" '
        'canReturnEarlyAfterIntermediateUpdate="false"/>',
    ]
    out += _unit_definitions(model)
    out.append("  <LogCategories>")
    out += [f'    <Category name="{c}"/>' for c in FMI_LOG_CATEGORIES]
    out.append("  </LogCategories>")
    out.append(_experiment_xml(exp))
    out.append("  <ModelVariables>")
    for i, s in enumerate(model.states):
        start = 0.0 if s.value is None else s.value
        initial = "approx" if _approx_state(model, s) else "exact"
        causality = "output" if s.name in model.output_states else "local"
        out.append(
            f'    <Float64 name={quoteattr(s.name)} valueReference="{lay.state(i)}" causality="{causality}" '
            f'variability="continuous" initial="{initial}" description={quoteattr(s.description)}'
            f'{_unit_attrs(s)} start="{_fmt(start)}"/>'
        )
    for i, s in enumerate(model.states):
        unit = _derivative_unit(s.unit)
        out.append(
            f"    <Float64 name={quoteattr(f'der({s.name})')} valueReference=\"{lay.derivative(i)}\" "
            f'causality="local" variability="continuous" initial="calculated" '
            f"description={quoteattr(f'time derivative of {s.name}')}"
            f'{f" unit={quoteattr(unit)}" if unit else ""} derivative="{lay.state(i)}"/>'
        )
    for j, p in enumerate(model.parameters):
        desc = p.description + (f" (= {p.expression})" if p.expression else "")
        vr = lay.parameter(j)
        if p.kind == "input":
            out.append(f'    <Float64 name={quoteattr(p.name)} valueReference="{vr}" causality="input" '
                       f'variability="continuous" intermediateUpdate="true" description={quoteattr(desc)}'
                       f'{_unit_attrs(p)} start="{_fmt(_param_value(p))}"/>')
        elif p.settable:
            out.append(f'    <Float64 name={quoteattr(p.name)} valueReference="{vr}" causality="parameter" '
                       f'variability="tunable" initial="exact" description={quoteattr(desc)}{_unit_attrs(p)} '
                       f'start="{_fmt(_param_value(p))}"/>')
        else:
            out.append(f'    <Float64 name={quoteattr(p.name)} valueReference="{vr}" causality="calculatedParameter" '
                       f'variability="tunable" initial="calculated" description={quoteattr(desc)}{_unit_attrs(p)}/>')
    for k, o in enumerate(model.outputs):
        out.append(f'    <Float64 name={quoteattr(o.name)} valueReference="{lay.output(k)}" causality="output" '
                   f'variability="continuous" initial="calculated" description={quoteattr(o.description)}'
                   f'{_unit_attrs(o)}/>')
    out.append(f'    <Float64 name="time" valueReference="{lay.time}" causality="independent" '
               'variability="continuous" description="simulation time"/>')
    out.append("  </ModelVariables>")
    ref = lambda vr: vr  # noqa: E731 - FMI 3.0 dependencies are value references
    out.append("  <ModelStructure>")
    out += [f'    <Output valueReference="{vr}"{_deps_attr(d, ref)}/>' for vr, d in structure.outputs.items()]
    out += [f'    <ContinuousStateDerivative valueReference="{lay.derivative(i)}"{_deps_attr(structure.derivatives[i], ref)}/>'
            for i in range(n)]
    out += [f'    <InitialUnknown valueReference="{vr}"{_deps_attr(d, ref)}/>' for vr, d in structure.initial.items()]
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def build_description_xml(model: CompiledModel, source_files: list[str]) -> str:
    """FMI 3.0 ``sources/buildDescription.xml``: how to compile the binary from ``sources/``."""
    files = "".join(f'\n      <SourceFile name="{f}"/>' for f in source_files if f.endswith(".c"))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiBuildDescription fmiVersion="3.0">\n'
        f'  <BuildConfiguration modelIdentifier="{model.identifier}">\n'
        f'    <SourceFileSet language="C99">{files}\n    </SourceFileSet>\n'
        '    <Library name="m"/>\n'
        "  </BuildConfiguration>\n"
        "</fmiBuildDescription>\n"
    )


# ------------------------------------------------------------------------------------------------
# documentation

def documentation_html(model: CompiledModel, info: str | None, experiment: Experiment | None = None) -> str:
    """``documentation/index.html``: the model's Documentation annotation (as escaped text,
    ``pysweep.toolchain.untrusted``) and its variable table."""
    # the model's documentation is untrusted text: only its escaped paragraphs reach the page
    body = paragraphs_from_html(info) if info else f"<p>{html.escape(model.description)}</p>"
    rows = []

    def row(name, causality, unit, desc):
        rows.append(f"<tr><td><code>{html.escape(name)}</code></td><td>{causality}</td>"
                    f"<td>{html.escape(unit or '')}</td><td>{html.escape(desc)}</td></tr>")

    for p in model.parameters:
        causality = "input" if p.kind == "input" else ("parameter" if p.settable else "calculated parameter")
        row(p.name, causality, p.unit, p.description + (f" (= {p.expression})" if p.expression else ""))
    for s in model.states:
        row(s.name, "output (state)" if s.name in model.output_states else "state", s.unit, s.description)
    for o in model.outputs:
        row(o.name, "output", o.unit, o.description)
    exp = ""
    if experiment:
        exp = (f"<p>Default experiment: start {experiment.start_time:g}, stop {experiment.stop_time:g}, "
               f"tolerance {experiment.tolerance:g}"
               + (f", step {experiment.step_size:g}" if experiment.step_size else "") + ".</p>")
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=\"utf-8\">"
        f"<title>{html.escape(model.name)}</title></head>\n<body>\n"
        f"<h1>{html.escape(model.name)}</h1>\n<p><i>{html.escape(model.description)}</i></p>\n"
        f"{body.strip()}\n{exp}\n<h2>Variables</h2>\n<table border=\"1\">\n"
        "<tr><th>name</th><th>causality</th><th>unit</th><th>description</th></tr>\n"
        + "\n".join(rows) + "\n</table>\n</body>\n</html>\n"
    )


# ------------------------------------------------------------------------------------------------
# generated C

def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _fnv1a64(text: str) -> int:
    h = 0xCBF29CE484222325
    for b in text.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def model_config_h(model: CompiledModel, guid: str, experiment: Experiment | None = None) -> str:
    exp = experiment or Experiment()
    return (
        "/* generated by pysweep/toolchain/description.py: do not edit */\n"
        "#ifndef PYSWEEP_MODEL_CONFIG_H\n#define PYSWEEP_MODEL_CONFIG_H\n"
        f"#define MODEL_IDENTIFIER {model.identifier}\n"
        f"#define MODEL_GUID {_c_string(guid)}\n"
        f"#define MODEL_GUID_HASH 0x{_fnv1a64(guid):016x}ull /* FNV-1a 64 of MODEL_GUID */\n"
        f"#define MODEL_N_STATES {len(model.states)}\n"
        f"#define MODEL_N_PARAMS {len(model.parameters)}\n"
        f"#define MODEL_N_OUTPUTS {len(model.outputs)}\n"
        f"#define MODEL_N_INPUTS {len(model.inputs)}\n"
        "/* the DefaultExperiment tolerance: used when the importer sets none */\n"
        f"#define MODEL_DEFAULT_TOLERANCE {exp.tolerance!r}\n"
        "#endif\n"
    )


# what the body of rumoca's ``__out_derivative_rhs`` may name for model_outputs to run it in place:
# its own locals, the arguments and <math.h>'s functions (anything else: the copy of q is kept)
_OUT_BODY_NAMES = frozenset(
    "double const int for i return void time x dx y p out __out acos asin atan atan2 ceil cos cosh exp fabs "
    "floor fmax fmin fmod log log10 pow sin sinh sqrt tan tanh".split())


def _outputs_in_place(model: CompiledModel, n: int, np_: int, ny: int) -> list[str] | None:
    """model_outputs's body: the body of rumoca's ``<identifier>__out_derivative_rhs`` (model_out.c)
    with each read ``p[k]`` of q = [p, x, dx] (pysweep/toolchain/ports.py) made a read of p, x or dx
    in place, so the outputs are the same operations on the same values without copying q (bit for
    bit the helper's result). None if the body is not in the shape this rewriting knows (it reads y,
    an index that is not a literal, a name of model_out.c's own): model_outputs then copies q."""
    head = re.search(r"int " + re.escape(model.identifier) + r"__out_derivative_rhs\(\s*double time,\s*"
                     r"const double \*y,\s*const double \*p,\s*double \*out\)\s*\{\n", model.out_c or "")
    if head is None:
        return None
    end = (model.out_c or "").find("\n}", head.end())
    body = re.sub(r"RUMOCA_\w+__OUT_DERIVATIVE_LEN\b", str(ny), model.out_c[head.end():end])
    body = body.replace("(void)y;", "(void)x; (void)dx;")

    def place(m: re.Match) -> str:
        k = int(m.group(1))
        return f"p[{k}]" if k < np_ else f"x[{k - np_}]" if k < np_ + n else f"dx[{k - np_ - n}]"

    if re.search(r"\by\s*\[", body) or re.search(r"\bp\s*\[(?!\d+\])", body):
        return None
    if any(int(k) >= np_ + 2 * n for k in re.findall(r"\bp\[(\d+)\]", body)):
        return None
    names = set(re.findall(r"\b[A-Za-z_]\w*\b", body)) - _OUT_BODY_NAMES
    if any(not re.fullmatch(r"__r\d+", w) for w in names):
        return None
    return [ln for ln in re.sub(r"\bp\[(\d+)\]", place, body).splitlines() if ln.strip()]


def _model_outputs_c(model: CompiledModel, n: int, np_: int, ny: int) -> list[str]:
    """model_outputs (without its closing brace): the outputs' expressions in place, else through q."""
    in_place = _outputs_in_place(model, n, np_, ny) if ny else None
    if in_place:
        return ["/* y = outputs(t, x, p, dx): the outputs' expressions of model_out.c, reading q = [p, x, dx]",
                "   in place (pysweep/toolchain/description.py, _outputs_in_place) */",
                "int model_outputs(double time, const double *x, const double *p, const double *dx, double *out) {",
                *in_place]
    lines = ["/* y = outputs(t, x, p, dx): the computed outputs read q = [p, x, dx] (pysweep/toolchain/ports.py) */",
             "int model_outputs(double t, const double *x, const double *p, const double *dx, double *y) {"]
    if not ny:
        return lines + ["    (void)t; (void)x; (void)p; (void)dx; (void)y;", "    return 0;"]
    return lines + [
        f"    double q[{np_ + 2 * n}];",
        f"    double z[{ny}] = {{0}};",
        "    memcpy(q, p, sizeof(double) * MODEL_N_PARAMS);",
        "    memcpy(q + MODEL_N_PARAMS, x, sizeof(double) * MODEL_N_STATES);",
        "    memcpy(q + MODEL_N_PARAMS + MODEL_N_STATES, dx, sizeof(double) * MODEL_N_STATES);",
        f"    return {model.identifier}__out_derivative_rhs(t, z, q, y);",
    ]


def model_glue_c(model: CompiledModel) -> str:
    """The model-side half of model.h: tables of names and values, and calls into the generated
    right-hand side, bindings and outputs."""
    ident = model.identifier
    n, np_, ny = len(model.states), len(model.parameters), len(model.outputs)
    defaults = ", ".join(_fmt(0.0 if p.value is None else p.value) for p in model.parameters) or "0.0"
    settable = ", ".join("1" if p.settable else "0" for p in model.parameters) or "0"
    is_input = ", ".join("1" if p.kind == "input" else "0" for p in model.parameters) or "0"
    starts = ", ".join(_fmt(0.0 if s.value is None else s.value) for s in model.states) or "0.0"
    names = [s.name for s in model.states] + [f"der({s.name})" for s in model.states] + [
        p.name for p in model.parameters
    ] + [o.name for o in model.outputs]
    names_c = ",\n    ".join(_c_string(x) for x in names)
    n_calc = len(model.calc_targets)
    lines = [
        "/* generated by pysweep/toolchain/description.py from the compiled Modelica model: do not edit */",
        '#include "model.h"',
        "#include <string.h>",
        *(["#include <math.h>"] if ny and _outputs_in_place(model, n, np_, ny) else []),
        "",
        f"int {ident}_derivative_rhs(double time, const double *y, const double *p, double *out);",
    ]
    if n_calc:
        lines.append(f"int {ident}__calc_derivative_rhs(double time, const double *y, const double *p, double *out);")
    if ny:
        lines.append(f"int {ident}__out_derivative_rhs(double time, const double *y, const double *p, double *out);")
    lines += [
        "",
        f"static const double parameter_defaults[MODEL_PARAMS_ALLOC] = {{{defaults}}};",
        f"static const int parameter_settable[MODEL_PARAMS_ALLOC] = {{{settable}}};",
        f"static const int parameter_input[MODEL_PARAMS_ALLOC] = {{{is_input}}};",
        f"static const double state_starts[MODEL_STATES_ALLOC] = {{{starts}}};",
        f"static const char *const variable_names[] = {{\n    {names_c}\n}};",
        "",
        "void model_default_parameters(double *p) {",
        "    memcpy(p, parameter_defaults, sizeof(double) * MODEL_N_PARAMS);",
        "}",
        "",
        "int model_parameter_is_settable(int j) {",
        "    return (j >= 0 && j < MODEL_N_PARAMS) ? parameter_settable[j] : 0;",
        "}",
        "",
        "int model_parameter_is_input(int j) {",
        "    return (j >= 0 && j < MODEL_N_PARAMS) ? parameter_input[j] : 0;",
        "}",
        "",
    ]
    param_targets = [(k, idx) for k, (kind, idx) in enumerate(model.calc_targets) if kind == "parameter"]
    state_targets = [(k, idx) for k, (kind, idx) in enumerate(model.calc_targets) if kind == "state"]
    lines.append("void model_update_calculated(double *p) {")
    if param_targets:
        lines += [
            f"    double z[{n_calc}] = {{0}};",
            f"    double out[{n_calc}];",
            f"    for (int pass = 0; pass < {model.calc_depth}; ++pass) {{",
            f"        if ({ident}__calc_derivative_rhs(0.0, z, p, out) != 0) return;",
        ]
        lines += [f"        p[{idx}] = out[{k}];" for k, idx in param_targets]
        lines.append("    }")
    else:
        lines.append("    (void)p;")
    lines += ["}", "", "void model_default_start(const double *p, double *x0) {"]
    lines.append("    memcpy(x0, state_starts, sizeof(double) * MODEL_N_STATES);")
    if state_targets:
        lines += [
            f"    double z[{n_calc}] = {{0}};",
            f"    double out[{n_calc}];",
            f"    if ({ident}__calc_derivative_rhs(0.0, z, p, out) != 0) return;",
        ]
        lines += [f"    x0[{idx}] = out[{k}];" for k, idx in state_targets]
    else:
        lines.append("    (void)p;")
    lines += [
        "}",
        "",
        "int model_derivatives(double t, const double *x, const double *p, double *dx) {",
        f"    return {ident}_derivative_rhs(t, x, p, dx);",
        "}",
        "",
    ]
    lines += _model_outputs_c(model, n, np_, ny)
    lines += [
        "}",
        "",
        "const char *model_variable_name(int vr) {",
        f"    return (vr >= 0 && vr < {2 * n + np_ + ny}) ? variable_names[vr] : \"(unknown)\";",
        "}",
    ]
    return "\n".join(lines) + "\n"
