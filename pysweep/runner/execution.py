"""Running independent columns of a chart: serially, on local worker processes, or on a Dask
distributed cluster, writing each column to a resumable Zarr store as it completes.

Columns are independent by construction (each starts from the FMU's start state), so every
executor gives bit-for-bit the same arrays as the serial run. Only the calling process writes the
store, so writes never race; a lock per store (``fcntl.flock`` on ``.NAME.lock`` next to it) keeps
a second process out ("in use by PID ...").

A store trusts nothing it reads back. Missing data are explicit: every variable declares its fill
value (-1 for integer classes and counts, NaN for floats), so a lost chunk reads as "missing", never
as "periodic". On resume the store is checked against the settings and the template (coordinates,
variables, dimensions, shapes, dtypes, fill values, chunks, consolidated metadata), and each column
marked done is read back and compared with the checksum written with it: a column that does not
match is recomputed, a store whose structure does not match is refused.

A ``worker_pool(n)`` block keeps one pool of n local processes for every ``run_columns`` call
inside it (``pysweep paper`` runs a dozen charts and sweeps; a pool start costs ~2 s), and
``submit`` starts work on it in the background, so that e.g. a study's bifurcation diagrams run
next to its chart columns and no worker waits.

A ``task_graph(workers, scheduler)`` block makes one run of several analyses one task graph:
their work goes to one executor (local processes or a Dask cluster), analyses started with
``spawn`` / ``concurrently`` run side by side on client threads that take turns, and the run is
recorded (every task and stretch of client code, with its dependencies; ``critical_path``).

One Ctrl-C (SIGINT) stops every worker within a few seconds: workers ignore SIGINT; the parent's
handler sets a flag that the scheduling loop checks every 0.2 s; then the workers are terminated,
the columns already written are kept (a column being written is finished first) and
``KeyboardInterrupt`` is raised.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import gc
import hashlib
import json
import logging
import os
import shutil
import signal
import socket
import stat
import threading
import weakref
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import resource_tracker
from pathlib import Path

import numpy as np
import xarray as xr
import zarr

from pysweep.errors import InputError, PysweepError
from pysweep.metadata import describe
from pysweep.runner.execution_check import check_execution, require_distributed  # noqa: F401 (its API)

log = logging.getLogger(__name__)

STORE_KIND = "pysweep column store"
STORE_VERSION = 2
CHECKSUM = "column_checksum"
DONE = "column_done"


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


class StoreCorruptError(PysweepError):
    """A store's structure (variables, coordinates, shapes, dtypes, fill values) is not the one this
    chart writes: its data cannot be trusted column by column, so it is refused as a whole."""

    def __init__(self, path: Path, problem: str):
        self.path, self.problem = path, problem
        super().__init__(f"the store {path} is damaged or not a store of this chart: {problem}", value=str(path),
                         rule="a store is resumed only if its structure is exactly the one written",
                         fix=f"pass --fresh to start over (deletes {path}), or choose another --store")


class StoreInUseError(PysweepError):
    """Another process holds the store's lock."""

    def __init__(self, path: Path, pid: int | None):
        self.path, self.pid = path, pid
        who = f"PID {pid}" if pid else "another process"
        super().__init__(f"the store {path} is in use by {who}", value=str(path),
                         rule="one run writes a store at a time",
                         fix="wait for that run to finish (or stop it), or choose another --store")


def _settings_diff(stored: dict, current: dict) -> dict:
    keys = sorted(set(stored) | set(current))
    return {k: (stored.get(k), current.get(k)) for k in keys if stored.get(k) != current.get(k)}


def missing_value(dtype) -> object:
    """The declared "missing" fill value of a stored variable: NaN for floats, -1 for signed
    integers (classes, periods, counts), False for flags, "" for strings, 0 for unsigned."""
    dtype = np.dtype(dtype)
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "i":
        return -1
    if dtype.kind == "b":
        return False
    if dtype.kind == "U":
        return ""
    return 0


def _same_fill(a, b) -> bool:
    if a is None or b is None:
        return a is b
    try:
        fa, fb = np.asarray(a), np.asarray(b)
        if fa.dtype.kind in "fc" or fb.dtype.kind in "fc":
            return bool(np.array_equal(fa.astype(float), fb.astype(float), equal_nan=True))
        return bool(fa == fb)
    except (TypeError, ValueError):
        return False


