"""The calibrated uncertainty of Lyapunov exponents and the decision rule (issue 22, section 3).

Oracles: the Lorenz spectrum of the literature (Viswanath, "Symbolic dynamics and periodic orbits
of the Lorenz attractor", Nonlinearity 16 (2003); and his 1998 thesis: λ1 = 0.9056, λ3 = −14.5723
at σ = 10, ρ = 28, β = 8/3; λ2 = 0 exactly, the flow direction), the analytic exponents of the
damped linear oscillator (eigenvalue real parts), the exact Floquet exponents of a periodic orbit
found by shooting, λ1 = 0 on a torus, and for chaos the long-run average of the variational
equations (40 000 periods) against which independent segments are scored (coverage).
The Van der Pol oracle (0, −1.059377) is in tests/fmi/test_foreign_fmu.py.
"""
from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from pysweep.charts.lyapunov_chart import CODES, FLAG_MEANINGS, FLAG_VALUES, ChartResult, class_code
from pysweep.cli import main
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.results import Status
from pysweep.timedomain.classes import coverage_factor, decide, possible_classes, undecided_between
from pysweep.timedomain.lyapunov import default_d0, floquet_spectrum, lyapunov_spectrum, spectrum_from_logs
from pysweep.timedomain.periodic import periodic_orbit
from pysweep.timedomain.sweep import sweep
from pysweep.timedomain.variational import variational_spectrum

OMEGA = 1.6903
VISWANATH = np.array([0.9056, 0.0, -14.5723])


# ------------------------------------------------------------------------------ the rule
def test_the_decision_rule_names_every_class_an_interval_allows():
    tol = 2e-3
    assert decide([0.0003, -0.1], [5e-4, 1e-3], tol) == "quasi-periodic"
    assert decide([0.0025, -0.1], [0.0014, 1e-3], tol) == "undecided (quasi-periodic or chaotic)"  # issue 22's point
    assert decide([-0.0019, -0.1], [2e-4, 1e-3], tol) == "undecided (periodic or quasi-periodic)"
    assert decide([0.0, -0.1], [0.01, 1e-3], tol) == "undecided (periodic, quasi-periodic or chaotic)"
    assert decide([0.05, 0.0021, -0.1], [1e-3, 1e-3, 0], tol) == "undecided (chaotic or hyperchaotic)"
    assert decide([0.05, 0.0021, -0.1], [1e-3, 1e-3, 0], tol, hyperchaos=False) == "chaotic"
    # a touching interval reaches both sides (a tie is never a decision)
    assert decide([0.001], [0.001], tol) == "undecided (quasi-periodic or chaotic)"
    # exact values (U = 0) follow the point rule
    assert decide([tol], [0.0], tol) == "quasi-periodic" and decide([-tol * 1.0001], [0.0], tol) == "periodic"
    # autonomous: the exponent nearest 0 is the flow direction; all below -tol may be an equilibrium
    assert decide([1e-4, -1.06], [6e-4, 8e-4], tol, autonomous=True) == "periodic"
    assert decide([0.003, -1.06], [0.008, 0.007], tol, autonomous=True) == "undecided (equilibrium or periodic)"
    assert decide([-0.5, -1.0], [0.01, 0.01], tol, autonomous=True) == "equilibrium"
    assert possible_classes([np.nan], [0.0], tol) == ("periodic", "quasi-periodic", "chaotic")
    assert undecided_between("undecided (periodic, quasi-periodic or chaotic)") == ("periodic", "quasi-periodic",
                                                                                    "chaotic")
    assert abs(coverage_factor(10) - 2.2622) < 1e-4 and coverage_factor(1) == np.inf


def test_the_statistical_part_is_batch_means_with_students_factor():
    rng = np.random.default_rng(1)
    logs = 0.01 + 0.05 * rng.standard_normal((1000, 1))
    r = spectrum_from_logs(logs, 1.0, 10, 2e-3, forced=False, status="ok", message="", final_state=np.zeros(1),
                           n_steps=0, n_reinits=0, t_wall=0.0, settings={})
    b = logs.reshape(10, 100).mean(axis=1)
    assert np.isclose(r.uncertainty_parts["statistical"][0], 2.2622 * b.std(ddof=1) / np.sqrt(10), rtol=1e-4)
    assert np.isclose(r.uncertainty[0], r.uncertainty_parts["statistical"][0] + r.uncertainty_parts["window"][0])
    # a bounded oscillation (a cycle the window does not end on): the window part is the error
    t = np.arange(1, 1001)
    cum = -0.5 * t + 0.3 * np.sin(0.77 * t)
    logs = np.diff(np.concatenate([[0.0], cum]))[:, None]
    r = spectrum_from_logs(logs, 1.0, 10, 2e-3, forced=False, status="ok", message="", final_state=np.zeros(1),
                           n_steps=0, n_reinits=0, t_wall=0.0, settings={})
    err = abs(r.state_exponents[0] + 0.5)
    assert err <= r.uncertainty_parts["window"][0] * 1.01 and err <= r.uncertainty[0]


