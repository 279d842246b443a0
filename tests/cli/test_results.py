"""Every file the commands write describes itself: xarray opens it without a warning, every
variable and coordinate has CF ``units`` and ``long_name``, and the dataset names its model and
the FMU's sha256; settings hold the resolved values (Ω included)."""
import json
import warnings
from pathlib import Path

import pytest
import xarray as xr

from pysweep.cli import main

TINY_SWEEP = ["--n-transient", "20", "--n-periods", "5"]
RUNS = {
    "simulate.nc": ["simulate", "--set", "F=300", "--stop-time", "5", "--out", "simulate.nc"],
    "simulate.zarr": ["simulate", "--stop-time", "2", "--out", "simulate.zarr"],
    "dimensional.nc": ["simulate", "--model", "dimensional", "--stop-time", "0.05", "--out", "dimensional.nc"],
    "bifurcation": ["bifurcation", "--F", "100:300:3", *TINY_SWEEP, "--out", "bifurcation.nc"],
    "jumps": ["jumps", "--Omega", "1.5:1.8:3", "--direction", "forward", *TINY_SWEEP, "--out", "jumps.nc"],
    "lyapunov": ["lyapunov", "--set", "F=100", "--n-transient", "20", "--n-periods", "30", "--out", "lyapunov.nc"],
    "phase": ["phase", "--F", "50,100", *TINY_SWEEP, "--out", "phase.nc"],
    "frf": ["frf", "--Omega", "0.5:2.5:5", *TINY_SWEEP, "--out", "frf.nc"],
    "stability": ["stability", "--F", "0:300:7", "--Omega", "1.5:1.7:3", "--out", "stability.nc"],
    "chart": ["chart", "--Omega", "1.6:1.7:2", "--F", "100:200:2", "--n-transient", "20", "--n-periods", "5",
              "--n-lyapunov", "20", "--out", "chart"],
}


@pytest.fixture(scope="module")
def written(tmp_path_factory, fmus):
    root = tmp_path_factory.mktemp("written")
    import os

    cwd = os.getcwd()
    os.chdir(root)
    try:
        codes = {name: main(argv + ["--no-progress"]) for name, argv in RUNS.items()}
    finally:
        os.chdir(cwd)
    files = sorted(p for p in root.rglob("*") if p.suffix in (".nc", ".zarr") and ".zarr/" not in str(p)[len(str(root)):]
                   and not any(part.endswith(".zarr") for part in p.relative_to(root).parts[:-1]))
    return root, codes, files


def _open(path: Path):
    if path.suffix == ".zarr":
        return xr.open_zarr(path, consolidated=None if (path / ".zmetadata").exists() or (path / "zarr.json").exists()
                            else False)
    return xr.open_dataset(path)


def test_every_command_ran(written):
    root, codes, files = written
    assert codes == dict.fromkeys(RUNS, 0)
    names = {str(p.relative_to(root)) for p in files}
    assert {"simulate.nc", "simulate.zarr", "bifurcation.nc", "jumps.nc", "lyapunov.nc", "phase.F=50.nc",
            "phase.F=100.nc", "frf.nc", "frf.sweeps.nc", "stability.nc", "chart/chart.zarr", "dimensional.nc"} <= names


def test_every_file_opens_without_warning_and_has_units(written):
    root, _, files = written
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ds = _open(path)
            ds.load()
        where = path.relative_to(root)
        for name in ds.variables:
            attrs = ds[name].attrs
            assert attrs.get("units"), f"{where}: {name} has no units"
            assert attrs.get("long_name"), f"{where}: {name} has no long_name"
        assert ds.attrs.get("model_name", "").startswith("NVAI."), where
        assert len(ds.attrs.get("fmu_sha256", "")) == 64, where
        ds.close()


def test_units_follow_the_model(written):
    root = written[0]
    nd = xr.open_dataset(root / "simulate.nc")
    assert {nd[v].attrs["units"] for v in nd.variables} == {"1"}  # the nondimensional model
    si = xr.open_dataset(root / "dimensional.nc")
    assert si["time"].attrs["units"] == "s" and si["xH"].attrs["units"] == "m" and si["vH"].attrs["units"] == "m/s"
    assert si.attrs["model_name"] == "NVAI.HIMHASNVAI"
    assert nd.attrs["fmu_sha256"] != si.attrs["fmu_sha256"]


def test_settings_hold_the_resolved_frequency(written):
    root = written[0]
    bif = xr.open_dataset(root / "bifurcation.nc")
    for d in bif["direction"].values:
        assert json.loads(str(bif["settings"].sel(direction=d).values))["omega"] == pytest.approx(1.6903)
    for name in ("lyapunov.nc", "phase.F=50.nc"):
        assert json.loads(xr.open_dataset(root / name).attrs["settings"])["omega"] == pytest.approx(1.6903)
    st = xr.open_dataset(root / "stability.nc")
    params = json.loads(st.attrs["parameters"])
    assert params["krnl2"] == pytest.approx(1.9e-8) and "F" not in params and "Omega" not in params
    sim = json.loads(xr.open_dataset(root / "simulate.nc").attrs["parameters"])
    assert sim["F"] == 300.0 and sim["krnl2"] == pytest.approx(1.9e-8) and sim["Omega"] == pytest.approx(1.6903)
    frf = xr.open_dataset(root / "frf.nc")
    assert json.loads(frf.attrs["settings"])["F"] == 100.0
