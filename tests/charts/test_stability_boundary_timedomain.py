"""The F–Ω chart's stability boundary against time-domain forward sweeps on the FMU.

At each Ω a forward sweep in F on the Co-Simulation FMU (``pysweep.timedomain.sweep.sweep`` on an
``FMUSystem``) starts at F = 0 from rest and hands each point's final state to the next; a point is
periodic when its stroboscopic (one per forcing period) points repeat with period 1
(``sampling.period_of``, rtol 1e-3). Its first non-period-1 point is compared with the chart.

What the chart predicts, and why two boundaries (``pysweep.charts.column_analysis.analyse_column``):

* ``boundary`` — the first loss of stability of the branch followed from rest. At Ω = 1.6 this is
  a **fold** (F ≈ 191.6): the sweep jumps up to the upper piece of the S-shaped response, which is
  itself stable and periodic, so the sweep does **not** lose periodicity there; it only jumps.
* ``sweep_boundary`` — where the forward-sweep path (jumping at folds to the next piece of the
  branch on which F increases) first has no stable periodic solution. At Ω = 1.6 this is the
  upper piece's Neimark–Sacker point (F ≈ 202.4), and that is where the sweep loses periodicity.
  At Ω = 1.45 the first loss is a Neimark–Sacker point on the lower piece (boundary =
  sweep_boundary ≈ 195.0). At Ω = 1.7 and 1.95 it is a fold whose jump lands on a piece that is
  already unstable (boundary = sweep_boundary ≈ 219.5, 294.6): the sweep jumps straight onto a
  large non-periodic attractor.

The converged H (3 here, chosen by ``select_harmonics`` at the boundary points) agrees with the
sweep within the grid spacing at every Ω (2.5 in the default suite, 0.25 in the slow test). H = 1
(the paper's) does not at Ω = 1.45, 1.6 (by 5.5 and 4.7) and is 0.6–1.1 late at 1.7, 1.95: those
disagreements are H = 1's truncation error (|boundary(H=1) − boundary(H=3)|), checked below.

Bifurcation type is checked on the time-domain side as well: past a Neimark–Sacker point the
stroboscopic points spread over a small closed curve around the lost orbit (soft onset, spread
a few % of the amplitude), past a fold with an unstable landing they spread over the size of the
motion at once (hard onset).
"""
import numpy as np
import pytest

from pysweep.charts.stability_chart import stability_chart
from pysweep.hbm.floquet import BIFURCATION_CODES
from pysweep.hbm.fourier import amplitude
from pysweep.hbm.frf import select_harmonics, start_from_rest
from pysweep.hbm.residual import HBMProblem

OMEGAS = np.array([1.45, 1.6, 1.7, 1.95])
DF = 2.5
F_GRID = np.arange(0.0, 500.0 + DF / 2, DF)
NS, FOLD = BIFURCATION_CODES["neimark-sacker"], BIFURCATION_CODES["fold"]
EXPECTED = {1.45: (NS, NS), 1.6: (FOLD, NS), 1.7: (FOLD, FOLD), 1.95: (FOLD, FOLD)}  # (boundary, sweep)


@pytest.fixture(scope="module")
def converged_h(nvai_functions):
    check = select_harmonics(nvai_functions, [dict(F=190.0, Omega=w) for w in OMEGAS], candidates=(1, 3, 5, 7))
    print("harmonics check at F = 190:", check.message)
    assert check.converged
    return check.n_harmonics


@pytest.fixture(scope="module")
def charts(nvai_functions, converged_h):
    return {H: stability_chart(nvai_functions, F=F_GRID, Omega=OMEGAS, n_harmonics=H) for H in sorted({1, converged_h})}


@pytest.fixture(scope="module")
def system():
    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu

    with FMUSystem(build_fmu("nondimensional").path) as s:
        yield s


def forward_sweep(system, W, F_values, n_transient, n_periods):
    from pysweep.timedomain.sweep import sweep

    r = sweep(system, F_values, "F", omega=float(W), n_transient=n_transient, n_periods=n_periods,
              samples_per_period=8, coordinates=["xa"])
    assert r.success, r.message
    assert r.settings["initial_state"] == [0.0] * 6  # from rest
    lost = np.nonzero(r.period != 1)[0]
    assert lost.size and lost[0] > 0, f"Omega={W}: no loss of periodicity up to F={F_values[-1]}"
    return r, int(lost[0])


