"""What the absorber does for the operator's hand: the physical (SI) acceleration of the handle
(the machine body H, where ISO 5349-1 measures) and, secondary, of the hand-arm mass, their
ISO 5349-1 weighted r.m.s. a_hw and the daily-exposure figures, at one operating point or over
the F–Ω plane, with and without the absorber.

Scales (nondimensional models → SI). The scaled model has time τ = ω1·t and displacements
y = x/x0 with ω1 = √(k_HL/m1) and x0 = g/ω1² (Alabi, Gupta & Barry 2023, Sec. 2; Table 1:
m1 = m_H + m_s = 1.749 kg, k_HL = 3.0e5 N/m, so ω1 = 414.16 rad/s, x0 = 5.72e-5 m with
g = 9.81 m/s²). Hence

    acceleration   a = x0·ω1²·y'' = g·y''            (the scaled acceleration is in units of g)
    frequency      f = Ω·ω1/(2π) = 65.92·Ω Hz
    force          P = m1·x0·ω1²·F·Ω² = m1·g·F·Ω²    (the forcing F·Ω²·sin(Ωτ) of the model)

The absorber-free baseline (``no-absorber``: machine + hand-arm, ``modelica/NVAI/
HIMHASNoAbsorber*.mo``) keeps m1 and k_HL, so it shares the scales. SI models (``dimensional``,
``no-absorber-dimensional``) use the identity scales (their ``omega`` is in rad/s, their
accelerations in m/s²).

Method at each operating point (``method="auto"``):

* HBM first: the periodic solution on the forward path from rest, followed in F at fixed Ω by
  natural continuation (substeps ≤ ``dF_max``, secant predictor, batched Newton across the Ω
  columns), verified as a stable periodic orbit (Newton converged, no jump between substeps,
  Floquet multipliers from the batched RK4 monodromy of ``pysweep.charts.stability_chart`` all |μ| < 1, the
  highest harmonic's share √(w_H²(A_H²+B_H²)/Σ_m w_m²(A_m²+B_m²)) of the weighted acceleration
  below ``tail_tol`` = 0.02: the harmonics beyond H, smaller still, change a_hw by ≲ tail²/2 =
  2e-4 relative). Its a_hw comes analytically
  from the harmonics: a_hw² = Σ_m |W_h(f_m)|² (A_m² + B_m²)/2 (``pysweep.app.iso5349``).
* Time domain elsewhere (and after the first unverified point of a column, where a forward sweep
  may have jumped): the FMU from the last verified orbit's state, each point handing its final
  state to the next (as ``pysweep.timedomain.sweep``), ``n_transient`` periods discarded, then the filter's
  settling time plus ``n_periods`` periods recorded at ``samples_per_period`` samples and the
  digital W_h filter applied (``pysweep.app.iso5349.weighted_rms``). Periodicity of such points is
  the direct stroboscopic repetition test (``pysweep.timedomain.sweep.stroboscopic_period``, check="direct").

Where (ISO 5349-1, see ``pysweep.app.iso5349``): the standard measures on the vibrating surface the
hand grips, as close as possible to the centre of the gripping zone. Here that is the handle, the
machine body H (velocity state ``vH``): its a_hw, a_hv, A(8) and times to the action and limit
values are the headline everywhere (``a_hw``, ``A8``, ``hours_to_action`` …). The hand-arm mass
``xa`` (``va``) sits inside the operator's arm, behind the skin: its a_hw is about 5× smaller at
the paper's operating points and is reported only as a secondary quantity, always named
``…_hand_arm_mass``.

Record length: the a_hw of a non-periodic time-domain point depends on how long it is averaged.
The record (``n_periods``, default 40) is doubled, continuing the same run, until the relative
expanded uncertainty U (k = 2, ``pysweep.app.iso5349.record_uncertainty``: batch means over 8 blocks
and the difference of the two halves) of both bodies' a_hw is ≤ ``a_hw_rtol`` (default 1 %) or
``max_periods`` (default 1280) are averaged; U is reported with every value (``a_hw_uncertainty``;
for HBM points the truncation bound tail²/2, ≤ 2e-4). Measured at F = 300, Ω = 1.6903 (a torus):
a 40-period record is off by 1.7 % r.m.s.; the record stops at 640 periods with U ≈ 0.5 %, and
the actual error of 640-period records is 0.08 % r.m.s. A(8) carries the same relative U, the
times to the action and limit values twice it.

a_hv = ``axis_factor``·a_hw (one axis, see ``pysweep.app.iso5349``), A(8) and the daily trigger times
to the EU action (2.5 m/s²) and limit (5 m/s²) values follow. The ratio with/without the absorber
is always a_hw with the absorber divided by a_hw without it: > 1 means the absorber makes the
exposure worse.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from pysweep.app import iso5349
from pysweep.equations.modelfunctions import ModelFunctions
from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.system import open_system  # an FMU, or an .ssp's composed system
from pysweep.hbm.floquet import batched_monodromy
from pysweep.hbm.residual import HBMProblem
from pysweep.plots.style import pyplot, save_figure
from pysweep.provenance import file_sha256, provenance_attrs
from pysweep.runner.execution import run_columns
from pysweep.timedomain.sweep import stroboscopic_period
from pysweep.toolchain import build_fmu

G = 9.81  # m/s², the g of x0 = g/ω1² (Table 1: x0 = 5.72e-5 m)
#: The bodies whose a_hw is computed: the handle (the ISO 5349-1 measuring point, the headline) and
#: the hand-arm mass (secondary), with their velocity states.
BODIES = {"handle": "vH", "hand_arm_mass": "va"}
BODY_NAMES = {"handle": "handle (machine body H, the ISO 5349-1 measuring point)",
              "hand_arm_mass": "hand-arm mass xa (inside the arm; not the ISO 5349-1 measuring point)"}
METHODS = ("auto", "hbm", "time-domain")
METHOD_CODES = {"hbm": 0, "time-domain": 1}


@dataclass(frozen=True)
class Scales:
    """Nondimensional → SI. ``omega1`` (rad/s), ``x0`` (m), ``m1`` (kg); ``frequency``/``amplitude``
    the model's parameter names; ``si`` True for a model already in SI units."""

    omega1: float
    x0: float
    m1: float
    frequency: str = "Omega"
    amplitude: str = "F"
    si: bool = False

    @classmethod
    def table1(cls, mH: float = 1.7, ms: float = 0.049, kHL: float = 3.0e5, g: float = G) -> Scales:
        m1 = mH + ms
        w1 = math.sqrt(kHL / m1)
        return cls(w1, g / w1 ** 2, m1)

    @property
    def acceleration(self) -> float:
        """m/s² per unit scaled acceleration: x0·ω1² (= g)."""
        return self.x0 * self.omega1 ** 2

    def frequency_hz(self, Omega):
        return np.asarray(Omega, float) * self.omega1 / (2 * math.pi)

    def Omega_of(self, f_hz):
        return 2 * math.pi * np.asarray(f_hz, float) / self.omega1

    def force_amplitude(self, F, Omega):
        """Physical force amplitude P (N) of the model's forcing F·Ω²·sin(Ωτ)."""
        if self.si:
            raise InputError("an SI model's force amplitude is its Fref·(ω/ωref)²", value=self.amplitude,
                             rule="force_amplitude maps scaled F to N", fix="use the nondimensional model")
        return self.m1 * self.acceleration * np.asarray(F, float) * np.asarray(Omega, float) ** 2

    def F_of(self, force_N, f_hz):
        """Scaled F of a physical force amplitude (N) at a frequency (Hz)."""
        Om = self.Omega_of(f_hz)
        return np.asarray(force_N, float) / (self.m1 * self.acceleration * Om ** 2)


