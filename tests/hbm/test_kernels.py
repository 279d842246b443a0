"""The compiled fast path of the stability chart (pysweep.hbm.kernels: C generated from the model
by CasADi) against the NumPy reference path: same kernels to rounding, same branches, classes
identical and multipliers within 1e-9 on small grids; clean fail-over without a C compiler."""
import numpy as np
import pytest

from pysweep.charts.stability_chart import stability_chart
from pysweep.errors import InputError
from pysweep.hbm.batch_continuation import batch_continuation
from pysweep.hbm.floquet import batched_monodromy, multiplier_distance
from pysweep.hbm.kernels import compiled_hbm
from pysweep.hbm.residual import HBMProblem

GRID = dict(F=np.linspace(0, 500, 80), Omega=np.linspace(1.4, 2.0, 6), n_harmonics=1)


@pytest.fixture(scope="module")
def kernels(nvai):
    prob = HBMProblem(nvai, 1)
    kern, note = compiled_hbm(prob, "F", 48)
    if kern is None:
        pytest.skip(f"no compiled kernels here: {note}")
    return prob, kern


def _points(nvai, prob, B=64, seed=0):
    rng = np.random.default_rng(seed)
    P = np.broadcast_to(nvai.parameter_vector({"F": 200.0}), (B, len(nvai.parameter_names))).copy()
    P[:, prob.frequency_index] = rng.uniform(1.4, 2.0, B)
    P[:, nvai.parameter_index("F")] = rng.uniform(0, 500, B)
    X = prob.linear_guess(P) * rng.uniform(0.5, 1.5, (B, prob.size))
    return X, P


def test_kernels_equal_reference_functions(nvai, kernels):
    prob, kern = kernels
    X, P = _points(nvai, prob)
    for a, b in zip(prob.full_derivatives(X, P, "F"), kern.full_derivatives(X, P)):
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(a))
    A, B = batched_monodromy(prob, X, P, n_steps=48), kern.monodromy(X, P)
    assert np.max(np.abs(A - B)) <= 1e-12 * np.max(np.abs(A))
    assert np.max(multiplier_distance(np.linalg.eigvals(A), np.linalg.eigvals(B))) < 1e-10


def test_newton_step_and_tangent_equal_numpy(nvai, kernels):
    """The fused corrector: the same linear systems as batch_continuation's NumPy path."""
    prob, kern = kernels
    X, P = _points(nvai, prob, B=16, seed=1)
    N, xs, ls = prob.size, np.full(16, 50.0), 625.0
    V = np.concatenate([X / 50.0, P[:, [nvai.parameter_index("F")]] / ls], axis=1)
    rng = np.random.default_rng(2)
    t0 = rng.normal(size=V.shape)
    t0 /= np.linalg.norm(t0, axis=1, keepdims=True)
    u0, hk = V - 0.01 * t0, np.full(16, 0.01)
    R, Jx, Jc = prob.full_derivatives(X, P, "F")
    Ju = np.concatenate([Jx * 50.0, (Jc * ls)[:, :, None]], axis=2)
    A = np.concatenate([Ju, t0[:, None, :]], axis=1)
    g = np.sum(t0 * (V - u0), axis=1) - hk
    dv_ref = np.linalg.solve(A, -np.concatenate([R, g[:, None]], axis=1)[..., None])[..., 0]
    dv, ok = kern.newton_step(V, u0, t0, hk, xs, P, ls)
    assert ok.all() and np.max(np.abs(dv - dv_ref)) <= 1e-10 * np.max(np.abs(dv_ref))
    e = np.zeros((16, N + 1))
    e[:, -1] = 1.0
    t_ref = np.linalg.solve(A[:, :, :], e[..., None])[..., 0]
    t_ref /= np.linalg.norm(t_ref, axis=1, keepdims=True)
    t_ref *= np.sign(np.sum(t_ref * t0, axis=1))[:, None]
    assert np.max(np.abs(kern.tangent(V, t0, xs, P, ls) - t_ref)) < 1e-10
    bad = V.copy()
    bad[3, 0] = np.nan
    dv, ok = kern.newton_step(bad, u0, t0, hk, xs, P, ls)
    assert not ok[3] and ok[np.arange(16) != 3].all() and np.all(dv[3] == 0)


