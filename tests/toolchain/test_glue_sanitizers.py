"""The glue under AddressSanitizer and UndefinedBehaviorSanitizer, FMI 2.0 and 3.0: two pysweep
FMUs (Duffing and the nondimensional NVAI model) rebuilt from their shipped sources with
``-fsanitize=address,undefined``, loaded into one process by ``glue_misuse.c`` and misused — each
one's instances and FMU states given to the other in every function that takes one, forged
serialized states, every truncation and bit flip of a state, non-finite values, inadmissible
tolerances, calls in the wrong machine state, freed instances and states (use after free, double
free). Three runs: both FMUs FMI 2.0, both FMI 3.0, and one of each (an FMI 3.0 handle given to
FMI 2.0 functions and vice versa). Every misuse must be refused, with no sanitizer report and no
call longer than a second."""
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy import read_model_description

from pysweep.toolchain import build_fmu

HERE = Path(__file__).resolve().parent
SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]
ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=99",
       "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=98"}
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"

# every function that takes an instance (FreeInstance is checked by its effect)
TAKES_INSTANCE = {
    2: """SetDebugLogging SetupExperiment EnterInitializationMode ExitInitializationMode Terminate
Reset GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean SetString GetFMUstate
SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate
GetDirectionalDerivative EnterEventMode NewDiscreteStates EnterContinuousTimeMode
CompletedIntegratorStep SetTime SetContinuousStates GetDerivatives GetEventIndicators
GetContinuousStates GetNominalsOfContinuousStates SetRealInputDerivatives GetRealOutputDerivatives
DoStep CancelStep GetStatus GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus
FreeInstance FreeInstance(me)""".split(),
    3: """SetDebugLogging EnterInitializationMode ExitInitializationMode EnterEventMode Terminate Reset
GetFloat32 GetFloat64 GetInt8 GetUInt8 GetInt16 GetUInt16 GetInt32 GetUInt32 GetInt64 GetUInt64
GetBoolean GetString GetBinary GetClock SetFloat32 SetFloat64 SetInt8 SetUInt8 SetInt16 SetUInt16
SetInt32 SetUInt32 SetInt64 SetUInt64 SetBoolean SetString SetBinary SetClock
GetNumberOfVariableDependencies GetVariableDependencies GetFMUState SetFMUState FreeFMUState
SerializedFMUStateSize SerializeFMUState DeserializeFMUState GetDirectionalDerivative
GetAdjointDerivative EnterConfigurationMode ExitConfigurationMode GetIntervalDecimal
GetIntervalFraction GetShiftDecimal GetShiftFraction SetIntervalDecimal SetIntervalFraction
SetShiftDecimal SetShiftFraction EvaluateDiscreteStates UpdateDiscreteStates EnterContinuousTimeMode
CompletedIntegratorStep SetTime SetContinuousStates GetContinuousStateDerivatives GetEventIndicators
GetContinuousStates GetNominalsOfContinuousStates GetNumberOfEventIndicators
GetNumberOfContinuousStates EnterStepMode GetOutputDerivatives DoStep ActivateModelPartition
FreeInstance FreeInstance(me)""".split(),
}
TAKES_STATE = ["SetFMUstate", "GetFMUstate(into foreign)", "FreeFMUstate", "SerializedFMUstateSize",
               "SerializeFMUstate", "DeSerializeFMUstate(into foreign)", "DeSerializeFMUstate(foreign bytes)"]
CONFUSED = ["SetFMUstate(instance as state)", "SerializedFMUstateSize(instance as state)",
            "GetReal(state as instance)", "DoStep(state as instance)", "FreeInstance(state as instance)"]
FREED = ["SetFMUstate(freed state)", "SerializedFMUstateSize(freed state)", "SerializeFMUstate(freed state)",
         "GetFMUstate(into freed state)", "FreeFMUstate(twice)", "GetReal(freed instance)",
         "DoStep(freed instance)", "Reset(freed instance)", "FreeInstance(twice)"]
#: run -> (FMI version of A = Duffing, FMI version of B = NVAI)
RUNS = {"fmi2": (2, 2), "fmi3": (3, 3), "mixed": (2, 3)}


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