NOMINAL = Scales.table1()
SI = Scales(1.0, 1.0, NOMINAL.m1, frequency="omega", amplitude="Fref", si=True)


def scales_for(functions) -> Scales:
    """The scales of a compiled model: identity for the SI models, Table 1 for the scaled ones."""
    return SI if "omega" in functions.settable_names and "Omega" not in functions.settable_names else NOMINAL


@dataclass(frozen=True)
class ExposureMap:
    """a_hw over an F–Ω grid for one model.

    Arrays (nF, nΩ): ``a_hw_handle`` (the headline: the machine body H, ISO 5349-1's measuring
    point) and ``a_hw_hand_arm_mass`` (secondary) in m/s²; ``u_handle``, ``u_hand_arm_mass`` their
    relative expanded uncertainties (k = 2; record length, or the HBM truncation bound);
    ``record_periods`` (periods averaged; 0 for HBM points, -1 not computed); ``method`` (0 HBM,
    1 time domain, -1 none); ``periodic`` (bool: verified orbit, or a repeating time-domain
    record); ``multiplier`` (|μ|max of the HBM orbit, NaN for time-domain points); ``ok`` (the
    point was computed). ``F``, ``Omega``: the grid; ``f_hz``, ``force_N`` the physical frequency
    (nΩ,) and force amplitude (nF, nΩ) (NaN for SI models). Plus model, n_harmonics, wall_time,
    settings, success/status/message.
    """

    model: str
    F: np.ndarray
    Omega: np.ndarray
    a_hw_handle: np.ndarray
    a_hw_hand_arm_mass: np.ndarray
    u_handle: np.ndarray
    u_hand_arm_mass: np.ndarray
    record_periods: np.ndarray
    method: np.ndarray
    periodic: np.ndarray
    multiplier: np.ndarray
    ok: np.ndarray
    f_hz: np.ndarray
    force_N: np.ndarray
    n_harmonics: int
    success: bool
    status: int
    message: str
    wall_time: float
    settings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    def a_hw(self, body: str = "handle") -> np.ndarray:
        _check_body(body)
        return self.a_hw_handle if body == "handle" else self.a_hw_hand_arm_mass

    def uncertainty(self, body: str = "handle") -> np.ndarray:
        """Relative expanded uncertainty (k = 2) of ``a_hw(body)``."""
        _check_body(body)
        return self.u_handle if body == "handle" else self.u_hand_arm_mass

    def exposure(self, body: str = "handle", *, hours: float = 8.0, axis_factor: float = 1.0) -> dict:
        """{a_hv, A8, hours_to_action, hours_to_limit} arrays (nF, nΩ) for ``body``."""
        a_hv = iso5349.vibration_total_value(self.a_hw(body), axis_factor)
        return {"a_hv": a_hv, "A8": iso5349.daily_exposure(a_hv, hours),
                "hours_to_action": iso5349.time_to_reach(a_hv, iso5349.ACTION_VALUE),
                "hours_to_limit": iso5349.time_to_reach(a_hv, iso5349.LIMIT_VALUE)}

    def to_dataset(self, *, hours: float = 8.0, axis_factor: float = 1.0) -> xr.Dataset:
        """The map as a Dataset: the handle's quantities under their plain names (``a_hw``,
        ``a_hw_uncertainty``, ``a_hv``, ``A8``, ``hours_to_action``, ``hours_to_limit``), the
        hand-arm mass's with the suffix ``_hand_arm_mass``; every variable with units and long_name."""
        dims = ("F", "Omega")
        data = {"method": (dims, self.method.astype(np.int8)), "periodic": (dims, self.periodic.astype(np.int8)),
                "multiplier": (dims, self.multiplier), "ok": (dims, self.ok.astype(np.int8)),
                "record_periods": (dims, self.record_periods.astype(np.int32)),
                "force_N": (dims, self.force_N), "f_hz": ("Omega", self.f_hz)}
        for body in BODIES:
            suffix = "" if body == "handle" else f"_{body}"
            data[f"a_hw{suffix}"] = (dims, self.a_hw(body))
            data[f"a_hw_uncertainty{suffix}"] = (dims, self.uncertainty(body))
            for k, v in self.exposure(body, hours=hours, axis_factor=axis_factor).items():
                data[f"{k}{suffix}"] = (dims, v)
        attrs = provenance_attrs(self.settings, parameters=self.parameters)
        attrs.update(kind="exposure_map", model=self.model, n_harmonics=self.n_harmonics, hours=hours,
                     axis_factor=axis_factor, success=int(self.success), status=self.status,
                     message=self.message, wall_time=self.wall_time, method_codes=json.dumps(METHOD_CODES),
                     measuring_point=BODY_NAMES["handle"])
        ds = xr.Dataset(data, coords={"F": self.F, "Omega": self.Omega}, attrs=attrs)
        for name in ds.data_vars:
            ds[name].attrs.update(_variable_attrs(name))
        return ds


_QUANTITIES = {
    "a_hw": ("W_h-weighted r.m.s. acceleration a_hw", "m s-2"),
    "a_hw_uncertainty": ("relative expanded uncertainty (k = 2) of a_hw: record length, or the HBM truncation bound", "1"),
    "a_hv": ("vibration total value a_hv = axis_factor * a_hw", "m s-2"),
    "A8": ("daily vibration exposure A(8)", "m s-2"),
    "hours_to_action": ("daily time at which A(8) reaches the EU action value 2.5 m/s2", "h"),
    "hours_to_limit": ("daily time at which A(8) reaches the EU limit value 5 m/s2", "h"),
    "a_hw_ratio": ("a_hw with the absorber / a_hw without it (> 1: the absorber makes the exposure worse)", "1"),
}
_OTHERS = {
    "method": ("how a_hw was computed: 0 HBM, 1 time domain, -1 not computed", "1"),
    "periodic": ("1 if the response is a verified or repeating periodic orbit", "1"),
    "multiplier": ("largest Floquet multiplier modulus of the HBM orbit", "1"),
    "ok": ("1 if the point was computed", "1"),
    "record_periods": ("forcing periods averaged in the time domain (0: HBM, -1: not computed)", "1"),
    "force_N": ("physical force amplitude of the forcing", "N"),
    "f_hz": ("physical forcing frequency", "Hz"),
}


def _variable_attrs(name: str) -> dict:
    if name in _OTHERS:
        long_name, units = _OTHERS[name]
        return {"long_name": long_name, "units": units}
    for body in BODIES:
        suffix = "" if body == "handle" else f"_{body}"
        base = name[: len(name) - len(suffix)]
        if name.endswith(suffix) and base in _QUANTITIES:
            long_name, units = _QUANTITIES[base]
            return {"long_name": f"{long_name} at the {BODY_NAMES[body]}", "units": units}
    return {}


def _check_body(body):
    if body not in BODIES:
        raise UnknownNameError(body, "body", list(BODIES))


