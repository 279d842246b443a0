"""Lyapunov spectra by perturbed twin runs (Benettin et al. 1980; Wolf et al. 1985), all through
FMI calls.

Method: a base run x(t) and N twin runs started at x + δ·q_j (q_j the columns of an orthonormal
Q), δ = d0·max(1, ‖x‖₂). After every interval dt all N+1 runs have advanced; the separations
D = [x_j(t+dt) − x(t+dt)]/δ are factored D = Q R (Gram–Schmidt as QR, diag R > 0), the twins are
re-started at x + δ·Q, and

    λ_i ≈ (1 / (n·dt)) Σ_k ln R_ii^(k),        i = 1..N.

Base and twins are re-initialised identically every interval (``reinit`` at the current time),
so their integrators take nearly the same steps and integration errors largely cancel in D.

Autonomous form of a periodically forced system: the forcing phase θ = Ω t is an extra state
with θ' = Ω. Its Jacobian is block-triangular, [[∂f/∂x, ∂f/∂θ], [0, 0]], so the spectrum of the
(N+1)-dimensional autonomous system is the N exponents above plus exactly 0 for the phase
(the paper computes the exponents "with the equations of motion transformed to an autonomous
form", Alabi et al. 2023 Sec. 4.3). For an autonomous FMU (no forcing frequency) the N exponents
are the whole spectrum (the flow direction gives the numerically ~0 one).

Classification (the one rule, ``classify``), with ``tol`` the tolerance and the spectrum of the
N-dimensional part (the forcing-phase exponent of a forced system is not part of it):

1. autonomous system only: if every exponent is < −tol the motion is an **equilibrium**;
   otherwise the exponent nearest 0 belongs to the flow direction and is removed (it is 0
   exactly, and its estimate is not evidence of a torus).
2. of the remaining exponents count n₊ (> tol) and n₀ (|λ| ≤ tol): **hyperchaotic** if n₊ ≥ 2,
   **chaotic** if n₊ = 1, **quasi-periodic** if n₀ ≥ 1, else **periodic**.

For a forced system this is the model spec's rule on λ₁ (chaotic if λ₁ > tol, periodic if
λ₁ < −tol, else quasi-periodic) with hyperchaos told apart; charts count hyperchaotic as chaotic.

The uncertainty and the class (``pysweep.timedomain.classes``): every exponent carries an expanded
uncertainty U (95 % batch means, the running average's window term, and the systematic parts
below); the class is decided only if no exponent's interval λ ± U covers a class threshold
(``decide``). Where it does, the run goes on from where it stands (more periods, the averaging
doubled each time) up to ``max_periods`` (default 8000 periods, the budget); a class still
undecided then is "undecided (A or B)" (e.g. "undecided (quasi-periodic or chaotic)") with
``status`` UNCONVERGED. Systematic parts, both over a check window (``check_intervals``: the
first 5 % of the requested intervals, 10 to 100) along the same base trajectory (the base re-initialised at the
main run's states, so that only the tangent estimate differs):

- ``d0``: the twin separation against d0/10 (the twin runs' finite-difference error);
- ``tolerance``: the integration tolerance against tolerance/100 (twins of a clone of the system at
  that tolerance: FMU systems; other systems leave it out and say so in ``settings``).

The twin separation: d0 = 100 × the system's tolerance, within [1e-9, 1e-4] (1e-6 at the default
1e-8; 1e-6 for a system without one): two decades above the integrator's relative error, so that
its error in a separation stays near 1 %, and otherwise as small as that allows (linearisation
error O(d0)). The ``d0`` part measures what remains. An autonomous system needs its sampling
period (``period``, or ``dt``): there is no default.
"""
from __future__ import annotations

import math
import time

import numpy as np

from pysweep.dynamics.ensemble import ensemble_of
from pysweep.dynamics.protocol import BlockEnsemble, source_of
from pysweep.errors import InputError, RunError
from pysweep.results import LyapunovResult, Status
from pysweep.timedomain.classes import (
    COVERAGE,
    batch_means,
    coverage_factor,
    decide,
    is_undecided,
    statistical_part,
    window_part,
)

DEFAULT_TOL = 2e-3
DEFAULT_MAX_PERIODS = 8000  # the averaging budget: a class still undecided after it is "undecided (...)"
CHECK_FRACTION, MIN_CHECK, MAX_CHECK = 0.05, 10, 100  # the systematic checks' window: 5 % of the intervals, 10..100


