"""``pysweep frf --fmu`` / ``pysweep stability --fmu``: the harmonic balance runs on the given FMU's
Model Exchange interface (not the built-in model), refuses a missing path, a non-FMU and a
co-simulation-only FMU with exit 2, and says which equations it used."""
import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pysweep.cli import main

ZETA, GAMMA, F = 0.05, 0.1, 1.0


def G(A, W):
    """Classical single-harmonic Duffing relation (independent oracle), 0 on the H = 1 curve."""
    return ((1 - W ** 2) * A + 0.75 * GAMMA * A ** 3) ** 2 + (2 * ZETA * W * A) ** 2 - F ** 2


def dG(A, W):
    return (2 * ((1 - W ** 2) * A + 0.75 * GAMMA * A ** 3) * ((1 - W ** 2) + 2.25 * GAMMA * A ** 2)
            + 2 * (2 * ZETA * W) ** 2 * A)


def _run(argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(argv)
    return rc, buf.getvalue()


def test_frf_on_the_duffing_fmu_reproduces_the_analytic_curve(fmus, tmp_path):
    out = tmp_path / "frf.nc"
    rc, text = _run(["frf", "--fmu", str(fmus["duffing"]), "--set", f"zeta={ZETA}", "--set", f"gamma={GAMMA}",
                     "--set", f"F={F}", "--Omega", "0.8:1.6:4", "--n-harmonics", "1", "--n-transient", "50",
                     "--n-periods", "5", "--out", str(out), "--json"])
    summary = json.loads(text)
    assert rc == 0, summary
    assert summary["equations"].startswith("FMU ") and "Model Exchange" in summary["equations"]
    ds = xr.open_dataset(out)
    assert json.loads(ds.attrs["settings"])["equations"] == summary["equations"]
    W = ds["Omega"].values
    X = ds["coefficients"].values  # (point, coefficient, state)
    A = np.hypot(X[:, 1, 0], X[:, 2, 0])
    far = np.abs(dG(A, W)) > 1e-3
    rel = np.abs(G(A, W)[far] / dG(A, W)[far]) / A[far]
    print(f"frf --fmu Duffing: {len(W)} points, max relative amplitude error {rel.max():.2e}")
    assert len(W) > 20 and W.min() <= 0.8 + 1e-9 and W.max() >= 1.6 - 1e-9
    assert rel.max() < 1e-8
    # the model's resonance peak (A_max ≈ F/(2ζ) for the linear part, bent by γ) is on the FMU's curve,
    # which the built-in NVAI model (amplitudes ~1e2) could not produce
    assert 1.0 < A.max() < 10.0
    assert summary["analysis_status"] == 0 and set(summary["sweeps_status"].values()) == {0}


@pytest.mark.parametrize("command", ["frf", "stability"])
def test_missing_or_bad_fmu_exits_2(command, tmp_path):
    not_zip = tmp_path / "x.fmu"
    not_zip.write_text("not a zip")
    for path in (tmp_path / "missing.fmu", not_zip, tmp_path):
        r = subprocess.run([sys.executable, "-m", "pysweep", command, "--fmu", str(path),
                            "--out", str(tmp_path / "o.nc")], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") <= 4 and "Traceback" not in r.stderr and str(path) in r.stderr
    assert not (tmp_path / "o.nc").exists()


def test_cosimulation_only_fmu_is_refused(tmp_path):
    src = Path(__file__).resolve().parents[1] / "data" / "ThirdPartyOscillator.py"
    exe = Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(exe), "build", "-f", str(src), "-d", str(tmp_path)], check=True, capture_output=True)
    fmu = next(tmp_path.glob("*.fmu"))
    r = subprocess.run([sys.executable, "-m", "pysweep", "stability", "--fmu", str(fmu),
                        "--out", str(tmp_path / "o.nc")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Model Exchange" in r.stderr, r.stderr


def test_stability_on_the_fmu_equals_the_generated_model(fmus, duffing_functions, tmp_path):
    """Same chart (classes identical, |μ_dom| to 1e-6: the FMU's Jacobian is by differences or
    directional derivatives) from the FMU's ME interface and from the generated functions."""
    from pysweep.charts.stability_chart import stability_chart
    from pysweep.equations.modelfunctions import fmu_functions

    grid = dict(F=np.linspace(0, 2.0, 6), Omega=np.array([1.2, 1.5]), parameters={"zeta": ZETA, "gamma": GAMMA})
    fm = fmu_functions(fmus["duffing"])
    a = stability_chart(fm, **grid)
    b = stability_chart(duffing_functions, **grid)
    fm.close()
    assert a.settings["equations"].startswith("FMU ") and b.settings["equations"].startswith("model ")
    assert np.array_equal(a.n_solutions, b.n_solutions) and np.array_equal(a.n_stable, b.n_stable)
    assert np.nanmax(np.abs(a.dominant - b.dominant)) < 1e-6


def test_frf_with_failed_sweeps_exits_1(fmus, tmp_path):
    """Negative damping: the HBM branch exists (an unstable periodic solution), the time-domain
    sweeps diverge; the result reports the failed sweep and the command exits 1 (issue 9)."""
    rc, text = _run(["frf", "--fmu", str(fmus["duffing"]), "--set", "zeta=-0.5", "--set", "F=1",
                     "--Omega", "0.8:1.6:3", "--n-harmonics", "1", "--n-transient", "200", "--n-periods", "5",
                     "--out", str(tmp_path / "frf.nc"), "--json"])
    summary = json.loads(text)  # FMU log lines go to stderr: stdout is the JSON alone
    assert summary["success"]  # the HBM branch itself
    assert rc == 1 and summary["analysis_status"] == 2
    assert "failed" in summary["analysis_message"] and -1 in summary["sweeps_status"].values()
