"""The chart's per-column logic (``analyse_column``) on a synthetic S-shaped branch whose folds,
Neimark–Sacker point and solution counts are known in closed form.

Branch: F(A) = A³ − 6A² + 11A, A ∈ [0, 4] (folds at A = 2 ∓ 1/√3, F = 6 ± 2/(3√3)); multipliers
μ₁ = 1 − 0.05 F'(A) (real: crosses +1 exactly at the folds, > 1 on the middle piece) and a complex
pair of modulus 1 + 0.2 (A − A_ns) (Neimark–Sacker where A = A_ns)."""
import numpy as np
import pytest

from pysweep.charts.column_analysis import analyse_column
from pysweep.hbm.floquet import BIFURCATION_CODES

F_FOLD_HI = 6 + 2 / (3 * np.sqrt(3))  # 6.3849: the lower piece's fold
F_FOLD_LO = 6 - 2 / (3 * np.sqrt(3))  # 5.6151


def lam_of(A):
    return A ** 3 - 6 * A ** 2 + 11 * A


def branch(A_ns, n=401):
    """Points, multipliers, arclength and a monodromy matrix with exactly these multipliers
    (block diagonal: μ₁ and r·rotation(0.7), so its linear interpolation has the interpolated
    multipliers)."""
    A = np.linspace(0, 4, n)
    dF = 3 * A ** 2 - 12 * A + 11
    r = 1 + 0.2 * (A - A_ns)
    mu = np.stack([1 - 0.05 * dF + 0j, r * np.exp(0.7j), r * np.exp(-0.7j)], axis=1)
    Phi = np.zeros((n, 3, 3))
    Phi[:, 0, 0] = mu[:, 0].real
    c, s = np.cos(0.7), np.sin(0.7)
    Phi[:, 1:, 1:] = r[:, None, None] * np.array([[c, -s], [s, c]])
    return lam_of(A), mu, A, Phi


F_GRID = np.linspace(0, 12, 241)
WITH_PHI = pytest.mark.parametrize("use_phi", [False, True], ids=["interp-mu", "interp-monodromy"])


def column(A_ns, use_phi):
    lam, mu, arc, Phi = branch(A_ns)
    return analyse_column(lam, mu, arc, F_GRID, Phi if use_phi else None)


@WITH_PHI
def test_jump_to_a_stable_piece_then_neimark_sacker(use_phi):
    A_ns = 3.2  # on the upper piece, beyond the landing point (A ≈ 3.155 at F_FOLD_HI)
    c = column(A_ns, use_phi)
    assert c.boundary == pytest.approx(F_FOLD_HI, abs=1e-6)
    assert c.bifurcation == BIFURCATION_CODES["fold"]
    assert c.first_jump == pytest.approx(F_FOLD_HI, abs=1e-6) and c.jump_to_stable
    assert c.sweep_boundary == pytest.approx(lam_of(A_ns), abs=1e-3)  # 6.528
    assert c.sweep_bifurcation == BIFURCATION_CODES["neimark-sacker"]
    assert sorted(c.folds) == pytest.approx([F_FOLD_LO, F_FOLD_HI], abs=1e-6)
    # counts: three solutions between the folds; at F = 6 (A = 1, 2, 3) lower and upper stable
    i = np.argmin(np.abs(F_GRID - 6.0))
    assert c.n_solutions[i] == 3 and c.n_stable[i] == 2
    assert np.all(c.n_solutions[(F_GRID < F_FOLD_LO - 0.05) | (F_GRID > F_FOLD_HI + 0.05)] == 1)
    # the path's |mu_dom|: on the lower piece below the fold, on the upper piece above it
    below = np.argmin(np.abs(F_GRID - 6.2))  # lower piece: A where F = 6.2, A < 1.42
    A_low = [a for a in np.roots([1, -6, 11, -6.2]) if abs(a.imag) < 1e-9 and a.real < 1.42][0].real
    exp_low = max(1 - 0.05 * (3 * A_low ** 2 - 12 * A_low + 11), 1 + 0.2 * (A_low - A_ns))
    assert c.dominant[below] == pytest.approx(exp_low, abs=1e-3)
    above = np.argmin(np.abs(F_GRID - 6.45))  # upper piece, still stable (6.45 < 6.528)
    assert c.dominant[above] < 1


@WITH_PHI
def test_jump_to_an_unstable_piece_loses_periodicity_at_the_fold(use_phi):
    A_ns = 3.1  # F = 6.231 < F_FOLD_HI: the upper piece is already unstable where the jump lands
    c = column(A_ns, use_phi)
    assert c.boundary == pytest.approx(F_FOLD_HI, abs=1e-6)
    assert c.first_jump == pytest.approx(F_FOLD_HI, abs=1e-6) and not c.jump_to_stable
    assert c.sweep_boundary == pytest.approx(F_FOLD_HI, abs=1e-6)
    assert c.sweep_bifurcation == BIFURCATION_CODES["fold"]
    i = np.argmin(np.abs(F_GRID - 6.3))
    assert c.n_solutions[i] == 3 and c.n_stable[i] == 1  # only the lower piece