def _check_grid(values, name, positive=False):
    v = np.atleast_1d(np.asarray(values, float))
    if v.ndim != 1 or v.size < 1 or not np.all(np.isfinite(v)):
        raise InputError(f"the {name} grid is empty or not finite", value=v.tolist()[:5],
                         rule="one or more finite values", fix=f"e.g. --{name} 0:500:26")
    if positive and np.any(v <= 0):
        raise InputError(f"the {name} grid holds values ≤ 0 (min {v.min():g})", value=float(v.min()),
                         rule=f"{name} > 0", fix=f"e.g. --{name} 1.4:2:16")
    if not positive and np.any(v < 0):
        raise InputError(f"the {name} grid holds negative values (min {v.min():g})", value=float(v.min()),
                         rule=f"{name} ≥ 0 (the forward path starts at rest, {name} = 0)", fix=f"e.g. --{name} 0:500:26")
    return v


def _functions(model):
    if isinstance(model, str) or model is None:
        return ModelFunctions.from_name(model or "nondimensional")
    return model


def _model_name(model) -> str:
    """A shipped model's name; a model file (FMU, SSP) by its file name and sha256, never the
    writer's directories (results are exchanged)."""
    if isinstance(model, str) and Path(model).is_file():
        return f"{Path(model).name} (sha256 {file_sha256(model)})"
    return model if isinstance(model, str) else getattr(model, "name", "model")


def _accel_harmonics(problem, X, Om, state_index):
    """Scaled acceleration harmonics (A_m, B_m), m = 1..H, of the velocity state: d/dτ of
    a cos(mΩτ) + b sin(mΩτ) is mΩ (b cos − a sin)."""
    H = problem.n_harmonics
    Xc = problem.unflatten(X)[..., :, state_index]  # (*b, 2H+1)
    m = np.arange(1, H + 1)
    a, b = Xc[..., 1::2], Xc[..., 2::2]
    w = m * np.asarray(Om)[..., None]
    return w * b, -w * a


