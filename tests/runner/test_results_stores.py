"""Chart stores trust nothing they read back (issue 9 item 4): every corruption of a finished
column is recomputed or the store is refused with a message, never read back as a value; one
writer at a time; ``--fresh`` deletes only a pysweep store; no leftover folders."""
import json
import os
import shutil
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
import xarray as xr
import zarr

from pysweep.errors import InputError
from pysweep.runner.execution import (
    ColumnStore,
    StoreCorruptError,
    StoreInUseError,
    StoreMismatchError,
    check_execution,
    column_checksum,
    is_column_store,
)

SETTINGS = {"grid": "test", "n": 3}
N_OMEGA, N_F, N_EXP = 3, 4, 3


def template(omegas=None, F=None):
    omegas = np.linspace(1.4, 2.0, N_OMEGA) if omegas is None else omegas
    F = np.linspace(0, 300, N_F) if F is None else F
    shape = (2, len(omegas), len(F))
    return xr.Dataset(
        {"classification": (("direction", "Omega", "F"), np.full(shape, -1, np.int8)),
         "lambda_max": (("direction", "Omega", "F"), np.full(shape, np.nan)),
         "exponents": (("direction", "Omega", "F", "exponent"), np.full(shape + (N_EXP,), np.nan)),
         "period": (("direction", "Omega", "F"), np.zeros(shape, np.int16))},
        coords={"direction": ["forward", "backward"], "Omega": omegas, "F": F, "exponent": np.arange(1, N_EXP + 1)})


def column(t, i: int, seed: int) -> xr.Dataset:
    """Column ``i`` with values that differ from column to column and are never the fill values:
    classes 0 (periodic) and 2, positive periods, finite exponents."""
    rng = np.random.default_rng(seed)
    col = t.isel(Omega=slice(i, i + 1)).copy(deep=True)
    col["classification"].values[:] = rng.choice([0, 2], size=col["classification"].shape)
    col["classification"].values[0, 0, 0] = 0
    col["lambda_max"].values[:] = rng.normal(size=col["lambda_max"].shape)
    col["exponents"].values[:] = rng.normal(size=col["exponents"].shape)
    col["period"].values[:] = rng.integers(1, 5, size=col["period"].shape)
    return col


@pytest.fixture
def finished(tmp_path):
    """A store with every column written and closed; returns (path, the columns)."""
    path = tmp_path / "chart.zarr"
    t = template()
    cols = {i: column(t, i, seed=i) for i in range(N_OMEGA)}
    with ColumnStore.open(path, t, SETTINGS, column_dim="Omega") as store:
        for i, c in cols.items():
            store.write_column(i, c)
    return path, cols


def reopen(path):
    return ColumnStore.open(path, template(), SETTINGS, column_dim="Omega")


def _chunk(path, var, i):
    """The chunk file of column ``i`` of ``var`` (one chunk per column along Omega)."""
    dims = json.loads((path / var / ".zattrs").read_text())["_ARRAY_DIMENSIONS"]
    return path / var / ".".join(str(i) if d == "Omega" else "0" for d in dims)


def test_a_finished_store_resumes_with_every_column_and_its_values(finished):
    path, cols = finished
    with reopen(path) as store:
        assert store.done().all() and not store.recomputed
        ds = store.load()
    for i, c in cols.items():
        for v in ("classification", "lambda_max", "exponents", "period"):
            np.testing.assert_array_equal(ds[v].isel(Omega=[i]).values, c[v].values, err_msg=v)
    assert ds["classification"].dtype == np.int8


def test_store_opens_in_xarray_without_warnings_and_declares_missing_values(finished):
    path, _ = finished
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = xr.open_zarr(path)  # consolidated metadata, format 2: no warning
        raw = xr.open_zarr(path, mask_and_scale=False)
    assert raw["classification"].attrs["_FillValue"] == -1 and raw["period"].attrs["_FillValue"] == -1
    assert np.isnan(raw["lambda_max"].attrs["_FillValue"])
    assert ds["column_done"].values.all()


