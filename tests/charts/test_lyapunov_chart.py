"""Lyapunov charts: the Floquet shortcut at verified periodic points gives the same classes as
twin runs everywhere (a second method: Floquet exponents vs Lyapunov exponents); a chart is the
same whatever ran before it in the process or worker; failing points are data."""
import numpy as np
import pytest

from pysweep.charts.lyapunov_chart import FAILED, lyapunov_chart
from pysweep.errors import UnknownNameError

GRID = dict(omegas=np.linspace(1.45, 1.95, 3), F_values=np.linspace(100, 400, 7), n_transient=150, n_periods=20,
            n_lyapunov=300, workers=2)


def test_floquet_shortcut_matches_twin_runs(fmus):
    fast = lyapunov_chart(fmus["nondimensional"], **GRID, lyapunov_method="floquet")
    slow = lyapunov_chart(fmus["nondimensional"], **GRID, lyapunov_method="twin")
    cf, cs = fast.dataset["classification"].values, slow.dataset["classification"].values
    print("classes", cf.tolist(), "times", fast.wall_time, slow.wall_time)
    np.testing.assert_array_equal(cf, cs)
    periodic = cf == 0
    assert periodic.sum() >= 10 and (~periodic).sum() >= 3  # both methods really exercised
    lf, ls = fast.dataset["lambda_max"].values, slow.dataset["lambda_max"].values
    # twin runs converge to the Floquet exponent of a periodic orbit: after 300 periods the finite-time
    # error is largest near a bifurcation, where the orbit is weakly attracting
    diff = np.abs(lf[periodic] - ls[periodic])
    print("lambda_1 Floquet - twin: median", np.median(diff), "max", diff.max())
    assert np.median(diff) < 1e-3 and diff.max() < 5e-3
    np.testing.assert_array_equal(lf[~periodic], ls[~periodic])  # the same twin runs off the orbits
    # the default method: the same Floquet exponents, and off the orbits the variational equations
    # (or twin runs near a threshold): the same classes, exponents within their convergence spread
    var = lyapunov_chart(fmus["nondimensional"], **GRID)
    cv, lv = var.dataset["classification"].values, var.dataset["lambda_max"].values
    np.testing.assert_array_equal(cv, cf)
    floquet = var.dataset["lyapunov_method"].values == 0
    assert np.array_equal(floquet, fast.dataset["lyapunov_method"].values == 0) and floquet.sum() >= 10
    np.testing.assert_array_equal(lv[floquet], lf[floquet])
    spread = np.maximum(var.dataset["spread"].values[..., 0], fast.dataset["spread"].values[..., 0])[~floquet]
    assert np.all(np.abs(lv[~floquet] - lf[~floquet]) <= 6 * spread + 1e-5)
    assert (var.dataset["lyapunov_method"].values == 1).sum() >= 3  # the variational path really ran
    assert "variational kernel" in var.dataset.attrs["lyapunov_note"]


# --- a chart depends only on its inputs, never on what ran before in the process or worker -----

SMALL = dict(omegas=[1.6, 1.75], F_values=[250.0, 350.0], n_transient=100, n_periods=10, n_lyapunov=100)
PARAMS_A = {"zeta1": 0.3, "krnl2": 2.7e-8}
PARAMS_B = {}
FIELDS = ("classification", "lambda_max", "exponents", "amplitude", "period")

_FRESH = """
import json, sys
import numpy as np
from pysweep.charts.lyapunov_chart import lyapunov_chart
kw, out = json.loads(sys.argv[1]), sys.argv[2]
r = lyapunov_chart(sys.argv[3], **kw)
np.savez(out, **{k: r.dataset[k].values for k in FIELDS})
""".replace("FIELDS", repr(FIELDS))


def _fresh(fmu, tmp_path, name, **kw):
    """The chart computed alone in a new interpreter."""
    import json
    import subprocess
    import sys

    out = tmp_path / f"{name}.npz"
    subprocess.run([sys.executable, "-c", _FRESH, json.dumps(kw), str(out), str(fmu)], check=True,
                   capture_output=True, text=True)
    with np.load(out) as z:
        return {k: z[k] for k in FIELDS}


def _same(result, reference):
    for k in FIELDS:
        np.testing.assert_array_equal(result.dataset[k].values, reference[k], err_msg=k)


