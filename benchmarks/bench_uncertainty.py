"""Benchmark: the calibrated Lyapunov uncertainty (issue 22, section 3), in one run:

1. calibration: estimate, stated uncertainty U and true error against independent oracles (Van der
   Pol's Floquet exponent through ME, Lorenz against Viswanath's values, the damped linear
   oscillator, the NVAI's periodic point against its Floquet exponents, two tori against λ1 = 0)
   and, for chaos, the coverage of 500-period segments against a 20 000-period variational run;
2. cost: a Lyapunov chart (``--omegas`` x ``--F`` points, the paper's full-mode settings: 300
   transient + 50 recorded + 1000 exponent periods, serial) with the default budget (undecided
   points averaged longer, up to 8000 periods) against the same chart with the budget switched
   off (``max_lyapunov = n_lyapunov``: the classes the 1000-period spectra give, undecided where
   they cannot decide): CPU and wall seconds side by side, cells per class.

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_uncertainty.py [--omegas 13] [--F 21]
(measure on a quiet machine; other work inflates both columns).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

OMEGA = 1.6903


def _row(name, est, u, err):
    f = " ".join
    print(f"{name:38s} λ [{f(f'{x:+.5f}' for x in est)}]  U [{f(f'{x:.2g}' for x in u)}]  "
          f"|err| [{f(f'{x:.2g}' for x in err)}]  max |err|/U {np.max(np.asarray(err) / np.asarray(u)):.2f}")


def calibration():
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import floquet_spectrum, lyapunov_spectrum
    from pysweep.timedomain.periodic import periodic_orbit
    from pysweep.timedomain.sweep import sweep
    from pysweep.timedomain.variational import variational_spectrum
    from pysweep.toolchain import build_fmu
    from tests.vanderpol_fmu import build_vanderpol_fmu

    print("== calibration: estimate, stated uncertainty U, true error")
    import tempfile

    vdp = build_vanderpol_fmu(Path(tempfile.mkdtemp(prefix="vdp-")))
    with FMUSystem(vdp) as s:
        for period, n in ((1.0, 1000), (1.0, 4000), (0.5, 2000), (2.0, 1000)):
            r = lyapunov_spectrum(s, period=period, n_transient=50, n_periods=n)
            _row(f"Van der Pol ME, period {period:g} x {n}", r.state_exponents, r.uncertainty,
                 np.abs(r.state_exponents - [0.0, -1.059377]))
    with FMUSystem(build_fmu("lorenz").path) as s:
        r = lyapunov_spectrum(s, period=0.1, n_transient=100, n_periods=10000)
        _row("Lorenz, dt 0.1 x 10000 (Viswanath)", r.exponents, r.uncertainty,
             np.abs(r.exponents - [0.9056, 0.0, -14.5723]))
    for c, exact in ((5.0, [-1.0, -4.0]), (0.2, [-0.1, -0.1])):
        with FMUSystem(build_fmu("linear").path, parameters=dict(m=1.0, c=c, k=4.0, F=1.0, omega=1.5)) as s:
            r = lyapunov_spectrum(s, n_transient=0, n_periods=100, dt=0.5)
            f = floquet_spectrum(periodic_orbit(s, np.zeros(2), 2 * np.pi / 1.5))
        _row(f"linear oscillator c={c:g}, twin", r.state_exponents, r.uncertainty[1:], np.abs(r.state_exponents - exact))
        _row(f"linear oscillator c={c:g}, Floquet", f.state_exponents, f.uncertainty[1:],
             np.abs(f.state_exponents - exact))
    nvai = build_fmu("nondimensional").path
    with FMUSystem(nvai) as s:
        for F, n_pts in ((100.0, 11), (250.0, 26), (300.0, 31)):
            x = sweep(s, np.linspace(0, F, n_pts), "F", omega=OMEGA, n_transient=300, n_periods=1).transient_state[-1]
            s.set_parameters(F=F, Omega=OMEGA)
            r = lyapunov_spectrum(s, state=x, omega=OMEGA, n_transient=0, n_periods=1000, n_exponents=2)
            lam, u = r.state_exponents, np.delete(r.uncertainty, r.phase_index)
            if F == 100.0:
                truth = floquet_spectrum(periodic_orbit(s, x, 2 * np.pi / OMEGA)).state_exponents[:2]
            else:
                truth = np.array([0.0, np.nan])  # a torus: λ1 = 0; λ2 unknown
            err = np.abs(lam - truth)
            keep = np.isfinite(err)
            _row(f"NVAI F={F:g} ({r.classification}, {r.settings['n_periods_averaged']:g} per.)", lam[keep], u[keep],
                 err[keep])
        x = sweep(s, np.linspace(0, 7900, 80), "F", omega=OMEGA, n_transient=300, n_periods=1).transient_state[-1]
        s.set_parameters(F=7900.0, Omega=OMEGA)
        r = variational_spectrum(s, state=x, omega=OMEGA, n_periods=20000, max_periods=20000, n_exponents=2)
    from pysweep.timedomain.classes import batch_means, statistical_part, window_part

    T = 2 * np.pi / OMEGA
    logs = np.diff(np.vstack([np.zeros(2), r.history * (T * np.arange(1, r.n_intervals + 1))[:, None]]), axis=0)
    truth = logs.sum(axis=0) / (len(logs) * T)
    seg = logs.reshape(40, 500, 2)
    est = seg.sum(axis=1) / (500 * T)
    u = np.array([statistical_part(batch_means(g, T, 10)) + window_part(g, T) for g in seg])
    ratio = np.abs(est - truth) / u
    print(f"NVAI F=7900 chaos: 40 segments of 500 periods vs 20000: coverage λ1 {np.mean(ratio[:, 0] <= 1):.3f}, "
          f"λ2 {np.mean(ratio[:, 1] <= 1):.3f}; median |err|/U {np.median(ratio, axis=0).round(2).tolist()}")


def cost(n_om: int, n_F: int):
    from pysweep.charts.lyapunov_chart import CODES, lyapunov_chart
    from pysweep.toolchain import build_fmu

    fmu = build_fmu("nondimensional").path
    print(f"\n== cost: {n_om} x {n_F} chart, 300 + 50 + 1000 periods per point, serial")
    out = {}
    for name, budget in (("default budget (8000)", None), ("no lengthening (1000)", 1000)):
        t0, c0 = time.perf_counter(), time.process_time()
        ch = lyapunov_chart(fmu, omegas=np.linspace(1.4, 2.0, n_om), F_values=np.linspace(0, 500, n_F),
                            n_transient=300, n_periods=50, n_lyapunov=1000, max_lyapunov=budget, workers=1)
        out[name] = (time.perf_counter() - t0, time.process_time() - c0, ch)
    base = out["no lengthening (1000)"][1]
    for name, (wall, cpu, ch) in out.items():
        cls = ch.dataset["classification"].values
        counts = {CODES[c]: int((cls == c).sum()) for c in CODES if (cls == c).any()}
        print(f"{name:24s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  ({cpu / base:.2f}x)  methods "
              f"{ch.summary()['lyapunov_methods']}  classes {counts}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--omegas", type=int, default=13)
    p.add_argument("--F", type=int, default=21)
    p.add_argument("--no-calibration", action="store_true")
    a = p.parse_args()
    if not a.no_calibration:
        calibration()
    cost(a.omegas, a.F)


if __name__ == "__main__":
    main()