def check_intervals(n_int: int) -> int:
    """The systematic checks' window: the first 5 % of the requested intervals, at least 10 and at
    most 100 (a difference along the same base trajectory needs no long window: both runs see the
    same motion), never more than the run."""
    return min(int(n_int), max(MIN_CHECK, min(MAX_CHECK, int(math.ceil(CHECK_FRACTION * n_int)))))
D0_CHECK = 0.1  # the twin separation compared with d0 * D0_CHECK
TOLERANCE_CHECK = 0.01  # the integration tolerance compared with tolerance * TOLERANCE_CHECK
MIN_CHECK_TOLERANCE = 1e-13
RESOLUTION = 100.0  # a twin separation may contract within an interval to RESOLUTION x d0 of itself, no further
#: |Δμ| of shooting's multipliers (forward differences with steps >= 1e4 x tolerance): measured
#: 3e-5 at rest (``periodic.periodic_orbit``), bounded here by 1e-4 (relative to max(1, |μ|max))
FLOQUET_MU_ERROR = 1e-4


def default_d0(tolerance) -> float:
    """The twin separation d0 for a system of this integration ``tolerance`` (module docstring):
    100 × tolerance within [1e-9, 1e-4]; 1e-6 when the tolerance is unknown (None)."""
    if tolerance is None or not tolerance > 0:
        return 1e-6
    return float(min(1e-4, max(1e-9, 100.0 * float(tolerance))))


class TwinRuns:
    """TwinRuns(system, n_twins=None): the base ``system`` plus ``n_twins`` (default N) runs of it, an
    ensemble of n_twins + 1 members (``system.ensemble``; made on first use, then reused: sweeps call
    ``lyapunov_spectrum`` per point with the same twins). The members are separate runs: the
    caller's system is only read (its configuration, taken at every ``sync_parameters``, and its
    state when no start state is given)."""

    def __init__(self, system, n_twins: int | None = None):
        self.system = system
        self.n_twins = n_twins or system.n_states
        self._ensemble = None

    @property
    def ensemble(self):
        """The n_twins + 1 runs (base first), an ``Ensemble`` with ``members``."""
        if self._ensemble is None:
            self._ensemble = ensemble_of(self.system, self.n_twins + 1)
        return self._ensemble

    @property
    def base(self):
        return self.ensemble.members[0]

    @property
    def twins(self) -> list:
        return self.ensemble.members[1:]

    def sync_parameters(self):
        self.ensemble.adopt(self.system)

    def tighter(self, factor: float):
        """TwinRuns of a clone of the system at ``factor`` × its tolerance (made once, kept), with the
        system's parameters; None if the system cannot be cloned at another tolerance."""
        tol = getattr(self.system, "tolerance", None)
        if tol is None:
            return None
        key = float(factor)
        cache = self.__dict__.setdefault("_tighter", {})
        if key not in cache:
            try:
                clone = self.system.clone(tolerance=max(MIN_CHECK_TOLERANCE, float(tol) * key))
            except TypeError:  # a system whose clone takes no tolerance
                clone = None
            cache[key] = None if clone is None else TwinRuns(clone, n_twins=self.n_twins)
        runs = cache[key]
        if runs is not None:
            runs.ensemble.adopt(self.system)
        return runs

    @property
    def n_steps(self):
        return 0 if self._ensemble is None else self._ensemble.n_steps

    @property
    def n_reinits(self):
        return 0 if self._ensemble is None else self._ensemble.n_reinits

    def close(self):
        if self._ensemble is not None:
            self._ensemble.close()
        for runs in self.__dict__.get("_tighter", {}).values():
            if runs is not None:
                runs.close()
                runs.system.close()


CLASSES = ("equilibrium", "periodic", "quasi-periodic", "chaotic", "hyperchaotic")