def column_checksum(arrays: dict[str, np.ndarray], coordinate: float) -> str:
    """64-bit hex digest of one column: the variable names, dtypes, shapes and bytes, in name
    order, and the column's coordinate (so swapped columns do not match)."""
    h = hashlib.sha256(np.float64(coordinate).tobytes())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def is_column_store(path) -> bool:
    """Whether ``path`` is a directory holding a Zarr group written by ``ColumnStore`` (read from
    its JSON metadata only; a store of an older pysweep, with ``settings`` and ``column_done``,
    counts too)."""
    path = Path(path)
    try:
        if not (path.is_dir() and (path / ".zgroup").is_file()):
            return False
        attrs = json.loads((path / ".zattrs").read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(attrs, dict):
        return False
    return attrs.get("pysweep_store") == STORE_KIND or ("settings" in attrs and (path / DONE / ".zarray").is_file())


def _lock_path(path: Path) -> Path:
    return path.parent / f".{path.name}.lock"


def _not_a_lock_file(lock: Path, what: str) -> InputError:
    return InputError(f"the store's lock file {lock} is {what}; nothing was changed", value=str(lock),
                      rule="a store's lock file is a plain file pysweep created (a PID line)",
                      fix=f"remove {lock} if it is yours, or choose another --store")


def _open_lock(lock: Path) -> int:
    """The lock file's descriptor: created (O_EXCL), or an existing one that looks like a lock file
    pysweep wrote (a plain file of ours, one link, at most a PID line); never through a link."""
    flags = os.O_RDWR | os.O_CLOEXEC | os.O_NOFOLLOW
    try:
        return os.open(lock, flags | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        pass
    try:
        fd = os.open(lock, flags | os.O_NONBLOCK)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _not_a_lock_file(lock, "a symbolic link") from None
        raise
    st = os.fstat(fd)
    text = os.pread(fd, 64, 0) if stat.S_ISREG(st.st_mode) else b""
    if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1 or st.st_uid != os.geteuid() or st.st_size > 32 \
            or (text.strip() and not text.strip().isdigit()):
        os.close(fd)
        raise _not_a_lock_file(lock, "not a pysweep lock file")
    return fd


def _acquire_lock(path: Path) -> int:
    """Take the store's lock (non-blocking) and write our PID into it; returns the descriptor.

    The lock file is removed on release, so after locking we check that the path still names the
    file we locked (a releaser may have unlinked it in between) and retry if not. It is opened
    without following a link, and only a file that looks like a pysweep lock file is rewritten
    (``_open_lock``). A deleted lock file cannot hold another run off: a store also locks its own
    data (``DesignStore`` holds its file's lock, ``lock_inode``)."""
    lock = _lock_path(path)
    for _ in range(100):
        fd = _open_lock(lock)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            try:
                text = os.read(fd, 32).decode(errors="replace").strip()
            finally:
                os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise StoreInUseError(path, int(text) if text.isdigit() else None) from None
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.lstat(lock))
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd
        os.close(fd)
    raise StoreInUseError(path, None)


def lock_inode(path: Path, fd: int | None = None) -> int:
    """Hold an exclusive lock on the file at ``path`` itself (``fd``: already open on it), checked
    to be the inode at the path; returns the descriptor. Raises StoreInUseError when another
    process holds it (a run whose lock file was deleted under it)."""
    if fd is None:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NOFOLLOW)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise StoreInUseError(path, None) from None
        raise
    if not os.path.samestat(os.fstat(fd), os.lstat(path)):
        os.close(fd)
        raise StoreInUseError(path, None)  # replaced between open and lock: another run rewrote it
    return fd


def _release_lock(fd: int, lock: Path, pid: int, held: list | None = None) -> None:
    """Remove the lock file and close its descriptor (and ``held``'s, the store's own inode lock)."""
    if os.getpid() != pid:  # a forked child never owns the parent's lock
        return
    try:
        os.unlink(lock)
    except OSError:
        pass
    for d in [fd, *(held or [])]:
        try:
            os.close(d)
        except OSError:
            pass


