"""The FMI 2.0 glue under AddressSanitizer and UndefinedBehaviorSanitizer: two pysweep FMUs (Duffing
and the nondimensional NVAI model) rebuilt from their shipped sources with
``-fsanitize=address,undefined``, loaded into one process by ``glue_misuse.c`` and misused — each
one's instances and FMU states given to the other in every function that takes one, forged
serialized states, every truncation and bit flip of a state, non-finite values and inadmissible
tolerances. Every misuse must be refused (fmi2Error), with no sanitizer report and no call longer
than a second."""
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

HERE = Path(__file__).resolve().parent
SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]
ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=99",
       "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=98"}

# every FMI 2.0 function that takes an fmi2Component (fmi2FreeInstance is checked by its effect)
TAKES_INSTANCE = """SetDebugLogging SetupExperiment EnterInitializationMode ExitInitializationMode Terminate
Reset GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean SetString GetFMUstate
SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate
GetDirectionalDerivative EnterEventMode NewDiscreteStates EnterContinuousTimeMode
CompletedIntegratorStep SetTime SetContinuousStates GetDerivatives GetEventIndicators
GetContinuousStates GetNominalsOfContinuousStates SetRealInputDerivatives GetRealOutputDerivatives
DoStep CancelStep GetStatus GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus""".split()
TAKES_STATE = ["SetFMUstate", "GetFMUstate(into foreign)", "FreeFMUstate", "SerializedFMUstateSize",
               "SerializeFMUstate", "DeSerializeFMUstate(into foreign)", "DeSerializeFMUstate(foreign bytes)"]
CONFUSED = ["SetFMUstate(instance as state)", "SerializedFMUstateSize(instance as state)",
            "GetReal(state as instance)", "DoStep(state as instance)"]


def _cc():
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


def _sanitizers_work(cc, tmp_path):
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    proc = subprocess.run([cc, *SAN, str(probe), "-o", str(tmp_path / "probe")], capture_output=True, text=True)
    return proc.returncode == 0


