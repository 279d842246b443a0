"""The time-domain layer on an FMU that is not ours: a co-simulation FMU made by PythonFMU (a
different exporter, no ModelStructure derivatives, states as outputs with exact start values,
an exact-propagation doStep). Oracle: the analytic damped oscillator."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysweep.lyapunov import lyapunov_spectrum
from pysweep.system import FMUSystem
from tests.oracles import linear_free_response

ZETA, W = 0.1, 2.0


@pytest.fixture(scope="module")
def third_party_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("pythonfmu")
    src = Path(__file__).parent / "data" / "ThirdPartyOscillator.py"
    exe = Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(exe), "build", "-f", str(src), "-d", str(out)], check=True, capture_output=True)
    return out / "ThirdPartyOscillator.fmu"


def test_states_are_set_and_advanced_on_a_foreign_fmu(third_party_fmu):
    with FMUSystem(third_party_fmu, state_names=["x", "v"]) as s:
        assert not s.has_derivatives
        s.reinit([0.3, -0.2], 0.0)
        t = np.linspace(0.1, 5, 50)
        buf = np.empty((len(t), 4))
        s.record(t, buf)
    exact = linear_free_response(t, 1.0, 2 * ZETA * W, W**2, 0.3, -0.2)
    assert np.max(np.abs(buf[:, 0] - exact)) < 1e-12
    # the derivative columns are estimated from the samples: dx/dt = v to the difference scheme's error
    assert np.max(np.abs(buf[1:-1, 2] - buf[1:-1, 1])) < 2e-2


def test_lyapunov_exponents_of_a_foreign_fmu(third_party_fmu):
    """Both exponents of x'' + 2ζω x' + ω² x = 0 have real part −ζω; their sum (the trace) is exact."""
    with FMUSystem(third_party_fmu, state_names=["x", "v"]) as s:
        s.reinit()
        r = lyapunov_spectrum(s, period=0.5, dt=0.5, n_transient=0, n_periods=400)
    lam = r.state_exponents
    print("exponents", lam)
    assert abs(lam.sum() - (-2 * ZETA * W)) < 1e-9
    # an autonomous system at rest: every exponent negative, no flow direction -> "equilibrium"
    assert np.all(np.abs(lam - (-ZETA * W)) < 1e-2) and r.classification == "equilibrium"


def test_unknown_state_name_lists_what_can_be_set(third_party_fmu):
    from pysweep.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="x"):
        FMUSystem(third_party_fmu, state_names=["q"])
