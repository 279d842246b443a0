"""The Modelica front end path: rumoca's C output, its workarounds, and its error reports."""
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rumoca

from pysweep.build import MODELICA_DIR
from pysweep.build.compiler import compile_model, scope_equation_blocks
from pysweep.errors import ModelicaError
from pysweep.modelfunctions import evaluate_calculated
from tests.oracles import NOMINAL

CC = shutil.which("gcc")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    folder = tmp_path / name
    folder.mkdir()
    path = folder / f"{name}.mo"
    path.write_text(text)
    return path


SMALL = """model Small "two equations, so rumoca restarts its temporaries"
  parameter Real k = 2;
  Real x(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
equation
  der(x) = v;
  der(v) = -k*x - 0.1*v;
end Small;
"""


@pytest.mark.skipif(CC is None, reason="needs gcc")
def test_raw_c_ode_fails_to_compile_and_the_scoping_workaround_fixes_it(tmp_path):
    """The defect is real in the pinned front end (if rumoca fixes it, this test says so), and the
    workaround yields C that compiles warning-free and evaluates the right numbers."""
    path = _write(tmp_path, "Small", SMALL)
    files = {Path(f.path).name: f.content for f in rumoca.Session().load(str(path), model="Small").codegen("c-ode").files}
    work = tmp_path / "c"
    work.mkdir()
    (work / "Small_ode.h").write_text(files["Small_ode.h"])
    (work / "raw.c").write_text(files["Small_ode.c"])
    raw = subprocess.run([CC, "-c", "-std=c99", str(work / "raw.c"), "-o", str(work / "raw.o")],
                         capture_output=True, text=True)
    assert raw.returncode != 0 and "redefinition" in raw.stderr
    (work / "fixed.c").write_text(scope_equation_blocks(files["Small_ode.c"]) + """
#include <stdio.h>
int main(void) { double y[2] = {0.5, -0.25}, p[1] = {2.0}, out[2];
  Small_derivative_rhs(0.0, y, p, out); printf("%.17g %.17g\\n", out[0], out[1]); return 0; }
""")
    exe = work / "fixed"
    fixed = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(work), str(work / "fixed.c"),
                            "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert fixed.returncode == 0, fixed.stderr
    out = [float(s) for s in subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()]
    assert out == [-0.25, -2.0 * 0.5 - 0.1 * -0.25]


def test_calculated_parameters_of_the_nondimensional_model():
    """extends HIMHASNVAI(cH = 2*zeta1, ...) becomes calculated parameters evaluated from bindings."""
    model = compile_model(MODELICA_DIR / "NVAI/HIMHASNVAINondimensional.mo")
    settable = {p.name for p in model.parameters if p.settable}
    assert set(NOMINAL) <= settable
    assert {"cH", "ks", "ma", "mN", "Fref", "omega"}.isdisjoint(settable)
    values = evaluate_calculated(model, {"zeta1": 0.05, "alpha": 20.0, "F": 300.0})
    assert values["cH"] == pytest.approx(0.1, rel=1e-15)
    assert values["mN"] == pytest.approx(1 / 20.0, rel=1e-15)
    assert values["Fref"] == 300.0 and values["omega"] == NOMINAL["Omega"]
    assert values["mH"] == 1 and values["kHL"] == 1 and values["b"] == 0


def test_chained_bindings_settle_in_dependency_order(tmp_path):
    path = _write(tmp_path, "Chain", """model Chain
  parameter Real a = 2;
  parameter Real b = 3*a;
  parameter Real c = b + a;
  parameter Real r = 8/3 "a constant expression stays settable";
  Real x(start = c, fixed = true);
equation
  der(x) = -c*x;
end Chain;
""")
    model = compile_model(path)
    assert model.calc_depth >= 2
    values = evaluate_calculated(model, {"a": 5.0})
    assert (values["b"], values["c"]) == (15.0, 20.0)
    assert [p.settable for p in model.parameters] == [True, False, False, True]
    assert values["r"] == pytest.approx(8 / 3, rel=1e-15)


def test_syntax_error_reports_file_line_column(tmp_path):
    path = _write(tmp_path, "Broken", "model Broken\n  Real x(start = 1);\nequation\n  der(x) = -x +;\nend Broken;\n")
    with pytest.raises(ModelicaError) as info:
        compile_model(path)
    err = info.value
    assert (Path(err.file).name, err.line, err.column) == ("Broken.mo", 4, 16)
    assert "Broken.mo:4:16" in str(err) and "unexpected" in str(err)


def test_unknown_name_is_located_in_the_source(tmp_path):
    path = _write(tmp_path, "Typo", "model Typo\n  parameter Real k = 1;\n  Real x(start = 1);\nequation\n  der(x) = -kk*x;\nend Typo;\n")
    with pytest.raises(ModelicaError) as info:
        compile_model(path)
    assert (info.value.line, info.value.column) == (5, 13)
    assert "'kk'" in str(info.value)


def test_missing_model_names_the_fix(tmp_path):
    path = _write(tmp_path, "Small", SMALL)
    with pytest.raises(ModelicaError, match="not found") as info:
        compile_model(path, "Nope")
    assert "full class name" in str(info.value)


def test_calculated_values_agree_with_the_fmu_tables():
    """The casadi-ode right-hand side (the HBM path) and the spec's equations agree."""
    from pysweep.modelfunctions import _exec_casadi_module
    from tests.oracles import nvai_rhs

    model = compile_model(MODELICA_DIR / "NVAI/HIMHASNVAINondimensional.mo")
    p = evaluate_calculated(model, {})
    rhs = _exec_casadi_module(model.casadi_rhs_source, "m").rhs
    rng = np.random.default_rng(1)
    for _ in range(20):
        y, t = rng.normal(scale=50, size=6), rng.uniform(0, 100)
        got = np.asarray(rhs(t, y, np.zeros(0), np.array(list(p.values())))).ravel()
        assert np.allclose(got, nvai_rhs(t, y, NOMINAL), rtol=1e-13, atol=1e-10)
