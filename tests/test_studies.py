"""Parametric studies: every chart of a study is computed with its full parameter set, so the
result is the same on one worker (serial, instances reused across the studies) as on two."""
import json

import numpy as np
import pytest

from pysweep.studies import parametric_study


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
    from pysweep.paper import reproduce_paper

    out = {}
    for w in (1, 2):
        r = reproduce_paper(tmp_path / f"w{w}", mode="quick", workers=w, only=("chart", "studies"), progress=False)
        out[w] = json.loads(json.dumps(r.numbers, default=float))
    assert out[1] == out[2]
