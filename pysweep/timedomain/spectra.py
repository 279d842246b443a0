"""How a sweep point's Lyapunov spectrum is computed: one strategy, chosen once per sweep from its
``lyapunov`` setting (``SpectrumMethod.from_setting``) and used alike by the point in the sweep's
own process and by a worker process computing it later (``point_spectrum`` of a ``SpectrumTask``).

Methods (``LYAPUNOV_METHODS``):

- ``"twin"``: twin runs at every point (``pysweep.timedomain.lyapunov.lyapunov_spectrum``), the reference;
- ``"floquet"``: the exact Floquet exponents where shooting verified a stable periodic orbit
  (``pysweep.timedomain.lyapunov.floquet_spectrum``), twin runs elsewhere;
- ``"variational"``: as "floquet", and elsewhere the variational equations, averaged longer while
  the class is undecided (``pysweep.timedomain.variational.sweep_spectrum``), twin runs where the motion
  changed while it was averaged. ``hyperchaos=False`` counts chaotic and hyperchaotic as one class
  (a chart's), so that λ₂ need not be decided.

Every method's class is decided by the calibrated uncertainty of its exponents, or is
"undecided (A or B)" after the averaging budget (``max_periods``; ``pysweep.timedomain.lyapunov``).

The Floquet exponents need the point's orbit, known only where the sweep ran the point
(``SpectrumMethod.floquet``); the rest (``SpectrumMethod.spectrum``) starts from the point's
transient state and depends on nothing else, so it can run anywhere.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysweep.errors import InputError, PysweepError
from pysweep.fmi.system import SystemSpec
from pysweep.timedomain.lyapunov import TwinRuns, floquet_spectrum, lyapunov_spectrum
from pysweep.timedomain.variational import check_hyperchaos, sweep_spectrum

LYAPUNOV_METHODS = ("floquet", "twin", "variational")


def spectrum_method(result) -> str:
    """Which method gave a spectrum: "floquet", "variational" or "twin" (the record per point)."""
    method = result.settings.get("method") if result.settings else None
    return method if method in ("floquet", "variational") else "twin"


@dataclass(frozen=True)
class SpectrumMethod:
    """The spectrum of a sweep point (module docstring): ``name`` one of ``LYAPUNOV_METHODS``,
    ``keywords`` the ``lyapunov_spectrum`` keywords as (name, value) pairs (n_periods, max_periods,
    dt, d0, tol, n_blocks, n_exponents), ``hyperchaos`` whether chaotic and hyperchaotic are told
    apart."""

    name: str = "twin"
    keywords: tuple = ()
    hyperchaos: bool = True

    @classmethod
    def from_setting(cls, lyapunov: dict | None) -> SpectrumMethod | None:
        """The method of a sweep's ``lyapunov`` setting (None: no spectra), or one InputError naming
        the bad method or ``hyperchaos`` value."""
        if lyapunov is None:
            return None
        keywords = dict(lyapunov)
        name = keywords.pop("method", "twin")
        hyperchaos = check_hyperchaos(keywords.pop("hyperchaos", True))
        if name not in LYAPUNOV_METHODS:
            raise InputError(f"lyapunov method {name!r} is not one of {', '.join(LYAPUNOV_METHODS)}",
                             value=name, rule=" | ".join(LYAPUNOV_METHODS), fix="lyapunov={'method': 'floquet'}")
        return cls(name, tuple(keywords.items()), hyperchaos)

    @property
    def kw(self) -> dict:
        return dict(self.keywords)

    @property
    def n_exponents(self) -> int | None:
        return self.kw.get("n_exponents")

    def floquet(self, orbit):
        """The orbit's exact Floquet exponents if this method takes them there (a stable orbit
        verified by shooting, methods "floquet" and "variational"), else None."""
        if self.name in ("floquet", "variational") and orbit is not None and orbit.stable:
            kw = self.kw
            return floquet_spectrum(orbit, n_exponents=kw.get("n_exponents"), tol=kw.get("tol"),
                                    hyperchaos=self.hyperchaos)
        return None

    def spectrum(self, twins: TwinRuns, *, state, omega: float | None, period: float | None):
        """The spectrum from the point's transient ``state`` (no transient of its own) on ``twins``;
        ``omega`` for a forced system, ``period`` for an autonomous one."""
        if self.name == "variational":
            return sweep_spectrum(twins, state=state, omega=omega, period=period,
                                  kw={**self.kw, "hyperchaos": self.hyperchaos})
        return lyapunov_spectrum(twins, state=state, n_transient=0, omega=omega, period=period,
                                 hyperchaos=self.hyperchaos, **self.kw)


@dataclass(frozen=True)
class SpectrumTask:
    """A sweep point's spectrum as a work item for another process: the ``system`` to rebuild, the
    point's transient ``state``, its ``omega`` or ``period``, the ``method`` and the point's
    ``key`` (direction, index) in the sweeps."""

    system: SystemSpec
    state: tuple
    omega: float | None
    period: float | None
    method: SpectrumMethod
    key: tuple = ()


@dataclass(frozen=True)
class PointSpectrum:
    """What a ``SpectrumTask`` gives back: the exponents, spread and uncertainty (NaN when it
    failed), the class ("failed" when it could not run; "undecided (A or B)" after the averaging
    budget), the message and the method that gave it ("" if none did)."""

    exponents: np.ndarray
    spread: np.ndarray
    classification: str
    message: str
    method: str
    uncertainty: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.classification != "failed"

    @property
    def status(self) -> int:
        return 0 if self.success else -1

    @classmethod
    def of(cls, result) -> PointSpectrum:
        u = result.uncertainty if result.uncertainty is not None else np.full(len(result.exponents), np.nan)
        return cls(result.exponents, result.spread, result.classification, result.message, spectrum_method(result), u)


_WORKER_TWINS: dict = {}  # this process's TwinRuns per worker system and twin count


def point_spectrum(task: SpectrumTask) -> PointSpectrum:
    """The spectrum of one sweep point (module-level: it is sent to worker processes), exactly as the
    sweep computes it inline (``SpectrumMethod.spectrum`` with the point's parameters). A failure
    (e.g. the FMU file changed) comes back as data: NaN exponents and the class "failed"."""
    n_twins = task.method.n_exponents
    try:
        system = task.system.open()
        key = (id(system), n_twins)
        twins = _WORKER_TWINS.get(key)
        if twins is None:
            twins = _WORKER_TWINS[key] = TwinRuns(system, n_twins=n_twins)
        res = task.method.spectrum(twins, state=np.asarray(task.state), omega=task.omega, period=task.period)
    except PysweepError as exc:
        m = (n_twins or len(task.system.states)) + (0 if task.period else 1)
        return PointSpectrum(np.full(m, np.nan), np.full(m, np.nan), "failed", str(exc).splitlines()[0], "",
                             np.full(m, np.nan))
    return PointSpectrum.of(res)
