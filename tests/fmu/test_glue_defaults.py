"""The FMU's own defaults equal its declarations: without a tolerance from the importer it
integrates at the DefaultExperiment tolerance of modelDescription.xml."""
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def _run(path, tmp_path, name, tolerance):
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(tolerance=tolerance, startTime=0.0)  # None: toleranceDefined = fmi2False
    s.enterInitializationMode()
    s.exitInitializationMode()
    n = len(md.derivatives)
    out, t = [], 0.0
    for _ in range(50):
        s.doStep(t, 0.5)
        t += 0.5
        out.append(s.getReal(list(range(n))))
    s.terminate()
    s.freeInstance()
    return np.array(out)


@pytest.mark.parametrize("name", ["nondimensional", "duffing"])
def test_default_tolerance_is_the_declared_default_experiment_tolerance(fmus, tmp_path, name):
    declared = float(read_model_description(str(fmus[name])).defaultExperiment.tolerance)
    default = _run(fmus[name], tmp_path, "a", None)
    explicit = _run(fmus[name], tmp_path, "b", declared)
    assert np.array_equal(default, explicit)
    # and it is not some other tolerance: a 100x looser one gives another trajectory
    assert not np.array_equal(default, _run(fmus[name], tmp_path, "c", 100 * declared))
