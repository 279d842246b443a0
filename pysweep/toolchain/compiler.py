"""Modelica source -> compiled model (C right-hand side + metadata), nothing else.

The front end is rumoca (pinned, see ``RUMOCA_VERSION``). This module is the one place that works
around its known limits on the C path, each in a function of its own with a test:

* ``scope_equation_blocks``: rumoca 0.10.2's ``c-ode`` target numbers its temporaries ``__r0, __r1,
  ...`` afresh for every equation in one C scope, so the file does not compile; wrapping each
  equation's block in ``{ }`` makes every block its own scope.
* ``free_calculated_parameters``: ``c-ode`` refuses models whose parameters are bound to other
  parameters (``parameter Real m2 = mN + b``, or ``extends M(cH = 2*zeta1)``), calling it
  "initialization". We compile the model with those bindings removed (every parameter then an entry
  of ``p``) and compile the binding expressions themselves, through the same front end, as the
  right-hand side of a helper model whose ``der(__calc_j) = <binding j>``. The FMU glue evaluates
  them in dependency order whenever a parameter changes. State start values that are expressions
  are treated the same way.

Everything downstream (FMU glue, modelDescription.xml, the HBM functions) reads a ``CompiledModel``.
"""
from __future__ import annotations

import logging
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from pysweep.errors import ModelicaError, ToolchainError
from pysweep.toolchain.calculated import evaluate_calculated
from pysweep.toolchain.frontend_limits import check_declared_sizes, run_limited
from pysweep.toolchain.modifiers import split_merged_modifiers
from pysweep.toolchain.ports import Output, output_helper_source, split_ports
from pysweep.toolchain.safe_codegen import ConstantError, constant_value, is_identifier

RUMOCA_VERSION = "0.10.2"
log = logging.getLogger(__name__)

_NUMBER = re.compile(r"^\(*\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*\)*$")
_DECLARATION = re.compile(
    r"^(?P<indent>\s*)(?P<prefix>(?:final\s+)?parameter\s+Real|(?:input\s+|output\s+)?Real)\s+(?P<name>[A-Za-z_]\w*)"
    r"(?:\((?P<attrs>.*?)\))?(?:\s*=\s*(?P<binding>.+?))?(?:\s+\"(?P<desc>(?:[^\"\\]|\\.)*)\")?;\s*$"
)
_IDENT = re.compile(r"\b[A-Za-z_]\w*\b")


@dataclass(frozen=True)
class Variable:
    """One scalar of the compiled model.

    ``value`` is the declared numeric value (parameters) or start value (states), or ``None`` when
    it is an expression (``expression``) evaluated by the model code from other parameters.
    """

    name: str
    kind: str  # "state" | "parameter" | "input" (an input is the trailing entry of p, see ports.py)
    unit: str | None
    description: str
    value: float | None
    expression: str | None = None
    settable: bool = True
    display_unit: str | None = None


