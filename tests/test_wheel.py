"""The distribution works without the source tree.

Builds the sdist and, from it, the wheel (``python -m build``, PEP 517, isolated), installs the
wheel into a fresh virtual environment (the plain install: no extras, so no Dask) and runs the
shipped model's main commands from an empty directory (no source tree reachable), then uninstalls
it. The sdist carries the whole test suite, and its own tests run from the unpacked sdist. Takes
a few minutes (the fresh venv's dependencies come from pip's cache or the package registry)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (wheel,) = out.glob("*.whl")
    (sdist,) = out.glob("*.tar.gz")
    return wheel, sdist


def test_wheel_holds_one_top_level_package_and_its_data(dists):
    wheel, _ = dists
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"pysweep"}
    for required in ("pysweep/toolchain/modelica/NVAI/HIMHASNVAINondimensional.mo",
                     "pysweep/toolchain/csrc/fmi2/fmi2_glue.c", "pysweep/toolchain/csrc/common/dopri5.c"):
        assert required in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert not any(n.endswith((".so", ".fmu", ".pyc")) for n in names)


def test_sdist_holds_the_sources(dists):
    _, sdist = dists
    with tarfile.open(sdist) as tf:
        names = {n.split("/", 1)[1] for n in tf.getnames() if "/" in n}
    for required in ("setup.py", "pyproject.toml", "LICENSE", "README.md", "fmu/fmi2/fmi2_glue.c",
                     "modelica/NVAI/HIMHASNVAI.mo", "pysweep/toolchain/builder.py"):
        assert required in names, required


def _tracked(root: Path, folder: str) -> set[str]:
    """The files of ``folder`` in the repository (git's list when there is one, else the tree)."""
    proc = subprocess.run(["git", "ls-files", folder], cwd=root, capture_output=True, text=True)
    if proc.returncode == 0 and proc.stdout.strip():
        return set(proc.stdout.split())
    return {p.relative_to(root).as_posix() for p in (root / folder).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def test_sdist_holds_the_whole_test_suite_and_its_tests_run(dists, tmp_path):
    _, sdist = dists
    with tarfile.open(sdist) as tf:
        tf.extractall(tmp_path, filter="data")
    (root,) = tmp_path.iterdir()
    shipped = {p.relative_to(root).as_posix() for p in (root / "tests").rglob("*") if p.is_file()}
    missing = _tracked(ROOT, "tests") - shipped
    assert not missing, f"the sdist lacks {sorted(missing)}"
    assert {"run", ".ci/run", "benchmarks/bench_paper.py"} <= {p.relative_to(root).as_posix()
                                                               for p in root.rglob("*") if p.is_file()}
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    where = subprocess.run([sys.executable, "-c", "import pysweep; print(pysweep.__file__)"], cwd=root, env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(root)), where  # the sdist's own sources, not this checkout's

    def pytest(*args):
        return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args], cwd=root, env=env,
                              capture_output=True, text=True, timeout=900)

    here = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--collect-only", "-q"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    there = pytest("--collect-only", "-q")
    assert there.returncode == 0, there.stdout[-3000:] + there.stderr[-3000:]
    def collected(stdout):  # "775/778 tests collected (3 deselected)", without the time
        return [ln.split(" in ")[0] for ln in stdout.splitlines() if " collected" in ln]

    assert collected(there.stdout) == collected(here.stdout) != [], (collected(there.stdout), collected(here.stdout))
    ran = pytest("-q", "tests/cli/test_startup.py", "tests/test_imports.py::test_no_import_cycle",
                 "tests/cli/test_bad_input.py::test_debug_shows_the_traceback")
    assert ran.returncode == 0 and " passed" in ran.stdout, ran.stdout[-3000:] + ran.stderr[-3000:]


