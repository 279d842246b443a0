"""The compiled Model Exchange loop (``pysweep.fmi.me_native``) against its reference path, scipy's
DOP853 driven from Python (``PYSWEEP_NO_NATIVE=1``), on three FMUs: pysweep's FMI 2.0 NVAI FMU,
the hand-written foreign FMI 2.0 Van der Pol FMU and pysweep's FMI 3.0 NVAI FMU.

The oracle is the reference path itself: the loop repeats scipy's algorithm, so the two take the
same steps (the right-hand-side counts differ by exactly the evaluations the loop saves) and agree
to rounding; sweeps agree to 1e-9 in amplitude with identical Lyapunov classes.
"""
from __future__ import annotations

import ctypes
import math
import re

import numpy as np
import pytest
from scipy.integrate import DOP853

from pysweep.errors import FMICallError
from pysweep.fmi.integrate import MEIntegrator
from pysweep.fmi.me_native import WORK_ROWS, NativeMEIntegrator, native_me_available
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import lyapunov_spectrum
from pysweep.timedomain.sweep import bifurcation

pytestmark = pytest.mark.skipif(not native_me_available(), reason="no C compiler: the compiled loop is not built")

OMEGA = 1.6903
T = 2 * math.pi / OMEGA
NVAI = {"F": 120.0, "Omega": OMEGA}


def both_paths(monkeypatch, run):
    """run() once on the compiled loop and once on the reference path (its clones included)."""
    monkeypatch.delenv("PYSWEEP_NO_NATIVE", raising=False)
    fast = run()
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    try:
        ref = run()
    finally:
        monkeypatch.delenv("PYSWEEP_NO_NATIVE")
    return fast, ref


@pytest.fixture(params=["nvai-fmi2", "vanderpol-fmi2", "nvai-fmi3"])
def case(request, fmus, vdp_fmu, nvai_fmi3):
    """(FMU, parameters, period) of each FMU."""
    return {"nvai-fmi2": (fmus["nondimensional"], NVAI, T), "vanderpol-fmi2": (vdp_fmu, {}, 1.0),
            "nvai-fmi3": (nvai_fmi3, NVAI, T)}[request.param]


def test_advance_and_record_take_the_reference_steps(case, monkeypatch):
    fmu, parameters, period = case

    def run():
        with FMUSystem(fmu, interface="model-exchange", parameters=parameters) as s:
            s.advance_to(5 * period, max_step=period)
            out = np.empty((48, 2 * s.n_states))
            s.record(s.t + period * np.arange(1, 49) / 16, out)
            return out, s.state, s.t, s.n_steps, s._ode.h, s._ode.n_rhs, s.settings

    fast, ref = both_paths(monkeypatch, run)
    scale = np.max(np.abs(ref[0]), axis=0)
    assert np.max(np.abs(fast[0] - ref[0]) / scale) < 1e-12
    assert np.array_equal(fast[1], fast[0][-1, : len(fast[1])]) and fast[2:4] == ref[2:4]
    assert fast[4] == pytest.approx(ref[4], rel=1e-6)  # the step-size memory (a power of the error norm)
    # the same steps: the loop saves one evaluation per recorded point but the first (the
    # reference evaluates f(t_k, x_k) for the sample and again as the next advance's first stage)
    assert ref[5] - fast[5] == 48 - 1
    assert "compiled" in fast[6]["integrator"] and fast[6]["integrator_reason"] == "no events: the compiled DOP853 loop"
    assert fast[6]["integrator"] != ref[6]["integrator"] and "PYSWEEP_NO_NATIVE" in ref[6]["integrator_reason"]


def test_no_native_selects_the_reference_path(fmus, monkeypatch):
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    with FMUSystem(fmus["nondimensional"], interface="model-exchange") as s:
        assert type(s._ode.fast) is MEIntegrator and s._ode.record is None
        assert s.settings["integrator"] == "pysweep DOP853 (scipy), rtol = atol = tolerance"
    monkeypatch.delenv("PYSWEEP_NO_NATIVE")
    with FMUSystem(fmus["nondimensional"], interface="model-exchange") as s:
        assert type(s._ode.fast) is NativeMEIntegrator and s._ode.record is not None


def test_sweep_with_lyapunov_classes_equals_the_reference(fmus, monkeypatch):
    """A forward sweep with twin-run spectra (the ensembles of clones run the compiled advances):
    amplitudes to 1e-9, the same stroboscopic periods, transient lengths and classes."""
    def run():
        with FMUSystem(fmus["nondimensional"], interface="model-exchange", parameters={"Omega": OMEGA}) as s:
            return bifurcation(s, [60.0, 250.0], "F", direction="forward", n_transient=100, n_periods=20,
                               lyapunov={"method": "twin", "n_periods": 100, "max_periods": 100,  # not lengthened
                                         "n_exponents": 2})["forward"]

    fast, ref = both_paths(monkeypatch, run)
    assert np.max(np.abs(fast.amplitude - ref.amplitude)) < 1e-9
    assert np.array_equal(fast.period, ref.period) and np.array_equal(fast.transient_periods, ref.transient_periods)
    assert list(fast.lyapunov_class) == list(ref.lyapunov_class)
    assert np.max(np.abs(fast.exponents - ref.exponents)) < 1e-6
    assert "compiled" in fast.settings["integrator"] and "compiled" not in ref.settings["integrator"]


