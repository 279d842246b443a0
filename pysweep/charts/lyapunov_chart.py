"""Lyapunov charts over an F–Ω grid (Alabi, Gupta & Barry 2023, Sec. 5, Fig. 7) and parametric
studies of the absorber (Figs. 8–10).

Each Ω column is a forward sweep in F from rest and a backward sweep from the forward sweep's end
(state hand-off, ``pysweep.timedomain.sweep.run_column``), with a twin-run Lyapunov spectrum and class per
point. A point is *unsafe* when its motion is quasi-periodic or chaotic. Per direction the chart
gives the unsafe **area** (number of unsafe cells × ΔΩ × ΔF, in the units of the Ω–F plane) and
the **onset F** per Ω (the smallest unsafe F of the column; NaN if the column is safe).

Undecided cells (the class of a point whose exponent's uncertainty still covers a class threshold
after the averaging budget, ``pysweep.timedomain.lyapunov``) have codes of their own (``CODES``): "undecided
(quasi-periodic or chaotic)" (3) is unsafe whichever it is, and counts as unsafe; "undecided
(periodic or quasi-periodic)" (4) and "undecided (periodic, quasi-periodic or chaotic)" (5) may be
safe or unsafe: they are counted apart (``undecided``), and the unsafe area is then the range
[decided unsafe, decided unsafe + these] (``unsafe_area_range``), the onset the range
[lowest F counting them unsafe, lowest decided unsafe F] (``onset(..., undecided=True)``).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import xarray as xr

from pysweep.errors import InputError, PysweepError, UnknownNameError
from pysweep.fmi.system import SystemSpec, worker_system
from pysweep.provenance import file_sha256, package_versions
from pysweep.results import Status
from pysweep.runner.execution import ColumnStore, check_execution, run_columns
from pysweep.timedomain.classes import is_undecided, undecided_between
from pysweep.timedomain.lyapunov import DEFAULT_MAX_PERIODS
from pysweep.timedomain.periodic import DEFAULT_TRANSIENT_RTOL, check_transient_rtol
from pysweep.timedomain.sweep import LYAPUNOV_METHODS, run_column
from pysweep.timedomain.variational import kernel_for
from pysweep.toolchain import build_fmu

CLASSES = ("periodic", "quasi-periodic", "chaotic")
FAILED = -1
#: class code -> class name; the codes 3-5 are the undecided classes of a chart (hyperchaotic counts
#: as chaotic, so "undecided (chaotic or hyperchaotic)" is chaotic)
CODES = {FAILED: "failed", 0: "periodic", 1: "quasi-periodic", 2: "chaotic",
         3: "undecided (quasi-periodic or chaotic)", 4: "undecided (periodic or quasi-periodic)",
         5: "undecided (periodic, quasi-periodic or chaotic)"}
UNSAFE_CODES = (1, 2, 3)  # quasi-periodic or chaotic, or undecided between the two: unsafe either way
UNDECIDED_CODES = (4, 5)  # may be safe or unsafe: counted apart
DIRECTIONS = ("forward", "backward")
MESSAGE_LENGTH = 400  # characters of a failed column's message kept in the dataset/store


METHOD_CODES = {"floquet": 0, "variational": 1, "twin": 2}  # the chart's lyapunov_method codes (-1: none)


def class_code(name) -> int:
    """The chart's code of a class (``CODES``): 0 periodic, 1 quasi-periodic, 2 chaotic (hyperchaotic
    counts as chaotic), 3-5 undecided by the classes named (equilibrium counts as periodic), -1
    anything else (failed)."""
    name = str(name)
    if is_undecided(name):
        merged = {_CHART_CLASS.get(c, c) for c in undecided_between(name)}
        if not merged <= set(CLASSES):
            return FAILED
        if len(merged) == 1:
            return CLASSES.index(merged.pop())
        return {frozenset(("quasi-periodic", "chaotic")): 3,
                frozenset(("periodic", "quasi-periodic")): 4}.get(frozenset(merged), 5)
    name = _CHART_CLASS.get(name, name)
    return CLASSES.index(name) if name in CLASSES else FAILED


_CHART_CLASS = {"hyperchaotic": "chaotic", "equilibrium": "periodic"}


def flag_token(name: str) -> str:
    """A class name as one CF ``flag_meanings`` token ("undecided (quasi-periodic or chaotic)" ->
    "undecided_quasi-periodic_or_chaotic")."""
    return name.replace("(", "").replace(")", "").replace(",", "").replace(" ", "_")


def name_of_token(token: str) -> str:
    """The class name of a ``flag_meanings`` token (the inverse of ``flag_token`` for ``CODES``)."""
    return {flag_token(n): n for n in CODES.values()}.get(token, token)


FLAG_VALUES = " ".join(str(c) for c in CODES)
FLAG_MEANINGS = " ".join(flag_token(n) for n in CODES.values())


@dataclass(frozen=True)
class ColumnResult:
    """One direction of one Ω column, as a chart column task gives it back: per point the class
    ``code`` (``class_code``; -1 failed or not done), ``exponents``, ``spread`` and ``uncertainty``
    (None if no spectrum), ``amplitude``, ``period``, ``transient_periods`` and the spectrum
    ``method``; the sweep's ``status`` (``Status``) and ``message``."""

    code: np.ndarray
    exponents: np.ndarray | None
    spread: np.ndarray | None
    amplitude: np.ndarray
    period: np.ndarray
    status: int
    message: str
    transient_periods: np.ndarray | None = None
    method: np.ndarray | None = None
    uncertainty: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.status == Status.OK

    @classmethod
    def failed(cls, n: int, message: str, status: int = Status.FAILED) -> ColumnResult:
        return cls(np.full(n, FAILED, np.int8), None, None, np.full(n, np.nan), np.zeros(n, np.int16), status, message)

    @classmethod
    def of(cls, r, n: int) -> ColumnResult:
        """From one direction of ``pysweep.timedomain.sweep.run_column`` (a SweepResult in ascending F)."""
        done = np.asarray(r.done, bool)
        cls_ = r.lyapunov_class if r.lyapunov_class is not None else [None] * n
        codes = np.array([class_code(c) for c in cls_], dtype=np.int8)
        codes[~done] = FAILED
        amp = np.asarray(r.amplitude, float)
        return cls(codes, None if r.exponents is None else np.asarray(r.exponents, float),
                   None if r.lyapunov_spread is None else np.asarray(r.lyapunov_spread, float),
                   amp[:, 0] if amp.ndim > 1 else amp, np.asarray(r.period), r.status, r.message,
                   None if r.transient_periods is None else np.asarray(r.transient_periods), r.lyapunov_method,
                   None if r.lyapunov_uncertainty is None else np.asarray(r.lyapunov_uncertainty, float))


