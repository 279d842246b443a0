"""Every results file is written atomically (issue 9 item 4): a kill during a write keeps the
previous file readable; a ``.zarr`` path that is not a Zarr store is never replaced; Zarr outputs
open in xarray without a warning."""
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pysweep.errors import InputError
from pysweep.results import atomic_output, write_dataset


def _dataset(value: float, n: int = 10):
    return xr.Dataset({"x": (("time",), np.full(n, value))}, coords={"time": np.arange(n, dtype=float),
                                                                      "name": ("time", [f"s{i}" for i in range(n)])},
                      attrs={"version": value})


@pytest.mark.parametrize("name", ["r.nc", "r.zarr"])
def test_write_dataset_round_trips_and_replaces(tmp_path, name):
    path = write_dataset(_dataset(1.0), tmp_path / name)
    write_dataset(_dataset(2.0), path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = xr.open_zarr(path) if name.endswith(".zarr") else xr.open_dataset(path)
        assert float(ds["x"][0]) == 2.0 and ds.attrs["version"] == 2.0
        ds.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_folder_called_zarr_that_is_not_a_store_is_never_replaced(tmp_path):
    folder = tmp_path / "x.zarr"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not a Zarr store"):
        write_dataset(_dataset(1.0), folder)
    assert (folder / "notes.txt").read_text() == "mine" and len(list(tmp_path.iterdir())) == 1


def test_a_folder_called_nc_is_not_replaced(tmp_path):
    (tmp_path / "r.nc").mkdir()
    with pytest.raises(InputError, match="is a folder"):
        write_dataset(_dataset(1.0), tmp_path / "r.nc")
    assert (tmp_path / "r.nc").is_dir()


def test_a_failed_write_keeps_the_previous_file_and_leaves_nothing(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_output(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["r.csv"]


KILLED_WRITER = textwrap.dedent("""
    import sys
    import numpy as np
    from pysweep.app.simulate import SimulationResult
    n = 400_000
    res = SimulationResult(time=np.arange(n, dtype=float), values={{"x": np.full(n, 2.0), "v": np.full(n, 2.0)}},
                           fmu_path={fmu!r}, fmi_type="CoSimulation", parameters={{}}, start_values={{}})
    print("ready", flush=True)
    while True:
        res.write({path!r})
""")


@pytest.mark.parametrize("name", ["r.nc", "r.csv", "r.zarr"])
def test_kill_during_simulate_output_keeps_a_readable_file(tmp_path, name, fmus):
    """SimulationResult.write (what `pysweep simulate --output` calls) killed at several moments:
    the file always reads back whole (the previous version or the new one)."""
    from pysweep.app.simulate import SimulationResult

    path = tmp_path / name
    fmu = tmp_path / "m.fmu"  # the attributes describe the model and hash the file: a real FMU
    fmu.write_bytes(Path(fmus["linear"]).read_bytes())
    n = 1000
    SimulationResult(time=np.arange(n, dtype=float), values={"x": np.ones(n), "v": np.ones(n)}, fmu_path=fmu,
                     fmi_type="CoSimulation", parameters={}, start_values={}).write(path)
    script = tmp_path / "w.py"
    script.write_text(KILLED_WRITER.format(path=str(path), fmu=str(fmu)))
    for delay in (0.05, 0.3, 0.7):
        proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        time.sleep(delay)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        if name.endswith(".csv"):
            data = np.loadtxt(path, delimiter=",", skiprows=1)
            assert data.shape in ((1000, 3), (400_000, 3))
            x = data[:, 1]
        else:
            with (xr.open_zarr(path) if name.endswith(".zarr") else xr.open_dataset(path)) as ds:
                x = ds["x"].values
            assert x.shape in ((1000,), (400_000,))
        assert np.all(x == x[0]) and x[0] in (1.0, 2.0)
    # leftovers of the killed writers are hidden and removed by the next write
    SimulationResult(time=np.arange(3.0), values={"x": np.ones(3), "v": np.ones(3)}, fmu_path=fmu,
                     fmi_type="CoSimulation", parameters={}, start_values={}).write(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "w.py", "m.fmu"])
