"""One sweep point, and the settings of a sweep (``SweepSettings``, checked once per sweep into a
``SweepPlan`` for its system).

A point: set the parameter → ``reinit(previous final state, t=0)`` → transient of at most
n_transient forcing periods, ended early where it settled (``periodic.settle``) → ``n_periods``
recorded periods at ``samples_per_period`` communication points each (``record``) → extrema of
the chosen coordinates (velocity sign change, Hermite-refined, ``pysweep.timedomain.sampling``) and the
stroboscopic Poincaré points (t = k·T) → the period of the attractor reached
(``stroboscopic_period``, with the orbit found by shooting) → the spectrum
(``pysweep.timedomain.spectra``). Every point runs an integer number of periods from t = 0, so the
forcing phase at hand-off is 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from pysweep.errors import InputError, RunError, UnknownNameError
from pysweep.timedomain.periodic import (
    DEFAULT_PERIOD_ATOL,
    DEFAULT_PERIOD_GATE,
    DEFAULT_PERIOD_RTOL,
    DEFAULT_TRANSIENT_RTOL,
    PERIOD_CHECKS,
    TRANSIENT_CHUNK,
    check_transient_rtol,
    settle,
    stroboscopic_period,
)
from pysweep.timedomain.sampling import find_extrema
from pysweep.timedomain.spectra import SpectrumMethod

DEFAULT_N_TRANSIENT = 300
DEFAULT_N_PERIODS = 100
DEFAULT_SAMPLES_PER_PERIOD = 16


@dataclass(frozen=True)
class SweepSettings:
    """The keywords of ``pysweep.timedomain.sweep.sweep`` (its docstring says what each means), as one object
    that relays pass on. Checked against a system by ``plan_sweep``."""

    parameter: str | None = None  # default: the system's declared forcing amplitude
    direction: str = "forward"
    omega: float | None = None
    omega_name: str | None = None
    period: float | None = None
    t_transient: float | None = None
    n_transient: int = DEFAULT_N_TRANSIENT
    transient_rtol: float | None = DEFAULT_TRANSIENT_RTOL
    n_periods: int = DEFAULT_N_PERIODS
    samples_per_period: int = DEFAULT_SAMPLES_PER_PERIOD
    coordinates: tuple | list | None = None
    initial_state: object = None
    max_extrema: int | None = None
    max_period: int = 16
    period_rtol: float = DEFAULT_PERIOD_RTOL
    period_atol: float = DEFAULT_PERIOD_ATOL
    period_check: str = "floquet"
    period_gate: float = DEFAULT_PERIOD_GATE
    lyapunov: dict | None = None
    checkpoint: object = None
    checkpoint_every: float = 10.0
    progress: bool = False
    on_point: object = field(default=None, compare=False)


@dataclass(frozen=True)
class SweepPlan:
    """A sweep's settings checked and resolved for its system: the grid ``values`` in sweep order,
    the coordinates with their state and velocity indices, the extremum slots, the forcing period
    ``T0`` and frequency parameter, the start state, the spectrum method and the ``record`` of
    every resolved setting (the result's ``settings``)."""

    settings: SweepSettings
    values: np.ndarray
    coordinates: tuple
    state_indices: list
    velocity_indices: list
    n_extrema: int
    n_transient: int
    n_periods: int
    samples: int
    transient_rtol: float
    T0: float
    omega_name: str | None
    sweeps_frequency: bool
    initial_state: np.ndarray
    method: SpectrumMethod | None
    record: dict


def default_coordinate(system) -> str:
    """The HIM–HAS–NVAI's hand-arm displacement ``xa`` if present, else the first state."""
    return "xa" if "xa" in system.state_names else system.state_names[0]


def forcing_period(system, omega: float | None = None, period: float | None = None,
                   omega_name: str | None = None) -> tuple[float, str | None]:
    """forcing_period(system, omega=None, period=None, omega_name=None) -> (T, omega_name)

    T = 2π/Ω with Ω = ``omega`` or the system's value of its frequency parameter (``omega_name``,
    default the system's own, ``Forced.omega_name``); ``period`` overrides (autonomous systems).
    """
    if period is not None:
        if not (period > 0 and math.isfinite(period)):
            raise InputError(f"period {period!r} is not positive", value=period, rule="period > 0",
                             fix="e.g. period=1.0")
        return float(period), omega_name
    if omega_name is None:
        omega_name = getattr(system, "omega_name", None)
    if omega is None:
        if omega_name is None:
            raise InputError("the system names no forcing-frequency parameter and no omega or period was given",
                             value=list(system.parameter_names), rule="a sampling period is needed",
                             fix="name it: FMUSystem(..., forcing_frequency='w') (CLI --forcing-frequency w); "
                                 "or pass omega=, or period= (autonomous system)")
        omega = system.parameter_value(omega_name)
    if not (omega > 0 and math.isfinite(omega)):
        raise InputError(f"forcing frequency {omega!r} is not positive", value=omega, rule="omega > 0",
                         fix="e.g. omega=1.6903")
    return 2 * math.pi / float(omega), omega_name


def swept_parameter(system, parameter: str | None) -> str:
    """The swept parameter: ``parameter``, or the system's declared forcing amplitude; one error
    naming the system's parameters if neither."""
    name = parameter if parameter is not None else getattr(system, "amplitude_name", None)
    if name is None:
        raise InputError("no parameter to sweep: none given and the system declares no forcing amplitude",
                         value=None, rule="sweep(system, values, parameter)",
                         fix=f"name one of {', '.join(system.parameter_names)}")
    if name not in system.parameter_names:
        raise UnknownNameError(name, "parameter", list(system.parameter_names))
    return name


def check_count(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} = {value!r} is not a whole number ≥ {minimum}", value=value,
                         rule=f"{name} is an integer ≥ {minimum}", fix=f"e.g. {name}={max(minimum, 1) * 100}")
    return int(value)


