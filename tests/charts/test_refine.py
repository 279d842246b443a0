"""Jumps, periodicity changes and onsets located by refinement (pysweep.charts.refine).

Oracles: a constructed branch with hysteresis whose jump points are known exactly (the bisection
logic), and independent fine-grid sweeps of the FMU from rest (the issue's example: Ω = 1.64,
krnl2 = 2.7e-8, where the grid of step 10 sees one up jump and the model has two)."""
import numpy as np
import pytest

from pysweep.charts.lyapunov_chart import lyapunov_chart
from pysweep.charts.refine import Point, _bisect, default_tolerance, refine_chart_onset, refine_jumps, refine_transition
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.jumps import sweep_jumps
from pysweep.timedomain.sweep import sweep


class Branches:
    """A toy sweep with state hand-off: the state is the branch (0 low, 1 high); from the low branch the
    motion jumps up past F = 203.3 (a fold), from the high one it stays up; non-periodic in (203.3, 229.6)."""

    def __init__(self):
        self.n = 0

    def run(self, value, state):
        self.n += 1
        branch = 1 if (state[0] == 1 or value > 203.3) else 0
        periodic = not (203.3 < value < 229.6)
        return Point(value, 100.0 + 40 * branch + 0.01 * value, 1 if periodic else 0, np.array([branch]))


def changed(a, b):
    return (a.period > 0) != (b.period > 0) or abs(b.amplitude - a.amplitude) >= 0.2 * max(a.amplitude, b.amplitude)


def test_bisection_with_hand_off_finds_each_change_to_the_tolerance():
    toy = Branches()
    left, right = toy.run(200.0, [0]), toy.run(210.0, [0])
    out = _bisect(toy, left, right, changed, 0.5, [64], run=toy.run)
    assert len(out) == 1
    a, b = out[0]
    assert a.value < 203.3 < b.value and b.value - a.value <= 0.5
    assert toy.n == 2 + 5  # 10 / 2^5 = 0.3125 <= 0.5: five probes
    # two changes in one step (periodicity lost at 203.3 and regained at 229.6): both followed
    out = _bisect(toy, toy.run(200.0, [0]), toy.run(240.0, [0]), changed, 0.5, [64], run=toy.run)
    assert [(round(a.value, 2), round(b.value, 2)) for a, b in out] == [(203.12, 203.44), (229.38, 229.69)]
    # the budget bounds the probes; the bracket reached so far is returned
    toy.n = 0
    out = _bisect(toy, toy.run(200.0, [0]), toy.run(210.0, [0]), changed, 0.5, [2], run=toy.run)
    assert toy.n == 4 and out[0][1].value - out[0][0].value == 2.5


def test_default_tolerance():
    """The grid step / 16, capped by the caller (the application caps its F at 0.5)."""
    assert default_tolerance(10.0, 0.5) == 0.5 and default_tolerance(4.0, 0.5) == 0.25
    assert default_tolerance(-0.016) == 0.001 and default_tolerance(10.0) == 0.625


@pytest.fixture(scope="module")
def example(fmus):
    """The issue's example on the grid 0:600:61 and a fine-grid oracle (step 1, from rest)."""
    with FMUSystem(fmus["nondimensional"], parameters={"Omega": 1.64, "krnl2": 2.7e-8}) as system:
        coarse = sweep(system, np.linspace(0, 600, 61), omega=1.64)
        before = dict(system.parameters)
        refined = refine_jumps(system, coarse, tolerance_cap=0.5)
        assert system.parameters == before  # restored
        fine = sweep(system, np.linspace(0, 380, 381), omega=1.64)
    return coarse, refined, sweep_jumps(fine)


def test_coarse_grid_refined_jumps_match_a_fine_grid(example):
    coarse, refined, fine = example
    assert sweep_jumps(coarse).first == 375.0 and sweep_jumps(coarse).second is None  # the grid alone
    ups = [j for j in refined.jumps if j.kind == "up"]
    fine_ups = [j.location for j in fine.jumps if j.kind == "up"]
    print([(j.before, j.after) for j in ups], fine_ups)
    assert len(ups) == 2 and len(fine_ups) == 2
    for j, f in zip(ups, fine_ups):
        assert abs(j.location - f) <= 3 and j.refined and j.width <= 0.5
        assert j.grid_before <= j.location <= j.grid_after
    assert refined.first == ups[0].location and refined.second == ups[1].location
    lost = [j.location for j in refined.jumps if j.kind == "periodicity-lost"]
    fine_lost = [j.location for j in fine.jumps if j.kind == "periodicity-lost"]
    assert len(lost) == len(fine_lost) == 1 and abs(lost[0] - fine_lost[0]) <= 3
    assert refined.settings["probes"] > 0 and "refined to F" in refined.message


def test_onset_refined_and_confirmed_by_spectra(fmus):
    """Fig. 4 (Ω = 1.6903, forward): the first non-periodic point of the grid step 10 is 220; the
    refined onset agrees with the loss of periodicity on a fine grid (step 0.5) within 1."""
    lyap = {"n_periods": 200, "method": "variational"}
    with FMUSystem(fmus["nondimensional"], parameters={"Omega": 1.6903}) as system:
        r = sweep(system, np.linspace(0, 250, 26), omega=1.6903, n_periods=50, lyapunov=lyap)
        k = int(np.flatnonzero(r.lyapunov_class != "periodic")[0])
        t = refine_transition(system, r, k - 1, lyapunov=lyap, tolerance_cap=0.5)
        fine = sweep(system, np.linspace(200, 225, 51), omega=1.6903, n_periods=50,
                     initial_state=r.final_state[20])  # F = 200 reached on the grid from rest
        with pytest.raises(InputError, match="not between a periodic and an unsafe"):
            refine_transition(system, r, 0, lyapunov=lyap)
    lost = [j.location for j in sweep_jumps(fine).jumps if j.kind == "periodicity-lost"]
    print(t.as_dict(), lost)
    assert t.refined and t.classes[0] == "periodic" and t.classes[1] != "periodic"
    assert t.hi - t.lo <= 0.5 and r.values[k - 1] <= t.lo < t.hi <= r.values[k]
    assert len(lost) == 1 and abs(t.unsafe_value - lost[0]) <= 1


def test_chart_onset_is_refined_from_a_rerun_of_its_column(fmus):
    """A chart stores no states: its column is re-run to the onset (checked against the chart's
    periods) and refined; the refined onset lies in the grid step and a fine sweep of the column
    (step 1, from rest) loses periodicity within 2 of it."""
    F = np.linspace(0, 300, 7)
    chart = lyapunov_chart(fmus["nondimensional"], omegas=[1.6903], F_values=F, n_transient=100, n_periods=20,
                           n_lyapunov=200)
    t = refine_chart_onset(chart, 0, "forward", tolerance_cap=0.5)
    grid_onset = chart.onset("forward")[0]
    with FMUSystem(fmus["nondimensional"]) as system:
        fine = sweep(system, np.linspace(0, 260, 261), omega=1.6903, n_transient=100, n_periods=20)
    lost = [j.location for j in sweep_jumps(fine).jumps if j.kind == "periodicity-lost"]
    print(grid_onset, t, lost)
    assert t is not None and t.refined, t
    assert grid_onset - 50 <= t.lo < t.hi <= grid_onset and t.hi - t.lo <= 0.5
    assert lost and abs(t.unsafe_value - lost[0]) <= 2
    assert refine_chart_onset(chart, 0, "backward") is not None
