"""Files exchanged with others: results declare their CF version and pass a CF checker
(``compliance-checker``, the IOOS implementation of CF 1.10), global attributes are strings or
numbers with structured ones as JSON (no Python repr), the FMU is named by its file name and sha256
(the writer's directories stay out), and what ``--help`` promises is in the file."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pysweep.cli import main
from pysweep.provenance import file_sha256

CHECKER = shutil.which("compliance-checker") or str(Path(sys.executable).parent / "compliance-checker")


def _cf_problems(path: Path) -> list[str]:
    """The checks of CF 1.10 that ``path`` fails, as "section: message" (every priority)."""
    proc = subprocess.run([CHECKER, "--test", "cf:1.10", "-f", "json", "-o", "-", str(path)],
                          capture_output=True, text=True, timeout=300)
    report = json.loads(proc.stdout)["cf:1.10"]
    out = []
    for level in ("high_priorities", "medium_priorities", "low_priorities"):
        for check in report.get(level, []):
            if check["value"][0] < check["value"][1]:
                out += [f"{check['name']}: {m}" for m in check["msgs"]] or [check["name"]]
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory, fmus):
    """One small result of each kind written by the CLI (nondimensional model)."""
    root = tmp_path_factory.mktemp("exchange")
    runs = {
        "bifurcation.nc": ["bifurcation", "--F", "0:300:4", "--n-transient", "20", "--n-periods", "8", "--lyapunov",
                           "--lyapunov-periods", "40"],
        "stability.nc": ["stability", "--F", "0:300:12", "--Omega", "1.5:1.8:4"],
        "frf.nc": ["frf", "--Omega", "1.5:1.8:4", "--no-sweep", "--n-harmonics", "3"],
        "lyapunov.nc": ["lyapunov", "--set", "F=100", "--n-transient", "20", "--n-periods", "40"],
        "simulate.nc": ["simulate", "--stop-time", "5"],
        "phase.nc": ["phase", "--F", "100", "--n-transient", "20", "--n-periods", "8"],
    }
    fmu = str(fmus["nondimensional"])
    runs.update({  # an FMU of the user's: its path must stay out of the file too
        "frf_fmu.nc": ["frf", "--fmu", fmu, "--Omega", "1.5:1.8:4", "--no-sweep", "--n-harmonics", "3"],
        "stability_fmu.nc": ["stability", "--fmu", fmu, "--F", "0:300:6", "--Omega", "1.5:1.8:3"],
        "exposure.nc": ["exposure", "--set", "F=100", "--set", "Omega=1.6903"],
    })
    for name, argv in runs.items():
        assert main(argv + ["--out", str(root / name), "--no-progress"]) == 0, name
    chart = root / "chart"
    assert main(["chart", "--F", "100:200:2", "--Omega", "1.6:1.7:2", "--n-transient", "20", "--n-periods", "8",
                 "--n-lyapunov", "40", "--out", str(chart), "--no-progress"]) == 0
    return root, Path(fmus["nondimensional"])


@pytest.mark.parametrize("name", ["bifurcation.nc", "stability.nc", "frf.nc", "lyapunov.nc"])
def test_results_pass_the_cf_checker(written, name):
    root, _ = written
    assert _cf_problems(root / name) == []


@pytest.mark.parametrize("name", ["simulate.nc", "phase.nc"])
def test_time_series_fail_only_the_calendar_time_axis(written, name):
    # CF's time axis is calendar time ("s since <epoch>", which xarray would decode to dates); a
    # model's time has no epoch, so `time` stays a plain coordinate: that is the only finding
    root, _ = written
    problems = _cf_problems(root / name)
    assert problems and all(p.startswith("§5.1") and "'time'" in p for p in problems), problems


def test_the_checker_finds_what_the_writer_avoids(written, tmp_path):
    # the oracle: the same file with a _FillValue on a coordinate and no Conventions fails
    root, _ = written
    ds = xr.open_dataset(root / "bifurcation.nc").load()
    del ds.attrs["Conventions"]
    ds.to_netcdf(tmp_path / "plain.nc", engine="h5netcdf")  # xarray's defaults: _FillValue on F
    problems = _cf_problems(tmp_path / "plain.nc")
    assert any("_FillValue" in p for p in problems) and any("Conventions" in p for p in problems)


def _attributes(root: Path) -> dict[str, dict]:
    out = {name: dict(xr.open_dataset(root / name).attrs) for name in
           ("bifurcation.nc", "stability.nc", "frf.nc", "lyapunov.nc", "simulate.nc", "phase.nc", "frf_fmu.nc",
            "stability_fmu.nc", "exposure.nc")}
    out["chart.zarr"] = dict(xr.open_zarr(root / "chart" / "chart.zarr").attrs)
    return out


def test_global_attributes_are_flat_or_json_and_name_the_fmu_without_its_path(written):
    root, fmu = written
    for name, attrs in _attributes(root).items():
        assert attrs.get("Conventions") == "CF-1.10" or name == "chart.zarr", name
        assert "fmu_path" not in attrs, name
        if name != "exposure.nc":  # computed from the Modelica source (HBM) and its FMU (time domain)
            assert attrs["fmu_sha256"] == file_sha256(fmu) and attrs.get("fmu_name", fmu.name) == fmu.name, name
        for key, value in attrs.items():
            assert isinstance(value, (str, int, float, np.integer, np.floating)), (name, key, type(value))
            text = str(value)
            assert str(fmu.parent) not in text and str(Path.home()) + "/" not in text, (name, key)
            if text[:1] in "{[":
                json.loads(text)  # JSON, not a Python repr like {'a': 1}
    assert json.loads(_attributes(root)["stability.nc"]["bifurcation_codes"])["fold"] == 1


def test_the_fmu_path_is_logged_locally(written, tmp_path, capsys):
    assert main(["simulate", "--stop-time", "1", "--out", str(tmp_path / "s.nc"), "--figure", str(tmp_path / "s.png"),
                 "--verbose"]) == 0
    err = capsys.readouterr().err
    assert f"{tmp_path / 's.nc'}: from the FMU {written[1]}" in err
    assert str(written[1]) not in str(xr.open_dataset(tmp_path / "s.nc").attrs)


def test_strings_round_trip_through_the_char_encoding(written):
    from pysweep.timedomain.sweep import sweeps_from_dataset

    root, _ = written
    ds = xr.open_dataset(root / "bifurcation.nc")
    assert list(ds["direction"].values) == ["forward", "backward"] and all(isinstance(s, str) for s in ds["state"].values)
    sweeps = sweeps_from_dataset(ds)
    assert sweeps["forward"].state_names == ("xH", "vH", "xa", "va", "xN", "vN")
    assert json.loads(str(ds["settings"].values[0]))["direction"] == "forward"


def test_simulate_variables_keep_the_states(fmus, tmp_path, capsys):
    out = tmp_path / "s.nc"
    assert main(["simulate", "--model", "dimensional", "--stop-time", "0.05", "--variables", "aH", "Fha",
                 "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    states = ["xH", "vH", "xa", "va", "xN", "vN"]
    assert summary["variables"] == states + ["aH", "Fha"]
    assert set(xr.open_dataset(out).data_vars) == set(states + ["aH", "Fha"])
    assert main(["simulate", "--model", "dimensional", "--stop-time", "0.05", "--states", "xH,vH", "--variables",
                 "aH", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["variables"] == ["xH", "vH", "aH"]
