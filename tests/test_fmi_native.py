"""The compiled recording loop (pysweep.fmi.native) makes the same FMI calls as the Python loop:
bit-identical samples, and the same failure (time reached, message) when the FMU gives up."""
from __future__ import annotations

import numpy as np
import pytest

import pysweep.system as system_module
from pysweep.errors import FMICallError
from pysweep.fmi.native import record_loop
from pysweep.system import FMUSystem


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