def _remove_tree(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink(missing_ok=True)


@dataclass(eq=False)
class ColumnStore:
    """A Zarr store (format 2, consolidated metadata) of a chart: one chunk per column along
    ``column_dim``, a ``column_done`` flag and a ``column_checksum`` per column, the settings (JSON)
    in the attributes. The object holds the store's lock until ``close()`` (or garbage collection,
    or the end of the process).

    ``open(path, template, settings, column_dim=..., fresh=False)`` creates the store from
    ``template`` (an xarray Dataset of the full chart) or reopens and validates it.

    Attributes:
        recomputed: {column index: reason} of columns marked done whose data did not read back
            equal to their checksum (they are computed again).
    """

    path: Path
    column_dim: str
    settings: dict
    recomputed: dict = field(default_factory=dict)
    _done: np.ndarray | None = None
    _dtypes: dict = field(default_factory=dict)
    _dims: dict = field(default_factory=dict)
    _coords: np.ndarray | None = None
    _finalizer: object = None
    _held: list = field(default_factory=list)  # the descriptor locking the store's own .zgroup

    def _hold(self) -> None:
        """Lock the store's own group file (``lock_inode``), which a deleted lock file leaves held."""
        marker = self.path / ".zgroup"
        if marker.is_file() and not marker.is_symlink():
            try:
                fd = lock_inode(marker)
            except StoreInUseError:
                raise StoreInUseError(self.path, None) from None
            for old in self._held:
                os.close(old)
            self._held[:] = [fd]

    @classmethod
    def open(cls, path, template, settings: dict, *, column_dim: str, fresh: bool = False) -> ColumnStore:
        """Create or resume the store at ``path``; see the class docstring.

        Raises:
            InputError: ``path`` exists and is not a pysweep store (nothing is deleted, with or
                without ``fresh``), or it cannot be created.
            StoreInUseError: another process holds the store.
            StoreMismatchError: the store holds other settings.
            StoreCorruptError: its structure is not the template's.
        """
        path = Path(path)
        settings_json = json.loads(json.dumps(settings, sort_keys=True, default=str))
        if column_dim not in template.dims:
            raise InputError(f"column_dim {column_dim!r} is not a dimension of the template", value=column_dim)
        if path.exists() or path.is_symlink():
            if not is_column_store(path):
                what = "a file" if not path.is_dir() else "a folder that is not a pysweep chart store"
                raise InputError(f"--store {path} exists and is {what}; nothing was changed or deleted",
                                 value=str(path), rule="--store names a pysweep chart store or a new path",
                                 fix="choose another --store (a new path ending in .zarr)")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = _acquire_lock(path)
        except OSError as exc:
            raise InputError(f"cannot create the store {path} ({exc.strerror or exc})", value=str(path),
                             rule="the store's folder must be writable", fix="choose another --store") from exc
        store = cls(path, column_dim, settings_json)
        store._finalizer = weakref.finalize(store, _release_lock, fd, _lock_path(path), os.getpid(), store._held)
        try:
            # a run whose lock file was deleted under it still holds its store's own inode: refused
            # here, before anything is removed or read
            store._hold()
            # we hold the lock: any half-created store next to ours is a leftover of a killed run
            for stale in path.parent.glob(f".{path.name}.creating-*"):
                _remove_tree(stale)
            if path.exists() and fresh:
                if not is_column_store(path):  # re-checked under the lock
                    raise InputError(f"--store {path} is not a pysweep chart store; nothing was deleted",
                                     value=str(path), fix="choose another --store")
                _remove_tree(path)
            if path.exists():
                store._validate(template)
            else:
                store._create(template)
                store._hold()
        except BaseException:
            store.close()
            raise
        return store

    # -- creation and validation -------------------------------------------------------------

    def _expected(self, template) -> xr.Dataset:
        n = template.sizes[self.column_dim]
        ds = template.copy()
        ds[DONE] = ((self.column_dim,), np.zeros(n, dtype=bool))
        ds[CHECKSUM] = ((self.column_dim,), np.full(n, "", dtype="<U16"))
        return ds

    def _encoding(self, ds) -> dict:
        encoding = {}
        for name, var in ds.data_vars.items():
            enc = {}
            if self.column_dim in var.dims:
                enc["chunks"] = tuple(1 if d == self.column_dim else ds.sizes[d] for d in var.dims)
            if var.dtype.kind in "fi":
                enc["_FillValue"] = missing_value(var.dtype)
            encoding[name] = enc
        return encoding

    def _create(self, template) -> None:
        ds = self._expected(template)
        ds.attrs["settings"] = json.dumps(self.settings, sort_keys=True)
        ds.attrs["pysweep_store"] = STORE_KIND
        ds.attrs["pysweep_store_version"] = STORE_VERSION
        ds = describe(ds, template.attrs.get("fmu_path"))  # units, long_name (pysweep.metadata)
        tmp = self.path.with_name(f".{self.path.name}.creating-{os.getpid()}")
        _remove_tree(tmp)
        try:
            # Zarr format 2: its string coordinates (direction names) are specified, unlike format 3's;
            # consolidated metadata so that xarray opens it without a warning
            ds.to_zarr(tmp, mode="w", encoding=self._encoding(ds), consolidated=True, zarr_format=2)
            os.replace(tmp, self.path)
        finally:
            _remove_tree(tmp)
        self._remember(ds)
        self._done = np.zeros(ds.sizes[self.column_dim], bool)

    def _remember(self, ds) -> None:
        self._dtypes = {n: ds[n].dtype for n in ds.data_vars if self.column_dim in ds[n].dims and n not in (DONE, CHECKSUM)}
        self._dims = {n: ds[n].dims for n in self._dtypes}
        self._coords = np.asarray(ds[self.column_dim].values, float)

    def _group(self):
        return zarr.open_group(str(self.path), mode="r", zarr_format=2, use_consolidated=False)

    def _validate(self, template) -> None:
        path = self.path
        try:
            attrs = json.loads((path / ".zattrs").read_text())
            previous = json.loads(attrs.get("settings", "{}"))
        except (OSError, ValueError) as exc:
            raise StoreCorruptError(path, f"its attributes do not read as JSON ({exc})") from exc
        diff = _settings_diff(previous, self.settings)
        if diff:
            raise StoreMismatchError(path, diff)
        if attrs.get("pysweep_store") != STORE_KIND or attrs.get("pysweep_store_version") != STORE_VERSION:
            raise StoreCorruptError(path, f"written by another version of pysweep (no {STORE_KIND} "
                                          f"version {STORE_VERSION} marker)")
        expected = self._expected(template)
        try:
            group = self._group()
            arrays = {name: group[name] for name in group.array_keys()}
        except Exception as exc:  # zarr raises many types for damaged metadata
            raise StoreCorruptError(path, f"its Zarr metadata do not read ({type(exc).__name__}: {exc})") from exc
        self._check_consolidated()
        wanted = set(expected.variables)
        if set(arrays) != wanted:
            missing, extra = sorted(wanted - set(arrays)), sorted(set(arrays) - wanted)
            raise StoreCorruptError(path, (f"variables missing: {missing}" if missing else "")
                                    + ("; " if missing and extra else "") + (f"unexpected variables: {extra}" if extra else ""))
        for name, var in expected.variables.items():
            arr = arrays[name]
            dims = tuple(arr.attrs.get("_ARRAY_DIMENSIONS", ()))
            if dims != var.dims or tuple(arr.shape) != var.shape:
                raise StoreCorruptError(path, f"{name} has dims {dims} and shape {tuple(arr.shape)}, expected {var.dims} "
                                              f"and {var.shape}")
            if np.dtype(arr.dtype) != var.dtype:
                raise StoreCorruptError(path, f"{name} has dtype {arr.dtype}, expected {var.dtype}")
            if name in expected.data_vars and var.dtype.kind in "fi" and not _same_fill(arr.fill_value, missing_value(var.dtype)):
                raise StoreCorruptError(path, f"{name} has fill value {arr.fill_value!r}, expected "
                                              f"{missing_value(var.dtype)!r} (missing data must read as missing)")
            if name in expected.data_vars and self.column_dim in var.dims:
                want = tuple(1 if d == self.column_dim else expected.sizes[d] for d in var.dims)
                if tuple(arr.chunks) != want:
                    raise StoreCorruptError(path, f"{name} has chunks {tuple(arr.chunks)}, expected {want}")
        for name, coord in expected.coords.items():
            try:
                stored = arrays[name][...]
            except Exception as exc:
                raise StoreCorruptError(path, f"the coordinate {name} does not read ({type(exc).__name__})") from exc
            if not np.array_equal(np.asarray(stored), np.asarray(coord.values)):
                raise StoreCorruptError(path, f"the coordinate {name} is {np.asarray(stored).tolist()[:8]}, the settings "
                                              f"give {np.asarray(coord.values).tolist()[:8]}")
        self._remember(expected)
        self._done = self._verified_columns(arrays)

    def _check_consolidated(self) -> None:
        """The consolidated metadata (what xarray reads by default) must equal each array's own."""
        try:
            meta = json.loads((self.path / ".zmetadata").read_text())["metadata"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise StoreCorruptError(self.path, f"its consolidated metadata do not read ({exc})") from exc
        for key, value in meta.items():
            try:
                own = json.loads((self.path / key).read_text())
            except (OSError, ValueError) as exc:
                raise StoreCorruptError(self.path, f"{key} does not read ({exc})") from exc
            if own != value:
                raise StoreCorruptError(self.path, f"{key} differs from the consolidated metadata")

    def _column(self, arrays, name: str, index: int) -> np.ndarray:
        arr = arrays[name]
        dims = tuple(arr.attrs["_ARRAY_DIMENSIONS"])
        sel = tuple(slice(index, index + 1) if d == self.column_dim else slice(None) for d in dims)
        return np.asarray(arr[sel])

    def _verified_columns(self, arrays) -> np.ndarray:
        n = len(self._coords)
        done = np.zeros(n, bool)
        bad: dict[int, str] = {}
        for i in range(n):
            try:
                flag = bool(self._column(arrays, DONE, i)[0])
                stored = str(self._column(arrays, CHECKSUM, i)[0])
            except Exception as exc:
                bad[i] = f"its done flag does not read ({type(exc).__name__})"
                continue
            if not flag:
                continue
            try:
                data = {name: self._column(arrays, name, i) for name in self._dtypes}
            except Exception as exc:
                bad[i] = f"its data do not read ({type(exc).__name__}: {str(exc)[:80]})"
                continue
            if column_checksum(data, self._coords[i]) != stored:
                bad[i] = "its data do not match the checksum written with them"
                continue
            done[i] = True
        if bad:
            self.recomputed = bad
            for i, why in bad.items():
                log.warning("store %s: column %d (%s = %g) is recomputed: %s", self.path, i, self.column_dim,
                            self._coords[i], why)
            flags = xr.Dataset({DONE: ((self.column_dim,), np.zeros(1, bool))})
            for i in bad:
                flags.to_zarr(self.path, region={self.column_dim: slice(i, i + 1)}, consolidated=False)
        return done

    # -- use ---------------------------------------------------------------------------------

    def done(self) -> np.ndarray:
        """(n,) bool: the columns computed and verified."""
        return self._done.copy()

    def write_column(self, index: int, column) -> None:
        """Write one column (a Dataset whose variables have ``column_dim`` of length 1), then its
        checksum and done flag: a column interrupted mid-write is not marked and is recomputed."""
        region = {self.column_dim: slice(index, index + 1)}
        data = column.drop_vars([v for v in column.coords if self.column_dim not in column[v].dims])
        data = data.drop_vars([v for v in data.data_vars if self.column_dim not in data[v].dims])
        missing = sorted(set(self._dtypes) - set(data.data_vars))
        if missing:
            raise InputError(f"column {index} lacks the variables {missing}", value=missing,
                             rule="a column holds every variable of the store")
        data = data[list(self._dtypes)]
        for name, dtype in self._dtypes.items():  # the store's dimension order and dtype
            var = data[name].transpose(*self._dims[name])
            data[name] = var.astype(dtype) if var.dtype != dtype else var
        values = {n: np.ascontiguousarray(data[n].values) for n in self._dtypes}
        digest = column_checksum(values, self._coords[index])
        # straight into the arrays (the layout, dtypes and fill values the store was created with;
        # what xarray's region writes store, at a fraction of their cost): the data, then the flags
        group = zarr.open_group(str(self.path), mode="r+", zarr_format=2, use_consolidated=False)
        for name, v in values.items():
            group[name][tuple(region[d] if d in region else slice(None) for d in self._dims[name])] = v
        group[CHECKSUM][index:index + 1] = np.array([digest], dtype="<U16")
        group[DONE][index:index + 1] = np.array([True])
        self._done[index] = True

    def load(self):
        """The whole chart as an in-memory Dataset, dtypes as stored (classes stay integers).

        Only columns known to be done (verified at open, or written since) are read; every other
        column holds the declared missing values (-1, NaN), whatever is on disk, so partial or
        damaged data never read back as values. ``column_done`` says which columns are real."""
        with xr.open_zarr(self.path, consolidated=False, mask_and_scale=False) as lazy:
            skeleton = lazy.drop_vars(CHECKSUM)
            group = self._group()
            arrays = {name: group[name] for name in self._dtypes}
            data = {}
            for name in self._dtypes:
                var = skeleton[name]
                fill = missing_value(var.dtype)
                values = np.full(var.shape, fill, dtype=var.dtype)
                axis = var.dims.index(self.column_dim)
                for i in np.flatnonzero(self._done):
                    sel = tuple(slice(i, i + 1) if a == axis else slice(None) for a in range(var.ndim))
                    try:
                        values[sel] = self._column(arrays, name, int(i))
                    except Exception as exc:  # damaged since it was verified: missing, and said so
                        log.warning("store %s: column %d of %s does not read (%s); marked not done",
                                    self.path, i, name, type(exc).__name__)
                        self._done[i] = False
                data[name] = values
            out = skeleton.drop_vars(list(self._dtypes)).load()
            for name, values in data.items():
                var = skeleton[name]
                attrs = {k: v for k, v in var.attrs.items() if k != "_FillValue"}
                out[name] = xr.Variable(var.dims, values, attrs)
                out[name].encoding["_FillValue"] = missing_value(var.dtype)
        for name in self._dtypes:  # columns found damaged above hold no values either
            var = out[name]
            axis = var.dims.index(self.column_dim)
            for i in np.flatnonzero(~self._done):
                sel = tuple(slice(i, i + 1) if a == axis else slice(None) for a in range(var.ndim))
                var.values[sel] = missing_value(var.dtype)
        out[DONE] = ((self.column_dim,), self._done.copy())
        for key in ("pysweep_store", "pysweep_store_version"):
            out.attrs.pop(key, None)
        return out[list(skeleton.data_vars)]

    def close(self) -> None:
        """Release the lock (idempotent)."""
        if self._finalizer is not None:
            self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- where the columns run ---------------------------------------------------------------------

def connect_dask(scheduler: str, timeout: float = 10.0):
    """A dask.distributed Client for ``scheduler`` (an address like tcp://127.0.0.1:8786, or a
    Client/LocalCluster object), with a clear error when it cannot be reached."""
    require_distributed()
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


def _ignore_sigint() -> None:
    # the parent decides what a Ctrl-C means: workers must not die half-way through a pickle
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's workers now (running columns are lost; written ones are kept)."""
    processes = list(getattr(pool, "_processes", {}).values())
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=2)
        if p.is_alive():
            p.kill()
            p.join(timeout=2)
    pool.shutdown(wait=True, cancel_futures=True)


def _stop_resource_tracker() -> None:
    """After a Ctrl-C, stop multiprocessing's resource tracker too, so that no child process
    outlives the command (it would exit only when it notices that its parent is gone)."""
    gc.collect()  # the pool's queues unregister their semaphores first
    tracker = getattr(resource_tracker, "_resource_tracker", None)
    stop = getattr(tracker, "_stop", None)  # CPython >= 3.8; restarted on demand if needed again
    if stop is not None:
        try:
            stop()
        except Exception:  # best effort: it exits with its parent anyway
            pass


def _worker_count(workers: int | None) -> int:
    return workers if workers is not None else (os.cpu_count() or 1)


_SHARED: dict = {}  # the pool of the innermost ``worker_pool`` block: {"workers": n, "pool": executor or None}


@contextlib.contextmanager
def worker_pool(workers: int | None):
    """worker_pool(workers): within the block, every ``run_columns`` call with this ``workers``
    count uses one pool of local processes, started on first use and stopped at the end, instead
    of starting its own (a pool start costs ~2 s of imports per worker; ``pysweep paper`` runs a
    dozen charts and sweeps). Workers keep nothing between items that an item could see (each
    configures its full parameter set and re-initialises from a reset), so results are those of
    separate pools."""
    check_execution(workers=workers)
    n_workers = _worker_count(workers)
    if _SHARED.get("workers") == n_workers or current_graph() is not None:  # a block's pool, or its task graph
        yield
        return
    previous = dict(_SHARED)
    _SHARED.clear()
    _SHARED.update(workers=n_workers, pool=None)
    failed = False
    try:
        yield
    except BaseException:
        failed = True  # an error or Ctrl-C: background work (``submit``) is not waited for
        raise
    finally:
        pool = _SHARED.get("pool")
        _SHARED.clear()
        _SHARED.update(previous)
        if pool is not None:
            if failed:
                _stop_pool(pool)
            else:
                pool.shutdown(wait=True)


def submit(task: Callable, item, *, workers: int | None):
    """Within a ``worker_pool(workers)`` block: start ``task(item)`` on the block's pool in the
    background and return its Future (the result, or the task's exception, from
    ``future.result()``); in a ``task_graph`` block, on its executor (a ``Handle``); ``None``
    elsewhere (then the caller runs the task itself).
    Work submitted so runs alongside the ``run_columns`` calls of the block, keeping every worker
    busy; ``task`` must be a module-level function."""
    graph = current_graph()
    if graph is not None:
        return graph.submit_many(task, [item], getattr(task, "__name__", "task"))[0]
    n_workers = _worker_count(workers)
    if workers == 1 or _SHARED.get("workers") != n_workers:
        return None
    if _SHARED.get("pool") is None:
        _SHARED["pool"] = _new_pool(n_workers)
    return _SHARED["pool"].submit(task, item)


def _new_pool(workers: int) -> ProcessPoolExecutor:
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # FMU binaries and fork do not mix well
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_sigint)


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
    FMU instances between columns (see ``pysweep.charts.lyapunov_chart``), so an FMU is loaded once per worker.
    A ``KeyboardInterrupt`` in the caller terminates the workers (or cancels the cluster's
    futures) before it propagates; results already passed to ``on_result`` are kept.
    """
    check_execution(workers=workers, scheduler=scheduler, reach=False)
    items = list(items)
    graph = current_graph()
    if graph is not None:  # the block's executor, whatever workers and scheduler say
        handles = graph.submit_many(task, [item for _, item in items], description)
        for position, handle in graph.completed(handles):
            on_result(items[position][0], handle._outcome())
        return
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
            client = connect_dask(scheduler)
            from distributed import as_completed as dask_completed

            owned = isinstance(scheduler, str)
            futures = {}
            try:
                futures = {client.submit(task, item, pure=False): index for index, item in items}
                for future in dask_completed(futures):
                    finish(futures[future], future.result())
            except BaseException:
                client.cancel(list(futures))
                raise
            finally:
                if owned:
                    client.close()
        elif workers == 1 or len(items) <= 1:
            # the handler raises at once (a column can run for minutes) and also leaves a flag,
            # checked between columns, in case the exception landed in a finalizer and was lost
            interrupted = threading.Event()

            def on_sigint(signum, frame):
                interrupted.set()
                raise KeyboardInterrupt

            try:
                previous = signal.signal(signal.SIGINT, on_sigint)
            except ValueError:  # not the main thread
                previous = None
            try:
                for index, item in items:
                    finish(index, task(item))
                    if interrupted.is_set():
                        raise KeyboardInterrupt
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
        elif items:
            n_workers = _worker_count(workers)
            shared = _SHARED.get("workers") == n_workers
            pool = _SHARED.get("pool") if shared else None
            if pool is None:
                pool = _new_pool(n_workers)
                if shared:
                    _SHARED["pool"] = pool
            # A Ctrl-C only sets a flag, checked here between waits: a KeyboardInterrupt raised at an
            # arbitrary bytecode can land in a finalizer run by the garbage collector and be lost
            # ("Exception ignored in ..."), which is how the first SIGINTs used to be ignored.
            interrupted = threading.Event()
            try:
                previous = signal.signal(signal.SIGINT, lambda signum, frame: interrupted.set())
            except ValueError:  # not the main thread: the default handling stays
                previous = None
            try:
                pending = {pool.submit(task, item): index for index, item in items}
                while pending:
                    if interrupted.is_set():
                        raise KeyboardInterrupt
                    finished, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                    for future in finished:
                        if interrupted.is_set():
                            raise KeyboardInterrupt
                        finish(pending.pop(future), future.result())
                if interrupted.is_set():  # a Ctrl-C after the last column is still a Ctrl-C
                    raise KeyboardInterrupt
            except BaseException as exc:
                _stop_pool(pool)
                if shared:
                    _SHARED["pool"] = None  # the next call of the block starts a new one
                if isinstance(exc, KeyboardInterrupt):
                    del pool
                    _stop_resource_tracker()
                raise
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
            if not shared:
                pool.shutdown(wait=True)
    finally:
        if bar is not None:
            bar.close()


# -- one task graph for many analyses ------------------------------------------------------------
#
# ``task_graph(workers, scheduler)``: within the block, the work of every analysis started in it
# (``run_columns``, ``submit``, ``call``) goes to one executor, a pool of local processes or a Dask
# cluster, and several analyses run at once on client threads (``spawn``, ``concurrently``), so a
# cluster works on the columns of every chart at the same time. The client threads take turns:
# one lock is held while client code runs (writing stores, drawing figures, deciding verdicts) and
# released while a thread waits for tasks, so client code never runs concurrently and results do not
# depend on the threads' timing. Dependencies are the program's own: what a thread submits after
# it has received a result depends on that result. The block records every task (its duration on
# the worker) and every stretch of client code, with their dependencies (``TaskGraph.nodes``;
# ``critical_path`` reads them).


class GraphCancelled(PysweepError):
    """The task graph was stopped (an error elsewhere in it, or Ctrl-C): this thread's work is abandoned."""


