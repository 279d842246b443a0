"""What the absorber does for the operator's hand: the physical (SI) acceleration of the hand-arm
mass and of the machine, its ISO 5349-1 weighted r.m.s. a_hw and the daily-exposure figures, at
one operating point or over the F–Ω plane, with and without the absorber.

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
  Floquet multipliers from the batched RK4 monodromy of ``pysweep.hbm.stability_chart`` all |μ| < 1, the
  highest harmonic's share √(w_H²(A_H²+B_H²)/Σ_m w_m²(A_m²+B_m²)) of the weighted acceleration
  below ``tail_tol`` = 0.02: the harmonics beyond H, smaller still, change a_hw by ≲ tail²/2 =
  2e-4 relative). Its a_hw comes analytically
  from the harmonics: a_hw² = Σ_m |W_h(f_m)|² (A_m² + B_m²)/2 (``pysweep.iso5349``).
* Time domain elsewhere (and after the first unverified point of a column, where a forward sweep
  may have jumped): the FMU from the last verified orbit's state, each point handing its final
  state to the next (as ``pysweep.sweep``), ``n_transient`` periods discarded, then the filter's
  settling time plus ``n_periods`` periods recorded at ``samples_per_period`` samples and the
  digital W_h filter applied (``pysweep.iso5349.weighted_rms``). Periodicity of such points is
  the direct stroboscopic repetition test (``pysweep.sweep.stroboscopic_period``, check="direct").

a_hv = ``axis_factor``·a_hw (one axis, see ``pysweep.iso5349``), A(8) and the daily trigger times
to the EU action (2.5 m/s²) and limit (5 m/s²) values follow. ISO 5349-1 measures at the gripping
surface, i.e. the machine's handle (``body="machine"``); the hand-arm mass (``body="hand"``, the
default) is what the operator's arm receives in this lumped model.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from pysweep import iso5349
from pysweep.build import build_fmu
from pysweep.errors import InputError, UnknownNameError
from pysweep.execution import run_columns
from pysweep.hbm.floquet import batched_monodromy
from pysweep.hbm.residual import HBMProblem
from pysweep.modelfunctions import ModelFunctions
from pysweep.plots.style import pyplot, save_figure
from pysweep.provenance import provenance_attrs
from pysweep.sweep import stroboscopic_period
from pysweep.system import FMUSystem

G = 9.81  # m/s², the g of x0 = g/ω1² (Table 1: x0 = 5.72e-5 m)
BODIES = {"hand": "va", "machine": "vH"}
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

    Arrays (nF, nΩ): ``a_hw_hand``, ``a_hw_machine`` (m/s²), ``method`` (0 HBM, 1 time domain),
    ``periodic`` (bool: verified orbit, or a repeating time-domain record), ``multiplier``
    (|μ|max of the HBM orbit, NaN for time-domain points), ``ok`` (the point was computed).
    ``F``, ``Omega``: the grid; ``f_hz``, ``force_N`` the physical frequency (nΩ,) and force
    amplitude (nF, nΩ) (NaN for SI models). Plus model, n_harmonics, body (for ``exposure``),
    hours, axis_factor, wall_time, settings, success/status/message.
    """

    model: str
    F: np.ndarray
    Omega: np.ndarray
    a_hw_hand: np.ndarray
    a_hw_machine: np.ndarray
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

    def a_hw(self, body: str = "hand") -> np.ndarray:
        _check_body(body)
        return self.a_hw_hand if body == "hand" else self.a_hw_machine

    def exposure(self, body: str = "hand", *, hours: float = 8.0, axis_factor: float = 1.0) -> dict:
        """{a_hv, A8, hours_to_action, hours_to_limit} arrays (nF, nΩ) for ``body``."""
        a_hv = iso5349.vibration_total_value(self.a_hw(body), axis_factor)
        return {"a_hv": a_hv, "A8": iso5349.daily_exposure(a_hv, hours),
                "hours_to_action": iso5349.time_to_reach(a_hv, iso5349.ACTION_VALUE),
                "hours_to_limit": iso5349.time_to_reach(a_hv, iso5349.LIMIT_VALUE)}

    def to_dataset(self, *, hours: float = 8.0, axis_factor: float = 1.0) -> xr.Dataset:
        dims = ("F", "Omega")
        data = {"a_hw_hand": (dims, self.a_hw_hand), "a_hw_machine": (dims, self.a_hw_machine),
                "method": (dims, self.method.astype(np.int8)), "periodic": (dims, self.periodic.astype(np.int8)),
                "multiplier": (dims, self.multiplier), "ok": (dims, self.ok.astype(np.int8)),
                "force_N": (dims, self.force_N), "f_hz": ("Omega", self.f_hz)}
        for body in BODIES:
            for k, v in self.exposure(body, hours=hours, axis_factor=axis_factor).items():
                data[f"{k}_{body}"] = (dims, v)
        attrs = provenance_attrs(self.settings, parameters=self.parameters)
        attrs.update(kind="exposure_map", model=self.model, n_harmonics=self.n_harmonics, hours=hours,
                     axis_factor=axis_factor, success=int(self.success), status=self.status,
                     message=self.message, wall_time=self.wall_time, method_codes=str(METHOD_CODES),
                     units="a_hw, a_hv, A8: m/s^2 (ISO 5349-1 W_h); hours_to_*: h; force_N: N; f_hz: Hz")
        return xr.Dataset(data, coords={"F": self.F, "Omega": self.Omega}, attrs=attrs)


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
    ``multiplier`` (|μ|max), ``a_hw_hand``, ``a_hw_machine``, ``tail``; ``last_state`` (nΩ, n) the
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
    return dict(X=out_X, verified=verified, multiplier=mult, a_hw_hand=a_h, a_hw_machine=a_m, tail=tail,
                last_state=last_state, last_F=last_F, n_harmonics=problem.n_harmonics)


