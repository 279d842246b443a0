"""The absorber optimiser (pysweep.app.optimise): a known optimum (Den Hartog's tuned mass damper),
the mass budget, the design store (pysweep.app.design_store: resumable, locked, checksummed, every
corruption recomputed or refused), and one tiny absorber run with its time-domain checks."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pysweep.app.design_store import record_checksum
from pysweep.app.optimise import (
    NOMINAL_DESIGN,
    BatchEvaluator,
    DesignSettings,
    DesignStore,
    design_key,
    mass_ratio,
    minimise,
    non_dominated,
    optimise_absorber,
    plan_evaluations,
)
from pysweep.errors import InputError, UnknownNameError
from pysweep.runner.execution import StoreCorruptError, StoreInUseError, StoreMismatchError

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


def _tmd_task(task):
    return tmd_peak(task.design)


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
    with DesignStore(path, {"oracle": "den hartog", "mu": MU}) as store:  # the lock is released on any exit
        ev = BatchEvaluator(_tmd_task, store, ("f", "zeta"), max_evaluations=max_evaluations)
        res = minimise(ev, lambda r: r["peak"], [(0.8, 1.1), (0.01, 0.2)], seed=5, maxiter=15, popsize=8)
    return res, ev, store


def test_store_resumes_after_a_kill_with_identical_result(tmp_path):
    path = tmp_path / "designs.jsonl"
    ref, ev_ref, _ = _run_dh(tmp_path / "ref.jsonl")
    with pytest.raises(KeyboardInterrupt):
        _run_dh(path, max_evaluations=70)  # stopped part-way (as by Ctrl-C / kill)
    with open(path, "a") as fh:
        fh.write('{"key": "torn')  # a line torn by the kill is dropped (and set aside)
    res, ev, store = _run_dh(path)
    assert store.n_resumed > 0 and store.rejected == [f"line {store.n_resumed + 2}: torn by a kill"]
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


# small and cheap: 6 F values to 500, the onset searched to 1000 (H = 3 is accurate there; near the
# machine's own onset at F ≈ 2000 it is not, which the default H = 5 is)
TINY = DesignSettings(F=(0.0, 500.0, 6), Omega=(1.5, 1.9, 3), n_harmonics=3, h_max=0.1, onset_F_max=1000.0,
                      bounds=(("krnl2", (1.0e-8, 3.0e-8)), ("zeta3", (0.005, 0.03))), mass_budget=0.03)
TINY_RUN = dict(objectives=("a_hw",), maxiter=1, popsize=1, pareto_generations=1, pareto_population=4)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("tiny") / "d.jsonl"
    return path, optimise_absorber(TINY, store=path, **TINY_RUN)


def test_tiny_absorber_optimisation_checks_every_front_design(tiny_run, tmp_path):
    path, res = tiny_run
    assert res.front and res.success, res.message
    assert res.summary()["front_checked"]
    for r in res.front + [res.nominal]:
        chk = r["check"]
        assert chk["checked"] and chk["td_a_hw"] > 0
        assert len(chk["td_onset_by_column"]) == 3 and chk["columns_agree"]  # every Ω column, not one
        assert chk["a_hw_rel_diff"] < 2e-3 + chk["td_a_hw_uncertainty"] + r["result"]["a_hw_uncertainty"]
    # the onset is searched beyond the chart's F = 500: the nominal design loses stability inside
    # the chart, other designs only beyond it or not below the cap (then reported as "> 1000")
    assert res.nominal["result"]["onset_F"] < 500 and not res.nominal["result"]["onset_capped"]
    onsets = [r["result"] for r in res.designs if r["result"]["status"] == 0]
    assert any(r["onset_F"] > 500 for r in onsets) and len({round(r["onset_F"], 6) for r in onsets}) > 1
    for r in onsets:
        assert r["onset_capped"] == (r["onset_F"] == 1000.0)
        assert len(r["onset_by_column"]) == 3 and len(r["unsafe_cells"]) == 6
    capped = [row for row in res.table() if row["onset_capped"]]
    assert all(row["onset_F"] == 1000.0 and row["td_onset_F"] is None for row in capped if "td_onset_F" in row)
    assert all("> 1000" in line for line in res.table_markdown().splitlines() if "| True |" in line
               and any(f"| {row['design']} |" in line for row in capped))
    summary = res.summary()
    assert summary["n_front"] == len(res.front)
    json.dumps(summary, default=float)
    # one objective: the front is the design of least a_hw (at the handle) among all evaluated
    least = min(r["result"]["a_hw"] for r in res.designs if r["result"]["status"] == 0)
    assert [r["result"]["a_hw"] for r in res.front] == [least]
    assert res.best["a_hw"]["result"]["a_hw"] >= least
    assert res.nominal["result"]["a_hw"] == pytest.approx(469.78, rel=1e-4)  # the handle, not the hand-arm mass
    again = optimise_absorber(TINY, store=path, **TINY_RUN)
    assert again.n_evaluated == 0 and again.n_resumed == len(res.designs) and not again.store_rejected


def _lines(path):
    return path.read_text().splitlines()


def test_a_forged_value_is_never_reported(tiny_run, tmp_path):
    # a_hw of the front design set to 1.0 with a valid checksum (a forger who knows the format):
    # its own time-domain re-check contradicts it, it is re-evaluated and replaced, never reported
    path, res = tiny_run
    forged = tmp_path / "forged.jsonl"
    lines = _lines(path)
    digest = json.loads(lines[0])["checksum"]
    key = design_key(res.front[0]["design"])
    out = [lines[0]]
    for ln in lines[1:]:
        rec = json.loads(ln)
        if rec["key"] == key:
            rec["result"]["a_hw"] = 1.0
            rec["checksum"] = record_checksum(digest, rec["key"], rec["design"], rec["result"])
        out.append(json.dumps(rec))
    forged.write_text("\n".join(out) + "\n")
    again = optimise_absorber(TINY, store=forged, **TINY_RUN)
    reported = [row["a_hw handle"] for row in again.table()]
    assert 1.0 not in reported and again.recomputed == [key]
    assert again.front[0]["result"]["a_hw"] == pytest.approx(res.front[0]["result"]["a_hw"], rel=1e-12)
    assert again.front[0]["check"]["checked"]
    # the same edit without a valid checksum: dropped on reading, recomputed, set aside
    rec = json.loads(lines[1])
    rec["result"]["a_hw"] = 1.0
    edited = tmp_path / "edited.jsonl"
    edited.write_text("\n".join([lines[0], json.dumps(rec)] + lines[2:]) + "\n")
    third = optimise_absorber(TINY, store=edited, **TINY_RUN)
    assert third.n_evaluated == 1 and "checksum" in third.store_rejected[0]
    assert 1.0 not in [r["result"]["a_hw"] for r in third.designs]
    assert (tmp_path / "edited.jsonl.rejected").read_text().strip() == json.dumps(rec)


def _dh_store(path, n=4):
    with DesignStore(path, {"oracle": "den hartog"}) as st:
        for i in range(n):
            d = {"f": 0.9 + 0.01 * i, "zeta": 0.05}
            st.append(d, tmd_peak(d))
            assert st.get(d) == tmd_peak(d)
    return _lines(path)


@pytest.mark.parametrize("bad", ['{"x": 1}', "[1, 2]", '"text"', "null", "42",
                                 '{"key": "k", "design": [1], "result": {}, "checksum": "c"}',
                                 '{"key": "k", "design": {"f": 1}, "result": 3, "checksum": "c"}'])
def test_malformed_records_are_dropped_and_recomputed(tmp_path, bad):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    path.write_text("\n".join(lines[:2] + [bad] + lines[2:]) + "\n")
    st = DesignStore(path, {"oracle": "den hartog"})
    assert st.n_resumed == 4 and st.rejected == ["line 3: not a design record"]
    st.close()
    assert _lines(path) == lines  # rewritten without it
    assert (tmp_path / "d.jsonl.rejected").read_text() == bad + "\n"


@pytest.mark.parametrize("head", ["[1, 2]", '{"x": 1}', "not json", ""])
def test_a_file_that_is_not_a_design_store_is_never_touched(tmp_path, head):
    path = tmp_path / "precious.txt"
    path.write_text(head + "\nmy thesis\n")
    for fresh in (False, True):
        with pytest.raises(InputError, match="not a design store; nothing was changed or deleted"):
            DesignStore(path, {"oracle": "den hartog"}, fresh=fresh)
        with pytest.raises(InputError, match="not a design store"):
            optimise_absorber(TINY, store=path, fresh=fresh, **TINY_RUN)
    assert path.read_text() == head + "\nmy thesis\n"
    folder = tmp_path / "folder.jsonl"
    folder.mkdir()
    with pytest.raises(InputError, match="is a folder"):
        DesignStore(folder, {}, fresh=True)


def test_a_damaged_header_is_refused(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    head = json.loads(lines[0])
    for change in ({"settings": [1]}, {"checksum": "0" * 64}, {"version": None}):
        path.write_text("\n".join([json.dumps(dict(head, **change))] + lines[1:]) + "\n")
        with pytest.raises(StoreCorruptError):
            DesignStore(path, {"oracle": "den hartog"})
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(StoreMismatchError):
        DesignStore(path, {"oracle": "other"})


def test_duplicate_records_are_refused(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    rec = json.loads(lines[1])
    head = json.loads(lines[0])
    other = dict(rec, result={"peak": rec["result"]["peak"] * 2})
    other["checksum"] = record_checksum(head["checksum"], rec["key"], rec["design"], other["result"])
    path.write_text("\n".join(lines + [json.dumps(other)]) + "\n")  # the last one used to win
    st = DesignStore(path, {"oracle": "den hartog"})
    assert st.get(rec["design"]) is None and st.n_resumed == 3  # neither copy is trusted: recomputed
    assert any("2 times with different results" in r for r in st.rejected)
    with pytest.raises(ValueError, match="already stored"):
        st.append(json.loads(lines[2])["design"], {"peak": 0.0})
    st.close()
    path.write_text("\n".join(lines + [lines[1]]) + "\n")  # an identical copy: kept once
    with DesignStore(path, {"oracle": "den hartog"}) as st:
        assert st.n_resumed == 4 and st.get(rec["design"]) == rec["result"]


def test_the_store_is_locked(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    with DesignStore(path, {"oracle": "den hartog"}):
        with pytest.raises(StoreInUseError):
            DesignStore(path, {"oracle": "den hartog"})  # a second run
        with pytest.raises(StoreInUseError):
            DesignStore(path, {"oracle": "den hartog"}, fresh=True)  # --fresh during the run
        assert _lines(path) == lines
    code = ("import sys; from pysweep.app.design_store import DesignStore; from pysweep.runner.execution import StoreInUseError\n"
            "try:\n    DesignStore(sys.argv[1], {'oracle': 'den hartog'}, fresh=True)\nexcept StoreInUseError:\n"
            "    sys.exit(3)\n")
    with DesignStore(path, {"oracle": "den hartog"}):
        assert subprocess.run([sys.executable, "-c", code, str(path)]).returncode == 3  # another process
    assert _lines(path) == lines
    assert subprocess.run([sys.executable, "-c", code, str(path)]).returncode == 0  # released


def test_time_domain_boundaries_are_compared_within_one_step():
    from pysweep.app.optimise import _boundaries_agree, _probed

    grid = np.arange(0.0, 525.0, 25.0)
    values = _probed(grid, 314.1, 25.0, 500.0)  # a loss between two grid values is probed where it is
    assert {315.6625, 320.35, 339.1} <= set(np.round(values, 4)) and set(grid) <= set(values)
    assert _boundaries_agree(315.6625, 314.1, values, 25.0)
    assert not _boundaries_agree(None, 314.1, values, 25.0)  # the chart's loss not seen in the time domain
    assert not _boundaries_agree(200.0, 314.1, values, 25.0)  # lost far earlier
    assert not _boundaries_agree(250.0, None, values, 25.0)  # lost where the chart has no loss
    assert _boundaries_agree(None, 510.0, grid, 25.0) and _boundaries_agree(None, None, grid, 25.0)  # out of reach


def test_bad_run_arguments_are_refused_before_anything_is_written(tmp_path):
    path = tmp_path / "sub" / "d.jsonl"
    for kw, word in ((dict(popsize=0), "popsize"), (dict(seed=-1), "seed"), (dict(pareto_generations=-1), "generations"),
                     (dict(workers=0), "workers"), (dict(scheduler="xx://1"), "scheduler"),
                     (dict(pareto_population=10 ** 9), "design evaluations"), (dict(objectives=("speed",)), "speed")):
        with pytest.raises((InputError, UnknownNameError), match=word):
            optimise_absorber(TINY, store=path, **dict(TINY_RUN, **kw))
    assert not (tmp_path / "sub").exists()
    assert plan_evaluations(4, maxiter=4, popsize=4, pareto_generations=4, pareto_population=12) == 3 * 16 * 5 + 48 + 1


def test_cli_optimise_bad_input_is_a_clear_error(tmp_path, capsys):
    from pysweep.cli import main

    precious = tmp_path / "precious.txt"
    precious.write_text("my thesis\n")
    out = tmp_path / "out"
    for argv, word in ((["--bound", "zeta3=0.1"], "--bound"), (["--operating-point", "100"], "operating-point"),
                       (["--mass-budget", "2"], "mass_budget"), (["--objectives", "speed"], "speed"),
                       (["--bound", "zeta3=0.03:0.01"], "bounds"), (["--popsize", "0"], "popsize"),
                       (["--workers", "0"], "workers"), (["--scheduler", "xx://1"], "scheduler"),
                       (["--seed", "-1"], "seed"), (["--generations", "-1"], "generations"),
                       (["--population", "1e9"], "design evaluations"), (["--population", "1.5"], "whole number"),
                       (["--fresh", "--store", str(precious)], "store"), (["--store", str(precious)], "store"),
                       (["--onset-F-max", "100"], "onset_F_max")):
        assert main(["optimise", "--out", str(out)] + argv) == 2, argv
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err and err.startswith("pysweep optimise: error:"), err
        assert len(err.strip().splitlines()) == 1, err
    assert not out.exists() and precious.read_text() == "my thesis\n"


# -- hostile files around a design store (the lock, its side files, pathological JSON) -----------

@pytest.mark.parametrize("fresh", [False, True])
def test_a_deeply_nested_header_is_refused_in_one_line(tmp_path, fresh):
    path = tmp_path / "deep.jsonl"
    path.write_text('{"kind": "pysweep design store", "x": ' + "[" * 200_000 + "]" * 200_000 + "}\n")
    before = path.read_bytes()
    with pytest.raises(InputError, match="not a design store; nothing was changed or deleted"):
        DesignStore(path, {"oracle": "den hartog"}, fresh=fresh)
    assert path.read_bytes() == before


@pytest.mark.parametrize("bad", ["[" * 200_000 + "]" * 200_000,
                                 '{"key": "k", "design": {"f": 1' + "0" * 400 + '}, "result": {}, "checksum": "c"}'])
def test_a_pathological_record_is_dropped_and_recomputed(tmp_path, bad):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    path.write_text("\n".join(lines[:2] + [bad] + lines[2:]) + "\n")
    with DesignStore(path, {"oracle": "den hartog"}) as st:
        assert st.n_resumed == 4 and len(st.rejected) == 1 and st.rejected[0] in ("line 3: not JSON", "line 3: not a design record")
    assert _lines(path) == lines and (tmp_path / "d.jsonl.rejected").read_text() == bad + "\n"


def test_a_symlinked_lock_file_is_refused_and_its_target_kept(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    precious = tmp_path / "precious.txt"
    precious.write_text("my thesis\n")
    (tmp_path / ".d.jsonl.lock").symlink_to(precious)
    with pytest.raises(InputError, match="lock file .* is a symbolic link"):
        DesignStore(path, {"oracle": "den hartog"})
    assert precious.read_text() == "my thesis\n" and _lines(path) == lines


def test_a_foreign_file_as_lock_file_is_never_truncated(tmp_path):
    path = tmp_path / "d.jsonl"
    _dh_store(path)
    lock = tmp_path / ".d.jsonl.lock"
    lock.write_text("not a pid, someone's notes\n")
    with pytest.raises(InputError, match="not a pysweep lock file"):
        DesignStore(path, {"oracle": "den hartog"})
    assert lock.read_text() == "not a pid, someone's notes\n"
    lock.write_text("12345\n")  # a lock file a killed run left: taken over
    with DesignStore(path, {"oracle": "den hartog"}) as st:
        assert st.n_resumed == 4 and lock.read_text() == f"{os.getpid()}\n"


def test_a_symlinked_rejected_file_is_refused_and_its_target_kept(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    path.write_text("\n".join(lines[:2] + ['{"x": 1}'] + lines[2:]) + "\n")
    precious = tmp_path / "precious.txt"
    precious.write_text("my thesis\n")
    (tmp_path / "d.jsonl.rejected").symlink_to(precious)
    with pytest.raises(InputError, match="side file .*d.jsonl.rejected"):
        DesignStore(path, {"oracle": "den hartog"})
    assert precious.read_text() == "my thesis\n"


def test_a_planted_link_at_the_rewrite_file_is_not_followed(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    precious = tmp_path / "precious.txt"
    precious.write_text("my thesis\n")
    (tmp_path / f".d.jsonl.{os.getpid()}.tmp").symlink_to(precious)
    with DesignStore(path, {"oracle": "den hartog"}, fresh=True) as st:
        assert st.n_resumed == 0
    assert precious.read_text() == "my thesis\n" and len(_lines(path)) == 1 and len(lines) == 5


def test_the_lock_survives_the_deletion_of_its_file(tmp_path):
    path = tmp_path / "d.jsonl"
    lines = _dh_store(path)
    with DesignStore(path, {"oracle": "den hartog"}) as st:
        (tmp_path / ".d.jsonl.lock").unlink()
        with pytest.raises(StoreInUseError):
            DesignStore(path, {"oracle": "den hartog"})
        with pytest.raises(StoreInUseError):
            DesignStore(path, {"oracle": "den hartog"}, fresh=True)
        st.replace({"f": 0.9, "zeta": 0.05}, {"peak": 1.0})  # rewritten: the new file is held too
        (tmp_path / ".d.jsonl.lock").unlink(missing_ok=True)
        with pytest.raises(StoreInUseError):
            DesignStore(path, {"oracle": "den hartog"})
    with DesignStore(path, {"oracle": "den hartog"}) as st:  # released
        assert st.n_resumed == 4 and len(_lines(path)) == len(lines)