def test_fmi3_sweep_equals_the_reference(nvai_fmi3, monkeypatch):
    def run():
        with FMUSystem(nvai_fmi3, interface="model-exchange", parameters={"Omega": OMEGA}) as s:
            return bifurcation(s, [60.0, 180.0], "F", direction="forward", n_transient=100, n_periods=20)["forward"]

    fast, ref = both_paths(monkeypatch, run)
    assert np.max(np.abs(fast.amplitude - ref.amplitude)) < 1e-9 and np.array_equal(fast.period, ref.period)


def test_foreign_fmu_spectrum_equals_the_reference(vdp_fmu, monkeypatch):
    """The autonomous Van der Pol limit cycle: the same exponents and class."""
    def run():
        with FMUSystem(vdp_fmu, interface="model-exchange") as s:
            return lyapunov_spectrum(s, period=1.0, dt=1.0, n_transient=20, n_periods=100)

    fast, ref = both_paths(monkeypatch, run)
    assert np.max(np.abs(fast.exponents - ref.exponents)) < 1e-8
    assert fast.classification == ref.classification == "periodic"


def test_a_failed_run_fails_as_on_the_reference_path(fmus, monkeypatch):
    """The step budget exceeded inside a record: the same error, time, state and step count."""
    monkeypatch.setattr("pysweep.fmi.integrate.MAX_STEPS", 50)
    monkeypatch.setattr("pysweep.fmi.me_native.MAX_STEPS", 50)

    def run():
        with FMUSystem(fmus["nondimensional"], interface="model-exchange", parameters=NVAI) as s:
            out = np.full((3, 12), -1.0)
            with pytest.raises(FMICallError) as err:
                s.record([T, 2 * T, 30 * T], out)
            return err.value, s.t, s.state, s.n_steps, out

    fast, ref = both_paths(monkeypatch, run)
    assert fast[0].function == ref[0].function == "DOP853"
    assert "maximum number of steps (50) exceeded" in fast[0].message
    numbers = re.compile(r"[-+]?\d+\.\d+(e[-+]?\d+)?")
    assert numbers.sub("#", fast[0].message) == numbers.sub("#", ref[0].message)
    assert fast[1] == ref[1] == 2 * T and fast[3] == ref[3] == 2
    assert np.allclose(fast[2], ref[2], rtol=1e-12, atol=1e-12) and np.allclose(fast[4], ref[4], rtol=1e-12)
    assert np.all(fast[4][2] == -1.0)  # the failed point is not written


def _rhs(s):
    return lambda t, x: s._ode.rhs(t, x)


def test_dense_output_equals_scipys(fmus):
    """One DOP853 step and its 7th-order interpolant in C against scipy's ``Dop853DenseOutput``."""
    with FMUSystem(fmus["nondimensional"], interface="model-exchange", parameters=NVAI) as s:
        s.advance_to(3 * T)
        integ, t0, y0 = s._ode.fast, s.t, s.state
        h = (t0 + 0.2) - t0  # so that t0 + h is scipy's end point exactly
        n = s.n_states
        K = np.zeros((WORK_ROWS, n))
        y1, tmp, F = np.zeros(n), np.zeros(n), np.zeros(7 * n)
        loop, m, c = integ.loop, ctypes.byref(integ._model), ctypes.byref(integ._ctl)
        assert loop["step"](m, c, t0, y0.ctypes.data, h, K.ctypes.data, y1.ctypes.data, tmp.ctypes.data) == 0
        ts = t0 + h * np.array([0.0, 0.1, 0.37, 0.5, 0.93, 1.0])
        dense = np.zeros((len(ts), n))
        assert loop["dense"](m, c, t0, y0.ctypes.data, y1.ctypes.data, h, K.ctypes.data, ts.ctypes.data, len(ts),
                             dense.ctypes.data, F.ctypes.data, tmp.ctypes.data) == 0
        solver = DOP853(_rhs(s), t0, y0, t0 + h, first_step=h, rtol=1e3, atol=1e3)
        solver.step()
        assert solver.t == t0 + h
        ref = solver.dense_output()(ts).T
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(y1 - solver.y)) / scale < 1e-14
    assert np.max(np.abs(dense - ref)) / scale < 1e-14
    assert np.max(np.abs(dense[-1] - y1)) / scale < 1e-14


def test_two_units_run_in_one_loop(fmus):
    """The loop's units (the seam of composed systems): two instances of the same FMU and state side
    by side take the single instance's steps and give its state twice."""
    kw = dict(interface="model-exchange", parameters=NVAI)
    with FMUSystem(fmus["nondimensional"], **kw) as a, FMUSystem(fmus["nondimensional"], **kw) as b:
        single = a._ode.fast
        x0 = a._x.copy()
        x1 = single.advance(x0, 0.0, 4 * T)
        pair = NativeMEIntegrator(a._inst, a.tolerance, instances=[a._inst, b._inst])
        x2 = pair.advance(np.concatenate([x0, x0]), 0.0, 4 * T)
        f2 = pair.rhs(4 * T, x2)
        f1 = single.rhs(4 * T, x1)
    assert pair.n == 12 and pair._ctl.n_steps == single._ctl.n_steps
    assert np.allclose(x2[:6], x1, rtol=1e-13, atol=1e-13) and np.allclose(x2[6:], x1, rtol=1e-13, atol=1e-13)
    assert np.allclose(f2, np.concatenate([f1, f1]), rtol=1e-12, atol=1e-12)
