"""pysweep build / simulate through the console entry point."""
import subprocess
import sys

import numpy as np
import xarray as xr

from pysweep.cli import main


def test_build_prints_the_path_of_each_fmu(capsys, fmus):
    assert main(["build"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    paths = {line.split("\t")[0] for line in lines}
    assert {str(p) for p in fmus.values()} == paths
    assert all(line.split("\t")[1] in ("built", "reused") for line in lines)


def test_simulate_writes_csv_netcdf_and_plot(tmp_path, capsys):
    csv = tmp_path / "lin.csv"
    assert main(["simulate", "--model", "linear", "--set", "k=9", "--start", "x=0.5", "--stop-time", "5",
                 "--output-interval", "0.01", "--out", str(csv)]) == 0
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, x = data[:, 0], data[:, 1]
    wd = np.sqrt(9 - 0.01)
    exact = np.exp(-0.1 * t) * (0.5 * np.cos(wd * t) + 0.05 / wd * np.sin(wd * t))
    assert np.max(np.abs(x - exact)) < 1e-7
    assert (tmp_path / "lin.png").stat().st_size > 1000
    nc = tmp_path / "nd.nc"
    assert main(["simulate", "--set", "F=300", "--stop-time", "20", "--out", str(nc)]) == 0
    ds = xr.open_dataset(nc)
    assert set(ds.data_vars) == {"xH", "vH", "xa", "va", "xN", "vN"}
    assert '"F": 300.0' in ds.attrs["parameters"] and len(ds.attrs["fmu_sha256"]) == 64


def test_console_script_reports_unknown_parameter():
    exe = [sys.executable, "-m", "pysweep.cli"]
    proc = subprocess.run(exe + ["simulate", "--set", "krnl9=1", "--stop-time", "1"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "krnl9" in proc.stderr and "krnl2" in proc.stderr and "Traceback" not in proc.stderr


def test_simulate_a_mo_file_without_model_uses_the_files_class(tmp_path, monkeypatch, capsys):
    # --mo alone: the class is the one the file is named after (the CLI's --model default, the
    # shipped model's name, used to be looked for inside the user's file)
    mo = tmp_path / "Decay.mo"
    mo.write_text('model Decay "first-order decay"\n  parameter Real k = 1 "rate";\n'
                  '  Real x(start = 1, fixed = true) "state";\nequation\n  der(x) = -k*x;\nend Decay;\n')
    monkeypatch.setenv("PYSWEEP_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "d.csv"
    assert main(["simulate", "--mo", str(mo), "--stop-time", "1", "--out", str(out), "--no-progress"]) == 0
    t, x = np.loadtxt(out, delimiter=",", skiprows=1, unpack=True)
    assert abs(t[-1] - 1.0) < 1e-12 and abs(x[-1] - np.exp(-1.0)) < 1e-6