def check_values(values):
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        raise InputError("the sweep grid is empty", value=[], rule="a grid has at least 1 point",
                         fix="e.g. --grid 0:500:251 or values=np.linspace(0, 500, 251)")
    if not np.all(np.isfinite(v)):
        raise InputError("the sweep grid has non-finite values", value=v.tolist(), rule="finite values",
                         fix="check the grid")
    return v


def _check_t_transient(s: SweepSettings) -> None:
    if s.t_transient is not None and not (s.t_transient >= 0):
        raise InputError(f"t_transient = {s.t_transient!r} is negative", value=s.t_transient,
                         rule="t_transient ≥ 0", fix="e.g. t_transient=1000")


def _check_period_settings(s: SweepSettings) -> None:
    if s.period_check not in PERIOD_CHECKS:
        raise InputError(f"period_check {s.period_check!r} is not one of {PERIOD_CHECKS}", value=s.period_check,
                         rule="period_check = 'floquet' | 'direct'", fix="period_check='floquet'")
    for name in ("period_rtol", "period_atol", "period_gate"):
        val = getattr(s, name)
        if not (isinstance(val, (int, float, np.floating)) and val >= 0 and math.isfinite(val)):
            raise InputError(f"{name} = {val!r} is not a number ≥ 0", value=val, rule=f"0 ≤ {name} < inf",
                             fix=f"e.g. {name}={DEFAULT_PERIOD_RTOL}")


def plan_sweep(system, values, s: SweepSettings) -> SweepPlan:
    """Check the settings ``s`` of a sweep over ``values`` on ``system`` (one InputError or
    UnknownNameError naming the first bad value) and resolve them. Sets the system's frequency
    parameter to ``s.omega`` when given (and it is not the swept parameter)."""
    s = replace(s, parameter=swept_parameter(system, s.parameter))
    v = check_values(values)
    if s.direction not in ("forward", "backward"):
        raise InputError(f"direction {s.direction!r} is not forward or backward", value=s.direction,
                         rule="forward | backward (use bifurcation() for both)", fix="direction='forward'")
    if s.direction == "backward":
        v = v[::-1].copy()
    n_transient = check_count("n_transient", s.n_transient, 0)
    n_periods = check_count("n_periods", s.n_periods, 1)
    m = check_count("samples_per_period", s.samples_per_period, 2)
    _check_t_transient(s)
    transient_rtol = check_transient_rtol(s.transient_rtol)
    _check_period_settings(s)
    coords = tuple(s.coordinates or (default_coordinate(system),))
    ci = [system.state_index(c) for c in coords]
    vi = [system.velocity_index(c) for c in coords]
    N = system.n_states
    T0, omega_name = forcing_period(system, s.omega, s.period, s.omega_name)
    sweeps_frequency = s.parameter == omega_name and s.period is None
    if s.omega is not None and omega_name is not None and not sweeps_frequency:
        system.set_parameters(**{omega_name: s.omega})
    x = system.default_state.copy() if s.initial_state is None else np.asarray(s.initial_state, float).copy()
    if x.shape != (N,):
        raise InputError(f"initial_state has shape {x.shape}", value=x.shape, rule=f"({N},) in state order "
                         f"{system.state_names}", fix="pass a previous sweep's end_state")
    record = dict(parameter=s.parameter, values=v.tolist(), direction=s.direction, omega=s.omega,
                  omega_name=omega_name, period=s.period, t_transient=s.t_transient, n_transient=n_transient,
                  transient_rtol=transient_rtol, n_periods=n_periods, samples_per_period=m, coordinates=list(coords),
                  initial_state=x.tolist(), tolerance=system.tolerance, max_period=s.max_period,
                  period_rtol=s.period_rtol, period_atol=s.period_atol, period_check=s.period_check,
                  period_gate=s.period_gate, lyapunov=s.lyapunov, **system.settings)
    return SweepPlan(s, v, coords, ci, vi, int(s.max_extrema or 4 * n_periods), n_transient, n_periods, m,
                     transient_rtol, T0, omega_name, sweeps_frequency, x, SpectrumMethod.from_setting(s.lyapunov),
                     record)


