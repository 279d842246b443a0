"""modelDescription.xml (FMI 2.0) and the generated model_glue.c, from a CompiledModel.

Value references follow fmu/fmi2/model.h: states 0..N-1, derivatives N..2N-1, parameters from 2N.
The ModelVariables list is in value-reference order, so a variable's index is its value reference + 1.
"""
from __future__ import annotations

import math
import uuid
from xml.sax.saxutils import quoteattr

from pysweep.build.compiler import RUMOCA_VERSION, CompiledModel

# the categories fmi2_glue.c logs under
FMI_LOG_CATEGORIES = ("logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                      "logStatusFatal", "logFmiCall", "logIntegrator", "logAll")


def model_guid(model: CompiledModel, build_hash: str) -> str:
    return "{" + str(uuid.UUID(build_hash[:32])) + "}"


def _fmt(x: float) -> str:
    return repr(float(x))


def model_description_xml(
    model: CompiledModel,
    guid: str,
    source_files: list[str],
    *,
    version: str,
    stop_time: float = 100.0,
    tolerance: float = 1e-8,
) -> str:
    n = len(model.states)
    units = sorted({v.unit for v in (*model.states, *model.parameters) if v.unit})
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
        '    canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"',
        '    maxOutputDerivativeOrder="0" canRunAsynchronuously="false">',
        f"    <SourceFiles>{srcs}\n    </SourceFiles>",
        "  </CoSimulation>",
    ]
    if units:
        out.append("  <UnitDefinitions>")
        out += [f"    <Unit name={quoteattr(u)}/>" for u in units]
        out.append("  </UnitDefinitions>")
    out.append("  <LogCategories>")
    out += [f'    <Category name="{c}"/>' for c in FMI_LOG_CATEGORIES]
    out.append("  </LogCategories>")
    out.append(
        f'  <DefaultExperiment startTime="0.0" stopTime="{_fmt(stop_time)}" tolerance="{tolerance:g}"/>'
    )
    out.append("  <ModelVariables>")
    vr = 0
    for s in model.states:
        unit = f" unit={quoteattr(s.unit)}" if s.unit else ""
        start = 0.0 if s.value is None else s.value
        initial = "approx" if s.expression else "exact"
        out.append(
            f"    <ScalarVariable name={quoteattr(s.name)} valueReference=\"{vr}\" "
            f'causality="local" variability="continuous" initial="{initial}" '
            f"description={quoteattr(s.description)}>"
            f'<Real{unit} start="{_fmt(start)}"/></ScalarVariable>'
        )
        vr += 1
    for i, s in enumerate(model.states):
        out.append(
            f"    <ScalarVariable name={quoteattr(f'der({s.name})')} valueReference=\"{vr}\" "
            f'causality="local" variability="continuous" initial="calculated" '
            f"description={quoteattr(f'time derivative of {s.name}')}>"
            f'<Real derivative="{i + 1}"/></ScalarVariable>'
        )
        vr += 1
    for p in model.parameters:
        unit = f" unit={quoteattr(p.unit)}" if p.unit else ""
        desc = p.description + (f" (= {p.expression})" if p.expression else "")
        if p.settable:
            value = 0.0 if p.value is None or math.isnan(p.value) else p.value
            out.append(
                f"    <ScalarVariable name={quoteattr(p.name)} valueReference=\"{vr}\" "
                f'causality="parameter" variability="tunable" initial="exact" '
                f"description={quoteattr(desc)}><Real{unit} start=\"{_fmt(value)}\"/></ScalarVariable>"
            )
        else:
            out.append(
                f"    <ScalarVariable name={quoteattr(p.name)} valueReference=\"{vr}\" "
                f'causality="calculatedParameter" variability="tunable" initial="calculated" '
                f"description={quoteattr(desc)}><Real{unit}/></ScalarVariable>"
            )
        vr += 1
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    out.append("    <Derivatives>")
    out += [f'      <Unknown index="{n + i + 1}"/>' for i in range(n)]
    out.append("    </Derivatives>")
    initial_unknowns = [n + i + 1 for i in range(n)]
    initial_unknowns += [i + 1 for i, s in enumerate(model.states) if s.expression]
    initial_unknowns += [2 * n + j + 1 for j, p in enumerate(model.parameters) if not p.settable]
    out.append("    <InitialUnknowns>")
    out += [f'      <Unknown index="{i}"/>' for i in sorted(initial_unknowns)]
    out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _fnv1a64(text: str) -> int:
    h = 0xCBF29CE484222325
    for b in text.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def model_config_h(model: CompiledModel, guid: str, tolerance: float = 1e-8) -> str:
    return (
        "/* generated by fmu/description.py: do not edit */\n"
        "#ifndef PYSWEEP_MODEL_CONFIG_H\n#define PYSWEEP_MODEL_CONFIG_H\n"
        f"#define MODEL_IDENTIFIER {model.identifier}\n"
        f"#define MODEL_GUID {_c_string(guid)}\n"
        f"#define MODEL_GUID_HASH 0x{_fnv1a64(guid):016x}ull /* FNV-1a 64 of MODEL_GUID */\n"
        f"#define MODEL_N_STATES {len(model.states)}\n"
        f"#define MODEL_N_PARAMS {len(model.parameters)}\n"
        "/* the DefaultExperiment tolerance: used when the importer sets none */\n"
        f"#define MODEL_DEFAULT_TOLERANCE {tolerance!r}\n"
        "#endif\n"
    )


def model_glue_c(model: CompiledModel) -> str:
    """The model-side half of model.h: tables of names and values, and calls into the generated
    right-hand side and bindings."""
    ident = model.identifier
    n, np_ = len(model.states), len(model.parameters)
    defaults = ", ".join(_fmt(0.0 if p.value is None else p.value) for p in model.parameters) or "0.0"
    settable = ", ".join("1" if p.settable else "0" for p in model.parameters) or "0"
    starts = ", ".join(_fmt(0.0 if s.value is None else s.value) for s in model.states) or "0.0"
    names = [s.name for s in model.states] + [f"der({s.name})" for s in model.states] + [
        p.name for p in model.parameters
    ]
    names_c = ",\n    ".join(_c_string(x) for x in names)
    n_calc = len(model.calc_targets)
    lines = [
        "/* generated by fmu/description.py from the compiled Modelica model: do not edit */",
        '#include "model.h"',
        "#include <string.h>",
        "",
        f"int {ident}_derivative_rhs(double time, const double *y, const double *p, double *out);",
    ]
    if n_calc:
        lines.append(f"int {ident}__calc_derivative_rhs(double time, const double *y, const double *p, double *out);")
    lines += [
        "",
        f"static const double parameter_defaults[MODEL_PARAMS_ALLOC] = {{{defaults}}};",
        f"static const int parameter_settable[MODEL_PARAMS_ALLOC] = {{{settable}}};",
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
        "const char *model_variable_name(int vr) {",
        f"    return (vr >= 0 && vr < {2 * n + np_}) ? variable_names[vr] : \"(unknown)\";",
        "}",
    ]
    return "\n".join(lines) + "\n"
