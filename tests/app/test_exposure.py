"""ISO 5349-1 weighting and exposure (pysweep.app.iso5349), physical scales and exposure maps
(pysweep.app.exposure), the absorber-free baseline model, and the ``pysweep exposure`` command."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pysweep.app import iso5349
from pysweep.app.exposure import (
    NOMINAL,
    absorber_effect,
    exposure_map,
    exposure_point,
    exposure_section,
    hbm_forward_path,
)
from pysweep.cli import main
from pysweep.equations.modelfunctions import ModelFunctions
from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.system import FMUSystem
from pysweep.hbm.frf import solve_periodic
from pysweep.hbm.residual import HBMProblem
from pysweep.toolchain import build_fmu
from tests.oracles import NOMINAL as SPEC_PARAMETERS
from tests.oracles import nvai_rhs


@pytest.fixture(scope="module")
def baseline():
    return ModelFunctions.from_name("no-absorber")


def test_wh_matches_iso5349_table_a2():
    # Table A.2 gives 3 significant figures at the exact band centres 10^(n/10) Hz: |W_h| must round
    # to it (half a unit in the last digit: ≤ 0.5 %, far inside ISO 8041's ±1 dB tolerance)
    for n, nominal, factor in iso5349.TABLE_A2:
        w = float(iso5349.weighting_factor(10 ** (n / 10)))
        half_unit = 0.5 * 10 ** (math.floor(math.log10(factor)) - 2)
        assert abs(w - factor) <= half_unit * 1.0001, (nominal, w, factor)
    # the zpk form and the product of the stages are the same filter
    z, p, k = iso5349.wh_zpk()
    f = np.array([3.0, 16.0, 111.0, 900.0])
    s = 2j * np.pi * f
    H = k * np.prod(s[:, None] - z, axis=1) / np.prod(s[:, None] - p, axis=1)
    np.testing.assert_allclose(H, iso5349.wh_response(f), rtol=1e-12)


@pytest.mark.parametrize("f", [8.0, 31.5, 111.4, 400.0])
def test_sine_gives_wh_times_amplitude_over_root2(f):
    A = 7.3
    fs = max(200 * f, 20000.0)  # bilinear warping (πf/fs)²/3 ≤ 8e-5
    n_settle = math.ceil(iso5349.settling_time() * f)
    n = round(fs / f) * (n_settle + 20)
    fs = round(fs / f) * f  # whole samples per period
    t = np.arange(n) / fs
    a_hw = iso5349.weighted_rms(A * np.sin(2 * np.pi * f * t + 0.3), fs, t_settle=n_settle / f)
    assert a_hw == pytest.approx(float(iso5349.weighting_factor(f)) * A / math.sqrt(2), rel=1e-3)


def test_two_tones_add_in_quadrature():
    f1, f2, A1, A2 = 40.0, 250.0, 3.0, 1.5
    fs = 50000.0
    t = np.arange(int(fs * 2.0)) / fs  # 0.5 s settling + 1.5 s = whole periods of both tones
    a = A1 * np.sin(2 * np.pi * f1 * t) + A2 * np.cos(2 * np.pi * f2 * t)
    both = iso5349.weighted_rms(a, fs, t_settle=0.5)
    w1, w2 = iso5349.weighting_factor([f1, f2])
    expected = math.hypot(w1 * A1, w2 * A2) / math.sqrt(2)
    assert both == pytest.approx(expected, rel=1e-3)
    assert iso5349.weighted_rms_harmonics([f1, f2], [0.0, A2], [A1, 0.0]) == pytest.approx(expected, rel=1e-12)


def test_daily_exposure_and_times_to_the_eu_values():
    a_hv = 4.0
    t_action = float(iso5349.time_to_reach(a_hv, iso5349.ACTION_VALUE))
    assert t_action == pytest.approx(8 * (2.5 / 4.0) ** 2)
    assert float(iso5349.daily_exposure(a_hv, t_action)) == pytest.approx(2.5)
    assert float(iso5349.daily_exposure(a_hv, float(iso5349.time_to_reach(a_hv, 5.0)))) == pytest.approx(5.0)
    e = iso5349.Exposure.from_a_hw(2.0, hours=2.0, axis_factor=1.5)
    assert e.a_hv == pytest.approx(3.0) and e.A8 == pytest.approx(1.5)
    assert float(iso5349.time_to_reach(0.0)) == math.inf


def test_times_under_an_hour_are_minutes_or_seconds():
    assert [iso5349.format_duration(h) for h in (8.0, 1.0, 0.5, 1 / 60, 0.000226, math.inf, math.nan)] == \
        ["8 h", "1 h", "30 min", "1 min", "0.814 s", "never", "–"]


def test_bad_inputs_are_one_clear_error():
    with pytest.raises(InputError, match="fs"):
        iso5349.wh_sos(1000.0)
    with pytest.raises(InputError, match="settling"):
        iso5349.weighted_rms(np.zeros(100), 20000.0)
    with pytest.raises(InputError, match="negative"):
        iso5349.daily_exposure(3.0, -1)
    for bad in (1e308, 25.0, math.inf, math.nan):
        with pytest.raises(InputError, match="daily"):
            iso5349.daily_exposure(3.0, bad)
    with pytest.raises(InputError, match="axis_factor"):
        iso5349.vibration_total_value(3.0, 2.5)
    with pytest.raises(InputError, match="method"):
        exposure_map(F=[10], Omega=[1.6], method="magic")
    with pytest.raises(InputError, match="Omega"):
        exposure_map(F=[10], Omega=[0.0])
    with pytest.raises(UnknownNameError):
        exposure_map(F=[10], Omega=[1.6], parameters={"nonsense": 1.0})
    with pytest.raises(InputError, match="axis of the map"):  # was silently dropped: F=3 beside F=[10]
        exposure_map(F=[10], Omega=[1.6], parameters={"F": 3.0})
    with pytest.raises(InputError, match="max_periods"):
        exposure_map(F=[10], Omega=[1.6], n_periods=40, max_periods=20)
    assert math.isnan(float(iso5349.time_to_reach(math.nan)))  # a missing a_hw is not "never"


def test_scales_of_table_1():
    assert NOMINAL.omega1 == pytest.approx(414.16, abs=0.01)
    assert NOMINAL.x0 == pytest.approx(5.72e-5, rel=1e-3)  # Table 1
    assert NOMINAL.acceleration == pytest.approx(9.81)
    P = NOMINAL.force_amplitude(100.0, 1.6903)
    assert float(NOMINAL.F_of(P, NOMINAL.frequency_hz(1.6903))) == pytest.approx(100.0)


def test_no_absorber_model_reproduces_the_linear_two_dof_frf(baseline):
    # nonlinear term off: the H = 1 harmonic balance of a linear system is exact, so it must equal
    # the analytic receptance (K − Ω²M + iΩC)⁻¹ f of the 2-DOF machine + hand-arm system
    z1, z2, z4, kr1, kr3, a2, F = 0.034, 0.13, 0.052, 0.21, 0.014, 1.12, 100.0
    M = np.diag([1.0, 1.0 / a2])
    C = np.array([[2 * z1 + 2 * z2, -2 * z2], [-2 * z2, 2 * z2 + 2 * z4]])
    K = np.array([[1 + kr1, -kr1], [-kr1, kr1 + kr3]])
    prob = HBMProblem(baseline, 1)
    iH, ia = baseline.state_index("xH"), baseline.state_index("xa")
    for Om in (0.3, 0.95, 1.05, 1.6903, 2.5):
        X = np.linalg.solve(K - Om ** 2 * M + 1j * Om * C, np.array([F * Om ** 2, 0.0]))
        p = baseline.parameter_vector({"krnl1": 0.0, "F": F, "Omega": Om})
        sol = solve_periodic(prob, p)
        assert sol.success
        for i, k in ((iH, 0), (ia, 1)):  # F sin(Ωτ) forcing: x = Im(X e^{iΩτ}) = Im X cos + Re X sin
            got = np.array([sol.X[1, i], sol.X[2, i]])
            want = np.array([X[k].imag, X[k].real])
            assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want)), (Om, got, want)


@pytest.mark.parametrize("model", ["nondimensional", "no-absorber"])
def test_hbm_a_hw_equals_time_domain_at_periodic_points(model):
    # Ω = 1.4, F = 150: a strongly distorted orbit (highest-harmonic share 1e-2 for the baseline)
    F, Om = [60.0, 150.0], [1.4, 1.6903]
    hb = exposure_map(model, F=F, Omega=Om, method="hbm")
    td = exposure_map(model, F=F, Omega=Om, method="time-domain", samples_per_period=256, n_transient=300)
    assert hb.success and td.success and hb.periodic.all() and td.periodic.all()
    assert np.all(hb.multiplier < 1)
    for body in ("handle", "hand_arm_mass"):
        np.testing.assert_allclose(hb.a_hw(body), td.a_hw(body), rtol=1e-3)
    assert np.all(td.uncertainty() < 1e-6) and np.all(td.record_periods == 40)  # periodic: no lengthening


def test_a_point_depends_only_on_its_inputs():
    alone = exposure_point(F=120.0, Omega=1.6903, method="hbm")
    grid = exposure_map(F=[40.0, 120.0, 90.0], Omega=[1.5, 1.6903], method="hbm")
    assert alone.method == "hbm" and alone.success
    assert grid.a_hw_handle[1, 1] == pytest.approx(alone.a_hw, rel=1e-8)
    assert grid.a_hw_hand_arm_mass[1, 1] == pytest.approx(alone.a_hw_hand_arm_mass, rel=1e-8)
    again = exposure_point(F=120.0, Omega=1.6903, method="hbm")
    assert again.a_hw == alone.a_hw


def test_auto_falls_back_to_the_time_domain_past_the_loss_of_stability():
    # Ω = 1.55: the forward path loses stability near F ≈ 199 (stability chart): the HBM part
    # must stop there and the time domain take over, with an a_hw everywhere
    m = exposure_map(F=[100.0, 300.0], Omega=[1.55], n_periods=20)
    assert m.success, m.message
    assert m.method[0, 0] == 0 and m.method[1, 0] == 1
    assert np.all(np.isfinite(m.a_hw_handle)) and np.all(m.a_hw_handle > 0)
    r = hbm_forward_path(ModelFunctions.from_name("nondimensional"), [100.0, 300.0], [1.55])
    assert r["verified"][0, 0] and not r["verified"][1, 0]


# --- the handle, against an independent oracle ---------------------------------------------------

W1, W2, W3 = 10 ** 0.8, 10 ** 3.1, 100 / (2 * math.pi)  # Hz: ISO 8041's f1, f2, f3 = f4
Q4 = 0.64


def wh_magnitude(f):
    """|W_h(f)| written out as the magnitudes of ISO 5349-1's stages (not pysweep.app.iso5349's
    complex product): 2nd-order Butterworth high-pass 1/√(1+(f1/f)⁴) and low-pass 1/√(1+(f/f2)⁴),
    and the acceleration-velocity transition √(1+(f/f3)²)/√((1-(f/f4)²)² + (f/(Q4 f4))²)."""
    f = np.asarray(f, float)
    hp = 1 / np.sqrt(1 + (W1 / f) ** 4)
    lp = 1 / np.sqrt(1 + (f / W2) ** 4)
    tr = np.sqrt(1 + (f / W3) ** 2) / np.sqrt((1 - (f / W3) ** 2) ** 2 + (f / (Q4 * W3)) ** 2)
    return hp * lp * tr


def oracle_a_hw(params, n_transient=150, n_periods=16, spp=256):
    """(handle, hand-arm mass) a_hw of the steady orbit from rest: SciPy DOP853 on the equations
    written out in tests/oracles.py, FFT over whole periods, the W_h magnitudes above (Parseval);
    SI through Table 1 (m1 = 1.749 kg, k_HL = 3e5 N/m, g = 9.81: a = g·y'', f = Ω ω1/2π)."""
    Om = params["Omega"]
    T = 2 * math.pi / Om
    t = T * (n_transient + np.arange(n_periods * spp + 1) / spp)
    sol = solve_ivp(lambda tt, y: nvai_rhs(tt, y, params), (0.0, t[-1]), np.zeros(6), method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-11)
    assert sol.success
    y = sol.y
    assert np.max(np.abs(y[:, -1] - y[:, 0])) <= 1e-7 * np.max(np.abs(y)), "the oracle's orbit is not periodic"
    acc = np.array([nvai_rhs(tt, y[:, k], params) for k, tt in enumerate(t[:-1])]) * 9.81
    f0 = Om * math.sqrt(3.0e5 / 1.749) / (2 * math.pi)
    out = []
    for col in (1, 3):  # d vH/dτ, d va/dτ
        X = np.fft.rfft(acc[:, col]) / acc.shape[0]
        k = np.arange(1, X.size - 1)  # no DC (W_h(0) = 0), no Nyquist bin
        out.append(math.sqrt(np.sum(2 * np.abs(X[k]) ** 2 * wh_magnitude(k * f0 / n_periods) ** 2)))
    return out


def test_the_oracle_weighting_matches_the_iso_table():
    for n, _, factor in iso5349.TABLE_A2:
        assert abs(float(wh_magnitude(10 ** (n / 10))) / factor - 1) < 6e-3


NO_ABSORBER = {"zeta3": 0.0, "kr2": 0.0, "krnl2": 0.0}  # the absorber's body decouples


@pytest.mark.parametrize("model,F,Om", [("nondimensional", 100.0, 1.6903), ("no-absorber", 100.0, 1.6903),
                                        ("nondimensional", 60.0, 1.4), ("nondimensional", 40.0, 1.0),
                                        ("no-absorber", 40.0, 1.0)])
def test_handle_a_hw_equals_an_independent_time_domain_fft_weighting(model, F, Om):
    params = dict(SPEC_PARAMETERS, F=F, Omega=Om, **(NO_ABSORBER if model == "no-absorber" else {}))
    handle, hand_arm = oracle_a_hw(params)
    p = exposure_point(model, F=F, Omega=Om)
    assert p.success and p.method == "hbm" and p.periodic
    assert p.a_hw == pytest.approx(handle, rel=1e-3)
    assert p.a_hw_hand_arm_mass == pytest.approx(hand_arm, rel=1e-3)
    assert p.summary()["a_hw"] == p.a_hw and p.exposure.a_hw == p.a_hw  # the headline is the handle


def test_reference_numbers_of_the_review():
    # independent review, F = 100, Ω = 1.6903: handle 469.77 / 458.90 m/s², hand-arm mass 95.06 / 92.86
    with_abs, without = exposure_point(F=100.0, Omega=1.6903), exposure_point("no-absorber", F=100.0, Omega=1.6903)
    assert with_abs.a_hw == pytest.approx(469.77, rel=1e-4) and without.a_hw == pytest.approx(458.90, rel=1e-4)
    assert with_abs.a_hw_hand_arm_mass == pytest.approx(95.06, rel=2e-4)
    assert without.a_hw_hand_arm_mass == pytest.approx(92.86, rel=2e-4)
    assert with_abs.a_hw / with_abs.a_hw_hand_arm_mass == pytest.approx(4.94, abs=0.01)


def test_record_uncertainty_of_known_series():
    rng = np.random.default_rng(7)
    assert iso5349.record_uncertainty(np.full(40, 3.0)) == 0.0  # periodic: identical periods
    # white noise: U = 2 u / (2 m) with u = σ/√n, so the a_hw error |√(mean/m) - 1| ≤ U about 95 % of the time
    m, sd, n = 10.0, 2.0, 400
    hits = [abs(math.sqrt(np.mean(x) / m) - 1) <= iso5349.record_uncertainty(x) for x in rng.normal(m, sd, (400, n))]
    assert 0.9 <= np.mean(hits) <= 0.995
    # a modulation slower than the blocks (one cycle over 1.5 records): the half difference sees it
    k = np.arange(320)
    p = 1.0 + 0.01 * np.sin(2 * np.pi * k / 480 + 0.3)
    truth = 1.0  # the long-time mean square
    assert abs(math.sqrt(np.mean(p) / truth) - 1) <= iso5349.record_uncertainty(p)


def _long_record_a_hw(F, Om, n_periods, spp=128):
    system = FMUSystem(build_fmu("nondimensional").path, parameters={"F": F, "Omega": Om}, tolerance=1e-10)
    try:
        T, f = 2 * math.pi / Om, float(NOMINAL.frequency_hz(Om))
        system.reinit(np.zeros(system.n_states), 0.0)
        system.advance_to(300 * T)
        n_settle = math.ceil(iso5349.settling_time() * f)
        buf = np.empty(((n_settle + n_periods) * spp, 2 * system.n_states))
        system.record(system.t + T * np.arange(1, buf.shape[0] + 1) / spp, buf)
        acc = buf[:, system.n_states + system.state_index("vH")] * 9.81
        return iso5349.weighted_rms(acc, spp * f, t_settle=n_settle / f)
    finally:
        system.close()


def test_non_periodic_a_hw_carries_an_honest_record_uncertainty():
    # F = 300, Ω = 1.6903 with the absorber: a torus. 40 periods are off by ~1.7 % r.m.s.; the
    # record is lengthened until U ≤ 1 %, and the value is within U of a 5000-period record
    p = exposure_point(F=300.0, Omega=1.6903)
    assert p.method == "time-domain" and not p.periodic
    assert 0 < p.a_hw_uncertainty <= 0.01 and p.record_periods > 40
    long = _long_record_a_hw(300.0, 1.6903, 5000)
    assert abs(p.a_hw / long - 1) <= p.a_hw_uncertainty
    short = exposure_point(F=300.0, Omega=1.6903, max_periods=40)  # the budget: no lengthening
    assert short.record_periods == 40 and short.a_hw_uncertainty > 0.01


def test_absorber_effect_in_the_linear_regime():
    # the absorber lowers the handle's a_hw only near its tuning (Ω ≈ 1: 0.72); elsewhere, the
    # paper's Ω range 1.4-2 included, it raises it (~2 % at Ω = 1.6-1.8)
    e = absorber_effect(np.linspace(0.6, 2.2, 81))
    assert e.success and e.linear_deviation < 2e-3
    assert e.best[0] == pytest.approx(1.0, abs=0.03) and e.best[1] == pytest.approx(0.72, abs=0.01)
    (lo, hi), = e.better
    assert 0.8 < lo < 0.9 and 1.25 < hi < 1.4
    k = (e.Omega >= 1.6) & (e.Omega <= 1.8)
    assert np.all((e.ratio[0, k] > 1.015) & (e.ratio[0, k] < 1.03))
    assert "**worse**" in e.statement() and any(a <= 1.4 and b >= 2.0 for a, b in e.worse)
    # the ratio is the handle's with / without, computed independently at one point
    i = int(np.argmin(abs(e.Omega - 1.0)))
    with_abs = exposure_point(F=1.0, Omega=float(e.Omega[i]), method="hbm")
    without = exposure_point("no-absorber", F=1.0, Omega=float(e.Omega[i]), method="hbm")
    assert e.ratio[0, i] == pytest.approx(with_abs.a_hw / without.a_hw, rel=1e-12)


def test_dataset_headline_is_the_handle(tmp_path):
    from pysweep.app.exposure import compare_absorber, comparison_dataset

    maps = compare_absorber(F=[100.0], Omega=[1.6903], method="hbm")
    ds = comparison_dataset(maps)
    assert float(ds["a_hw"].sel(variant="absorber").squeeze()) == pytest.approx(469.78, rel=1e-4)
    assert float(ds["a_hw_hand_arm_mass"].sel(variant="absorber").squeeze()) == pytest.approx(95.07, rel=1e-4)
    assert float(ds["a_hw_ratio"].squeeze()) == pytest.approx(469.78 / 458.92, rel=1e-4)
    assert ds["a_hw"].attrs["units"] == "m s-2" and "handle" in ds["a_hw"].attrs["long_name"]
    assert "not the ISO 5349-1 measuring point" in ds["a_hw_hand_arm_mass"].attrs["long_name"]
    assert ds["hours_to_action"].attrs["units"] == "h"


# --- the command ----------------------------------------------------------------------------------

def test_cli_exposure_point_and_bad_input(tmp_path, capsys):
    out = tmp_path / "e.nc"
    assert main(["exposure", "--set", "F=80", "--set", "Omega=1.6903", "--out", str(out), "--json"]) == 0
    text = capsys.readouterr().out
    assert '"absorber"' in text and '"no-absorber"' in text and '"ratio_with_without"' in text
    assert out.is_file()  # --out names the data file (was: a folder named e.nc)
    assert main(["exposure", "--F", "80", "--out", str(tmp_path / "t.nc")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("absorber: handle a_hw ") and "hand-arm mass a_hw" in lines[0]
    assert "2.5 m/s² in 1.31 s and 5 m/s² in 5.24 s" in lines[0]  # seconds, not 0.000364 h
    assert lines[2].startswith("ratio with/without the absorber (handle a_hw): 1.02")
    bad = tmp_path / "bad"
    for argv, word in ((["--force-N", "3000"], "--f-hz"), (["--hours", "-1"], "negative"),
                       (["--hours", "1e308"], "daily"), (["--F", "80", "--set", "F=3"], "twice"),
                       (["--workers", "0"], "--workers"), (["--scheduler", "xx://1"], "scheduler"),
                       (["--axis-factor", "3"], "axis_factor"), (["--set", "Omega=0"], "Omega")):
        assert main(["exposure", "--out", str(bad / "e.nc")] + argv) == 2, argv
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not bad.exists()
    assert main(["exposure", "--out", str(bad / "e.txt")]) == 2 and not bad.exists()


def test_cli_exposure_draws_no_progress_bar_off_a_terminal(tmp_path, capsys):
    # two time-domain columns: the executor would draw a bar on stderr; stderr is not a terminal here
    assert main(["exposure", "--F", "300", "--Omega", "1.6903,1.7", "--no-baseline", "--out",
                 str(tmp_path / "e.nc")]) == 0
    err = capsys.readouterr().err
    assert "it/s" not in err and "%|" not in err and "columns" not in err, err
    assert (tmp_path / "e.png").is_file()


def test_paper_section_with_and_without_the_absorber():
    md, numbers = exposure_section(points=((100.0, 1.6903),), effect_Omega=np.linspace(0.8, 1.8, 11))
    assert "| 100 | 1.6903 |" in md and "EU action value" in md and "gripping zone" in md
    p = numbers["points"][0]
    assert p["absorber"]["success"] and p["no_absorber"]["success"]
    assert p["absorber"]["a_hw"] == pytest.approx(469.78, rel=1e-4)  # the handle, not the hand-arm mass
    assert p["absorber"]["hours_to_action"] == pytest.approx(8 * (2.5 / p["absorber"]["a_hv"]) ** 2)
    assert p["ratio"] == pytest.approx(p["absorber"]["a_hw"] / p["no_absorber"]["a_hw"])
    assert p["f_hz"] == pytest.approx(1.6903 * NOMINAL.omega1 / (2 * math.pi))
    kinds = [b["kind"] for b in numbers["blocks"]]
    assert kinds == ["para", "table", "para"]
    row = numbers["blocks"][1]["rows"][0]
    assert row[7].endswith(" s") and row[8].endswith(" s")  # 0.855 s and 0.816 s, not hours
    assert "**worse**" in numbers["blocks"][2]["text"] and "ratio with/without" in numbers["blocks"][2]["text"]