def _td_column(item) -> dict:
    """Time-domain a_hw at the F values of one Ω column (module level: runs on the executor)."""
    (fmu, parameters, freq_name, amp_name, Om, F_values, x0, sc_tuple, n_transient, n_periods,
     samples_per_period, tolerance) = item
    sc = Scales(*sc_tuple)
    system = FMUSystem(fmu, parameters=dict(parameters, **{freq_name: float(Om)}), tolerance=tolerance)
    try:
        N = system.n_states
        iva, ivH = system.state_index("va"), system.state_index("vH")
        T = 2 * math.pi / Om
        f_phys = float(Om / (2 * math.pi)) if sc.si else float(sc.frequency_hz(Om))
        fs = samples_per_period * f_phys
        t_settle = iso5349.settling_time()
        n_settle = int(math.ceil(t_settle * f_phys))
        n_rec = n_settle + n_periods
        x = np.asarray(x0, float)
        res = {k: np.full(len(F_values), np.nan) for k in ("a_hw_hand", "a_hw_machine", "period")}
        res["ok"] = np.zeros(len(F_values), bool)
        res["message"] = "ok"
        buf = np.empty((n_rec * samples_per_period, 2 * N))
        for i, Fv in enumerate(F_values):
            system.set_parameters(**{amp_name: float(Fv)})
            try:
                system.reinit(x, 0.0)
                system.advance_to(n_transient * T)
                t0 = system.t
                times = t0 + T * np.arange(1, n_rec * samples_per_period + 1) / samples_per_period
                system.record(times, buf)
            except Exception as exc:  # a failed integration is data, the column stops here
                res["message"] = f"F = {Fv:g}: {exc}"
                break
            if not np.all(np.isfinite(buf)):
                res["message"] = f"F = {Fv:g}: non-finite state"
                break
            skip = n_settle * samples_per_period
            for body, iv in (("hand", iva), ("machine", ivH)):
                acc = buf[:, N + iv] * sc.acceleration
                res[f"a_hw_{body}"][i] = iso5349.weighted_rms(acc, fs, t_settle=skip / fs)
            strobe = buf[samples_per_period - 1::samples_per_period, :N][n_settle:]
            k, _ = stroboscopic_period(None, strobe, x_start=x, period=T, check="direct")
            res["period"][i] = k
            res["ok"][i] = True
            x = buf[-1, :N].copy()
        return res
    finally:
        system.close()


