"""The paper as one task graph on a Dask ``LocalCluster`` of several worker processes gives the
serial run's results bit for bit: every dataset and chart store of ``data/`` (every array) and the
summary's numbers, verdicts and sources, and every figure, byte for byte. Small grids (``TINY``), so that it runs in about a minute;
``stability --scheduler`` gives the chart of one in-process call."""
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pysweep.app import paper

TINY = dict(frf_sweep=5, frf_transient=40, frf_periods=5, stability_F=20, stability_Omega=9,
            fig4_F=7, fig4_lyap=50, fig5_F=7, fig5_lyap=50, fig6_lyap=60, fig6_periods=120, transient=40, periods=8,
            chart_Omega=3, chart_F=4, chart_transient=30, chart_periods=8, chart_lyap=40,
            study_Omega=3, study_F=4, study_bif_F=7, study_bif_lyap=30)
TIMING = ("wall_time", "timings", "time_s")  # what may differ between two runs: how long they took


def _without_timings(x):
    if isinstance(x, dict):
        return {k: _without_timings(v) for k, v in x.items() if not any(t in k for t in TIMING)}
    if isinstance(x, list):
        return [_without_timings(v) for v in x]
    return x


def _datasets(out: Path) -> dict:
    files = sorted((out / "data").rglob("*.nc")) + sorted((out / "data").rglob("*.zarr"))
    data = {}
    for f in files:
        opened = xr.open_zarr(f, mask_and_scale=False) if f.suffix == ".zarr" else xr.open_dataset(f, mask_and_scale=False)
        with opened as ds:
            data[str(f.relative_to(out))] = {v: ds[v].values.copy() for v in ds.variables if "wall_time" not in v}
    return data


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=3, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


def test_paper_on_a_local_cluster_equals_the_serial_run(tmp_path, cluster, monkeypatch):
    monkeypatch.setattr(paper, "CONVERGENCE_GRID", (20, 9))  # Fig. 3's H = 3 vs H = 5 check, small too
    runs = {}
    for name, kw in (("serial", dict(workers=1)), ("dask", dict(scheduler=cluster.scheduler_address))):
        runs[name] = paper.reproduce_paper(tmp_path / name, settings=TINY, progress=False,
                                           trace=tmp_path / f"{name}.trace.json", **kw)
    assert not (tmp_path / "serial.trace.json").exists()  # (a serial run is no task graph)
    trace = json.loads((tmp_path / "dask.trace.json").read_text())
    tasks = [n for n in trace["nodes"] if n["kind"] == "task"]
    assert len({n["worker"] for n in tasks}) >= 2  # the work was spread over the cluster's processes
    names = {n["name"] for n in tasks}
    assert {"Lyapunov chart", "stability chart columns", "fig4 sweeps", "fig4 spectra", "onset", "study jumps",
            "fig2 frf", "exposure"} <= names, names
    summaries = {k: json.loads((tmp_path / k / "summary.json").read_text()) for k in runs}
    for key in ("numbers", "checks", "sources"):
        assert _without_timings(summaries["serial"][key]) == _without_timings(summaries["dask"][key]), key
    serial, dask = (_datasets(tmp_path / k) for k in runs)
    assert set(serial) == set(dask) and len(serial) >= 15
    for f in serial:
        assert set(serial[f]) == set(dask[f]), f
        for v, a in serial[f].items():
            b = dask[f][v]
            same = np.array_equal(a, b, equal_nan=True) if a.dtype.kind in "fc" else np.array_equal(a, b)
            assert same, f"{f}: {v}"
    assert [c.as_dict() for c in runs["serial"].checks] == [c.as_dict() for c in runs["dask"].checks]
    assert [p.name for p in runs["serial"].figures] == [p.name for p in runs["dask"].figures]
    for f in runs["serial"].figures:  # drawn on the workers, the same figures byte for byte
        assert f.read_bytes() == (tmp_path / "dask" / f.name).read_bytes(), f.name


def test_stability_on_a_scheduler_equals_one_call(tmp_path, cluster):
    from pysweep.charts.stability_chart import stability_chart
    from pysweep.cli import main

    out = tmp_path / "s.nc"
    assert main(["stability", "--F", "0:500:30", "--Omega", "1.4:2:45", "--n-harmonics", "3", "--scheduler",
                 cluster.scheduler_address, "--out", str(out), "--no-progress"]) == 0
    here = stability_chart("nondimensional", F=np.linspace(0, 500, 30), Omega=np.linspace(1.4, 2, 45), n_harmonics=3)
    with xr.open_dataset(out) as ds:
        assert json.loads(ds.attrs["settings"])["tasks"] == 3  # 45 columns in blocks of 20
        for name, var in here.to_dataset().data_vars.items():
            np.testing.assert_array_equal(ds[name].values, var.values, err_msg=name)