def classify(state_exponents, tol: float = DEFAULT_TOL, *, autonomous: bool = False) -> str:
    """classify(state_exponents, tol=2e-3, *, autonomous=False) -> one of ``CLASSES``

    The rule of the module docstring: for an autonomous system an all-negative spectrum is an
    equilibrium, else the exponent nearest 0 (the flow direction) is removed; then n₊ ≥ 2
    hyperchaotic, n₊ = 1 chaotic, n₀ ≥ 1 quasi-periodic, else periodic (n₊: exponents > tol,
    n₀: |λ| ≤ tol). ``state_exponents`` excludes the forcing-phase exponent of a forced system.
    """
    lam = np.asarray(state_exponents, dtype=float).reshape(-1)
    if lam.size == 0 or not np.all(np.isfinite(lam)):
        raise InputError("the exponents are empty or not finite", value=lam.tolist(),
                         rule="at least one finite exponent", fix="classify a successful spectrum")
    if not tol > 0:
        raise InputError(f"tol = {tol!r} is not positive", value=tol, rule="tol > 0", fix="tol=2e-3")
    if autonomous:
        if np.all(lam < -tol):
            return "equilibrium"
        lam = np.delete(lam, int(np.argmin(np.abs(lam))))
    n_pos = int(np.sum(lam > tol))
    if n_pos >= 2:
        return "hyperchaotic"
    if n_pos == 1:
        return "chaotic"
    return "quasi-periodic" if np.any(np.abs(lam) <= tol) else "periodic"


def lyapunov_spectrum(system, *, state=None, t0: float = 0.0, omega: float | None = None,
                      period: float | None = None, t_transient: float | None = None, n_transient: int = 300,
                      n_periods: int = 1000, max_periods: int | None = None, dt: float | None = None,
                      d0: float | None = None, n_blocks: int = 10, tol: float = DEFAULT_TOL,
                      n_exponents: int | None = None, hyperchaos: bool = True,
                      progress: bool = False) -> LyapunovResult:
    """lyapunov_spectrum(system, *, state=None, t0=0.0, omega=None, period=None, t_transient=None,
    n_transient=300, n_periods=1000, max_periods=None, dt=None, d0=None, n_blocks=10, tol=2e-3,
    n_exponents=None, hyperchaos=True, progress=False) -> LyapunovResult

    The Lyapunov spectrum by twin runs (module docstring: formula, autonomous form, uncertainty,
    class): the full spectrum, or its ``n_exponents`` leading exponents (k twins and a k-column QR,
    Benettin et al. 1980: the k-volume growth rates give λ₁ ≥ … ≥ λ_k at (k+1)/(N+1) of the cost).

    Keywords:
        system: an FMUSystem (its parameters are used) or a TwinRuns built on one (reused).
        state: start state (N,) (default: the system's current state); t0: start time.
        omega: forcing frequency (default the value of the system's declared forcing-frequency
            parameter, ``omega_name``); T = 2π/Ω; the spectrum then includes the phase exponent 0.
        period: sampling period of an autonomous system (no phase exponent); required for a
            system without a forcing frequency (or give ``dt``: then period = dt).
        t_transient / n_transient: transient discarded before averaging (time, rounded up to whole
            periods / periods; default 300 periods).
        n_periods: averaging length in periods (default 1000).
        max_periods: the budget (default max(n_periods, 8000)): while the class is undecided the
            run continues, the averaging doubled each time, up to this many periods.
        dt: renormalisation interval (default one period T).
        d0: twin separation relative to max(1, ‖x‖₂) (default ``default_d0`` of the tolerance).
        n_blocks: batches of the statistical uncertainty and the spread (default 10).
        tol: classification tolerance on the exponents (default 2e-3).
        n_exponents: how many leading exponents of the N-dimensional part (default N, all); the
            class needs only λ₁, so charts use 2.
        hyperchaos: False counts chaotic and hyperchaotic as one class "chaotic" (a chart's), so
            that λ₂ does not keep a class undecided.

    Returns:
        LyapunovResult with exponents (k+1 or k,), their uncertainty and its parts, spread, block
        estimates, class, cost counters; ``settings["n_periods_averaged"]`` the periods averaged.
    """
    t_wall = time.perf_counter()
    twins = system if isinstance(system, TwinRuns) else TwinRuns(system, n_twins=n_exponents)
    sysm = twins.system
    twins.sync_parameters()
    k_exp = _check_exponents(twins, n_exponents)
    forced, omega, T, dt, omega_set = _forcing(twins, omega, period, dt)
    d0 = default_d0(getattr(sysm, "tolerance", None)) if d0 is None else d0
    max_periods = _check_settings(n_periods, max_periods, n_transient, n_blocks, t_transient, dt, d0, tol)
    x = sysm.state if state is None else np.asarray(state, float).copy()
    t = float(t0)
    n_tr = n_transient if t_transient is None else int(math.ceil(t_transient / T - 1e-9))
    steps0, reinit0 = twins.n_steps, twins.n_reinits
    try:
        if n_tr:
            twins.base.reinit(x, t)
            twins.base.advance_to(t + n_tr * T, max_step=1000 * T)
            x, t = twins.base.state, twins.base.t
    except RunError as exc:
        return _failed(f"transient failed: {exc}", k_exp, forced, tol, x, twins, steps0, reinit0, t_wall)
    n_int = max(1, int(round(n_periods * T / dt)))
    dt = n_periods * T / n_int
    n_budget = max(n_int, int(round(max_periods * T / dt)))
    n_check = check_intervals(n_int)
    logs = np.zeros((n_budget, k_exp))
    run = _Benettin(twins.ensemble, sysm.n_states, k_exp, x, t, t0 + n_tr * T, dt, d0, logs, record=n_check)
    run.intervals(n_int, progress)
    if run.k_done == 0:
        return _failed(run.message or "no interval done", k_exp, forced, tol, run.x, twins, steps0, reinit0, t_wall)
    checks = _twin_checks(twins, run, k_exp, d0, omega_set)
    settings = dict(omega=omega, period=None if forced else T, t_transient=t_transient, n_transient=n_tr,
                    n_periods=n_periods, max_periods=max_periods, dt=dt, d0=d0, n_blocks=n_blocks, tol=tol, t0=t0,
                    n_exponents=k_exp, tolerance=sysm.tolerance, **sysm.settings)

    def result():
        done = logs[:run.k_done]
        return spectrum_from_logs(done, dt, n_blocks, tol, forced=forced, status=run.status,
                                  message=run.message, final_state=run.x, n_steps=twins.n_steps - steps0,
                                  n_reinits=twins.n_reinits - reinit0, t_wall=t_wall,
                                  settings={**settings, **checks.notes}, fmu_path=source_of(sysm),
                                  parameters=dict(sysm.parameters),
                                  systematic={**checks.parts, **resolution_part(done, d0)}, hyperchaos=hyperchaos)

    res = result()
    while lengthen(res, run.k_done, n_budget, checks.parts, hyperchaos) and run.status == Status.OK:
        run.intervals(min(2 * run.k_done, n_budget), progress)
        res = result()
    return res