@dataclass(frozen=True)
class ChartColumnTask:
    """One Ω column of a chart as a work item: the ``system`` (its parameters with Ω set), the
    grid ``F_values`` in ``parameter``, and the keywords of the spectra and the sweeps."""

    system: SystemSpec
    omega: float
    F_values: tuple
    parameter: str
    lyapunov: dict
    sweep: dict


def column_task(fmu: str, fmu_sha256: str, *, omega: float, F_values, parameters: dict, parameter: str,
                omega_name: str, lyapunov: dict, sweep: dict, tolerance: float = 1e-8, interface: str | None = None,
                states=None) -> ChartColumnTask:
    """The work item of one Ω column, from its parts (as a chart makes it)."""
    spec = SystemSpec(str(fmu), fmu_sha256, tolerance, interface, None if states is None else tuple(states),
                      {**parameters, omega_name: float(omega)}, {}, (omega_name, parameter))
    return ChartColumnTask(spec, float(omega), tuple(float(f) for f in F_values), parameter, lyapunov, sweep)


def chart_column(task: ChartColumnTask) -> dict[str, ColumnResult]:
    """Compute one Ω column (module-level so that it can be sent to worker processes): {direction:
    ColumnResult}. A column whose FMU fails comes back with its points marked failed and the FMU's
    message."""
    n = len(task.F_values)
    try:
        system = task.system.open()
        col = run_column(system, np.asarray(task.F_values), task.omega, parameter=task.parameter,
                         lyapunov=task.lyapunov, **task.sweep)
    except PysweepError as exc:
        return {d: ColumnResult.failed(n, str(exc).splitlines()[0]) for d in DIRECTIONS}
    return {d: ColumnResult.of(col[d], n) if d in col else ColumnResult.failed(n, "the forward sweep failed",
                                                                               Status.NOT_RUN)
            for d in DIRECTIONS}


