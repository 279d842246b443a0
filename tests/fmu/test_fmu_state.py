"""FMU state save/restore and serialisation: continuing a run and restarting from a saved state
give bit-identical results."""
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def _slave(path, tmp_path, name):
    md = read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(tolerance=1e-8, startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return md, slave


def _run(slave, t, n, h, vrs):
    out = []
    for _ in range(n):
        slave.doStep(t, h)
        t += h
        out.append(slave.getReal(vrs))
    return t, np.array(out)


def test_get_set_state_continues_identically(fmus, tmp_path):
    md, slave = _slave(fmus["nondimensional"], tmp_path, "a")
    vrs = list(range(6))
    t, _ = _run(slave, 0.0, 50, 0.37, vrs)
    state = slave.getFMUstate()
    _, first = _run(slave, t, 50, 0.37, vrs)
    slave.setFMUstate(state)
    _, second = _run(slave, t, 50, 0.37, vrs)
    assert np.array_equal(first, second)
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()


def test_serialized_state_restores_in_another_instance(fmus, tmp_path):
    md, a = _slave(fmus["nondimensional"], tmp_path, "a")
    _, b = _slave(fmus["nondimensional"], tmp_path, "b")
    vrs = list(range(6))
    t, _ = _run(a, 0.0, 40, 0.5, vrs)
    blob = a.serializeFMUstate(a.getFMUstate())
    _, cont = _run(a, t, 40, 0.5, vrs)
    b.setFMUstate(b.deSerializeFMUstate(blob))
    _, restored = _run(b, t, 40, 0.5, vrs)
    assert np.array_equal(cont, restored)


def test_variable_communication_steps_stay_within_tolerance(fmus, tmp_path):
    """Mixed communication steps (0.03 / 0.07) land on the same states as steps of 0.1, to the
    integration tolerance (the integrator keeps its step size across doStep calls)."""
    _, a = _slave(fmus["duffing"], tmp_path, "a")
    _, even = _run(a, 0.0, 100, 0.1, [0, 1])
    _, b = _slave(fmus["duffing"], tmp_path, "b")
    t, mixed = 0.0, []
    for _ in range(100):
        for h in (0.03, 0.07):
            b.doStep(t, h)
            t += h
        mixed.append(b.getReal([0, 1]))
    diff = np.max(np.abs(np.array(mixed) - even))
    print(f"mixed vs even steps: max difference {diff:.1e}")
    assert 0 < diff < 1e-6


def test_split_run_equals_single_run(fmus, tmp_path):
    """A run split in two (the second half in another instance, from the serialized state of the
    first) equals the single run bit for bit."""
    md, a = _slave(fmus["duffing"], tmp_path, "a")
    _, single = _run(a, 0.0, 100, 0.1, [0, 1])
    _, b = _slave(fmus["duffing"], tmp_path, "b")
    t_half, half = _run(b, 0.0, 50, 0.1, [0, 1])
    blob = b.serializeFMUstate(b.getFMUstate())
    _, c = _slave(fmus["duffing"], tmp_path, "c")
    c.setFMUstate(c.deSerializeFMUstate(blob))
    _, rest = _run(c, t_half, 50, 0.1, [0, 1])
    assert np.array_equal(np.vstack([half, rest]), single)


def test_another_models_state_is_refused_and_changes_nothing(fmus, tmp_path):
    """Issue 9: the Duffing FMU's state given to the NVAI FMU (in memory and serialized) is an
    fmi2Error, not a heap overflow; the NVAI instance then continues exactly as without it."""
    from fmpy.fmi1 import FMICallException

    _, duff = _slave(fmus["duffing"], tmp_path, "d")
    _, nvai = _slave(fmus["nondimensional"], tmp_path, "n")
    _, ref = _slave(fmus["nondimensional"], tmp_path, "r")
    vrs = list(range(6))
    _run(duff, 0.0, 5, 0.1, [0, 1])
    foreign = duff.getFMUstate()
    blob = duff.serializeFMUstate(foreign)
    for call in (lambda: nvai.setFMUstate(foreign), lambda: nvai.serializeFMUstate(foreign),
                 lambda: nvai.deSerializeFMUstate(blob), lambda: nvai.freeFMUstate(foreign)):
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3
    _, after = _run(nvai, 0.0, 20, 0.37, vrs)
    _, expected = _run(ref, 0.0, 20, 0.37, vrs)
    assert np.array_equal(after, expected)
    duff.freeFMUstate(foreign)  # still the Duffing FMU's own state