@dataclass(frozen=True)
class _Timed:
    value: object
    start: float
    end: float
    worker: str


def _timed(task: Callable, item) -> _Timed:
    """Run ``task(item)`` on a worker and say when (epoch seconds) and where."""
    import time

    t0 = time.time()
    value = task(item)
    return _Timed(value, t0, time.time(), f"{socket.gethostname()}:{os.getpid()}")


class Handle:
    """The result of ``spawn`` (a client thread) or ``submit`` in a task graph: ``result()`` waits
    for it (releasing the graph's client lock) and returns the value or raises the exception."""

    def __init__(self, graph, kind: str):
        self._graph, self._kind = graph, kind
        self._done = threading.Event()
        self._value = self._error = None
        self._node: int | None = None  # the node whose end this result is (a task, or a thread's last step)
        self._callbacks: list = []
        self._guard = threading.Lock()

    def _set(self, value=None, error=None, node=None):
        self._value, self._error, self._node = value, error, node
        with self._guard:
            self._done.set()
            callbacks, self._callbacks = self._callbacks, []
        for fn in callbacks:
            fn(self)

    def _when_done(self, fn) -> None:
        with self._guard:
            if not self._done.is_set():
                self._callbacks.append(fn)
                return
        fn(self)

    def _outcome(self):
        if self._error is not None:
            raise self._error
        return self._value

    def done(self) -> bool:
        return self._done.is_set()

    def result(self):
        if self._graph is not None and not self._done.is_set():
            self._graph._wait_for([self])
        elif self._graph is not None:
            self._graph._consumed([self])
        return self._outcome()