@dataclass(frozen=True)
class ChartResult:
    """A Lyapunov chart.

    Attributes:
        dataset: xarray Dataset, dims (direction: 2, Omega: nΩ, F: nF[, exponent: M]) with
            ``classification`` (int8: 0 periodic, 1 quasi-periodic, 2 chaotic, 3-5 undecided,
            -1 failed: ``CODES``), ``lambda_max``, ``exponents``, ``spread``, ``uncertainty``,
            ``amplitude``, ``period``, ``column_done``,
            ``failure`` (direction, Omega): the message of a failed sweep ("" if none),
            ``lyapunov_method`` (int8: how each point's spectrum was computed, ``METHOD_CODES``:
            0 Floquet, 1 variational, 2 twin runs, -1 none), ``transient_periods`` (int32: the
            transient periods each point ran, fewer than n_transient where it settled).
        store: the Zarr store path (or None).
        n_computed, n_resumed: columns computed in this call / found done in the store.
        reused: True when an equivalent chart passed as ``reuse`` was returned.
        wall_time: seconds.
        success, status, message: success iff every column is done with no failed point.
    """

    dataset: object
    store: Path | None
    n_computed: int
    n_resumed: int
    wall_time: float
    success: bool = True
    status: int = 0
    message: str = "all columns computed"
    summary_: dict = field(default_factory=dict)
    reused: bool = False  # an equivalent chart given in ``reuse``, returned as it was

    def unsafe(self, direction: str = "backward") -> np.ndarray:
        """(nΩ, nF) bool: quasi-periodic or chaotic, or undecided between the two (``UNSAFE_CODES``)."""
        c = self.dataset["classification"].sel(direction=direction).values
        return np.isin(c, UNSAFE_CODES)

    def undecided(self, direction: str = "backward") -> np.ndarray:
        """(nΩ, nF) bool: undecided between a safe and an unsafe class (``UNDECIDED_CODES``)."""
        c = self.dataset["classification"].sel(direction=direction).values
        return np.isin(c, UNDECIDED_CODES)

    def cell_area(self) -> float:
        om, F = self.dataset["Omega"].values, self.dataset["F"].values
        d_om = (om[-1] - om[0]) / (len(om) - 1) if len(om) > 1 else 1.0
        d_F = (F[-1] - F[0]) / (len(F) - 1) if len(F) > 1 else 1.0
        return float(d_om * d_F)

    def unsafe_area(self, direction: str = "backward") -> float:
        """The decided unsafe area (cells × ΔΩ × ΔF); the lower end of ``unsafe_area_range``."""
        return float(self.unsafe(direction).sum() * self.cell_area())

    def unsafe_area_range(self, direction: str = "backward") -> tuple[float, float]:
        """(decided unsafe area, the same + the undecided cells' area): where the true area lies."""
        lo = self.unsafe_area(direction)
        return lo, lo + float(self.undecided(direction).sum() * self.cell_area())

    def onset(self, direction: str = "backward", undecided: bool = False) -> np.ndarray:
        """(nΩ,) the smallest unsafe F of each column, NaN where the column is safe; ``undecided``:
        counting the undecided cells as unsafe (the lower end of the onset's range)."""
        F = self.dataset["F"].values
        u = self.unsafe(direction) | (self.undecided(direction) if undecided else False)
        return np.array([F[row].min() if row.any() else np.nan for row in u])

    def summary(self) -> dict:
        om = self.dataset["Omega"].values
        out = {"success": self.success, "message": self.message, "n_computed": self.n_computed,
               "n_resumed": self.n_resumed, "wall_time_s": round(self.wall_time, 3)}
        if "lyapunov_method" in self.dataset:
            codes = self.dataset["lyapunov_method"].values
            out["lyapunov_methods"] = {m: int((codes == c).sum()) for m, c in METHOD_CODES.items()}
        if "transient_periods" in self.dataset:
            tp = self.dataset["transient_periods"].values
            done = self.dataset["classification"].values >= 0
            out["transient_periods_mean"] = round(float(tp[done].mean()), 1) if done.any() else None
        for d in DIRECTIONS:
            onset, low = self.onset(d), self.onset(d, undecided=True)
            out[d] = {"unsafe_area": self.unsafe_area(d), "unsafe_area_upper": self.unsafe_area_range(d)[1],
                      "unsafe_cells": int(self.unsafe(d).sum()), "undecided_cells": int(self.undecided(d).sum()),
                      "class_cells": {name: int((self.dataset["classification"].sel(direction=d).values == c).sum())
                                      for c, name in CODES.items()},
                      "min_onset_F": None if np.all(np.isnan(onset)) else float(np.nanmin(onset)),
                      "min_onset_F_lower": None if np.all(np.isnan(low)) else float(np.nanmin(low)),
                      "onset_F": {f"{o:.6g}": (None if np.isnan(v) else float(v)) for o, v in zip(om, onset)}}
        return out


