"""Continuation sweeps on the HIM-HAS-NVAI FMU: continuity, hand-off, independent reference,
bad input, interruption."""
import json

import numpy as np
import pytest
import xarray as xr

from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.system import FMUSystem
from pysweep.results import write_dataset
from pysweep.timedomain.sweep import bifurcation, run_column, sweep, sweeps_to_dataset
from tests.oracles import NOMINAL, nvai_jacobian, nvai_rhs, reference_solution

OMEGA = 1.6903
FAST = dict(n_transient=100, n_periods=20)


def test_split_sweep_equals_single_run(nvai):
    F = np.linspace(150, 300, 16)  # crosses the first jump and into quasi-periodic motion
    one = sweep(nvai, F, omega=OMEGA, **FAST)
    a = sweep(nvai, F[:7], omega=OMEGA, **FAST)
    b = sweep(nvai, F[7:], omega=OMEGA, initial_state=a.end_state, **FAST)
    for name in ("final_state", "transient_state", "maxima", "minima", "poincare", "amplitude"):
        joined = np.concatenate([getattr(a, name), getattr(b, name)])
        np.testing.assert_array_equal(joined, getattr(one, name), err_msg=name)
    assert one.n_steps == a.n_steps + b.n_steps


def test_backward_starts_from_forward_end_and_poincare_matches_reference(nvai):
    F = np.linspace(50, 100, 6)
    res = bifurcation(nvai, F, omega=OMEGA, **FAST)
    fw, bw = res["forward"], res["backward"]
    np.testing.assert_array_equal(bw.values, F[::-1])
    assert bw.settings["initial_state"] == fw.end_state.tolist()
    # independent check: integrate the spec's equations from the recorded post-transient state
    i = 5
    p = dict(NOMINAL, F=F[i], Omega=OMEGA)
    T = 2 * np.pi / OMEGA
    t0 = 100 * T
    y = reference_solution(nvai_rhs, fw.transient_state[i], t0 + T * np.arange(0, 4), p)
    np.testing.assert_allclose(fw.poincare[i, :3], y.T[1:], rtol=1e-6, atol=1e-6 * np.abs(y).max())
    # periodic below the first jump, and the extrema of xa are symmetric
    assert (fw.period == 1).all()
    np.testing.assert_allclose(fw.amplitude[:, 0], np.nanmax(fw.maxima[:, 0], axis=1), rtol=1e-6)
    ds = sweeps_to_dataset(res)
    assert ds.sizes["direction"] == 2
    np.testing.assert_allclose(ds["amplitude"].sel(direction="forward").values[:, 0],
                               ds["amplitude"].sel(direction="backward").values[:, 0], rtol=1e-5)


def test_sweep_in_frequency(nvai):
    nvai.set_parameters(F=100.0)  # the system keeps the last point's F of earlier sweeps
    r = sweep(nvai, [1.5, 1.6], "Omega", n_transient=200, n_periods=10, initial_state=None)
    assert r.success and (r.period == 1).all()
    # frequency sweep restarts each point at phase 0 with T = 2 pi / Omega
    T = 2 * np.pi / 1.6
    p = dict(NOMINAL, F=100.0, Omega=1.6)
    y = reference_solution(nvai_rhs, r.transient_state[1], 200 * T + T * np.arange(0, 2), p)
    np.testing.assert_allclose(r.poincare[1, 0], y[:, 1], rtol=1e-6, atol=1e-5)


def test_bad_input_is_refused_and_writes_nothing(nvai, tmp_path):
    out = tmp_path / "s.nc"
    with pytest.raises(UnknownNameError, match="Fx"):
        sweep(nvai, [1.0], "Fx", checkpoint=out)
    with pytest.raises(InputError, match="empty"):
        sweep(nvai, [], checkpoint=out)
    with pytest.raises(InputError, match="n_periods"):
        sweep(nvai, [1.0], n_periods=-5, checkpoint=out)
    with pytest.raises(InputError, match="n_transient"):
        sweep(nvai, [1.0], n_transient=-1, checkpoint=out)
    with pytest.raises(UnknownNameError, match="xq"):
        sweep(nvai, [1.0], coordinates=["xq"], checkpoint=out)
    with pytest.raises(InputError, match="direction"):
        bifurcation(nvai, [1.0], direction="sideways", checkpoint=out)
    assert not out.exists()


