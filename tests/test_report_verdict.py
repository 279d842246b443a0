"""The verdict rules (pysweep.report.verdict): ties, missing values, one-sided values beyond the
range, strict and non-strict statements, both directions. The oracle is the rule text itself:
each case is worked out by hand from the intervals."""
import math

import pytest

from pysweep.report.verdict import RULES, Value, boolean, verdict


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


def test_non_strict_accepts_the_tie():
    v = verdict([jump(205), jump(205), jump(375)], relation="increasing", strict=False)
    assert v.outcome == "yes" and v.holds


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
    assert verdict([f, b], relation="at most", strict=False).outcome == "yes"  # backward earlier: ordered
    assert verdict([f, f], relation="at most", strict=False).outcome == "yes"  # equal: accepted
    assert verdict([b, f], relation="at most", strict=False).outcome == "no"  # backward later
    safe_fwd = Value.of(None, 50.0, kind="upper", beyond=500.0)
    assert verdict([safe_fwd, b], relation="at most", strict=False).outcome == "yes"
    assert verdict([b, safe_fwd], relation="at most", strict=False).outcome == "no"
    assert verdict([55.0, 5.0, 10.0], relation="largest").outcome == "yes"
    assert verdict([55.0, 55.0, 10.0], relation="largest").outcome == "tie"
    assert verdict([10.0, 55.0, 5.0], relation="largest").outcome == "no"
    assert verdict([Value.of(218.0, 2.5), Value.of(220.0, 10.0, kind="upper")], relation="equal").outcome == "yes"
    assert verdict([Value.of(150.0, 2.5), Value.of(220.0, 10.0, kind="upper")], relation="equal").outcome == "no"


def test_boolean_and_bad_relation_and_rules_text():
    assert boolean(True, "r").holds and boolean(False, "r").outcome == "no"
    with pytest.raises(ValueError, match="relation"):
        verdict([1.0, 2.0], relation="bigger")
    for word in ("tie", "missing", "strict", "beyond the range"):
        assert word in RULES