def _template(omegas, F_values, n_exp: int):

    nO, nF = len(omegas), len(F_values)
    shape = (2, nO, nF)
    return xr.Dataset(
        {
            "classification": (("direction", "Omega", "F"), np.full(shape, FAILED, np.int8),
                               {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS}),
            "lambda_max": (("direction", "Omega", "F"), np.full(shape, np.nan)),
            "exponents": (("direction", "Omega", "F", "exponent"), np.full(shape + (n_exp,), np.nan)),
            "spread": (("direction", "Omega", "F", "exponent"), np.full(shape + (n_exp,), np.nan)),
            "uncertainty": (("direction", "Omega", "F", "exponent"), np.full(shape + (n_exp,), np.nan)),
            "amplitude": (("direction", "Omega", "F"), np.full(shape, np.nan)),
            "period": (("direction", "Omega", "F"), np.zeros(shape, np.int16)),
            "transient_periods": (("direction", "Omega", "F"), np.zeros(shape, np.int32)),
            "lyapunov_method": (("direction", "Omega", "F"), np.full(shape, -1, np.int8),
                                {"flag_values": "-1 0 1 2", "flag_meanings": "none floquet variational twin"}),
            # why a column's points failed (the FMU's message), "" where none did
            "failure": (("direction", "Omega"), np.full((2, nO), "", dtype=f"<U{MESSAGE_LENGTH}")),
        },
        coords={"direction": list(DIRECTIONS), "Omega": np.asarray(omegas, float), "F": np.asarray(F_values, float),
                "exponent": np.arange(1, n_exp + 1)},
    )


def _largest_state_exponent(exps: np.ndarray) -> np.ndarray:
    """λ₁ of the N-dimensional part: the autonomous form's spectrum holds the forcing-phase
    exponent as an exact 0.0, which is dropped before taking the maximum."""
    out = np.full(exps.shape[0], np.nan)
    for i, row in enumerate(exps):
        if not np.isfinite(row).any():
            continue
        zero = np.flatnonzero(row == 0.0)
        out[i] = np.nanmax(np.delete(row, zero[:1]))
    return out


def _column_dataset(result: dict, omega: float, F_values, n_exp: int):

    nF = len(F_values)
    arrays = {k: [] for k in ("classification", "lambda_max", "exponents", "spread", "uncertainty", "amplitude",
                              "period", "transient_periods", "lyapunov_method")}
    for d in DIRECTIONS:
        r = result[d]
        exps = r.exponents if r.exponents is not None else np.full((nF, n_exp), np.nan)
        if exps.shape != (nF, n_exp):  # a failed point's spectrum may be shorter
            exps = np.full((nF, n_exp), np.nan)
        spread = r.spread if r.spread is not None and r.spread.shape == (nF, n_exp) else np.full((nF, n_exp), np.nan)
        unc = r.uncertainty if r.uncertainty is not None and r.uncertainty.shape == (nF, n_exp) \
            else np.full((nF, n_exp), np.nan)
        arrays["classification"].append(r.code)
        arrays["lambda_max"].append(_largest_state_exponent(exps))
        arrays["exponents"].append(exps)
        arrays["spread"].append(spread)
        arrays["uncertainty"].append(unc)
        arrays["amplitude"].append(r.amplitude)
        arrays["period"].append(np.asarray(r.period, np.int16))
        tp = r.transient_periods
        arrays["transient_periods"].append(np.zeros(nF, np.int32) if tp is None else np.asarray(tp, np.int32))
        methods = r.method
        arrays["lyapunov_method"].append(np.full(nF, -1, np.int8) if methods is None else
                                         np.array([METHOD_CODES.get(str(m), -1) for m in methods], np.int8))
    dims3 = ("direction", "Omega", "F")
    data = {k: (dims3, np.stack(v)[:, None, :].astype(t))
            for k, v, t in [("classification", arrays["classification"], np.int8),
                            ("lambda_max", arrays["lambda_max"], float),
                            ("amplitude", arrays["amplitude"], float),
                            ("period", arrays["period"], np.int16),
                            ("transient_periods", arrays["transient_periods"], np.int32),
                            ("lyapunov_method", arrays["lyapunov_method"], np.int8)]}
    for k in ("exponents", "spread", "uncertainty"):
        data[k] = (dims3 + ("exponent",), np.stack(arrays[k])[:, None, :, :].astype(float))
    failure = [(result[d].message or "") if result[d].status != Status.OK else "" for d in DIRECTIONS]
    data["failure"] = (("direction", "Omega"), np.array([[m[:MESSAGE_LENGTH]] for m in failure],
                                                          dtype=f"<U{MESSAGE_LENGTH}"))
    return xr.Dataset(data, coords={"direction": list(DIRECTIONS), "Omega": [omega], "F": np.asarray(F_values, float)})