class _Eager(Handle):
    """Outside a task graph: the work was done when it was started; ``result()`` gives it back."""

    def __init__(self, fn, *args):
        super().__init__(None, "eager")
        try:
            self._set(value=fn(*args))
        except Exception as exc:  # raised by result(), as a thread's would be
            self._set(error=exc)


class TaskGraph:
    """The executor and the record of one ``task_graph`` block (see the comment above ``task_graph``).

    Attributes:
        nodes: one dict per task and per stretch of client code: ``id``, ``kind`` ("task" or
            "client"), ``name``, ``thread`` (the client thread's label), ``deps`` (ids), ``duration``
            (s; a task's on its worker), ``submitted`` / ``start`` / ``end`` (epoch s; a task's
            start and end on its worker), ``worker``.
        workers, scheduler: where the tasks run.
    """

    def __init__(self, workers: int | None, scheduler):
        import time

        self.workers, self.scheduler = _worker_count(workers), scheduler
        self.nodes: list[dict] = []
        self._clock = time.time
        self._lock = threading.Lock()  # the client lock
        self._record = threading.Lock()  # guards nodes (done callbacks append to nothing; only client threads)
        self._local = threading.local()
        self._cancelled = threading.Event()
        self._failure: BaseException | None = None
        self._threads: list[threading.Thread] = []
        self._pool = None
        self._client = None
        self._owned_client = False
        self._futures: set = set()
        self._gathering = None  # finished Dask futures whose results are fetched in batches

    # -- where the tasks run -------------------------------------------------------------------

    def _executor_submit(self, task, item, priority: int):
        if self.scheduler is not None:
            if self._client is None:
                self._client = connect_dask(self.scheduler)
                self._owned_client = isinstance(self.scheduler, str)
            future = self._client.submit(_timed, task, item, pure=False, priority=priority)
        else:
            if self._pool is None:
                self._pool = _new_pool(self.workers)
            future = self._pool.submit(_timed, task, item)
        self._futures.add(future)
        return future

    def _stop(self, failed: bool) -> None:
        if getattr(self, "_gathering", None) is not None:
            self._gathering.put(None)
        if self._client is not None:
            if failed:
                with contextlib.suppress(Exception):
                    self._client.cancel(list(self._futures))
            if self._owned_client:
                with contextlib.suppress(Exception):
                    self._client.close()
        if self._pool is not None:
            if failed:
                _stop_pool(self._pool)
            else:
                self._pool.shutdown(wait=True)
        self._futures.clear()

    # -- the record ----------------------------------------------------------------------------

    def _node(self, kind: str, name: str, deps, **extra) -> int:
        with self._record:
            node = dict(id=len(self.nodes), kind=kind, name=name, thread=getattr(self._local, "label", "main"),
                        deps=sorted({d for d in deps if d is not None}), duration=0.0, **extra)
            self.nodes.append(node)
            return node["id"]

    def _open_step(self, deps) -> None:
        now = self._clock()
        self._local.step = self._node("client", "client", deps, start=now, end=now)
        self._local.step_start = now

    def _close_step(self) -> int | None:
        step = getattr(self._local, "step", None)
        if step is None:
            return None
        now = self._clock()
        node = self.nodes[step]
        node["end"] = now
        node["duration"] = now - self._local.step_start
        self._local.step = None
        return step

    # -- the client lock -----------------------------------------------------------------------

    def _enter_thread(self, label: str, deps) -> None:
        self._local.label = label
        self._acquire()
        self._open_step(deps)

    def _acquire(self) -> None:
        while not self._lock.acquire(timeout=0.2):
            self._check()
        self._local.holds = True

    def _release(self) -> None:
        if getattr(self._local, "holds", False):
            self._local.holds = False
            self._lock.release()

    def _check(self) -> None:
        if self._cancelled.is_set():
            raise GraphCancelled("the task graph was stopped")

    def _cancel(self, error: BaseException | None) -> None:
        if error is not None and self._failure is None:
            self._failure = error
        if not self._cancelled.is_set():
            self._cancelled.set()
            self._stop(failed=True)

    # -- tasks ---------------------------------------------------------------------------------

    def submit_many(self, task: Callable, items, name: str, priority: int = 0) -> list:
        """Submit ``task(item)`` for each item; returns (handle, future, node id) triples."""
        self._check()
        prev = self._close_step()
        out = []
        now = self._clock()
        for item in items:
            node = self._node("task", name, [prev], submitted=now, start=None, end=None, worker=None)
            future = self._executor_submit(task, item, priority)
            handle = Handle(self, "task")
            out.append((handle, future, node))
        self._open_step([prev])
        for handle, future, node in out:
            if self.scheduler is not None:  # gathered in batches (one round trip to the cluster for many)
                future.add_done_callback(lambda f, h=handle, n=node: self._gather_queue().put((f, h, n)))
            else:
                future.add_done_callback(lambda f, h=handle, n=node: self._finished(f, h, n))
        return [h for h, _, _ in out]

    def _gather_queue(self):
        """The queue of finished Dask futures; one thread fetches their results in batches
        (``Future.result()`` in each callback would cost a round trip through the client's loop each)."""
        with self._record:
            if getattr(self, "_gathering", None) is None:
                import queue

                self._gathering = queue.Queue()
                threading.Thread(target=self._gather_loop, name="pysweep-gather", daemon=True).start()
        return self._gathering

    def _gather_loop(self) -> None:
        import queue

        while True:
            batch = [self._gathering.get()]
            while True:
                try:
                    batch.append(self._gathering.get_nowait())
                except queue.Empty:
                    break
            if any(b is None for b in batch):  # the graph has ended
                return
            ready = [b for b in batch if b[0].status == "finished"]
            try:
                values = self._client.gather([f for f, _, _ in ready]) if ready else []
            except BaseException:  # released or lost meanwhile: each one on its own below
                values, ready = [], []
            for (future, handle, node), timed in zip(ready, values):
                self._publish(future, handle, node, timed)
            for item in batch:
                if not any(item is r for r in ready):
                    self._finished(*item)

    def _finished(self, future, handle: Handle, node: int) -> None:
        # runs in the executor's callback thread: record the worker's timing, publish the result
        try:
            timed = future.result()
        except BaseException as exc:  # the task's exception (or a cancelled/broken executor)
            self._futures.discard(future)
            handle._set(error=exc if isinstance(exc, Exception) else GraphCancelled(str(exc)), node=node)
            return
        self._publish(future, handle, node, timed)

    def _publish(self, future, handle: Handle, node: int, timed: _Timed) -> None:
        self._futures.discard(future)  # (a Dask result is released once nothing refers to it)
        n = self.nodes[node]
        n.update(start=timed.start, end=timed.end, duration=timed.end - timed.start, worker=timed.worker)
        handle._set(value=timed.value, node=node)

    def _wait_for(self, handles) -> None:
        """Block until every handle is done (the client lock released meanwhile)."""
        prev = self._close_step()
        self._release()
        try:
            for h in handles:
                while not h._done.wait(timeout=0.2):
                    self._check()
        finally:
            self._acquire()
            self._open_step([prev] + [h._node for h in handles])

    def _consumed(self, handles) -> None:
        prev = self._close_step()
        self._open_step([prev] + [h._node for h in handles])

    def completed(self, handles):
        """Yield (position, handle) as each of ``handles`` finishes, in the order they finish; the
        client lock is held while the caller handles one and released while waiting."""
        import queue

        finished: queue.Queue = queue.Queue()
        for i, h in enumerate(handles):
            h._when_done(lambda _h, i=i: finished.put(i))
        for _ in range(len(handles)):
            prev = self._close_step()
            self._release()
            i = None
            try:
                while i is None:
                    try:
                        i = finished.get(timeout=0.2)
                    except queue.Empty:
                        self._check()
            finally:
                self._acquire()
                self._open_step([prev] if i is None else [prev, handles[i]._node])
            yield i, handles[i]

    # -- client threads ------------------------------------------------------------------------

    def spawn(self, fn: Callable, *args, name: str = "part") -> Handle:
        self._check()
        prev = self._close_step()
        parent = getattr(self._local, "label", "main")
        handle = Handle(self, "thread")

        def body():
            try:
                self._enter_thread(f"{parent}/{name}", [prev])
                value = fn(*args)
            except BaseException as exc:
                last = self._close_step()
                self._release()
                if not isinstance(exc, GraphCancelled):
                    self._cancel(exc)
                handle._set(error=exc, node=last)
                return
            last = self._close_step()
            self._release()
            handle._set(value=value, node=last)

        thread = threading.Thread(target=body, name=f"pysweep-{name}", daemon=True)
        self._threads.append(thread)
        thread.start()
        self._open_step([prev])
        return handle


