"""The analyses run on any implementation of the system interface: a SciPy-integrated Duffing
oscillator written in Python (``duffing_system.py``) gives the answers of the Duffing FMU (the same
equations, ``Oracles.Duffing``) within the integrators' tolerances."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysweep.dynamics import Ensemble, Forced, System
from pysweep.dynamics.ensemble import ensemble_of
from pysweep.dynamics.protocol import BlockEnsemble
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import lyapunov_spectrum
from pysweep.timedomain.periodic import periodic_orbit
from pysweep.timedomain.sweep import bifurcation, run_column, sweep
from tests.dynamics.duffing_system import DuffingSystem

OMEGA = 1.2
T = 2 * math.pi / OMEGA


@pytest.fixture(scope="module")
def pair(fmus):
    fmu = FMUSystem(fmus["duffing"])
    py = DuffingSystem()
    yield fmu, py
    fmu.close()


def test_both_implement_the_protocol(pair):
    fmu, py = pair
    for s in (fmu, py):
        assert isinstance(s, System) and isinstance(s, Forced)
        assert isinstance(ensemble_of(s), Ensemble) and isinstance(ensemble_of(s, 3), Ensemble)
    assert fmu.state_names == py.state_names
    assert set(py.parameter_names) <= set(fmu.parameter_names)
    # the FMU's clones run Benettin's intervals in compiled code (the optional BlockEnsemble); the
    # generic ensemble of a Python system does not, and the analysis runs its own loop
    assert isinstance(ensemble_of(fmu, 3), BlockEnsemble) and not isinstance(ensemble_of(py, 3), BlockEnsemble)


def test_ensembles_give_the_states_of_single_runs(pair):
    _, py = pair
    py.configure({"F": 0.3})
    X = np.array([[0.1, 0.0], [0.0, 0.2], [-0.3, 0.1]])
    for ens in (ensemble_of(py), ensemble_of(py, 3)):
        ens.adopt(py)
        ens.reinit_all(X, 0.0)
        ens.advance_all_to(T)
        single = []
        for x in X:
            py.reinit(x, 0.0)
            py.advance_to(T)
            single.append(py.state)
        np.testing.assert_array_equal(ens.states, np.array(single))


def test_shooting_finds_the_same_orbit(pair):
    out = []
    for s in pair:
        s.configure({"F": 0.3, "Omega": OMEGA})
        s.reinit(None, 0.0)
        s.advance_to(100 * T)
        out.append(periodic_orbit(s, s.state, T))
    a, b = out
    assert a.converged and b.converged and a.stable and b.stable
    np.testing.assert_allclose(a.state, b.state, atol=1e-6)
    np.testing.assert_allclose(np.abs(a.multipliers), np.abs(b.multipliers), atol=1e-5)


def test_sweep_gives_the_same_periods_and_amplitudes(pair):
    F = np.array([0.2, 0.6, 1.0, 1.5])
    res = [sweep(s, F, omega=OMEGA, n_transient=100, n_periods=10) for s in pair]
    a, b = res
    assert a.success and b.success
    np.testing.assert_array_equal(a.period, b.period)
    np.testing.assert_allclose(a.amplitude, b.amplitude, rtol=1e-5)
    np.testing.assert_allclose(a.poincare, b.poincare, atol=1e-5)


def test_lyapunov_spectrum_is_the_same(pair):
    res = []
    for s in pair:
        s.configure({"F": 0.3, "Omega": OMEGA})
        res.append(lyapunov_spectrum(s, n_transient=100, n_periods=200))
    a, b = res
    assert a.success and b.success and a.classification == b.classification == "periodic"
    np.testing.assert_allclose(a.exponents, b.exponents, atol=1e-4)
    assert b.fmu_path is None and a.fmu_path is not None  # provenance: only the FMU has a file


def test_a_chart_column_classifies_alike(pair):
    F = np.array([0.2, 0.8, 1.4])
    cols = []
    for s in pair:
        s.configure({"Omega": OMEGA})
        cols.append(run_column(s, F, OMEGA, lyapunov={"method": "floquet", "n_periods": 100, "n_exponents": 2},
                               n_transient=60, n_periods=10))
    a, b = cols
    for d in ("forward", "backward"):
        assert a[d].lyapunov_class.tolist() == b[d].lyapunov_class.tolist()
        np.testing.assert_allclose(a[d].exponents, b[d].exponents, atol=1e-4)


def test_a_python_system_runs_its_spectra_on_workers_as_in_process():
    F = np.array([0.3, 0.9])
    lyap = {"method": "twin", "n_periods": 40, "n_exponents": 2}
    res = [bifurcation(DuffingSystem(), F, omega=OMEGA, n_transient=40, n_periods=5, lyapunov=lyap, workers=w)
           for w in (1, 2)]
    for d in ("forward", "backward"):
        a, b = res[0][d], res[1][d]
        assert a.success and b.success
        assert a.exponents is not None and np.isfinite(a.exponents).all()
        np.testing.assert_array_equal(a.exponents, b.exponents)
        assert a.lyapunov_class.tolist() == b.lyapunov_class.tolist()


class _Unpicklable(DuffingSystem):
    def clone(self):
        c = _Unpicklable(self.parameters, self.tolerance)
        c.hook = lambda: None  # a lambda does not pickle
        return c


def test_a_system_that_does_not_pickle_is_refused_in_one_line_on_workers():
    with pytest.raises(InputError, match=r"(?s)cannot be sent to worker processes.*workers=1"):
        bifurcation(_Unpicklable(), np.array([0.3, 0.9]), omega=OMEGA, n_transient=20, n_periods=5,
                    lyapunov={"method": "twin", "n_periods": 20, "n_exponents": 2}, workers=2)