def _equivalent(settings: dict, probe) -> str:
    """The settings with the parameters that equal the FMU's own start values dropped, as a
    canonical string: two charts with equal strings compute the same thing."""
    starts = {n: probe.info.variables[n].start for n in settings.get("parameters", {}) if n in probe.info.variables}
    params = {n: v for n, v in settings.get("parameters", {}).items()
              if starts.get(n) is None or float(starts[n]) != float(v)}
    return json.dumps({**settings, "parameters": params}, sort_keys=True)


def _axes(probe, parameter, omega_name) -> tuple[str, str]:
    """The chart's amplitude and frequency parameters: given, or declared by the FMU."""
    out = []
    for given, own, what, flag in ((parameter, probe.amplitude_name, "forcing amplitude", "parameter"),
                                   (omega_name, probe.omega_name, "forcing frequency", "omega_name")):
        name = given if given is not None else own
        if name is None:
            raise InputError(f"the FMU declares no {what} and none was given", value=None,
                             rule=f"a chart's axes are its {what} and its other forcing parameter",
                             fix=f"pass {flag}=NAME (CLI --forcing-frequency NAME for the frequency)")
        out.append(name)
    return tuple(out)


def _check_grid(name: str, values) -> np.ndarray:
    v = np.atleast_1d(np.asarray(values, float))
    if v.size == 0:
        raise InputError(f"the {name} grid has 0 points", value=list(v), rule="a grid has at least 1 point",
                         fix=f"e.g. --{name.lower()} 1.4:2:60" if name == "Omega" else "e.g. --F 0:500:50")
    if not np.all(np.isfinite(v)):
        raise InputError(f"the {name} grid holds non-finite values", value=list(v), rule="finite numbers")
    if v.size > 1 and not (np.all(np.diff(v) > 0)):
        raise InputError(f"the {name} grid is not strictly increasing", value=list(v),
                         rule="start:stop:count with stop > start", fix="sort the values")
    return v


@dataclass(frozen=True)
class ChartSettings:
    """The settings of a Lyapunov chart (the keywords of ``lyapunov_chart``, documented there), as
    one object that relays (a parametric study, the paper) pass on."""

    model: str | None = None
    parameters: dict | None = None
    parameter: str | None = None
    omega_name: str | None = None
    n_transient: int = 300
    transient_rtol: float | None = DEFAULT_TRANSIENT_RTOL
    n_periods: int = 50
    n_lyapunov: int = 1000
    max_lyapunov: int | None = None  # the averaging budget of an undecided point (None: max(n_lyapunov, 8000))
    lyapunov_tol: float | None = None
    tolerance: float = 1e-8
    n_exponents: int | None = 2
    lyapunov_method: str = "variational"
    store: object = None
    fresh: bool = False
    workers: int | None = 1
    scheduler: object = None
    progress: bool = False
    extra_sweep: dict | None = None
    interface: str | None = None
    states: object = None
    reuse: tuple = ()
    forcing_frequency: str | None = None  # the system's keyword (CLI --forcing-frequency): omega_name if that is unset


@dataclass(frozen=True)
class _ChartPlan:
    """A chart's settings checked and resolved: the FMU, its probe, the axes, the spectra's and the
    sweeps' keywords, the stored ``record`` of the settings."""

    s: ChartSettings
    fmu: str
    fmu_sha256: str
    probe: object
    omegas: np.ndarray
    F_values: np.ndarray
    parameters: dict
    parameter: str
    omega_name: str
    n_exp: int
    lyap: dict
    sweep_kw: dict
    record: dict

    def task(self, i: int) -> ChartColumnTask:
        return column_task(self.fmu, self.fmu_sha256, omega=self.omegas[i], F_values=self.F_values,
                           parameters=self.parameters, parameter=self.parameter, omega_name=self.omega_name,
                           lyapunov=self.lyap, sweep=self.sweep_kw, tolerance=self.s.tolerance,
                           interface=self.probe.interface, states=self.s.states)


