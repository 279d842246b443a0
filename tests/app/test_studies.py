"""Parametric studies: every chart of a study is computed with its full parameter set, so the
result is the same on one worker (serial, instances reused across the studies) as on two."""
import json

import numpy as np
import pytest

from pysweep.app.studies import parametric_study


def test_study_values_do_not_leak_into_each_other(fmus):
    """Each value's chart equals the chart of that value computed in a study of its own."""
    kw = dict(fmu=fmus["nondimensional"], omegas=[1.6, 1.75], F_values=[250.0, 350.0], n_transient=100,
              n_periods=10, n_lyapunov=100)
    both = parametric_study("krnl2", [2.7e-8, 1.3e-8], **kw)
    alone = parametric_study("krnl2", [1.3e-8], **kw)
    for k in ("classification", "exponents", "amplitude"):
        np.testing.assert_array_equal(both.charts[1.3e-8].dataset[k].values, alone.charts[1.3e-8].dataset[k].values)


@pytest.mark.slow
def test_paper_quick_one_worker_equals_two(tmp_path):
    from pysweep.app.paper import reproduce_paper

    out = {}
    for w in (1, 2):
        r = reproduce_paper(tmp_path / f"w{w}", mode="quick", workers=w, only=("chart", "studies"), progress=False)
        out[w] = json.loads(json.dumps(r.numbers, default=float))
    assert out[1] == out[2]


def test_bifurcations_on_workers_alongside_the_charts_equal_serial(fmus):
    """With workers the study's bifurcation diagrams run on the pool next to the chart columns
    (``execution.submit``); the arrays equal the serial study's."""
    kw = dict(fmu=fmus["nondimensional"], omegas=[1.6, 1.75], F_values=[250.0, 350.0], n_transient=60,
              n_periods=10, n_lyapunov=60, bifurcation_omega=1.64, bifurcation_F=np.linspace(150, 400, 6),
              bifurcation_lyapunov={"n_periods": 60, "n_exponents": 2, "method": "floquet"})
    serial = parametric_study("krnl2", [1.3e-8, 2.7e-8], workers=1, **kw)
    parallel = parametric_study("krnl2", [1.3e-8, 2.7e-8], workers=2, **kw)
    for v in (1.3e-8, 2.7e-8):
        for d in ("forward", "backward"):
            a, b = serial.bifurcations[v][d], parallel.bifurcations[v][d]
            for k in ("amplitude", "final_state", "exponents", "period"):
                np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=f"{v} {d} {k}")
        assert serial.jumps[v]["forward"].first == parallel.jumps[v]["forward"].first
        np.testing.assert_array_equal(serial.charts[v].dataset["classification"].values,
                                      parallel.charts[v].dataset["classification"].values)