def test_branches_equal_reference(nvai, kernels):
    """Same continuation on both paths: same branch points (to rounding), multipliers within 1e-9."""
    prob, kern = kernels
    P = np.broadcast_to(nvai.parameter_vector({"F": 0.0}), (4, len(nvai.parameter_names))).copy()
    P[:, prob.frequency_index] = [1.4, 1.6, 1.7, 1.95]
    a = batch_continuation(prob, P, "F", 500.0)
    b = batch_continuation(prob, P, "F", 500.0, kernels=kern)
    assert np.array_equal(a.n_points, b.n_points) and np.array_equal(a.column_status, b.column_status)
    ok = np.isfinite(a.lam)
    assert np.array_equal(ok, np.isfinite(b.lam))
    assert np.max(np.abs(a.lam[ok] - b.lam[ok])) < 1e-9
    d = multiplier_distance(a.multipliers[ok], b.multipliers[ok])
    print(f"branch points {ok.sum()}, max multiplier distance {d.max():.1e}")
    assert d.max() < 1e-9


def test_chart_fast_path_equals_reference(nvai, kernels):
    fast = stability_chart(nvai, kernel="compiled", **GRID)
    ref = stability_chart(nvai, kernel="numpy", **GRID)
    assert fast.settings["kernel"].startswith("compiled") and ref.settings["kernel"].startswith("NumPy")
    for name in ("n_solutions", "n_stable", "bifurcation", "sweep_bifurcation", "column_status"):
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    for name in ("dominant", "boundary", "sweep_boundary", "first_jump"):
        a, b = getattr(fast, name), getattr(ref, name)
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.nanmax(np.abs(a - b), initial=0.0) < 1e-9, name
    again = stability_chart(nvai, kernel="compiled", **GRID)  # twice in one process: identical
    assert np.array_equal(again.dominant, fast.dominant, equal_nan=True)


def test_hill_on_the_fast_path_equals_reference(nvai, kernels):
    """Hill's method on the fast path's Jacobians. (At Ω = 1.45, F ≈ 140 the H = 1 Hill selection
    is itself ill-conditioned: a relative perturbation of 1e-15 of the reference's own HBM
    Jacobian moves its |μ_dom| from 0.567 to 0.473, so the two paths can differ there by more than
    rounding; those columns are not compared here.)"""
    grid = dict(GRID, Omega=np.array([1.8, 1.95]))
    fast = stability_chart(nvai, kernel="compiled", stability="hill", **grid)
    ref = stability_chart(nvai, kernel="numpy", stability="hill", **grid)
    assert np.array_equal(fast.n_stable, ref.n_stable) and np.array_equal(fast.n_solutions, ref.n_solutions)
    assert np.nanmax(np.abs(fast.dominant - ref.dominant)) < 1e-9


def test_cache_and_threads(nvai, tmp_path, monkeypatch):
    monkeypatch.setenv("PYSWEEP_CACHE_DIR", str(tmp_path))
    prob = HBMProblem(nvai, 1)
    k1, note1 = compiled_hbm(prob, "F", 12)
    if k1 is None:
        pytest.skip(note1)
    k2, note2 = compiled_hbm(prob, "F", 12)
    assert not k1.reused and k2.reused and k1.path == k2.path and k1.path.parent == tmp_path / "kernels"
    assert "built" in note1 and "reused" in note2
    assert list((tmp_path / "kernels").iterdir()) == [k1.path]  # no temporary files left
    X, P = _points(nvai, prob, B=33)
    one = k2.monodromy(X, P)
    k2.set_threads(2)
    two = k2.monodromy(X, P)
    k2.set_threads(1)
    assert np.array_equal(one, two)


