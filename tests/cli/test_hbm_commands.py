"""``pysweep frf`` and ``pysweep stability`` through ``pysweep.cli.main`` on tiny grids: exit code,
the --json summary, and the files (dataset, figure, time-domain sweeps) holding the right numbers,
checked against independent computations (the FMU time domain, DOP853 monodromy, a scalar
continuation)."""
import json
import struct

import numpy as np
import pytest

from pysweep.cli import main


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def frf_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("frf") / "frf.nc"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["frf", "--set", "F=100", "--Omega", "1.5:1.7:5", "--n-harmonics", "auto",
                   "--n-transient", "150", "--n-periods", "10", "--out", str(out), "--json"])
    return rc, json.loads(buf.getvalue()), out


def test_frf_summary_and_files(frf_run, nvai_functions):
    import xarray as xr

    from pysweep.hbm.floquet import floquet_monodromy
    from pysweep.hbm.residual import HBMProblem

    rc, summary, out = frf_run
    assert rc == 0
    assert summary["F"] == 100.0 and summary["success"] and summary["parameter"] == "Omega"
    assert summary["harmonics_check"]["chosen"] == summary["n_harmonics"] == 1  # F = 100: H = 1 converged to 1e-3
    assert summary["sweep_points"] == 5 and summary["sweeps_not_period1"] == {"forward": 0, "backward": 0}
    fig, sw = out.with_suffix(".png"), out.with_name("frf.sweeps.nc")
    assert summary["out"] == str(out) and summary["figure"] == str(fig) and summary["sweeps_output"] == str(sw)
    assert png_size(fig) == (1350, 990)  # 9 x 6.6 in at 150 dpi: two panels (FRF + difference), legend below
    ds = xr.open_dataset(out)
    assert ds.attrs["n_harmonics"] == 1 and json.loads(ds.attrs["settings"])["F"] == 100.0
    assert float(ds["amplitude"].max()) == pytest.approx(summary["max_amplitude"], rel=1e-15)
    assert float(ds["Omega"].min()) == pytest.approx(1.5) and float(ds["Omega"].max()) >= 1.7
    assert summary["n_points"] == ds.sizes["point"] and summary["n_unstable_points"] == 0
    # the stored multipliers: against an independent DOP853 monodromy of the stored coefficients
    prob = HBMProblem(nvai_functions, 1)
    i = ds.sizes["point"] // 2
    X = ds["coefficients"].values[i]
    p = nvai_functions.parameter_vector(dict(F=100.0, Omega=float(ds["Omega"][i])))
    ref = floquet_monodromy(prob, X.reshape(-1), p, method="dop853")
    assert float(ds["dominant_modulus"][i]) == pytest.approx(abs(ref.dominant), abs=1e-7)
    # the stored time-domain sweeps (FMU) against the stored HBM amplitudes
    sws = xr.open_dataset(sw)
    order = np.argsort(ds["Omega"].values)
    for d in ("forward", "backward"):
        td = sws["amplitude"].sel(direction=d).values[:, 0]
        hbm = np.interp(sws["Omega"].values, ds["Omega"].values[order], ds["amplitude"].values[order])
        rel = np.max(np.abs(td - hbm) / hbm)
        print(f"frf CLI: {d} sweep vs HBM H=1, max relative difference {rel:.2e}")
        assert rel < 1e-3  # H = 1 truncation (2.6e-4 at F = 100) + 150 transient periods


def test_frf_refuses_a_set_swept_axis(tmp_path, capsys):
    rc = main(["frf", "--set", "F=300", "--set", "Omega=1.6", "--no-sweep", "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert rc == 2 and "swept axis" in err and "fix:" in err
    assert not (tmp_path / "x.nc").exists()


def test_stability_summary_and_files(tmp_path, capsys, nvai_functions):
    import xarray as xr

    from pysweep.hbm.floquet import floquet_monodromy
    from pysweep.hbm.frf import force_response, start_from_rest
    from pysweep.hbm.residual import HBMProblem

    out = tmp_path / "chart.nc"
    rc = main(["stability", "--F", "0:300:31", "--Omega", "1.45:1.7:3", "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert rc == 0 and summary["success"]
    assert summary["shape"] == [31, 3] and summary["n_harmonics"] == 1 and summary["stability"] == "monodromy"
    assert png_size(out.with_suffix(".png")) == (1875, 840)  # 12.5 x 5.6 in at 150 dpi (pysweep.plots.hbm)
    ds = xr.open_dataset(out)
    assert ds.sizes == {"F": 31, "Omega": 3}
    assert json.loads(ds.attrs["settings"])["F"] == [0.0, 300.0, 31]
    assert summary["boundary_min_F"] == pytest.approx(float(np.nanmin(ds["boundary"])), rel=1e-15)
    assert np.all(ds["n_stable"] <= ds["n_solutions"]) and np.all(ds["n_solutions"].isel(F=0) == 1)
    # |mu_dom| at (F = 100, Omega = 1.45): independent per-point DOP853 monodromy
    prob = HBMProblem(nvai_functions, 1)
    p = nvai_functions.parameter_vector(dict(F=100.0, Omega=1.45))
    ref = abs(floquet_monodromy(prob, start_from_rest(prob, p).X.reshape(-1), p, method="dop853").dominant)
    got = float(ds["dominant_modulus"].sel(F=100.0, Omega=1.45))
    print(f"stability CLI: |mu_dom|(100, 1.45) = {got:.6f}, DOP853 {ref:.6f}")
    assert got == pytest.approx(ref, abs=1e-4)  # RK4 48 steps
    # the boundary at Omega = 1.45 (Neimark-Sacker, H = 1) against a scalar continuation
    b = force_response(nvai_functions, Omega=1.45, F_range=(0, 300), n_steps=200, h_max=0.01)
    assert float(ds["boundary"].sel(Omega=1.45)) == pytest.approx(b.bifurcations[0][2], abs=0.1)
    assert int(ds["bifurcation"].sel(Omega=1.45)) == 3


def test_stability_bad_grid(tmp_path, capsys):
    rc = main(["stability", "--F", "0:300:0", "--out", str(tmp_path / "c.nc")])
    assert rc == 2 and "0 points" in capsys.readouterr().err