_GRAPH: list = []  # the task graph of the innermost ``task_graph`` block


def current_graph() -> TaskGraph | None:
    """The task graph of the ``task_graph`` block running, or None."""
    return _GRAPH[-1] if _GRAPH else None


@contextlib.contextmanager
def task_graph(workers: int | None = 2, scheduler=None):
    """task_graph(workers=2, scheduler=None): a block in which every ``run_columns``, ``submit``
    and ``call`` of every analysis goes to one executor (``workers`` local processes, or the Dask
    cluster at ``scheduler``), and ``spawn`` / ``concurrently`` run analyses side by side on client
    threads that take turns (see the comment above ``TaskGraph``). Yields the ``TaskGraph`` (its
    ``nodes`` record the run). Nested in another block, it is that block. An error in any thread,
    or Ctrl-C, stops every task (written store columns are kept) and is raised here."""
    check_execution(workers=workers, scheduler=scheduler, reach=False)
    if _GRAPH:
        yield _GRAPH[-1]
        return
    graph = TaskGraph(workers, scheduler)
    _GRAPH.append(graph)
    graph._enter_thread("main", [])
    failed = None
    try:
        yield graph
    except BaseException as exc:
        failed = exc
        graph._cancel(None)
        # a thread's error stopped the graph: that error, not what the stop did to this thread's wait
        if graph._failure is not None and exc is not graph._failure and not isinstance(exc, KeyboardInterrupt):
            raise graph._failure from None
        raise
    finally:
        graph._close_step()
        graph._release()
        if failed is None:  # threads spawned and never waited for are still part of the run
            for thread in list(graph._threads):
                thread.join()
        else:
            for thread in list(graph._threads):
                thread.join(timeout=10)
        _GRAPH.pop()
        if failed is None:
            graph._stop(failed=graph._failure is not None)
        if isinstance(failed, KeyboardInterrupt):
            _stop_resource_tracker()
    if graph._failure is not None:  # a thread nobody waited for failed
        raise graph._failure