def lyapunov_chart(fmu=None, *, omegas, F_values, settings: ChartSettings | None = None, **keywords) -> ChartResult:
    """lyapunov_chart(fmu=None, *, model=None, omegas, F_values, parameters=None,
    parameter=None, omega_name=None, n_transient=300, transient_rtol=1e-9, n_periods=50, n_lyapunov=1000,
    max_lyapunov=None, lyapunov_tol=None, tolerance=1e-8, n_exponents=2, lyapunov_method="variational", store=None,
    fresh=False, workers=1, scheduler=None, progress=False) -> ChartResult

    (The keywords are the fields of ``ChartSettings``; ``settings=`` passes them as one object, the
    keywords given override its fields.)

    The safe/unsafe Lyapunov chart (Fig. 7) over ``omegas`` × ``F_values``, both sweep directions.

    Keywords:
        fmu: an FMU path, or ``model``: a shipped model, built on demand (one of the two).
        parameter, omega_name: the chart's F and Ω axes (default: the forcing amplitude and
            frequency the FMU declares, ``pysweep.dynamics.forcing``).
        parameters: other parameter values (e.g. ``{"krnl2": 2.7e-8}``), the same for every column.
        n_transient: transient periods per sweep point (default 300, the paper's setting), at most:
        transient_rtol: a point's transient ends once its stroboscopic states repeat to this
            relative tolerance (default 1e-9; 0 = every period; ``sweep``'s keyword). The chart
            variable ``transient_periods`` holds the periods run.
        n_periods: recorded periods per point for the amplitude and the period (default 50).
        n_lyapunov: averaging periods of each point's spectrum (default 1000).
        max_lyapunov: the budget: a point whose class is undecided by the uncertainty of its
            exponents is averaged longer (doubling), up to this many periods (default
            max(n_lyapunov, 8000)); still undecided, it gets an undecided code (``CODES``).
        lyapunov_tol: classification tolerance on λ₁ (default: ``pysweep.timedomain.lyapunov``'s).
        n_exponents: leading exponents per point (default 2: λ₁ decides the class and λ₂ shows the
            second zero of a torus; the phase exponent 0 is added); None = the full spectrum.
        lyapunov_method: "variational" (default): at points where shooting verified an
            asymptotically stable periodic orbit, its exact Floquet exponents ln|μ|/T; at the other
            points the variational equations compiled from the FMU's Modelica sources, averaged
            longer where the class is undecided by their uncertainty, twin runs where the motion
            changed while it was averaged (``pysweep.timedomain.variational``; 2.5-5x faster per such point;
            twin runs everywhere, with a note in the message, for an FMU that carries no sources).
            "floquet": the Floquet exponents, twin runs at every other point. "twin": twin runs at
            every point (the paper's method; ~3x the cost of "floquet" on the nominal chart). Every
            method decides a class only outside the exponents' uncertainty (``max_lyapunov``).
        store: a Zarr path: columns are written as they complete; re-running resumes; a store of
            other settings is refused (``StoreMismatchError``); ``fresh=True`` starts over.
        workers: local processes (1 = serial; None = one per CPU). scheduler: a Dask address or
            Client (then the columns run there). Every mode gives the same arrays, and a chart does
            not depend on what ran before it in the process or worker.
        interface, states: as ``FMUSystem`` (default: its interface rule; the FMU's states).
        reuse: charts already computed (ChartResults, e.g. Fig. 7's nominal chart in a study of
            an absorber parameter): one made with the same FMU, grids and settings and the same
            effective parameter values (a parameter set to the FMU's own value counts as unset)
            is returned as it is instead of being computed again.

    A column whose FMU fails (e.g. a Discard at its first point) is kept with its points marked
    failed (classification -1); the message says where and why; the chart completes.
    """
    t0 = time.perf_counter()
    s = replace(settings or ChartSettings(), **keywords)
    plan = _plan_chart(fmu, omegas, F_values, s)
    same = _equivalent(plan.record, plan.probe)
    for chart in s.reuse or ():
        stored = json.loads(chart.dataset.attrs.get("settings", "{}"))
        if stored and chart.success and _equivalent(stored, plan.probe) == same:
            return ChartResult(chart.dataset, chart.store, 0, len(plan.omegas), chart.wall_time, success=True,
                               status=0, message=chart.message, reused=True)
    template = _template(plan.omegas, plan.F_values, plan.n_exp)
    template.attrs.update({"versions": json.dumps(package_versions(), sort_keys=True), "fmu_path": plan.fmu})
    if s.lyapunov_method == "variational":  # built here once (the workers reuse the cached library)
        binding, why = kernel_for(plan.fmu, plan.fmu_sha256, plan.n_exp - 1)
        template.attrs["lyapunov_note"] = (why if binding is not None else
                                           f"no variational kernel ({why}): twin runs at the non-periodic points")
    check_execution(workers=s.workers, scheduler=s.scheduler)  # before the store is created or deleted
    cstore = ColumnStore.open(s.store, template, plan.record, column_dim="Omega", fresh=s.fresh) if s.store else None
    try:
        return _run_chart(plan, cstore, template, t0)
    finally:
        if cstore:
            cstore.close()