def lengthen(res, n_done: int, n_budget: int, systematic: dict, hyperchaos: bool = True) -> bool:
    """Whether to average longer: the class of ``res`` is undecided, the budget (``n_budget``
    intervals) not spent, and the systematic parts alone (name -> (k,) in the runs' column order;
    they do not shrink with the averaging) leave the class decidable."""
    if not is_undecided(res.classification) or n_done >= n_budget:
        return False
    lam = np.asarray(res.state_exponents, float)
    order = np.asarray(res.settings.get("exponent_order", np.arange(lam.size)), int)
    sys_u = np.zeros(lam.size)
    for part in systematic.values():
        sys_u = sys_u + np.asarray(part, float)[order]
    return not is_undecided(decide(lam, sys_u, res.tol, autonomous=res.phase_index is None, hyperchaos=hyperchaos))


def resolution_part(logs, d0: float) -> dict:
    """{"resolution": (k,)} with inf for the exponents not resolved by twin runs: those whose
    separation contracts within one interval by a factor R below RESOLUTION · d0 (mean ln R_ii), so
    that the twin's second-order error, relative ~d0/R, exceeds 1 % (renormalise more often: a
    smaller ``dt``). {} when every exponent is resolved."""
    mean = np.asarray(logs, float).mean(axis=0)
    bad = mean < math.log(RESOLUTION * d0)
    return {"resolution": np.where(bad, np.inf, 0.0)} if np.any(bad) else {}


class _Checks:
    """The systematic parts of a twin-run spectrum (``parts``: name -> (k,) in the runs' column
    order) and the notes on parts left out (``notes``: settings entries)."""

    def __init__(self):
        self.parts: dict = {}
        self.notes: dict = {"uncertainty_not_included": {}}


