"""The one predictor–corrector (pysweep.hbm.predictor_corrector), on residuals with known solutions:
circles y² + λ² = r² (folds at λ = ±r), rows of a batch independent of each other, failure as data."""
import numpy as np
import pytest

from pysweep.hbm.continuation import continuation
from pysweep.hbm.predictor_corrector import (
    CorrectorSettings,
    blas_row_dot,
    follow,
    summed_row_dot,
    tangent_from_jacobian,
)


class Circles:
    """R(u) = y² + λ² − r² per row (n = 1), in scaled = unscaled variables."""

    def __init__(self, r):
        self.r = np.asarray(r, float)

    def evaluate(self, V, idx):
        y, lam = V[:, 0], V[:, 1]
        R = (y**2 + lam**2 - self.r[idx] ** 2)[:, None]
        return R, np.stack([2 * y, 2 * lam], axis=1)[:, None, :]


def _run(residual, r, idx, s, bounds=(-np.inf, 0.9)):
    """From (y, λ) = (r, 0) towards λ > 0, recording every accepted point per row."""
    U = np.stack([r[idx], np.zeros(idx.size)], axis=1)
    prev = np.tile([0.0, 1.0], (idx.size, 1))
    tau = tangent_from_jacobian(residual.evaluate(U, idx)[1], prev)
    points = {int(i): [] for i in idx}

    class Sub:  # the rows idx of the full residual, renumbered 0..b-1 as follow sees them
        def evaluate(self, V, rows):
            return residual.evaluate(V, idx[rows])

    def accept(a):
        for i, v in zip(a.idx, a.V):
            points[int(idx[i])].append(v.copy())

    trace = follow(Sub(), U, tau, bounds, 1.0, np.ones((idx.size, 1)), s, on_accept=accept)
    return trace, {i: np.array(p) for i, p in points.items()}


S = CorrectorSettings(h0=0.05, h_min=1e-6, h_max=0.2, max_steps=400, max_iter=10, step_tol=1e-12)


def test_points_lie_on_the_circles_and_rows_stop_at_their_bound():
    r = np.array([0.5, 1.0, 2.0])
    trace, pts = _run(Circles(r), r, np.arange(3), S, bounds=(-0.4, 0.45))
    assert np.all(trace.row_status == 0)
    for i, p in pts.items():
        assert np.max(np.abs(np.hypot(p[:, 0], p[:, 1]) - r[i])) < 1e-12
    # every row leaves at λ > 0.45, r = 0.5 just before its fold at λ = 0.5
    assert all(p[-1, 1] > 0.45 for p in pts.values())


def test_a_batch_equals_its_rows_run_alone():
    """Rows of a batch never mix: each row's accepted points are bit-identical to the same row run
    as a batch of one (the scalar case)."""
    r = np.array([0.3, 0.7, 1.1, 1.9])
    res = Circles(r)
    _, together = _run(res, r, np.arange(4), S)
    for i in range(4):
        _, alone = _run(res, r, np.array([i]), S)
        assert np.array_equal(alone[i], together[i])


def test_a_failing_row_stops_with_status_2_and_leaves_the_others_alone():
    r = np.array([1.0, 1.0])

    class Walled(Circles):
        def evaluate(self, V, idx):
            R, J = super().evaluate(V, idx)
            R[(idx == 0) & (V[:, 1] > 0.3)] = np.nan  # row 0 cannot be corrected beyond λ = 0.3
            return R, J

    trace, pts = _run(Walled(r), r, np.arange(2), S)
    assert list(trace.row_status) == [2, 0]
    assert pts[0][:, 1].max() <= 0.3 and pts[1][-1, 1] > 0.9
    assert trace.n_rejected > 0


@pytest.mark.parametrize("radius", [0.8, 1.5])
def test_scalar_continuation_locates_the_fold_of_a_circle(radius):
    """y² + λ² = r² from (r, 0): the fold (limit point in λ) at λ = r, y = 0, located to fold_tol."""
    def fun(y, lam):
        return np.array([y[0] ** 2 + lam**2 - radius**2]), np.array([[2 * y[0]]]), np.array([2 * lam])

    br = continuation(fun, np.array([radius]), 0.0, (-0.5, 2.0), h0=0.01, h_max=0.1)
    assert br.success and br.status == 0 and br.lam[-1] < -0.5
    assert len(br.folds) == 1
    fold = br.folds[0]
    assert abs(fold.lam - radius) < 1e-10 and abs(fold.y[0]) < 1e-4
    assert np.max(np.abs(br.y[:, 0] ** 2 + br.lam**2 - radius**2)) < 1e-9


def test_the_row_reductions_are_per_row_and_the_blas_one_is_a_one_dimensional_dot():
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((7, 33)), rng.standard_normal((7, 33))
    blas = blas_row_dot(a, b)
    assert np.array_equal(blas, [x @ y for x, y in zip(a, b)])  # what the scalar branch always computed
    assert np.array_equal(np.sqrt(blas_row_dot(a, a)), [np.linalg.norm(x) for x in a])
    for dot in (blas_row_dot, summed_row_dot):  # a row's value does not depend on its batch
        assert np.array_equal(dot(a, b)[2:5], dot(a[2:5], b[2:5]))
        assert np.array_equal(dot(a, b)[3:4], dot(a[3:4], b[3:4]))

