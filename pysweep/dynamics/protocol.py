"""The system interface every time-domain analysis uses, and nothing more: ``System`` (one run),
``Ensemble`` (m runs of one system) and ``Forced`` (a periodically forced system: the frequency
parameter and the period, named once). In the spirit of DynamicalSystems.jl's system interface:
an analysis never knows whether its system is an FMU (FMI 2 or 3, co-simulation or model
exchange, ``pysweep.fmi.FMUSystem``), a composed system or a system written in Python.

``SystemBase`` gives an implementation everything that follows from the protocol (state indices,
the velocity map, the derivative at the current time, default ensembles), so that a new system
writes only the protocol's methods (``tests/dynamics`` has a SciPy-integrated Duffing oscillator
on which the analyses give the FMU's answers).

Semantics every implementation keeps (the analyses rely on them):

- ``reinit(state, t)`` starts a run afresh: a result depends only on the state, the time and the
  parameters, never on what ran before (an FMU is reset, an integrator forgets its step size);
- parameters set with ``set_parameters`` / ``configure`` take effect at the next ``reinit``;
- ``advance_to(t_end)`` lands on ``t_end`` exactly; ``record(times, out)`` steps to each time in
  turn and writes ``[x (N), dx/dt (N)]`` there (NaN derivatives if the system has none).
"""
from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from pysweep.errors import InputError, UnknownNameError


@runtime_checkable
class System(Protocol):
    """One run of a dynamical system (module docstring)."""

    state_names: tuple
    parameter_names: tuple
    parameters: dict  # the values set (applied at the next reinit)
    t: float

    def set_parameters(self, **values) -> None: ...

    def configure(self, parameters=None) -> None: ...  # replace the whole set (names not given: defaults)

    def parameter_value(self, name: str) -> float: ...

    def reinit(self, state=None, t: float = 0.0) -> None: ...

    def advance_to(self, t_end: float, max_step: float | None = None) -> None: ...

    @property
    def state(self) -> np.ndarray: ...

    def record(self, times, out: np.ndarray) -> None: ...

    def state_and_derivative(self) -> np.ndarray: ...  # [x (N), dx/dt (N)] at the current time

    def clone(self) -> System: ...


@runtime_checkable
class Ensemble(Protocol):
    """m runs of one system (twin runs, the columns of a shooting Jacobian): each run r is
    re-initialised at ``X[r]`` and time ``t`` and advanced to ``t_end``; ``states`` (m, N) are their
    end states. The runs take the configuration of their system (``adopt``) with ``set_parameters``
    on top. An implementation may run them side by side or one after another, in Python or in
    compiled loops (``pysweep.fmi.FMUEnsemble``); the states are the same."""

    def adopt(self, system) -> None: ...

    def set_parameters(self, **values) -> None: ...

    def reinit_all(self, X, t: float) -> None: ...

    def advance_all_to(self, t_end: float) -> None: ...

    @property
    def states(self) -> np.ndarray: ...


class BenettinBlocks(Protocol):
    """Whole blocks of Benettin's renormalisation intervals run by the ensemble itself (e.g. in
    compiled code), equal to ``pysweep.timedomain.lyapunov``'s own loop to rounding: ``run(x, t, Q,
    t_base, dt, k0, k1, d0, logs) -> (intervals done, code, x, t, Q)`` runs intervals k0 .. k1 - 1
    and writes their ln R_ii into ``logs``; ``available`` turns False when it cannot go on (the
    analysis's loop then repeats the interval)."""

    available: bool

    def run(self, x, t, Q, t_base, dt, k0, k1, d0, logs): ...


@runtime_checkable
class BlockEnsemble(Ensemble, Protocol):
    """An ensemble that may run Benettin's intervals itself (optional; the Lyapunov analysis asks
    with ``isinstance``): ``benettin_blocks(m)`` for its first m runs, or None where it cannot."""

    def benettin_blocks(self, m: int) -> BenettinBlocks | None: ...


@runtime_checkable
class Forced(System, Protocol):
    """A periodically forced system: its forcing-frequency parameter (and amplitude, the parameter
    a sweep varies by default), named once: declared by the model (``pysweep.dynamics.forcing``)
    or given when the system is made."""

    omega_name: str | None
    amplitude_name: str | None

    def period(self) -> float: ...


def forcing_period_of(system, omega_name: str | None = None) -> float:
    """T = 2π/Ω of a forced system, Ω its value of ``omega_name`` (default the system's own
    ``omega_name``); one InputError if it has none or Ω is not positive."""
    name = omega_name or getattr(system, "omega_name", None)
    if name is None:
        raise InputError("the system names no forcing-frequency parameter", value=list(system.parameter_names),
                         rule="a forced system names its frequency (forcing_frequency=NAME)",
                         fix="pass forcing_frequency='w' (CLI --forcing-frequency w), or period= for an autonomous "
                             "system")
    omega = system.parameter_value(name)
    if not (omega > 0 and math.isfinite(omega)):
        raise InputError(f"forcing frequency {name} = {omega!r} is not positive", value=omega, rule=f"{name} > 0",
                         fix=f"set_parameters({name}=1.0)")
    return 2 * math.pi / float(omega)


