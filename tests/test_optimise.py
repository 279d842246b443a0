"""The absorber optimiser (pysweep.optimise): a known optimum (Den Hartog's tuned mass damper),
the mass budget, the resumable store, and one tiny absorber run with its time-domain checks."""
import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pysweep.errors import InputError
from pysweep.execution import StoreMismatchError
from pysweep.optimise import (
    NOMINAL_DESIGN,
    BatchEvaluator,
    DesignSettings,
    DesignStore,
    mass_ratio,
    minimise,
    non_dominated,
    optimise_absorber,
)

MU = 0.005  # small: Den Hartog's damping formula is an approximation whose error grows with mu


def tmd_peak(design, mu=MU):
    """H-infinity norm max_w |X1/X_st| of an undamped primary (m = k = 1) with a linear tuned mass
    damper (mass mu, stiffness mu f^2, damping 2 zeta mu; Den Hartog's zeta = c/(2 m_a w_p)),
    from the closed-form receptance, maxima refined by a bounded scalar search."""
    f, z = design["f"], design["zeta"]
    k2, c2 = mu * f * f, 2 * z * mu

    def mag(w):
        a = k2 - mu * w * w + 1j * c2 * w
        return np.abs(a / ((1 - w * w) * a - mu * w * w * (k2 + 1j * c2 * w)))

    w = np.linspace(0.8, 1.2, 4001)
    m = mag(w)
    peaks = [i for i in range(1, len(w) - 1) if m[i] >= m[i - 1] and m[i] >= m[i + 1]]
    best = 0.0
    for i in peaks:
        r = minimize_scalar(lambda x: -mag(x), bounds=(w[i - 1], w[i + 1]), method="bounded",
                            options={"xatol": 1e-12})
        best = max(best, -r.fun)
    return {"peak": best}


def _tmd_task(item):
    design, _ = item
    return tmd_peak(design)


def test_den_hartog_optimum_found_by_the_optimiser():
    store = DesignStore(None, {"oracle": "den hartog"})
    ev = BatchEvaluator(_tmd_task, store, ("f", "zeta"))
    res = minimise(ev, lambda r: r["peak"], [(0.8, 1.1), (0.01, 0.2)], seed=3, maxiter=200, popsize=15,
                   tol=1e-12)
    f, z = res.x
    f_dh = 1 / (1 + MU)
    z_dh = math.sqrt(3 * MU / (8 * (1 + MU) ** 3))
    assert abs(f / f_dh - 1) < 0.01
    assert abs(z / z_dh - 1) < 0.01
    # the exact H-infinity optimum (Nishihara & Asami 2002; their damping ratio is c/(2 m_a w_a),
    # i.e. zeta/f here): the optimiser converged to it, far inside Den Hartog's 1 %
    z_exact = 0.25 * math.sqrt((8 + 9 * MU - 4 * math.sqrt(4 + 3 * MU)) / (1 + MU))
    assert abs((z / f) / z_exact - 1) < 1e-3


def _run_dh(path, max_evaluations=None):
    store = DesignStore(path, {"oracle": "den hartog", "mu": MU})
    ev = BatchEvaluator(_tmd_task, store, ("f", "zeta"), max_evaluations=max_evaluations)
    res = minimise(ev, lambda r: r["peak"], [(0.8, 1.1), (0.01, 0.2)], seed=5, maxiter=15, popsize=8)
    return res, ev, store


def test_store_resumes_after_a_kill_with_identical_result(tmp_path):
    path = tmp_path / "designs.jsonl"
    ref, ev_ref, _ = _run_dh(tmp_path / "ref.jsonl")
    with pytest.raises(KeyboardInterrupt):
        _run_dh(path, max_evaluations=70)  # stopped part-way (as by Ctrl-C / kill)
    with open(path, "a") as fh:
        fh.write('{"key": "torn')  # a line torn by the kill is ignored
    res, ev, store = _run_dh(path)
    assert store.n_resumed > 0
    assert ev.n_evaluated == ev_ref.n_evaluated - store.n_resumed
    np.testing.assert_array_equal(res.x, ref.x)
    with pytest.raises(StoreMismatchError):
        DesignStore(path, {"oracle": "den hartog", "mu": 0.01})


def test_non_dominated_and_mass_budget():
    P = np.array([[1, 2, 3], [2, 1, 3], [2, 2, 3], [1, 2, 3], [np.inf, 0, 0]], float)
    assert non_dominated(P).tolist() == [True, True, False, False, False]
    assert mass_ratio(NOMINAL_DESIGN) == pytest.approx(0.034 / 1.749, rel=1e-3)  # m_N = 0.02 m_H
    with pytest.raises(InputError, match="mass_budget"):
        DesignSettings(mass_budget=0.0)
    with pytest.raises(InputError, match="bounds"):
        DesignSettings(bounds=(("zeta3", (0.03, 0.01)),))


def test_tiny_absorber_optimisation_checks_every_front_design(tmp_path):
    s = DesignSettings(F=(0.0, 400.0, 6), Omega=(1.5, 1.9, 3), n_harmonics=1, h_max=0.3,
                       bounds=(("krnl2", (1.0e-8, 3.0e-8)), ("zeta3", (0.005, 0.02))), mass_budget=0.03)
    res = optimise_absorber(s, store=tmp_path / "d.jsonl", objectives=("a_hw",), maxiter=1, popsize=3,
                            pareto_generations=1, pareto_population=6)
    assert res.front and res.success, res.message
    for r in res.front + [res.nominal]:
        chk = r["check"]
        assert chk["td_a_hw"] > 0 and np.isfinite(chk["td_onset_F"])
        assert chk["class_agrees"]
        if chk["hbm_periodic_at_operating_point"]:
            assert chk["a_hw_rel_diff"] < 1e-3
    summary = res.summary()
    assert "front_checked" in summary and summary["n_front"] == len(res.front)
    json.dumps(summary, default=float)
    # one objective: the front is the design of least a_hw among all evaluated (DE + NSGA-II + nominal)
    least = min(r["result"]["a_hw"] for r in res.designs if r["result"]["status"] == 0)
    assert [r["result"]["a_hw"] for r in res.front] == [least]
    assert res.best["a_hw"]["result"]["a_hw"] >= least
    again = optimise_absorber(s, store=tmp_path / "d.jsonl", objectives=("a_hw",), maxiter=1, popsize=3,
                              pareto_generations=1, pareto_population=6)
    assert again.n_evaluated == 0 and again.n_resumed == len(res.designs)


def test_cli_optimise_bad_input_is_a_clear_error(tmp_path, capsys):
    from pysweep.cli import main

    for argv, word in ((["--bound", "zeta3=0.1"], "--bound"), (["--operating-point", "100"], "operating-point"),
                       (["--mass-budget", "2"], "mass_budget"), (["--objectives", "speed"], "speed"),
                       (["--bound", "zeta3=0.03:0.01"], "bounds")):
        assert main(["optimise", "--out", str(tmp_path)] + argv) == 2
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err and err.startswith("pysweep optimise: error:"), err
    assert not (tmp_path / "designs.jsonl").exists()