def test_the_twin_separation_follows_the_tolerance():
    assert default_d0(1e-8) == 1e-6 and default_d0(1e-10) == 1e-8 and default_d0(1e-3) == 1e-4
    assert default_d0(1e-14) == 1e-9 and default_d0(None) == 1e-6


# ------------------------------------------------------------------------------ calibration
def test_lorenz_within_its_uncertainty(fmus):
    """Viswanath's λ1 = 0.9056, λ3 = −14.5723 (λ2 = 0) within the stated uncertainty (1000 time
    units, renormalised every 0.1); the parts are those of the twin runs, all included."""
    with FMUSystem(fmus["lorenz"]) as s:
        r = lyapunov_spectrum(s, period=0.1, n_transient=100, n_periods=10000)
    err = np.abs(r.exponents - VISWANATH)
    print("Lorenz", r.exponents, "U", r.uncertainty, "|err|", err, {k: v.max() for k, v in r.uncertainty_parts.items()})
    assert set(r.uncertainty_parts) == {"statistical", "window", "d0", "tolerance"}
    assert np.all(err <= r.uncertainty) and np.all(r.uncertainty < 0.03)
    assert r.classification == "chaotic" and r.status == 0


def test_an_unresolved_exponent_has_no_finite_uncertainty(fmus):
    """Renormalised every time unit, Lorenz's λ3 separation contracts by e^-14.6 ≈ 5e-7 per interval,
    below 100·d0: the twins' second-order error outgrows it, λ3 (−13.6 instead of −14.57) is not
    resolved and its uncertainty is infinite."""
    with FMUSystem(fmus["lorenz"]) as s:
        r = lyapunov_spectrum(s, period=1.0, n_transient=10, n_periods=1000, max_periods=1000)
    print("Lorenz dt = 1:", r.exponents, r.uncertainty)
    assert np.isinf(r.uncertainty[2]) and np.all(np.isfinite(r.uncertainty[:2]))
    assert r.uncertainty_parts["resolution"][2] == np.inf


@pytest.mark.parametrize("c, expected", [(5.0, [-1.0, -4.0]), (0.2, [-0.1, -0.1])])
def test_linear_oscillator_twin_and_floquet_within_their_uncertainty(fmus, c, expected):
    s = FMUSystem(fmus["linear"], parameters=dict(m=1.0, c=c, k=4.0, F=1.0, omega=1.5))
    r = lyapunov_spectrum(s, n_transient=0, n_periods=100, dt=0.5)
    o = periodic_orbit(s, np.zeros(2), 2 * np.pi / 1.5)
    f = floquet_spectrum(o)
    s.close()
    print(c, r.state_exponents, r.uncertainty, f.state_exponents, f.uncertainty)
    assert np.all(np.abs(r.state_exponents - expected) <= r.uncertainty[1:])
    assert np.all(np.abs(f.state_exponents - expected) <= f.uncertainty[1:])  # μ2 = 5e-8 at c = 5: U2 large
    assert r.classification == f.classification == "periodic"


def _forward_to(system, F_end, n_points):
    r = sweep(system, np.linspace(0, F_end, n_points), omega=OMEGA, n_transient=300, n_periods=1)
    system.set_parameters(F=F_end, Omega=OMEGA)
    return r.transient_state[-1]


