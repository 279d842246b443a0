"""Ensembles of an FMU system (``pysweep.dynamics.Ensemble``), with the compiled loops private here.

- ``FMURuns(system)``: any number of runs one after another on the system's own instance (the
  forward differences of a shooting Jacobian), made by ``pysweep.fmi.native``'s ``runs_loop``
  where possible: the same FMI calls in the same order as the Python loop, so the same states.
- ``FMUClones(system, m)``: m instances of the FMU (the base and twin runs of a Lyapunov spectrum).
  ``benettin_blocks(m)`` runs whole blocks of Benettin renormalisation intervals of the first m
  members in compiled code (``pysweep.fmi.native.twin_loop``: the same FMI calls as the Python
  loop of ``pysweep.timedomain.lyapunov``, the QR factorisation by Gram–Schmidt, equal to it to rounding),
  when every member is an FMI 2.0 co-simulation instance of one FMU with one configuration.

Without a C compiler, for model exchange and FMI 3.0, or with ``PYSWEEP_NO_NATIVE`` set, the
Python loops run (the reference path).
"""
from __future__ import annotations

import ctypes

import numpy as np

from pysweep.dynamics.ensemble import Clones, Runs
from pysweep.fmi.native import runs_loop, twin_loop


class FMURuns(Runs):
    """FMURuns(system): the runs of an ensemble one after another on ``system``'s instance: row r
    re-initialised at ``X[r]`` and time t, advanced to t_end, its state read. A run that fails in
    the compiled loop is repeated by the Python loop, which raises its error."""

    def adopt(self, system) -> None:
        if system is not self.system:
            self.system.configure(system.parameters, system.start_values)

    def advance_all_to(self, t_end: float) -> None:
        system, X, t0, t1 = self.system, self._X, self._t, float(t_end)
        out = np.empty_like(X)
        start = 0
        loop = runs_loop() if t1 > t0 and np.isfinite(X).all() else None
        h = system._reinit_handles() if loop is not None else None
        if h is not None and len(X):
            vals = h.values  # already a copy
            fns = np.array(h.functions, dtype=np.uintp)
            done, which = ctypes.c_size_t(0), ctypes.c_int(0)
            st = loop(fns.ctypes.data, h.component, len(X), 0 if h.tolerance is None else 1,
                      0.0 if h.tolerance is None else h.tolerance, h.vr.ctypes.data, vals.ctypes.data,
                      h.n_parameters, system.state_vr.ctypes.data, system.n_states, t0, t1,
                      X.ctypes.data, out.ctypes.data, 1 if h.fresh else 0, ctypes.byref(done), ctypes.byref(which))
            start = int(done.value)
            system._native_done(t1, start, touched=start > 0 or st > 1)
        for r in range(start, len(X)):
            system.reinit(X[r], t0)
            system.advance_to(t1)
            out[r] = system.state
        self._out = out


class FMUClones(Clones):
    """FMUClones(system, m): m clones of the FMU system (made on first use, then kept: a sweep whose
    points all have Floquet spectra needs none, and an FMU instantiation costs ~1 ms), member r run
    from ``X[r]``; ``reinit_all`` with fewer rows runs the first ones only. The system is only read
    (``adopt``: its parameters and start values). ``benettin_blocks`` runs Benettin's intervals of
    the first members in compiled code."""

    def adopt(self, system) -> None:
        for s in self.members:
            s.configure(system.parameters, system.start_values)

    def benettin_blocks(self, m: int):
        """Compiled blocks of Benettin intervals of the first ``m`` members (module docstring), or
        None where they cannot run (then the caller's Python loop does)."""
        blocks = _TwinBlocks(self.members[:m], self.system.n_states)
        return blocks if blocks.available else None


class _TwinBlocks:
    """Benettin intervals of the runs (base first) in compiled code, when every run is an FMI 2.0
    co-simulation instance of one FMU; ``available`` is False otherwise and after a failed FMI
    call (the caller's Python loop then repeats that interval, with its error message or a
    re-instantiation)."""

    def __init__(self, runs, N: int):
        self.runs, self.N = runs, N
        self.loop = twin_loop()
        handles = [r._reinit_handles() for r in runs] if self.loop is not None else []
        self.available = bool(handles) and all(h is not None for h in handles) and len(
            {(h.functions, h.n_parameters, h.tolerance, h.vr.tobytes(), h.values[:h.n_parameters].tobytes())
             for h in handles}) == 1  # the state slots are written per run by the loop
        if not self.available:
            return
        h = handles[0]
        self.handles = handles
        self.fns = np.array(h.functions, dtype=np.uintp)
        self.comps = np.array([g.component for g in handles], dtype=np.uintp)
        self.vr, self.values, self.np_ = h.vr, h.values, h.n_parameters  # values: a copy already
        self.state_vr = np.ascontiguousarray(h.state_vr, dtype=np.uint32)
        self.fresh = all(g.fresh for g in handles)
        if any(g.fresh for g in handles) and not self.fresh:
            self.available = False  # mixed: let the Python loop initialise them
        self.work = np.zeros(len(runs) * N)

    def run(self, x, t, Q, t_base, dt, k0, k1, d0, logs):
        """Intervals k0 .. k1-1 from (x, t) with directions Q (N, k); writes logs[k0:k0+n]. Returns
        (n done, code: 0 ok / -1 non-finite / FMI status, x, t, Q); after an FMI failure
        ``available`` is False."""
        k = Q.shape[1]
        xs = np.ascontiguousarray(x, dtype=np.float64).copy()
        q = np.ascontiguousarray(Q.T, dtype=np.float64).copy()  # column j contiguous
        out = np.zeros((k1 - k0, k))
        tt = ctypes.c_double(t)
        done, which, run = ctypes.c_size_t(0), ctypes.c_int(0), ctypes.c_size_t(0)
        h = self.handles[0]
        code = self.loop(self.fns.ctypes.data, self.comps.ctypes.data, len(self.runs), 0 if h.tolerance is None else 1,
                         0.0 if h.tolerance is None else h.tolerance, self.vr.ctypes.data, self.values.ctypes.data,
                         self.np_, self.state_vr.ctypes.data, self.N, ctypes.byref(tt), t_base, dt, k0, k1, d0,
                         1 if self.fresh else 0, xs.ctypes.data, q.ctypes.data, out.ctypes.data,
                         self.work.ctypes.data, ctypes.byref(done), ctypes.byref(which), ctypes.byref(run))
        n = int(done.value)
        logs[k0:k0 + n] = out[:n]
        for i, r in enumerate(self.runs):  # a failed interval has already called into runs 0 .. run
            r._native_done(tt.value, n, touched=n > 0 or (code > 0 and i <= run.value))
        self.fresh = self.fresh and n == 0 and code == 0
        if code > 0:
            self.available = False  # the Python loop repeats the interval: its error, or a re-instantiation
        return n, int(code), xs, tt.value, q.T.copy()
