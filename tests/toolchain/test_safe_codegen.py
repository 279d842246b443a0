"""Nothing derived from a model file is executed: rumoca's casadi-ode text is interpreted with a
whitelist (pysweep.toolchain.safe_codegen.casadi_ode_function) and the model's names are checked first."""
import subprocess
import sys
import time
import types

import numpy as np
import pytest

from pysweep.errors import InputError, ModelicaError
from pysweep.toolchain import resolve_model
from pysweep.toolchain.compiler import compile_model
from pysweep.toolchain.safe_codegen import casadi_ode_function, check_identifier

INJECTION = "',__import__(\"os\").system(\"touch SENTINEL\"),'"
INJECTED_MO = f"""model Inj "a parameter name that would run a shell command if exec'd"
  parameter Real {INJECTION} = 1;
  parameter Real F = 1;
  parameter Real Omega = 1.2;
  Real x(start = 0, fixed = true);
  Real v(start = 0, fixed = true);
equation
  der(x) = v;
  der(v) = F*cos(Omega*time) - 0.1*v - x;
end Inj;
"""


@pytest.fixture
def injected(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "Inj.mo").write_text(INJECTED_MO)
    return tmp_path


def _trusted_exec(source):
    """The old way, here only on the project's own shipped models (the oracle)."""
    module = types.ModuleType("trusted")
    exec(compile(source, "<trusted>", "exec"), module.__dict__)
    return module.rhs


@pytest.mark.parametrize("model", ["nondimensional", "duffing"])
def test_interpreted_function_equals_executed_module(model):
    m = compile_model(*resolve_model(model, None))
    rng = np.random.default_rng(3)
    for src in filter(None, (m.casadi_rhs_source, m.casadi_calc_source)):
        a, b = casadi_ode_function(src, "m"), _trusted_exec(src)
        for _ in range(10):
            args = (rng.normal(), rng.normal(size=a.size1_in(1)), np.zeros(a.size1_in(2)),
                    rng.normal(size=a.size1_in(3)))
            assert np.array_equal(np.array(a(*args)), np.array(b(*args)), equal_nan=True)  # random p may give sqrt(<0)


def test_injected_name_refused_through_api(injected):
    """The front end's names are checked when the model is compiled (pysweep.toolchain.compiler), so
    the generated text never reaches an evaluator; nothing runs."""
    t0 = time.perf_counter()
    with pytest.raises(ModelicaError, match="not an identifier"):
        compile_model(injected / "Inj.mo")
    assert time.perf_counter() - t0 < 30
    assert not (injected / "SENTINEL").exists()


@pytest.mark.parametrize("command", ["frf", "stability"])
def test_injected_name_refused_on_cli(injected, command):
    r = subprocess.run([sys.executable, "-m", "pysweep", command, "--mo", "Inj.mo", "--model", "Inj",
                        "--out", str(injected / "o.nc")], capture_output=True, text=True, timeout=120,
                       cwd=injected)
    assert r.returncode == 2, r.stderr
    assert "not an identifier" in r.stderr and "Traceback" not in r.stderr
    assert not (injected / "SENTINEL").exists()
    assert not (injected / "o.nc").exists()


@pytest.mark.parametrize("body", [
    "__import__('os').system('touch SENTINEL')",
    "x.__class__",
    "open('SENTINEL', 'w')",
    "ca.Function('f', [], [])",
    "(lambda: 0)()",
    "x[10**9]",
    "'text'",
])
def test_interpreter_refuses_non_arithmetic(tmp_path, monkeypatch, body):
    monkeypatch.chdir(tmp_path)
    src = compile_model(*resolve_model("duffing", None)).casadi_rhs_source
    bad = src.replace("\tout[0] = __r0", f"\t__r0 = {body}\n\tout[0] = __r0", 1)
    assert bad != src
    with pytest.raises(InputError, match="refused"):
        casadi_ode_function(bad, "bad")
    assert not (tmp_path / "SENTINEL").exists()


@pytest.mark.parametrize("name,ok", [("zeta1", True), ("body.x", True), ("x[2]", True), ("a.b[1,2].c", True),
                                     ("'a b'", False), ("a'b", False), ("a(b)", False), ("1a", False),
                                     ("a\nb", False), ("", False)])
def test_identifier_rule(name, ok):
    if ok:
        assert check_identifier(name) == name
    else:
        with pytest.raises(InputError):
            check_identifier(name)


def test_the_spurious_ast_error_of_python_3_11_is_parsed_again(monkeypatch):
    """CPython gh-106905: another thread's parse (e.g. traceback carets) corrupts a shared depth
    counter; the SystemError says nothing about the source, so parse_python repeats the parse."""
    import ast

    from pysweep.toolchain import safe_codegen

    real, calls = ast.parse, []

    def flaky(source, **keywords):
        calls.append(source)
        if len(calls) <= safe_codegen.AST_RETRIES:
            raise SystemError("AST constructor recursion depth mismatch (before=63, after=238)")
        return real(source, **keywords)

    monkeypatch.setattr(safe_codegen.ast, "parse", flaky)
    assert isinstance(safe_codegen.parse_python("x = 1"), ast.Module) and len(calls) == safe_codegen.AST_RETRIES + 1
    calls.clear()

    def always(source, **keywords):
        calls.append(source)
        raise SystemError("AST constructor recursion depth mismatch (before=1, after=2)")

    monkeypatch.setattr(safe_codegen.ast, "parse", always)
    with pytest.raises(SystemError, match="recursion depth mismatch"):  # not forever
        safe_codegen.parse_python("x = 1")
    assert len(calls) == safe_codegen.AST_RETRIES + 1

    def other(source, **keywords):
        raise SystemError("something else")

    monkeypatch.setattr(safe_codegen.ast, "parse", other)
    with pytest.raises(SystemError, match="something else"):  # any other error is not repeated
        safe_codegen.parse_python("x = 1")