def test_nvai_periodic_point_twin_runs_cover_the_floquet_exponents(fmus):
    """F = 100 (a stable period-1 orbit): the twin-run exponents lie within their uncertainty of the
    exact Floquet exponents of the orbit found by shooting (two computations of the same numbers)."""
    with FMUSystem(fmus["nondimensional"]) as s:
        x = _forward_to(s, 100.0, 11)
        r = lyapunov_spectrum(s, state=x, omega=OMEGA, n_transient=0, n_periods=1000)
        o = periodic_orbit(s, x, 2 * np.pi / OMEGA)
    f = floquet_spectrum(o)
    err = np.abs(r.state_exponents - f.state_exponents)
    print("F = 100 twin", r.state_exponents, "U", r.uncertainty, "Floquet", f.state_exponents, "|err|", err)
    assert o.stable and r.classification == f.classification == "periodic"
    assert np.all(err <= r.uncertainty[r.phase_index + 1:] + f.uncertainty[f.phase_index + 1:])


@pytest.mark.parametrize("F", [250.0, 300.0])
def test_nvai_torus_lambda1_zero_within_its_uncertainty(fmus, F):
    """F = 250 and 300 at Ω = 1.6903 are tori (the paper's Fig. 4-6; 40 000-period variational
    averages: λ1 ≈ 1e-5): λ1 = 0 within the stated uncertainty, class quasi-periodic after the
    lengthening (the 1000 periods asked for are not enough at F = 250)."""
    with FMUSystem(fmus["nondimensional"]) as s:
        x = _forward_to(s, F, int(F / 10) + 1)
        r = lyapunov_spectrum(s, state=x, omega=OMEGA, n_transient=0, n_periods=1000, n_exponents=2)
    lam1, u1 = r.state_exponents[0], r.uncertainty[r.phase_index + 1 if r.phase_index == 0 else 0]
    print(f"F = {F}: λ1 {lam1:.3g} ± {u1:.2g} after {r.settings['n_periods_averaged']} periods: {r.classification}")
    assert abs(lam1) <= u1 and r.classification == "quasi-periodic"


def test_chaotic_segments_cover_the_long_run_value(fmus):
    """F = 7900 (chaotic): 40 segments of 500 periods of one variational run, each with its own
    uncertainty, against the 20 000-period average: about 95 % coverage expected (the statistical
    part's), at least 85 % asserted; the errors scale with the stated uncertainty."""
    from pysweep.timedomain.classes import batch_means, statistical_part, window_part

    with FMUSystem(fmus["nondimensional"]) as s:
        x = _forward_to(s, 7900.0, 80)
        r = variational_spectrum(s, state=x, omega=OMEGA, n_periods=20000, max_periods=20000, n_exponents=2)
    T = 2 * np.pi / OMEGA
    cum = r.history * (T * np.arange(1, r.n_intervals + 1))[:, None]
    logs = np.diff(np.vstack([np.zeros(2), cum]), axis=0)
    truth = logs.sum(axis=0) / (len(logs) * T)
    seg = logs.reshape(40, 500, 2)
    est = seg.sum(axis=1) / (500 * T)
    u = np.array([statistical_part(batch_means(g, T, 10)) + window_part(g, T) for g in seg])
    covered = np.abs(est - truth) <= u
    print("chaotic coverage λ1, λ2:", covered.mean(axis=0), "median |err|/U", np.median(np.abs(est - truth) / u, axis=0))
    assert np.all(covered.mean(axis=0) >= 0.85)
    assert truth[0] > 0.1 and r.classification == "chaotic"


# ------------------------------------------------------------------------------ the points
def test_the_short_run_F250_point_is_not_chaotic(fmus, tmp_path):
    """``pysweep lyapunov --set F=250 --set Omega=1.6903 --n-periods 200`` said "chaotic" (λ1 0.0025 ±
    0.0014 against tol 2e-3): 200 periods leave λ1 ± U across +tol, so the run goes on and decides
    the torus (or stays undecided); never chaotic. With the budget switched off (--max-periods 200)
    it is undecided: exit 1, no class printed."""
    def run(*extra):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(["lyapunov", "--set", "F=250", "--set", "Omega=1.6903", "--n-periods", "200", *extra,
                         "--json", "--no-progress", "--out", str(tmp_path / "l.nc"), "--figure", str(tmp_path / "l.png")])
        return code, json.loads(buf.getvalue())

    code, s = run()
    print("F = 250:", s["classification"], s["exponents"][:2], s["uncertainty"][:2], s["n_periods_averaged"])
    assert s["classification"] != "chaotic" and s["classification"] in ("quasi-periodic",
                                                                        "undecided (quasi-periodic or chaotic)")
    assert code == (0 if s["classification"] == "quasi-periodic" else 1) and s["n_periods_averaged"] > 200
    code, s = run("--max-periods", "200")
    assert code == 1 and s["classification"].startswith("undecided") and not s["converged"]
    assert s["n_periods_averaged"] == 200 and s["status"] == Status.UNCONVERGED
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["lyapunov", "--set", "F=250", "--set", "Omega=1.6903", "--n-periods", "200", "--max-periods", "200",
              "--no-progress", "--out", str(tmp_path / "l.nc"), "--figure", str(tmp_path / "l.png")])
    text = buf.getvalue()
    assert "not converged" in text and "class " not in text.split("not converged")[0]