@dataclass(frozen=True)
class CompiledModel:
    """A Modelica model compiled by the front end, ready to be packed into an FMU.

    Attributes:
        name: the Modelica class name (``NVAI.HIMHASNVAI``).
        identifier: a C identifier made from the name (``NVAI_HIMHASNVAI``), the FMI model identifier.
        description: the class's description string.
        states: continuous states in the order of ``x`` in the C code.
        parameters: all parameters in the order of ``p`` (settable and calculated).
        rhs_c: C source of ``<identifier>_derivative_rhs(t, x, p, dx)``.
        calc_c: C source of ``<identifier>__calc_derivative_rhs(t, z, p, out)`` that evaluates the
            calculated parameters' and expression start values' bindings (``None`` if there are none).
        calc_targets: for each output of ``calc_c``: ("parameter" | "state", index).
        calc_depth: passes of ``calc_c`` needed to settle chained bindings.
        casadi_rhs_source: rumoca's ``casadi-ode`` module for the same right-hand side.
        casadi_calc_source: likewise for the bindings (``None`` if there are none).
        source_files: the .mo files read.
        outputs: the computed outputs (states declared ``output`` are not listed here).
        out_c: C source of ``<identifier>__out_derivative_rhs(t, z, q, y)``, q = [p, x, dx]
            (``None`` if there are no computed outputs); see ``pysweep.toolchain.ports``.
        casadi_out_source: likewise, rumoca's ``casadi-ode`` module.
        output_states: names of the states declared ``output``.
        mo_path: the .mo file the model was compiled from.
    """

    name: str
    identifier: str
    description: str
    states: tuple[Variable, ...]
    parameters: tuple[Variable, ...]
    rhs_c: str
    calc_c: str | None
    calc_targets: tuple[tuple[str, int], ...]
    calc_depth: int
    casadi_rhs_source: str
    casadi_calc_source: str | None
    source_files: tuple[Path, ...] = field(default=())
    outputs: tuple[Output, ...] = ()
    out_c: str | None = None
    casadi_out_source: str | None = None
    output_states: tuple[str, ...] = ()
    mo_path: Path | None = None

    @property
    def inputs(self) -> tuple[Variable, ...]:
        return tuple(v for v in self.parameters if v.kind == "input")

    @property
    def state_names(self) -> list[str]:
        return [v.name for v in self.states]

    @property
    def parameter_names(self) -> list[str]:
        return [v.name for v in self.parameters]

    def default_parameters(self) -> dict[str, float]:
        """Declared values of all parameters, the calculated ones evaluated."""
        return evaluate_calculated(self, {})


def _rumoca():
    try:
        import rumoca
    except ImportError as exc:  # pragma: no cover - the project's venv always has it
        raise ToolchainError(
            "the Modelica front end rumoca is not installed",
            missing="rumoca",
            fix=f"pip install rumoca=={RUMOCA_VERSION} (the project's venv installs it)",
        ) from exc
    if rumoca.version() != RUMOCA_VERSION:
        raise ToolchainError(
            f"rumoca {rumoca.version()} is installed but this build is written for {RUMOCA_VERSION}",
            missing=f"rumoca=={RUMOCA_VERSION}",
            fix=f"pip install rumoca=={RUMOCA_VERSION}",
        )
    return rumoca


def c_identifier(model_name: str) -> str:
    return re.sub(r"\W", "_", model_name)


def scope_equation_blocks(c_source: str) -> str:
    """Work around rumoca 0.10.2's c-ode defect: give each equation's temporaries their own scope.

    The generated body is a flat list of ``const double __rK = ...;`` lines, each equation's list
    ending in ``__out[i] = __rK;`` and the next equation starting again at ``__r0``. We open a
    ``{`` before the first temporary of each block and close it after its ``__out[...] =`` line.
    """
    lines = c_source.splitlines()
    out: list[str] = []
    open_block = False
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("const double __r") and not open_block:
            out.append("    {")
            open_block = True
        out.append(line)
        if re.match(r"__out\[\d+\]\s*=", stripped) and open_block:
            out.append("    }")
            open_block = False
    if open_block:
        raise ModelicaError("unexpected c-ode layout from rumoca: an equation block is not closed")
    return "\n".join(out) + "\n"


def _diagnostic_position(diag) -> tuple[str, int, int]:
    """The real position of a rumoca diagnostic (its line/column fields say 1:1 for parse errors;
    the rendered message carries the position of the caret as ``[file:line:col]``)."""
    match = re.search(r"\[([^\[\]]+?):(\d+):(\d+)\]", str(diag))
    if match:
        return match.group(1), int(match.group(2)), int(match.group(3))
    return str(getattr(diag, "file", "")), int(getattr(diag, "line", 0)), int(getattr(diag, "column", 0))


def _first_line(text: str) -> str:
    for line in text.splitlines():
        line = line.strip().lstrip("×").strip()
        if line and not re.match(r"^[A-Z]+\d+$", line) and ": error:" not in line:
            return line
    return text.strip()


