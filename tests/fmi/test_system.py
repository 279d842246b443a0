"""The system interface on the oracle FMUs: states, parameters, stepping, snapshots, bad input."""
import zipfile

import numpy as np
import pytest

from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.periodic import StroboscopicMap
from tests.oracles import linear_free_response, reference_solution


@pytest.fixture(scope="module")
def linear(fmus):
    s = FMUSystem(fmus["linear"], parameters=dict(m=1.0, c=0.2, k=4.0, F=0.0))
    yield s
    s.close()


def test_linear_free_response_matches_analytic(linear):
    linear.reinit()  # start values x = 1, v = 0
    assert linear.state_names == ("x", "v")
    np.testing.assert_array_equal(linear.state, [1.0, 0.0])
    for t in (0.5, 1.7, 4.0, 10.0):
        linear.advance_to(t)
        x_ref = linear_free_response(t, 1.0, 0.2, 4.0, 1.0, 0.0)
        assert abs(linear.state[0] - x_ref) < 1e-7, (t, linear.state[0], x_ref)
    assert linear.t == 10.0


def test_set_state_and_time_then_derivatives(linear):
    linear.set_state([2.0, -0.5], t=3.0)
    assert linear.t == 3.0
    xd = linear.state_and_derivative()
    np.testing.assert_array_equal(xd, [2.0, -0.5, -0.5, -0.2 * -0.5 - 4.0 * 2.0])
    assert linear.velocity_index("x") == 1 and linear.velocity_index("v") is None


def test_record_equals_stepwise_advance(linear):
    times = np.linspace(0.1, 2.0, 20)
    linear.reinit([1.0, 0.0], 0.0)
    out = np.empty((20, 4))
    linear.record(times, out)
    linear.reinit([1.0, 0.0], 0.0)
    for k, t in enumerate(times):
        linear.advance_to(t)
        np.testing.assert_array_equal(linear.state, out[k, :2])
    ref = np.array([linear_free_response(t, 1.0, 0.2, 4.0, 1.0, 0.0) for t in times])
    assert np.max(np.abs(out[:, 0] - ref)) < 1e-7


def test_snapshot_restore_is_bit_identical_and_clone_independent(linear):
    linear.reinit([1.0, 0.0], 0.0)
    linear.advance(1.3)
    snap = linear.snapshot()
    linear.advance(2.0)
    a = linear.state
    linear.restore(snap)
    assert linear.t == 1.3
    linear.advance(2.0)
    np.testing.assert_array_equal(a, linear.state)
    twin = linear.clone()
    twin.reinit([5.0, 0.0], 0.0)
    twin.advance(1.0)
    np.testing.assert_array_equal(linear.state, a)  # the base was not touched
    assert twin.state[0] != a[0]
    twin.close()


def test_parameters_by_name_take_effect_at_reinit(linear):
    linear.set_parameters(k=9.0)
    try:
        linear.reinit([1.0, 0.0], 0.0)
        linear.advance_to(2.0)
        ref = linear_free_response(2.0, 1.0, 0.2, 9.0, 1.0, 0.0)
        assert abs(linear.state[0] - ref) < 1e-7
    finally:
        linear.set_parameters(k=4.0)


def test_reinit_sees_every_parameter_change(linear):
    """reinit caches the value-reference/value arrays; a change made through set_parameters or
    straight into the ``parameters`` dict (as TwinRuns does) must reach the FMU."""
    for k, via in ((9.0, "dict"), (4.0, "set"), (2.25, "dict")):
        if via == "dict":
            linear.parameters["k"] = k
        else:
            linear.set_parameters(k=k)
        linear.reinit([1.0, 0.0], 0.0)
        linear.advance_to(2.0)
        assert abs(linear.state[0] - linear_free_response(2.0, 1.0, 0.2, k, 1.0, 0.0)) < 1e-7, k
    linear.set_parameters(k=4.0)


def test_lorenz_trajectory_matches_scipy(fmus):
    s = FMUSystem(fmus["lorenz"], tolerance=1e-10)
    t = np.linspace(0, 2.0, 11)
    out = np.empty((10, 6))
    s.record(t[1:], out)
    ref = reference_solution(lambda t, y, p: np.array([10 * (y[1] - y[0]), y[0] * (28 - y[2]) - y[1],
                                                        y[0] * y[1] - 8 / 3 * y[2]]),
                             np.ones(3), t, {})
    err = np.max(np.abs(out[:, :3] - ref.T[1:]))
    assert err < 1e-6, err
    s.close()


def test_stroboscopic_map_is_periodic_for_forced_linear(fmus):
    s = FMUSystem(fmus["linear"], parameters=dict(c=0.2, k=4.0, F=1.0, omega=1.5))
    P = StroboscopicMap(s, 2 * np.pi / 1.5)
    P.step(300)  # transient decays like exp(-0.1 t): e^-125
    pts = P.orbit(5)
    A = 1.0 / np.hypot(4 - 1.5**2, 0.2 * 1.5)
    phi = np.arctan2(0.2 * 1.5, 4 - 1.5**2)
    np.testing.assert_allclose(pts[:, 0], A * np.cos(-phi), rtol=1e-6)
    s.close()


def test_bad_inputs_give_clear_errors(fmus, tmp_path, linear):
    with pytest.raises(UnknownNameError, match="kk"):
        linear.set_parameters(kk=1.0)
    with pytest.raises(InputError, match="non-finite|not finite"):
        linear.set_parameters(k=float("nan"))
    with pytest.raises(InputError, match="2 states"):
        linear.set_state([1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="no FMU file"):
        FMUSystem(tmp_path / "missing.fmu")
    # an FMU without co-simulation: strip the CoSimulation element
    me_only = tmp_path / "me_only.fmu"
    with zipfile.ZipFile(fmus["linear"]) as zin, zipfile.ZipFile(me_only, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                a = text.index("<CoSimulation")
                b = text.index("</CoSimulation>") + len("</CoSimulation>")
                data = (text[:a] + text[b:]).encode()
            zout.writestr(item, data)
    with pytest.raises(InputError, match="no co-simulation interface"):
        FMUSystem(me_only, interface="co-simulation")
    with pytest.raises(InputError, match="is not co-simulation or model-exchange"):
        FMUSystem(fmus["linear"], interface="cs")
    # ... which the default rule drives through its model-exchange interface instead
    with FMUSystem(me_only) as s:
        assert s.interface == "model-exchange" and "default" in s.interface_reason