@pytest.fixture(scope="module")
def fresh_charts(fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("fresh")
    fmu = fmus["nondimensional"]
    return {"A": _fresh(fmu, d, "A", **SMALL, parameters=PARAMS_A),
            "B": _fresh(fmu, d, "B", **SMALL, parameters=PARAMS_B)}


def test_two_charts_in_one_process_equal_each_alone(fmus, fresh_charts):
    fmu = fmus["nondimensional"]
    a = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_A)
    b = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_B)
    a2 = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_A)
    print("unsafe cells A", a.unsafe().sum(), "B", b.unsafe().sum())
    assert not np.array_equal(a.dataset["amplitude"].values, b.dataset["amplitude"].values)  # they differ
    _same(a, fresh_charts["A"])
    _same(b, fresh_charts["B"])
    _same(a2, fresh_charts["A"])


def test_two_charts_on_persistent_dask_workers_equal_each_alone(fmus, fresh_charts):
    from distributed import Client, LocalCluster

    fmu = fmus["nondimensional"]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster):
            a = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_A, scheduler=cluster.scheduler_address)
            b = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_B, scheduler=cluster.scheduler_address)
    _same(a, fresh_charts["A"])
    _same(b, fresh_charts["B"])


def test_failing_column_then_normal_column_in_one_worker(fmus, fresh_charts):
    """A column whose every point fails (Discard at the first step) is data; the next column in the
    same process equals its fresh-process result."""
    fmu = fmus["nondimensional"]
    bad = lyapunov_chart(fmu, **SMALL, parameters={"zeta1": -5.0})
    assert not bad.success and (bad.dataset["classification"].values == FAILED).all()
    assert "Discard" in bad.message and "maximum number of steps" in bad.message  # the FMU's message
    good = lyapunov_chart(fmu, **SMALL, parameters=PARAMS_B)
    assert good.success
    _same(good, fresh_charts["B"])


@pytest.mark.parametrize("bad", [{"zeta1": -5.0}, {"krnl2": -2e-6}])
def test_chart_over_a_failing_region_completes_and_resumes(fmus, tmp_path, bad):
    store = tmp_path / "fail.zarr"
    kw = dict(SMALL, omegas=[1.7], parameters=bad)
    first = lyapunov_chart(fmus["nondimensional"], **kw, store=store)
    assert not first.success and first.n_computed == 1
    again = lyapunov_chart(fmus["nondimensional"], **kw, store=store)  # the store is finished
    assert again.n_resumed == 1 and again.n_computed == 0
    stored = str(again.dataset["failure"].sel(direction="forward").values[0])
    assert "failed" in stored and ("Discard" in stored or "Error" in stored) and stored in again.message
    np.testing.assert_array_equal(again.dataset["classification"].values, first.dataset["classification"].values)


def test_chart_at_huge_forcing_completes(fmus):
    r = lyapunov_chart(fmus["nondimensional"], **dict(SMALL, omegas=[1.7], F_values=[1e300]))
    assert not r.success and (r.dataset["classification"].values == FAILED).all()


def test_replaced_fmu_file_is_not_run_from_the_old_binary(fmus, tmp_path):
    """The process's instance cache is keyed by the file's hash: overwriting the FMU in place
    makes the next chart run the new binary."""
    import shutil

    path = tmp_path / "model.fmu"
    shutil.copy(fmus["nondimensional"], path)
    kw = dict(SMALL, omegas=[1.7], F_values=[300.0])
    before = lyapunov_chart(path, **kw)
    shutil.copy(fmus["dimensional"], path)  # another model under the same name
    with pytest.raises(UnknownNameError):  # the new FMU has no parameter F: the new file is read
        lyapunov_chart(path, parameter="F", **kw)
    shutil.copy(fmus["nondimensional"], path)
    after = lyapunov_chart(path, **kw)
    np.testing.assert_array_equal(before.dataset["amplitude"].values, after.dataset["amplitude"].values)


