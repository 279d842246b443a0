"""ISO 5349-1 weighting and exposure (pysweep.iso5349), physical scales and exposure maps
(pysweep.exposure), the absorber-free baseline model, and the ``pysweep exposure`` command."""
import math

import numpy as np
import pytest

from pysweep import iso5349
from pysweep.cli import main
from pysweep.errors import InputError, UnknownNameError
from pysweep.exposure import NOMINAL, exposure_map, exposure_point, exposure_section, hbm_forward_path
from pysweep.hbm.frf import solve_periodic
from pysweep.hbm.residual import HBMProblem
from pysweep.modelfunctions import ModelFunctions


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


def test_bad_inputs_are_one_clear_error():
    with pytest.raises(InputError, match="fs"):
        iso5349.wh_sos(1000.0)
    with pytest.raises(InputError, match="settling"):
        iso5349.weighted_rms(np.zeros(100), 20000.0)
    with pytest.raises(InputError, match="negative"):
        iso5349.daily_exposure(3.0, -1)
    with pytest.raises(InputError, match="axis_factor"):
        iso5349.vibration_total_value(3.0, 2.5)
    with pytest.raises(InputError, match="method"):
        exposure_map(F=[10], Omega=[1.6], method="magic")
    with pytest.raises(InputError, match="Omega"):
        exposure_map(F=[10], Omega=[0.0])
    with pytest.raises(UnknownNameError):
        exposure_map(F=[10], Omega=[1.6], parameters={"nonsense": 1.0})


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
    for body in ("hand", "machine"):
        np.testing.assert_allclose(hb.a_hw(body), td.a_hw(body), rtol=1e-3)


def test_a_point_depends_only_on_its_inputs():
    alone = exposure_point(F=120.0, Omega=1.6903, method="hbm")
    grid = exposure_map(F=[40.0, 120.0, 90.0], Omega=[1.5, 1.6903], method="hbm")
    assert alone.method == "hbm" and alone.success
    assert grid.a_hw_hand[1, 1] == pytest.approx(alone.a_hw_hand, rel=1e-8)
    again = exposure_point(F=120.0, Omega=1.6903, method="hbm")
    assert again.a_hw_hand == alone.a_hw_hand


def test_auto_falls_back_to_the_time_domain_past_the_loss_of_stability():
    # Ω = 1.55: the forward path loses stability near F ≈ 199 (stability chart): the HBM part
    # must stop there and the time domain take over, with an a_hw everywhere
    m = exposure_map(F=[100.0, 300.0], Omega=[1.55], n_periods=20)
    assert m.success, m.message
    assert m.method[0, 0] == 0 and m.method[1, 0] == 1
    assert np.all(np.isfinite(m.a_hw_hand)) and np.all(m.a_hw_hand > 0)
    r = hbm_forward_path(ModelFunctions.from_name("nondimensional"), [100.0, 300.0], [1.55])
    assert r["verified"][0, 0] and not r["verified"][1, 0]


def test_cli_exposure_point_and_bad_input(tmp_path, capsys):
    assert main(["exposure", "--F", "80", "--Omega", "1.6903", "--out", str(tmp_path), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"absorber"' in out and '"no-absorber"' in out and (tmp_path / "exposure.nc").exists()
    assert main(["exposure", "--force-N", "3000", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--f-hz" in err and "Traceback" not in err
    assert main(["exposure", "--F", "80", "--hours", "-1", "--out", str(tmp_path)]) == 2


def test_paper_section_with_and_without_the_absorber():
    md, numbers = exposure_section(points=((100.0, 1.6903),), n_periods=20)
    assert "| 100 | 1.6903 |" in md and "EU action value" in md
    p = numbers["points"][0]
    assert p["absorber"]["success"] and p["no_absorber"]["success"]
    assert p["absorber"]["hours_to_action"] == pytest.approx(8 * (2.5 / p["absorber"]["a_hv"]) ** 2)
    assert p["f_hz"] == pytest.approx(1.6903 * NOMINAL.omega1 / (2 * math.pi))
