"""The compiled recording loop (pysweep.fmi.native) makes the same FMI calls as the Python loop:
bit-identical samples, and the same failure (time reached, message) when the FMU gives up."""
from __future__ import annotations

import numpy as np
import pytest

import pysweep.fmi.system as system_module
from pysweep.errors import FMICallError
from pysweep.fmi.native import record_loop
from pysweep.fmi.system import FMUSystem
from pysweep.results import Status


def _record(fmu, parameters, times, native: bool, monkeypatch):
    if not native:
        monkeypatch.setattr(system_module, "record_loop", lambda: None)
    with FMUSystem(fmu, parameters=parameters) as s:
        s.reinit(np.array([0.1, 0, 0, 0, 0, 0]), 0.0)
        out = np.zeros((len(times), 2 * s.n_states))
        err = None
        try:
            s.record(times, out)
        except FMICallError as exc:
            err = str(exc)
        t = s.t
    monkeypatch.undo()
    return out, t, err


def test_native_loop_is_available_here():
    assert record_loop() is not None  # gcc is on every machine of this project


@pytest.mark.parametrize("parameters", [{"F": 300.0, "Omega": 1.6903}, {"zeta1": -5.0, "F": 300.0}])
def test_native_and_python_loops_are_bit_identical(fmus, parameters, monkeypatch):
    times = np.linspace(0.05, 60.0, 1200)
    a, ta, ea = _record(fmus["nondimensional"], parameters, times, True, monkeypatch)
    b, tb, eb = _record(fmus["nondimensional"], parameters, times, False, monkeypatch)
    assert np.array_equal(a, b) and ta == tb and ea == eb
    if parameters.get("zeta1", 0) < 0:
        assert ea is not None and ta < times[-1]  # the diverging run fails at the same point


# -- the compiled twin-run (Benettin) loop: the same FMI calls per interval, QR by Gram–Schmidt -----
def _spectrum(fmu, parameters, native: bool, monkeypatch, n_exponents=2, n_periods=300, n_transient=200):
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    if not native:
        monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    with FMUSystem(fmu, parameters=parameters) as s:
        s.reinit(None, 0.0)
        s.advance_to(n_transient * 2 * np.pi / parameters.get("Omega", 1.6903), max_step=1000.0)
        x = s.state
        res = lyapunov_spectrum(s, state=x, n_transient=0, n_periods=n_periods, max_periods=n_periods,
                                n_exponents=n_exponents)  # not lengthened: the two loops over the same intervals
    monkeypatch.delenv("PYSWEEP_NO_NATIVE", raising=False)
    return res


def test_twin_loop_is_available_here():
    from pysweep.fmi.native import twin_loop

    assert twin_loop() is not None


# F = 300 is a torus; 300 periods leave its λ1 ± U across both thresholds (decided at ~2000 periods)
@pytest.mark.parametrize("F, cls", [(100.0, "periodic"), (300.0, "undecided (periodic, quasi-periodic or chaotic)")])
@pytest.mark.parametrize("n_exponents", [2, None])
def test_twin_loop_equals_the_python_loop(fmus, F, cls, n_exponents, monkeypatch):
    p = {"F": F, "Omega": 1.6903}
    a = _spectrum(fmus["nondimensional"], p, True, monkeypatch, n_exponents)
    b = _spectrum(fmus["nondimensional"], p, False, monkeypatch, n_exponents)
    assert a.classification == b.classification == cls
    # the same integration, QR by Gram–Schmidt instead of Householder: equal to rounding, far inside
    # the convergence spread (~1e-4 here)
    assert np.max(np.abs(a.exponents - b.exponents)) < 1e-9
    assert np.max(np.abs(a.history - b.history)) < 1e-9
    assert (a.n_steps, a.n_reinits, a.n_intervals, a.status) == (b.n_steps, b.n_reinits, b.n_intervals, b.status)