def test_failed_points_do_not_depend_on_the_number_of_workers(fmus):
    """Issue 8's case: with krnl2 = -1e-7, krnl1 = -1e-6 the Ω = 1.7 column fails from F = 300 on
    (Discard); one worker (the Ω = 2.5 column after it in the same process) and two workers give
    the same arrays, and Ω = 2.5 equals its chart alone."""
    kw = dict(omegas=[1.7, 2.5], F_values=np.linspace(0, 450, 4), parameters={"krnl2": -1e-7, "krnl1": -1e-6},
              n_transient=100, n_periods=10, n_lyapunov=50)
    one = lyapunov_chart(fmus["nondimensional"], **kw, workers=1)
    two = lyapunov_chart(fmus["nondimensional"], **kw, workers=2)
    alone = lyapunov_chart(fmus["nondimensional"], **dict(kw, omegas=[2.5]), workers=1)
    c = one.dataset["classification"].values
    assert (c[:, 0] == FAILED).any() and (c[:, 1] != FAILED).all()
    for k in FIELDS:
        np.testing.assert_array_equal(one.dataset[k].values, two.dataset[k].values, err_msg=k)
        np.testing.assert_array_equal(one.dataset[k].values[:, 1:], alone.dataset[k].values, err_msg=k)


def test_an_equivalent_chart_is_reused_and_equals_a_computed_one(fmus):
    nominal = lyapunov_chart(fmus["nondimensional"], **SMALL)
    # krnl2 = 1.9e-8 is the FMU's own value: the same chart
    same = lyapunov_chart(fmus["nondimensional"], **SMALL, parameters={"krnl2": 1.9e-8}, reuse=(nominal,))
    assert same.reused and same.n_computed == 0
    computed = lyapunov_chart(fmus["nondimensional"], **SMALL, parameters={"krnl2": 1.9e-8})
    assert not computed.reused and computed.n_computed == len(SMALL["omegas"])
    for f in FIELDS:
        np.testing.assert_array_equal(same.dataset[f].values, computed.dataset[f].values, err_msg=f)
    other = lyapunov_chart(fmus["nondimensional"], **SMALL, parameters={"krnl2": 2.7e-8}, reuse=(nominal,))
    assert not other.reused and other.n_computed == len(SMALL["omegas"])
    longer = lyapunov_chart(fmus["nondimensional"], **{**SMALL, "n_lyapunov": 120}, reuse=(nominal,))
    assert not longer.reused  # other settings: computed


# --- settled transients: the fast path against the reference path (every transient period) ----

def test_settled_transients_equal_the_full_transients_on_a_small_chart(fmus, tmp_path):
    from pysweep.runner.execution import StoreMismatchError

    # Ω ≤ 1.75: at Ω ≳ 1.86 a sweep can reach one of two coexisting attractors through transient chaos, and
    # there the reference's own classes change under a 1e-12 change of the hand-off state
    # (benchmarks/bench_sensitivity.py), so no two computations that differ in rounding can be compared
    grid = dict(GRID, omegas=np.array([1.45, 1.6, 1.75]), n_transient=300)
    fast = lyapunov_chart(fmus["nondimensional"], **grid, store=tmp_path / "fast.zarr")
    full = lyapunov_chart(fmus["nondimensional"], **grid, transient_rtol=0)
    cf, cr = fast.dataset["classification"].values, full.dataset["classification"].values
    np.testing.assert_array_equal(cf, cr)
    tp = fast.dataset["transient_periods"].values
    assert (full.dataset["transient_periods"].values == 300).all()
    periodic = cf == 0
    assert periodic.sum() >= 10 and (~periodic).sum() >= 3
    assert np.median(tp[periodic]) < 150  # settled early where the motion is periodic ...
    assert (tp[~periodic] == 300).all()  # ... and the whole transient elsewhere
    np.testing.assert_allclose(fast.dataset["amplitude"].values[periodic], full.dataset["amplitude"].values[periodic],
                               rtol=1e-7)
    np.testing.assert_array_equal(fast.dataset["period"].values, full.dataset["period"].values)
    lf, lr = fast.dataset["lambda_max"].values, full.dataset["lambda_max"].values
    assert np.max(np.abs(lf[periodic] - lr[periodic])) < 1e-6  # Floquet exponents of the same orbits
    assert fast.summary()["transient_periods_mean"] < 300
    with pytest.raises(StoreMismatchError, match="transient_rtol"):  # a store of the other setting is refused
        lyapunov_chart(fmus["nondimensional"], **grid, transient_rtol=0, store=tmp_path / "fast.zarr")