def spawn(fn: Callable, *args, name: str = "part") -> Handle:
    """Run ``fn(*args)`` alongside the caller: in a ``task_graph`` block on a client thread of the
    graph (its tasks run at the same time as everything else's); elsewhere at once, in the caller.
    ``handle.result()`` gives the value (or raises its exception)."""
    graph = current_graph()
    return graph.spawn(fn, *args, name=name) if graph is not None else _Eager(fn, *args)


def concurrently(*fns: Callable, names=None) -> list:
    """[fn() for fn in fns], side by side in a ``task_graph`` block (``spawn``), one after the other
    elsewhere; results in the order given."""
    if current_graph() is None:
        return [fn() for fn in fns]
    handles = [spawn(fn, name=names[i] if names else f"{i}") for i, fn in enumerate(fns)]
    return [h.result() for h in handles]


def call(task: Callable, item, *, name: str | None = None, priority: int = 0):
    """``task(item)``: in a ``task_graph`` block as one task on its executor (``task`` must be a
    module-level function; the caller waits, and other threads' client code runs meanwhile), else
    in the caller. ``priority``: Dask's (higher first), for long tasks others wait for."""
    graph = current_graph()
    if graph is None:
        return task(item)
    return graph.submit_many(task, [item], name or getattr(task, "__name__", "task"), priority)[0].result()