# a quoted identifier ('...', which may hold double quotes) is code and is kept; strings and comments are not
_NOT_CODE = re.compile(r"""('(?:[^'\\]|\\.)*')|"(?:[^"\\]|\\.)*"|//[^\n]*|/\*.*?\*/""", re.DOTALL)


def _code_only(text: str) -> str:
    """Modelica text with its strings (descriptions) and comments blanked out, newlines and
    columns kept: a name found in it is a use in code."""
    return _NOT_CODE.sub(lambda m: m.group(1) or re.sub(r"[^\n]", " ", m.group(0)), text)


def _locate_name(files: list[Path], name: str, first: Path | None = None) -> tuple[str, int, int] | None:
    """file, line, column of the first use of ``name`` in code (not in a description string or a
    comment), the model's own file ``first`` searched first."""
    pattern = re.compile(rf"(?<![\w.]){re.escape(name)}(?!\w)")
    for path in sorted(files, key=lambda f: f != first):
        for lineno, line in enumerate(_code_only(path.read_text(errors="replace")).splitlines(), start=1):
            m = pattern.search(line)
            if m:
                return str(path), lineno, m.start() + 1
    return None


def _raise_front_end_error(rumoca, path: Path, model: str, exc: Exception) -> None:
    diags = [d for d in rumoca.validate(str(path), model=model) if getattr(d, "level", "error") == "error"]
    files = sorted(path.parent.glob("*.mo"))
    for diag in diags:
        file, line, col = _diagnostic_position(diag)
        if line > 1 or col > 1 or "syntax" in str(diag):
            raise ModelicaError(
                _first_line(str(diag)), file=file, line=line, column=col, detail=str(diag)
            ) from exc
    # a syntax error in a neighbouring file (the front end reads the whole folder): name that file
    for other in files:
        if other == path:
            continue
        for diag in rumoca.validate(str(other)):
            if getattr(diag, "level", "error") == "error":
                file, line, col = _diagnostic_position(diag)
                raise ModelicaError(
                    f"{_first_line(str(diag))} (in {Path(file).name}, a file of the same folder, which the "
                    f"front end reads too)", file=file, line=line, column=col, detail=str(diag),
                    fix="correct that file, or move it out of the model's folder",
                ) from exc
    message = str(exc)
    unresolved = re.search(r"unresolved component reference: '([^']+)'", message)
    if unresolved:
        where = _locate_name(files, unresolved.group(1), first=path)
        if where:
            raise ModelicaError(
                f"unknown name '{unresolved.group(1)}' (no variable or parameter of that name)",
                file=where[0], line=where[1], column=where[2], detail=message,
                fix="declare it, or correct the spelling",
            ) from exc
    if "resolve/parse failed" in message or "not found" in message.lower():
        raise ModelicaError(
            f"model '{model}' was not found in {path}" if "resolve/parse failed" in message else message,
            file=str(path), detail=message,
            fix="give the full class name, e.g. NVAI.HIMHASNVAI, as declared with 'within'",
        ) from exc
    raise ModelicaError(_first_line(message), file=str(path), detail=message) from exc


