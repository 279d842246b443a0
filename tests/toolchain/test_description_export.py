"""pysweep export: the FMI cross-check layout, checked by FMPy's own cross-check validator, and a
reference that a second run through a hand-written Co-Simulation loop reproduces."""
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.util import read_csv, read_ref_opt_file

from pysweep.errors import InputError
from pysweep.toolchain.export import export_fmu


def test_export_layout_validates_and_the_reference_is_reproduced(tmp_path):
    r = export_fmu("nondimensional", tmp_path, parameters={"F": 300.0}, inputs={"Fext": 2.0}, stop_time=40.0)
    assert r.directory.relative_to(tmp_path).parts[:5] == ("fmus", "2.0", "cs", "linux64", "pysweep")
    assert validate_test_fmu(str(r.directory)) == []
    opt = read_ref_opt_file(str(r.options))
    assert (opt["StartTime"], opt["StopTime"], opt["RelTol"]) == (0.0, 40.0, 1e-8)
    ref = read_csv(str(r.reference))
    md = read_model_description(str(r.fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert list(ref.dtype.names) == ["time", *outputs]
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(r.fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="check")
    s.instantiate()
    s.setupExperiment(tolerance=opt["RelTol"], startTime=0.0)
    s.setReal([vr["F"]], [300.0])
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.setReal([vr["Fext"]], [2.0])
    rows = [s.getReal([vr[n] for n in outputs])]
    for k in range(len(ref) - 1):
        s.doStep(k * opt["StepSize"], opt["StepSize"])
        rows.append(s.getReal([vr[n] for n in outputs]))
    s.terminate()
    s.freeInstance()
    got = np.array(rows)
    for j, n in enumerate(outputs):
        assert np.max(np.abs(got[:, j] - ref[n])) <= 1e-12 * max(1.0, np.max(np.abs(ref[n]))), n
    assert "F = 300" in r.readme.read_text() and r.inputs.read_text().startswith('"time","Fext"')


def test_export_fmi3_and_bad_requests(tmp_path):
    r = export_fmu("duffing", tmp_path, fmi_version=3, fmi_type="me", stop_time=10.0)
    assert r.directory.relative_to(tmp_path).parts[1:3] == ("3.0", "me")
    assert validate_test_fmu(str(r.directory)) == []
    with pytest.raises(InputError, match="'cs' or 'me'"):
        export_fmu("duffing", tmp_path, fmi_type="hybrid")
    with pytest.raises(InputError, match="not a parameter"):
        export_fmu("duffing", tmp_path, parameters={"nope": 1.0})


def test_export_command(tmp_path, capsys):
    from pysweep.cli import main

    assert main(["export", "--model", "linear", "--out", str(tmp_path), "--stop-time", "5"]) == 0
    out = capsys.readouterr().out.strip()
    assert validate_test_fmu(out) == []


def test_the_reference_runs_fmu_messages_go_to_logging_not_stdout(caplog, capsys):
    """fmpy's default FMU logger prints "[STATUS] message" to stdout; the export's reference run
    sends those lines to the ``pysweep.fmu`` logger instead (and installs no fmpy logger proxy,
    whose process-wide target would dangle)."""
    import logging

    from pysweep.toolchain import export

    def noisy(*args, **kwargs):
        print("[ERROR] fmi2DoStep: step failed")
        print("[OK] an info line")
        return "result"

    real = export.fmpy.simulate_fmu
    export.fmpy.simulate_fmu = noisy
    try:
        with caplog.at_level(logging.INFO, logger="pysweep.fmu"):
            assert export._simulate_logged("x.fmu") == "result"
    finally:
        export.fmpy.simulate_fmu = real
    assert capsys.readouterr().out == ""
    levels = [(r.levelno, r.getMessage()) for r in caplog.records if r.name == "pysweep.fmu"]
    assert levels == [(logging.WARNING, "export reference run: [ERROR] fmi2DoStep: step failed"),
                      (logging.INFO, "export reference run: [OK] an info line")]
