"""The FMU build: validation by two checkers, exported symbols, caching, and failure paths."""
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from pysweep.build import MODELS, build_fmu
from pysweep.errors import BuildError, ToolchainError

FMI2_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset
fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean
fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize
fmi2SerializeFMUstate fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative fmi2EnterEventMode
fmi2NewDiscreteStates fmi2EnterContinuousTimeMode fmi2CompletedIntegratorStep fmi2SetTime
fmi2SetContinuousStates fmi2GetDerivatives fmi2GetEventIndicators fmi2GetContinuousStates
fmi2GetNominalsOfContinuousStates fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus
fmi2GetStringStatus""".split()


def test_all_44_functions_listed():
    assert len(set(FMI2_FUNCTIONS)) == 44


@pytest.mark.parametrize("name", list(MODELS))
def test_fmpy_validate_reports_no_problems(fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", list(MODELS))
def test_fmutool_check_reports_compliant(fmus, name):
    exe = shutil.which("fmutool") or str(Path(os.sys.executable).parent / "fmutool")
    proc = subprocess.run([exe, "-input", str(fmus[name]), "-check"], capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "seems to be compliant with FMI-2.0" in out and "No semantic error" in out, out
    assert not [line for line in out.splitlines() if line.split("|")[0].strip() in ("ERROR", "WARNING")], out


@pytest.mark.parametrize("name", list(MODELS))
def test_binary_exports_every_fmi2_function(fmus, name, tmp_path):
    with zipfile.ZipFile(fmus[name]) as zf:
        so = [n for n in zf.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so")]
        assert len(so) == 1
        zf.extract(so[0], tmp_path)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / so[0])], capture_output=True, text=True, check=True)
    exported = {line.split()[-1] for line in nm.stdout.splitlines() if " T " in line}
    assert set(FMI2_FUNCTIONS) <= exported, sorted(set(FMI2_FUNCTIONS) - exported)


def test_fmpy_compile_rebuilds_the_binary_from_the_sources(fmus, tmp_path):
    """<SourceFiles> lists everything needed: fmpy compile makes a working binary again."""
    import fmpy

    if shutil.which("cmake") is None:
        pytest.skip("fmpy compile needs cmake")
    copy = tmp_path / "lorenz.fmu"
    shutil.copy(fmus["lorenz"], copy)
    with zipfile.ZipFile(copy) as zf:  # drop the shipped binary so the test sees the rebuilt one
        kept = {n: zf.read(n) for n in zf.namelist() if not n.startswith("binaries/")}
    with zipfile.ZipFile(copy, "w") as zf:
        for n, data in kept.items():
            zf.writestr(n, data)
    fmpy_cli = str(Path(os.sys.executable).parent / "fmpy")
    proc = subprocess.run([fmpy_cli, "compile", "--all-warnings", "--warning-as-error", str(copy)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = fmpy.simulate_fmu(str(copy), stop_time=1.0, validate=False, output=["x"])
    ref = fmpy.simulate_fmu(str(fmus["lorenz"]), stop_time=1.0, validate=False, output=["x"])
    assert abs(res["x"][-1] - ref["x"][-1]) < 1e-9


def _copy_model(tmp_path):
    folder = tmp_path / "Oracles"
    shutil.copytree(Path(__file__).resolve().parents[2] / "modelica" / "Oracles", folder)
    return folder / "LinearOscillator.mo"


def test_cache_reuses_and_rebuilds_when_the_source_changes(tmp_path):
    mo = _copy_model(tmp_path)
    cache = tmp_path / "cache"
    first = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=cache)
    again = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=cache)
    assert not first.reused and again.reused and again.path == first.path
    mo.write_text(mo.read_text().replace("= 4 \"stiffness\"", "= 5 \"stiffness\""))
    changed = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=cache)
    assert not changed.reused and changed.path != first.path
    from fmpy import read_model_description

    k = next(v for v in read_model_description(str(changed.path)).modelVariables if v.name == "k")
    assert float(k.start) == 5.0


def test_syntax_error_leaves_no_fmu_behind(tmp_path):
    from pysweep.errors import ModelicaError

    mo = _copy_model(tmp_path)
    mo.write_text(mo.read_text().replace("der(x) = v;", "der(x) = v +;"))
    cache = tmp_path / "cache"
    with pytest.raises(ModelicaError) as info:
        build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=cache)
    assert info.value.line == 11
    assert not cache.exists() or list(cache.iterdir()) == []


def test_missing_c_compiler_is_named(tmp_path):
    mo = _copy_model(tmp_path)
    with pytest.raises(ToolchainError) as info:
        build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=tmp_path / "c", cc="no-such-cc")
    assert "no-such-cc" in str(info.value) and "gcc" in info.value.fix
    assert not (tmp_path / "c").exists()


def test_failing_c_compile_leaves_no_fmu_behind(tmp_path):
    """A compiler that fails (here: a wrapper that always errors) -> BuildError, empty cache."""
    mo = _copy_model(tmp_path)
    bad = tmp_path / "badcc"
    bad.write_text("#!/bin/sh\nif [ \"$1\" = --version ]; then echo badcc 1.0; exit 0; fi\necho 'badcc: refused' >&2\nexit 1\n")
    bad.chmod(0o755)
    cache = tmp_path / "cache"
    with pytest.raises(BuildError, match="refused"):
        build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=cache, cc=str(bad))
    assert list(cache.iterdir()) == []


def test_openmodelica_backend_names_what_is_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no omc here
    with pytest.raises(ToolchainError) as info:
        build_fmu("linear", backend="openmodelica", cache_dir=tmp_path / "c")
    assert info.value.missing.startswith("omc") and "OpenModelica" in info.value.fix


def test_builds_are_reproducible(tmp_path):
    """The same sources give the same FMU bytes (stores keyed by the FMU hash survive a rebuild)."""
    from pysweep.provenance import file_sha256

    mo = _copy_model(tmp_path)
    a = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=tmp_path / "a")
    b = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=tmp_path / "b", force=True)
    assert file_sha256(a.path) == file_sha256(b.path)
