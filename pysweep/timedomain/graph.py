"""A bifurcation diagram as tasks of a task graph (``pysweep.runner.execution.task_graph``): its sweeps,
which hand their state from point to point, as one task, and the Lyapunov spectrum of each of its
points, which starts from that point's transient state and depends on nothing else, as one task
each, so that a cluster computes the spectra of every diagram side by side.

The arrays are those of ``bifurcation(system, values, parameter, **keywords)`` (whose spectra
computed after the sweeps, ``bifurcation(..., workers=2)``, equal the inline ones). Outside a task
graph, and for a diagram without spectra, the whole diagram is one call (``bifurcation_task``).
"""
from __future__ import annotations

from pysweep.runner.execution import call, current_graph, run_columns
from pysweep.timedomain.sweep import BifurcationTask, _DeferredSpectra, _fill_spectra, bifurcation_task, point_spectrum, sweep

SWEEPS_PRIORITY = 10  # Dask priority of a diagram's sweeps: a long serial task that its spectra wait for


def deferred_sweeps(task: BifurcationTask) -> tuple[dict, list]:
    """The sweeps of ``bifurcation_task(task)`` with their spectra left out (module-level: run on a
    worker): ({direction: SweepResult}, [SpectrumTask, ...]), as ``bifurcation`` runs them (the
    backward sweep from the forward sweep's end state; it is not run if the forward sweep failed)."""
    system = task.system.open()
    keywords = dict(task.keywords)
    direction = keywords.pop("direction", "both")
    deferred = _DeferredSpectra(system, None)
    out: dict = {}
    for d in (("forward", "backward") if direction == "both" else (direction,)):
        kw = dict(keywords)
        if d == "backward" and "forward" in out:
            if not out["forward"].success:
                break
            kw["initial_state"] = out["forward"].end_state
        out[d] = sweep(system, task.values, task.parameter, direction=d, _deferred=deferred, **kw)
    return out, [item for _, item in deferred.items]


def bifurcation_in_graph(task: BifurcationTask, *, name: str = "bifurcation") -> dict:
    """``bifurcation_task(task)``: {direction: SweepResult}; in a task graph its sweeps as one task
    and its spectra as one task per point (module docstring), elsewhere in this process."""
    if current_graph() is None or task.keywords.get("lyapunov") is None:
        return call(bifurcation_task, task, name=name, priority=SWEEPS_PRIORITY)
    results, spectra = call(deferred_sweeps, task, name=f"{name} sweeps", priority=SWEEPS_PRIORITY)
    computed: dict = {}
    run_columns(point_spectrum, list(enumerate(spectra)), description=f"{name} spectra",
                on_result=lambda i, value: computed.__setitem__(spectra[i].key, value))
    return _fill_spectra(results, computed)