def sanitized_binary(cc, fmu: Path, dest: Path) -> tuple[Path, str]:
    """Rebuild the FMU's binary from its shipped sources with the sanitizers: (library, GUID)."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    sources = dest / "sources"
    so = dest / "model.so"
    cmd = [cc, "-std=c99", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror", *SAN,
           "-I", str(sources), "-o", str(so), *map(str, sorted(sources.glob("*.c"))), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    md = read_model_description(str(fmu))
    return so, md.guid or md.instantiationToken


def misuse_program(cc, dest: Path) -> Path:
    exe = dest / "glue_misuse"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", *SAN, "-I", str(FMI_HEADERS), "-o", str(exe),
                    str(HERE / "glue_misuse.c"), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return exe


def parse_cases(stdout: str) -> dict:
    cases = {}
    for line in stdout.splitlines():
        m = re.match(r"CASE (\S+(?: \S+)*?) (-?\d+) ([\d.]+) \| (.*)$", line)
        if m:
            cases[m.group(1)] = (int(m.group(2)), float(m.group(3)), m.group(4))
    return cases


@pytest.fixture(scope="module")
def misuse_runs(fmus, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("san")
    cc = _cc()
    if not _sanitizers_work(cc, tmp):
        pytest.skip(f"{cc} cannot build with {' '.join(SAN[:1])} (sanitizer runtime missing)")
    built = {}
    for v in (2, 3):
        for name in ("duffing", "nondimensional"):
            fmu = fmus[name] if v == 2 else build_fmu(name, fmi_version=v).path
            built[v, name] = (*sanitized_binary(cc, fmu, tmp / f"{name}{v}"), fmu)
    exe = misuse_program(cc, tmp)
    runs = {}
    for run, (va, vb) in RUNS.items():
        a, guid_a, fmu_a = built[va, "duffing"]
        b, guid_b, fmu_b = built[vb, "nondimensional"]
        proc = subprocess.run([str(exe), str(va), str(a), guid_a, str(vb), str(b), guid_b], capture_output=True,
                              text=True, timeout=300, env={**os.environ, **ENV})
        runs[run] = (proc, parse_cases(proc.stdout), {"A": fmu_a, "B": fmu_b}, {"A": va, "B": vb})
    return runs


@pytest.mark.parametrize("run", list(RUNS))
def test_no_sanitizer_report_and_no_failed_expectation(misuse_runs, run):
    proc, cases, _, _ = misuse_runs[run]
    report = proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "AddressSanitizer" not in proc.stderr and "runtime error" not in proc.stderr, report
    assert "LeakSanitizer" not in proc.stderr, report
    assert proc.returncode == 0, report
    assert "FAIL" not in proc.stdout and "OK: 0 failure(s)" in proc.stdout, report
    summary = re.search(r"SUMMARY tried (\d+) held (\d+) crash (\d+) wrong (\d+)", proc.stdout)
    tried, held = int(summary.group(1)), int(summary.group(2))
    assert tried == held == len(cases) and tried > 250
    slowest = max(ms for _, ms, _ in cases.values())
    print(f"{run}: {tried} cases held, slowest call {slowest:.1f} ms under ASan+UBSan")
    assert slowest < 1000


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("direction", ["A<-B", "B<-A"])
def test_the_other_models_instance_is_refused_by_every_function(misuse_runs, run, direction):
    _, cases, _, versions = misuse_runs[run]
    for fn in TAKES_INSTANCE[versions[direction[0]]] + ["GetDerivatives(cs)", "DoStep(me)"]:
        status, _, _ = cases[f"{direction}:foreign-instance:{fn}"]
        assert status == 3, fn  # Error
    # FreeInstance of the other model's instance was ignored: that instance still steps
    assert cases[f"{direction}:other-instance-still-steps"][0] == 0


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("direction", ["A<-B", "B<-A"])
def test_the_other_models_state_is_refused_by_every_function(misuse_runs, run, direction):
    _, cases, _, _ = misuse_runs[run]
    for fn in TAKES_STATE:
        status, _, log = cases[f"{direction}:foreign-state:{fn}"]
        assert status == 3, fn
        assert "not an FMU state of this FMU" in log or "belongs to GUID" in log or "bad magic" in log, (fn, log)
    for fn in CONFUSED:  # an instance of the same model passed as a state and vice versa
        assert cases[f"{direction}:foreign-state:{fn}"][0] == 3, fn
    assert cases[f"{direction}:foreign-state:instance-still-steps"][0] == 0  # refusals changed nothing
    assert cases[f"{direction}:own-state-still-valid"][0] == 0


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("model", ["A", "B"])
def test_forged_states_are_refused_naming_the_field(misuse_runs, run, model):
    _, cases, _, _ = misuse_runs[run]
    forged = {k: v for k, v in cases.items() if k.startswith(f"{model}:forge:") and "=" in k}
    assert len(forged) >= 30
    for name, (status, _, log) in forged.items():
        assert status == 3, name
        assert "refused" in log, (name, log)
    assert "max_steps" in cases[f"{model}:forge:max_steps=2^62"][2]
    assert "log_errold" in cases[f"{model}:forge:log_errold=nan"][2]
    assert cases[f"{model}:forge:truncations"][0] == 3 and cases[f"{model}:forge:bit-flips"][0] == 3
    assert cases[f"{model}:forge:untouched"][0] == 0 and cases[f"{model}:forge:instance-still-steps"][0] == 0


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize(("model", "name"), [("A", "duffing"), ("B", "nondimensional")])
def test_non_finite_values_are_refused_naming_the_variable(misuse_runs, run, model, name):
    _, all_cases, fmus, versions = misuse_runs[run]
    cases = {k[len(model) + 1:]: v for k, v in all_cases.items() if k.startswith(f"{model}:")}
    md = read_model_description(str(fmus[model]))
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
    for tol in ("0", "-1e-06", "nan", "inf", "1", "10", "1e+300"):  # FMI 3.0: fmi3EnterInitializationMode
        status, _, log = cases[f"value:SetupExperiment(tolerance={tol})"]
        assert status == 3 and "outside (0, 0.1]" in log, log
    # the refusals left the instance usable
    assert cases["value:SetupExperiment(valid)"][0] == 0
    assert cases["value:ExitInitializationMode"][0] == 0
    assert cases["value:ME-still-works"][0] == 0
    status, _, log = cases["value:DirectionalDerivative(wrt parameter)"]
    assert status == 3 and ("not supported" if versions[model] == 2 else "not provided") in log, log
    assert cases["value:DirectionalDerivative(seed=nan)"][0] == 3
    if versions[model] == 2:
        assert cases["value:DirectionalDerivative(valid)"][0] == 0  # not in the error state


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("model", ["A", "B"])
def test_a_step_lost_in_double_precision_is_refused(misuse_runs, run, model):
    """t + h == t (start 1e300 with h 0.05, start 1e17 with h 1, a resealed state forged to
    t = 1e300): DoStep returns Error naming the values, never OK without advancing."""
    _, cases, _, _ = misuse_runs[run]
    for name, values in (("value:DoStep(t=1e300, h=0.05 lost)", ("0.050000000000000003", "1.0000000000000001e+300")),
                         ("value:DoStep(t=1e17, h=1 lost)", ("communicationStepSize = 1 ", "1e+17")),
                         ("forge:time=1e300 then DoStep(h=0.05)", ("0.050000000000000003",))):
        status, _, log = cases[f"{model}:{name}"]
        assert status == 3, (name, log)
        assert "is lost" in log and all(v in log for v in values), (name, log)


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("model", ["A", "B"])
def test_freed_handles_and_wrong_states_are_refused(misuse_runs, run, model):
    """Use after free and double free are refused (no sanitizer report: the freed memory is not
    touched); calls in the wrong machine state are refused and Reset leaves the error state."""
    _, cases, _, _ = misuse_runs[run]
    assert cases[f"{model}:freed:FreeFMUstate"][0] == 0
    for fn in FREED:
        assert cases[f"{model}:freed:{fn}"][0] == 3, fn
    assert cases[f"{model}:freed:instance-still-steps"][0] == 0
    wrong = {k: v for k, v in cases.items() if k.startswith(f"{model}:state:")}
    assert len(wrong) >= 12
    assert cases[f"{model}:state:DoStep(error)"][0] == 3 and cases[f"{model}:state:DoStep-after-Reset"][0] == 0


@pytest.mark.parametrize("run", list(RUNS))
def test_input_derivative_and_intermediate_update_misuse_is_refused(misuse_runs, run):
    """B (NVAI) has an input: FMI 2.0 refuses non-finite derivatives, orders other than 1 and 2
    and non-inputs; FMI 3.0 refuses, from inside fmi3DoStep's intermediate update, every call but
    setting a registered input, without ending the step."""
    _, cases, _, versions = misuse_runs[run]
    if versions["B"] == 2:
        for case in ("nan", "order=3", "state"):
            assert cases[f"B:value:SetRealInputDerivatives({case})"][0] == 3, case
        assert cases["B:value:SetRealInputDerivatives(valid)"][0] == 0
    else:
        assert cases["B:intermediate:Instantiate(required=state)"][0] == 3
        for fn in ("SetFloat64(state)", "DoStep(nested)", "GetFMUState", "GetFloat64", "SetFloat64(input=nan)"):
            assert cases[f"B:intermediate:{fn}"][0] == 3, fn
        assert cases["B:intermediate:SetFloat64(input)"][0] == 0
        assert cases["B:intermediate:DoStep"][0] == 0 and cases["B:intermediate:instance-still-steps"][0] == 0
