"""Frozen result types of the time-domain analyses and their xarray conversion.

Every result of pysweep follows one failure convention, scipy.integrate's: ``success`` (bool),
``status`` (int: 0 success; what else happened, per result type) and ``message`` (str). The
time-domain results' status is a ``Status`` (OK, UNCONVERGED, PARTIAL, INTERRUPTED, NOT_RUN,
FAILED); they also carry cost counters and their ``settings``; ``to_dataset()`` gives an
``xarray.Dataset`` whose attributes hold the settings, the status's label ("ok", "failed", ...),
the FMU's hash and the package versions (``pysweep.provenance``).
"""
from __future__ import annotations

import json
import os
import shutil
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np
import xarray as xr

from pysweep.errors import InputError
from pysweep.metadata import describe
from pysweep.provenance import provenance_attrs


class Status(IntEnum):
    """The status of a time-domain result (an int: 0 success, as every result type's status); its
    ``label`` ("ok", "unconverged", "partial", "interrupted", "not run", "failed") is how it reads
    in messages and stored results. Comparing it with a string is an error, not False: a status is
    an int."""

    FAILED = -1
    OK = 0
    UNCONVERGED = 1  # computed (success), but the estimate has not converged
    PARTIAL = 2  # a checkpoint of a run still going
    INTERRUPTED = 3
    NOT_RUN = 4

    @property
    def label(self) -> str:
        return self.name.lower().replace("_", " ")

    def __str__(self) -> str:
        return self.label

    def __format__(self, spec) -> str:
        return format(self.label, spec)

    def __eq__(self, other):
        if isinstance(other, str):
            raise TypeError(f"status {self.label!r} is an int (pysweep.results.Status), not comparable with the "
                            f"string {other!r}: compare with Status.{self.name}")
        return int.__eq__(self, other)

    def __ne__(self, other):
        return not self.__eq__(other)

    __hash__ = int.__hash__

    @classmethod
    def of(cls, value) -> Status:
        """The status of ``value``: a Status, an int or a label (as stored by ``to_dataset``)."""
        if isinstance(value, str):
            for member in cls:
                if member.label == value:
                    return member
            raise InputError(f"{value!r} is not a status label", value=value,
                             rule=f"one of {', '.join(m.label for m in cls)}", fix="read a pysweep result")
        return cls(int(value))


@dataclass(frozen=True)
class Outcome:
    """Something an analysis may or may not have (a compiled kernel, the model of an FMU's sources),
    with why: ``value`` (None when it is not available), ``success``, ``status`` (0 available, -1
    not) and ``message``. Unpacks as ``value, message``."""

    value: object
    message: str

    @property
    def success(self) -> bool:
        return self.value is not None

    @property
    def status(self) -> int:
        return 0 if self.value is not None else -1

    def __iter__(self):
        yield self.value
        yield self.message


