"""Independent importers: OSP libcosim (libcosimpy, a C++ co-simulation engine that loads the FMU
through FMI Library) runs the FMU and must give fmpy's co-simulation numbers.

libcosim calls fmi2SetupExperiment without a tolerance, so its run checks two things at once: the
FMU's own default tolerance is the declared DefaultExperiment tolerance (fmpy given that tolerance
gives the same numbers), and a different tolerance does not (the comparison can fail).
"""
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

libcosim = pytest.importorskip("libcosimpy.CosimExecution")
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

DT = 0.25  # exactly representable in libcosim's integer nanoseconds and in binary
N_STEPS = 80


def _libcosim_run(fmu: str, names: list[str], start: dict[str, float]) -> np.ndarray:
    log_output_level(CosimLogLevel.ERROR)
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ex = libcosim.CosimExecution.from_step_size(step_size=int(DT * 1e9))
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="nvai"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    for k, v in start.items():
        ex.real_initial_value(idx, vr[k], v)
    rows = []
    for _ in range(N_STEPS):
        assert ex.step()
        rows.append(obs.last_real_values(idx, [vr[n] for n in names]))
    return np.array(rows)


def test_libcosim_equals_fmpy_at_the_declared_default_tolerance(fmus):
    fmu = str(fmus["nondimensional"])
    names = ["xH", "xa", "xN", "aH", "Fha"]
    start = {"F": 300.0, "Omega": 1.6903}
    got = _libcosim_run(fmu, names, start)
    tol = float(read_model_description(fmu).defaultExperiment.tolerance)
    ref = simulate_fmu(fmu, stop_time=N_STEPS * DT, output_interval=DT, start_values=start,
                       relative_tolerance=tol)
    other = simulate_fmu(fmu, stop_time=N_STEPS * DT, output_interval=DT, start_values=start,
                         relative_tolerance=1e-6)
    for j, n in enumerate(names):
        assert np.max(np.abs(got[:, j] - ref[n][1:N_STEPS + 1])) <= 1e-12 * max(1.0, np.max(np.abs(ref[n]))), n
    assert np.max(np.abs(got[:, 1] - other["xa"][1:N_STEPS + 1])) > 1e-9  # the comparison can fail


def test_fmu_manipulation_toolbox_container_validates_and_equals_fmpy(fmus, tmp_path):
    """A container FMU (fmu-manipulation-toolbox: its own C code loads our FMU and exposes its
    ports) validates, equals fmpy at the same tolerance, and without one equals the declared default."""
    import shutil
    from pathlib import Path

    from fmpy.validation import validate_fmu

    assembly = pytest.importorskip("fmu_manipulation_toolbox.assembly")
    shutil.copy(fmus["nondimensional"], tmp_path / "nvai.fmu")
    (tmp_path / "box.csv").write_text("rule;from_fmu;from_port;to_fmu;to_port\nFMU;nvai.fmu;;;\n")
    assembly.Assembly("box.csv", fmu_directory=Path(tmp_path), default_step_size=DT,
                      default_auto_parameter=True).make_fmu()
    box, nvai = str(tmp_path / "box.fmu"), str(tmp_path / "nvai.fmu")
    assert validate_fmu(box) == []
    outputs = [v.name for v in read_model_description(nvai).modelVariables if v.causality == "output"]
    assert [v.name for v in read_model_description(box).modelVariables if v.causality == "output"] == outputs
    kw = dict(stop_time=N_STEPS * DT, output_interval=DT)
    declared = float(read_model_description(nvai).defaultExperiment.tolerance)
    for tol in (None, 1e-6, 1e-10):
        got = simulate_fmu(box, start_values={"nvai.F": 300.0}, **kw, **({"relative_tolerance": tol} if tol else {}))
        ref = simulate_fmu(nvai, start_values={"F": 300.0}, relative_tolerance=tol or declared, **kw)
        for n in outputs:
            assert np.max(np.abs(got[n] - ref[n])) <= 1e-12 * max(1.0, np.max(np.abs(ref[n]))), (tol, n)