def _read_utf8(path: Path) -> str:
    """The text of a .mo file, or a ModelicaError naming the file and the line of the first byte
    that is not UTF-8 (Modelica source is UTF-8)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelicaError(f"cannot read {path} ({exc.strerror or exc})", file=str(path),
                            fix="give the path of a readable .mo file") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ModelicaError(f"the file is not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line})",
                            file=str(path), line=line, fix="save the file as UTF-8") from None


def _load_skipping_unreadable(rumoca, path: Path, model: str, tmp: Path):
    """``_load``, but a neighbour .mo that is not UTF-8 (the front end reads the whole folder and
    refuses it) does not break this file's build: the folder's readable files are loaded from a
    copy in ``tmp`` (same folder name), and paths in errors are mapped back."""
    unreadable, rewritten = [], {}  # rewritten: merged modifiers split (pysweep/toolchain/modifiers.py)
    for f in sorted(path.parent.glob("*.mo")):
        try:
            text = f.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError):
            unreadable += [f] if f != path else []
            continue
        if (split := split_merged_modifiers(text)) != text:
            rewritten[f] = split
    if not unreadable and not rewritten:
        return _load(rumoca, path, model)
    if unreadable:
        log.warning("skipping %s: not UTF-8 text (the folder of %s)", ", ".join(f.name for f in unreadable), path.name)
    copy = tmp / path.parent.name
    copy.mkdir()
    for f in path.parent.glob("*.mo"):
        if f not in unreadable:
            (copy / f.name).write_bytes(rewritten[f].encode() if f in rewritten else f.read_bytes())
    try:
        return _load(rumoca, copy / path.name, model)
    except ModelicaError as exc:
        def back(text):
            return text.replace(str(copy), str(path.parent)) if isinstance(text, str) else text
        exc.message, exc.file, exc.detail = back(exc.message), back(exc.file), back(exc.detail)
        exc.args = (exc._render(),)
        raise


def _load(rumoca, path: Path, model: str):
    try:
        return rumoca.Session().load(str(path), model=model)
    except Exception as exc:  # rumoca raises CompileError/ParseError/RumocaError
        _raise_front_end_error(rumoca, path, model, exc)


def _codegen(loaded, target: str) -> dict[str, str]:
    try:
        result = loaded.codegen(target)
    except Exception as exc:
        raise ModelicaError(
            f"rumoca's {target} target refused the model: {_first_line(str(exc))}",
            detail=str(exc),
            fix="write the equations as explicit ODEs der(x) = ... with no algebraic variables "
            "(this front end's C targets support explicit ODEs only)",
        ) from exc
    return {Path(f.path).name: f.content for f in result.files}


def _parse_flat(flat: str) -> tuple[str, str, list[dict]]:
    header = re.search(r'^class\s+(\w+)(?:\s+"((?:[^"\\]|\\.)*)")?', flat, re.M)
    if not header:
        raise ModelicaError("unexpected flat-modelica layout from rumoca (no class header)")
    decls = []
    in_equations = False
    for lineno, line in enumerate(flat.splitlines()):
        if line.strip() in ("equation", "initial equation", "algorithm"):
            in_equations = True
        if in_equations:
            continue
        m = _DECLARATION.match(line)
        if m:
            decls.append({**m.groupdict(), "lineno": lineno})
    return header.group(1), header.group(2) or "", decls


def _split_attrs(attrs: str | None) -> list[str]:
    """Split ``k = v, k2 = (a, b)`` at the top-level commas (values may hold parentheses or strings)."""
    if not attrs:
        return []
    depth, start, parts, in_str = 0, 0, [], False
    for i, ch in enumerate(attrs):
        if ch == '"':
            in_str = not in_str
        elif not in_str and ch in "([":
            depth += 1
        elif not in_str and ch in ")]":
            depth -= 1
        elif not in_str and ch == "," and depth == 0:
            parts.append(attrs[start:i])
            start = i + 1
    parts.append(attrs[start:])
    return parts


def _attr(attrs: str | None, key: str) -> str | None:
    """The value of attribute ``key`` in a flat declaration's ``(k = v, k2 = v2)`` list."""
    for part in _split_attrs(attrs):
        k, _, v = part.partition("=")
        if k.strip() == key:
            return v.strip()
    return None


def _number(text: str | None, name: str | None = None, files=()) -> float | None:
    """The value of a literal or a constant arithmetic expression (``8 / 3``), else None; evaluated
    in floating point by ``safe_codegen.constant_value`` (nothing is ``eval``'d).

    Raises:
        ModelicaError: a constant with no finite value (``10^(10^10)``, ``1/0``) or too large.
    """
    try:
        return constant_value(text)
    except ConstantError as exc:
        who = f" of {name}" if name else ""
        where = (_locate_name(list(files), name) if name and files else None) or (None, None, None)
        raise ModelicaError(f"the constant expression{who} = {exc.text} has no usable value: {exc.reason}",
                            file=where[0], line=where[1], column=where[2],
                            fix="write a finite number (|x| < 1.8e308) or an expression of parameters") from None


