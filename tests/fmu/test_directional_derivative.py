"""fmi2GetDirectionalDerivative (declared: providesDirectionalDerivative="true"): d(der(x))/d(x)
against the analytic Jacobians of the Duffing and Lorenz oracles and against finite differences of
fmi2GetDerivatives computed here; a request outside what is supported is a clear fmi2Error that
leaves the instance usable."""
import ctypes

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave


def _values(md):
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def _model(path, tmp_path, name="me"):
    md = read_model_description(str(path))
    m = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    m.instantiate()
    m.setupExperiment(startTime=0.0)
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.enterContinuousTimeMode()
    return md, m


def _set_states(m, x):
    m.setContinuousStates((ctypes.c_double * len(x))(*x), len(x))


def _derivatives(m, n):
    dx = (ctypes.c_double * n)()
    m.getDerivatives(dx, n)
    return np.array(dx)


def _jacobian(m, n, x, t=0.7):
    m.setTime(t)
    _set_states(m, x)
    unknowns = list(range(n, 2 * n))
    return np.column_stack([m.getDirectionalDerivative(unknowns, [j], [1.0]) for j in range(n)])


def test_duffing_matches_the_analytic_jacobian(fmus, tmp_path):
    md, m = _model(fmus["duffing"], tmp_path)
    p = _values(md)
    for x, v in [(0.3, -0.2), (1.7, 0.4), (-2.5, 3.0)]:
        jac = _jacobian(m, 2, [x, v])
        exact = np.array([[0.0, 1.0], [-1.0 - 3.0 * p["gamma"] * x**2, -2.0 * p["zeta"]]])
        err = np.max(np.abs(jac - exact)) / np.max(np.abs(exact))
        print(f"duffing at x={x}: relative error {err:.1e}")
        assert err < 1e-8


def test_lorenz_matches_the_analytic_jacobian_for_a_combined_seed(fmus, tmp_path):
    md, m = _model(fmus["lorenz"], tmp_path)
    p = _values(md)
    x, y, z = 1.3, -2.1, 20.5
    exact = np.array([[-p["sigma"], p["sigma"], 0.0], [p["rho"] - z, -1.0, -x], [y, x, -p["beta"]]])
    m.setTime(0.0)
    _set_states(m, [x, y, z])
    seed = np.array([0.5, -1.0, 2.0])
    got = np.array(m.getDirectionalDerivative([3, 4, 5], [0, 1, 2], list(seed)))
    err = np.max(np.abs(got - exact @ seed)) / np.max(np.abs(exact @ seed))
    print(f"lorenz J*v: relative error {err:.1e}")
    assert err < 1e-8


def test_nvai_matches_finite_differences_of_the_derivatives(fmus, tmp_path):
    """Second method: central differences of fmi2GetDerivatives with a step of 1e-5 (error ~1e-10)."""
    md, m = _model(fmus["nondimensional"], tmp_path)
    n = len(md.derivatives)
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-0.5, 0.5, n)
    jac = _jacobian(m, n, x0)
    fd = np.empty((n, n))
    for j in range(n):
        h = 1e-5 * max(1.0, abs(x0[j]))
        cols = []
        for sign in (1, -1):
            x = x0.copy()
            x[j] += sign * h
            _set_states(m, list(x))
            cols.append(_derivatives(m, n))
        fd[:, j] = (cols[0] - cols[1]) / (2 * h)
    err = np.max(np.abs(jac - fd)) / np.max(np.abs(fd))
    print(f"NVAI Jacobian vs finite differences: relative error {err:.1e}")
    assert err < 1e-7


def test_request_with_respect_to_a_parameter_is_refused_and_the_instance_stays_usable(fmus, tmp_path):
    md = read_model_description(str(fmus["duffing"]))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmus["duffing"]), str(tmp_path / "cs")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    s.instantiate()
    s.setupExperiment(tolerance=1e-8, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    zeta = next(v.valueReference for v in md.modelVariables if v.name == "zeta")
    with pytest.raises(FMICallException) as info:
        s.getDirectionalDerivative([2], [zeta], [1.0])
    assert info.value.status == 3  # fmi2Error
    with pytest.raises(FMICallException):
        s.getDirectionalDerivative([0], [0], [1.0])  # d(state)/d(state): not a supported unknown
    # not in the error state: the simulation continues
    s.doStep(0.0, 0.1)
    assert np.all(np.isfinite(s.getReal([0, 1])))
    s.terminate()
    s.freeInstance()
