"""The class of a Lyapunov spectrum that carries an uncertainty: the uncertainty of each exponent
from the logarithms of Benettin's renormalisations, and the decision rule.

The uncertainty of an exponent (``uncertainty_parts``; every part in the units of the exponent, the
expanded uncertainty ``U`` is their sum):

- ``statistical``: batch means. The n renormalisation intervals are cut into B = n_blocks equal
  batches; b_j is the exponent of batch j alone, and the part is t · s_b / √B, with s_b the sample
  standard deviation of the b_j and t = t_{0.975, B−1} the Student coverage factor (95 %
  coverage for independent, normally distributed batch means; t = 2.262 for B = 10).
- ``window``: the running average's finite-window error, |λ̂ − λ̂_LS|, with λ̂ the running average
  (the estimate reported) and λ̂_LS the least-squares slope of the accumulated logarithms against
  time. On regular motion the accumulated logarithm is λ t plus a bounded term (the alignment of the
  tangent vectors, the phase of a cycle that the window does not end on), whose error in λ̂ is
  O(1/t) and in the slope O(1/t²): their difference is the running average's error.
- systematic parts given by the caller, each the difference of the estimates over a check window
  along the same base trajectory (``pysweep.timedomain.lyapunov``: ``d0``, the twin separation against a ten
  times smaller one; ``tolerance``, the integration tolerance against a hundred times tighter one;
  ``floquet``, the difference-quotient error of shooting's multipliers).

Each systematic part is added in full (a bound, not a standard deviation), so U is conservative.
Measured coverage (``tests/timedomain/test_lyapunov_uncertainty.py`` and the helper's report): on regular
motion (Van der Pol, periodic and quasi-periodic points of the HIM-HAS-NVAI) the error is at most
0.6 U; on chaotic segments about 95 % of the errors are within U.

The decision rule (``decide``): an exponent λ ± U may lie in the regions λ < −tol, |λ| ≤ tol and
λ > tol that its interval [λ − U, λ + U] reaches (an interval that touches a threshold reaches both
sides). The class of every combination of regions is taken by the point rule
(``pysweep.timedomain.lyapunov.classify``); one class is the class, several give
"undecided (A or B)" (or "undecided (A, B or C)"), the classes in ``CLASS_ORDER``. A class is never
decided by an estimate whose uncertainty covers a threshold.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

COVERAGE = 0.95
CLASS_ORDER = ("equilibrium", "periodic", "quasi-periodic", "chaotic", "hyperchaotic")
UNDECIDED = "undecided"


def coverage_factor(n_batches: int) -> float:
    """Student's t_{(1+COVERAGE)/2, B−1} for B batch means (inf for fewer than 2 batches)."""
    if n_batches < 2:
        return math.inf
    from scipy.special import stdtrit

    return float(stdtrit(n_batches - 1, 0.5 + COVERAGE / 2))


def batch_means(logs: np.ndarray, dt: float, n_blocks: int) -> np.ndarray:
    """(B, k): the exponents of B = min(n_blocks, n) equal consecutive batches of the intervals."""
    n = len(logs)
    nb = min(int(n_blocks), n)
    edges = np.linspace(0, n, nb + 1).astype(int)
    return np.array([logs[a:b].sum(axis=0) / ((b - a) * dt) for a, b in zip(edges[:-1], edges[1:])])


def statistical_part(blocks: np.ndarray) -> np.ndarray:
    """(k,): t · s_b / √B of the batch means ``blocks`` (B, k); inf with fewer than 2 batches."""
    B = len(blocks)
    if B < 2:
        return np.full(blocks.shape[1], np.inf)
    return coverage_factor(B) * np.std(blocks, axis=0, ddof=1) / math.sqrt(B)


