"""Jump detection: the rule on constructed data, and on the NVAI forward sweep at Omega = 1.6903."""
import numpy as np
import pytest

from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.jumps import detect_jumps, sweep_jumps
from pysweep.timedomain.sweep import sweep


def test_rule_on_constructed_branches():
    F = np.arange(0, 100.0, 2.0)
    A = np.where(F < 41, 0.5 * F, 100 + 0.1 * F)  # jump up between 40 and 42
    A = np.where(F > 79, 300 + 0.1 * F, A)  # second jump between 78 and 80
    per = np.where((F > 50) & (F < 70), 0, 1)
    r = detect_jumps(F, A, per)
    assert r.first == 41.0 and r.second == 79.0
    kinds = [(j.kind, j.location) for j in r.jumps]
    assert ("periodicity-lost", 51.0) in kinds and ("periodicity-regained", 69.0) in kinds
    # a steep but smooth branch is not a jump
    assert detect_jumps(F, np.exp(F / 10)).first is None
    # the threshold is configurable
    assert detect_jumps(F, A, rel_jump=0.9).first is None
    with pytest.raises(InputError):
        detect_jumps(F, A[:-1])


def test_nvai_forward_sweep_jumps(fmus):
    """Forward sweep from rest, Omega = 1.6903, F in [0, 500] step 10: the amplitude of xa jumps
    up twice (periodic -> quasi-periodic near F ~ 210, back to a high periodic branch near 410)."""
    s = FMUSystem(fmus["nondimensional"])
    r = sweep(s, np.linspace(0, 500, 51), omega=1.6903, n_transient=300, n_periods=30)
    j = sweep_jumps(r)
    print(j.summary())
    assert j.first is not None and 190 < j.first < 240
    assert j.second is not None and 380 < j.second < 440
    lost = [e.location for e in j.jumps if e.kind == "periodicity-lost"]
    assert lost and 190 < lost[0] < 240
    s.close()


def test_proportional_growth_on_a_coarse_grid_is_not_a_jump():
    """A coarse grid (step 50) over a branch growing in proportion to F from 0 (each step +100%,
    +50%, ... of the amplitude) and then flat, with one true jump at 1475: the step must stand out
    from the local trend; against the whole sweep's median step (flat: 5) the growth from F = 0
    looked like four jumps (Fig. 5 grid)."""
    F = np.arange(0, 2001, 50.0)
    A = np.where(F <= 200, 2 * F, 400 + 0.1 * (F - 200))
    A = np.where(F >= 1500, A + 600, A)
    r = detect_jumps(F, A)
    assert [(j.kind, j.location) for j in r.jumps] == [("up", 1475.0)]
    assert r.first == 1475.0 and r.second is None
    # the old rule (whole-sweep median; here: window covering all steps on a side is not it, but a
    # trend of 0 reproduces "no trend") flags the growth
    assert detect_jumps(F, A, trend_factor=0.0).first == 25.0
    assert detect_jumps(F, A, window=1).first == 1475.0
    with pytest.raises(InputError, match="window"):
        detect_jumps(F, A, window=0)
