"""Frequency and force responses by harmonic balance + pseudo-arclength continuation, with Floquet
stability of every point (Alabi, Gupta & Barry 2023, Secs. 4.1–4.2, Fig. 2).

Public API:
    frequency_response(model, F=100.0, omega_range=(1.4, 2.0), n_harmonics=1, ...) -> HBMBranch
    force_response(model, Omega=1.6, F_range=(0.0, 500.0), n_harmonics=1, ...) -> HBMBranch
    hbm_branch(problem, parameter, bounds, p, ...) -> HBMBranch    (any settable parameter)
    solve_periodic(problem, p, X0=None) -> PeriodicSolution
    select_harmonics(model, points, candidates=(1, 3, 5, 7, 9), tol=1e-3) -> HarmonicsCheck
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import xarray as xr

from pysweep.equations.modelfunctions import ModelFunctions, describe_equations
from pysweep.errors import InputError
from pysweep.fmi.system import open_system
from pysweep.hbm.continuation import Branch, continuation, newton
from pysweep.hbm.floquet import classify_crossing, floquet_hill, floquet_monodromy
from pysweep.hbm.fourier import amplitude as _amplitude
from pysweep.hbm.residual import HBMProblem, forcing_names
from pysweep.provenance import provenance_attrs
from pysweep.timedomain.sweep import bifurcation

DEFAULT_STATE = "xa"


def _functions(model):
    if model is None:
        raise InputError("no model given", value=None, rule="the model's functions or a model name",
                         fix="e.g. ModelFunctions.from_name('duffing'), or 'duffing'")
    if isinstance(model, str):
        return ModelFunctions.from_name(model)
    return model


def _names(functions, frequency: str | None, amplitude: str | None) -> tuple[str, str]:
    """The forcing frequency and amplitude parameters: given, or the ones the model declares."""
    return forcing_names(functions, frequency)[0], _amplitude_of(functions, amplitude)


def _amplitude_of(functions, amplitude: str | None) -> str:
    """The forcing amplitude: given, or the one the model declares; one InputError if neither."""
    name = amplitude if amplitude is not None else getattr(functions, "forcing_amplitude", None)
    if name is None:
        raise InputError("the model declares no forcing amplitude and none was given", value=None,
                         rule="the branch starts from rest at amplitude 0", fix="pass amplitude_name=NAME")
    return name


def _default_state(functions, state):
    if state is None:
        state = DEFAULT_STATE if DEFAULT_STATE in functions.state_names else functions.state_names[0]
    functions.state_index(state)
    return state


@dataclass(frozen=True)
class PeriodicSolution:
    """One HBM periodic solution. ``X`` ``(2H+1, n)``; success/status/message/residual_norm from
    Newton; n_harmonics, n_samples."""

    X: np.ndarray
    p: np.ndarray
    n_harmonics: int
    n_samples: int
    success: bool
    status: int
    message: str
    residual_norm: float
    n_iterations: int


def solve_periodic(problem: HBMProblem, p, X0=None, *, tol: float = 1e-10, max_iter: int = 30
                   ) -> PeriodicSolution:
    """``solve_periodic(problem, p (n_parameters,), X0=None, tol=1e-10, max_iter=30)``: Newton on
    R(X; p) = 0 from ``X0`` (default: the linearised solution). Non-convergence is data."""
    p = np.asarray(p, float)
    X0 = problem.linear_guess(p) if X0 is None else np.asarray(X0, float).reshape(-1)
    r = newton(lambda y: problem.residual_and_jacobian(y, p), X0, tol=tol, max_iter=max_iter)
    return PeriodicSolution(problem.unflatten(r.y), p, problem.n_harmonics, problem.n_samples,
                            r.success, r.status, r.message, r.residual_norm, r.n_iterations)


def pad_harmonics(X, n_harmonics: int) -> np.ndarray:
    """``(*b, 2H'+1, n) -> (*b, 2H+1, n)``: truncate or zero-pad coefficients to H harmonics."""
    X = np.asarray(X, float)
    K = 2 * n_harmonics + 1
    out = np.zeros(X.shape[:-2] + (K, X.shape[-1]))
    k = min(K, X.shape[-2])
    out[..., :k, :] = X[..., :k, :]
    return out


@dataclass(frozen=True)
class HBMBranch:
    """A continued branch of HBM periodic solutions with stability.

    Arrays (m points along the branch, n states, K = 2H+1):
        values (m,): the continuation parameter; X (m, K, n) coefficients (layout of
        ``pysweep.hbm.fourier``); amplitude (m,): half peak-to-peak of ``state``;
        multipliers (m, n) complex; dominant (m,) complex; stable (m,) bool;
        hill_multipliers (m, n) or None (cross-check, ``stability="both"``).
    Other fields: parameter, state, n_harmonics, n_samples, folds ((value, amplitude) located),
    bifurcations (tuple of (index, kind, value): stability changes between points index and index+1),
    success, status, message, residual_norm, n_steps, n_evaluations, n_rejected, wall_time, settings.
    """

    parameter: str
    state: str
    state_names: tuple
    values: np.ndarray
    X: np.ndarray
    amplitude: np.ndarray
    multipliers: np.ndarray | None
    dominant: np.ndarray | None
    stable: np.ndarray | None
    hill_multipliers: np.ndarray | None
    n_harmonics: int
    n_samples: int
    folds: tuple
    bifurcations: tuple
    success: bool
    status: int
    message: str
    residual_norm: float
    n_steps: int
    n_evaluations: int
    n_rejected: int
    wall_time: float
    settings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    def to_dataset(self):
        """xarray Dataset (dims ``point``, ``coefficient``, ``state``, ``multiplier``); settings,
        parameters and provenance in the attributes; complex multipliers stored as re/im."""


        m = len(self.values)
        data = {
            self.parameter: ("point", self.values),
            "amplitude": ("point", self.amplitude),
            "coefficients": (("point", "coefficient", "state"), self.X),
        }
        if self.multipliers is not None:
            data["multiplier_real"] = (("point", "multiplier"), self.multipliers.real)
            data["multiplier_imag"] = (("point", "multiplier"), self.multipliers.imag)
            data["dominant_modulus"] = ("point", np.abs(self.dominant))
            data["stable"] = ("point", self.stable.astype(np.int8))
        if self.hill_multipliers is not None:
            data["hill_multiplier_real"] = (("point", "multiplier"), self.hill_multipliers.real)
            data["hill_multiplier_imag"] = (("point", "multiplier"), self.hill_multipliers.imag)
        K = self.X.shape[1]
        coords = {"point": np.arange(m), "state": list(self.state_names),
                  "coefficient": ["a0"] + [f"{c}{k}" for k in range(1, (K - 1) // 2 + 1) for c in "ab"]}
        attrs = provenance_attrs(self.settings, parameters=self.parameters)
        attrs.update(kind="hbm_branch", parameter=self.parameter, state=self.state,
                     n_harmonics=self.n_harmonics, n_samples=self.n_samples, success=int(self.success),
                     status=self.status, message=self.message, residual_norm=self.residual_norm,
                     n_steps=self.n_steps, n_evaluations=self.n_evaluations, wall_time=self.wall_time,
                     folds=str([list(f) for f in self.folds]),
                     bifurcations=str([list(b) for b in self.bifurcations]),
                     coefficient_layout="x_i(t) = a0_i + sum_m a_m,i cos(m Omega t) + b_m,i sin(m Omega t)")
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def summary(self) -> dict:
        """JSON-ready summary."""
        out = {"parameter": self.parameter, "state": self.state, "n_harmonics": self.n_harmonics,
               "n_samples": self.n_samples, "n_points": int(len(self.values)),
               "range": [float(self.values.min()), float(self.values.max())],
               "max_amplitude": float(np.max(self.amplitude)),
               "folds": [{"value": f[0], "amplitude": f[1]} for f in self.folds],
               "bifurcations": [{"index": b[0], "kind": b[1], "value": b[2]} for b in self.bifurcations],
               "success": self.success, "status": self.status, "message": self.message,
               "residual_norm": self.residual_norm, "n_steps": self.n_steps,
               "n_evaluations": self.n_evaluations, "wall_time": self.wall_time,
               "equations": self.settings.get("equations")}
        if self.stable is not None:
            out["n_unstable_points"] = int(np.sum(~self.stable))
        return out


def stability_of(problem, X, P, *, stability: str = "monodromy", n_steps: int = 200):
    """Multipliers of a batch: ``stability`` "monodromy" (RK4, ``n_steps`` per period), "hill",
    "both" (monodromy, plus Hill as cross-check) or "none". Returns (multipliers, dominant, stable,
    hill_multipliers) (None where not computed)."""
    if stability not in ("monodromy", "hill", "both", "none"):
        raise InputError(f"stability = {stability!r}", value=stability,
                         rule="one of 'monodromy', 'hill', 'both', 'none'", fix="use stability='monodromy'")
    if stability == "none":
        return None, None, None, None
    Xf = X.reshape(X.shape[0], -1)
    hill = None
    if stability in ("monodromy", "both"):
        fr = floquet_monodromy(problem, Xf, P, n_steps=n_steps)
        if stability == "both":
            hill = floquet_hill(problem, Xf, P).multipliers
    else:
        fr = floquet_hill(problem, Xf, P)
    return fr.multipliers, fr.dominant, fr.stable, hill


@dataclass(frozen=True)
class BranchSettings:
    """The keywords of ``hbm_branch`` (documented there), as one object; ``settings`` is the dict of
    further settings the branch records."""

    X0: object = None
    direction: float = 1.0
    state: str | None = None
    stability: str = "monodromy"
    n_steps: int = 200
    h0: float = 0.01
    h_max: float = 0.05
    h_min: float = 1e-8
    max_steps: int = 20000
    tol: float = 1e-10
    lam_scale: float | None = None
    y_scale: object = None
    progress: bool = False
    settings: dict | None = None


def hbm_branch(problem: HBMProblem, parameter: str, bounds, p, *, options: BranchSettings | None = None,
               **keywords) -> HBMBranch:
    """``hbm_branch(problem, parameter, bounds, p, X0=None, direction=1.0, state=None,
    stability="monodromy", n_steps=200, h0=0.01, h_max=0.05, ...) -> HBMBranch``.

    Pseudo-arclength continuation of the HBM residual in the settable parameter ``parameter`` over
    ``bounds = (lo, hi)``, starting at the value in ``p`` (full parameter vector) from ``X0``
    (default: the linearised solution); Floquet multipliers of every point (``stability``).
    ``lam_scale`` scales the parameter in the arclength (default max(1, |lo|, |hi|)/ 10 for F-like
    parameters > 10, else 1). The keywords are the fields of ``BranchSettings`` (``options=`` passes
    them as one object).
    """
    o = replace(options or BranchSettings(), **keywords)
    X0, direction, state, stability, n_steps = o.X0, o.direction, o.state, o.stability, o.n_steps
    h0, h_max, h_min, max_steps, tol, lam_scale = o.h0, o.h_max, o.h_min, o.max_steps, o.tol, o.lam_scale
    y_scale, progress, settings = o.y_scale, o.progress, o.settings
    t0 = time.perf_counter()
    fns = problem.functions
    state = _default_state(fns, state)
    c = fns.parameter_index(parameter)
    p = np.asarray(p, float).copy()
    lo, hi = float(bounds[0]), float(bounds[1])
    if lam_scale is None:
        lam_scale = max(1.0, abs(lo), abs(hi)) if max(abs(lo), abs(hi)) > 10 else 1.0

    def fun(y, lam):
        q = p.copy()
        q[c] = lam
        return problem.full_derivatives(y, q, parameter)

    bar = None
    cb = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=100, desc=f"HBM H={problem.n_harmonics} in {parameter} [{lo:g}, {hi:g}]",
                   unit="%", leave=False, bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix}")

        def cb(k, y, lam):
            bar.n = int(round(100 * float(np.clip((lam - lo) / (hi - lo), 0, 1))))
            bar.set_postfix_str(f"{parameter}={lam:.5g}, {k + 1} points", refresh=True)

    X0 = problem.linear_guess(p) if X0 is None else np.asarray(X0, float).reshape(-1)
    br: Branch = continuation(fun, X0, p[c], (lo, hi), direction=direction, h0=h0, h_max=h_max,
                              h_min=h_min, max_steps=max_steps, lam_scale=lam_scale, tol=tol,
                              y_scale=y_scale, callback=cb)
    if bar is not None:
        bar.close()
    X = problem.unflatten(br.y)
    P = np.broadcast_to(p, (len(br.lam), len(p))).copy()
    P[:, c] = br.lam
    si = fns.state_index(state)
    amp = _amplitude(X, si)
    mult, dom, stable, hill = stability_of(problem, X, P, stability=stability, n_steps=n_steps)
    bif = []
    if dom is not None:
        for i in np.nonzero(stable[1:] != stable[:-1])[0]:
            kind = classify_crossing(dom[i], dom[i + 1])
            a, b = abs(dom[i]) - 1, abs(dom[i + 1]) - 1
            w = a / (a - b) if a != b else 0.5
            bif.append((int(i), kind, float(br.lam[i] + w * (br.lam[i + 1] - br.lam[i]))))
    folds = tuple((s.lam, float(_amplitude(problem.unflatten(s.y)[None], si)[0]))
                  for s in br.special if s.kind == "fold")
    st = dict(settings or {})
    st.update(parameter=parameter, bounds=[lo, hi], n_harmonics=problem.n_harmonics,
              n_samples=problem.n_samples, frequency=problem.frequency, stability=stability,
              n_steps=n_steps, h0=h0, h_max=h_max, h_min=h_min, tol=tol, lam_scale=lam_scale,
              direction=direction, state=state, model=fns.name, equations=describe_equations(fns))
    params = {n: float(v) for n, v in zip(fns.parameter_names, p) if n in fns.settable_names and n != parameter}
    return HBMBranch(parameter, state, tuple(fns.state_names), br.lam, X, amp, mult, dom, stable, hill,
                     problem.n_harmonics, problem.n_samples, folds, tuple(bif), br.success, br.status,
                     br.message, br.residual_norm, br.n_steps, br.n_evaluations, br.n_rejected,
                     time.perf_counter() - t0, st, params)


def start_from_rest(problem: HBMProblem, p, *, amplitude: str | None = None, tol: float = 1e-10):
    """HBM solution at ``p`` reached by continuation in the forcing amplitude ``amplitude`` from 0
    (where x = 0), i.e. the branch a forward sweep from rest follows. Returns a PeriodicSolution."""
    fns = problem.functions
    amplitude = _amplitude_of(fns, amplitude)
    c = fns.parameter_index(amplitude)
    target = float(p[c])
    q = np.asarray(p, float).copy()
    q[c] = 0.0
    if target == 0.0:
        return solve_periodic(problem, q)

    def fun(y, lam):
        r = q.copy()
        r[c] = lam
        return problem.full_derivatives(y, r, amplitude)

    sgn = np.sign(target)
    br = continuation(fun, np.zeros(problem.size), 0.0, (min(0, target) - 1e-9, max(0, target)),
                      direction=sgn, h0=0.05, h_max=0.2, lam_scale=abs(target), tol=tol,
                      locate_folds=False,
                      y_scale=max(1.0, float(np.max(np.abs(problem.linear_guess(np.asarray(p, float)))))))
    lam = br.lam
    idx = np.nonzero(np.sign(lam - target) != np.sign(lam[0] - target))[0]
    if len(idx) == 0:
        return PeriodicSolution(problem.unflatten(br.y[-1]), np.asarray(p, float), problem.n_harmonics,
                                problem.n_samples, False, 1,
                                f"continuation in {amplitude} did not reach {target}: {br.message}",
                                br.residual_norm, br.n_steps)
    i = idx[0]
    w = (target - lam[i - 1]) / (lam[i] - lam[i - 1])
    guess = br.y[i - 1] + w * (br.y[i] - br.y[i - 1])
    return solve_periodic(problem, p, guess, tol=tol)


def frequency_response(model, *, F: float = 100.0, omega_range=(1.4, 2.0),
                       n_harmonics: int = 1, parameters: dict | None = None, state: str | None = None,
                       forcing_frequency: str | None = None, amplitude_name: str | None = None, direction: str = "up",
                       stability: str = "monodromy", n_steps: int = 200, n_samples: int | None = None,
                       h0: float = 0.01, h_max: float = 0.02, progress: bool = False) -> HBMBranch:
    """``frequency_response(model, F=100.0, omega_range=(1.4, 2.0), n_harmonics=1,
    parameters=None, state="xa", direction="up", stability="monodromy", n_steps=200, ...) ->
    HBMBranch``: the HBM frequency response (Fig. 2 of Alabi et al. 2023) over ``omega_range``, from
    the end given by ``direction`` ("up": from the low end), started from rest by continuation in F.

    ``model`` is a shipped model name or a ModelFunctions (or FMUModelFunctions) object.
    """
    fns = _functions(model)
    frequency, amplitude_name = _names(fns, forcing_frequency, amplitude_name)
    lo, hi = float(omega_range[0]), float(omega_range[1])
    if not (0 < lo < hi):
        raise InputError(f"omega_range = {omega_range!r}", value=omega_range,
                         rule="0 < start < stop", fix="e.g. omega_range=(1.4, 2.0)")
    if direction not in ("up", "down"):
        raise InputError(f"direction = {direction!r}", value=direction, rule="'up' or 'down'",
                         fix="use direction='up'")
    problem = HBMProblem(fns, n_harmonics, frequency=frequency, n_samples=n_samples)
    over = dict(parameters or {})
    over[amplitude_name] = F
    over[frequency] = lo if direction == "up" else hi
    p = fns.parameter_vector(over)
    start = start_from_rest(problem, p, amplitude=amplitude_name)
    settings = dict(F=F, omega_range=[lo, hi], start_status=start.status, start_message=start.message)
    if not start.success:
        fake = continuation  # noqa: F841 - keep the signature obvious
        return HBMBranch(frequency, _default_state(fns, state), tuple(fns.state_names), np.array([p[problem.frequency_index]]),
                         start.X[None], np.array([np.nan]), None, None, None, None, problem.n_harmonics,
                         problem.n_samples, (), (), False, 3, "start point: " + start.message,
                         start.residual_norm, 0, 0, 0, 0.0, settings, {})
    # scale of the unknowns in the arclength: the largest linear response over the range (the
    # start point's amplitude can be orders of magnitude smaller than the resonance's)
    Pw = np.broadcast_to(p, (33, len(p))).copy()
    Pw[:, problem.frequency_index] = np.linspace(lo, hi, 33)
    with np.errstate(all="ignore"):
        lin = np.abs(problem.linear_guess(Pw))
    y_scale = max(1.0, float(np.max(np.abs(start.X))),
                  float(np.nanmax(lin)) if np.isfinite(lin).any() else 1.0)
    return hbm_branch(problem, frequency, (lo, hi), p, X0=start.X.reshape(-1),
                      direction=1.0 if direction == "up" else -1.0, state=state, stability=stability,
                      n_steps=n_steps, h0=h0, h_max=h_max, progress=progress, settings=settings,
                      y_scale=y_scale)


def force_response(model, *, Omega: float = 1.6, F_range=(0.0, 500.0),
                   n_harmonics: int = 1, parameters: dict | None = None, state: str | None = None,
                   forcing_frequency: str | None = None, amplitude_name: str | None = None, stability: str = "monodromy",
                   n_steps: int = 200, n_samples: int | None = None, h0: float = 0.01,
                   h_max: float = 0.02, progress: bool = False) -> HBMBranch:
    """``force_response(model, Omega=1.6, F_range=(0, 500), n_harmonics=1, ...) -> HBMBranch``:
    continuation in F at fixed Ω from F_range[0] (from rest when it is 0)."""
    fns = _functions(model)
    frequency, amplitude_name = _names(fns, forcing_frequency, amplitude_name)
    lo, hi = float(F_range[0]), float(F_range[1])
    if not lo < hi:
        raise InputError(f"F_range = {F_range!r}", value=F_range, rule="start < stop", fix="e.g. (0, 500)")
    problem = HBMProblem(fns, n_harmonics, frequency=frequency, n_samples=n_samples)
    over = dict(parameters or {})
    over[amplitude_name] = lo
    over[frequency] = Omega
    p = fns.parameter_vector(over)
    start = start_from_rest(problem, p, amplitude=amplitude_name)
    return hbm_branch(problem, amplitude_name, (lo - 1e-9, hi), p, X0=start.X.reshape(-1), state=state,
                      stability=stability, n_steps=n_steps, h0=h0, h_max=h_max, progress=progress,
                      lam_scale=max(1.0, abs(hi)), settings=dict(Omega=Omega, F_range=[lo, hi]),
                      y_scale=max(1.0, float(np.max(np.abs(problem.linear_guess(
                          fns.parameter_vector(dict(over, **{amplitude_name: hi}))))))))


@dataclass(frozen=True)
class HarmonicsCheck:
    """Result of :func:`select_harmonics`: ``n_harmonics`` the chosen H; ``candidates``;
    ``amplitude_change`` and ``multiplier_change`` (len(candidates)-1,): max relative change of the
    amplitudes and max change of |μ_dom| from each candidate to the next; ``converged``; ``tol``."""

    n_harmonics: int
    candidates: tuple
    amplitudes: np.ndarray
    dominant_modulus: np.ndarray
    amplitude_change: np.ndarray
    multiplier_change: np.ndarray
    converged: bool
    tol: float
    message: str

    @property
    def success(self) -> bool:
        """A harmonic count was found (the changes fell below ``tol``)."""
        return bool(self.converged)

    @property
    def status(self) -> int:
        return 0 if self.converged else 1


def select_harmonics(model, points=None, *, candidates=(1, 3, 5, 7, 9),
                     tol: float = 1e-3, state: str | None = None, forcing_frequency: str | None = None,
                     amplitude_name: str | None = None, n_steps: int = 200) -> HarmonicsCheck:
    """``select_harmonics(model, points=[{"F": 100, "Omega": 1.6}, ...], candidates=(1, 3, 5, 7, 9),
    tol=1e-3) -> HarmonicsCheck``: the smallest H whose amplitudes (relative) and dominant
    multiplier moduli change by less than ``tol`` when H grows to the next candidate, at the given
    parameter points (each solved from rest by continuation in F for the first candidate, the
    others started from its coefficients)."""
    fns = _functions(model)
    frequency, amplitude_name = _names(fns, forcing_frequency, amplitude_name)
    state = _default_state(fns, state)
    si = fns.state_index(state)
    points = points or [{amplitude_name: 100.0, frequency: w} for w in (1.4, 1.6, 1.8, 2.0)]
    amps = np.zeros((len(candidates), len(points)))
    mus = np.zeros_like(amps)
    for j, pt in enumerate(points):
        p = fns.parameter_vector(pt)
        prev = None
        for i, H in enumerate(candidates):
            prob = HBMProblem(fns, H, frequency=frequency)
            sol = start_from_rest(prob, p, amplitude=amplitude_name) if prev is None else \
                solve_periodic(prob, p, pad_harmonics(prev, H).reshape(-1))
            if not sol.success:
                sol = start_from_rest(prob, p, amplitude=amplitude_name)
            prev = sol.X
            amps[i, j] = _amplitude(sol.X[None], si)[0] if sol.success else np.nan
            fr = floquet_monodromy(prob, sol.X.reshape(1, -1), p[None], n_steps=n_steps)
            mus[i, j] = abs(fr.dominant[0])
    da = np.nanmax(np.abs(np.diff(amps, axis=0)) / np.abs(amps[1:]), axis=1)
    dm = np.nanmax(np.abs(np.diff(mus, axis=0)), axis=1)
    ok = np.nonzero((da < tol) & (dm < tol))[0]
    if len(ok):
        H = candidates[ok[0]]
        msg = f"H = {H}: amplitudes change by {da[ok[0]]:.2e} and |mu| by {dm[ok[0]]:.2e} going to H = {candidates[ok[0] + 1]}"
    else:
        H = candidates[-1]
        msg = f"not converged within {candidates}; using the largest H = {H}"
    return HarmonicsCheck(H, tuple(candidates), amps, mus, da, dm, bool(len(ok)), tol, msg)


@dataclass(frozen=True)
class FRFAnalysis:
    """Result of ``frf_analysis``: ``branches`` (the HBM frequency response at the chosen H, then
    H = 1 if compared), ``sweeps`` ({"forward", "backward"}: SweepResult in Ω on the FMU, or None),
    ``harmonics_check`` (HarmonicsCheck when H was chosen automatically, else None), ``F``;
    ``success``/``status``/``message`` cover both the HBM branch and the sweeps."""

    branches: tuple
    sweeps: dict | None
    harmonics_check: object | None
    F: float

    @property
    def n_harmonics(self) -> int:
        return self.branches[0].n_harmonics

    @property
    def failed_sweeps(self) -> dict:
        """{direction: message} of the time-domain sweeps that did not complete."""
        return {d: r.message for d, r in (self.sweeps or {}).items() if not r.success}

    @property
    def status(self) -> int:
        """0 ok; 1 the HBM branch failed; 2 a time-domain sweep failed (``failed_sweeps``)."""
        return 1 if not self.branches[0].success else (2 if self.failed_sweeps else 0)

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def message(self) -> str:
        if self.status == 1:
            return "HBM branch: " + self.branches[0].message
        if self.status == 2:
            return "; ".join(f"{d} sweep failed: {m}" for d, m in self.failed_sweeps.items())
        return "ok"


def frf_analysis(functions, *, F: float, omega_grid, parameters: dict | None = None, n_harmonics="auto",
                 compare_h1: bool = False, state: str | None = None, stability: str = "monodromy",
                 fmu=None, model: str | None = None, sweep: bool = True, n_transient: int = 300,
                 transient_rtol: float | None = 1e-9, n_periods: int = 20, progress: bool = False,
                 forcing_frequency: str | None = None) -> FRFAnalysis:
    """frf_analysis(functions, *, F, omega_grid, parameters=None, n_harmonics="auto", compare_h1=False,
    state=None, stability="monodromy", fmu=None, model=None, sweep=True, n_transient=300,
    transient_rtol=1e-9, n_periods=20, progress=False, forcing_frequency=None) -> FRFAnalysis

    Fig. 2 of Alabi et al. (2023): the HBM frequency response over [min, max] of ``omega_grid``
    at amplitude ``F``, with H from ``select_harmonics`` (4 points of the range) when
    ``n_harmonics="auto"``, optionally also H = 1, and time-domain FMU sweeps up and down in Ω over
    ``omega_grid`` (state hand-off, ``n_transient`` + ``n_periods`` periods per point; the transient
    ends once settled to ``transient_rtol``, ``sweep``'s keyword) on ``fmu`` or the shipped
    ``model`` (one of them, for the sweeps). The forcing amplitude is the one the model declares
    (``functions.forcing_amplitude``); the frequency is the parameter ``frequency`` (CLI
    ``--forcing-frequency``), default the one it declares (``functions.forcing_frequency``).
    """
    frequency, amplitude = _names(functions, forcing_frequency, None)
    params = dict(parameters or {})
    grid = np.asarray(omega_grid, float)
    lo, hi = float(grid.min()), float(grid.max())
    check = None
    H = n_harmonics
    if H == "auto":
        check = select_harmonics(functions, [dict(params, **{amplitude: F, frequency: w}) for w in np.linspace(lo, hi, 4)],
                                 forcing_frequency=frequency)
        H = check.n_harmonics
    branches = [frequency_response(functions, F=F, omega_range=(lo, hi), n_harmonics=H, parameters=params,
                                   state=state, stability=stability, progress=progress, forcing_frequency=frequency)]
    if compare_h1 and H != 1:
        branches.append(frequency_response(functions, F=F, omega_range=(lo, hi), n_harmonics=1,
                                           parameters=params, state=state, stability=stability, forcing_frequency=frequency))
    sweeps = None
    if sweep:

        with open_system(fmu, model=model, parameters=dict(params, **{amplitude: F}), forcing_frequency=frequency) as system:
            sweeps = bifurcation(system, grid, frequency, direction="both", n_transient=n_transient,
                                 transient_rtol=transient_rtol, n_periods=n_periods, coordinates=[branches[0].state], progress=progress)
    return FRFAnalysis(tuple(branches), sweeps, check, float(F))
