"""A foreign FMU with a crude co-simulation solver: the autonomous Van der Pol oscillator (μ = 1)
as a hand-written FMI 2.0 FMU (``tests/data/vanderpol_fmu/``: Model Exchange + Co-Simulation, the
co-simulation step fixed-step forward Euler, h = 0.01, like the Modelica Reference-FMUs'
VanDerPol). pysweep must pick Model Exchange by default, say why, and get the limit cycle's
spectrum (0, −1.0599) and class "periodic"; through the FMU's own Euler step the answer is
measurably worse.

Oracles: the Floquet exponent of the limit cycle, (1/T)∮ μ(1 − x0²) dt (the trace of the Jacobian
averaged over one period, Liouville), from a SciPy DOP853 solution at rtol = 1e-12; for the
co-simulation route, the exponent sum of the forward-Euler map itself, (1/(n h)) Σ ln|det(I + h J)|
iterated in NumPy (the error there is the exporter's solver, not pysweep's twin runs).
"""
from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from pysweep.cli import main
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import lyapunov_spectrum
from tests.vanderpol_fmu import build_vanderpol_fmu

MU = 1.0
LAMBDA2 = -1.0599  # issue 8's value; the oracle below gives -1.05938 (within its 3e-3)
LAMBDA2_ORACLE = -1.059377  # the oracle's value (test_the_oracle_is_the_literature_value)
TOL0, TOL2 = 2e-3, 3e-3
SPECTRUM = dict(period=1.0, dt=1.0, n_transient=50, n_periods=1000)


def _f(x, mu=MU):
    return np.array([x[1], mu * (1 - x[0] ** 2) * x[1] - x[0]])


@pytest.fixture(scope="module")
def vdp_fmu(tmp_path_factory):
    return build_vanderpol_fmu(tmp_path_factory.mktemp("vanderpol"))