def chart_key(fmu=None, *, omegas, F_values, settings: ChartSettings | None = None, **keywords) -> str:
    """What ``reuse`` compares: two charts with the same key compute the same thing (the settings
    checked and resolved as ``lyapunov_chart`` does, parameters equal to the FMU's own dropped)."""
    plan = _plan_chart(fmu, omegas, F_values, replace(settings or ChartSettings(), **keywords))
    return _equivalent(plan.record, plan.probe)


def _plan_chart(fmu, omegas, F_values, s: ChartSettings) -> _ChartPlan:
    """Check every setting (one InputError or UnknownNameError naming the first bad one) and resolve
    the FMU, its axes and the keywords, before any worker starts or any store is touched."""
    omegas = _check_grid("Omega", omegas)
    F_values = _check_grid("F", F_values)
    if s.max_lyapunov is not None and not (int(s.max_lyapunov) == s.max_lyapunov and s.max_lyapunov >= s.n_lyapunov):
        raise InputError(f"max_lyapunov = {s.max_lyapunov!r} is not a whole number >= n_lyapunov = {s.n_lyapunov}",
                         value=s.max_lyapunov, rule="the averaging budget is at least the averaging length",
                         fix=f"--max-lyapunov {max(int(s.n_lyapunov), 8000)}")
    for name in ("n_transient", "n_periods", "n_lyapunov"):
        v, lo = getattr(s, name), 0 if name == "n_transient" else 1
        if int(v) != v or v < lo:
            raise InputError(f"{name} = {v!r} is not a whole number >= {lo}", value=v, rule=f"{name} >= {lo}",
                             fix=f"e.g. --{name.replace('_', '-')} 300")
    if fmu is None:
        if s.model is None:
            raise InputError("no FMU and no model given", value=None, rule="lyapunov_chart(fmu, ...) or model=...",
                             fix="pass the FMU's path (CLI --fmu) or a shipped model (--model)")
        fmu = build_fmu(s.model).path
    fmu = str(Path(fmu).resolve())
    parameters = dict(s.parameters or {})
    fmu_sha256 = file_sha256(fmu)
    states = None if s.states is None else list(s.states)
    parameter, omega_name = _axes(worker_system(fmu, fmu_sha256, s.tolerance, s.interface, states), s.parameter,
                                  s.omega_name or s.forcing_frequency)
    probe = worker_system(fmu, fmu_sha256, s.tolerance, s.interface, states, (omega_name, parameter))  # the columns'
    _check_names(probe, parameters, parameter, omega_name)
    k = _check_method(probe, s)
    budget = max(int(s.n_lyapunov), DEFAULT_MAX_PERIODS) if s.max_lyapunov is None else int(s.max_lyapunov)
    lyap = {"n_periods": int(s.n_lyapunov), "max_periods": budget, "n_exponents": k, "method": s.lyapunov_method}
    lyap["hyperchaos"] = False  # chaotic and hyperchaotic are one class here (code 2): λ₁ decides
    if s.lyapunov_tol is not None:
        lyap["tol"] = float(s.lyapunov_tol)
    sweep_kw = {"n_transient": int(s.n_transient), "transient_rtol": s.transient_rtol, "n_periods": int(s.n_periods),
                **(s.extra_sweep or {})}
    sweep_kw["transient_rtol"] = check_transient_rtol(sweep_kw["transient_rtol"])  # before any worker starts
    record = {"omegas": [float(o) for o in omegas], "F_values": [float(f) for f in F_values],
              "parameters": parameters, "parameter": parameter, "omega_name": omega_name,
              "sweep": sweep_kw, "lyapunov": lyap, "tolerance": s.tolerance, "fmu_sha256": fmu_sha256,
              "interface": probe.interface, "states": list(probe.state_names)}
    # autonomous form: the forcing phase adds the exponent 0
    return _ChartPlan(s, fmu, fmu_sha256, probe, omegas, F_values, parameters, parameter, omega_name, k + 1, lyap,
                      sweep_kw, record)