@pytest.mark.parametrize("var", ["classification", "lambda_max", "exponents", "period", "column_checksum"])
@pytest.mark.parametrize("how", ["delete", "truncate"])
def test_damaged_chunk_of_a_finished_column_is_recomputed(finished, var, how):
    path, cols = finished
    chunk = _chunk(path, var, 1)
    assert chunk.is_file(), chunk
    if how == "delete":
        chunk.unlink()
    else:
        chunk.write_bytes(chunk.read_bytes()[: max(1, chunk.stat().st_size // 2)])
    with reopen(path) as store:
        assert store.done().tolist() == [True, False, True]
        assert set(store.recomputed) == {1}
        ds = store.load()
        assert not ds["column_done"].values[1]  # never "all columns computed" with a damaged column
        store.write_column(1, cols[1])  # the recomputation repairs it
    with reopen(path) as store:
        assert store.done().all() and not store.recomputed
        np.testing.assert_array_equal(store.load()[var if var != "column_checksum" else "period"].isel(Omega=[1]).values,
                                      cols[1][var if var != "column_checksum" else "period"].values)


def test_a_deleted_classification_chunk_never_reads_as_periodic(finished):
    """The issue's case: a lost chunk read back as 0 = periodic. Now it reads as -1 (missing), and
    the column is not done."""
    path, _ = finished
    _chunk(path, "classification", 0).unlink()
    with reopen(path) as store:
        ds = store.load()
    assert (ds["classification"].isel(Omega=0).values == -1).all()
    assert not ds["column_done"].values[0]


def test_swapped_chunks_are_recomputed(finished):
    path, _ = finished
    a, b = _chunk(path, "classification", 0), _chunk(path, "classification", 2)
    tmp = a.with_name("swap")
    a.rename(tmp), b.rename(a), tmp.rename(b)
    with reopen(path) as store:
        assert store.done().tolist() == [False, True, False] and set(store.recomputed) == {0, 2}


def test_deleted_done_flag_means_not_done(finished):
    path, _ = finished
    _chunk(path, "column_done", 2).unlink()
    with reopen(path) as store:
        assert store.done().tolist() == [True, True, False]


def _edit_metadata(path, key, change, consolidated=True):
    own = json.loads((path / key).read_text())
    change(own)
    (path / key).write_text(json.dumps(own))
    if consolidated:
        meta = json.loads((path / ".zmetadata").read_text())
        change(meta["metadata"][key])
        (path / ".zmetadata").write_text(json.dumps(meta))


@pytest.mark.parametrize("damage, match", [
    (lambda p: shutil.rmtree(p / "lambda_max"), "lambda_max"),
    (lambda p: _edit_metadata(p, "classification/.zarray", lambda m: m.update(fill_value=0)), "fill value"),
    (lambda p: _edit_metadata(p, "period/.zarray", lambda m: m.update(fill_value=0)), "fill value"),
    (lambda p: _edit_metadata(p, "lambda_max/.zarray", lambda m: m.update(fill_value=0.0)), "fill value"),
    (lambda p: _edit_metadata(p, "classification/.zarray", lambda m: m.update(fill_value=0), consolidated=False),
     "consolidated"),
    (lambda p: _edit_metadata(p, "period/.zarray", lambda m: m.update(dtype="<i4")), "dtype"),
    (lambda p: _edit_metadata(p, "exponents/.zarray", lambda m: m.update(chunks=[2, 3, 4, 3])), "chunks"),
    (lambda p: _edit_metadata(p, ".zattrs", lambda m: m.pop("pysweep_store_version")), "version"),
])
def test_structural_damage_is_refused_with_a_message(finished, damage, match):
    path, _ = finished
    damage(path)
    with pytest.raises(StoreCorruptError, match=match) as info:
        reopen(path)
    assert "--fresh" in str(info.value)
    assert is_column_store(path)  # refused, not deleted


def test_doubled_F_coordinate_is_refused(finished):
    path, _ = finished
    F = zarr.open_array(str(path / "F"), mode="r+", zarr_format=2)
    values = F[:]
    values[1] = values[0]
    F[:] = values
    with pytest.raises(StoreCorruptError, match="coordinate F"):
        reopen(path)


def test_other_settings_are_refused(finished):
    path, _ = finished
    with pytest.raises(StoreMismatchError, match="n: stored 3, now 4"):
        ColumnStore.open(path, template(), {**SETTINGS, "n": 4}, column_dim="Omega")


def test_checksum_covers_the_coordinate_and_every_byte():
    data = {"a": np.arange(4.0), "b": np.array([1, 2], np.int8)}
    ref = column_checksum(data, 1.5)
    assert column_checksum(data, 1.6) != ref
    assert column_checksum({**data, "a": np.array([0, 1, 2, 3.0000000000000004])}, 1.5) != ref
    assert column_checksum({"a": data["a"], "b": data["b"].astype(np.int16)}, 1.5) != ref
    assert column_checksum(dict(data), 1.5) == ref


# -- one writer, no leftovers -------------------------------------------------------------------

def test_a_second_writer_is_refused_with_the_pid(tmp_path):
    path = tmp_path / "s.zarr"
    with ColumnStore.open(path, template(), SETTINGS, column_dim="Omega"):
        with pytest.raises(StoreInUseError, match=f"in use by PID {os.getpid()}"):
            ColumnStore.open(path, template(), SETTINGS, column_dim="Omega", fresh=True)
        assert is_column_store(path)
    with ColumnStore.open(path, template(), SETTINGS, column_dim="Omega") as store:  # released on close
        assert not store.done().any()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.zarr"]


def test_a_symlinked_or_foreign_lock_file_is_refused_and_kept(tmp_path):
    path = tmp_path / "s.zarr"
    precious = tmp_path / "precious.txt"
    precious.write_text("my thesis\n")
    lock = tmp_path / ".s.zarr.lock"
    lock.symlink_to(precious)
    with pytest.raises(InputError, match="is a symbolic link"):
        ColumnStore.open(path, template(), SETTINGS, column_dim="Omega")
    lock.unlink()
    lock.write_text("notes, not a pid\n")
    with pytest.raises(InputError, match="not a pysweep lock file"):
        ColumnStore.open(path, template(), SETTINGS, column_dim="Omega")
    assert precious.read_text() == "my thesis\n" and lock.read_text() == "notes, not a pid\n"
    assert not path.exists()


WRITER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {root!r})
    from tests.runner.test_results_stores import template, column
    from pysweep.runner.execution import ColumnStore, StoreInUseError
    from pathlib import Path
    run, barrier = int(sys.argv[1]), Path(sys.argv[2])
    (barrier / f"ready-{{run}}").touch()
    deadline = time.time() + 60
    while len(list(barrier.iterdir())) < 3 and time.time() < deadline:  # all imported: race now
        pass
    try:
        store = ColumnStore.open({path!r}, template(), {{"run": run}}, column_dim="Omega", fresh=True)
    except StoreInUseError as exc:
        print("refused", exc.pid)
        sys.exit(0)
    t = template()
    for i in range(3):
        store.write_column(i, column(t, i, seed=100 * run + i))
        time.sleep(0.3)
    store.close()
    print("wrote", run)
""")


def test_concurrent_fresh_starts_give_one_writer_and_no_leftovers(tmp_path):
    path = tmp_path / "c.zarr"
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    script = tmp_path / "writer.py"
    script.write_text(WRITER.format(root=root, path=str(path)))
    barrier = tmp_path / "barrier"
    barrier.mkdir()
    procs = [subprocess.Popen([sys.executable, str(script), str(run), str(barrier)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for run in range(3)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    lines = [o[0].strip() for o in outs]
    winners = [int(line.split()[1]) for line in lines if line.startswith("wrote")]
    refused = [line for line in lines if line.startswith("refused")]
    assert len(winners) == 1 and len(refused) == 2, lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["barrier", "c.zarr", "writer.py"]  # no .creating-PID, no lock
    with ColumnStore.open(path, template(), {"run": winners[0]}, column_dim="Omega") as store:  # not mixed
        assert store.done().all() and not store.recomputed
        ds = store.load()
    t = template()
    for i in range(3):
        np.testing.assert_array_equal(ds["lambda_max"].isel(Omega=[i]).values,
                                      column(t, i, seed=100 * winners[0] + i)["lambda_max"].values)


def test_leftovers_of_a_killed_run_are_cleaned_up(tmp_path):
    path = tmp_path / "k.zarr"
    (tmp_path / ".k.zarr.creating-99999999").mkdir()
    (tmp_path / ".k.zarr.lock").write_text("99999999\n")  # no process holds it
    with ColumnStore.open(path, template(), SETTINGS, column_dim="Omega"):
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.zarr"]


# -- --fresh deletes only a store, and only after the arguments are valid ------------------------

def _user_folder(tmp_path):
    folder = tmp_path / "mine.zarr"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    return folder


@pytest.mark.parametrize("fresh", [False, True])
def test_a_folder_that_is_not_a_store_is_refused_and_kept(tmp_path, fresh):
    folder = _user_folder(tmp_path)
    with pytest.raises(InputError, match="not a pysweep chart store; nothing was changed or deleted"):
        ColumnStore.open(folder, template(), SETTINGS, column_dim="Omega", fresh=fresh)
    assert (folder / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.zarr"]


def test_a_file_is_refused_and_kept(tmp_path):
    f = tmp_path / "notes.zarr"
    f.write_text("x")
    with pytest.raises(InputError, match="is a file"):
        ColumnStore.open(f, template(), SETTINGS, column_dim="Omega", fresh=True)
    assert f.read_text() == "x"


def test_fresh_on_a_store_starts_over(finished):
    path, _ = finished
    with ColumnStore.open(path, template(), {"other": 1}, column_dim="Omega", fresh=True) as store:
        assert not store.done().any()


def _cli(capsys, *args):
    from pysweep.cli import main

    code = main(list(args))
    return code, capsys.readouterr().err


@pytest.mark.parametrize("bad", [["--workers", "0"], ["--workers", "-3"], ["--scheduler", "tcp://127.0.0.1:1"],
                                 ["--scheduler", "not a scheduler:x"]])
def test_cli_fresh_with_a_bad_argument_deletes_nothing(finished, tmp_path, bad, capsys):
    path, _ = finished
    folder = _user_folder(tmp_path)
    for store in (path, folder):
        before = sorted(str(p.relative_to(store)) for p in store.rglob("*"))
        code, err = _cli(capsys, "chart", "--store", str(store), "--fresh", "--out", str(tmp_path / "out"), *bad)
        assert code == 2, err
        assert "Traceback" not in err and "pysweep chart: error:" in err
        assert sorted(str(p.relative_to(store)) for p in store.rglob("*")) == before
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("workers, scheduler, match", [
    (0, None, "workers"), (True, None, "workers"), (1.5, None, "workers"),
    (2, "tcp://host", "not a Dask scheduler address"), (2, "ftp://h:1", "not a Dask scheduler address"),
    (2, "tcp://127.0.0.1:1", "could not be reached")])
def test_check_execution_refuses_bad_values(workers, scheduler, match):
    with pytest.raises(InputError, match=match):
        check_execution(workers=workers, scheduler=scheduler, timeout=2)


def test_a_run_whose_lock_file_was_deleted_still_holds_its_store(tmp_path):
    path = tmp_path / "d.zarr"
    with ColumnStore.open(path, template(), SETTINGS, column_dim="Omega") as first:
        first.write_column(0, column(template(), 0, seed=1))
        (tmp_path / ".d.zarr.lock").unlink()  # e.g. a user's clean-up while the run goes on
        for fresh in (False, True):
            with pytest.raises(StoreInUseError, match="d.zarr is in use"):
                ColumnStore.open(path, template(), SETTINGS, column_dim="Omega", fresh=fresh)
        assert is_column_store(path) and first.done()[0]  # nothing removed, the first run's data kept
        first.write_column(1, column(template(), 1, seed=2))
    with ColumnStore.open(path, template(), SETTINGS, column_dim="Omega") as again:  # released on close
        assert again.done()[:2].all() and not again.recomputed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.zarr"]
