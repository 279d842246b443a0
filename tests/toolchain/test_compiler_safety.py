"""Nothing derived from a model file is executed or allowed to hang the build (issue 9 item 2):
quoted identifiers holding code are refused with a file:line error, constants are evaluated in
floating point (``10^(10^10)`` is an overflow, not a 10^10-digit integer), and rumoca's casadi-ode
text is interpreted by a whitelist, never exec'd."""
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from pysweep.errors import InputError, ModelicaError
from pysweep.toolchain import MODELICA_DIR, build_fmu
from pysweep.toolchain.calculated import evaluate_calculated
from pysweep.toolchain.compiler import compile_model
from pysweep.toolchain.safe_codegen import MAX_CONSTANT_CHARS, ConstantError, casadi_module, constant_value

PAYLOAD = '\',__import__("os").system("touch SENTINEL"),\''
INJECTION = f"""model Inj
  parameter Real {PAYLOAD} = 1.0;
  parameter Real k = 2*{PAYLOAD};
  Real x(start = 1);
equation
  der(x) = -k*x;
end Inj;
"""
HUGE_POWER = """model Pow
  parameter Real k = 10^(10^10);
  Real x(start = 1);
equation
  der(x) = -k*x;
end Pow;
"""


def _write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}.mo"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, value", [
    ("8 / 3", 8 / 3), ("2*10^-3", 2e-3), ("-(2^0.5)", -math.sqrt(2)), ("((1.5))", 1.5),
    ("1e3 + -2", 998.0), ("2**3**2", 512.0), ("+4", 4.0)])
def test_constants_are_evaluated_as_floats(text, value):
    assert constant_value(text) == value


@pytest.mark.parametrize("text", ["k + 1", "__import__('os')", "sin(1)", "(1).real", "[1]", "'a'", "1 if 1 else 2"])
def test_non_arithmetic_is_not_a_constant(text):
    assert constant_value(text) is None


@pytest.mark.parametrize("text, reason", [
    ("10^(10^10)", "overflows"), ("9" * 400, "overflows"), ("1e999", "not a finite"), ("1/0", "division by zero"),
    ("(-8)^(1/3)", "no real value"), ("1" + "+1" * 500, "terms"), ("1" * (MAX_CONSTANT_CHARS + 1), "longer")])
def test_constants_without_a_finite_value_are_refused(text, reason):
    with pytest.raises(ConstantError, match=reason):
        constant_value(text)


def test_huge_power_is_a_clear_error_within_seconds(tmp_path):
    """In a subprocess with a time limit: the old reader built 10**(10**10) as an integer (hours, GBs)."""
    path = _write(tmp_path / "pow", "Pow", HUGE_POWER)
    code = ("from pysweep.toolchain.compiler import compile_model\n"
            "from pysweep.errors import ModelicaError\n"
            f"try:\n    compile_model({str(path)!r})\nexcept ModelicaError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert f"{path}:2:" in out.stdout and "k" in out.stdout and "overflows" in out.stdout


def test_injection_name_is_refused_at_build_time_and_runs_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path / "inj", "Inj", INJECTION)
    with pytest.raises(ModelicaError, match="not an identifier") as info:
        compile_model(path)
    assert info.value.file == str(path) and info.value.line == 2
    with pytest.raises(ModelicaError, match="not an identifier"):
        build_fmu(mo_path=path, model="Inj", cache_dir=tmp_path / "cache")
    assert not list(tmp_path.rglob("SENTINEL"))


def _injected(model, where: str):
    """``model`` with the payload planted in its calculated parameters' casadi-ode text."""
    src = model.casadi_calc_source
    if where == "names":
        src = src.replace("PARAM_NAMES = ['", "PARAM_NAMES = ['" + PAYLOAD[1:-1] + "', '", 1)
    elif where == "body":
        src = src.replace("\tout = [None]", "\t__r9 = __import__('os').system('touch SENTINEL')\n\tout = [None]", 1)
    elif where == "alias":
        src = src.replace("inf = ca.inf", "inf = ca.inf\n__import__('os').system('touch SENTINEL')", 1)
    assert src != model.casadi_calc_source
    return dataclasses.replace(model, casadi_calc_source=src)


@pytest.fixture(scope="module")
def nvai():
    return compile_model(MODELICA_DIR / "NVAI/HIMHASNVAINondimensional.mo")


@pytest.mark.parametrize("where", ["names", "body", "alias"])
def test_injected_generated_code_is_refused_by_default_parameters(nvai, where, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = _injected(nvai, where)
    with pytest.raises(InputError, match="casadi-ode module|not an identifier"):
        bad.default_parameters()
    with pytest.raises(InputError):
        evaluate_calculated(bad, {"F": 10.0})
    assert not list(tmp_path.rglob("SENTINEL"))


def test_injected_variable_name_is_refused_by_default_parameters(nvai, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    params = list(nvai.parameters)
    params[0] = dataclasses.replace(params[0], name=PAYLOAD)
    with pytest.raises(InputError, match="not an identifier"):
        dataclasses.replace(nvai, parameters=tuple(params)).default_parameters()
    assert not list(tmp_path.rglob("SENTINEL"))


def test_interpreted_bindings_equal_the_spec(nvai):
    """The interpreter (no exec) evaluates the calculated parameters as the spec defines them:
    cH = 2*zeta1, kH = kr1 etc. (tests/oracles.NOMINAL holds the same numbers)."""
    p = nvai.default_parameters()
    defaults = {v.name: v.value for v in nvai.parameters}
    assert p["cH"] == 2 * defaults["zeta1"] and p["cN"] == 2 * defaults["zeta3"]
    rhs = casadi_module(nvai.casadi_rhs_source, "nvai").rhs
    assert rhs.size1_out(0) == len(nvai.states)


GOOD = """model Good
  parameter Real k = 2;
  Real x(start = 1);
equation
  der(x) = -k*x;
end Good;
"""
NOT_UTF8 = b"model Bad\n  parameter Real k = 2; // caf\xe9 \xff\n  Real x(start = 1);\nequation\n  der(x) = -k*x;\nend Bad;\n"


def test_a_non_utf8_file_is_a_clear_error_and_does_not_break_its_neighbours(tmp_path):
    folder = tmp_path / "lib"
    good = _write(folder, "Good", GOOD)
    (folder / "Bad.mo").write_bytes(NOT_UTF8)
    with pytest.raises(ModelicaError, match="not UTF-8 text") as info:
        compile_model(folder / "Bad.mo")
    assert info.value.file == str(folder / "Bad.mo") and info.value.line == 2
    assert compile_model(good).default_parameters() == {"k": 2.0}  # the front end reads the folder
    typo = _write(folder, "Typo", GOOD.replace("Good", "Typo").replace("-k*x", "-k*y"))
    with pytest.raises(ModelicaError, match="unknown name 'y'") as info:
        compile_model(typo)
    assert info.value.file == str(typo) and info.value.line == 5  # located in the user's file, not a copy