@WITH_PHI
def test_neimark_sacker_before_the_fold(use_phi):
    A_ns = 1.0  # on the lower piece at F = 6: the sweep loses periodicity before reaching the fold
    c = column(A_ns, use_phi)
    assert c.boundary == pytest.approx(6.0, abs=1e-3)
    assert c.bifurcation == c.sweep_bifurcation == BIFURCATION_CODES["neimark-sacker"]
    assert c.sweep_boundary == pytest.approx(6.0, abs=1e-3)


def test_monotone_stable_branch_has_no_boundary():
    A = np.linspace(0, 2, 50)
    lam = 5 * A
    mu = np.stack([0.5 + 0j * A, 0.3 + 0j * A], axis=1)
    c = analyse_column(lam, mu, A, np.linspace(0, 10, 11))
    assert np.isnan(c.boundary) and np.isnan(c.sweep_boundary) and np.isnan(c.first_jump)
    assert np.all(c.n_solutions == 1) and np.all(c.n_stable == 1)
    assert np.allclose(c.dominant, 0.5)


def test_eigenvalue_collision_needs_the_monodromy_interpolation():
    """Φ(F) = [[0.5, 1], [−g, 0.5]], g = 0.1 − 0.01 F: a complex pair (|μ| = √(0.25 + g)) collides
    at F = 10 and splits into two reals (μ = 0.5 ± √−g): |μ_dom| has a square-root kink there.
    Φ is linear in F, so interpolating Φ on the segment across the collision is exact;
    interpolating |μ_dom| between branch points 4 apart is not (the benchmark's 1.1e-2 disagreement at Ω = 1.4, F = 133 was this)."""
    lam = np.arange(0.0, 24.1, 4.0)  # branch points 4 apart (like the chart's steps there)
    g = 0.1 - 0.01 * lam
    Phi = np.zeros((len(lam), 2, 2))
    Phi[:, 0, 0] = Phi[:, 1, 1] = 0.5
    Phi[:, 0, 1] = 1.0
    Phi[:, 1, 0] = -g
    mu = np.linalg.eigvals(Phi)
    Fg = np.linspace(0, 24, 97)
    gg = 0.1 - 0.01 * Fg
    exact = np.where(gg > 0, np.sqrt(0.25 + np.abs(gg)), 0.5 + np.sqrt(np.abs(gg)))
    with_phi = analyse_column(lam, mu, lam, Fg, Phi).dominant
    without = analyse_column(lam, mu, lam, Fg).dominant
    seg = (Fg >= 8) & (Fg < 12)  # the segment across which the pair collides
    print("max error on the collision segment: interpolating Phi", np.max(np.abs(with_phi - exact)[seg]),
          "interpolating |mu|", np.max(np.abs(without - exact)[seg]))
    print("max error elsewhere: with Phi", np.max(np.abs(with_phi - exact)[~seg]),
          "without", np.max(np.abs(without - exact)[~seg]))
    assert np.max(np.abs(with_phi - exact)[seg]) < 1e-12
    assert np.max(np.abs(without - exact)[seg]) > 1e-2
    # elsewhere |mu_dom| is interpolated in both cases (quadratically; with Phi, the stencils
    # do not reach across the kink): the square-root shape is resolved only so far
    assert np.max(np.abs(with_phi - exact)[~seg]) < 1e-2  # measured 3.1e-3
    assert np.max(np.abs(with_phi - exact)) < np.max(np.abs(without - exact))


@WITH_PHI
def test_grid_order_and_grid_points_on_branch_points(use_phi):
    """The per-column result is the same for a permuted F grid (permuted back), and a grid F that
    equals the last branch point (the branch ends there going up) is counted once."""
    lam, mu, arc, Phi = branch(2.5)
    perm = np.random.default_rng(4).permutation(len(F_GRID))
    a = analyse_column(lam, mu, arc, F_GRID, Phi if use_phi else None)
    b = analyse_column(lam, mu, arc, F_GRID[perm], Phi if use_phi else None)
    for name in ("dominant", "n_solutions", "n_stable"):
        assert np.array_equal(getattr(a, name)[perm], getattr(b, name), equal_nan=True), name
    assert (a.boundary, a.sweep_boundary, a.folds) == (b.boundary, b.sweep_boundary, b.folds)
    end = analyse_column(lam, mu, arc, np.array([lam[-1]]), Phi if use_phi else None)
    assert end.n_solutions[0] == 1 and np.isfinite(end.dominant[0])
