"""The FMU build: validation by two checkers, exported symbols, caching, and failure paths."""
import os
import platform
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from pysweep.errors import BuildError, ToolchainError
from pysweep.toolchain import MODELS, build_fmu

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


def _binary(fmu, tmp_path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        so = [n for n in zf.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so")]
        assert len(so) == 1
        zf.extract(so[0], tmp_path)
    return tmp_path / so[0]


@pytest.mark.parametrize("name", list(MODELS))
def test_binary_exports_exactly_the_fmi2_functions(fmus, name, tmp_path):
    """Internal symbols (dopri5_*, model_*, the generated right-hand side) are hidden."""
    nm = subprocess.run(["nm", "-D", "--defined-only", str(_binary(fmus[name], tmp_path))],
                        capture_output=True, text=True, check=True)
    exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    assert exported == set(FMI2_FUNCTIONS), sorted(exported ^ set(FMI2_FUNCTIONS))


def _glibc_versions(so: Path) -> dict[str, tuple[int, ...]]:
    """symbol -> the GLIBC version it needs (objdump -T)."""
    out = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True, check=True).stdout
    needed = {}
    for line in out.splitlines():
        m = re.search(r"\(?GLIBC_([0-9.]+)\)?\s+(\S+)$", line)
        if m and " *UND*" in line:
            needed[m.group(2)] = tuple(int(v) for v in m.group(1).split("."))
    return needed


@pytest.mark.skipif(platform.machine() != "x86_64", reason="the glibc baseline is documented for x86_64")
@pytest.mark.parametrize("name", ["nondimensional", "duffing"])
def test_binary_needs_only_the_documented_glibc_baseline(fmus, name, tmp_path):
    """Documented in pysweep/toolchain/builder.py and fmu/common/pysweep_glibc.h: glibc symbol versions
    <= GLIBC_2.2.5 (plus __stack_chk_fail@GLIBC_2.4 with a stack-protecting compiler); in particular
    not the GLIBC_2.29 versions of exp, log and pow."""
    needed = _glibc_versions(_binary(fmus[name], tmp_path))
    assert {"exp", "log", "pow"} & set(needed)  # the check sees the math symbols at all
    too_new = {s: v for s, v in needed.items() if v > ((2, 4) if s == "__stack_chk_fail" else (2, 2, 5))}
    print("highest glibc version needed:", ".".join(map(str, max(needed.values()))))
    assert not too_new, too_new


def _cc_wrapper(tmp_path, name, extra_flags):
    """A C compiler that is gcc with other flags (and says so in --version, so the cache key differs)."""
    gcc = shutil.which("gcc")
    w = tmp_path / name
    w.write_text(f'#!/bin/sh\nif [ "$1" = --version ]; then {gcc} --version; echo "{name} {extra_flags}"; exit 0; fi\n'
                 f'exec {gcc} "$@" {extra_flags}\n')
    w.chmod(0o755)
    return str(w)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_guid_depends_on_the_description_and_sources_only(tmp_path, fmi_version):
    """Two flag sets (-O2 and -O0 -g) and, where installed, clang: different binaries, one GUID
    (FMI 3.0: one instantiation token)."""
    from fmpy import read_model_description

    mo = _copy_model(tmp_path)
    compilers = ["gcc", _cc_wrapper(tmp_path, "gcc-O0", "-O0 -g")] + (["clang"] if shutil.which("clang") else [])
    built = [build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=tmp_path / f"c{i}", cc=cc,
                       fmi_version=fmi_version) for i, cc in enumerate(compilers)]
    guids = {read_model_description(str(b.path)).guid for b in built}
    extract = _binary if fmi_version == 2 else _binary3
    binaries = {extract(b.path, tmp_path / f"x{i}").read_bytes() for i, b in enumerate(built)}
    assert len(binaries) == len(compilers)  # the flags did change the binary
    assert len(guids) == 1, guids
    # and a change of the sources changes it
    mo.write_text(mo.read_text().replace("= 4 \"stiffness\"", "= 5 \"stiffness\""))
    other = build_fmu("Oracles.LinearOscillator", mo_path=mo, cache_dir=tmp_path / "c9", fmi_version=fmi_version)
    assert read_model_description(str(other.path)).guid not in guids


def test_shipped_header_honours_the_function_prefix(fmus):
    with zipfile.ZipFile(fmus["lorenz"]) as zf:
        header = zf.read("sources/fmi2Functions.h").decode()
    assert "fmi2PasteB(FMI2_FUNCTION_PREFIX, name)" in header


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
    assert info.value.line == 1 + mo.read_text().splitlines().index("  der(x) = v +;")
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


def _binary3(fmu, tmp_path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        so = [n for n in zf.namelist() if n.startswith("binaries/x86_64-linux/") and n.endswith(".so")]
        assert len(so) == 1
        zf.extract(so[0], tmp_path)
    return tmp_path / so[0]


@pytest.mark.parametrize("name", ["nondimensional", "duffing"])
def test_fmi3_binary_exports_only_fmi3_functions_and_the_same_glibc_baseline(name, tmp_path):
    """The FMI 3.0 binary is built like the FMI 2.0 one: internal symbols hidden, glibc symbol
    versions <= GLIBC_2.2.5 (plus __stack_chk_fail@GLIBC_2.4)."""
    so = _binary3(build_fmu(name, fmi_version=3).path, tmp_path)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    assert exported and all(s.startswith("fmi3") for s in exported), sorted(s for s in exported if not s.startswith("fmi3"))
    needed = _glibc_versions(so)
    too_new = {s: v for s, v in needed.items() if v > ((2, 4) if s == "__stack_chk_fail" else (2, 2, 5))}
    assert not too_new, too_new