@pytest.fixture(scope="module")
def floquet_oracle():
    """(T, λ₂) of the limit cycle: T between two successive downward crossings of x1 = 0 after 60
    time units of transient, λ₂ the divergence integrated over that period."""
    def rhs(t, y):
        return [y[1], MU * (1 - y[0] ** 2) * y[1] - y[0], MU * (1 - y[0] ** 2)]

    def section(t, y):
        return y[1]
    section.direction = -1.0
    sol = solve_ivp(rhs, (0, 80), [2.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                    events=section, dense_output=True)
    te = sol.t_events[0]
    t_a, t_b = te[te > 60][:2]
    T = t_b - t_a
    return T, (sol.sol(t_b)[2] - sol.sol(t_a)[2]) / T


def test_the_oracle_is_the_literature_value(floquet_oracle):
    T, lam2 = floquet_oracle
    assert abs(T - 6.6632868593) < 1e-8  # period of the μ = 1 limit cycle (Strogatz; Hairer-Wanner)
    # averaged over whole periods the trace gives -1.059377 (the same with Radau over 10 periods);
    # a 100-time-unit average, not whole periods, gives -1.0604: finite averages scatter by ~1e-3
    assert abs(lam2 - (-1.059377)) < 1e-6 and abs(lam2 - LAMBDA2) < 1e-3
    print(f"oracle: T = {T:.10f}, λ2 = {lam2:.6f}")


def test_the_fmu_is_valid_and_foreign(vdp_fmu):
    assert validate_fmu(str(vdp_fmu)) == []
    with FMUSystem(vdp_fmu) as s:
        assert not s.info.is_pysweep and set(s.info.identifiers) == {"co-simulation", "model-exchange"}
        assert s.state_names == ("x0", "x1") and s.derivative_names == ("der(x0)", "der(x1)")
        assert s.parameter_names == ("mu",)
        # the right-hand side the FMU reports is the Van der Pol field
        x = np.array([0.7, -1.3])
        s.reinit(x)
        assert np.allclose(s.state_and_derivative(), np.concatenate([x, _f(x)]), rtol=0, atol=1e-15)
        s.configure({"mu": 2.5})  # the parameter reaches the FMU at the next reinit
        s.reinit(x)
        assert np.allclose(s.state_and_derivative()[2:], _f(x, 2.5), rtol=0, atol=1e-15)


def test_cosimulation_state_snapshots_continue_bit_identically(vdp_fmu):
    """The FMU's get/set/serialize FMU state: a restored run, in the same or a second instance,
    repeats the original steps exactly."""
    with FMUSystem(vdp_fmu, interface="co-simulation") as a, FMUSystem(vdp_fmu, interface="co-simulation") as b:
        a.reinit([1.0, 0.5])
        a.advance(1.0)
        snap = a.snapshot(serialize=True)
        a.advance(2.5)
        first = a.state
        a.restore(snap)
        a.advance(2.5)
        b.restore(snap)
        b.advance(2.5)
        np.testing.assert_array_equal(a.state, first)
        np.testing.assert_array_equal(b.state, first)
        assert a.t == b.t == 3.5


def test_model_exchange_is_the_default_and_gets_the_limit_cycle(vdp_fmu, floquet_oracle):
    """Default interface → model exchange (the FMU's solver is not pysweep's), stated in the
    result's settings; λ = (0 ± 2e-3, −1.0599 ± 3e-3), class "periodic"."""
    with FMUSystem(vdp_fmu) as s:
        assert s.interface == "model-exchange"
        r = lyapunov_spectrum(s, **SPECTRUM)
    lam = r.state_exponents
    print(f"ME exponents {lam}, spread {r.spread}, {r.wall_time:.2f} s")
    assert r.success and r.status == 0
    assert abs(lam[0]) < TOL0 and abs(lam[1] - LAMBDA2) < TOL2
    assert abs(lam[1] - floquet_oracle[1]) < TOL2
    assert r.classification == "periodic"
    assert r.settings["interface"] == "model-exchange"
    assert "not pysweep's own" in r.settings["interface_reason"]
    assert "DOP853" in r.settings["integrator"]


def test_default_equals_explicit_model_exchange(vdp_fmu):
    """The default is exactly the requested ME route (same numbers, bit for bit); only the stated
    reason differs."""
    kw = dict(SPECTRUM, n_periods=100)
    with FMUSystem(vdp_fmu) as a, FMUSystem(vdp_fmu, interface="model-exchange") as b:
        ra, rb = lyapunov_spectrum(a, **kw), lyapunov_spectrum(b, **kw)
    np.testing.assert_array_equal(ra.exponents, rb.exponents)
    assert ra.settings["interface_reason"].startswith("default") and rb.settings["interface_reason"] == "requested"


def _euler_exponent_sum(h=0.01, mu=MU, t_transient=50.0, t_average=3000.0):
    """(1/(n h)) Σ ln|det(I + h J(x_k))| along the forward-Euler map x ← x + h f(x)."""
    x0, x1 = 2.0, 0.0
    for _ in range(int(round(t_transient / h))):
        x0, x1 = x0 + h * x1, x1 + h * (mu * (1 - x0 * x0) * x1 - x0)
    n = int(round(t_average / h))
    acc = 0.0
    for _ in range(n):
        # det(I + hJ) with J = [[0, 1], [-2 mu x0 x1 - 1, mu (1 - x0^2)]]
        acc += np.log(abs(1 + h * mu * (1 - x0 * x0) + h * h * (2 * mu * x0 * x1 + 1)))
        x0, x1 = x0 + h * x1, x1 + h * (mu * (1 - x0 * x0) * x1 - x0)
    return acc / (n * h)


def test_crude_cosimulation_is_measurably_worse(vdp_fmu, floquet_oracle):
    """Through the FMU's forward-Euler doStep the second exponent is off by > 10× the ME
    tolerance; the error is the Euler map's own (its exponent sum agrees with the CS spectrum)."""
    with FMUSystem(vdp_fmu, interface="co-simulation") as s:
        assert s.settings["integrator"] == "the FMU's own (doStep)"
        r = lyapunov_spectrum(s, **dict(SPECTRUM, n_periods=3000))
    lam = r.state_exponents
    euler = _euler_exponent_sum()
    print(f"CS exponents {lam}, spread {r.spread}; Euler-map exponent sum {euler:.5f}; "
          f"oracle λ2 {floquet_oracle[1]:.5f}")
    assert r.success
    assert abs(lam[1] - floquet_oracle[1]) > 10 * TOL2
    assert abs(lam.sum() - euler) < 1e-3
    assert abs(euler - floquet_oracle[1]) > 10 * TOL2


def _cli_json(argv, tmp_path):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv + ["--json", "--no-progress", "--out", str(tmp_path / "l.nc"),
                            "--figure", str(tmp_path / "l.png")])
    return code, json.loads(buf.getvalue())