def _twin_checks(twins: TwinRuns, run, k_exp: int, d0: float, omega_set: dict) -> _Checks:
    """The ``d0`` and ``tolerance`` parts over the main run's recorded window (module docstring)."""
    out = _Checks()
    n_w = len(run.recorded)
    if n_w == 0 or run.status != Status.OK:
        out.notes["uncertainty_not_included"] = {"d0": "no check window", "tolerance": "no check window"}
        return out
    states, times = np.array([x for x, _ in run.recorded]), np.array([t for _, t in run.recorded])
    main = run.logs[:n_w].sum(axis=0) / (n_w * run.dt)
    N = twins.system.n_states
    tight = twins.tighter(TOLERANCE_CHECK)
    for name, runs, sep in (("d0", twins, d0 * D0_CHECK), ("tolerance", tight, d0)):
        if runs is None:
            out.notes["uncertainty_not_included"][name] = "the system cannot be cloned at another tolerance"
            continue
        if omega_set:
            runs.ensemble.set_parameters(**omega_set)
        logs = np.zeros((n_w, k_exp))
        check = _Benettin(runs.ensemble, N, k_exp, states[0], times[0], run.t_base, run.dt, sep, logs,
                          base=(states, times))
        check.intervals(n_w, False)
        if check.k_done < n_w:
            out.notes["uncertainty_not_included"][name] = f"the check run failed: {check.message}"
            continue
        out.parts[name] = np.abs(main - logs.sum(axis=0) / (n_w * run.dt))
    out.notes["uncertainty_check_intervals"] = n_w
    return out


def _check_exponents(twins: TwinRuns, n_exponents) -> int:
    N = twins.system.n_states
    k_exp = N if n_exponents is None else n_exponents
    if isinstance(k_exp, bool) or not isinstance(k_exp, (int, np.integer)) or not 1 <= k_exp <= N:
        raise InputError(f"n_exponents = {n_exponents!r} is not a whole number in 1..{N}", value=n_exponents,
                         rule=f"1 <= n_exponents <= {N} (the number of states)", fix=f"n_exponents={N} or None")
    if len(twins.twins) < k_exp:
        raise InputError(f"the TwinRuns given have {len(twins.twins)} twins, {k_exp} exponents need {k_exp}",
                         value=len(twins.twins), rule="one twin per exponent",
                         fix=f"TwinRuns(system, n_twins={k_exp})")
    return k_exp


def _forcing(twins: TwinRuns, omega, period, dt) -> tuple:
    """(forced, omega, T, dt, omega_set): a forced system's period 2π/Ω (Ω set on the runs when
    given: ``omega_set``), or an autonomous system's sampling period (``period``, else ``dt``; an
    InputError if neither); the renormalisation interval (default one period)."""
    omega_name = getattr(twins.system, "omega_name", None)  # the system's declared forcing frequency
    forced = period is None and (omega is not None or omega_name is not None)
    omega_set = {}
    if forced:
        if omega is None:
            omega = twins.system.parameter_value(omega_name)
        elif omega_name is not None:
            omega_set = {omega_name: float(omega)}
            twins.ensemble.set_parameters(**omega_set)
        if not (omega > 0):
            raise InputError(f"omega = {omega!r} is not positive", value=omega, rule="omega > 0",
                             fix="e.g. omega=1.6903")
        T = 2 * math.pi / float(omega)
    else:
        if period is None and dt is None:
            raise InputError("the system has no forcing frequency and no sampling period was given",
                             value=None, rule="an autonomous system's spectrum needs its sampling period (the "
                             "return time of a cycle, or a time scale of the motion); there is no default",
                             fix="period=1.0 (CLI --period 1), or name its forcing frequency (--forcing-frequency)")
        if period is not None and not period > 0:
            raise InputError(f"period = {period!r} is not positive", value=period, rule="period > 0",
                             fix="e.g. period=1.0 (the sampling period of an autonomous system)")
        T = float(period if period is not None else dt)
    if dt is None:
        dt = T
    return forced, omega, T, dt, omega_set