def start(task: Callable, item, *, name: str | None = None, priority: int = 0) -> Handle:
    """Begin ``task(item)``: in a ``task_graph`` block as a task (its ``Handle``; the caller goes on),
    elsewhere computed now (a Handle holding the value or the exception)."""
    graph = current_graph()
    if graph is None:
        return _Eager(task, item)
    return graph.submit_many(task, [item], name or getattr(task, "__name__", "task"), priority)[0]


def critical_path(nodes: list[dict], workers=(8, 64, 512)) -> dict:
    """What a recorded run (``TaskGraph.nodes``) says about its time on more workers: the longest
    path through the dependencies (tasks at their measured durations, client code at its own),
    the total task work, the client's total (one client thread runs at a time), and per worker
    count N the lower bound max(longest path, work / N, client total). ``path``: the nodes of the
    longest path, first to last."""
    length: dict[int, float] = {}
    through: dict[int, int | None] = {}
    for node in sorted(nodes, key=lambda n: n["id"]):  # a node's dependencies are older than it
        best, arg = 0.0, None
        for d in node["deps"]:
            if d in length and length[d] > best:
                best, arg = length[d], d
        length[node["id"]] = best + float(node["duration"] or 0.0)
        through[node["id"]] = arg
    end = max(length, key=length.get) if length else None
    path = []
    while end is not None:
        path.append(end)
        end = through[end]
    path.reverse()
    work = sum(float(n["duration"] or 0.0) for n in nodes if n["kind"] == "task")
    client = sum(float(n["duration"] or 0.0) for n in nodes if n["kind"] == "client")
    longest = length[path[-1]] if path else 0.0
    return {"longest_path_s": longest, "work_s": work, "client_s": client,
            "tasks": sum(1 for n in nodes if n["kind"] == "task"), "path": path,
            "bounds_s": {int(n): max(longest, work / n, client) for n in workers}}