def test_twin_loop_on_a_chaotic_point_agrees_within_the_spread(fmus, monkeypatch):
    p = {"F": 7900.0, "Omega": 1.6903}
    a = _spectrum(fmus["nondimensional"], p, True, monkeypatch, None, 500)
    b = _spectrum(fmus["nondimensional"], p, False, monkeypatch, None, 500)
    assert a.classification == b.classification == "chaotic"
    assert np.all(np.abs(a.exponents - b.exponents) <= np.maximum(a.spread, b.spread) + 1e-12)


def test_twin_loop_failure_is_the_python_loop_failure(fmus, monkeypatch):
    # negative damping: the runs grow until the FMU's solver gives up; the compiled loop hands the
    # failing interval to the Python loop, so the status, message and intervals done are the same
    p = {"F": 300.0, "Omega": 1.6903, "zeta1": -0.5}
    a = _spectrum(fmus["nondimensional"], p, True, monkeypatch, 2, 3000, n_transient=1)
    b = _spectrum(fmus["nondimensional"], p, False, monkeypatch, 2, 3000, n_transient=1)
    assert not a.success and a.status == b.status == Status.FAILED
    assert a.message == b.message and a.n_intervals == b.n_intervals
    assert a.n_steps == b.n_steps and a.n_reinits == b.n_reinits


def test_twin_loop_leaves_the_instances_usable(fmus):
    from pysweep.timedomain.lyapunov import TwinRuns, lyapunov_spectrum

    with FMUSystem(fmus["nondimensional"], parameters={"F": 100.0, "Omega": 1.6903}) as s:
        twins = TwinRuns(s, n_twins=2)
        first = lyapunov_spectrum(twins, state=s.default_state, n_transient=50, n_periods=100, n_exponents=2)
        again = lyapunov_spectrum(twins, state=s.default_state, n_transient=50, n_periods=100, n_exponents=2)
        fresh = lyapunov_spectrum(s, state=s.default_state, n_transient=50, n_periods=100, n_exponents=2)
        twins.close()
    assert np.array_equal(first.exponents, again.exponents) and np.array_equal(first.exponents, fresh.exponents)


@pytest.mark.parametrize("F", [100.0, 180.0])
def test_shooting_runs_from_compiled_code_are_bit_identical(fmus, F, monkeypatch):
    from pysweep.timedomain.periodic import periodic_orbit

    def orbit(native):
        if not native:
            monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
        with FMUSystem(fmus["nondimensional"], parameters={"F": F, "Omega": 1.6903}) as s:
            s.reinit(None, 0.0)
            s.advance_to(100 * 2 * np.pi / 1.6903, max_step=1000.0)
            o = periodic_orbit(s, s.state, 2 * np.pi / 1.6903)
            counts = (s.n_steps, s.n_reinits, s.t)
        monkeypatch.delenv("PYSWEEP_NO_NATIVE", raising=False)
        return o, counts

    (a, ca), (b, cb) = orbit(True), orbit(False)
    assert a.converged and b.converged
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.multipliers, b.multipliers)
    assert (a.iterations, a.residual, a.n_runs) == (b.iterations, b.residual, b.n_runs) and ca == cb


def test_shooting_runs_failure_is_the_python_failure(fmus, monkeypatch):
    def attempt(native):
        if not native:
            monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
        with FMUSystem(fmus["nondimensional"], parameters={"F": 300.0, "zeta1": -5.0}) as s:
            X = np.array([[0.0] * 6, [0.1, 0, 0, 0, 0, 0], [0.0] * 6])
            try:
                runs = s.ensemble()  # runs one after another on this instance
                runs.reinit_all(X, 0.0)
                runs.advance_all_to(500.0)
                err = None
            except FMICallError as exc:
                err = str(exc)
            counts = (s.n_steps, s.n_reinits)
        monkeypatch.delenv("PYSWEEP_NO_NATIVE", raising=False)
        return err, counts

    (ea, ca), (eb, cb) = attempt(True), attempt(False)
    assert ea is not None and ea == eb and ca == cb
