"""Twin-run Lyapunov spectra against independent oracles: Lorenz (literature), the damped linear
oscillator (analytic eigenvalues), the HIM-HAS-NVAI regimes of Fig. 6, and a variational-equation
spectrum of the spec's equations computed here with SciPy."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import TwinRuns, classify, lyapunov_spectrum
from pysweep.timedomain.sweep import sweep
from tests.oracles import NOMINAL, nvai_jacobian, nvai_rhs

OMEGA = 1.6903


def test_lorenz_spectrum(fmus):
    """Literature values (Sprott 2003; Wolf et al. 1985): 0.9056, 0, -14.5723; the sum is exactly
    -(sigma + 1 + beta) = -13.6667. Tolerances: 0.02, 0.01, 0.05 after 1000 time units."""
    s = FMUSystem(fmus["lorenz"])
    r = lyapunov_spectrum(s, period=0.1, dt=0.1, n_transient=100, n_periods=10000)
    print("Lorenz exponents", r.exponents, "spread", r.spread, "time", r.wall_time)
    assert r.phase_index is None and r.exponents.size == 3
    err = np.abs(r.exponents - [0.9056, 0.0, -14.5723])
    assert np.all(err < [0.02, 0.01, 0.05]), r.exponents
    assert abs(r.exponents.sum() + (10 + 1 + 8 / 3)) < 1e-3
    assert r.classification == "chaotic"
    s.close()


@pytest.mark.parametrize("c, expected", [(5.0, [-1.0, -4.0]), (0.2, [-0.1, -0.1])])
def test_linear_oscillator_exponents_are_eigenvalue_real_parts(fmus, c, expected):
    """x'' + c x' + 4 x = F cos(1.5 t): eigenvalues (-c ± sqrt(c^2 - 16))/2; their real parts
    are the exponents; the forcing phase adds exactly 0."""
    s = FMUSystem(fmus["linear"], parameters=dict(m=1.0, c=c, k=4.0, F=1.0, omega=1.5))
    r = lyapunov_spectrum(s, n_transient=0, n_periods=100, dt=0.5)
    print("linear", c, r.exponents)
    assert r.exponents[0] == 0.0 and r.phase_index == 0
    np.testing.assert_allclose(r.state_exponents, expected, atol=2e-3)
    assert r.classification == "periodic"
    s.close()


def _forward_to(system, F_end, n_points):
    """State after a forward sweep from rest up to F_end (state after the last transient); the
    system is then set to F_end (the sweep leaves the caller's parameters as it found them)."""
    before = dict(system.parameters)
    r = sweep(system, np.linspace(0, F_end, n_points), omega=OMEGA, n_transient=300, n_periods=1)
    assert r.success and system.parameters == before
    system.set_parameters(F=F_end, Omega=OMEGA)
    return r.transient_state[-1]


@pytest.mark.parametrize("F, n_points, expected", [(100.0, 11, "periodic"), (300.0, 31, "quasi-periodic"),
                                                   (7900.0, 80, "chaotic")])
def test_nvai_regimes_of_fig6(fmus, F, n_points, expected):
    s = FMUSystem(fmus["nondimensional"])
    x = _forward_to(s, F, n_points)
    r = lyapunov_spectrum(s, state=x, omega=OMEGA, n_transient=0, n_periods=1000)
    print(f"NVAI F={F}: exponents {np.round(r.exponents, 5)} spread {np.round(r.spread, 5)} "
          f"class {r.classification} time {r.wall_time:.2f}s")
    assert r.classification == expected
    assert r.exponents[r.phase_index] == 0.0 and r.exponents.size == 7
    lam = r.state_exponents
    if expected == "periodic":
        assert lam[0] < -0.05
        # on a periodic orbit the spectrum is the Floquet exponents ln|mu_i| / T: shooting and
        # twin runs are two different computations of the same six numbers
        from pysweep.timedomain.periodic import periodic_orbit

        o = periodic_orbit(s, x, 2 * np.pi / OMEGA)
        floquet = np.sort(np.log(np.abs(o.multipliers)) / (2 * np.pi / OMEGA))[::-1]
        print("Floquet exponents", np.round(floquet, 5))
        assert o.converged and o.stable
        np.testing.assert_allclose(lam, floquet, atol=3e-4)
    elif expected == "quasi-periodic":  # two zero exponents of the autonomous form
        assert abs(lam[0]) < 1e-3 and lam[1] < -0.01
        assert np.sum(np.abs(r.exponents) < 1e-3) == 2
    else:
        assert lam[0] > 0.05
    s.close()


# ---------------------------------------------------------------- variational reference
def _variational_spectrum(x0, p, n_periods):
    T = 2 * np.pi / p["Omega"]

    def rhs(t, z):
        y, Y = z[:6], z[6:].reshape(6, 6)
        return np.concatenate([nvai_rhs(t, y, p), (nvai_jacobian(t, y, p) @ Y).ravel()])

    y, Q, logs = np.asarray(x0, float), np.eye(6), np.zeros(6)
    for k in range(n_periods):
        sol = solve_ivp(rhs, (k * T, (k + 1) * T), np.concatenate([y, Q.ravel()]), method="DOP853",
                        rtol=1e-11, atol=1e-11)
        y, Y = sol.y[:6, -1], sol.y[6:, -1].reshape(6, 6)
        Q, R = np.linalg.qr(Y)
        sg = np.sign(np.diag(R))
        Q, logs = Q * sg, logs + np.log(np.abs(np.diag(R)))
    return np.sort(logs / (n_periods * T))[::-1]


@pytest.mark.parametrize("F", [100.0, 300.0])
def test_twin_runs_agree_with_variational_equations(fmus, F):
    """Same start state, same 150 periods, QR every period: the finite-time spectra agree."""
    s = FMUSystem(fmus["nondimensional"])
    x = _forward_to(s, F, int(F / 10) + 1)
    r = lyapunov_spectrum(s, state=x, omega=OMEGA, n_transient=0, n_periods=150, max_periods=150)  # not lengthened
    ref = _variational_spectrum(x, dict(NOMINAL, F=F, Omega=OMEGA), 150)
    print(f"F={F} twin {np.round(r.state_exponents, 6)}\n      var  {np.round(ref, 6)}")
    # measured agreement ~2e-6 (F = 300: largest 0.001694 both)
    np.testing.assert_allclose(r.state_exponents[:3], ref[:3], atol=2e-5)
    np.testing.assert_allclose(r.state_exponents, ref, atol=1e-4)
    s.close()


def test_classify_rule_and_bad_input(fmus):
    assert classify([0.01, -0.1], tol=2e-3) == "chaotic"
    assert classify([-0.01, -0.1], tol=2e-3) == "periodic"
    assert classify([0.001, -0.1], tol=2e-3) == "quasi-periodic"
    s = FMUSystem(fmus["linear"])
    with pytest.raises(InputError, match="n_periods"):
        lyapunov_spectrum(s, n_periods=-3)
    with pytest.raises(InputError, match="positive"):
        lyapunov_spectrum(s, n_periods=10, d0=0.0)
    tw = TwinRuns(s)
    assert len(tw.twins) == 2
    s.close()


def test_twin_runs_instantiate_their_clones_on_first_use_only(fmus):
    """A sweep makes a TwinRuns whether or not a point needs twin runs (most points of a chart have
    Floquet spectra): the clones are made when first used, then kept; the spectrum is the same as
    with clones made at once."""
    s = FMUSystem(fmus["linear"])
    tw = TwinRuns(s, n_twins=2)
    assert tw._ensemble is None and tw.n_steps == 0 and tw.n_reinits == 0
    tw.close()  # nothing to close yet
    a = lyapunov_spectrum(tw, n_periods=20, n_transient=5)
    runs = tw.ensemble.members
    assert len(runs) == 3 and tw.base is runs[0] and tw.twins == runs[1:] and tw.n_steps > 0
    b = lyapunov_spectrum(tw, n_periods=20, n_transient=5)
    assert tw.ensemble.members is runs  # kept
    c = lyapunov_spectrum(s, n_periods=20, n_transient=5, n_exponents=2)
    np.testing.assert_array_equal(a.exponents, b.exponents)
    np.testing.assert_array_equal(a.exponents, c.exponents)
    tw.close()
    s.close()


def test_leading_exponents_equal_the_full_spectrum_head(fmus):
    """n_exponents=k gives the k leading exponents of the full spectrum (same twins' algebra on a
    k-column QR), at about (k+1)/(N+1) of the cost."""
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    with FMUSystem(fmus["nondimensional"], parameters={"F": 100.0, "Omega": 1.6903}) as system:
        system.reinit()
        full = lyapunov_spectrum(system, n_transient=200, n_periods=300)
        head = lyapunov_spectrum(system, n_transient=200, n_periods=300, n_exponents=2)
    assert head.exponents.shape == (3,) and full.exponents.shape == (7,)
    print("full", full.exponents, "k=2", head.exponents, "steps", full.n_steps, head.n_steps)
    np.testing.assert_allclose(head.state_exponents, full.state_exponents[:2], atol=2e-4)
    assert head.classification == full.classification == "periodic"
    assert head.n_steps < 0.55 * full.n_steps


def test_n_exponents_out_of_range_is_refused(fmus):
    from pysweep.errors import InputError
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    with FMUSystem(fmus["lorenz"]) as system:
        with pytest.raises(InputError, match="n_exponents"):
            lyapunov_spectrum(system, period=0.1, n_periods=10, n_transient=0, n_exponents=4)


def test_twin_runs_leave_the_callers_system_as_found(fmus):
    with FMUSystem(fmus["nondimensional"], parameters={"F": 100.0}) as s:
        s.reinit()
        s.advance_to(3.0)
        x, t = s.state, s.t
        lyapunov_spectrum(s, omega=1.2, n_transient=2, n_periods=3)
        assert s.parameters == {"F": 100.0} and s.t == t
        np.testing.assert_array_equal(s.state, x)
