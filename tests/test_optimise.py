"""The absorber optimiser (pysweep.optimise): a known optimum (Den Hartog's tuned mass damper),
the mass budget, the resumable store, and one tiny absorber run with its time-domain checks."""
import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pysweep.optimise import (NOMINAL_DESIGN, BatchEvaluator, DesignSettings, DesignStore, mass_ratio, minimise,
                              non_dominated, optimise_absorber)
from pysweep.errors import InputError
from pysweep.execution import StoreMismatchError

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