def test_cli_lyapunov_on_the_unforced_fmu(vdp_fmu, tmp_path):
    """``pysweep lyapunov --fmu PATH``: an autonomous FMU without ``--period`` is never labelled: one
    line naming the rule and the fix, exit 2, nothing on stdout and nothing written (it used to run
    with a sampling period of 0.1, unconverged, and print "periodic" with exit 0). With --period 1
    the spectrum meets the tolerances and the oracle lies within the stated uncertainty."""
    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["lyapunov", "--fmu", str(vdp_fmu), "--interface", "model-exchange", "--json", "--no-progress",
                     "--out", str(tmp_path / "l.nc"), "--figure", str(tmp_path / "l.png")])
    print("no period:", err.getvalue().strip())
    assert code == 2 and out.getvalue() == "" and "periodic" not in err.getvalue()
    assert "--period" in err.getvalue() and len(err.getvalue().strip().splitlines()) == 1
    assert not (tmp_path / "l.nc").exists() and not (tmp_path / "l.png").exists()
    code, s = _cli_json(["lyapunov", "--fmu", str(vdp_fmu), "--period", "1", "--n-transient", "50"], tmp_path)
    print("CLI --period 1:", s["exponents"], s["uncertainty"], s["status"])
    assert code == 0 and s["status"] == 0 and s["classification"] == "periodic" and s["converged"]
    assert abs(s["exponents"][0]) < TOL0 and abs(s["exponents"][1] - LAMBDA2) < TOL2
    assert abs(s["exponents"][1] - LAMBDA2_ORACLE) <= s["uncertainty"][1]
    assert s["interface"] == "model-exchange" and s["interface_reason"].startswith("default")


def test_the_uncertainty_covers_the_error_and_is_below_1e3(vdp_fmu, floquet_oracle):
    """Issue 22: Van der Pol's λ2 lies within its stated uncertainty, and that uncertainty is ≤ 1e-3
    (4000 sampling periods of 1 time unit through ME); both exponents' errors (the flow direction's
    0 and λ2 against the Floquet oracle) are within U, over several averaging lengths and periods.
    The default d0 (100 × tolerance = 1e-6) and 1e-8 give the same λ2 here to 1e-6 (the d0 part)."""
    truth = np.array([0.0, floquet_oracle[1]])
    rows = []
    with FMUSystem(vdp_fmu) as s:
        for period, n in ((1.0, 4000), (1.0, 1000), (0.5, 2000), (2.0, 1000)):
            r = lyapunov_spectrum(s, period=period, n_transient=50, n_periods=n)
            err = np.abs(r.state_exponents - truth)
            rows.append((period, n, r.state_exponents, r.uncertainty, err))
            print(f"period {period} n {n}: λ {r.state_exponents} U {r.uncertainty} |err| {err} "
                  f"parts {({k: v.round(8).tolist() for k, v in r.uncertainty_parts.items()})}")
            assert r.classification == "periodic" and r.status == 0
            assert np.all(err <= r.uncertainty), (period, n)
            assert r.settings["d0"] == 1e-6 and r.uncertainty_parts["d0"][1] < 1e-5
    assert rows[0][3][1] <= 1e-3  # the bound, at 4000 periods


