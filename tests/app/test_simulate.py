"""simulate on the FMI access layer: the interface rule, failures as data with the time reached."""
import numpy as np
import pytest

from pysweep.app.simulate import simulate
from pysweep.errors import InputError, UnknownNameError


def test_a_diverging_run_is_a_failure_with_the_time_reached(fmus):
    r = simulate(fmus["nondimensional"], stop_time=200.0, parameters={"zeta1": -5.0})
    print(r.message)
    assert not r.success and r.status == 1
    assert 0 < r.settings["t_reached"] < 200 and r.time[-1] == r.settings["t_reached"]
    assert "maximum number of steps" in r.message and f"{r.time[-1]:.6g}" in r.message
    assert all(len(v) == len(r.time) and np.all(np.isfinite(v)) for v in r.values.values())
    r = simulate(fmus["nondimensional"], stop_time=200.0, parameters={"F": 1e300})
    assert not r.success and len(r.time) <= 2


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_a_failed_instance_is_freed_without_an_illegal_terminate(fmus, caplog, interface):
    # FMI: after Error only Reset or FreeInstance are allowed; the glue logs any other call as illegal
    with caplog.at_level("INFO", logger="pysweep.fmi"):
        r = simulate(fmus["nondimensional"], stop_time=10.0, parameters={"F": 1e308}, interface=interface)
    assert not r.success and "not finite" in r.message
    assert "not finite" in caplog.text and "illegal call" not in caplog.text, caplog.text


def test_both_interfaces_agree_and_say_which_ran(fmus):
    kw = dict(stop_time=30.0, output_interval=0.1, tolerance=1e-10, parameters={"F": 100.0, "Omega": 1.6903})
    cs = simulate(fmus["nondimensional"], **kw)
    me = simulate(fmus["nondimensional"], **kw, interface="model-exchange")
    legacy = simulate(fmus["nondimensional"], **kw, fmi_type="ModelExchange")
    assert cs.settings["interface"] == "co-simulation" and me.settings["interface"] == "model-exchange"
    np.testing.assert_array_equal(me.values["xa"], legacy.values["xa"])
    peak = np.max(np.abs(cs.values["xa"]))
    assert np.max(np.abs(cs.values["xa"] - me.values["xa"])) < 1e-7 * peak
    np.testing.assert_allclose(cs.time, np.linspace(0, 30, 301), rtol=0, atol=1e-12)


def test_bad_input_is_refused(fmus):
    with pytest.raises(InputError, match="finite"):
        simulate(fmus["linear"], stop_time=float("inf"))
    with pytest.raises(InputError, match="interface"):
        simulate(fmus["linear"], stop_time=1.0, interface="both")
    with pytest.raises(UnknownNameError):
        simulate(fmus["linear"], stop_time=1.0, output=["nope"])
    with pytest.raises(InputError, match="no FMU file"):
        simulate(fmus["linear"].parent / "missing.fmu", stop_time=1.0)