def test_an_autonomous_system_needs_its_period(fmus):
    with FMUSystem(fmus["lorenz"]) as s:
        with pytest.raises(InputError, match="no sampling period"):
            lyapunov_spectrum(s, n_periods=10)


def test_the_budget_is_checked():
    with pytest.raises(InputError, match="max_periods"):
        from pysweep.timedomain.lyapunov import _check_settings

        _check_settings(1000, 500, 0, 10, None, 1.0, 1e-6, 2e-3)


# ------------------------------------------------------------------------------ charts
def test_chart_codes_and_ranges_of_undecided_cells():
    import xarray as xr

    for name in ("periodic", "quasi-periodic", "chaotic", "hyperchaotic", "failed", "equilibrium"):
        assert CODES[class_code(name)] == {"hyperchaotic": "chaotic", "equilibrium": "periodic"}.get(name, name)
    assert class_code("undecided (quasi-periodic or chaotic)") == 3
    assert class_code("undecided (periodic or quasi-periodic)") == 4
    assert class_code("undecided (periodic, quasi-periodic or chaotic)") == 5
    assert class_code("undecided (chaotic or hyperchaotic)") == 2
    assert class_code("undecided (equilibrium or periodic)") == 0
    codes = np.array([[[0, 1, 3, 4, 5, 2]]] * 2, np.int8)
    ds = xr.Dataset({"classification": (("direction", "Omega", "F"), codes,
                                        {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS})},
                    coords={"direction": ["forward", "backward"], "Omega": [1.5],
                            "F": np.arange(6) * 100.0})
    c = ChartResult(ds, None, 1, 0, 0.0)
    assert c.unsafe("backward").sum() == 3 and c.undecided("backward").sum() == 2
    assert c.unsafe_area_range("backward") == (300.0, 500.0)  # one cell: ΔΩ = 1 (one column) × ΔF = 100
    assert c.onset("backward")[0] == 100.0 and c.onset("backward", undecided=True)[0] == 100.0
    codes[:, :, 1] = 4  # an undecided cell below the first unsafe one: the onset becomes a range
    c = ChartResult(ds.assign(classification=(("direction", "Omega", "F"), codes, ds["classification"].attrs)),
                    None, 1, 0, 0.0)
    assert c.onset("backward")[0] == 200.0 and c.onset("backward", undecided=True)[0] == 100.0
    summary = c.summary()["backward"]
    assert summary["undecided_cells"] == 3 and summary["min_onset_F_lower"] == 100.0


def test_area_and_onset_values_are_ranges_where_cells_are_undecided():
    import xarray as xr

    from pysweep.app.paper_claims import area_value, best_design, onset_value
    from pysweep.app.report.verdict import Value, verdict

    codes = np.array([[[0, 4, 1, 1]]] * 2, np.int8)
    ds = xr.Dataset({"classification": (("direction", "Omega", "F"), codes,
                                        {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS})},
                    coords={"direction": ["forward", "backward"], "Omega": [1.5], "F": [0.0, 10.0, 20.0, 30.0]})
    c = ChartResult(ds, None, 1, 0, 0.0)
    a = area_value(c, "backward")
    assert (a.lo, a.hi) == (20.0, 30.0)
    o = onset_value(None, 20.0, 10.0, 30.0, lower=10.0)
    assert (o.lo, o.hi) == (0.0, 20.0)
    assert verdict([Value(20.0, 30.0), Value(25.0, 25.0)], relation="increasing").outcome == "tie"
    # the secondary criterion (area) with ranges: a tie of areas is a tie, not a pass
    onsets = [Value(10.0, 20.0), Value(10.0, 20.0)]
    assert best_design(onsets, [Value(5.0, 5.0), Value(10.0, 10.0)], ["a", "b"]).outcome == "yes"
    assert best_design(onsets, [Value(5.0, 12.0), Value(10.0, 10.0)], ["a", "b"]).outcome == "tie"
