"""What the front end drops: a model's ``experiment`` and ``Documentation`` annotations, the .mo
files that define it, and SI base units of Modelica unit strings.

rumoca's flat model carries no annotations, so they are read from the model's own ``.mo`` file
(annotations are not inherited through ``extends``, so the model's own file is the only place).
Nothing here is executed: the annotation values are read as numbers and string literals.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from pysweep.errors import ModelicaError

_STRING = r'"((?:[^"\\]|\\.)*)"'
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass(frozen=True)
class Experiment:
    """A model's ``annotation(experiment(...))``; the FMU's ``DefaultExperiment`` and its default
    tolerance. ``step_size`` is the ``Interval`` (output/communication step)."""

    start_time: float = 0.0
    stop_time: float = 100.0
    tolerance: float = 1e-8
    step_size: float | None = None


def _strip_comments(text: str) -> str:
    """Comments blanked out (strings kept), so that a commented annotation is not read."""
    out, i, n = [], 0, len(text)
    while i < n:
        if text[i] == '"':
            m = re.compile(_STRING).match(text, i)
            j = m.end() if m else n
            out.append(text[i:j])
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def _unescape(s: str) -> str:
    return re.sub(r"\\(.)", lambda m: {"n": "\n", "t": "\t"}.get(m.group(1), m.group(1)), s)


def read_experiment(mo_path: str | Path) -> Experiment:
    """The ``experiment(StartTime, StopTime, Tolerance, Interval)`` annotation of the model in
    ``mo_path`` (defaults for what it does not give)."""
    text = _strip_comments(Path(mo_path).read_text())
    m = re.search(r"\bexperiment\s*\(([^)]*)\)", text)
    if not m:
        return Experiment()
    values: dict[str, float] = {}
    for key, val in re.findall(rf"(\w+)\s*=\s*({_NUMBER})", m.group(1)):
        values[key] = float(val)
    exp = Experiment(
        start_time=values.get("StartTime", 0.0),
        stop_time=values.get("StopTime", 100.0),
        tolerance=values.get("Tolerance", 1e-8),
        step_size=values.get("Interval"),
    )
    if not (exp.stop_time > exp.start_time and exp.tolerance > 0 and (exp.step_size is None or exp.step_size > 0)):
        raise ModelicaError(f"experiment annotation {m.group(0)!r} is inconsistent", file=str(mo_path),
                            fix="StopTime > StartTime, Tolerance > 0, Interval > 0")
    return exp


def read_documentation(mo_path: str | Path) -> str | None:
    """The ``Documentation(info = "...")`` text of the model in ``mo_path`` (HTML), or None."""
    text = _strip_comments(Path(mo_path).read_text())
    m = re.search(rf"\bDocumentation\s*\(\s*info\s*=\s*{_STRING}", text)
    return _unescape(m.group(1)) if m else None


def model_sources(mo_path: str | Path) -> list[Path]:
    """The .mo files that define the model in ``mo_path``: its own file, the files of the classes it
    extends (found in the same folder), recursively, and the folder's ``package.mo``."""
    path = Path(mo_path).resolve()
    seen: list[Path] = []
    todo = [path]
    while todo:
        f = todo.pop()
        if f in seen or not f.is_file():
            continue
        seen.append(f)
        for base in re.findall(r"^\s*extends\s+([\w.]+)", _strip_comments(f.read_text()), re.M):
            todo.append(f.parent / f"{base.split('.')[-1]}.mo")
    package = path.parent / "package.mo"
    if package.is_file() and package not in seen:
        seen.append(package)
    return sorted(seen)


# SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of the unit symbols the models use.
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_SYMBOLS: dict[str, tuple[dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0), "g": ({"kg": 1}, 1e-3), "m": ({"m": 1}, 1.0), "mm": ({"m": 1}, 1e-3),
    "s": ({"s": 1}, 1.0), "A": ({"A": 1}, 1.0), "K": ({"K": 1}, 1.0), "mol": ({"mol": 1}, 1.0),
    "cd": ({"cd": 1}, 1.0), "rad": ({"rad": 1}, 1.0), "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "Hz": ({"s": -1}, 1.0), "J": ({"kg": 1, "m": 2, "s": -2}, 1.0), "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
}


def base_unit(unit: str) -> tuple[dict[str, int], float]:
    """SI base-unit exponents and factor of a Modelica unit string (``"N.s/m"``, ``"m/s2"``,
    ``"1"``), following the Modelica unit grammar: factors joined by ``.``, one optional ``/``.

    Raises:
        ModelicaError: a symbol outside the table above, or a malformed string.
    """
    exps: dict[str, Fraction] = {}
    factor = 1.0
    num, _, den = unit.partition("/")
    for part, sign in ((num, 1), (den, -1)):
        if not part:
            continue
        for tok in part.strip("()").split("."):
            m = re.fullmatch(r"([A-Za-z]+)(-?\d+)?|1", tok.strip())
            if not m:
                raise ModelicaError(f"unit {unit!r}: cannot read {tok!r}", fix='write units like "N.s/m" or "m/s2"')
            if tok.strip() == "1":
                continue
            sym, power = m.group(1), int(m.group(2) or 1)
            if sym not in _SYMBOLS:
                raise ModelicaError(f"unit {unit!r}: unknown symbol {sym!r}", fix=f"use SI symbols {sorted(_SYMBOLS)}")
            base, f = _SYMBOLS[sym]
            for k, v in base.items():
                exps[k] = exps.get(k, Fraction(0)) + sign * power * v
            factor *= f ** (sign * power)
    return {k: int(v) for k, v in exps.items() if v != 0 and k in _BASE}, factor