@dataclass(frozen=True)
class SweepResult:
    """One continuation sweep in a parameter (one direction).

    Arrays (n = number of points in sweep order, N states, C recorded coordinates, E extremum
    slots per coordinate, P recorded periods):
        values (n,): parameter values in sweep order.
        done (n,) bool: the point was computed.
        transient_state (n, N): state after the transient (start of the recording).
        final_state (n, N): state at the end of the recording (handed to the next point).
        maxima, minima (n, C, E): refined extrema of the coordinates, NaN-padded.
        n_maxima, n_minima (n, C): how many were found (may exceed E: then truncated).
        poincare (n, P, N): stroboscopic states, one per forcing period.
        amplitude (n, C): (max of maxima − min of minima)/2.
        period (n,): stroboscopic period k (1 = period-1 orbit), 0 = not periodic within max_period
            (``sweep.stroboscopic_period``: repetition, absolute floor, Floquet check).
        multiplier (n,): |μ|max of the period-k orbit found by shooting at that point (NaN if none
            was computed); > 1 where the record is still near an orbit that is unstable.
        exponents (n, N+1 or N) or None: Lyapunov spectra per point (``lyapunov=`` setting).
        lyapunov_class (n,) or None; lyapunov_spread and lyapunov_uncertainty (the calibrated
            uncertainty of each exponent, ``LyapunovResult.uncertainty``) like exponents.
        lyapunov_method (n,) or None: how each point's spectrum was computed ("floquet",
            "variational" or "twin"; "" where none was).
        transient_periods (n,) or None: the transient periods run at each point (n_transient, or
            fewer where the transient settled: the ``transient_rtol`` setting).
        wall_time (n,): seconds per point. n_steps: doStep calls in total.
    """

    parameter: str
    direction: str
    values: np.ndarray
    coordinates: tuple
    state_names: tuple
    done: np.ndarray
    transient_state: np.ndarray
    final_state: np.ndarray
    maxima: np.ndarray
    minima: np.ndarray
    n_maxima: np.ndarray
    n_minima: np.ndarray
    poincare: np.ndarray
    amplitude: np.ndarray
    period: np.ndarray
    wall_time: np.ndarray
    n_steps: int
    success: bool
    status: int
    message: str
    settings: dict = field(default_factory=dict)
    fmu_path: str | None = None
    parameters: dict = field(default_factory=dict)
    exponents: np.ndarray | None = None
    lyapunov_spread: np.ndarray | None = None
    lyapunov_class: np.ndarray | None = None
    lyapunov_method: np.ndarray | None = None
    multiplier: np.ndarray | None = None
    transient_periods: np.ndarray | None = None
    lyapunov_uncertainty: np.ndarray | None = None

    @property
    def n_done(self) -> int:
        return int(np.sum(self.done))

    @property
    def end_state(self) -> np.ndarray:
        """Final state of the last computed point (to resume or to start the backward sweep)."""
        idx = np.flatnonzero(self.done)
        if idx.size == 0:
            raise InputError("the sweep has no computed point", value=self.status,
                             rule="resume from a sweep with at least one point", fix="rerun the sweep")
        return self.final_state[idx[-1]].copy()

    def to_dataset(self):
        """xarray Dataset with dims (point, coordinate, extremum, period, state[, exponent])."""


        n = len(self.values)
        dv = {
            self.parameter: (("point",), self.values),
            "done": (("point",), self.done),
            "transient_state": (("point", "state"), self.transient_state),
            "final_state": (("point", "state"), self.final_state),
            "maxima": (("point", "coordinate", "extremum"), self.maxima),
            "minima": (("point", "coordinate", "extremum"), self.minima),
            "n_maxima": (("point", "coordinate"), self.n_maxima),
            "n_minima": (("point", "coordinate"), self.n_minima),
            "poincare": (("point", "period", "state"), self.poincare),
            "amplitude": (("point", "coordinate"), self.amplitude),
            "stroboscopic_period": (("point",), self.period),
            "floquet_multiplier": (("point",), self.multiplier if self.multiplier is not None
                                   else np.full(n, np.nan)),
            "wall_time": (("point",), self.wall_time),
        }
        if self.transient_periods is not None:
            dv["transient_periods"] = (("point",), self.transient_periods)
        coords = {"point": np.arange(n), "coordinate": list(self.coordinates),
                  "state": list(self.state_names)}
        if self.exponents is not None:
            ne = self.exponents.shape[1]
            dv["exponents"] = (("point", "exponent"), self.exponents)
            dv["lyapunov_spread"] = (("point", "exponent"), self.lyapunov_spread)
            if self.lyapunov_uncertainty is not None:
                dv["lyapunov_uncertainty"] = (("point", "exponent"), self.lyapunov_uncertainty)
            dv["lyapunov_class"] = (("point",), np.asarray(self.lyapunov_class, dtype=str))
            if self.lyapunov_method is not None:
                dv["lyapunov_method"] = (("point",), np.asarray(self.lyapunov_method, dtype=str))
            coords["exponent"] = np.arange(ne)
        attrs = provenance_attrs(self.settings, fmu_path=self.fmu_path, parameters=self.parameters)
        attrs.update(kind="sweep", parameter=self.parameter, direction=self.direction,
                     status=Status.of(self.status).label, message=self.message, success=int(self.success),
                     n_done=self.n_done, n_points=n, n_steps=self.n_steps)
        return xr.Dataset(dv, coords=coords, attrs=attrs)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A fixed point of the k-fold stroboscopic map found by shooting (``system.periodic_orbit``).

    state (N,): the orbit's state at the forcing phase t0; multipliers (N,) complex: Floquet
    multipliers, modulus descending; max_modulus: |μ|max (< 1: asymptotically stable);
    converged, iterations, residual (max_j |P^k(x)_j − x_j|/scale_j), n_runs (k-period runs);
    period: the forcing period T; k: the orbit's period in units of T.
    """

    state: np.ndarray
    multipliers: np.ndarray
    max_modulus: float
    converged: bool
    iterations: int
    residual: float
    n_runs: int
    period: float
    k: int

    @property
    def stable(self) -> bool:
        return bool(self.converged and self.max_modulus < 1.0)


@dataclass(frozen=True)
class LyapunovResult:
    """A Lyapunov spectrum by twin runs.

    exponents (M,): descending; M = N + 1 for a forced system in autonomous form (the forcing
        phase exponent, exactly 0, is at ``phase_index``), M = N for an autonomous system.
    state_exponents (N,): the spectrum of the N-dimensional (non-autonomous) part, descending.
    spread (M,): max − min of the running estimate at the ends of the last half of the blocks
        (a convergence diagnostic; it is not the uncertainty).
    uncertainty (M,): the expanded uncertainty of each exponent (``pysweep.timedomain.lyapunov``, "The
        uncertainty"), the sum of ``uncertainty_parts`` (name -> (M,)); 0 for the forcing phase.
    block_exponents (n_blocks, N): the estimate of each block alone.
    history (n_intervals, N): running estimate after each renormalisation.
    classification: "equilibrium" | "periodic" | "quasi-periodic" | "chaotic" | "hyperchaotic", or
        "undecided (A or B)" where the uncertainty of an exponent covers a class threshold after the
        averaging budget (``status`` UNCONVERGED), or "failed".
    """

    exponents: np.ndarray
    state_exponents: np.ndarray
    spread: np.ndarray
    block_exponents: np.ndarray
    history: np.ndarray
    phase_index: int | None
    classification: str
    tol: float
    t_average: float
    n_intervals: int
    final_state: np.ndarray
    n_steps: int
    n_reinits: int
    wall_time: float
    success: bool
    status: int
    message: str
    settings: dict = field(default_factory=dict)
    fmu_path: str | None = None
    parameters: dict = field(default_factory=dict)
    uncertainty: np.ndarray | None = None
    uncertainty_parts: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"exponents": [float(x) for x in self.exponents],
                "spread": [float(x) for x in self.spread],
                "uncertainty": None if self.uncertainty is None else [float(x) for x in self.uncertainty],
                "uncertainty_parts": {k: [float(x) for x in v] for k, v in self.uncertainty_parts.items()},
                "n_periods_averaged": self.settings.get("n_periods_averaged"),
                "classification": self.classification, "tol": self.tol,
                "t_average": self.t_average, "wall_time": self.wall_time,
                "n_steps": self.n_steps, "status": self.status, "message": self.message}

    def to_dataset(self):


        dv = {
            "exponents": (("exponent",), self.exponents),
            "spread": (("exponent",), self.spread),
            **({} if self.uncertainty is None else {"uncertainty": (("exponent",), self.uncertainty)}),
            **{f"uncertainty_{k}": (("exponent",), np.asarray(v, float)) for k, v in self.uncertainty_parts.items()},
            "block_exponents": (("block", "state_exponent"), self.block_exponents),
            "history": (("interval", "state_exponent"), self.history),
            "final_state": (("state",), self.final_state),
        }
        attrs = provenance_attrs(self.settings, fmu_path=self.fmu_path, parameters=self.parameters)
        attrs.update(kind="lyapunov", classification=self.classification, tol=self.tol,
                     t_average=self.t_average, status=Status.of(self.status).label, message=self.message,
                     success=int(self.success), n_steps=self.n_steps, wall_time=self.wall_time,
                     phase_index=-1 if self.phase_index is None else self.phase_index)
        return xr.Dataset(dv, attrs=attrs)


@dataclass(frozen=True)
class PhaseResult:
    """Phase portrait and Poincaré map after the transient.

    t (K,), trajectory (K, 2N): samples of [x, dx/dt]; poincare (P, N): stroboscopic states;
    period: stroboscopic period (0 = none ≤ max_period; ``sweep.stroboscopic_period``), multiplier:
    |μ|max of the orbit found by shooting (NaN if none); classification from the Lyapunov
    spectrum if computed, else from the Poincaré points ("periodic" or "not periodic").
    """

    t: np.ndarray
    trajectory: np.ndarray
    poincare: np.ndarray
    state_names: tuple
    period: int
    classification: str
    lyapunov: LyapunovResult | None
    success: bool
    status: int
    message: str
    settings: dict = field(default_factory=dict)
    fmu_path: str | None = None
    parameters: dict = field(default_factory=dict)
    multiplier: float = float("nan")

    def to_dataset(self):


        n = len(self.state_names)
        names = list(self.state_names) + [f"der({s})" for s in self.state_names]
        dv = {"trajectory": (("time", "variable"), self.trajectory),
              "poincare": (("period", "state"), self.poincare)}
        attrs = provenance_attrs(self.settings, fmu_path=self.fmu_path, parameters=self.parameters)
        attrs.update(kind="phase", classification=self.classification, stroboscopic_period=self.period,
                     floquet_multiplier=float(self.multiplier),
                     status=Status.of(self.status).label, message=self.message, success=int(self.success))
        if self.lyapunov is not None:
            attrs["exponents"] = json.dumps([float(x) for x in self.lyapunov.exponents])
        return xr.Dataset(dv, coords={"time": self.t, "variable": names, "state": names[:n]}, attrs=attrs)


def _is_zarr_store(path: Path) -> bool:
    return path.is_dir() and ((path / ".zgroup").is_file() or (path / "zarr.json").is_file())


def _fsync(path: Path) -> None:
    """Flush a written file (or a folder's files) to disk before it is renamed into place."""
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()] + [path]
    for f in files:
        fd = os.open(f, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _check_target(path: Path, kind: str) -> None:
    if kind == "zarr" and (path.exists() or path.is_symlink()) and not _is_zarr_store(path):
        raise InputError(f"{path} exists and is not a Zarr store; it is not replaced", value=str(path),
                         rule="an output .zarr replaces only a Zarr store", fix="choose another output path")
    if kind == "file" and path.is_dir():
        raise InputError(f"{path} is a folder; it is not replaced by a file", value=str(path),
                         rule="an output file replaces only a file", fix="choose another output path")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder of {path} ({exc.strerror or exc})", value=str(path),
                         rule="the output folder must be writable", fix="choose another output path") from exc
    if not os.access(path.parent, os.W_OK):
        raise InputError(f"the folder of {path} is not writable", value=str(path),
                         rule="the output folder must be writable", fix="choose another output path")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _temporary(path: Path) -> Path:
    """This process's temporary name for ``path``; leftovers of killed writers are removed."""
    for stale in path.parent.glob(f".{path.name}.*.*"):
        pid, _, ext = stale.name[len(path.name) + 2:].partition(".")
        if ext in ("tmp", "old") and pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            if ext == "old" and not (path.exists() or path.is_symlink()):
                os.replace(stale, path)  # killed between its two renames: the previous store comes back
            else:
                _remove(stale)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextmanager
def atomic_output(path: str | os.PathLike):
    """``with atomic_output(path) as tmp:`` write the file ``tmp``; on success it is flushed and
    renamed to ``path`` (a reader sees the old file or the new one, never a half-written one); on
    an error or a Ctrl-C it is removed and ``path`` is untouched.

    Raises:
        InputError: ``path`` is a folder, or its folder cannot be created or written.
    """
    path = Path(path)
    _check_target(path, "file")
    tmp = _temporary(path)
    _remove(tmp)
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            _remove(tmp)


def output_suffix(path: str | os.PathLike) -> str:
    """The results format of ``path`` ("nc" or "zarr"), or an ``InputError`` naming the rule."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".nc", ".zarr"):
        raise InputError(f"results file {str(path)!r} has an unknown suffix", value=str(path),
                         rule="results are written as NetCDF (.nc) or Zarr (.zarr)", fix="use out.nc or out.zarr")
    return suffix[1:]


def write_dataset(ds, path: str | os.PathLike) -> Path:
    """write_dataset(ds, path): write atomically (temporary name, then rename) as NetCDF (``.nc``)
    or Zarr (``.zarr``, format 2 with consolidated metadata), so a reader never sees a half-written
    file and a kill keeps the previous one. Returns the path.

    Raises:
        InputError: an unknown suffix, a ``.zarr`` path that exists and is not a Zarr store (it is
            never replaced), a ``.nc`` path that is a folder, or an unwritable folder.
    """
    path = Path(path)
    kind = output_suffix(path)
    fmu = ds.attrs.get("fmu_path")
    ds = describe(ds)  # units, long_name, model identity, CF attributes, no fmu_path (pysweep.metadata)
    for name, var in ds.variables.items():  # NetCDF cannot store bool
        if var.dtype == bool:
            ds[name] = var.astype(np.int8)
    if fmu is not None:  # the FMU's path stays on this machine: in the log, not in the file
        import logging

        logging.getLogger("pysweep.results").info("%s: from the FMU %s", path, fmu)
    if kind == "nc":
        # CF: a coordinate variable has no _FillValue; text is a char array (CF checkers and
        # NetCDF-3 readers do not take variable-length strings); xarray reads both back as written
        encoding = {name: {"_FillValue": None} for name in ds.coords if ds[name].dtype.kind in "fiu"}
        encoding.update({name: {"dtype": "S1"} for name, var in ds.variables.items() if var.dtype.kind in "UO"})
        with atomic_output(path) as tmp:
            try:
                import h5py  # noqa: F401  (h5netcdf needs it for writing)

                ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
            except ImportError:  # NetCDF-3 via SciPy: no int64, no bool
                for name, var in ds.variables.items():
                    if var.dtype == np.int64:
                        ds[name] = var.astype(np.int32)
                ds.to_netcdf(tmp, engine="scipy", encoding=encoding)
        return path
    _check_target(path, "zarr")
    tmp = _temporary(path)
    old = path.with_name(f".{path.name}.{os.getpid()}.old")
    _remove(tmp)
    try:
        # format 2: its string coordinates are specified (format 3's warn); consolidated, so that
        # xarray opens it without a warning
        ds.to_zarr(tmp, mode="w", consolidated=True, zarr_format=2)
        _fsync(tmp)
        if path.exists():
            os.replace(path, old)
        os.replace(tmp, path)
    finally:
        _remove(tmp)
        _remove(old)
    return path