def _check_settings(n_periods, max_periods, n_transient, n_blocks, t_transient, dt, d0, tol) -> int:
    """Check the counts and numbers (one InputError naming the first bad one); returns the budget."""
    max_periods = max(n_periods if isinstance(n_periods, (int, np.integer)) else 1, DEFAULT_MAX_PERIODS) \
        if max_periods is None else max_periods
    for name, val, lo in (("n_periods", n_periods, 1), ("n_transient", n_transient, 0), ("n_blocks", n_blocks, 1),
                          ("max_periods", max_periods, 1)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise InputError(f"{name} = {val!r} is not a whole number ≥ {lo}", value=val,
                             rule=f"{name} is an integer ≥ {lo}", fix=f"e.g. {name}=1000")
    if max_periods < n_periods:
        raise InputError(f"max_periods = {max_periods} is below n_periods = {n_periods}", value=max_periods,
                         rule="the budget is at least the averaging length", fix=f"max_periods={n_periods} (no "
                         "lengthening) or more")
    if t_transient is not None and not t_transient >= 0:
        raise InputError(f"t_transient = {t_transient!r} is negative", value=t_transient,
                         rule="a transient time is >= 0", fix="e.g. t_transient=0 or n_transient=300")
    if not (dt > 0 and d0 > 0 and tol > 0):
        raise InputError(f"dt={dt!r}, d0={d0!r}, tol={tol!r} must be positive", value=(dt, d0, tol),
                         rule="dt > 0, d0 > 0, tol > 0", fix="e.g. dt=None (one period), d0=1e-6")
    return int(max_periods)


class _Benettin:
    """Benettin's loop on an ensemble of k + 1 runs (base first), written once: per interval the
    runs start at x and x + δ·q_j, advance dt, and the separations are orthonormalised (QR),
    ``logs[k]`` = ln R_ii; whole blocks of intervals run in compiled code where the ensemble has
    them (``benettin_blocks``, equal to this loop to rounding). ``x``, ``t``, ``Q``, ``k_done``,
    ``status`` and ``message`` are where it stands.

    ``record=n``: the first n intervals run one at a time and their start (x, t) are kept in
    ``recorded`` (the systematic checks' window). ``base=(states, times)``: every interval starts
    its base run at states[k], times[k] instead of where the base run ended (a check along
    another run's base trajectory)."""

    def __init__(self, ens, N: int, k: int, x, t: float, t_base: float, dt: float, d0: float, logs, *,
                 record: int = 0, base=None):
        self.ens, self.x, self.t, self.t_base, self.dt, self.d0, self.logs = ens, x, t, t_base, dt, d0, logs
        self.Q = np.eye(N)[:, :k]
        self.k_done, self.status, self.message = 0, Status.OK, ""
        self.record, self.recorded, self.base = int(record), [], base
        # compiled blocks of intervals, if the ensemble has them (the protocol's optional BlockEnsemble)
        self.blocks = ens.benettin_blocks(k + 1) if isinstance(ens, BlockEnsemble) and len(logs) else None

    def intervals(self, n_int: int, progress: bool) -> None:
        """Run the intervals k_done .. n_int - 1 (or until one fails), with a progress bar."""
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_int, initial=self.k_done, desc="Lyapunov twin runs", unit="interval",
                       mininterval=0.5)
        try:
            while self.k_done < n_int and self.status == Status.OK:
                self._start()
                n = self._block(n_int) if self.blocks is not None and self.blocks.available else self._interval()
                if bar is not None and n:
                    bar.update(n)
        except RunError as exc:
            self.status, self.message = Status.FAILED, f"twin run failed at t = {self.t:g}: {exc}"
        except KeyboardInterrupt:
            self.status, self.message = Status.INTERRUPTED, f"interrupted after {self.k_done} of {n_int} intervals"
            raise
        finally:
            if bar is not None:
                bar.close()

    def _start(self) -> None:
        """Before interval k_done: its base start from ``base``, or recorded for the window."""
        k = self.k_done
        if self.base is not None:
            self.x, self.t = np.array(self.base[0][k], float), float(self.base[1][k])
        elif k < self.record and len(self.recorded) == k:
            self.recorded.append((np.array(self.x, float), float(self.t)))

    def _block(self, n_int: int) -> int:
        k = self.k_done
        one = self.base is not None or k < self.record  # one interval at a time: a start to set or record
        end = k + 1 if one else min(n_int, k + NATIVE_BLOCK)
        n_ok, code, self.x, self.t, self.Q = self.blocks.run(self.x, self.t, self.Q, self.t_base, self.dt, k,
                                                             end, self.d0, self.logs)
        self.k_done = k + n_ok
        if code == -1:
            self.status, self.message = Status.FAILED, f"non-finite separation at t = {self.t:g}"
        # after an FMI failure the blocks are off: the Python loop repeats the interval
        return n_ok

    def _interval(self) -> int:
        x, k, ens = self.x, self.k_done, self.ens
        delta = self.d0 * max(1.0, float(np.linalg.norm(x)))
        t1 = self.t_base + (k + 1) * self.dt
        ens.reinit_all(np.vstack([x, x[None, :] + delta * self.Q.T]), self.t)
        ens.advance_all_to(t1)
        runs = ens.states
        xb = runs[0]
        D = (runs[1:] - xb).T / delta
        Q, R = np.linalg.qr(D)
        sgn = np.sign(np.diag(R))
        sgn[sgn == 0] = 1.0
        self.Q = Q * sgn
        self.logs[k] = np.log(np.abs(np.diag(R)))
        self.x, self.t = xb, t1
        self.k_done = k + 1
        if not np.all(np.isfinite(self.logs[k])) or not np.all(np.isfinite(xb)):
            self.status, self.message = Status.FAILED, f"non-finite separation at t = {t1:g}"
            return 0
        return 1