def _sanitized_binary(cc, fmu: Path, dest: Path) -> tuple[Path, str, Path]:
    """Rebuild the FMU's binary from its shipped sources with the sanitizers."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    sources = dest / "sources"
    so = dest / "model.so"
    cmd = [cc, "-std=c99", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror", *SAN,
           "-I", str(sources), "-o", str(so), *map(str, sorted(sources.glob("*.c"))), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return so, read_model_description(str(fmu)).guid, sources


@pytest.fixture(scope="module")
def misuse_run(fmus, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("san")
    cc = _cc()
    if not _sanitizers_work(cc, tmp):
        pytest.skip(f"{cc} cannot build with {' '.join(SAN[:1])} (sanitizer runtime missing)")
    a, guid_a, src_a = _sanitized_binary(cc, fmus["duffing"], tmp / "duffing")
    b, guid_b, _ = _sanitized_binary(cc, fmus["nondimensional"], tmp / "nvai")
    exe = tmp / "glue_misuse"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", *SAN, "-I", str(src_a), "-o", str(exe),
                    str(HERE / "glue_misuse.c"), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    proc = subprocess.run([str(exe), str(a), guid_a, str(b), guid_b], capture_output=True, text=True,
                          timeout=300, env={**os.environ, **ENV})
    cases = {}
    for line in proc.stdout.splitlines():
        m = re.match(r"CASE (\S+(?: \S+)*?) (-?\d+) ([\d.]+) \| (.*)$", line)
        if m:
            cases[m.group(1)] = (int(m.group(2)), float(m.group(3)), m.group(4))
    return proc, cases, fmus


def test_no_sanitizer_report_and_no_failed_expectation(misuse_run):
    proc, cases, _ = misuse_run
    report = proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "AddressSanitizer" not in proc.stderr and "runtime error" not in proc.stderr, report
    assert "LeakSanitizer" not in proc.stderr, report
    assert proc.returncode == 0, report
    assert "FAIL" not in proc.stdout and "OK: 0 failure(s)" in proc.stdout, report
    slowest = max(ms for _, ms, _ in cases.values())
    print(f"{len(cases)} cases, slowest call {slowest:.1f} ms under ASan+UBSan")
    assert slowest < 1000


@pytest.mark.parametrize("direction", ["A<-B", "B<-A"])
def test_the_other_models_instance_is_refused_by_every_function(misuse_run, direction):
    _, cases, _ = misuse_run
    for fn in TAKES_INSTANCE:
        status, _, _ = cases[f"{direction}:foreign-instance:{fn}"]
        assert status == 3, fn  # fmi2Error
    # fmi2FreeInstance of the other model's instance was ignored: that instance still steps
    assert cases[f"{direction}:other-instance-still-steps"][0] == 0


@pytest.mark.parametrize("direction", ["A<-B", "B<-A"])
def test_the_other_models_state_is_refused_by_every_function(misuse_run, direction):
    _, cases, _ = misuse_run
    for fn in TAKES_STATE:
        status, _, log = cases[f"{direction}:foreign-state:{fn}"]
        assert status == 3, fn
        assert "not an FMU state of this FMU" in log or "belongs to GUID" in log, (fn, log)
    for fn in CONFUSED:  # an instance of the same model passed as a state and vice versa
        assert cases[f"{direction}:foreign-state:{fn}"][0] == 3, fn
    assert cases[f"{direction}:foreign-state:instance-still-steps"][0] == 0  # refusals changed nothing
    assert cases[f"{direction}:own-state-still-valid"][0] == 0


@pytest.mark.parametrize("model", ["A", "B"])
def test_forged_states_are_refused_naming_the_field(misuse_run, model):
    _, cases, _ = misuse_run
    forged = {k: v for k, v in cases.items() if k.startswith(f"{model}:forge:") and "=" in k}
    assert len(forged) >= 30
    for name, (status, _, log) in forged.items():
        assert status == 3, name
        assert "refused" in log, (name, log)
    assert "max_steps" in cases[f"{model}:forge:max_steps=2^62"][2]
    assert "log_errold" in cases[f"{model}:forge:log_errold=nan"][2]
    flips = [v for k, v in cases.items() if k.startswith(f"{model}:forge:") and k.endswith(("-truncations", "-bit-flips"))]
    assert len(flips) == 2 and all(v[0] == 3 for v in flips)
    assert cases[f"{model}:forge:untouched"][0] == 0 and cases[f"{model}:forge:instance-still-steps"][0] == 0


@pytest.mark.parametrize(("model", "name"), [("A", "duffing"), ("B", "nondimensional")])
def test_non_finite_values_are_refused_naming_the_variable(misuse_run, model, name):
    _, all_cases, fmus = misuse_run
    cases = {k[len(model) + 1:]: v for k, v in all_cases.items() if k.startswith(f"{model}:")}
    md = read_model_description(str(fmus[name]))
    n = len(md.derivatives)
    first_param = next(v.name for v in md.modelVariables if v.valueReference == 2 * n)
    first_state = next(v.name for v in md.modelVariables if v.valueReference == 0)
    for value in ("nan", "inf", "-inf"):
        status, _, log = cases[f"value:SetReal(parameter={value})"]
        assert status == 3 and first_param in log and "finite" in log, log
        status, _, log = cases[f"value:SetReal(start={value})"]
        assert status == 3 and first_state in log, log
        assert cases[f"value:SetContinuousStates(x={value})"][0] == 3
        assert cases[f"value:SetTime({value})"][0] == 3
    for tol in ("0", "-1e-06", "nan", "inf", "1", "10", "1e+300"):
        status, _, log = cases[f"value:SetupExperiment(tolerance={tol})"]
        assert status == 3 and "outside (0, 0.1]" in log, log
    # the refusals left the instance usable
    assert cases["value:SetupExperiment(valid)"][0] == 0
    assert cases["value:ExitInitializationMode"][0] == 0
    assert cases["value:ME-still-works"][0] == 0


@pytest.mark.parametrize("model", ["A", "B"])
def test_unsupported_directional_derivative_is_a_clear_error(misuse_run, model):
    _, cases, _ = misuse_run
    status, _, log = cases[f"{model}:value:DirectionalDerivative(wrt parameter)"]
    assert status == 3 and "not supported" in log, log
    assert cases[f"{model}:value:DirectionalDerivative(seed=nan)"][0] == 3
    assert cases[f"{model}:value:DirectionalDerivative(valid)"][0] == 0  # not in the error state