def _check_names(names: list[tuple[str, str]], files: list[Path]) -> None:
    """Every state and parameter name a plain identifier (generated code embeds the names)."""
    for kind, name in names:
        if is_identifier(name):
            continue
        where = _locate_name(files, name) or (None, None, None)
        raise ModelicaError(
            f"the {kind} name {name!r} is not an identifier [A-Za-z_][A-Za-z0-9_]* (dotted and indexed "
            "names allowed); generated code embeds the names, so quoted identifiers holding other "
            "characters are refused", file=where[0], line=where[1], column=where[2],
            fix=f"rename the {kind} to a plain identifier",
        )


def free_calculated_parameters(flat: str, decls: list[dict], param_names: set[str],
                               files=()) -> tuple[str, list[tuple[str, str, str]]]:
    """Rewrite the flat model so that no parameter or start value is bound to an expression
    (``files``: the sources, to locate a constant that has no value).

    Returns the rewritten flat source and the list of (kind, name, expression) bindings removed,
    kind being "parameter" or "state".
    """
    lines = flat.splitlines()
    removed: list[tuple[str, str, str]] = []
    for d in decls:
        is_param = "parameter" in d["prefix"]
        binding = d["binding"] if is_param else _attr(d["attrs"], "start")
        value = _number(binding, d["name"], files)
        if binding is None or value is not None:
            if is_param and binding is not None and not _NUMBER.match(binding.strip()):
                # a constant expression: give the front end its value, keep it settable
                lines[d["lineno"]] = lines[d["lineno"]].replace(f"= {binding}", f"= {value!r}")
            continue
        names = set(_IDENT.findall(binding)) & param_names
        if not names and not is_param:
            continue
        removed.append(("parameter" if is_param else "state", d["name"], binding))
        desc = f' "{d["desc"]}"' if d["desc"] else ""
        if is_param:
            lines[d["lineno"]] = f'{d["indent"]}parameter Real {d["name"]} = 0{desc};'
        else:
            kept = [f"{k.strip()}" for k in _split_attrs(d["attrs"]) if not k.strip().startswith("start")]
            kept.append("start = 0")
            lines[d["lineno"]] = f'{d["indent"]}Real {d["name"]}({", ".join(kept)}){desc};'
    return "\n".join(lines) + "\n", removed


def _binding_depth(removed: list[tuple[str, str, str]], param_names: set[str]) -> int:
    calculated = {name: expr for kind, name, expr in removed if kind == "parameter"}
    depth_of: dict[str, int] = {}

    def depth(name: str, trail: tuple[str, ...] = ()) -> int:
        if name not in calculated:
            return 0
        if name in trail:
            raise ModelicaError(
                f"parameter bindings form a cycle: {' -> '.join(trail + (name,))}",
                fix="bind at least one parameter of the cycle to a number",
            )
        if name not in depth_of:
            deps = set(_IDENT.findall(calculated[name])) & param_names
            depth_of[name] = 1 + max((depth(d, trail + (name,)) for d in deps), default=0)
        return depth_of[name]

    levels = [depth(n) for n in calculated]
    # state start expressions read parameters only: one pass after they have settled
    return max(levels, default=0) + (1 if any(k == "state" for k, _, _ in removed) else 0)


