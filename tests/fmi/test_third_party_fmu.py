"""The time-domain layer on an FMU that is not ours: a co-simulation FMU made by PythonFMU (a
different exporter, no ModelStructure derivatives, states as outputs with exact start values,
an exact-propagation doStep). Oracle: the analytic damped oscillator."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import lyapunov_spectrum
from tests.oracles import linear_free_response

ZETA, W = 0.1, 2.0


@pytest.fixture(scope="module")
def third_party_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("pythonfmu")
    src = Path(__file__).parent.parent / "data" / "ThirdPartyOscillator.py"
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


def test_a_sweep_of_a_foreign_fmu_that_lists_no_derivatives(third_party_fmu):
    """``sweep`` on an FMU without declared derivatives (it used to fail at every point with
    "diverged (non-finite state)"): the velocity comes from differences of the samples. Oracle:
    the analytic free response — stroboscopic points exactly, extrema to the differences' error."""
    from pysweep.timedomain.sweep import sweep

    T, zetas = 2 * np.pi / 1.9, [0.05, 0.1]
    for n_transient, rtol in ((0, 0.0), (3, 0.0), (300, 1e-9)):  # none, all 3 periods, settled early
        with FMUSystem(third_party_fmu, state_names=["x", "v"]) as s:
            r = sweep(s, zetas, "zeta", period=T, n_transient=n_transient, transient_rtol=rtol, n_periods=5,
                      samples_per_period=32, initial_state=[0.3, -0.2])
        assert r.success, r.message
        start = np.array([0.3, -0.2])
        for i, zeta in enumerate(zetas):
            t0 = r.transient_periods[i] * T  # the recorded periods follow the transient
            assert n_transient == 0 or r.transient_periods[i] > 0
            t = t0 + np.linspace(0, 5 * T, 200001)
            x = linear_free_response(t, 1.0, 2 * zeta * W, W**2, *start)
            k = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
            n = int(r.n_maxima[i, 0])
            scale = np.max(np.abs(x))
            assert n == len(k) and np.max(np.abs(r.maxima[i, 0, :n] - x[k])) <= 1e-4 * scale + 1e-300
            kT = t0 + np.arange(1, 6) * T
            exact = linear_free_response(kT, 1.0, 2 * zeta * W, W**2, *start)
            assert np.max(np.abs(r.poincare[i][:, 0] - exact)) <= 1e-12 * max(scale, 1e-300)
            start = r.final_state[i]  # the next point starts where this one ended


def test_unknown_state_name_lists_what_can_be_set(third_party_fmu):
    from pysweep.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="x"):
        FMUSystem(third_party_fmu, state_names=["q"])


# --- FMI 3.0 Model Exchange FMUs of another exporter (CasADi), driven by pysweep's DOP853 -------

@pytest.fixture(scope="module")
def casadi_fmus(tmp_path_factory):
    from tests.casadi_fmus import nvai_fmu, van_der_pol_fmu

    d = tmp_path_factory.mktemp("casadi")
    return {"vdp": van_der_pol_fmu(d / "vdp"), "nvai": nvai_fmu(d / "nvai")}


def test_van_der_pol_limit_cycle_through_model_exchange(casadi_fmus):
    """Autonomous Van der Pol, μ = 1: the limit cycle's spectrum is (0, −1.0599) (the trivial
    exponent of the flow and the cycle's Floquet exponent); the class is "periodic"."""
    with FMUSystem(casadi_fmus["vdp"]) as s:
        assert s.fmi_version.startswith("3") and s.interface == "model-exchange"
        assert "DOP853" in s.interface_reason
        r = lyapunov_spectrum(s, period=1.0, dt=1.0, n_transient=50, n_periods=1000)
    lam = r.state_exponents
    print("Van der Pol exponents", lam, "spread", r.spread, "time", r.wall_time)
    assert abs(lam[0]) < 2e-3 and abs(lam[1] + 1.0599) < 3e-3
    assert r.classification == "periodic"
    assert r.settings["interface"] == "model-exchange" and "interface_reason" in r.settings