def test_metadata_states_tested_ranges_classifiers_and_authors(dists):
    wheel, _ = dists
    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    requires = [ln.split(":", 1)[1].strip() for ln in meta.splitlines() if ln.startswith("Requires-Dist:")]
    plain = [r for r in requires if "extra ==" not in r]
    by_name = {r.split(">")[0].split("=")[0].split("<")[0].strip().lower(): r for r in plain}
    assert by_name["rumoca"].replace(" ", "") == "rumoca==0.10.2"  # pinned: its output is the FMU's source
    for name in ("fmpy", "casadi"):
        assert ">=" in by_name[name] and "<" in by_name[name] and "==" not in by_name[name], by_name[name]
    assert "distributed" not in by_name and "dask" not in by_name  # only the dask extra needs them
    assert any(r.startswith("distributed") and "extra == \"dask\"" in r for r in requires), requires
    assert any(ln.startswith("Author") for ln in meta.splitlines())
    classifiers = [ln for ln in meta.splitlines() if ln.startswith("Classifier:")]
    assert len(classifiers) >= 8 and any("Topic :: Scientific/Engineering" in c for c in classifiers)


def test_installed_wheel_runs_from_an_empty_directory(dists, tmp_path):
    wheel, _ = dists
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    exe = env_dir / "bin" / "pysweep"
    pip = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True,
                         timeout=900)
    assert pip.returncode == 0, pip.stderr[-3000:]
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PYSWEEP_CACHE_DIR"] = str(tmp_path / "cache")

    def run(*args, timeout=600):
        proc = subprocess.run([str(exe), *args], cwd=work, env=env, capture_output=True, text=True, timeout=timeout)
        assert proc.returncode == 0, f"pysweep {' '.join(args)}: {proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        return proc.stdout

    location = subprocess.run([str(py), "-c", "import pysweep, sys; print(pysweep.__file__)"], cwd=work,
                              env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert location.startswith(str(env_dir)), location  # the installed copy, not the source tree
    assert run("--version").strip().startswith("pysweep ")
    assert "built" in run("build")
    assert list((tmp_path / "cache").glob("*.fmu"))
    run("simulate", "--set", "F=100", "--stop-time", "50", "--out", "r.nc", "--figure", "r.png")
    assert (work / "r.nc").stat().st_size > 0
    out = json.loads(run("lyapunov", "--set", "F=100", "--n-transient", "50", "--n-periods", "100", "--json"))
    assert out["classification"] == "periodic"
    run("frf", "--set", "F=100", "--Omega", "1.5:1.8:4", "--no-sweep", "--n-harmonics", "3", "--out", "frf.nc", "--figure", "frf.png")
    assert (work / "frf.nc").stat().st_size > 0
    # the plain install has no Dask: local charts run, a scheduler is refused naming the extra
    has = subprocess.run([str(py), "-c", "import importlib.util as u; print(u.find_spec('distributed') is None)"],
                         cwd=work, env=env, capture_output=True, text=True).stdout.strip()
    assert has == "True"
    run("chart", "--F", "100:200:2", "--Omega", "1.6:1.7:2", "--n-transient", "20", "--n-periods", "8",
        "--n-lyapunov", "40", "--out", "chart")
    assert (work / "chart" / "chart.png").stat().st_size > 0
    refused = subprocess.run([str(exe), "chart", "--scheduler", "tcp://127.0.0.1:8786", "--out", "chart2"], cwd=work,
                             env=env, capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "pip install 'pysweep-fmu[dask]'" in refused.stderr, refused.stderr
    assert not (work / "chart2").exists()

    un = subprocess.run([str(py), "-m", "pip", "uninstall", "-y", "pysweep-fmu"], capture_output=True, text=True)
    assert un.returncode == 0, un.stderr
    left = subprocess.run([str(py), "-c", "import importlib.util as u; print(u.find_spec('pysweep'))"], cwd=work,
                          env=env, capture_output=True, text=True).stdout.strip()
    assert left == "None"
    site = next((env_dir / "lib").glob("python*/site-packages"))
    assert not list(site.glob("pysweep*")), list(site.glob("pysweep*"))
