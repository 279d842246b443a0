"""The Modelica front end path: rumoca's C output, its workarounds, and its error reports."""
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rumoca

from pysweep.errors import ModelicaError
from pysweep.toolchain import MODELICA_DIR
from pysweep.toolchain.calculated import evaluate_calculated
from pysweep.toolchain.compiler import compile_model, scope_equation_blocks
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
    from pysweep.toolchain.safe_codegen import casadi_module as _exec_casadi_module
    from tests.oracles import nvai_rhs

    model = compile_model(MODELICA_DIR / "NVAI/HIMHASNVAINondimensional.mo")
    p = evaluate_calculated(model, {})
    rhs = _exec_casadi_module(model.casadi_rhs_source, "m").rhs
    rng = np.random.default_rng(1)
    for _ in range(20):
        y, t = rng.normal(scale=50, size=6), rng.uniform(0, 100)
        got = np.asarray(rhs(t, y, np.zeros(0), np.array(list(p.values())))).ravel()
        assert np.allclose(got, nvai_rhs(t, y, NOMINAL), rtol=1e-13, atol=1e-10)


# --- the Modelica library and what modelica/README.md says the front end accepts -------------

def test_a_syntax_error_in_a_neighbouring_file_names_that_file(tmp_path):
    folder = tmp_path / "Pk"
    folder.mkdir()
    (folder / "Good.mo").write_text("within Pk;\n" + SMALL.replace("Small", "Good"))
    (folder / "Bad.mo").write_text("within Pk;\nmodel Bad\n  Real x(start = 1)\nequation\n  der(x) = -x;\nend Bad;\n")
    with pytest.raises(ModelicaError) as info:
        compile_model(folder / "Good.mo", "Pk.Good")
    assert (Path(info.value.file).name, info.value.line, info.value.column) == ("Bad.mo", 4, 1)
    assert "Bad.mo" in str(info.value)


def test_implicit_mass_times_derivative_form_builds_and_simulates(tmp_path):
    """modelica/README.md: the implicit form m*der(v) = ... is accepted (rumoca solves it)."""
    import fmpy

    from pysweep.toolchain import build_fmu

    path = _write(tmp_path, "Implicit", """model Implicit "m x'' + k x = 0, written implicitly"
  parameter Real m(unit = "kg") = 2 "mass";
  parameter Real k(unit = "N/m") = 8 "stiffness";
  Real x(unit = "m", start = 1, fixed = true) "displacement";
  Real v(unit = "m/s", start = 0, fixed = true) "velocity";
equation
  der(x) = v;
  m*der(v) = -k*x;
end Implicit;
""")
    built = build_fmu(mo_path=path, cache_dir=tmp_path / "cache")
    r = fmpy.simulate_fmu(str(built.path), stop_time=5, output_interval=0.1, relative_tolerance=1e-10)
    assert np.max(np.abs(r["x"] - np.cos(2 * r["time"]))) < 1e-8  # omega = sqrt(k/m) = 2


def test_an_algebraic_local_variable_is_refused_with_the_fix(tmp_path):
    """modelica/README.md: local algebraic variables are refused by the C targets (outputs are
    compiled separately, see pysweep/toolchain/ports.py)."""
    path = _write(tmp_path, "Alg", SMALL.replace("Small", "Alg").replace(
        "  Real v(start = 0, fixed = true);", "  Real v(start = 0, fixed = true);\n  Real f;").replace(
        "  der(v) = -k*x - 0.1*v;", "  f = k*x;\n  der(v) = -f - 0.1*v;"))
    with pytest.raises(ModelicaError, match="explicit ODEs"):
        compile_model(path)


def test_raw_c_target_refuses_outputs_and_the_port_split_compiles_them():
    """Why outputs go through a helper model: rumoca's c-ode refuses an algebraic output."""
    session = rumoca.Session().load(str(MODELICA_DIR / "NVAI/HIMHASNVAI.mo"), model="NVAI.HIMHASNVAI")
    with pytest.raises(Exception, match="residual_equations"):
        session.codegen("c-ode")
    model = compile_model(MODELICA_DIR / "NVAI/HIMHASNVAI.mo")
    assert [o.name for o in model.outputs] == ["aH", "aa", "aN", "Fha"]
    assert [v.name for v in model.inputs] == ["Fext"] and model.parameters[-1].name == "Fext"
    assert model.output_states == ("xH", "vH", "xa", "va", "xN", "vN")