def new_arrays(plan: SweepPlan, N: int) -> dict:
    """The per-point arrays of a sweep, every point missing (NaN, 0, not done)."""
    n, C, E, P = len(plan.values), len(plan.coordinates), plan.n_extrema, plan.n_periods
    return dict(
        done=np.zeros(n, bool), transient_state=np.full((n, N), np.nan), final_state=np.full((n, N), np.nan),
        maxima=np.full((n, C, E), np.nan), minima=np.full((n, C, E), np.nan),
        n_maxima=np.zeros((n, C), np.int64), n_minima=np.zeros((n, C), np.int64),
        poincare=np.full((n, P, N), np.nan), amplitude=np.full((n, C), np.nan),
        period=np.zeros(n, np.int64), multiplier=np.full(n, np.nan), wall_time=np.zeros(n),
        transient_periods=np.zeros(n, np.int64))


def point_period(plan: SweepPlan, value: float) -> float:
    """The forcing period at a point: T0, or 2π/value when the swept parameter is the frequency."""
    if not plan.sweeps_frequency:
        return plan.T0
    if not value > 0:
        raise InputError(f"frequency {value} is not positive", value=value, rule="omega > 0",
                         fix="sweep over positive frequencies")
    return 2 * math.pi / value


def run_transient(system, plan: SweepPlan, x, T: float) -> int:
    """Re-initialise at state ``x``, t = 0, and run the point's transient (ended early where it
    settled, ``periodic.settle``); returns the periods run. RunError and InputError propagate
    (the point failed)."""
    s = plan.settings
    ntr = plan.n_transient if s.t_transient is None else int(math.ceil(s.t_transient / T - 1e-9))
    system.reinit(x, 0.0)
    if ntr and plan.transient_rtol:
        ntr = settle(system, ntr, T, rtol=plan.transient_rtol, max_period=s.max_period)[0]
    elif ntr:
        system.advance_to(ntr * T, max_step=TRANSIENT_CHUNK * T)
    return ntr


def record_point(system, plan: SweepPlan, ntr: int, T: float, buf: np.ndarray) -> np.ndarray:
    """Record the point after its ``ntr`` transient periods into ``buf``: row 0 the state after the
    transient, then n_periods·m samples of [x, dx/dt]; returns the samples' times."""
    N, m = system.n_states, plan.samples
    buf[0] = system.state_and_derivative()
    times = T * (ntr + np.arange(1, plan.n_periods * m + 1) / m)
    system.record(times, buf[1:])
    if not system.has_derivatives:  # the FMU lists none: differences over all samples
        buf[:, N:] = np.gradient(buf[:, :N], np.concatenate([[ntr * T], times]), axis=0, edge_order=2)
    return times


def store_extrema(arrays: dict, i: int, plan: SweepPlan, buf: np.ndarray, tt: np.ndarray, N: int) -> None:
    """Row ``i``: the refined extrema of each coordinate and their half peak-to-peak amplitude."""
    E = plan.n_extrema
    for c, (si, vj) in enumerate(zip(plan.state_indices, plan.velocity_indices)):
        acc = None if vj is None else buf[:, N + vj]
        _, qe, kind = find_extrema(tt, buf[:, si], buf[:, N + si], acc)
        mx, mn = qe[kind > 0], qe[kind < 0]
        arrays["n_maxima"][i, c], arrays["n_minima"][i, c] = mx.size, mn.size
        arrays["maxima"][i, c, : min(E, mx.size)] = mx[:E]
        arrays["minima"][i, c, : min(E, mn.size)] = mn[:E]
        if mx.size and mn.size:
            arrays["amplitude"][i, c] = 0.5 * (mx.max() - mn.min())
        else:  # monotone (e.g. decaying without oscillation): half the range sampled
            arrays["amplitude"][i, c] = 0.5 * np.ptp(buf[:, si])


def point_orbit(system, plan: SweepPlan, pts: np.ndarray, x_start, T: float):
    """(period k, |μ|max, orbit or None) of the point's stroboscopic points ``pts``: repetition and
    the Floquet check by shooting (forced systems only); shooting that fails leaves the direct rule."""
    s = plan.settings
    try:
        return stroboscopic_period(None if s.period is not None else system, pts, x_start, T,
                                   max_period=s.max_period, rtol=s.period_rtol, atol=s.period_atol,
                                   check=s.period_check, gate=s.period_gate, return_orbit=True)
    except RunError:  # shooting failed: the direct rule alone
        k = stroboscopic_period(None, pts, x_start, max_period=s.max_period, rtol=s.period_rtol,
                                atol=s.period_atol)[0]
        return k, np.nan, None
