"""The verdict rules (pysweep.app.report.verdict): ties (never a pass), missing values, one-sided values
beyond the range, both directions, class statements with an undecided class. The oracle is the rule
text itself: each case is worked out by hand from the intervals."""
import math

import pytest

from pysweep.app.report.verdict import (
    OUTCOMES,
    RULES,
    Value,
    all_of,
    boolean,
    class_verdict,
    qualitative,
    undecided_between,
    verdict,
)


def jump(x, step=10.0):
    return Value.of(x, step, beyond=500.0)  # a jump at a grid midpoint; None = not found in F <= 500


def test_intervals_of_each_kind():
    assert (jump(205).lo, jump(205).hi) == (200.0, 210.0)
    onset = Value.of(200.0, 50.0, kind="upper")
    assert (onset.lo, onset.hi) == (150.0, 200.0)
    beyond = jump(None)
    assert beyond.lo == 500.0 and math.isinf(beyond.hi) and not beyond.missing
    assert Value.of(None).missing and Value.of(float("nan")).missing
    gap = jump(455).minus(jump(245))
    assert (gap.lo, gap.hi) == (200.0, 220.0)
    assert jump(None).minus(jump(245)).lo == 250.0


def test_strict_increase_with_a_tie_is_not_resolved():
    """Fig. 8 on the quick grid: first jumps 205, 205, 375 — the first pair shares a grid step."""
    v = verdict([jump(205), jump(205), jump(375)], relation="increasing", labels=["a", "b", "c"])
    assert v.outcome == "tie" and not v.holds and "a and b" in v.reason


def test_a_tie_is_never_a_pass():
    """Fig. 7's "at lower or equal F": the same grid onset in both directions cannot be ordered, so
    it is reported as a tie, not accepted; a refined bracket that still overlaps is a tie too."""
    f, b = Value.of(200.0, 50.0, kind="upper"), Value.of(200.0, 50.0, kind="upper")
    assert verdict([f, b], relation="at most").outcome == "tie"
    refined = Value(194.0, 194.4, "194.4")
    assert verdict([refined, refined], relation="at most").outcome == "tie"
    assert verdict([refined, Value(193.2, 193.6, "193.6")], relation="at most").outcome == "yes"


def test_one_step_apart_is_ordered():
    # [200, 210] and [210, 220] touch: the true values cannot be in the wrong order
    assert verdict([jump(205), jump(215)], relation="increasing").outcome == "yes"
    assert verdict([jump(215), jump(205)], relation="decreasing").outcome == "yes"
    assert verdict([jump(215), jump(205)], relation="increasing").outcome == "no"


def test_both_directions_and_a_real_difference():
    up = [jump(100), jump(200), jump(300)]
    assert verdict(up, relation="increasing").outcome == "yes"
    assert verdict(up, relation="decreasing").outcome == "no"
    assert verdict(up[::-1], relation="decreasing").outcome == "yes"
    v = verdict([jump(100), jump(300), jump(200)], relation="increasing", labels=["a", "b", "c"])
    assert v.outcome == "no" and "b → c" in v.reason


def test_a_jump_beyond_the_range_is_a_one_sided_value():
    """Fig. 8: second jumps 405, 385, none in F <= 500: the last is later, not earlier — 'decreases'
    fails for a real reason, not for a missing value."""
    second = [jump(405), jump(385), jump(None)]
    assert verdict(second, relation="decreasing").outcome == "no"
    assert verdict(second, relation="increasing").outcome == "no"  # 405 -> 385 is down
    assert verdict([jump(385), jump(None)], relation="increasing").outcome == "yes"
    # beyond 500 vs a value whose interval reaches past 500 is a tie
    assert verdict([jump(None), Value(495.0, 505.0, "500")], relation="decreasing").outcome == "tie"


def test_missing_value_is_missing_not_no():
    v = verdict([jump(205), Value.of(None), jump(375)], relation="increasing", labels=["a", "b", "c"])
    assert v.outcome == "missing" and "b" in v.reason and not v.holds
    assert verdict([Value(), Value()], relation="equal").outcome == "missing"