def window_part(logs: np.ndarray, dt: float) -> np.ndarray:
    """(k,): |running average − least-squares slope| of the accumulated logarithms (from 0 at t = 0)."""
    n = len(logs)
    cum = np.vstack([np.zeros(logs.shape[1]), np.cumsum(logs, axis=0)])
    t = dt * np.arange(n + 1)
    tc = t - t.mean()
    slope = (tc[:, None] * (cum - cum.mean(axis=0))).sum(axis=0) / float((tc**2).sum())
    return np.abs(cum[-1] / (n * dt) - slope)


def _regions(lam: float, u: float, tol: float) -> tuple:
    """The regions (-1: λ < −tol, 0: |λ| ≤ tol, +1: λ > tol) that [lam − u, lam + u] reaches (all
    three for a non-finite estimate)."""
    if not math.isfinite(lam):
        return (-1, 0, 1)
    lo, hi = lam - u, lam + u
    out = []
    if lo < -tol or (u > 0 and lo <= -tol):
        out.append(-1)
    if lo <= tol and hi >= -tol:
        out.append(0)
    if hi > tol or (u > 0 and hi >= tol):
        out.append(1)
    return tuple(out)


def _class_of(regions, *, hyperchaos: bool) -> str:
    n_pos = sum(1 for r in regions if r > 0)
    if n_pos >= 2:
        return "hyperchaotic" if hyperchaos else "chaotic"
    if n_pos == 1:
        return "chaotic"
    return "quasi-periodic" if any(r == 0 for r in regions) else "periodic"


def possible_classes(state_exponents, uncertainty, tol: float, *, autonomous: bool = False,
                     hyperchaos: bool = True) -> tuple:
    """The classes (in ``CLASS_ORDER``) that the exponents λ_i ± U_i allow under the point rule
    (module docstring). For an autonomous system the exponent whose estimate is nearest 0 is the
    flow direction (removed), unless every exponent may be < −tol (then "equilibrium" is possible).
    ``hyperchaos=False``: chaotic and hyperchaotic are one class ("chaotic")."""
    lam = np.asarray(state_exponents, float).reshape(-1)
    u = np.asarray(uncertainty, float).reshape(-1)
    u = np.where(np.isfinite(u), u, np.inf)
    regs = [_regions(float(a), float(b), tol) for a, b in zip(lam, u)]
    found = set()
    if autonomous:
        if all(-1 in r for r in regs):
            found.add("equilibrium")
        if not any(r != (-1,) for r in regs):
            return ("equilibrium",)
        regs.pop(int(np.argmin(np.abs(lam))))
    for combo in itertools.product(*regs):
        found.add(_class_of(combo, hyperchaos=hyperchaos))
    return tuple(c for c in CLASS_ORDER if c in found)


def undecided_name(classes) -> str:
    """"undecided (A or B)", "undecided (A, B or C)" for two or more classes; the class for one."""
    classes = [c for c in CLASS_ORDER if c in set(classes)]
    if len(classes) == 1:
        return classes[0]
    return f"{UNDECIDED} ({', '.join(classes[:-1])} or {classes[-1]})"


def decide(state_exponents, uncertainty, tol: float, *, autonomous: bool = False, hyperchaos: bool = True) -> str:
    """The class of λ ± U (``possible_classes``): one class, or "undecided (A or B)"."""
    return undecided_name(possible_classes(state_exponents, uncertainty, tol, autonomous=autonomous,
                                           hyperchaos=hyperchaos))


def is_undecided(name) -> bool:
    """A class undecided between two or more (``undecided_name``)."""
    return str(name).startswith(UNDECIDED)


def undecided_between(name) -> tuple:
    """The classes an undecided class names ("undecided (quasi-periodic or chaotic)" ->
    ("quasi-periodic", "chaotic")); (name,) for a decided class."""
    text = str(name)
    if not is_undecided(text):
        return (text,)
    inner = text[text.find("(") + 1 : text.rfind(")")] if "(" in text else ""
    parts = [p.strip() for chunk in inner.split(" or ") for p in chunk.split(",")]
    return tuple(p for p in parts if p)