def source_of(system) -> str | None:
    """The model file a system runs (its ``fmu_path``) as results record it, or None."""
    path = getattr(system, "fmu_path", None)
    return None if path is None else str(path)


def finite_parameter(name: str, value) -> float:
    """``value`` of parameter ``name`` as a float, or InputError if it is not a finite real number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not np.isfinite(v):
        raise InputError(f"parameter {name} = {value!r} is not finite", value=value,
                         rule="parameters are finite real numbers", fix=f"e.g. --set {name}=1.0")
    return v


class SystemBase:
    """What follows from the protocol, for an implementation to inherit: ``n_states``,
    ``state_index``, ``default_state`` (zeros), ``velocity_index``, ``parameter_value`` (from
    ``parameters``), ``period`` (``Forced``), ``ensemble``, and empty ``settings`` / cost counters /
    provenance. An implementation sets ``state_names``, ``parameter_names``, ``parameters``, ``t``
    and writes the protocol's methods."""

    omega_name: str | None = None
    amplitude_name: str | None = None
    tolerance: float | None = None
    fmu_path = None  # provenance of results: the model's file, if it has one
    has_derivatives = True
    n_steps = 0
    n_reinits = 0
    _velocity_map = None

    def advance_to(self, t_end: float, max_step: float | None = None) -> None:
        """advance_to(t_end, max_step=None): to exactly ``t_end`` (no-op if t_end <= t) by the
        implementation's ``advance(dt)``, in one step or in equal steps of at most ``max_step``
        (long transients: each step stays within the solver's step budget)."""
        t0 = self.t
        if not t_end > t0:
            return
        n = 1 if max_step is None else max(1, int(np.ceil((t_end - t0) / max_step - 1e-9)))
        for k in range(1, n + 1):
            target = t_end if k == n else t0 + (t_end - t0) * k / n
            self.advance(target - self.t)
            self.t = float(target)

    def _record_times(self, times, out: np.ndarray) -> np.ndarray:
        """``times`` as floats, once ``out`` is checked: a C-contiguous float64 array of shape
        (len(times), 2N), what ``record`` writes ``[x, dx/dt]`` into."""
        times = np.asarray(times, dtype=float)
        n = len(times)
        if out.shape != (n, 2 * self.n_states) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise InputError(f"record buffer has shape {out.shape}/{out.dtype}", value=out.shape,
                             rule=f"a C-contiguous float64 array of shape ({n}, {2 * self.n_states})",
                             fix="allocate with np.empty((len(times), 2*n_states))")
        return times

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def settings(self) -> dict:
        """What a result must record about how the system was driven."""
        return {}

    @property
    def default_state(self) -> np.ndarray:
        """The state a run starts from when none is given (zeros unless the system sets one)."""
        own = self.__dict__.get("_default_state")
        return np.zeros(self.n_states) if own is None else own

    @default_state.setter
    def default_state(self, value) -> None:
        self._default_state = np.asarray(value, dtype=float)

    def state_index(self, name: str) -> int:
        """Index of a state by name (raises UnknownNameError listing the states)."""
        try:
            return tuple(self.state_names).index(name)
        except ValueError:
            raise UnknownNameError(name, "state", list(self.state_names)) from None

    def parameter_value(self, name: str) -> float:
        if name not in self.parameter_names:
            raise UnknownNameError(name, "parameter", list(self.parameter_names))
        return float(self.parameters[name])

    def period(self) -> float:
        """The forcing period 2π/Ω (``Forced``)."""
        return forcing_period_of(self)

    def velocity_index(self, name: str) -> int | None:
        """Index of the state equal to d(name)/dt (e.g. ``va`` for ``xa``), found by probing the
        system at two random states; None if no state is that derivative."""
        if self._velocity_map is None:
            saved_t, saved = self.t, self.state
            rng = np.random.default_rng(12345)
            probes = []
            for _ in range(2):
                self.reinit(self.default_state + rng.uniform(0.5, 1.5, self.n_states), self.t)
                probes.append(self.state_and_derivative())
            self.reinit(saved, saved_t)
            n = self.n_states
            vmap = {}
            for i in range(n):
                for j in range(n):
                    if all(p[n + i] == p[j] for p in probes):
                        vmap[i] = j
                        break
            self._velocity_map = vmap
        return self._velocity_map.get(self.state_index(name))

    def ensemble(self, m: int | None = None):
        """m runs of this system side by side (clones), or (m None) any number of runs one after
        another on this system itself (``pysweep.dynamics.ensemble``)."""
        from pysweep.dynamics.ensemble import Clones, Runs

        return Runs(self) if m is None else Clones(self, m)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
