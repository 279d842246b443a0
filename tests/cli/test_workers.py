"""``pysweep bifurcation --lyapunov --workers 2`` computes the points' spectra on worker processes
and writes the same file as ``--workers 1``."""
import numpy as np
import xarray as xr

from pysweep.cli import main

ARGS = ["bifurcation", "--F", "150:400:4", "--n-transient", "60", "--n-periods", "10", "--lyapunov",
        "--lyapunov-periods", "60", "--lyapunov-method", "twin", "--no-progress", "--quiet"]


def test_bifurcation_spectra_on_workers_equal_serial(tmp_path, fmus):
    for w in (1, 2):
        assert main(ARGS + ["--workers", str(w), "--out", str(tmp_path / f"w{w}.nc"),
                            "--figure", str(tmp_path / f"w{w}.png")]) == 0
    with xr.open_dataset(tmp_path / "w1.nc") as a, xr.open_dataset(tmp_path / "w2.nc") as b:
        np.testing.assert_array_equal(a["exponents"].values, b["exponents"].values)
        assert np.isfinite(a["exponents"].values).all()