@pytest.mark.parametrize("via", ["root", "package.mo", "package folder"])
def test_build_accepts_the_library_root_and_a_class_name(via):
    from pysweep.toolchain.builder import resolve_model

    mo = {"root": MODELICA_DIR, "package.mo": MODELICA_DIR / "NVAI/package.mo",
          "package folder": MODELICA_DIR / "NVAI"}[via]
    path, name = resolve_model("NVAI.HIMHASNVAINondimensional", mo)
    assert path == (MODELICA_DIR / "NVAI/HIMHASNVAINondimensional.mo").resolve()
    assert name == "NVAI.HIMHASNVAINondimensional"


def test_a_missing_class_under_the_root_names_the_file_looked_for():
    from pysweep.errors import InputError
    from pysweep.toolchain.builder import resolve_model

    with pytest.raises(ModelicaError, match="Nope.mo"):
        resolve_model("NVAI.Nope", MODELICA_DIR)
    with pytest.raises(InputError, match="full class name"):
        resolve_model(None, MODELICA_DIR)


def test_rumoca_loads_the_library_from_its_package_files():
    for package, cls in (("NVAI", "NVAI.HIMHASNVAINondimensional"), ("Oracles", "Oracles.Lorenz")):
        loaded = rumoca.Session().load(str(MODELICA_DIR / package / "package.mo"), model=cls)
        assert loaded.states


@pytest.mark.skipif(shutil.which("omc") is None, reason="OpenModelica (omc) is not installed here")
def test_openmodelica_loads_and_checks_the_library():  # pragma: no cover - no omc on the project machines
    for package in ("NVAI", "Oracles"):
        script = f'loadFile("{MODELICA_DIR / package / "package.mo"}"); getErrorString(); ' \
                 f'checkModel({package}); getErrorString();'
        out = subprocess.run(["omc", "--interactiveMode", "-e", script], capture_output=True, text=True)
        assert "Error" not in out.stdout, out.stdout


def test_library_layout_within_package_order_documentation_and_units():
    import re

    for package in ("NVAI", "Oracles"):
        folder = MODELICA_DIR / package
        order = (folder / "package.order").read_text().split()
        files = sorted(p.stem for p in folder.glob("*.mo") if p.name != "package.mo")
        subpackages = [p.name for p in folder.iterdir() if (p / "package.mo").is_file()]  # tests/modelica
        assert sorted(order) == sorted(files + subpackages), package
        assert re.search(rf"^package {package}\b", (folder / "package.mo").read_text(), re.M)
        order = [n for n in order if n not in subpackages]
        for name in order:
            text = (folder / f"{name}.mo").read_text()
            assert text.startswith(f"within {package};"), name
            assert "Documentation(info" in text and "experiment(" in text, name
        for name in order:
            model = compile_model(folder / f"{name}.mo")
            missing = [v.name for v in (*model.states, *model.parameters, *model.outputs) if not v.unit]
            assert not missing, (name, missing)


def test_unit_and_value_modifications_of_an_inherited_parameter(tmp_path):
    """modelica/README.md: `k = 2*z, k(unit = "1")` and `k(unit = "1") = 2*z` both keep both (the
    pinned front end drops the merged form, so the build splits it: tests/toolchain/test_modifiers.py)."""
    folder = tmp_path / "Pm"
    folder.mkdir()
    (folder / "Base.mo").write_text('within Pm;\nmodel Base\n  parameter Real k(unit = "N/m") = 2;\n'
                                    '  Real x(start = 1, fixed = true);\nequation\n  der(x) = -k*x;\nend Base;\n')
    (folder / "Good.mo").write_text('within Pm;\nmodel Good\n  extends Base(k = 2*z, k(unit = "1"));\n'
                                    '  parameter Real z(unit = "1") = 3;\nend Good;\n')
    (folder / "Lost.mo").write_text('within Pm;\nmodel Lost\n  extends Base(k(unit = "1") = 2*z);\n'
                                    '  parameter Real z(unit = "1") = 3;\nend Lost;\n')
    good = compile_model(folder / "Good.mo")
    k = next(v for v in good.parameters if v.name == "k")
    assert (k.unit, k.expression, good.default_parameters()["k"]) == ("1", "(2 * z)", 6.0)
    lost = compile_model(folder / "Lost.mo")
    k = next(v for v in lost.parameters if v.name == "k")
    assert (k.unit, k.expression, lost.default_parameters()["k"]) == ("1", "(2 * z)", 6.0)