def test_chart_boundary_vs_forward_sweep(nvai_functions, charts, converged_h, system):
    Hc = converged_h
    ch1, chc = charts[1], charts[Hc]
    xa = nvai_functions.state_index("xa")
    rows = []
    for j, W in enumerate(OMEGAS):
        assert (chc.bifurcation[j], chc.sweep_bifurcation[j]) == EXPECTED[W], W
        pred_c, pred_1 = chc.sweep_boundary[j], ch1.sweep_boundary[j]
        F = F_GRID[F_GRID <= pred_c + 4 * DF]
        r, i = forward_sweep(system, W, F, n_transient=300, n_periods=100)
        F_lost = F[i]
        amp = r.amplitude[:, 0]
        spread = np.ptp(r.poincare[i, :, xa]) / amp[i - 1]
        # the sweep was on the predicted solution until then: HBM (converged H) amplitude there
        prob = HBMProblem(nvai_functions, Hc)
        sol = start_from_rest(prob, nvai_functions.parameter_vector(dict(F=F[i - 1], Omega=W)))
        a_hbm = amplitude(sol.X[None], xa)[0]
        rows.append((W, ch1.boundary[j], chc.boundary[j], chc.bifurcation[j], pred_1, pred_c,
                     chc.sweep_bifurcation[j], F_lost, r.period[i], spread, abs(amp[i - 1] - a_hbm) / a_hbm))
        # 1. converged H: first non-periodic grid point is the first one at or past the prediction
        assert F_lost - DF < pred_c <= F_lost + 1e-9, (W, pred_c, F_lost)
        # 2. before it the sweep sat on the HBM solution of the path
        assert abs(amp[i - 1] - a_hbm) / a_hbm < 1e-4, (W, amp[i - 1], a_hbm)  # measured ≤ 1.7e-5
        # 3. H = 1: its disagreement is its truncation error, within the grid spacing
        assert abs(F_lost - pred_1) <= abs(pred_1 - pred_c) + DF, (W, pred_1, pred_c, F_lost)
        # 4. type: soft onset past a Neimark-Sacker point, hard past a fold with unstable landing
        if chc.sweep_bifurcation[j] == NS:
            assert r.period[i] == 0 and spread < 0.2, (W, spread)  # measured 0.04, 0.08
        else:
            assert spread > 0.5, (W, spread)  # measured 1.1, 2.6
        # 5. a fold whose jump lands on a stable piece: the sweep jumps there and stays periodic
        if chc.bifurcation[j] == FOLD and chc.sweep_bifurcation[j] == NS:
            Fj = chc.first_jump[j]
            k = np.searchsorted(F, Fj)  # first grid point past the fold
            assert r.period[k - 1] == 1 and r.period[k] == 1
            assert amp[k] > 1.3 * amp[k - 1], (W, amp[k - 1], amp[k])
            up = start_from_rest(prob, nvai_functions.parameter_vector(dict(F=F[k], Omega=W)))
            a_up = amplitude(up.X[None], xa)[0]  # only the upper piece exists past the fold
            assert abs(amp[k] - a_up) / a_up < 1e-4, (W, amp[k], a_up)
            print(f"Omega={W}: fold jump at F={Fj:.2f} (chart): sweep amplitude {amp[k - 1]:.2f} at "
                  f"F={F[k - 1]:g} -> {amp[k]:.3f} at F={F[k]:g}, period 1; HBM upper piece {a_up:.3f}")
    print(f"\n  Omega  bnd(H=1)  bnd(H={Hc})  type  sweep-pred(H=1)  sweep-pred(H={Hc})  type  "
          "sweep lost at  period  spread/amp  |A_td-A_hbm|/A")
    for row in rows:
        print("  {:5.2f}  {:8.2f}  {:8.2f}  {:4d}  {:15.2f}  {:15.2f}  {:4d}  {:13.2f}  {:6d}  {:10.3f}  {:.1e}"
              .format(*row))


@pytest.mark.slow
def test_chart_boundary_vs_fine_forward_sweep(nvai_functions, charts, converged_h, system):
    """The same at 10× finer resolution near the boundary (steps of 2.5 from F = 0 up to 5 below
    the prediction, then 0.25; 1000 transient periods per point, because close to a
    Neimark–Sacker point perturbations decay or grow like |μ|^n with |μ| ≈ 1 ± 0.01 per unit F)."""
    chc = charts[converged_h]
    d = 0.25
    for j, W in enumerate(OMEGAS):
        pred = chc.sweep_boundary[j]
        lo = np.floor((pred - 5) / DF) * DF
        F = np.concatenate([np.arange(0.0, lo, DF), np.arange(lo, pred + 3, d)])
        r, i = forward_sweep(system, W, F, n_transient=1000, n_periods=200)
        print(f"Omega={W}: predicted {pred:.3f} (H={converged_h}), sweep periodic at {F[i - 1]:.2f}, "
              f"not at {F[i]:.2f} (period {r.period[i]})")
        assert F[i - 1] < pred <= F[i] + 1e-9