def test_interrupted_sweep_keeps_points_done(nvai, tmp_path):
    out = tmp_path / "s.nc"

    def stop(i, arrays):
        if i == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(nvai, np.linspace(0, 100, 10), omega=OMEGA, checkpoint=out, on_point=stop, **FAST)
    ds = xr.open_dataset(out)
    assert ds.attrs["status"] == "interrupted" and ds.attrs["n_done"] == 4
    assert ds["done"].values.tolist() == [1] * 4 + [0] * 6
    assert np.isnan(ds["amplitude"].values[4:]).all() and np.isfinite(ds["amplitude"].values[:4]).all()
    assert json.loads(ds.attrs["settings"])["n_periods"] == 20 and len(ds.attrs["fmu_sha256"]) == 64
    ds.close()


def test_dataset_roundtrip_netcdf_and_zarr(nvai, tmp_path):
    from pysweep.timedomain.jumps import sweep_jumps
    from pysweep.timedomain.sweep import sweeps_from_dataset

    r = sweep(nvai, [10.0, 20.0], omega=OMEGA, **FAST)
    for name in ("a.nc", "a.zarr"):
        p = write_dataset(r.to_dataset(), tmp_path / name)
        ds = xr.open_dataset(p, engine=None if name.endswith(".nc") else "zarr")
        np.testing.assert_array_equal(ds["amplitude"].values, r.amplitude)
        np.testing.assert_array_equal(ds["floquet_multiplier"].values, r.multiplier)
        assert ds.attrs["status"] == "ok"
        ds.close()
    # both directions to a file and back (re-plot / re-detect without re-running)
    res = bifurcation(nvai, [190.0, 200.0, 230.0], omega=OMEGA, lyapunov=dict(n_periods=20), **FAST)
    p = write_dataset(sweeps_to_dataset(res), tmp_path / "b.nc")
    with xr.open_dataset(p) as ds:
        back = sweeps_from_dataset(ds)
    for d, r in res.items():
        b = back[d]
        np.testing.assert_array_equal(b.values, r.values)
        for name in ("maxima", "poincare", "amplitude", "period", "multiplier", "exponents", "final_state"):
            np.testing.assert_array_equal(getattr(b, name), getattr(r, name), err_msg=name)
        assert list(b.lyapunov_class) == list(r.lyapunov_class) and b.settings == r.settings
        assert sweep_jumps(b).summary() == sweep_jumps(r).summary()
    with pytest.raises(InputError, match="sweeps_to_dataset"):
        sweeps_from_dataset(r.to_dataset())


def test_run_column_returns_classified_arrays(nvai):
    col = run_column(nvai, np.linspace(100, 300, 3), OMEGA, n_transient=100, n_periods=10,
                     lyapunov=dict(n_periods=200))
    fw, bw = col["forward"], col["backward"]
    assert fw.success and bw.success and fw.status == 0
    np.testing.assert_array_equal(fw.values, [100, 200, 300])
    np.testing.assert_array_equal(bw.values, [100, 200, 300])  # ascending, though swept downwards
    assert fw.exponents.shape == (3, 7)
    assert fw.lyapunov_class[0] == "periodic"
    assert bw.done.all()


