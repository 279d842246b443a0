"""Charts run serially, on local processes and on a Dask LocalCluster give identical arrays; a
killed run resumes; a store of other settings is refused; an unreachable scheduler is named."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from pysweep.charts.lyapunov_chart import lyapunov_chart
from pysweep.errors import InputError
from pysweep.runner.execution import StoreMismatchError

SMALL = dict(omegas=np.linspace(1.6, 1.8, 3), F_values=np.linspace(150, 400, 4), n_transient=60, n_periods=10,
             n_lyapunov=60)
VARS = ("classification", "lambda_max", "exponents", "amplitude", "period")


def _arrays(ds):
    return {v: ds[v].values for v in VARS}


def _assert_identical(a, b):
    for v in VARS:
        np.testing.assert_array_equal(a[v], b[v], err_msg=v)


@pytest.fixture(scope="module")
def serial(fmus):
    return lyapunov_chart(fmus["nondimensional"], **SMALL)


def test_serial_chart_is_complete(serial):
    assert serial.success, serial.message
    assert serial.dataset["classification"].shape == (2, 3, 4)
    assert set(np.unique(serial.dataset["classification"].values)) <= {0, 1, 2}


def test_local_processes_give_identical_arrays(fmus, serial, tmp_path):
    par = lyapunov_chart(fmus["nondimensional"], **SMALL, workers=2, store=tmp_path / "p.zarr")
    _assert_identical(_arrays(serial.dataset), _arrays(par.dataset))


def test_dask_local_cluster_gives_identical_arrays(fmus, serial, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            dask = lyapunov_chart(fmus["nondimensional"], **SMALL, scheduler=cluster.scheduler_address)
            assert client.status == "running"
    _assert_identical(_arrays(serial.dataset), _arrays(dask.dataset))


def test_store_with_other_settings_is_refused_and_kept(fmus, tmp_path):
    store = tmp_path / "s.zarr"
    first = lyapunov_chart(fmus["nondimensional"], **SMALL, store=store)
    with pytest.raises(StoreMismatchError) as info:
        lyapunov_chart(fmus["nondimensional"], **{**SMALL, "n_lyapunov": 61}, store=store)
    assert "n_periods" in str(info.value) and "--fresh" in str(info.value)
    again = lyapunov_chart(fmus["nondimensional"], **SMALL, store=store)  # same settings: all resumed
    assert again.n_computed == 0 and again.n_resumed == 3
    _assert_identical(_arrays(first.dataset), _arrays(again.dataset))


def test_unreachable_scheduler_is_a_clear_error(fmus):
    with pytest.raises(InputError, match="could not be reached") as info:
        lyapunov_chart(fmus["nondimensional"], **SMALL, scheduler="tcp://127.0.0.1:1")
    assert "omit --scheduler" in str(info.value)


@pytest.mark.parametrize("bad, match", [(dict(omegas=[]), "0 points"), (dict(F_values=[3, 2, 1]), "increasing"),
                                        (dict(n_transient=-1), "n_transient")])
def test_bad_grids_are_refused(fmus, bad, match):
    with pytest.raises(InputError, match=match):
        lyapunov_chart(fmus["nondimensional"], **{**SMALL, **bad})


def test_killed_chart_resumes_to_the_uninterrupted_result(fmus, tmp_path):
    """SIGKILL once a column is stored, then the same command again: it resumes the stored columns,
    computes the rest, and the chart equals the uninterrupted one. Six columns of 200 Lyapunov
    periods, so that the kill lands half-way on a quiet machine too."""
    settings = dict(omegas=np.linspace(1.6, 1.8, 6), F_values=np.linspace(150, 400, 4), n_transient=60,
                    n_periods=10, n_lyapunov=200)
    reference = lyapunov_chart(fmus["nondimensional"], **settings)
    store = tmp_path / "k.zarr"
    cmd = [sys.executable, "-m", "pysweep.cli", "chart", "--fmu", str(fmus["nondimensional"]),
           "--Omega", "1.6:1.8:6", "--F", "150:400:4", "--n-transient", "60", "--n-periods", "10",
           "--n-lyapunov", "200", "--store", str(store), "--out", str(tmp_path / "fig"), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        time.sleep(0.02)
        if (store / "column_done").exists():
            try:
                done = xr.open_zarr(store, consolidated=False)["column_done"].values
            except Exception:
                continue
            if done.sum() >= 1:
                break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = xr.open_zarr(store, consolidated=False)["column_done"].values
    assert 1 <= done.sum() < 6, done  # really interrupted half-way
    out = subprocess.run(cmd + ["--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["n_resumed"] == int(done.sum()) and summary["n_computed"] == 6 - int(done.sum()), out.stderr
    _assert_identical(_arrays(reference.dataset), _arrays(xr.open_zarr(store, consolidated=False)))


def test_store_of_another_grid_is_refused(fmus, tmp_path):
    """A grid that does not fit the store's chunks (other Ω columns or F values) is refused, and
    the stored columns stay as they were."""
    store = tmp_path / "g.zarr"
    lyapunov_chart(fmus["nondimensional"], **SMALL, store=store)
    before = xr.open_zarr(store, consolidated=False)["classification"].values.copy()
    with pytest.raises(StoreMismatchError, match="omegas"):
        lyapunov_chart(fmus["nondimensional"], **{**SMALL, "omegas": np.linspace(1.6, 1.8, 4)}, store=store)
    with pytest.raises(StoreMismatchError, match="F_values"):
        lyapunov_chart(fmus["nondimensional"], **{**SMALL, "F_values": np.linspace(150, 400, 5)}, store=store)
    np.testing.assert_array_equal(xr.open_zarr(store, consolidated=False)["classification"].values, before)


def _children(pid: int) -> set[int]:
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                out.add(int(d))
    return out


def test_one_sigint_stops_every_worker_keeps_finished_columns_and_exits_130(fmus, tmp_path):
    """Issue 9 item 5: one Ctrl-C to `pysweep chart --workers 2` used to be ignored twice, then left
    a worker and the resource tracker running. Now: exit 130 within 10 s, no child left, the
    columns finished before the signal are in the store."""
    store = tmp_path / "i.zarr"
    cmd = [sys.executable, "-m", "pysweep.cli", "chart", "--fmu", str(fmus["nondimensional"]),
           "--Omega", "1.6:1.8:8", "--F", "150:400:4", "--n-transient", "60", "--n-periods", "10",
           "--n-lyapunov", "200", "--workers", "2", "--store", str(store), "--out", str(tmp_path / "fig"),
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: set[int] = set()
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
        seen |= _children(proc.pid)
        if (store / "column_done").exists():
            try:
                if xr.open_zarr(store)["column_done"].values.sum() >= 1:
                    break
            except Exception:
                continue
    assert proc.poll() is None, proc.communicate()[1][-2000:]
    assert len(seen) >= 2, seen  # the workers (and the resource tracker) were there
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "interrupted" in err
    for _ in range(50):  # reaped by the parent before it exited; allow the kernel a moment
        alive = [pid for pid in seen if os.path.exists(f"/proc/{pid}")]
        if not alive:
            break
        time.sleep(0.1)
    assert not alive, alive
    done = xr.open_zarr(store)["column_done"].values
    assert 1 <= done.sum() < 8, done  # interrupted half-way, finished columns kept
    classes = xr.open_zarr(store, mask_and_scale=False)["classification"].values
    assert (classes[:, done] >= 0).all()


def _worker_pid(item):
    time.sleep(0.05)
    return os.getpid()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_worker_pool_block_reuses_one_pool_and_stops_it():
    from pysweep.runner.execution import run_columns, worker_pool

    seen = []
    with worker_pool(2):
        for _ in range(3):
            got = {}
            run_columns(_worker_pid, [(i, i) for i in range(6)], workers=2, on_result=got.__setitem__)
            seen.append(set(got.values()))
        other = {}  # another worker count gets a pool of its own
        run_columns(_worker_pid, [(i, i) for i in range(3)], workers=3, on_result=other.__setitem__)
    pids = set().union(*seen)
    assert len(pids) <= 2 and os.getpid() not in pids  # one pool of two workers served all three calls
    assert not pids & set(other.values())
    deadline = time.time() + 10
    while any(_alive(p) for p in pids | set(other.values())) and time.time() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids | set(other.values()))  # stopped with the block
    after = {}
    run_columns(_worker_pid, [(i, i) for i in range(4)], workers=2, on_result=after.__setitem__)
    assert not set(after.values()) & pids  # outside the block each call has its own pool again


def test_worker_pool_refuses_bad_counts():
    from pysweep.runner.execution import worker_pool

    with pytest.raises(InputError, match="workers"):
        with worker_pool(0):
            pass


def test_charts_in_a_worker_pool_block_equal_separate_pools(fmus, serial):
    from pysweep.runner.execution import worker_pool

    with worker_pool(2):
        a = lyapunov_chart(fmus["nondimensional"], **SMALL, workers=2)
        b = lyapunov_chart(fmus["nondimensional"], **SMALL, parameters={"krnl2": 2.7e-8}, workers=2)
        c = lyapunov_chart(fmus["nondimensional"], **SMALL, workers=2)
    _assert_identical(_arrays(a.dataset), _arrays(serial.dataset))
    _assert_identical(_arrays(c.dataset), _arrays(serial.dataset))
    alone = lyapunov_chart(fmus["nondimensional"], **SMALL, parameters={"krnl2": 2.7e-8})
    _assert_identical(_arrays(b.dataset), _arrays(alone.dataset))


def _sleeper(item):
    time.sleep(item)
    return os.getpid()


def test_an_error_in_a_worker_pool_block_does_not_wait_for_background_work():
    from pysweep.runner.execution import submit, worker_pool

    t0 = time.time()
    with pytest.raises(RuntimeError, match="boom"):
        with worker_pool(2):
            futures = [submit(_sleeper, 60, workers=2) for _ in range(2)]
            assert all(f is not None for f in futures)
            futures[0].running() or time.sleep(1)
            raise RuntimeError("boom")
    assert time.time() - t0 < 30  # the 60 s tasks were stopped, not awaited
    assert submit(_sleeper, 1, workers=2) is None  # outside a block: the caller runs it itself