def test_at_most_pairs_and_largest_and_equal():
    f, b = Value.of(300.0, 50.0, kind="upper"), Value.of(250.0, 50.0, kind="upper")
    assert verdict([f, b], relation="at most").outcome == "yes"  # backward earlier: ordered
    assert verdict([f, f], relation="at most").outcome == "tie"  # equal on the grid: not decided
    assert verdict([b, f], relation="at most").outcome == "no"  # backward later
    safe_fwd = Value.of(None, 50.0, kind="upper", beyond=500.0)
    assert verdict([safe_fwd, b], relation="at most").outcome == "yes"
    assert verdict([b, safe_fwd], relation="at most").outcome == "no"
    v = verdict([55.0, 5.0, 10.0], relation="largest", labels=["krnl2 = 1.9e-08", "a", "b"])
    assert v.outcome == "yes" and v.reason.startswith("krnl2 = 1.9e-08 has the largest value")
    assert verdict([55.0, 55.0, 10.0], relation="largest").outcome == "tie"
    assert verdict([10.0, 55.0, 5.0], relation="largest").outcome == "no"
    assert verdict([Value.of(218.0, 2.5), Value.of(220.0, 10.0, kind="upper")], relation="equal").outcome == "yes"
    assert verdict([Value.of(150.0, 2.5), Value.of(220.0, 10.0, kind="upper")], relation="equal").outcome == "no"


def test_boolean_and_bad_relation_and_rules_text():
    assert boolean(True, "r").holds and boolean(False, "r").outcome == "no"
    with pytest.raises(ValueError, match="relation"):
        verdict([1.0, 2.0], relation="bigger")
    for word in ("tie", "missing", "undecided", "qualitative", "beyond the range", "refinement"):
        assert word in RULES
    assert set(OUTCOMES) == {"yes", "no", "tie", "undecided", "qualitative", "missing"}


def test_class_statements_test_the_stated_class():
    """Fig. 4 "loses stability through quasi-periodic motion": chaotic is not a pass, an undecided
    class naming quasi-periodic is undecided, one that does not name it is no."""
    assert class_verdict("quasi-periodic", "quasi-periodic").holds
    assert class_verdict("chaotic", "quasi-periodic").outcome == "no"
    assert class_verdict("hyperchaotic", "chaotic").outcome == "yes"
    undecided = "undecided (quasi-periodic or chaotic)"
    assert undecided_between(undecided) == ("quasi-periodic", "chaotic")
    assert class_verdict(undecided, "quasi-periodic").outcome == "undecided"
    assert class_verdict(undecided, "periodic").outcome == "no"  # "periodic" is inside "quasi-periodic": by name
    assert undecided_between("chaotic") == ()
    # a decided class whose estimate λ1 ± U reaches a threshold was not decided by the rule (issue 22:
    # λ1 = 0.0025 ± 0.0014 against tol 2e-3 was called chaotic): undecided, whichever way the class fell
    assert class_verdict("chaotic", "quasi-periodic", estimate=(0.0025, 0.0014, 2e-3)).outcome == "undecided"
    assert class_verdict("quasi-periodic", "quasi-periodic", estimate=(0.0015, 0.0014, 2e-3)).outcome == "undecided"
    assert class_verdict("quasi-periodic", "periodic", estimate=(-0.0019, 0.0005, 2e-3)).outcome == "undecided"
    assert class_verdict("chaotic", "quasi-periodic", estimate=(0.02, 0.001, 2e-3)).outcome == "no"
    assert class_verdict("quasi-periodic", "quasi-periodic", estimate=(-1e-4, 1e-4, 2e-3)).outcome == "yes"
    # undecided between classes that are all the stated one (chaotic or hyperchaotic): a pass
    assert class_verdict("undecided (chaotic or hyperchaotic)", "chaotic").outcome == "yes"
    assert undecided_between("undecided (periodic, quasi-periodic or chaotic)") == ("periodic", "quasi-periodic",
                                                                                    "chaotic")


def test_all_of_and_qualitative():
    yes, no, und = boolean(True, "a"), boolean(False, "b"), class_verdict("undecided (quasi-periodic or chaotic)",
                                                                            "chaotic")
    assert all_of([yes, yes]).outcome == "yes" and all_of([yes, und]).outcome == "undecided"
    assert all_of([und, no]).outcome == "no" and "a; b" in all_of([yes, no]).reason
    q = qualitative("seen in Fig. 6")
    assert q.outcome == "qualitative" and not q.holds