def spectrum_from_logs(logs, dt: float, n_blocks: int, tol: float, *, forced: bool, status: int, message: str,
                       final_state, n_steps: int, n_reinits: int, t_wall: float, settings: dict,
                       fmu_path=None, parameters=None, systematic=None, hyperchaos: bool = True) -> LyapunovResult:
    """The spectrum from the ln R_ii of each renormalisation interval, ``logs`` (n, k), n >= 1 (twin
    runs and the variational equations alike): the running estimate, the batch estimates, the
    spread over the last half of the batches, the uncertainty (statistical and window parts, plus
    the ``systematic`` parts: name -> (k,) in the columns' order), the forcing-phase exponent 0
    inserted (``forced``), the class (``timedomain.classes.decide``; status UNCONVERGED when it
    is undecided)."""
    k_done = logs.shape[0]
    if k_done == 0:
        nan = np.full(logs.shape[1] + (1 if forced else 0), np.nan)
        return LyapunovResult(exponents=nan, state_exponents=np.full(logs.shape[1], np.nan), spread=nan.copy(),
                              block_exponents=np.zeros((0, logs.shape[1])), history=np.zeros((0, logs.shape[1])),
                              phase_index=None, classification="failed", tol=tol, t_average=0.0, n_intervals=0,
                              final_state=np.asarray(final_state, float), n_steps=n_steps, n_reinits=n_reinits,
                              wall_time=time.perf_counter() - t_wall, success=False, status=Status.FAILED,
                              message=message or "no interval done", settings=settings, fmu_path=fmu_path,
                              parameters=dict(parameters or {}), uncertainty=nan.copy())
    cum = np.cumsum(logs, axis=0)
    history = cum / (dt * np.arange(1, k_done + 1))[:, None]
    lam = history[-1]
    blocks = batch_means(logs, dt, n_blocks)
    nb = len(blocks)
    edges = np.linspace(0, k_done, nb + 1).astype(int)
    ends = history[edges[1:] - 1]
    last = ends[nb // 2 :] if nb > 1 else ends
    spread_x = np.ptp(last, axis=0)
    parts_x = {"statistical": statistical_part(blocks), "window": window_part(logs, dt),
               **{k: np.asarray(v, float) for k, v in (systematic or {}).items()}}
    order = np.argsort(-lam)
    lam_sorted, spread_sorted = lam[order], spread_x[order]
    parts = {k: v[order] for k, v in parts_x.items()}
    u_sorted = np.sum([v for v in parts.values()], axis=0)
    if forced:
        pos = int(np.searchsorted(-lam_sorted, 0.0))
        exps, spread = np.insert(lam_sorted, pos, 0.0), np.insert(spread_sorted, pos, 0.0)
        uncertainty = np.insert(u_sorted, pos, 0.0)
        parts = {k: np.insert(v, pos, 0.0) for k, v in parts.items()}
        phase_index = pos
    else:
        exps, spread, uncertainty, phase_index = lam_sorted, spread_sorted, u_sorted, None
    finite = bool(np.all(np.isfinite(lam_sorted)))
    cls = decide(lam_sorted, u_sorted, tol, autonomous=not forced, hyperchaos=hyperchaos) if finite else "failed"
    status = Status.of(status)
    if status == Status.OK and is_undecided(cls):
        status = Status.UNCONVERGED
        i = int(np.argmax(lam_sorted))
        message = (f"class {cls} after {k_done * dt:.6g} time units ({k_done} intervals): λ1 = "
                   f"{lam_sorted[i]:.3g} ± {u_sorted[i]:.2g} covers a class threshold ±{tol:g}; the averaging "
                   "budget (max_periods) is spent or cannot decide it")
    settings = {**settings, "n_periods_averaged": _periods(settings, k_done, dt), "exponent_order": order.tolist(),
                "uncertainty": {"coverage": COVERAGE, "coverage_factor": coverage_factor(nb), "batches": nb,
                                "parts": list(parts)}}
    return LyapunovResult(exponents=exps, state_exponents=lam_sorted, spread=spread, block_exponents=blocks,
                          history=history, phase_index=phase_index, classification=cls, tol=tol,
                          t_average=k_done * dt, n_intervals=k_done, final_state=np.asarray(final_state, float),
                          n_steps=n_steps, n_reinits=n_reinits, wall_time=time.perf_counter() - t_wall,
                          success=status in (Status.OK, Status.UNCONVERGED), status=status, message=message or "ok",
                          settings=settings, fmu_path=fmu_path, parameters=dict(parameters or {}),
                          uncertainty=uncertainty, uncertainty_parts=parts)


def _periods(settings: dict, k_done: int, dt: float) -> float:
    """The periods averaged: intervals × dt over the period (forced: 2π/Ω; else the sampling period)."""
    omega, period = settings.get("omega"), settings.get("period")
    T = period if period else (2 * math.pi / omega if omega else dt)
    return round(k_done * dt / T, 6)


NATIVE_BLOCK = 200  # intervals per compiled call: Ctrl-C and the progress bar are seen between blocks


def floquet_spectrum(orbit, *, n_exponents: int | None = None, tol: float | None = None,
                     hyperchaos: bool = True) -> LyapunovResult:
    """floquet_spectrum(orbit, *, n_exponents=None, tol=2e-3, hyperchaos=True) -> LyapunovResult

    The Lyapunov spectrum of an asymptotically stable periodic orbit from its Floquet multipliers
    (a ``PeriodicOrbit`` found by shooting, ``periodic.periodic_orbit``): λ_j = ln|μ_j| / (k·T), the
    exact exponents of the orbit (Floquet theory), in the layout of ``lyapunov_spectrum`` (leading
    ``n_exponents``, the forcing-phase exponent 0 inserted, classified by the same rule). The
    uncertainty is shooting's: |Δμ| ≤ FLOQUET_MU_ERROR · max(1, |μ|max) on each multiplier, so
    U_j = ln(1 + |Δμ|/|μ_j|) / (k·T) (part "floquet"). The twin-run spectrum converges to these
    numbers; the sweeps use this when asked (``lyapunov={"method": "floquet"}``) for the points whose
    periodicity the shooting verified, and twin runs elsewhere.
    """
    tol = DEFAULT_TOL if tol is None else tol
    mods = np.sort(np.abs(np.asarray(orbit.multipliers)))[::-1]
    kT = orbit.k * orbit.period
    lam = np.log(np.maximum(mods, 1e-300)) / kT
    err = FLOQUET_MU_ERROR * max(1.0, float(mods[0]) if mods.size else 1.0)
    u = np.log1p(err / np.maximum(mods, 1e-300)) / kT
    k_exp = lam.size if n_exponents is None else int(n_exponents)
    lam, u = lam[:k_exp], u[:k_exp]
    pos = int(np.searchsorted(-lam, 0.0))
    exps = np.insert(lam, pos, 0.0)
    uncertainty = np.insert(u, pos, 0.0)
    cls = decide(lam, u, tol, hyperchaos=hyperchaos)
    return LyapunovResult(exponents=exps, state_exponents=lam, spread=np.zeros_like(exps),
                          block_exponents=np.zeros((0, k_exp)), history=np.zeros((0, k_exp)), phase_index=pos,
                          classification=cls, tol=tol, t_average=0.0, n_intervals=0,
                          final_state=np.asarray(orbit.state, float), n_steps=0, n_reinits=0, wall_time=0.0,
                          success=True, status=Status.UNCONVERGED if is_undecided(cls) else Status.OK,
                          message="Floquet exponents of the shooting orbit",
                          settings=dict(method="floquet", k=orbit.k, period=orbit.period, tol=tol,
                                        n_exponents=k_exp, uncertainty={"parts": ["floquet"],
                                                                        "mu_error": err}),
                          uncertainty=uncertainty, uncertainty_parts={"floquet": uncertainty.copy()})


def _failed(message, N, forced, tol, x, twins, steps0, reinit0, t_wall):
    M = N + 1 if forced else N
    nan = np.full(M, np.nan)
    return LyapunovResult(exponents=nan, state_exponents=np.full(N, np.nan), spread=nan.copy(),
                          block_exponents=np.zeros((0, N)), history=np.zeros((0, N)), phase_index=None,
                          classification="failed", tol=tol, t_average=0.0, n_intervals=0,
                          final_state=np.asarray(x, float), n_steps=twins.n_steps - steps0,
                          n_reinits=twins.n_reinits - reinit0, wall_time=time.perf_counter() - t_wall,
                          success=False, status=Status.FAILED, message=message, uncertainty=nan.copy())