def compile_model(mo_path: str | Path, model: str | None = None) -> CompiledModel:
    """Compile a Modelica model to C with the rumoca front end.

    Args:
        mo_path: the ``.mo`` file holding the model (its folder's other ``.mo`` files are read too).
        model: the full class name; default: the file's stem, prefixed by its ``within`` clause.

    Raises:
        ModelicaError: syntax or semantic errors, with file:line:col where the front end gives one.
        ToolchainError: the front end is missing or of the wrong version.
    """
    _rumoca()  # a missing or wrong front end is reported here, not from the child
    path = Path(mo_path).resolve()
    if not path.is_file():
        raise ModelicaError(f"no Modelica file at {path}", file=str(path), fix="give the path of a .mo file")
    _read_utf8(path)
    if model is None:
        model = default_model_name(path)
    check_declared_sizes(sorted(path.parent.glob("*.mo")), model)
    # native code on untrusted text: in a child under memory and time limits (frontend_limits)
    return run_limited(_compile_in_this_process, path, model, model=model)


def _compile_in_this_process(path: Path, model: str) -> CompiledModel:
    rumoca = _rumoca()
    with tempfile.TemporaryDirectory(prefix="pysweep-mo-") as tmp:
        loaded = _load_skipping_unreadable(rumoca, path, model, Path(tmp))
        flat = next(iter(_codegen(loaded, "flat-modelica").values()))
    flat_class, description, decls = _parse_flat(flat)
    info_params = list(loaded.parameters)
    info_states = list(loaded.states)
    if not info_states:
        raise ModelicaError(f"model {model} has no continuous states: this FMU glue integrates der(x) = f(t, x, p)",
                            file=str(path), fix="declare at least one state with an equation der(x) = ...")
    param_names = {p.name for p in info_params}
    by_name = {d["name"]: d for d in decls}
    state_set = {s.name for s in info_states}
    port_flat, input_decls, outputs = split_ports(flat, decls, state_set, _attr)
    input_names = [d["name"] for d in input_decls]
    _, _, port_decls = _parse_flat(port_flat)
    files = sorted(path.parent.glob("*.mo"))
    search = [path] + [f for f in files if f != path]  # where to point at a bad name: this file first
    _check_names([("state", s.name) for s in info_states] + [("parameter", p.name) for p in info_params]
                 + [("output", o.name) for o in outputs], search)

    freed_flat, removed = free_calculated_parameters(port_flat, port_decls, param_names, search)
    removed_names = {(k, n): e for k, n, e in removed}

    with tempfile.TemporaryDirectory(prefix="pysweep-flat-") as tmp:
        freed_path = Path(tmp) / f"{flat_class}.mo"
        freed_path.write_text(freed_flat)
        freed = _load(rumoca, freed_path, flat_class)
        if [s.name for s in freed.states] != [s.name for s in info_states] or [
            p.name for p in freed.parameters
        ] != [p.name for p in info_params] + input_names:
            raise ModelicaError("internal: the freed flat model changed the variable order")
        rhs_files = _codegen(freed, "c-ode")
        casadi_rhs = next(iter(_codegen(freed, "casadi-ode").values()))
        calc_c = casadi_calc = None
        if removed:
            aux_lines = [f"class {flat_class}__calc"]
            aux_lines += [f"  parameter Real {n} = 0;" for n in [p.name for p in info_params] + input_names]
            aux_lines += [f"  Real __calc_{j}(start = 0);" for j in range(len(removed))]
            aux_lines.append("equation")
            aux_lines += [f"  der(__calc_{j}) = {expr};" for j, (_, _, expr) in enumerate(removed)]
            aux_lines.append(f"end {flat_class}__calc;")
            aux_dir = Path(tmp) / "calc"
            aux_dir.mkdir()
            aux_path = aux_dir / f"{flat_class}__calc.mo"
            aux_path.write_text("\n".join(aux_lines) + "\n")
            aux = _load(rumoca, aux_path, f"{flat_class}__calc")
            calc_files = _codegen(aux, "c-ode")
            calc_c = _inline_header(calc_files, f"{flat_class}__calc_ode")
            casadi_calc = next(iter(_codegen(aux, "casadi-ode").values()))
        out_c = casadi_out = None
        if outputs:
            out_dir = Path(tmp) / "out"
            out_dir.mkdir()
            out_path = out_dir / f"{flat_class}__out.mo"
            out_path.write_text(output_helper_source(
                f"{flat_class}__out", [p.name for p in info_params] + input_names,
                [s.name for s in info_states], outputs))
            helper = _load(rumoca, out_path, f"{flat_class}__out")
            out_c = _inline_header(_codegen(helper, "c-ode"), f"{flat_class}__out_ode")
            casadi_out = next(iter(_codegen(helper, "casadi-ode").values()))

    rhs_c = _inline_header(rhs_files, f"{flat_class}_ode")
    identifier = c_identifier(model)
    rhs_c = rhs_c.replace(f"{flat_class}_derivative_rhs", f"{identifier}_derivative_rhs")
    if calc_c:
        calc_c = calc_c.replace(f"{flat_class}__calc_derivative_rhs", f"{identifier}__calc_derivative_rhs")
    if out_c:
        out_c = out_c.replace(f"{flat_class}__out_derivative_rhs", f"{identifier}__out_derivative_rhs")

    state_index = {s.name: i for i, s in enumerate(info_states)}
    param_index = {n: i for i, n in enumerate([p.name for p in info_params] + input_names)}
    calc_targets = tuple(
        (kind, param_index[name] if kind == "parameter" else state_index[name]) for kind, name, _ in removed
    )

    def variable(info, kind: str) -> Variable:
        d = by_name.get(info.name, {})
        expr = removed_names.get((kind, info.name))
        if kind == "parameter":
            value = None if expr else _number(d.get("binding"), info.name)
            if value is None and not expr:
                value = _number(_attr(d.get("attrs"), "start"), info.name)
        else:
            start = _attr(d.get("attrs"), "start")
            value = None if expr else (_number(start, info.name) if start is not None else 0.0)
        desc = d.get("desc") or getattr(info, "description", "") or ""
        return Variable(
            name=info.name, kind=kind, unit=getattr(info, "unit", None) or _unit_of(d),
            description=desc, value=value, expression=expr,
            settable=not (kind == "parameter" and (expr or d.get("prefix", "").startswith("final"))),
            display_unit=_display_unit_of(d),
        )

    return CompiledModel(
        name=model,
        identifier=identifier,
        description=description,
        states=tuple(variable(s, "state") for s in info_states),
        parameters=tuple(variable(p, "parameter") for p in info_params)
        + tuple(_input_variable(d) for d in input_decls),
        rhs_c=rhs_c,
        calc_c=calc_c,
        calc_targets=calc_targets,
        calc_depth=_binding_depth(removed, param_names),
        casadi_rhs_source=casadi_rhs,
        casadi_calc_source=casadi_calc,
        source_files=tuple(files),
        outputs=tuple(outputs),
        out_c=out_c,
        casadi_out_source=casadi_out,
        output_states=tuple(d["name"] for d in decls if d["prefix"].split()[0] == "output" and d["name"] in state_set),
        mo_path=path,
    )


def _input_variable(decl: dict) -> Variable:
    start = _number(_attr(decl["attrs"], "start"))
    return Variable(name=decl["name"], kind="input", unit=_unit_of(decl), description=decl["desc"] or "",
                    value=0.0 if start is None else start)


def _inline_header(files: dict[str, str], stem: str) -> str:
    """One self-contained C file: the generated header pasted over its #include, blocks scoped."""
    body = scope_equation_blocks(files[f"{stem}.c"])
    return body.replace(f'#include "{stem}.h"', files[f"{stem}.h"])


def _display_unit_of(decl: dict) -> str | None:
    unit = _attr(decl.get("attrs"), "displayUnit")
    return unit.strip('"') if unit else None


def _unit_of(decl: dict) -> str | None:
    unit = _attr(decl.get("attrs"), "unit")
    return unit.strip('"') if unit else None


def default_model_name(path: Path) -> str:
    """``within P;`` + file stem, the Modelica convention for one class per file."""
    text = Path(path).read_text()
    within = re.search(r"^\s*within\s+([\w.]+)\s*;", text, re.M)
    return f"{within.group(1)}.{path.stem}" if within else path.stem