def test_without_a_c_compiler_the_reference_path_runs(nvai, tmp_path, monkeypatch):
    monkeypatch.setenv("PYSWEEP_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    prob = HBMProblem(nvai, 1)
    kern, note = compiled_hbm(prob, "F", 48)
    assert kern is None and "no C compiler" in note and "reference" in note
    grid = dict(GRID, Omega=np.array([1.6]))
    chart = stability_chart(nvai, **grid)
    assert chart.success and "no C compiler" in chart.settings["kernel"]
    with pytest.raises(InputError, match="compiled kernels are not available"):
        stability_chart(nvai, kernel="compiled", **grid)
    with pytest.raises(InputError, match="kernel"):
        stability_chart(nvai, kernel="fast", **grid)


def test_fmu_functions_use_the_reference_path(fmus):
    from pysweep.equations.modelfunctions import fmu_functions

    fm = fmu_functions(fmus["duffing"])
    kern, note = compiled_hbm(HBMProblem(fm, 1), "F", 48)
    fm.close()
    assert kern is None and "CasADi graph" in note


def test_chart_does_not_depend_on_the_thread_count(nvai):
    grid = dict(F=np.linspace(0, 500, 60), Omega=np.linspace(1.4, 2.0, 9), n_harmonics=1)
    one = stability_chart(nvai, threads=1, **grid)
    two = stability_chart(nvai, threads=2, **grid)
    assert one.settings["threads"] == 1 and two.settings["threads"] == 2
    for name in ("dominant", "n_solutions", "n_stable", "boundary", "sweep_boundary", "first_jump"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_bad_thread_counts_are_refused(nvai, bad):
    with pytest.raises(InputError, match="threads"):
        stability_chart(nvai, threads=bad, F=np.linspace(0, 100, 5), Omega=[1.6])


def test_generated_source_is_reused_per_structure_not_per_parameter_values(nvai, monkeypatch):
    """The design search compiles one chart per design: the kernel source (parameters are kernel
    inputs) is generated once per model functions object and problem structure in a process."""
    from pysweep.hbm import kernels as kmod

    calls = []
    real = kmod.generate_source
    monkeypatch.setattr(kmod, "generate_source", lambda *a: calls.append(a[1:]) or real(*a))
    monkeypatch.setattr(kmod, "_SOURCES", {})
    prob = HBMProblem(nvai, 1)
    k1, note = compiled_hbm(prob, "F", 12)
    if k1 is None:
        pytest.skip(note)
    k2, _ = compiled_hbm(HBMProblem(nvai, 1), "F", 12)  # a new problem of the same structure
    assert calls == [("F", 12)] and k2.path == k1.path
    compiled_hbm(prob, "F", 16)  # another structure: generated anew
    compiled_hbm(HBMProblem(nvai, 2), "F", 12)
    compiled_hbm(HBMProblem(nvai, 1, n_samples=9), "F", 12)
    compiled_hbm(HBMProblem(nvai, 1, degree=5), "F", 12)
    compiled_hbm(prob, "Omega", 12)  # another continuation parameter
    assert calls == [("F", 12), ("F", 16), ("F", 12), ("F", 12), ("F", 12), ("Omega", 12)]
    assert len(kmod._SOURCES) <= kmod._SOURCES_MAX
    X, P = _points(nvai, prob, B=8)
    P2 = P.copy()
    P2[:, nvai.parameter_index("krnl2")] *= 2.0  # other parameter values, the same cached kernels
    A, B = batched_monodromy(prob, X, P2, n_steps=12), k2.monodromy(X, P2)
    assert np.max(np.abs(A - B)) <= 1e-12 * np.max(np.abs(A))
    assert not k2.S.flags.writeable  # shared between kernel objects: read-only