def test_cli_bifurcation_json_files_and_bad_input(fmus, tmp_path, capsys):
    from pysweep.cli import main

    out, fig = tmp_path / "b.nc", tmp_path / "b.svg"
    rc = main(["bifurcation", "--fmu", str(fmus["nondimensional"]), "--F", "150:250:6", "--set", "Omega=1.6903",
               "--n-transient", "100", "--n-periods", "20", "--out", str(out), "--figure", str(fig), "--json",
               "--no-progress"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["directions"]["forward"]["n_done"] == 6
    assert 190 < summary["directions"]["forward"]["first_jump"] < 250
    ds = xr.open_dataset(out)
    assert ds.sizes["direction"] == 2 and ds.sizes["F"] == 6 and len(ds.attrs["fmu_sha256"]) == 64
    ds.close()
    assert fig.stat().st_size > 1000
    assert not list(tmp_path.glob("*partial*"))
    events = summary["directions"]["forward"]["events"]
    assert ["up", summary["directions"]["forward"]["first_jump"]] in events
    # phase at several values: one dataset per value, one figure row each
    rc = main(["phase", "--fmu", str(fmus["nondimensional"]), "--set", "Omega=1.6903", "--F", "50,100",
               "--n-transient", "100", "--n-periods", "20", "--out", str(tmp_path / "p.nc"),
               "--figure", str(tmp_path / "p.png"), "--json", "--no-progress"])
    assert rc == 0
    ph = json.loads(capsys.readouterr().out)
    assert [pt["F"] for pt in ph["points"]] == [50.0, 100.0]
    assert all(pt["stroboscopic_period"] == 1 and 0.5 < pt["floquet_multiplier"] < 0.7 for pt in ph["points"])
    assert (tmp_path / "p.F=50.nc").exists() and (tmp_path / "p.F=100.nc").exists() and (tmp_path / "p.png").exists()
    assert main(["phase", "--fmu", str(fmus["nondimensional"]), "--F", "1,x"]) == 2
    bad = tmp_path / "bad.nc"
    assert main(["bifurcation", "--fmu", str(fmus["nondimensional"]), "--set", "krnl3=1", "--out", str(bad)]) == 2
    assert main(["lyapunov", "--fmu", str(fmus["nondimensional"]), "--n-periods", "-1", "--out", str(bad)]) == 2
    assert "krnl2" in capsys.readouterr().err and not bad.exists()


def test_phase_portraits_of_fig6(nvai, tmp_path):
    from pysweep.plots.timedomain import plot_phase
    from pysweep.timedomain.sweep import phase_portrait

    r100 = phase_portrait(nvai, 100.0, OMEGA, n_approach=11, n_periods=50)
    assert r100.period == 1 and r100.classification == "periodic"
    spread100 = np.ptp(r100.poincare[:, 2])
    r300 = phase_portrait(nvai, 300.0, OMEGA, n_approach=31, n_periods=100, lyapunov=dict(n_periods=300))
    assert r300.period == 0 and r300.classification == "quasi-periodic"
    # a point set vs a closed curve: the stroboscopic xa values spread over a large range
    assert spread100 < 1e-6 * np.abs(r100.poincare[:, 2]).max() and np.ptp(r300.poincare[:, 2]) > 50
    assert plot_phase(r300, tmp_path / "p.png").stat().st_size > 1000


def _variational_shooting(x, p, iterations=10):
    """Independent oracle: the period-1 orbit of the spec's equations by Newton on P(x) - x with
    the monodromy matrix from the variational equations (SciPy DOP853, rtol = atol = 1e-11);
    returns (x*, |mu|max)."""
    from scipy.integrate import solve_ivp

    T = 2 * np.pi / p["Omega"]

    def rhs(t, z):
        y, Y = z[:6], z[6:].reshape(6, 6)
        return np.concatenate([nvai_rhs(t, y, p), (nvai_jacobian(t, y, p) @ Y).ravel()])

    x = np.asarray(x, float)
    for _ in range(iterations):
        sol = solve_ivp(rhs, (0, T), np.concatenate([x, np.eye(6).ravel()]), method="DOP853",
                        rtol=1e-11, atol=1e-11)
        px, M = sol.y[:6, -1], sol.y[6:, -1].reshape(6, 6)
        dx = np.linalg.solve(M - np.eye(6), x - px)
        x = x + dx
        if np.max(np.abs(dx)) < 1e-9 * np.max(np.abs(x)):
            break
    return x, float(np.max(np.abs(np.linalg.eigvals(M))))


def _ns_point_by_oracle(x366, x368):
    """F where |mu|max of the forward branch's period-1 orbit crosses 1 (linear in F between 366
    and 368), from the variational oracle; returns (F_NS, mu366, mu368)."""
    m1 = _variational_shooting(x366, dict(NOMINAL, F=366.0, Omega=OMEGA))[1]
    m2 = _variational_shooting(x368, dict(NOMINAL, F=368.0, Omega=OMEGA))[1]
    return 366.0 + 2.0 * (m1 - 1.0) / (m1 - m2), m1, m2


def test_periodicity_regained_at_the_floquet_point_for_any_transient(nvai):
    """Forward branch, Omega = 1.6903: the torus shrinks onto the period-1 orbit at a
    Neimark-Sacker point (|mu| = 0.99946 at F = 368: transients decay over ~2000 periods). The
    direct rule places "regained" where the transient happens to settle (it moves with the
    transient length; a spiral turning 1/6 per period even passes as "period 6"); with the Floquet
    check it is the bracket of the oracle's crossing for 300 + 100 and 100 + 50 periods alike."""
    from pysweep.timedomain.jumps import sweep_jumps

    a = sweep(nvai, np.linspace(0, 350, 36), omega=OMEGA, n_periods=1, period_check="direct")
    F = np.arange(356.0, 381.0, 2.0)
    found = {}
    for ntr, nrec in ((300, 100), (100, 50)):
        for check in ("floquet", "direct"):
            r = sweep(nvai, F, omega=OMEGA, n_transient=ntr, n_periods=nrec, initial_state=a.end_state,
                      period_check=check)
            ev = [(e.kind, e.before, e.after) for e in sweep_jumps(r).jumps if e.kind.startswith("periodicity")]
            found[ntr, check] = (ev, r)
            print(ntr, nrec, check, ev, dict(zip(r.values.tolist(), r.period.tolist())))
    r = found[300, "floquet"][1]
    i366, i368 = list(F).index(366.0), list(F).index(368.0)
    F_ns, m366, m368 = _ns_point_by_oracle(r.poincare[i366, -1], r.poincare[i368, -1])
    print(f"oracle: |mu| {m366:.7f} (F=366), {m368:.7f} (F=368), F_NS = {F_ns:.3f}; FMU {r.multiplier[i366]:.7f}, "
          f"{r.multiplier[i368]:.7f}")
    assert 366 < F_ns < 368
    np.testing.assert_allclose(r.multiplier[[i366, i368]], [m366, m368], atol=2e-5)
    for ntr in (300, 100):
        assert found[ntr, "floquet"][0] == [("periodicity-regained", 366.0, 368.0)]
        np.testing.assert_array_equal(found[ntr, "floquet"][1].period, np.where(F > F_ns, 1, 0))
    # the direct rule: late, by an amount that depends on the transient, and a false period 6
    assert found[300, "direct"][0] != found[100, "direct"][0]
    assert all(e[2] > F_ns + 2 for e in found[300, "direct"][0] + found[100, "direct"][0])  # 370, 374
    assert 6 in found[300, "direct"][1].period.tolist() or 6 in found[100, "direct"][1].period.tolist()


def test_rest_at_F0_is_periodic_with_the_linearisation_multiplier(nvai):
    """The backward sweep ends at F = 0 in a decaying free vibration: rest, period 1 (not
    "periodicity lost"). At rest the cubic springs vanish, so |mu|max = exp(max Re(lambda) T) of
    the linearisation (the spec's Jacobian at 0, eigenvalues by NumPy): 0.600194."""
    from pysweep.timedomain.jumps import sweep_jumps

    res = bifurcation(nvai, [0.0, 2.0, 4.0], omega=OMEGA, **FAST)
    lam = np.linalg.eigvals(nvai_jacobian(0.0, np.zeros(6), NOMINAL))
    mu = float(np.exp(lam.real.max() * 2 * np.pi / OMEGA))
    for d, r in res.items():
        print(d, r.period, r.multiplier, "oracle", mu)
        np.testing.assert_array_equal(r.period, [1, 1, 1])
        np.testing.assert_allclose(r.multiplier, mu, rtol=3e-4)
        assert not [e for e in sweep_jumps(r).jumps if e.kind.startswith("periodicity")]
    assert np.abs(res["backward"].final_state[-1]).max() < 1e-6  # it is the decayed motion
    assert res["backward"].settings["period_atol"] == 1e-6


@pytest.mark.slow
def test_default_transient_and_record_lengths_are_converged(nvai):
    """All events of the forward and backward sweeps (F step 2), amplitude jumps and periodicity
    changes, with the defaults (300 + 100 periods) equal those with twice the lengths (600 + 200),
    and "periodicity regained" on the forward sweep brackets the Neimark-Sacker point of the
    variational oracle. Measured (2 cores): 9 s and 18 s."""
    from pysweep.timedomain.jumps import sweep_jumps

    F = np.linspace(0, 500, 251)
    out, runs = [], []
    for ntr, nrec in ((300, 100), (600, 200)):
        res = bifurcation(nvai, F, omega=OMEGA, n_transient=ntr, n_periods=nrec)
        runs.append(res)
        out.append({d: sweep_jumps(r) for d, r in res.items()})
    for d in ("forward", "backward"):
        a, b = out[0][d], out[1][d]
        print(d, [(e.kind, e.location) for e in a.jumps], [(e.kind, e.location) for e in b.jumps])
        assert [(e.kind, e.location) for e in a.jumps] == [(e.kind, e.location) for e in b.jumps]
        assert a.first == b.first and a.second == b.second
    fw = runs[0]["forward"]
    F_ns = _ns_point_by_oracle(fw.poincare[183, -1], fw.poincare[184, -1])[0]
    regained = [e for e in out[0]["forward"].jumps if e.kind == "periodicity-regained"]
    print("F_NS", F_ns, "regained", [(e.before, e.after) for e in regained])
    assert len(regained) == 1 and regained[0].before < F_ns < regained[0].after
    assert not [e for e in out[0]["backward"].jumps if e.kind == "periodicity-lost" and e.location < 5]


def test_cli_bifurcation_lyapunov_figure_shows_the_spectrum(fmus, tmp_path, capsys):
    """``pysweep bifurcation --lyapunov --figure`` (Figs. 4-5 layout): the PNG has the two-row
    layout, and the figure's lower panels hold exactly the computed spectra (the six exponents of
    the state part; the phase exponent's exact 0 is the black line), titled with the direction
    and Omega, the quasi-periodic F range shaded."""
    import matplotlib.image as mpimg

    from pysweep.cli import main
    from pysweep.plots.timedomain import bifurcation_figure

    out, fig_path = tmp_path / "b.nc", tmp_path / "b.png"
    rc = main(["bifurcation", "--fmu", str(fmus["nondimensional"]), "--F", "0:300:16", "--set", "Omega=1.6903",
               "--n-transient", "100", "--n-periods", "20", "--lyapunov", "--lyapunov-periods", "200",
               "--poincare", "--out", str(out), "--figure", str(fig_path), "--json", "--no-progress"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    fw = summary["directions"]["forward"]
    print(fw)
    assert fw["classes"]["periodic"] >= 10 and fw["classes"]["quasi-periodic"] >= 2
    img = mpimg.imread(fig_path)
    assert img.shape[:2] == (1170, 1800)  # (3.3 * 2 rows + 1.2 legend) x (6 * 2 columns) inches at 150 dpi
    assert img[..., :3].std() > 0.05  # not blank
    # rebuild the figure from the stored dataset's sweep and inspect what it draws
    ds = xr.open_dataset(out)
    E = ds["exponents"].sel(direction="forward").values
    cls = ds["lyapunov_class"].sel(direction="forward").values
    ds.close()
    res = bifurcation(FMUSystem(fmus["nondimensional"]), np.linspace(0, 300, 16), omega=OMEGA, n_transient=100,
                      n_periods=20, lyapunov=dict(n_periods=200, method="variational"))  # the CLI's default
    np.testing.assert_array_equal(res["forward"].exponents, E)  # deterministic: the CLI figure's data
    fig = bifurcation_figure(res, show_poincare=True)
    top, low = fig.axes[0], fig.axes[2]
    assert len(fig.axes) == 4 and "forward" in top.get_title() and "Ω = 1.6903" in top.get_title()
    assert "backward" in fig.axes[1].get_title() and low.get_xlabel() == "forcing amplitude F (nondimensional)"
    lines = [ln for ln in low.get_lines() if ln.get_label().startswith("λ")]
    assert [ln.get_label() for ln in lines] == [f"λ{k}" for k in range(1, 7)]
    state = np.array([np.delete(row, np.flatnonzero(row == 0.0)[0]) for row in E])
    for k, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_xdata(), np.linspace(0, 300, 16))
        np.testing.assert_array_equal(ln.get_ydata(), state[:, k])
    assert state[0, 0] < -0.1 and abs(state[-1, 0]) < 2e-3  # periodic at F = 0, a torus at F = 300
    # shading: one span per run of quasi-periodic points, covering them
    qp = np.linspace(0, 300, 16)[cls == "quasi-periodic"]
    spans = [p for p in low.patches]
    assert spans and all(any(s.get_x() <= f <= s.get_x() + s.get_width() for s in spans) for f in qp)
    poincare = [ln for ln in top.get_lines() if ln.get_label() == "Poincaré points"]
    assert len(poincare) == 1 and len(poincare[0].get_xdata()) == 16 * 20


def test_phase_grid_figure_of_fig6_layout(nvai, tmp_path):
    from pysweep.plots.timedomain import phase_figure, plot_phase_grid
    from pysweep.timedomain.sweep import phase_portrait

    rs = [phase_portrait(nvai, F, OMEGA, n_approach=n, n_periods=60) for F, n in ((100.0, 11), (300.0, 31))]
    fig = phase_figure(rs, coordinate="xa")  # the paper's Fig. 6 coordinate (the default is the first state)
    assert len(fig.axes) == 4
    assert fig.axes[1].get_title().startswith("(ii) Poincaré map (periodic, period 1")
    assert fig.axes[3].get_title().startswith("(iv) Poincaré map (not periodic")
    for ax, r in zip(fig.axes[1::2], rs):
        (pts,) = ax.get_lines()
        np.testing.assert_array_equal(pts.get_xdata(), r.poincare[:, 2])  # xa at t = kT
    header = fig.axes[2].get_title(loc="left")  # the row header (pysweep.plots.timedomain.phase_figure)
    assert "F = 300" in header and "after a forward sweep" in header
    assert plot_phase_grid(rs, tmp_path / "g.png", coordinate="xa").stat().st_size > 10000
    first = phase_figure(rs)  # no coordinate: the model's first state, not a name guessed
    np.testing.assert_array_equal(first.axes[1].get_lines()[0].get_xdata(), rs[0].poincare[:, 0])


def test_long_transient_is_stepped_in_chunks(nvai):
    """20000 transient periods exceed the FMU solver's step budget of one doStep (1e6 steps);
    the transient is stepped in chunks of 1000 periods."""
    r = sweep(nvai, [300.0], omega=1.6903, n_transient=20000, n_periods=5)
    assert r.success, r.message


def test_sweep_leaves_the_callers_parameters_as_found(nvai):
    nvai.configure({"zeta1": 0.04})
    sweep(nvai, [10.0, 20.0], omega=1.6903, n_transient=5, n_periods=2)
    assert nvai.parameters == {"zeta1": 0.04}
    nvai.configure({})


def test_spectra_on_workers_equal_the_serial_sweep(nvai, tmp_path):
    # the twin-run spectra of a sweep's points run on worker processes after the sweeps; the
    # arrays equal the inline serial computation bit for bit, also in the checkpoint written
    F = np.linspace(150, 400, 8)  # periodic, quasi-periodic and chaotic points
    lyap = {"n_periods": 100, "n_exponents": 2}
    serial = bifurcation(nvai, F, omega=OMEGA, lyapunov=lyap, **FAST)
    cp = tmp_path / "b.nc"
    par = bifurcation(nvai, F, omega=OMEGA, lyapunov=lyap, workers=2, checkpoint=cp, **FAST)
    for d in ("forward", "backward"):
        a, b = serial[d], par[d]
        np.testing.assert_array_equal(a.exponents, b.exponents)
        np.testing.assert_array_equal(a.lyapunov_spread, b.lyapunov_spread)
        assert list(a.lyapunov_class) == list(b.lyapunov_class)
        np.testing.assert_array_equal(a.amplitude, b.amplitude)
        with xr.open_dataset(tmp_path / f"b.{d}.nc") as ds:
            np.testing.assert_array_equal(ds["exponents"].values, a.exponents)
    assert {"periodic", "quasi-periodic"} <= set(serial["forward"].lyapunov_class)


def test_spectra_on_workers_with_the_floquet_shortcut(nvai):
    F = np.linspace(100, 300, 5)
    lyap = {"n_periods": 100, "n_exponents": 2, "method": "floquet"}
    serial = bifurcation(nvai, F, omega=OMEGA, lyapunov=lyap, direction="forward", **FAST)["forward"]
    par = bifurcation(nvai, F, omega=OMEGA, lyapunov=lyap, direction="forward", workers=2, **FAST)["forward"]
    np.testing.assert_array_equal(serial.exponents, par.exponents)
    assert list(serial.lyapunov_class) == list(par.lyapunov_class)


def test_bad_workers_are_refused_before_sweeping(nvai):
    with pytest.raises(InputError, match="workers"):
        bifurcation(nvai, [1.0, 2.0], omega=OMEGA, lyapunov={"n_periods": 10}, workers=0, **FAST)


def test_a_point_spectrum_that_cannot_run_is_data(fmus, tmp_path):
    """A worker that cannot load the point's FMU (here: the file changed) gives NaN exponents and
    the class "failed" for that point, in the layout of a failed spectrum."""
    import shutil

    from pysweep.fmi.system import SystemSpec
    from pysweep.timedomain.spectra import SpectrumMethod, SpectrumTask
    from pysweep.timedomain.sweep import _fill_spectra, point_spectrum

    fmu = tmp_path / "m.fmu"
    shutil.copy(fmus["nondimensional"], fmu)
    with FMUSystem(fmu) as s:
        spec = SystemSpec(str(fmu), "0" * 64, s.tolerance, s.interface, tuple(s.state_names), {"F": 100.0}, {})
        task = SpectrumTask(spec, (0.0,) * 6, OMEGA, None,
                            SpectrumMethod.from_setting({"n_periods": 10, "n_exponents": 2}), key=("forward", 0))
        res = point_spectrum(task)
        assert res.classification == "failed" and res.exponents.shape == (3,)
        assert np.isnan(res.exponents).all() and "changed" in res.message
        base = sweep(s, [100.0], omega=OMEGA, **FAST)
    filled = _fill_spectra({"forward": base}, {("forward", 0): res})["forward"]
    assert filled.lyapunov_class.tolist() == ["failed"] and np.isnan(filled.exponents).all()


def test_a_phase_portrait_records_the_forcing_frequency_it_ran_at(nvai):
    """Without omega= the run uses the system's own value, and its settings say which."""
    from pysweep.timedomain.sweep import phase_portrait

    res = phase_portrait(nvai, F=100.0, approach="rest", n_transient=10, n_periods=2)
    assert res.settings["omega"] == nvai.parameter_value(nvai.omega_name)