def hbm_a_hw(problem, X, Om, state_index, scales: Scales) -> tuple[np.ndarray, np.ndarray]:
    """``(a_hw (*b,), tail (*b,))`` of the HBM solutions X: analytic W_h on the harmonics; ``tail``
    is the highest harmonic's weighted share √(w_H²(A_H²+B_H²)/Σ...) (truncation indicator)."""
    A, B = _accel_harmonics(problem, X, Om, state_index)
    H = problem.n_harmonics
    om_m = np.asarray(Om)[..., None] * np.arange(1, H + 1)
    f = om_m / (2 * math.pi) if scales.si else scales.frequency_hz(om_m)
    w = iso5349.weighting_factor(f)
    p = w ** 2 * (A ** 2 + B ** 2) / 2 * scales.acceleration ** 2
    total = np.sum(p, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        tail = np.where(total > 0, np.sqrt(p[..., -1] / total), 0.0)
    return np.sqrt(total), tail


def hbm_forward_path(functions, F, Omega, *, parameters: dict | None = None, n_harmonics: int = 7,
                     dF_max: float = 5.0, n_steps: int = 64, tail_tol: float = 0.02, tol: float = 1e-10,
                     max_iter: int = 25, jump_tol: float = 0.2, scales: Scales | None = None) -> dict:
    """Periodic solutions on the forward path from rest, for all Ω columns at once (see the module
    docstring). Returns a dict of arrays (nF, nΩ): ``X`` (nF, nΩ, size), ``verified`` (bool),
    ``multiplier`` (|μ|max), ``a_hw_handle``, ``a_hw_hand_arm_mass``, ``tail_handle``,
    ``tail_hand_arm_mass``, ``tail`` (the larger); ``last_state`` (nΩ, n) the
    state at phase 0 of each column's last verified orbit and ``last_F`` (nΩ,) its F."""
    fns = functions
    sc = scales or scales_for(fns)
    F = np.asarray(F, float)
    Om = np.asarray(Omega, float)
    problem = HBMProblem(fns, n_harmonics, frequency=sc.frequency)
    c = fns.parameter_index(sc.amplitude)
    over = dict(parameters or {})
    over[sc.amplitude] = 0.0
    p = fns.parameter_vector(over)
    nO, size = len(Om), problem.size
    P = np.broadcast_to(p, (nO, len(p))).copy()
    P[:, problem.frequency_index] = Om
    order = np.argsort(F, kind="stable")
    Fs = F[order]
    # substeps from 0 through every grid value, none longer than dF_max
    path = [0.0]
    for v in Fs:
        if v <= path[-1]:
            continue
        k = max(1, int(math.ceil((v - path[-1]) / dF_max)))
        path.extend(np.linspace(path[-1], v, k + 1)[1:].tolist())
    path = np.array(path)
    nF = len(F)
    out_X = np.full((nF, nO, size), np.nan)
    verified = np.zeros((nF, nO), bool)
    mult = np.full((nF, nO), np.nan)
    X = np.zeros((nO, size))
    X_prev = X.copy()
    F_prev = 0.0
    alive = np.ones(nO, bool)
    last_X = np.zeros((nO, size))
    last_F = np.zeros(nO)
    grid_index = {float(v): np.flatnonzero(F == v) for v in np.unique(F)}
    ivH, iva = fns.state_index("vH"), fns.state_index("va")
    for j, Fv in enumerate(path):
        if j == 0:
            Xj = X.copy()
        else:
            idx = np.flatnonzero(alive)
            if idx.size == 0:
                break
            # secant predictor from the two previous substeps
            h0 = path[j - 1] - F_prev
            Q = P[idx].copy()
            Q[:, c] = Fv
            if h0 > 0:
                Xpred = X[idx] + (X[idx] - X_prev[idx]) * ((Fv - path[j - 1]) / h0)
            else:  # first step from rest: the linearised solution
                Xpred = problem.linear_guess(Q)
            Y = Xpred.copy()
            conv = np.zeros(idx.size, bool)
            for _ in range(max_iter):
                R, J = problem.residual_and_jacobian(Y, Q)
                rn = np.max(np.abs(R), axis=1)
                conv = np.isfinite(rn) & (rn <= tol * np.maximum(1.0, np.max(np.abs(Y), axis=1)))
                todo = ~conv & np.isfinite(rn)
                if not todo.any():
                    break
                try:
                    dY = np.linalg.solve(J[todo], -R[todo][..., None])[..., 0]
                except np.linalg.LinAlgError:
                    break
                Y[todo] += dY
            scale = np.maximum(1.0, np.max(np.abs(Y), axis=1))
            nojump = np.max(np.abs(Y - Xpred), axis=1) <= jump_tol * scale
            good = conv & nojump & np.all(np.isfinite(Y), axis=1)
            mu = np.full(idx.size, np.nan)
            if good.any():
                phi = batched_monodromy(problem, Y[good], Q[good], n_steps=n_steps)
                mu[good] = np.max(np.abs(np.linalg.eigvals(phi)), axis=1)
            good &= mu < 1.0
            X_prev[idx] = X[idx]
            X[idx] = np.where(good[:, None], Y, X[idx])
            alive[idx[~good]] = False
            F_prev = path[j - 1]
            Xj = np.full((nO, size), np.nan)
            Xj[idx[good]] = Y[good]
            last_X[idx[good]] = Y[good]
            last_F[idx[good]] = Fv
            mu_all = np.full(nO, np.nan)
            mu_all[idx] = mu
        rows = grid_index.get(float(Fv))
        if rows is not None and rows.size:
            for r in rows:
                out_X[r] = Xj
                verified[r] = np.all(np.isfinite(Xj), axis=1)
                mult[r] = 0.0 if j == 0 else mu_all
    a_h, tail_h = hbm_a_hw(problem, np.nan_to_num(out_X), np.broadcast_to(Om, (nF, nO)), iva, sc)
    a_m, tail_m = hbm_a_hw(problem, np.nan_to_num(out_X), np.broadcast_to(Om, (nF, nO)), ivH, sc)
    tail = np.maximum(tail_h, tail_m)
    verified &= tail <= tail_tol
    a_h[~verified] = np.nan
    a_m[~verified] = np.nan
    # state at phase 0 of the last verified orbit: Σ a_m (cosines at 0) + a0
    Xc = problem.unflatten(last_X)
    last_state = Xc[:, 0, :] + Xc[:, 1::2, :].sum(axis=1)
    return dict(X=out_X, verified=verified, multiplier=mult, a_hw_handle=a_m, a_hw_hand_arm_mass=a_h,
                tail_handle=tail_m, tail_hand_arm_mass=tail_h, tail=tail, last_state=last_state, last_F=last_F,
                n_harmonics=problem.n_harmonics)


@dataclass(frozen=True)
class RecordSettings:
    """How a time-domain point is recorded: ``n_transient`` periods discarded, then the filter's
    settling time plus ``n_periods`` periods at ``samples_per_period``, doubled (continuing the
    run) until both bodies' U ≤ ``a_hw_rtol`` or ``max_periods`` periods are averaged."""

    n_transient: int = 200
    n_periods: int = 40
    samples_per_period: int = 128
    a_hw_rtol: float = 0.01
    max_periods: int = 1280
    tolerance: float = 1e-10

    def __post_init__(self):
        for name, lo in (("n_transient", 0), ("n_periods", 1), ("samples_per_period", 8), ("max_periods", 1)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
                raise InputError(f"{name} = {val!r}", value=val, rule=f"a whole number ≥ {lo}",
                                 fix=f"e.g. {name}={max(lo, 40)}")
        if self.max_periods < self.n_periods:
            raise InputError(f"max_periods = {self.max_periods} < n_periods = {self.n_periods}",
                             value=self.max_periods, rule="max_periods ≥ n_periods (the record is only lengthened)",
                             fix=f"e.g. max_periods={32 * self.n_periods}")
        for name in ("a_hw_rtol", "tolerance"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not (0 < val < 1):
                raise InputError(f"{name} = {val!r}", value=val, rule="0 < value < 1",
                                 fix="e.g. a_hw_rtol=0.01, tolerance=1e-10")


def _record_point(system, T: float, n_settle: int, rec: RecordSettings, accel_columns, scale: float, fs: float):
    """Record one point (the system just past its transient) until the uncertainty bound or the
    budget is reached. Returns (a_hw (2,), U (2,), periods, stroboscopic states of the first
    record, last state)."""
    N, spp = system.n_states, rec.samples_per_period
    chunks, strobe, n_new = [], None, n_settle + rec.n_periods
    while True:
        buf = np.empty((n_new * spp, 2 * N))
        system.record(system.t + T * np.arange(1, n_new * spp + 1) / spp, buf)
        if not np.all(np.isfinite(buf)):
            raise FloatingPointError("non-finite state")
        if strobe is None:
            strobe = buf[spp - 1::spp, :N][n_settle:]
        chunks.append(buf[:, [N + c for c in accel_columns]] * scale)
        acc = np.concatenate(chunks)
        ms = [iso5349.period_mean_squares(iso5349.weighted_signal(acc[:, b], fs)[n_settle * spp:], spp)
              for b in range(len(accel_columns))]
        U = np.array([iso5349.record_uncertainty(p) for p in ms])
        periods = ms[0].size
        if np.all(U <= rec.a_hw_rtol) or periods >= rec.max_periods:
            a_hw = np.array([math.sqrt(float(np.mean(p))) for p in ms])
            return a_hw, U, periods, strobe, buf[-1, :N].copy()
        n_new = min(periods, rec.max_periods - periods)


@dataclass(frozen=True)
class TDColumnTask:
    """One Ω column of the time-domain exposure as a work item: the ``fmu`` with its
    ``parameters``, the forcing frequency ``omega``, the column's ``F_values`` (ascending), the
    ``start_state`` of the first point, the model's ``scales`` and the ``record`` settings."""

    fmu: str
    parameters: dict
    omega: float
    F_values: tuple
    start_state: tuple
    scales: Scales
    record: RecordSettings


_TD_ARRAYS = ("a_hw_handle", "a_hw_hand_arm_mass", "u_handle", "u_hand_arm_mass", "period")


@dataclass(frozen=True)
class TDColumn:
    """What ``_td_column`` gives back, per F value of its column: a_hw and U of both bodies, the
    stroboscopic period, the periods recorded (-1: not computed) and ``ok``; success/status/message
    (a failed integration stops the column there, its message says where)."""

    a_hw_handle: np.ndarray
    a_hw_hand_arm_mass: np.ndarray
    u_handle: np.ndarray
    u_hand_arm_mass: np.ndarray
    period: np.ndarray
    record_periods: np.ndarray
    ok: np.ndarray
    status: int
    message: str

    @property
    def success(self) -> bool:
        return self.status == 0


def _td_column(task: TDColumnTask) -> TDColumn:
    """Time-domain a_hw of both bodies at the F values of one Ω column, each point handing its
    final state to the next (module level: runs on the executor)."""
    sc, rec, Om, F_values = task.scales, task.record, task.omega, task.F_values
    system = open_system(task.fmu, parameters=dict(task.parameters, **{sc.frequency: float(Om)}),
                         tolerance=rec.tolerance)
    try:
        columns = [system.state_index(BODIES[b]) for b in BODIES]
        T = 2 * math.pi / Om
        f_phys = float(Om / (2 * math.pi)) if sc.si else float(sc.frequency_hz(Om))
        n_settle = int(math.ceil(iso5349.settling_time() * f_phys))
        x = np.asarray(task.start_state, float)
        n = len(F_values)
        res = {k: np.full(n, np.nan) for k in _TD_ARRAYS}
        record_periods, done, failure = np.full(n, -1, int), np.zeros(n, bool), None
        for i, Fv in enumerate(F_values):
            system.set_parameters(**{sc.amplitude: float(Fv)})
            try:
                system.reinit(x, 0.0)
                system.advance_to(rec.n_transient * T)
                a_hw, U, periods, strobe, x_end = _record_point(system, T, n_settle, rec, columns, sc.acceleration,
                                                                rec.samples_per_period * f_phys)
            except Exception as exc:  # a failed integration is data, the column stops here
                failure = f"F = {Fv:g}: {exc}"
                break
            for b, body in enumerate(BODIES):
                res[f"a_hw_{body}"][i], res[f"u_{body}"][i] = a_hw[b], U[b]
            k, _ = stroboscopic_period(None, strobe, x_start=x, period=T, check="direct")
            res["period"][i] = k
            record_periods[i] = periods
            done[i] = True
            x = x_end
        return TDColumn(**res, record_periods=record_periods, ok=done, status=0 if failure is None else -1,
                        message=failure or "ok")
    finally:
        system.close()


def exposure_map(model="nondimensional", *, F=None, Omega=None, parameters: dict | None = None,
                 n_harmonics: int = 7, method: str = "auto", fmu=None, workers: int | None = 1,
                 scheduler=None, dF_max: float = 5.0, tail_tol: float = 0.02, progress: bool = False,
                 record: RecordSettings | None = None, **record_fields) -> ExposureMap:
    """``exposure_map(model="nondimensional", F=np.linspace(0, 500, 26), Omega=np.linspace(1.4, 2,
    16), parameters=None, n_harmonics=7, method="auto", workers=1, n_transient=200, n_periods=40,
    samples_per_period=128, a_hw_rtol=0.01, max_periods=1280, dF_max=5.0, tail_tol=0.02,
    tolerance=1e-10) -> ExposureMap``.

    a_hw of the handle (headline) and of the hand-arm mass at every (F, Ω) on the forward path
    from rest (see the module docstring: HBM where verified, the FMU time domain elsewhere, its
    record lengthened until U ≤ ``a_hw_rtol`` or ``max_periods``).
    ``method``: "auto", "hbm" (unverified points stay NaN) or "time-domain" (every point from the
    FMU, each column a forward sweep from rest). Time-domain columns run on
    ``pysweep.runner.execution.run_columns`` (``workers``, ``scheduler``). ``parameters`` must not hold
    the grid's own names (F, Ω): they are the ``F`` and ``Omega`` arguments. How a time-domain
    point is recorded is ``record`` (a ``RecordSettings``), or its fields given as keywords
    (``n_transient``, ``n_periods``, ``samples_per_period``, ``a_hw_rtol``, ``max_periods``,
    ``tolerance``).
    """
    t_start = time.perf_counter()
    if method not in METHODS:
        raise InputError(f"method = {method!r}", value=method, rule=f"one of {METHODS}",
                         fix="use method='auto'")
    rec = record if record is not None else RecordSettings(**record_fields)
    fns = _functions(model)
    sc = scales_for(fns)
    F = _check_grid(np.linspace(0, 500, 26) if F is None else F, "F")
    Om = _check_grid(np.linspace(1.4, 2.0, 16) if Omega is None else Omega, "Omega", positive=True)
    params = dict(parameters or {})
    for k in params:
        fns.parameter_index(k)
    for k in (sc.amplitude, sc.frequency):
        if k in params:
            raise InputError(f"the parameter {k} = {params[k]!r} is also an axis of the map", value=params[k],
                             rule=f"{k} is given by the {k}= argument (the grid), never among the parameters",
                             fix=f"pass {k}=[{params[k]!r}] (CLI: --{k} {params[k]!r}) and drop it from the parameters")
    nF, nO = len(F), len(Om)
    a = {body: np.full((nF, nO), np.nan) for body in BODIES}
    u = {body: np.full((nF, nO), np.nan) for body in BODIES}
    periods = np.full((nF, nO), -1, int)
    meth = np.full((nF, nO), -1, int)
    periodic = np.zeros((nF, nO), bool)
    mult = np.full((nF, nO), np.nan)
    ok = np.zeros((nF, nO), bool)
    H = n_harmonics
    messages = []
    if method in ("auto", "hbm"):
        hb = hbm_forward_path(fns, F, Om, parameters=params, n_harmonics=n_harmonics, dF_max=dF_max,
                              tail_tol=tail_tol, scales=sc)
        H = hb["n_harmonics"]
        v = hb["verified"]
        for body in BODIES:
            a[body][v] = hb[f"a_hw_{body}"][v]
            u[body][v] = hb[f"tail_{body}"][v] ** 2 / 2  # the harmonics beyond H: ≲ tail²/2 relative
        periods[v] = 0
        meth[v] = 0
        periodic[v] = True
        ok[v] = True
        mult = hb["multiplier"].copy()
        mult[~v] = np.nan
        start_states = hb["last_state"]
    else:
        start_states = np.zeros((nO, fns.n_states))
    if method in ("auto", "time-domain"):
        fmu_path = str(fmu) if fmu is not None else str(build_fmu(_model_name(model) if isinstance(model, str)
                                                                else _shipped_name(fns)).path)
        items = []
        rows_of = {}
        for j in range(nO):
            rows = np.flatnonzero(~ok[:, j])
            if rows.size == 0:
                continue
            rows = rows[np.argsort(F[rows], kind="stable")]
            rows_of[j] = rows
            items.append((j, TDColumnTask(fmu_path, params, float(Om[j]), tuple(F[rows].tolist()),
                                          tuple(start_states[j].tolist()), sc, rec)))

        def on_result(j, res: TDColumn):
            rows = rows_of[j]
            for body in BODIES:
                a[body][rows, j] = getattr(res, f"a_hw_{body}")
                u[body][rows, j] = getattr(res, f"u_{body}")
            periods[rows, j] = res.record_periods
            meth[rows, j] = np.where(res.ok, 1, -1)
            periodic[rows, j] = res.period >= 1
            ok[rows, j] = res.ok
            if not res.success:
                messages.append(f"Omega = {Om[j]:g}: {res.message}")

        run_columns(_td_column, items, workers=workers, scheduler=scheduler, on_result=on_result,
                    progress=progress, description="time-domain columns")
    n_missing = int(np.sum(~ok))
    success = n_missing == 0
    msg = "ok" if success else (f"{n_missing} of {ok.size} points not computed" +
                                (f" ({'; '.join(messages[:3])})" if messages else
                                 " (no verified periodic orbit; method='hbm')"))
    f_hz = (Om / (2 * math.pi)) if sc.si else sc.frequency_hz(Om)
    force = np.full((nF, nO), np.nan) if sc.si else sc.force_amplitude(F[:, None], Om[None, :])
    settings = dict(model=_model_name(model) if isinstance(model, str) else fns.name,
                    F=[float(F.min()), float(F.max()), nF], Omega=[float(Om.min()), float(Om.max()), nO],
                    n_harmonics=H, method=method, dF_max=dF_max, tail_tol=tail_tol,
                    **{k: getattr(rec, k) for k in rec.__dataclass_fields__},
                    measuring_point=BODY_NAMES["handle"],
                    scales=dict(omega1=sc.omega1, x0=sc.x0, m1=sc.m1, si=sc.si))
    return ExposureMap(fns.name, F, Om, a["handle"], a["hand_arm_mass"], u["handle"], u["hand_arm_mass"], periods,
                       meth, periodic, mult, ok, f_hz, force, H, success, 0 if success else 1, msg,
                       time.perf_counter() - t_start, settings, {k: float(v) for k, v in params.items()})


def _shipped_name(fns) -> str:
    from pysweep.toolchain.builder import MODELS

    for short, (_, name) in MODELS.items():
        if name == fns.name:
            return short
    raise InputError(f"no shipped FMU for the model {fns.name}", value=fns.name,
                     rule="the time domain needs the model's FMU", fix="pass fmu=PATH")


@dataclass(frozen=True)
class PointExposure:
    """The exposure at one operating point. Headline: ``a_hw`` (m/s²) at the handle and its
    ``a_hw_uncertainty`` (relative, k = 2), ``exposure`` (:class:`pysweep.app.iso5349.Exposure` of the
    handle). Secondary: ``a_hw_hand_arm_mass``, ``a_hw_uncertainty_hand_arm_mass``,
    ``exposure_hand_arm_mass``. Plus ``method`` ("hbm"/"time-domain"/"none"), ``record_periods``,
    ``periodic``, ``multiplier`` (HBM |μ|max or NaN), ``f_hz``, ``force_N``, success/status/message."""

    F: float
    Omega: float
    a_hw: float
    a_hw_uncertainty: float
    a_hw_hand_arm_mass: float
    a_hw_uncertainty_hand_arm_mass: float
    method: str
    record_periods: int
    periodic: bool
    multiplier: float
    f_hz: float
    force_N: float
    exposure: iso5349.Exposure
    exposure_hand_arm_mass: iso5349.Exposure
    success: bool
    status: int
    message: str

    def summary(self) -> dict:
        """The handle's figures under plain names (a_hw, a_hv, A8, hours_to_action, …, and the
        same times as text: ``time_to_action``, ``time_to_limit``), the hand-arm mass's in
        ``hand_arm_mass``."""
        e, h = self.exposure, self.exposure_hand_arm_mass
        out = {"F": self.F, "Omega": self.Omega, "measuring_point": BODY_NAMES["handle"], "a_hw": self.a_hw,
               "a_hw_uncertainty": self.a_hw_uncertainty,
               **{k: getattr(e, k) for k in ("a_hv", "axis_factor", "hours", "A8", "hours_to_action", "hours_to_limit")},
               "time_to_action": iso5349.format_duration(e.hours_to_action),
               "time_to_limit": iso5349.format_duration(e.hours_to_limit),
               "hand_arm_mass": {"a_hw": self.a_hw_hand_arm_mass, "a_hw_uncertainty": self.a_hw_uncertainty_hand_arm_mass,
                                 **{k: getattr(h, k) for k in ("a_hv", "A8", "hours_to_action", "hours_to_limit")},
                                 "note": BODY_NAMES["hand_arm_mass"]},
               "method": self.method, "record_periods": self.record_periods, "periodic": self.periodic,
               "multiplier": self.multiplier, "f_hz": self.f_hz, "force_N": self.force_N,
               "success": self.success, "status": self.status, "message": self.message}
        return _plain(out)

    def text(self) -> str:
        """One line for people: the handle's figures, then the hand-arm mass's a_hw."""
        e = self.exposure
        if not self.success:
            return f"not computed ({self.message})"
        return (f"handle a_hw {self.a_hw:.4g} m/s² ({percent(self.a_hw_uncertainty)}, {self.method}), "
                f"A(8) {e.A8:.4g} m/s² for {iso5349.format_duration(e.hours)}; reaches 2.5 m/s² in "
                f"{iso5349.format_duration(e.hours_to_action)} and 5 m/s² in {iso5349.format_duration(e.hours_to_limit)} "
                f"a day; hand-arm mass a_hw {self.a_hw_hand_arm_mass:.4g} m/s² (secondary)  "
                f"[f = {self.f_hz:.1f} Hz, force {self.force_N:.0f} N]")


def percent(u: float) -> str:
    """A relative uncertainty as "±0.48 %" ("±<0.01 %" below 1e-4)."""
    return "±<0.01 %" if u < 1e-4 else f"±{100 * u:.2g} %"


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def point_from_map(m: ExposureMap, i: int = 0, j: int = 0, *, hours: float = 8.0,
                   axis_factor: float = 1.0) -> PointExposure:
    """The :class:`PointExposure` of grid point (i, j) of a map."""
    ok = bool(m.ok[i, j])
    ex = {body: iso5349.Exposure.from_a_hw(float(m.a_hw(body)[i, j]) if ok else float("nan"), hours=hours,
                                           axis_factor=axis_factor) for body in BODIES}
    code = int(m.method[i, j])
    return PointExposure(float(m.F[i]), float(m.Omega[j]), float(m.a_hw_handle[i, j]), float(m.u_handle[i, j]),
                         float(m.a_hw_hand_arm_mass[i, j]), float(m.u_hand_arm_mass[i, j]),
                         {0: "hbm", 1: "time-domain"}.get(code, "none"), int(m.record_periods[i, j]),
                         bool(m.periodic[i, j]), float(m.multiplier[i, j]), float(m.f_hz[j]),
                         float(m.force_N[i, j]), ex["handle"], ex["hand_arm_mass"], ok, 0 if ok else 1,
                         "ok" if ok else m.message)


def exposure_point(model="nondimensional", *, F: float = 100.0, Omega: float = 1.6903, hours: float = 8.0,
                   axis_factor: float = 1.0, **kwargs) -> PointExposure:
    """``exposure_point(model, F=100, Omega=1.6903, hours=8, axis_factor=1, **exposure_map
    keywords) -> PointExposure``: the exposure at one operating point (forward path from rest)."""
    iso5349.check_hours(hours)
    m = exposure_map(model, F=[F], Omega=[Omega], **kwargs)
    return point_from_map(m, hours=hours, axis_factor=axis_factor)


def filter_parameters(functions, parameters: dict | None) -> dict:
    """The entries of ``parameters`` that ``functions`` has (the baseline lacks the absorber's)."""
    return {k: v for k, v in (parameters or {}).items() if k in functions.settable_names}


def _model_functions(name):
    """A shipped model's generated functions, or an ``.ssp``'s composed system's
    (``pysweep.equations.composedfunctions``: the HBM on its derivatives, the time domain on its ME composition)."""
    if str(name).lower().endswith(".ssp"):
        from pysweep.equations.composedfunctions import composed_functions

        return composed_functions(name)
    return ModelFunctions.from_name(name)


def compare_absorber(*, F=None, Omega=None, parameters: dict | None = None, models=("nondimensional", "no-absorber"),
                     **kwargs) -> dict[str, ExposureMap]:
    """``{"absorber": ExposureMap, "no-absorber": ExposureMap}`` on the same grid; ``parameters``
    are applied to each model that has them (a name neither model has is an error). A model may be
    an ``.ssp`` (e.g. the system with another team's absorber, ``pysweep compose --absorber``):
    its handle is the machine component's xH, vH."""
    fns = {name: _model_functions(name) for name in models}
    for k in parameters or {}:
        if not any(k in f.settable_names for f in fns.values()):
            raise UnknownNameError(k, "parameter", sorted(set().union(*(f.settable_names for f in fns.values()))))
    out = {}
    for label, name in zip(("absorber", "no-absorber"), models):
        ssp = str(name).lower().endswith(".ssp")
        out[label] = exposure_map(name if kwargs.get("fmu") is None and not ssp else fns[name], F=F, Omega=Omega,
                                  parameters=filter_parameters(fns[name], parameters),
                                  **(dict(kwargs, fmu=name) if ssp else kwargs))
    return out


def ratio(maps: dict[str, ExposureMap], body: str = "handle") -> np.ndarray:
    """a_hw with the absorber / a_hw without it (nF, nΩ): > 1 where the absorber makes it worse."""
    a, b = maps["absorber"].a_hw(body), maps["no-absorber"].a_hw(body)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, a / np.where(b > 0, b, 1.0), np.nan)


def comparison_dataset(maps: dict[str, ExposureMap], *, hours: float = 8.0, axis_factor: float = 1.0) -> xr.Dataset:
    """One Dataset with a ``variant`` dimension ("absorber", "no-absorber") and, with both, the
    ratios ``a_hw_ratio`` (handle) and ``a_hw_ratio_hand_arm_mass`` (with / without)."""
    dss = [maps[k].to_dataset(hours=hours, axis_factor=axis_factor) for k in maps]
    ds = xr.concat(dss, dim=xr.DataArray(list(maps), dims="variant", name="variant"), combine_attrs="drop_conflicts")
    if "absorber" in maps and "no-absorber" in maps:
        for body in BODIES:
            name = "a_hw_ratio" + ("" if body == "handle" else f"_{body}")
            ds[name] = (("F", "Omega"), ratio(maps, body), _variable_attrs(name))
    ds.attrs["kind"] = "exposure_comparison"
    ds.attrs["models"] = json.dumps({k: m.model for k, m in maps.items()}, sort_keys=True)
    # each variant's own settings and parameters (concat drops the attributes in which they differ)
    ds.attrs["variants"] = json.dumps({k: {"settings": m.settings, "parameters": m.parameters}
                                       for k, m in maps.items()}, sort_keys=True, default=str)
    return ds


def plot_exposure(maps: dict[str, ExposureMap], path, *, hours: float = 8.0, axis_factor: float = 1.0):
    """Figure: the handle's a_hw and the daily time to the action value over F–Ω, per variant
    (columns), with the time-domain points marked; with both variants, a third row with the ratio
    with/without (red: the absorber makes it worse)."""
    from matplotlib.colors import TwoSlopeNorm

    plt = pyplot()
    n = len(maps)
    both = "absorber" in maps and "no-absorber" in maps
    rows = 3 if both else 2
    fig, axes = plt.subplots(rows, n, figsize=(4.6 * n, 3.5 * rows), squeeze=False, constrained_layout=True)
    vmax = max(float(np.nanmax(m.a_hw())) if np.isfinite(m.a_hw()).any() else 1.0 for m in maps.values())
    logs = {}
    for label, m in maps.items():
        t = m.exposure(hours=hours, axis_factor=axis_factor)["hours_to_action"] * 3600.0
        with np.errstate(divide="ignore", invalid="ignore"):
            logs[label] = np.where(np.isfinite(t) & (t > 0), np.log10(np.where(t > 0, t, 1.0)), np.nan)
    finite = np.concatenate([v[np.isfinite(v)] for v in logs.values()] + [np.array([0.0, 1.0])])
    lo, hi = float(finite.min()), float(finite.max())

    def panel(ax, m, z, title, **kw):
        if len(m.F) > 1 and len(m.Omega) > 1:
            pc = ax.pcolormesh(m.Omega, m.F, z, shading="nearest", **kw)
            fig.colorbar(pc, ax=ax)
        td = m.method == 1
        ax.plot(np.broadcast_to(m.Omega, z.shape)[td], np.broadcast_to(m.F[:, None], z.shape)[td], "k.", ms=2,
                label="time domain")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("Ω")
        ax.set_ylabel("F")

    for col, (label, m) in enumerate(maps.items()):
        panel(axes[0, col], m, m.a_hw(), f"{label}: a_hw at the handle (m/s²)", vmin=0, vmax=vmax, cmap="viridis")
        panel(axes[1, col], m, logs[label], f"{label}: log10 seconds a day to reach 2.5 m/s²", vmin=lo, vmax=hi,
              cmap="RdYlGn")
    if both:
        r = ratio(maps)
        fin = r[np.isfinite(r)]
        span = max(float(np.max(np.abs(fin - 1))) if fin.size else 0.1, 1e-3)
        panel(axes[2, 0], maps["absorber"], r, "a_hw with / without the absorber (red: worse)",
              norm=TwoSlopeNorm(vcenter=1.0, vmin=1 - span, vmax=1 + span), cmap="RdBu_r")
        for col in range(1, n):
            axes[2, col].axis("off")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    return save_figure(fig, path, dpi=120)


@dataclass(frozen=True)
class AbsorberEffect:
    """The absorber's effect on the handle's a_hw in the linear regime, over Ω.

    ``ratio`` (nF, nΩ): a_hw with the absorber / without, at the small forces ``F``; ``Omega``,
    ``f_hz``; ``force_N`` (nF, nΩ); ``linear_deviation``: the largest relative change of the
    ratio between the forces (how linear the regime is); ``worse`` / ``better``: the Ω intervals
    (lo, hi) where the ratio at ``F[0]`` is above / below 1 (ends interpolated linearly; an
    interval reaching the grid's end is cut there); ``best`` / ``worst``: (Ω, ratio) of the
    smallest / largest ratio. success/message: every point a verified HBM orbit."""

    Omega: np.ndarray
    F: tuple
    ratio: np.ndarray
    f_hz: np.ndarray
    force_N: np.ndarray
    linear_deviation: float
    worse: tuple
    better: tuple
    best: tuple
    worst: tuple
    success: bool
    message: str

    @property
    def status(self) -> int:
        return 0 if self.success else 1

    def statement(self) -> str:
        """The finding in one sentence or two, plainly."""
        def spans(iv):
            return ", ".join(f"{lo:.3g} < Ω < {hi:.3g}" for lo, hi in iv) or "nowhere"

        peaks = "; ".join(f"by up to {100 * (r - 1):.1f} % near Ω = {o:.3g}" for o, r in self._peaks_above())
        force = (f"{np.nanmin(self.force_N[0]):.3g}–{np.nanmax(self.force_N[0]):.3g} N")
        return (f"In the linear regime (F = {self.F[0]:g}, a force amplitude of {force} over Ω "
                f"{self.Omega[0]:g}–{self.Omega[-1]:g}; the ratio changes by at most {100 * self.linear_deviation:.2g} % "
                f"up to F = {self.F[-1]:g}) the absorber makes the exposure at the handle **worse** for "
                f"{spans(self.worse)} ({peaks}), and better only for {spans(self.better)}, most at "
                f"Ω = {self.best[0]:.3g} (ratio with/without {self.best[1]:.3f}).")

    def over(self, lo: float, hi: float) -> str:
        """The ratio's range over lo ≤ Ω ≤ hi (at ``F[0]``), as a sentence."""
        r = self.ratio[0][(self.Omega >= lo) & (self.Omega <= hi) & np.isfinite(self.ratio[0])]
        if r.size == 0:
            return ""
        where = ("raises it everywhere there" if r.min() > 1 else "lowers it everywhere there" if r.max() < 1
                 else "raises it at some Ω and lowers it at others")
        return (f"Over the paper's range Ω = {lo:g}–{hi:g} the linear-regime ratio with/without is "
                f"{r.min():.3f}–{r.max():.3f}: the absorber {where}.")

    def _peaks_above(self):
        r = self.ratio[0]
        out = []
        for lo, hi in self.worse:
            sel = (self.Omega >= lo) & (self.Omega <= hi) & np.isfinite(r)
            if sel.any():
                k = np.flatnonzero(sel)[np.argmax(r[sel])]
                out.append((float(self.Omega[k]), float(r[k])))
        return out

    def summary(self) -> dict:
        return _plain({"F": list(self.F), "Omega": [float(self.Omega[0]), float(self.Omega[-1]), len(self.Omega)],
                       "linear_deviation": self.linear_deviation,
                       "worse": [list(map(float, iv)) for iv in self.worse],
                       "better": [list(map(float, iv)) for iv in self.better],
                       "best": list(map(float, self.best)), "worst": list(map(float, self.worst)),
                       "statement": self.statement(), "success": self.success, "message": self.message})


def _runs(mask):
    runs, start = [], None
    for k, v in enumerate(mask):
        if v and start is None:
            start = k
        if not v and start is not None:
            runs.append((start, k - 1))
            start = None
    if start is not None:
        runs.append((start, len(mask) - 1))
    return runs


def _crossings(x, r, level=1.0):
    """The intervals of x where r > level and where r < level, with the ends at the linearly
    interpolated crossings (the grid's ends where an interval reaches them)."""
    out = {}
    for key, sign in (("worse", 1.0), ("better", -1.0)):
        ivs = []
        for a, b in _runs(sign * (r - level) > 0):
            lo = x[a] if a == 0 else x[a - 1] + (x[a] - x[a - 1]) * (level - r[a - 1]) / (r[a] - r[a - 1])
            hi = x[b] if b == len(x) - 1 else x[b] + (x[b + 1] - x[b]) * (level - r[b]) / (r[b + 1] - r[b])
            ivs.append((float(lo), float(hi)))
        out[key] = tuple(ivs)
    return out


def absorber_effect(Omega=None, *, F=(1.0, 10.0), parameters: dict | None = None, n_harmonics: int = 7,
                    models=("nondimensional", "no-absorber")) -> AbsorberEffect:
    """``absorber_effect(Omega=np.linspace(0.5, 2.5, 201), F=(1, 10)) -> AbsorberEffect``: the
    ratio with/without the absorber of the handle's a_hw at small forces (HBM, verified orbits),
    where it is the same at every force (checked: ``linear_deviation``), and where it is above and
    below 1."""
    Om = np.linspace(0.5, 2.5, 201) if Omega is None else np.asarray(Omega, float)
    F = tuple(float(v) for v in F)
    maps = compare_absorber(F=list(F), Omega=Om, parameters=parameters, models=models, method="hbm",
                            n_harmonics=n_harmonics)
    r = ratio(maps)
    ok = bool(np.all(np.isfinite(r)))
    dev = float(np.nanmax(np.abs(r / r[:1] - 1))) if r.shape[0] > 1 else 0.0
    c = _crossings(Om, np.where(np.isfinite(r[0]), r[0], 1.0))
    k_best, k_worst = int(np.nanargmin(r[0])), int(np.nanargmax(r[0]))
    msg = "ok" if ok else f"{int(np.sum(~np.isfinite(r)))} points without a verified orbit (left out)"
    return AbsorberEffect(Om, F, r, maps["absorber"].f_hz, maps["absorber"].force_N, dev, c["worse"], c["better"],
                          (float(Om[k_best]), float(r[0, k_best])), (float(Om[k_worst]), float(r[0, k_worst])), ok, msg)


#: The paper's operating points (F, Ω) for the exposure section (Figs. 4–6 and the studies' Ω).
PAPER_POINTS = ((100.0, 1.6903), (300.0, 1.6903), (200.0, 1.64), (200.0, 1.8), (200.0, 1.6))


def _value(p: PointExposure, body: str = "handle") -> str:
    a = p.a_hw if body == "handle" else p.a_hw_hand_arm_mass
    u = p.a_hw_uncertainty if body == "handle" else p.a_hw_uncertainty_hand_arm_mass
    if not p.success:
        return "–"
    tag = "HBM" if p.method == "hbm" else f"time domain, {p.record_periods} periods, {percent(u)}"
    return f"{a:.4g} ({tag})" if body == "handle" else f"{a:.4g}"


def exposure_section(points=PAPER_POINTS, *, hours: float = 8.0, optimisation=None, effect_Omega=None,
                     **kwargs) -> tuple[str, dict]:
    """``exposure_section(points, hours=8, optimisation=None) -> (markdown, numbers)``: the
    nominal absorber's effect on the exposure at the handle at the paper's operating points (with
    and without the absorber; the hand-arm mass as a secondary column), where it makes the
    exposure worse or better in the linear regime (:func:`absorber_effect` over ``effect_Omega``),
    and, given a ``pysweep.app.optimise.OptimisationResult``, its designs. For ``pysweep paper``:
    ``numbers["blocks"]`` holds the section as paragraphs and tables (``{"kind": "para", "text"}``,
    ``{"kind": "table", "header", "rows"}``), the Markdown is rendered from them."""
    rows, numbers = [], {"points": []}
    for F, Om in points:
        pa = exposure_point("nondimensional", F=F, Omega=Om, hours=hours, **kwargs)
        pb = exposure_point("no-absorber", F=F, Omega=Om, hours=hours, **kwargs)
        r = pa.a_hw / pb.a_hw if pb.a_hw > 0 else float("nan")
        numbers["points"].append({"F": F, "Omega": Om, "f_hz": pa.f_hz, "force_N": pa.force_N, "ratio": r,
                                  "ratio_hand_arm_mass": pa.a_hw_hand_arm_mass / pb.a_hw_hand_arm_mass
                                  if pb.a_hw_hand_arm_mass > 0 else float("nan"),
                                  "absorber": pa.summary(), "no_absorber": pb.summary()})
        rows.append([f"{F:g}", f"{Om:g}", f"{pa.f_hz:.1f}", f"{pa.force_N:.0f}", _value(pb), _value(pa), f"{r:.3f}",
                     iso5349.format_duration(pb.exposure.hours_to_action),
                     iso5349.format_duration(pa.exposure.hours_to_action),
                     _value(pb, "hand_arm_mass"), _value(pa, "hand_arm_mass")])
    effect = absorber_effect(effect_Omega)
    rtol, max_periods = kwargs.get("a_hw_rtol", RecordSettings.a_hw_rtol), kwargs.get("max_periods", RecordSettings.max_periods)
    numbers["absorber_effect"] = effect.summary()
    at = [f"{e['ratio']:.3f} at F = {e['F']:g}, Ω = {e['Omega']:g}" for e in numbers["points"]]
    blocks = [
        {"kind": "para", "text":
         "Measured where ISO 5349-1 measures: on the vibrating surface the hand grips, as close as possible to the "
         "centre of the gripping zone — here the handle, the machine body H (`xH`, `vH`). a_hw is its W_h-weighted "
         "r.m.s. acceleration (filters of ISO 5349-1 and ISO 8041) in m/s², from the HBM where the point is a "
         "verified stable periodic orbit and from the FMU's time domain elsewhere; a time-domain value of a "
         "non-periodic response carries its relative expanded uncertainty from the record length (k = 2; the record "
         f"is lengthened until it is ≤ {100 * rtol:g} % or {max_periods} periods). The model has one axis: a_hv = a_hw, which assumes the "
         "other two axes still (a lower bound). Time to action: the daily time at which A(8) = a_hv·√(T/8 h) "
         "reaches the EU action value 2.5 m/s² (Directive 2002/44/EC). Ratio: a_hw with the absorber / a_hw without "
         "it (> 1: the absorber makes it worse). The hand-arm mass `xa` lies inside the arm, behind the skin; its "
         "a_hw (last columns, secondary) is about 5× smaller and is not what the standard measures. SI values "
         "through ω₁ = 414.16 rad/s and x₀ = g/ω₁² = 5.72e-5 m; at these operating points the model's forces are "
         "several kN, far above a real hand-held tool's."},
        {"kind": "table", "header": ["F", "Ω", "f (Hz)", "force (N)", "handle a_hw without absorber (m/s²)",
                                     "handle a_hw with absorber (m/s²)", "ratio with/without", "time to action, without",
                                     "time to action, with", "hand-arm mass a_hw without", "hand-arm mass a_hw with"],
         "rows": rows},
        {"kind": "para", "text":
         f"Where the absorber makes the exposure worse. At the paper's operating points the ratio is {'; '.join(at)}. "
         + effect.statement() + " " + effect.over(1.4, 2.0) + ("" if effect.success else f" ({effect.message}.)")},
    ]
    if optimisation is not None:
        blocks += optimisation.report_blocks()
        numbers["optimisation"] = optimisation.summary()
    numbers["blocks"] = blocks
    md = ["## Vibration exposure at the handle (ISO 5349-1)", ""] + [_markdown(b) for b in blocks]
    return "\n\n".join(md) + "\n", numbers


def _markdown(block: dict) -> str:
    if block["kind"] == "para":
        return block["text"]
    head = "| " + " | ".join(block["header"]) + " |"
    return "\n".join([head, "|" + "---|" * len(block["header"])] +
                     ["| " + " | ".join(str(c) for c in row) + " |" for row in block["rows"]])
