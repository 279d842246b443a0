"""Inputs and outputs (the FMU's ports) of a flat model, in a form rumoca's C targets accept.

rumoca 0.10.2's ``c-ode`` and ``casadi-ode`` targets accept explicit ODEs only: an ``output Real y``
computed by an equation ``y = expr`` (or a binding) is an algebraic variable and is refused
("does not support feature 'residual_equations'"). Inputs are accepted, and are laid out after the
parameters in ``p``. So, before the right-hand side is compiled:

* ``split_ports`` removes every computed output (its declaration and its equation) from the flat
  model and turns every ``input Real u(start = s)`` into ``parameter Real u = s`` declared after all
  parameters. ``p`` therefore has the layout rumoca itself uses (``[parameters, inputs]``), the
  right-hand side keeps its ``(t, x, p)`` signature, and the HBM functions see the input as one more
  (constant) parameter, default 0.
* ``output_helper_source`` writes the outputs' expressions as the right-hand side of a helper model,
  ``der(__out_j) = <expression j>``, whose parameters are the model's parameters, then its states,
  then ``__der_<state>`` for every ``der(state)`` (a flat output may read derivatives, e.g. an
  acceleration ``a = der(v)``). The same front end compiles it to C; the FMU glue evaluates it from
  ``(t, x, p, dx)`` whenever an output is read.

States declared ``output`` stay states (the C targets accept them); they are outputs of the FMU.
"""
from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from pysweep.errors import ModelicaError

_DER = re.compile(r"\bder\(\s*([A-Za-z_]\w*)\s*\)")
_IDENT = re.compile(r"\b[A-Za-z_]\w*\b")


@dataclass(frozen=True)
class Output:
    """A computed output: ``name = expression`` (flat Modelica, may read ``der(state)``)."""

    name: str
    expression: str
    unit: str | None
    description: str


def _equations(flat: str) -> tuple[int, int, list[str]]:
    """(first line, end line, statements) of the flat model's equation section."""
    lines = flat.splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == "equation")
    except StopIteration:
        return len(lines), len(lines), []
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("end ")), len(lines))
    body = "\n".join(lines[start + 1:end])
    return start, end, [s.strip() for s in body.split(";") if s.strip()]


def split_ports(flat: str, decls: list[dict], state_names: set[str],
                attr: Callable[[str | None, str], str | None]) -> tuple[str, list[dict], list[Output]]:
    """Rewrite the flat model for the C targets: computed outputs removed, inputs made trailing
    parameters. ``attr(attrs, key)`` reads one attribute of a flat declaration's ``(...)`` list.

    Returns the rewritten flat source, the input declarations (in order) and the outputs.

    Raises:
        ModelicaError: an output that is neither a state nor defined by one equation or binding.
    """
    lines = flat.splitlines()
    inputs = [d for d in decls if d["prefix"].split()[0] == "input"]
    outputs = [d for d in decls if d["prefix"].split()[0] == "output" and d["name"] not in state_names]
    out_names = {d["name"] for d in outputs}
    eq_start, eq_end, statements = _equations(flat)
    defs: dict[str, str] = {d["name"]: d["binding"] for d in outputs if d["binding"]}
    kept_equations = []
    changed = False
    for st in statements:
        lhs, sep, rhs = st.partition("=")
        name = lhs.strip()
        if sep and name in out_names:
            if name in defs:
                raise ModelicaError(f"output '{name}' is defined twice (binding and equation, or two equations)",
                                    fix="define each output by one equation or one binding")
            defs[name] = rhs.strip()
        else:
            kept_equations.append(st)
    missing = [n for n in out_names if n not in defs]
    if missing:
        raise ModelicaError(f"output '{missing[0]}' has no defining equation 'y = expression'",
                            fix="write one equation y = <expression of states, der(states), parameters, inputs, time>")
    # Outputs that read other outputs: substitute (the definitions form no cycle in a valid model).
    for _ in range(len(defs) + 1):
        changed = False
        for name, expr in defs.items():
            new = _IDENT.sub(lambda m: f"({defs[m.group(0)]})" if m.group(0) in defs else m.group(0), expr)
            if new != expr:
                defs[name], changed = new, True
        if not changed:
            break
    if changed:
        raise ModelicaError("the output equations form a cycle", fix="define every output from states and inputs")

    drop = {d["lineno"] for d in outputs} | {d["lineno"] for d in inputs}
    new_lines = [ln for i, ln in enumerate(lines[:eq_start]) if i not in drop]
    for d in inputs:
        start = attr(d["attrs"], "start") or "0"
        unit = attr(d["attrs"], "unit")
        attrs = f"(unit = {unit})" if unit else ""
        desc = f' "{d["desc"]}"' if d["desc"] else ""
        new_lines.append(f'{d["indent"]}parameter Real {d["name"]}{attrs} = {start}{desc};')
    if eq_start < len(lines):
        new_lines.append("equation")
        new_lines += [f"  {st};" for st in kept_equations]
    new_lines += lines[eq_end:]
    result = [
        Output(name=d["name"], expression=defs[d["name"]], unit=(attr(d["attrs"], "unit") or "").strip('"') or None,
               description=d["desc"] or "")
        for d in outputs
    ]
    return "\n".join(new_lines) + "\n", inputs, result


def output_helper_source(class_name: str, parameter_names: list[str], state_names: list[str],
                         outputs: list[Output]) -> str:
    """A flat class whose right-hand side evaluates the outputs (see the module docstring)."""
    lines = [f"class {class_name}"]
    lines += [f"  parameter Real {n} = 0;" for n in parameter_names]
    lines += [f"  parameter Real {n} = 0;" for n in state_names]
    lines += [f"  parameter Real __der_{n} = 0;" for n in state_names]
    lines += [f"  Real __out_{j}(start = 0);" for j in range(len(outputs))]
    lines.append("equation")
    for j, o in enumerate(outputs):
        expr = _DER.sub(lambda m: f"__der_{m.group(1)}", o.expression)
        unknown = set(_DER.findall(o.expression)) - set(state_names)
        if unknown:
            raise ModelicaError(f"output '{o.name}' reads der({sorted(unknown)[0]}), which is not a state derivative")
        lines.append(f"  der(__out_{j}) = {expr};")
    lines.append(f"end {class_name};")
    return "\n".join(lines) + "\n"
