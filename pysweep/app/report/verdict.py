"""Verdicts on the paper's statements: the rules, stated once (``RULES``), applied by one function
(``verdict``) to every comparison the report makes.

A computed quantity is located only to its grid, so it is an *interval* (``Value``): a jump found
between grid points F_i and F_i+1 lies in [F_i, F_i+1]; an onset first seen at grid point F_k lies
in [F_k − ΔF, F_k]; a second jump not found on a sweep that ends at F_max lies in (F_max, ∞)
("beyond the range", a one-sided value); a quantity that could not be computed is *missing*.
Two intervals are *ordered* when they do not overlap (touching counts as ordered: the true values
cannot be in the wrong order), else *tied* (this grid cannot order them).

A value located by refinement (``pysweep.charts.refine``) is the interval of its final bracket.

Outcomes: "yes" (reproduced), "no" (a real difference: some pair is ordered against the
statement), "tie" (not resolved: no pair against, but the statement needs an order the values
cannot give; refinement or a finer grid decides), "undecided" (a class the statement needs is
undecided between two classes, e.g. quasi-periodic or chaotic: neither a pass nor a fail),
"qualitative" (judged by eye from a figure, not by a rule), "missing" (a value the statement
needs is missing). Only "yes" is a pass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pysweep.timedomain import classes

RULES = """\
- Every computed quantity is an interval set by its grid: a jump found between grid points F_i and
  F_i+1 lies in [F_i, F_i+1]; an onset first seen at grid point F_k lies in [F_k − ΔF, F_k]; a jump not
  found on a sweep that ends at F_max lies in (F_max, ∞) ("beyond the range"); a quantity that
  could not be computed is missing.
- Two values are ordered when their intervals do not overlap, otherwise tied (the grid cannot tell
  them apart).
- A jump, periodicity change or onset is first located by refinement (bisection with state hand-off,
  `pysweep.charts.refine`) to a bracket of ΔF ≤ 0.5 (or the grid step/16); its interval is that bracket.
- An order statement ("increases", "delays", "widens", "narrows", "is largest at", "lower or equal")
  needs every pair ordered the stated way; an agreement statement ("predicts", "matches") needs every
  pair tied (overlapping).
- A class statement ("is quasi-periodic") tests the class the paper states, not a wider one
  ("not periodic"). A class is decided only where no Lyapunov exponent's calibrated uncertainty
  (95 % batch means plus the window, twin-separation and tolerance parts) covers a class threshold;
  otherwise the averaging is lengthened up to its budget, and a class still undecided is
  "undecided (A or B)". Undecided cells of a chart count as unsafe where both classes are
  (quasi-periodic or chaotic); the others are counted apart, and the unsafe area and onset are then
  ranges (decided unsafe, decided unsafe + undecided).
- **yes**: the statement holds under these rules; the only pass. **no**: some pair is ordered against
  the statement, or a class is another (a real difference, not a grid effect). **tie**: nothing is
  against the statement, but some pair cannot be ordered even after refinement: not a pass.
  **undecided**: a class the statement needs is undecided (e.g. quasi-periodic or chaotic): not a
  pass and not a fail. **qualitative**: judged from a figure, by eye, not by a rule. **missing**: a
  value the statement needs could not be computed.