def test_fmi3_sweep_equals_fmi2_sweep(casadi_fmus, fmus):
    """The same model as an FMI 3.0 ME FMU (CasADi) and as our FMI 2.0 FMU (co-simulation): the
    sweeps agree to the integrators' tolerance; the periods are the same."""
    from pysweep.timedomain.sweep import sweep

    grid = np.array([0.0, 100.0, 250.0])
    out = {}
    for name, path in (("fmi3", casadi_fmus["nvai"]), ("fmi2", fmus["nondimensional"])):
        # CasADi's FMU describes no variable: its forcing is named (ours declares it)
        with FMUSystem(path, tolerance=1e-10, forcing_frequency="Omega", forcing_amplitude="F") as s:
            out[name] = sweep(s, grid, omega=1.6903, n_transient=60, n_periods=10)
            assert out[name].success
    a, b = out["fmi3"], out["fmi2"]
    err = np.max(np.abs(a.amplitude - b.amplitude) / np.maximum(np.abs(b.amplitude), 1e-12))
    print("FMI 3 vs FMI 2 amplitude rel. difference", err, "periods", a.period, b.period)
    assert err < 1e-6
    np.testing.assert_array_equal(a.period, b.period)
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=1e-6, atol=1e-6 * np.abs(b.final_state).max())
    assert a.settings["fmi_version"].startswith("3") and a.settings["interface"] == "model-exchange"


def test_fmi3_lyapunov_spectrum_equals_fmi2(casadi_fmus, fmus):
    spectra = {}
    for name, path in (("fmi3", casadi_fmus["nvai"]), ("fmi2", fmus["nondimensional"])):
        with FMUSystem(path, parameters={"F": 100.0, "Omega": 1.6903}, forcing_frequency="Omega") as s:
            r = lyapunov_spectrum(s, n_transient=100, n_periods=100)
            spectra[name] = r
    a, b = spectra["fmi3"], spectra["fmi2"]
    print("FMI 3", np.round(a.exponents, 6), "\nFMI 2", np.round(b.exponents, 6))
    np.testing.assert_allclose(a.exponents, b.exponents, atol=1e-4)
    assert a.classification == b.classification == "periodic"


def test_damped_oscillator_is_an_equilibrium_and_lorenz_chaotic(fmus):
    """Autonomous classification: all exponents negative -> equilibrium; Lorenz's flow exponent is
    removed before counting, one positive exponent remains -> chaotic."""
    with FMUSystem(fmus["linear"], parameters=dict(m=1.0, c=0.5, k=4.0, F=0.0)) as s:
        r = lyapunov_spectrum(s, period=0.5, dt=0.5, n_transient=0, n_periods=200)
    assert r.classification == "equilibrium" and np.all(r.state_exponents < -0.2)
    with FMUSystem(fmus["lorenz"]) as s:
        r = lyapunov_spectrum(s, period=0.1, dt=0.1, n_transient=100, n_periods=3000)
    print("Lorenz", r.exponents)
    assert r.classification == "chaotic"
    assert np.all(np.abs(r.exponents - [0.906, 0.0, -14.57]) < [0.05, 0.02, 0.1])


def test_cli_names_the_states_and_the_interface(third_party_fmu, casadi_fmus, capsys):
    """--states for a co-simulation FMU that declares no derivatives; --interface for the rule."""
    import json

    from pysweep.cli import main

    rc = main(["lyapunov", "--fmu", str(third_party_fmu), "--states", "x,v", "--period", "0.5",
               "--approach", "rest", "--n-transient", "0", "--n-periods", "100", "--json", "--no-progress"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["classification"] == "equilibrium"
    rc = main(["lyapunov", "--fmu", str(casadi_fmus["vdp"]), "--interface", "co-simulation", "--period", "1",
               "--approach", "rest", "--n-periods", "10", "--no-progress"])
    assert rc == 2 and "no co-simulation interface" in capsys.readouterr().err


def test_van_der_pol_our_fmu_agrees_with_the_foreign_one(casadi_fmus):
    """Our own FMI 2.0 FMU of the same oscillator (modelica/Oracles/VanDerPol.mo), stepped by its
    own DP5(4) through co-simulation, against CasADi's FMI 3.0 FMU through pysweep's DOP853:
    two exporters, two integrators, one spectrum."""
    from pathlib import Path

    from pysweep.toolchain import build_fmu

    mo = Path(__file__).resolve().parents[2] / "modelica" / "Oracles" / "VanDerPol.mo"
    ours = build_fmu("Oracles.VanDerPol", mo_path=mo).path
    spectra = {}
    for name, path in (("ours", ours), ("casadi", casadi_fmus["vdp"])):
        with FMUSystem(path) as s:
            spectra[name] = lyapunov_spectrum(s, period=1.0, dt=1.0, n_transient=50, n_periods=300)
    a, b = spectra["ours"], spectra["casadi"]
    print("ours", a.state_exponents, a.settings["interface"], "casadi", b.state_exponents, b.settings["interface"])
    assert a.settings["interface"] == "co-simulation" and b.settings["interface"] == "model-exchange"
    np.testing.assert_allclose(a.state_exponents, b.state_exponents, atol=1e-5)
    assert a.classification == b.classification == "periodic"