def _check_names(probe, parameters: dict, parameter: str, omega_name: str) -> None:
    for name in list(parameters) + [parameter, omega_name]:
        if name not in probe.parameter_names:
            raise UnknownNameError(name, "parameter", list(probe.parameter_names))
    for axis in (parameter, omega_name):
        if axis in parameters:
            raise InputError(f"{axis} = {parameters[axis]!r} is set, but {axis} is an axis of the chart",
                             value=axis, rule=f"the chart's grids give {parameter} and {omega_name}",
                             fix=f"drop --set {axis}=...; give its grid instead")


def _check_method(probe, s: ChartSettings) -> int:
    """The number of exponents per point (checked) after checking the spectrum method."""
    n_states, n_exponents = probe.n_states, s.n_exponents
    if n_exponents is not None and not (isinstance(n_exponents, int) and 1 <= n_exponents <= n_states):
        raise InputError(f"n_exponents = {n_exponents!r} is not in 1..{n_states}", value=n_exponents,
                         rule=f"1 <= n_exponents <= {n_states}", fix="n_exponents=2, or None for all")
    if s.lyapunov_method not in LYAPUNOV_METHODS:
        raise InputError(f"lyapunov_method {s.lyapunov_method!r} is not one of {', '.join(LYAPUNOV_METHODS)}",
                         value=s.lyapunov_method, rule=" | ".join(LYAPUNOV_METHODS), fix="lyapunov_method='floquet'")
    return n_states if n_exponents is None else n_exponents


def _run_chart(plan: _ChartPlan, cstore, template, t0: float) -> ChartResult:
    s, omegas = plan.s, plan.omegas
    done = cstore.done() if cstore else np.zeros(len(omegas), bool)
    n_resumed = int(done.sum())
    columns: dict[int, object] = {}
    failures: list[str] = []

    def on_result(index, result):
        col = _column_dataset(result, float(omegas[index]), plan.F_values, plan.n_exp)
        if cstore:
            cstore.write_column(index, col)
        columns[index] = col
        for d in DIRECTIONS:
            if result[d].status != Status.OK:
                failures.append(f"Omega={omegas[index]:.6g} {d}: {result[d].status}"
                                + (f": {result[d].message}" if result[d].message else ""))

    items = [(i, plan.task(i)) for i in range(len(omegas)) if not done[i]]
    run_columns(chart_column, items, workers=s.workers, scheduler=s.scheduler, on_result=on_result,
                progress=s.progress, description="Lyapunov chart")
    if cstore:
        ds = cstore.load()
    else:
        ds = xr.concat([columns[i] for i in sorted(columns)], dim="Omega")
        ds["column_done"] = (("Omega",), np.ones(len(omegas), bool))
    ds.attrs.update(template.attrs)
    ds.attrs["settings"] = json.dumps(plan.record, sort_keys=True)
    ok, msg = _chart_message(ds, omegas, failures, cstore)
    return ChartResult(ds, Path(s.store) if s.store else None, len(items), n_resumed, time.perf_counter() - t0,
                       success=ok, status=0 if ok else 1, message=msg)


def _chart_message(ds, omegas, failures: list, cstore) -> tuple[bool, str]:
    failed_points = int((ds["classification"].values == FAILED).sum())
    ok = bool(ds["column_done"].values.all()) and failed_points == 0
    if not failures:  # resumed: the messages stored with the columns
        failures = [f"Omega={o:.6g} {d}: {m}" for d, row in zip(DIRECTIONS, ds["failure"].values)
                    for o, m in zip(omegas, row) if m]
    msg = "all columns computed" if ok else (
        f"{failed_points} points failed" + (f" ({'; '.join(failures[:4])})" if failures else ""))
    if ds.attrs.get("lyapunov_note", "").startswith("no variational kernel"):
        msg += f"; {ds.attrs['lyapunov_note']}"
    recomputed = getattr(cstore, "recomputed", None) if cstore else None
    if recomputed:
        msg += f"; {len(recomputed)} damaged stored columns were recomputed"
    return ok, msg