"""

OUTCOMES = ("yes", "no", "tie", "undecided", "qualitative", "missing")


@dataclass(frozen=True)
class Value:
    """A computed quantity as an interval [lo, hi] (lo == hi: exact; hi = inf: beyond the range);
    ``missing`` if it could not be computed. ``text`` is how the report prints it."""

    lo: float = math.nan
    hi: float = math.nan
    text: str = "–"

    @property
    def missing(self) -> bool:
        return math.isnan(self.lo) or math.isnan(self.hi)

    @classmethod
    def of(cls, x, resolution: float = 0.0, *, kind: str = "centred", beyond: float | None = None) -> Value:
        """A value located to a grid of step ``resolution``: ``kind`` "centred" (a jump at the
        midpoint x of a grid step: [x − Δ/2, x + Δ/2]), "upper" (an onset at the first unsafe grid
        point x: [x − Δ, x]) or "exact". ``x`` None/NaN: missing, or with ``beyond`` the end of the
        swept range, the one-sided value (beyond, ∞)."""
        if x is None or (isinstance(x, float) and math.isnan(x)):
            if beyond is not None:
                return cls(float(beyond), math.inf, f"> {beyond:g} (not in the range)")
            return cls()
        x, r = float(x), float(resolution)
        lo, hi = {"centred": (x - r / 2, x + r / 2), "upper": (x - r, x), "exact": (x, x)}[kind]
        return cls(lo, hi, f"{x:.4g}")

    def minus(self, other: Value) -> Value:
        """The interval of self − other (a gap between two jumps)."""
        if self.missing or other.missing:
            return Value()
        lo, hi = self.lo - other.hi, self.hi - other.lo
        text = f"> {lo:.4g}" if math.isinf(hi) else f"{(self.lo + self.hi - other.lo - other.hi) / 2:.4g}"
        return Value(lo, hi, text)


@dataclass(frozen=True)
class Verdict:
    """The outcome of one statement: ``outcome`` in OUTCOMES, ``reason`` one sentence naming
    the values that decided it. ``holds`` is True only for "yes"."""

    outcome: str
    reason: str

    @property
    def holds(self) -> bool:
        return self.outcome == "yes"


def _as_value(v) -> Value:
    return v if isinstance(v, Value) else Value.of(v, kind="exact")


def _order(a: Value, b: Value) -> int:
    """+1 if b is certainly above a, −1 certainly below, 0 tied (intervals overlap or both exact and equal)."""
    if b.lo >= a.hi and (b.lo + b.hi) > (a.lo + a.hi):
        return 1
    if b.hi <= a.lo and (b.lo + b.hi) < (a.lo + a.hi):
        return -1
    return 0


def _named(pairs, joiner: str, total: int, suffix: str = "") -> str:
    """The deciding pairs, at most four named, with their count."""
    text = "; ".join(f"{a} {joiner} {b}{suffix}" for a, b in pairs[:4])
    return text + (f"; … ({len(pairs)} of {total} pairs)" if len(pairs) > 4 else "")


def verdict(values, *, relation: str, labels=None) -> Verdict:
    """verdict(values, *, relation, labels=None) -> Verdict

    The one function that applies ``RULES``. ``values``: Values (or plain numbers: exact) in the
    statement's order; ``labels``: what each is (e.g. "krnl2 = 1.3e-08"). ``relation``:
    "increasing" / "decreasing" (consecutive pairs), "at most" / "equal" (pairs (a, b): b ≤ a, b
    and a tied), "largest" (the value listed first is above every other one). A tied pair is never
    a pass (outcome "tie"), except in "equal", whose statement it is."""
    vals = [_as_value(v) for v in values]
    labels = list(labels) if labels is not None else [f"#{i + 1}" for i in range(len(vals))]
    shown = ", ".join(f"{lab}: {v.text}" for lab, v in zip(labels[:6], vals[:6]))
    if len(vals) > 6:  # long lists (one value per chart column): the deciding pairs are named below
        shown += f", … ({len(vals)} values)"
    missing = [lab for lab, v in zip(labels, vals) if v.missing]
    if missing:
        return Verdict("missing", f"no value for {', '.join(missing)} ({shown})")
    if relation in ("increasing", "decreasing"):
        want = 1 if relation == "increasing" else -1
        pairs = [(labels[i], labels[i + 1], _order(vals[i], vals[i + 1])) for i in range(len(vals) - 1)]
    elif relation in ("at most", "equal"):
        want = -1 if relation == "at most" else 0
        pairs = [(labels[i], labels[i + 1], _order(vals[i], vals[i + 1])) for i in range(0, len(vals) - 1, 2)]
    elif relation == "largest":
        want = -1  # every other value certainly below the first
        pairs = [(labels[0], labels[i], _order(vals[0], vals[i])) for i in range(1, len(vals))]
    else:
        raise ValueError(f"relation {relation!r} is not increasing, decreasing, at most, equal or largest")
    if want == 0:  # agreement: tied (overlapping) is the statement
        against = [(a, b) for a, b, o in pairs if o != 0]
        if against:
            return Verdict("no", "differ by more than their resolution: "
                           + _named(against, "vs", len(pairs)) + f" ({shown})")
        return Verdict("yes", f"agree within their resolution ({shown})")
    against = [(a, b) for a, b, o in pairs if o == -want]
    ties = [(a, b) for a, b, o in pairs if o == 0]
    if against:
        return Verdict("no", "ordered against the statement beyond their resolution: "
                       + _named(against, "→", len(pairs)) + f" ({shown})")
    if ties:
        return Verdict("tie", "not resolved: " + _named(ties, "and", len(pairs), " overlap") + f" ({shown})")
    phrase = {"increasing": "increasing as stated", "decreasing": "decreasing as stated",
              "at most": "each second value at most its first, as stated",
              "largest": f"{labels[0]} has the largest value, as stated"}
    return Verdict("yes", phrase[relation] + f" ({shown})")


def boolean(condition: bool, reason: str) -> Verdict:
    """A yes/no statement that is not a comparison of grid values (an existence, a count)."""
    return Verdict("yes" if condition else "no", reason)


def is_undecided(name) -> bool:
    """A class undecided between two or more (e.g. "undecided (quasi-periodic or chaotic)")."""
    return classes.is_undecided(name)


def undecided_between(name) -> tuple:
    """The classes an undecided class names: "undecided (quasi-periodic or chaotic)" ->
    ("quasi-periodic", "chaotic"); () for any other class."""
    return classes.undecided_between(name) if is_undecided(name) else ()


def class_verdict(observed, wanted: str, reason: str = "", *, estimate=None) -> Verdict:
    """The statement "the motion is ``wanted``" against the ``observed`` class: "yes" if equal,
    "undecided" if the observed class is undecided between classes that include ``wanted``, else
    "no" (hyperchaotic counts as chaotic). The class is the spectrum's own: decided only where no
    exponent's calibrated uncertainty covers a class threshold, else "undecided (A or B)" after the
    averaging budget (``pysweep.timedomain.classes``). ``estimate`` = (λ1, U, tol), if given, is
    quoted in the reason and checked: a decided class whose λ1 ± U covers a threshold (a class not
    decided by that rule, e.g. from an older results file) is "undecided"."""
    obs = str(observed)
    norm = {"hyperchaotic": "chaotic"}.get(obs, obs)
    text = f"{obs}" + (f"; {reason}" if reason else "")
    if estimate is not None and math.isfinite(float(estimate[0])):
        u = float(estimate[1])
        text += f"; λ1 = {float(estimate[0]):.3g}" + (f" ± {u:.2g}" if math.isfinite(u) else "")
    covered = "" if is_undecided(obs) else covers_threshold(estimate)
    if covered:
        return Verdict("undecided", text + f", which covers the threshold {covered}: the class is not decided")
    if norm == wanted:
        return Verdict("yes", text)
    if is_undecided(obs):
        between = {{"hyperchaotic": "chaotic"}.get(c, c) for c in undecided_between(obs)}
        if between == {wanted}:
            return Verdict("yes", text)
        if wanted in between:
            return Verdict("undecided", text + ": the class is not decided at the averaging budget")
    return Verdict("no", text)


def covers_threshold(estimate) -> str:
    """"+tol"/"−tol" if the estimate (λ1, U, tol) reaches that threshold (|λ1 ∓ tol| ≤ U), else ""."""
    if estimate is None:
        return ""
    lam, u, tol = (float(x) for x in estimate)
    if not (math.isfinite(lam) and math.isfinite(u)):
        return ""
    if abs(lam - tol) <= u:
        return f"+{tol:g}"
    if abs(lam + tol) <= u:
        return f"−{tol:g}"
    return ""


def qualitative(reason: str) -> Verdict:
    """A statement judged from a figure by eye (the reason says what is seen): not decided by a rule."""
    return Verdict("qualitative", reason)


def all_of(verdicts, reason: str = "") -> Verdict:
    """Several verdicts that must all hold: the first of no, missing, undecided, tie in that order
    decides, else yes; the reasons are joined."""
    verdicts = list(verdicts)
    text = "; ".join(v.reason for v in verdicts) + (f"; {reason}" if reason else "")
    for outcome in ("no", "missing", "undecided", "tie", "qualitative"):
        if any(v.outcome == outcome for v in verdicts):
            return Verdict(outcome, text)
    return Verdict("yes", text)
