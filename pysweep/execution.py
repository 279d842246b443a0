"""Running independent columns of a chart: serially, on local worker processes, or on a Dask
distributed cluster, writing each column to a resumable Zarr store as it completes.

Columns are independent by construction (each starts from the FMU's start state), so every
executor gives bit-for-bit the same arrays as the serial run. Only the calling process writes the
store, so writes never race.
"""
from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from pysweep.errors import InputError, PysweepError
from pysweep.metadata import describe


class StoreMismatchError(PysweepError):
    """A results store was written with other settings; mixing would give a wrong chart."""

    def __init__(self, path: Path, differences: dict):
        self.path, self.differences = path, differences
        listed = "; ".join(f"{k}: stored {a!r}, now {b!r}" for k, (a, b) in list(differences.items())[:6])
        super().__init__(
            f"the store {path} holds results computed with other settings ({listed})",
            value=str(path), rule="a store is resumed only with the settings it was started with",
            fix=f"re-run with the same settings to resume, or start fresh: delete {path}, "
            "pass --fresh, or choose another --store",
        )


def _settings_diff(stored: dict, current: dict) -> dict:
    keys = sorted(set(stored) | set(current))
    return {k: (stored.get(k), current.get(k)) for k in keys if stored.get(k) != current.get(k)}


@dataclass
class ColumnStore:
    """A Zarr store of a chart: one chunk per column along ``column_dim``, a ``column_done`` flag
    per column, and the settings (JSON) in the attributes.

    ``open(path, template, settings)`` creates the store from ``template`` (an xarray Dataset of
    the full chart filled with NaN/defaults) or reopens it, refusing other settings.
    """

    path: Path
    column_dim: str
    settings: dict

    @classmethod
    def open(cls, path, template, settings: dict, *, column_dim: str, fresh: bool = False) -> ColumnStore:
        import shutil


        path = Path(path)
        settings_json = json.loads(json.dumps(settings, sort_keys=True, default=str))
        if path.exists() and fresh:
            shutil.rmtree(path)
        if path.exists():
            try:
                stored = xr.open_zarr(path, consolidated=False)
            except Exception as exc:
                raise InputError(f"{path} exists but is not a readable results store ({exc})", value=str(path),
                                 rule="--store names a Zarr store written by pysweep, or a new path",
                                 fix=f"delete {path} or choose another --store") from exc
            previous = json.loads(stored.attrs.get("settings", "{}"))
            diff = _settings_diff(previous, settings_json)
            if diff:
                raise StoreMismatchError(path, diff)
            if "column_done" not in stored:
                raise InputError(f"{path} is not a chart store (no column_done)", value=str(path),
                                 fix=f"delete {path} or choose another --store")
            return cls(path, column_dim, settings_json)
        n = template.sizes[column_dim]
        ds = template.copy()
        ds["column_done"] = ((column_dim,), np.zeros(n, dtype=bool))
        ds.attrs["settings"] = json.dumps(settings_json, sort_keys=True)
        ds = describe(ds, template.attrs.get("fmu_path"))  # units, long_name (pysweep.metadata)
        encoding = {}
        for name, var in ds.data_vars.items():
            if column_dim in var.dims:
                encoding[name] = {"chunks": tuple(1 if d == column_dim else ds.sizes[d] for d in var.dims)}
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".creating-{os.getpid()}")
        # Zarr format 2: its string coordinates (direction names) are specified, unlike format 3's
        ds.to_zarr(tmp, mode="w", encoding=encoding, consolidated=False, zarr_format=2)
        os.replace(tmp, path)
        return cls(path, column_dim, settings_json)

    def done(self) -> np.ndarray:

        with xr.open_zarr(self.path, consolidated=False) as ds:
            return ds["column_done"].values.copy()

    def write_column(self, index: int, column) -> None:
        """Write one column (a Dataset whose variables have ``column_dim`` of length 1), then mark
        it done: a column interrupted mid-write is not marked and is recomputed on resume."""

        region = {self.column_dim: slice(index, index + 1)}
        data = column.drop_vars([v for v in column.coords if self.column_dim not in column[v].dims])
        data = data.drop_vars([v for v in data.data_vars if self.column_dim not in data[v].dims])
        data.to_zarr(self.path, region=region, consolidated=False)
        flag = xr.Dataset({"column_done": ((self.column_dim,), np.array([True]))})
        flag.to_zarr(self.path, region=region, consolidated=False)

    def load(self):

        with xr.open_zarr(self.path, consolidated=False) as ds:
            return ds.load()


def connect_dask(scheduler: str, timeout: float = 10.0):
    """A dask.distributed Client for ``scheduler`` (an address like tcp://127.0.0.1:8786, or a
    Client/LocalCluster object), with a clear error when it cannot be reached."""
    from distributed import Client

    if not isinstance(scheduler, str):
        return scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise InputError(
            f"the Dask scheduler at {scheduler} could not be reached within {timeout:g} s ({exc})",
            value=scheduler, rule="--scheduler is the address of a running dask scheduler",
            fix="start one (dask scheduler; dask worker ADDRESS) and pass its address, "
            "or omit --scheduler to use local processes",
        ) from exc


def run_columns(task: Callable, items: Iterable, *, workers: int | None = 1, scheduler=None,
                on_result: Callable[[int, object], None], progress: bool = False,
                description: str = "columns") -> None:
    """Run ``task(item)`` for each (index, item) of ``items`` and call ``on_result(index, value)``
    in the calling process as each finishes.

    Keywords:
        workers: 1 = serial in this process (default); n > 1 = n local worker processes;
            None = one per CPU. Ignored when ``scheduler`` is given.
        scheduler: a Dask scheduler address or Client: run on that cluster.
        progress: a tqdm bar over the columns.

    ``task`` must be a module-level function (it is pickled to the workers); workers keep their
    FMU instances between columns (see ``pysweep.charts``), so an FMU is loaded once per worker.
    """
    items = list(items)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(items), desc=description, unit="col")

    def finish(index, value):
        on_result(index, value)
        if bar is not None:
            bar.update(1)

    try:
        if scheduler is not None:
            from distributed import as_completed as dask_completed

            client = connect_dask(scheduler)
            owned = isinstance(scheduler, str)
            try:
                futures = {client.submit(task, item, pure=False): index for index, item in items}
                for future in dask_completed(futures):
                    finish(futures[future], future.result())
            finally:
                if owned:
                    client.close()
        elif workers == 1:
            for index, item in items:
                finish(index, task(item))
        else:
            if workers is not None and workers < 1:
                raise InputError(f"workers = {workers} is not a positive count", value=workers,
                                 rule="workers >= 1", fix="--workers 2")
            import multiprocessing

            ctx = multiprocessing.get_context("spawn")  # FMU binaries and fork do not mix well
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(task, item): index for index, item in items}
                for future in as_completed(futures):
                    finish(futures[future], future.result())
    finally:
        if bar is not None:
            bar.close()