def exposure_map(model="nondimensional", *, F=None, Omega=None, parameters: dict | None = None,
                 n_harmonics: int = 7, method: str = "auto", fmu=None, workers: int | None = 1,
                 scheduler=None, n_transient: int = 200, n_periods: int = 40,
                 samples_per_period: int = 128, dF_max: float = 5.0, tail_tol: float = 0.02,
                 tolerance: float = 1e-10, progress: bool = False) -> ExposureMap:
    """``exposure_map(model="nondimensional", F=np.linspace(0, 500, 26), Omega=np.linspace(1.4, 2,
    16), parameters=None, n_harmonics=7, method="auto", workers=1, n_transient=200, n_periods=40,
    samples_per_period=128, dF_max=5.0, tail_tol=0.02, tolerance=1e-10) -> ExposureMap``.

    a_hw of the hand-arm mass and of the machine at every (F, Ω) on the forward path from rest
    (see the module docstring: HBM where verified, the FMU time domain elsewhere).
    ``method``: "auto", "hbm" (unverified points stay NaN) or "time-domain" (every point from the
    FMU, each column a forward sweep from rest). Time-domain columns run on
    ``pysweep.execution.run_columns`` (``workers``, ``scheduler``).
    """
    t_start = time.perf_counter()
    if method not in METHODS:
        raise InputError(f"method = {method!r}", value=method, rule=f"one of {METHODS}",
                         fix="use method='auto'")
    for name, val, lo in (("n_transient", n_transient, 0), ("n_periods", n_periods, 1),
                          ("samples_per_period", samples_per_period, 8)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise InputError(f"{name} = {val!r}", value=val, rule=f"a whole number ≥ {lo}",
                             fix=f"e.g. {name}={max(lo, 40)}")
    fns = _functions(model)
    sc = scales_for(fns)
    F = _check_grid(np.linspace(0, 500, 26) if F is None else F, "F")
    Om = _check_grid(np.linspace(1.4, 2.0, 16) if Omega is None else Omega, "Omega", positive=True)
    params = dict(parameters or {})
    for k in params:
        fns.parameter_index(k)
    for k in (sc.amplitude, sc.frequency):
        params.pop(k, None)
    nF, nO = len(F), len(Om)
    a_h = np.full((nF, nO), np.nan)
    a_m = np.full((nF, nO), np.nan)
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
        a_h[v], a_m[v] = hb["a_hw_hand"][v], hb["a_hw_machine"][v]
        meth[v] = 0
        periodic[v] = True
        ok[v] = True
        mult = hb["multiplier"].copy()
        mult[~v] = np.nan
        start_states = hb["last_state"]
    else:
        n = fns.n_states
        start_states = np.zeros((nO, n))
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
            items.append((j, (fmu_path, params, sc.frequency, sc.amplitude, float(Om[j]), F[rows].tolist(),
                              start_states[j].tolist(), (sc.omega1, sc.x0, sc.m1, sc.frequency, sc.amplitude, sc.si),
                              int(n_transient), int(n_periods), int(samples_per_period), float(tolerance))))

        def on_result(j, res):
            rows = rows_of[j]
            a_h[rows, j] = res["a_hw_hand"]
            a_m[rows, j] = res["a_hw_machine"]
            meth[rows, j] = np.where(res["ok"], 1, -1)
            periodic[rows, j] = res["period"] >= 1
            ok[rows, j] = res["ok"]
            if res["message"] != "ok":
                messages.append(f"Omega = {Om[j]:g}: {res['message']}")

        run_columns(_td_column, items, workers=workers, scheduler=scheduler, on_result=on_result,
                    progress=progress, description="time-domain columns")
    n_missing = int(np.sum(~ok))
    success = n_missing == 0
    msg = "ok" if success else (f"{n_missing} of {ok.size} points not computed" +
                                (f" ({'; '.join(messages[:3])})" if messages else
                                 " (no verified periodic orbit; method='hbm')"))
    f_hz = (Om / (2 * math.pi)) if sc.si else sc.frequency_hz(Om)
    force = np.full((nF, nO), np.nan) if sc.si else sc.force_amplitude(F[:, None], Om[None, :])
    settings = dict(model=_model_name(model) if isinstance(model, str) else fns.name, F=[float(F.min()), float(F.max()), nF],
                    Omega=[float(Om.min()), float(Om.max()), nO], n_harmonics=H, method=method,
                    n_transient=n_transient, n_periods=n_periods, samples_per_period=samples_per_period,
                    dF_max=dF_max, tail_tol=tail_tol, tolerance=tolerance,
                    scales=dict(omega1=sc.omega1, x0=sc.x0, m1=sc.m1, si=sc.si))
    return ExposureMap(fns.name, F, Om, a_h, a_m, meth, periodic, mult, ok, f_hz, force, H, success,
                       0 if success else 1, msg, time.perf_counter() - t_start, settings,
                       {k: float(v) for k, v in params.items()})


def _shipped_name(fns) -> str:
    from pysweep.build.builder import MODELS

    for short, (_, name) in MODELS.items():
        if name == fns.name:
            return short
    raise InputError(f"no shipped FMU for the model {fns.name}", value=fns.name,
                     rule="the time domain needs the model's FMU", fix="pass fmu=PATH")


@dataclass(frozen=True)
class PointExposure:
    """The exposure at one operating point: ``a_hw_hand``, ``a_hw_machine`` (m/s²), ``method``
    ("hbm"/"time-domain"), ``periodic``, ``multiplier`` (HBM |μ|max or NaN), ``f_hz``, ``force_N``,
    ``exposure`` (:class:`pysweep.iso5349.Exposure` of ``body``), success/status/message."""

    F: float
    Omega: float
    body: str
    a_hw_hand: float
    a_hw_machine: float
    method: str
    periodic: bool
    multiplier: float
    f_hz: float
    force_N: float
    exposure: iso5349.Exposure
    success: bool
    status: int
    message: str

    def summary(self) -> dict:
        out = {k: getattr(self, k) for k in ("F", "Omega", "body", "a_hw_hand", "a_hw_machine", "method",
                                             "periodic", "multiplier", "f_hz", "force_N", "success", "status",
                                             "message")}
        out.update({k: getattr(self.exposure, k) for k in ("a_hv", "axis_factor", "hours", "A8",
                                                            "hours_to_action", "hours_to_limit")})
        return {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in out.items()}


def point_from_map(m: ExposureMap, i: int = 0, j: int = 0, *, body: str = "hand", hours: float = 8.0,
                   axis_factor: float = 1.0) -> PointExposure:
    a = m.a_hw(body)[i, j]
    ok = bool(m.ok[i, j])
    ex = iso5349.Exposure.from_a_hw(float(a) if ok else float("nan"), hours=hours, axis_factor=axis_factor)
    code = int(m.method[i, j])
    return PointExposure(float(m.F[i]), float(m.Omega[j]), body, float(m.a_hw_hand[i, j]),
                         float(m.a_hw_machine[i, j]), {0: "hbm", 1: "time-domain"}.get(code, "none"),
                         bool(m.periodic[i, j]), float(m.multiplier[i, j]), float(m.f_hz[j]),
                         float(m.force_N[i, j]), ex, ok, 0 if ok else 1, "ok" if ok else m.message)


def exposure_point(model="nondimensional", *, F: float = 100.0, Omega: float = 1.6903,
                   body: str = "hand", hours: float = 8.0, axis_factor: float = 1.0, **kwargs) -> PointExposure:
    """``exposure_point(model, F=100, Omega=1.6903, body="hand", hours=8, axis_factor=1, **exposure_map
    keywords) -> PointExposure``: the exposure at one operating point (forward path from rest)."""
    _check_body(body)
    m = exposure_map(model, F=[F], Omega=[Omega], **kwargs)
    return point_from_map(m, body=body, hours=hours, axis_factor=axis_factor)


def filter_parameters(functions, parameters: dict | None) -> dict:
    """The entries of ``parameters`` that ``functions`` has (the baseline lacks the absorber's)."""
    return {k: v for k, v in (parameters or {}).items() if k in functions.settable_names}


def compare_absorber(*, F=None, Omega=None, parameters: dict | None = None, models=("nondimensional", "no-absorber"),
                     **kwargs) -> dict[str, ExposureMap]:
    """``{"absorber": ExposureMap, "no-absorber": ExposureMap}`` on the same grid; ``parameters``
    are applied to each model that has them (a name neither model has is an error)."""
    fns = {name: ModelFunctions.from_name(name) for name in models}
    for k in parameters or {}:
        if not any(k in f.settable_names for f in fns.values()):
            raise UnknownNameError(k, "parameter", sorted(set().union(*(f.settable_names for f in fns.values()))))
    out = {}
    for label, name in zip(("absorber", "no-absorber"), models):
        out[label] = exposure_map(name if kwargs.get("fmu") is None else fns[name], F=F, Omega=Omega,
                                  parameters=filter_parameters(fns[name], parameters), **kwargs)
    return out


def comparison_dataset(maps: dict[str, ExposureMap], *, hours: float = 8.0, axis_factor: float = 1.0) -> xr.Dataset:
    """One Dataset with a ``variant`` dimension ("absorber", "no-absorber")."""
    dss = [maps[k].to_dataset(hours=hours, axis_factor=axis_factor) for k in maps]
    ds = xr.concat(dss, dim=xr.DataArray(list(maps), dims="variant", name="variant"), combine_attrs="drop_conflicts")
    ds.attrs["kind"] = "exposure_comparison"
    ds.attrs["models"] = str({k: m.model for k, m in maps.items()})
    return ds


def plot_exposure(maps: dict[str, ExposureMap], path, *, body: str = "hand", hours: float = 8.0,
                  axis_factor: float = 1.0):
    """Figure: a_hw and the daily time to the action value over F–Ω, per variant (columns), with
    the HBM/time-domain points marked."""
    plt = pyplot()

    n = len(maps)
    fig, axes = plt.subplots(2, n, figsize=(4.6 * n, 7.0), squeeze=False, constrained_layout=True)
    vmax = max(float(np.nanmax(m.a_hw(body))) if np.isfinite(m.a_hw(body)).any() else 1.0 for m in maps.values())
    logs = {}
    for label, m in maps.items():
        t = m.exposure(body, hours=hours, axis_factor=axis_factor)["hours_to_action"] * 3600.0
        with np.errstate(divide="ignore"):
            logs[label] = np.where(np.isfinite(t) & (t > 0), np.log10(np.where(t > 0, t, 1.0)), np.nan)
    finite = np.concatenate([v[np.isfinite(v)] for v in logs.values()] + [np.array([0.0, 1.0])])
    lo, hi = float(finite.min()), float(finite.max())
    for col, (label, m) in enumerate(maps.items()):
        a = m.a_hw(body)
        for row, (z, title, kw) in enumerate(((a, f"a_hw {body} (m/s²)", dict(vmin=0, vmax=vmax, cmap="viridis")),
                                               (logs[label], "log10 seconds a day to reach 2.5 m/s²",
                                                dict(vmin=lo, vmax=hi, cmap="RdYlGn")))):
            ax = axes[row, col]
            if len(m.F) > 1 and len(m.Omega) > 1:
                pc = ax.pcolormesh(m.Omega, m.F, z, shading="nearest", **kw)
                fig.colorbar(pc, ax=ax)
            td = m.method == 1
            ax.plot(np.broadcast_to(m.Omega, a.shape)[td], np.broadcast_to(m.F[:, None], a.shape)[td], "k.", ms=2,
                    label="time domain")
            ax.set_title(f"{label}: {title}", fontsize=9)
            ax.set_xlabel("Ω")
            ax.set_ylabel("F")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    return save_figure(fig, path, dpi=120)


#: The paper's operating points (F, Ω) for the exposure section (Figs. 4–6 and the studies' Ω).
PAPER_POINTS = ((100.0, 1.6903), (300.0, 1.6903), (200.0, 1.64), (200.0, 1.8), (200.0, 1.6))


def exposure_section(points=PAPER_POINTS, *, hours: float = 8.0, body: str = "hand", optimisation=None,
                     **kwargs) -> tuple[str, dict]:
    """``exposure_section(points, hours=8, body="hand", optimisation=None) -> (markdown, numbers)``:
    the nominal absorber's effect on a_hw and on the daily time to the action value at the
    paper's operating points (with and without the absorber), and, given an
    ``pysweep.optimise.OptimisationResult``, its best designs. For ``pysweep paper``."""
    rows, numbers = [], {"points": []}
    for F, Om in points:
        pa = exposure_point("nondimensional", F=F, Omega=Om, body=body, hours=hours, **kwargs)
        pb = exposure_point("no-absorber", F=F, Omega=Om, body=body, hours=hours, **kwargs)
        entry = {"F": F, "Omega": Om, "f_hz": pa.f_hz, "force_N": pa.force_N,
                 "absorber": pa.summary(), "no_absorber": pb.summary()}
        numbers["points"].append(entry)
        ratio = pa.exposure.a_hw / pb.exposure.a_hw if pb.exposure.a_hw > 0 else float("nan")
        rows.append(f"| {F:g} | {Om:g} | {pa.f_hz:.1f} | {pa.force_N:.0f} | {pb.exposure.a_hw:.3g} ({pb.method}) | "
                    f"{pa.exposure.a_hw:.3g} ({pa.method}) | {ratio:.3f} | {_hours(pb.exposure.hours_to_action)} | "
                    f"{_hours(pa.exposure.hours_to_action)} |")
    md = [f"## Vibration exposure of the operator's {body} (ISO 5349-1)", "",
          "a_hw: W_h-weighted r.m.s. acceleration of the "
          + ("hand-arm mass" if body == "hand" else "machine") + " (m/s²); a_hv = a_hw (one axis, other axes "
          "assumed still); hours: daily trigger time to reach A(8) = 2.5 m/s² (EU action value). "
          "SI through ω1 = 414.16 rad/s, x0 = g/ω1² = 5.72e-5 m.", "",
          "| F | Ω | f (Hz) | force (N) | a_hw no absorber | a_hw absorber | ratio | h to action, no absorber | "
          "h to action, absorber |", "|---|---|---|---|---|---|---|---|---|", *rows]
    if optimisation is not None:
        md += ["", "### Best absorber designs found", "", optimisation.table_markdown()]
        numbers["optimisation"] = optimisation.summary()
    return "\n".join(md) + "\n", numbers


def _hours(h) -> str:
    return "∞" if not np.isfinite(h) else (f"{h:.3g}" if h >= 0.01 else f"{h * 3600:.3g} s")
