"""Model Exchange FMUs with events (``pysweep.fmi.me_events``), on a hand-written bouncing-ball FMU
built here (``tests/data/bouncingball_fmu``): a state event at the floor, a time event when the ball
is let go, and a variant whose bounces are step events.

Oracle: the analytic motion. Let go at t_r from height h0 at rest, the ball first hits the floor at
t_1 = t_r + sqrt(2 h0 / g) with speed u = sqrt(2 g h0); it leaves bounce k at w_k = e^k u, flies
2 w_k / g, so t_{k+1} = t_k + 2 w_k / g, and peaks at w_k² / (2g) = e^{2k} h0; it comes to rest at
the first bounce with w_k < v_min. Between bounces h(t) = w_k (t - t_k) - g (t - t_k)² / 2.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysweep.errors import PysweepError
from pysweep.fmi.system import FMUSystem
from tests.bouncingball_fmu import build_bouncingball_fmu

G, E, H0, V_MIN, T_RELEASE = 9.81, 0.7, 1.0, 0.1, 0.5


@pytest.fixture(scope="module")
def ball_fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("bouncingball")
    return {"state": build_bouncingball_fmu(d), "step": build_bouncingball_fmu(d, step_events=True)}


def analytic_bounces(t_release=T_RELEASE):
    """[(t_k, w_k)]: the bounce times and rebound speeds (w = 0: the bounce that ends in rest)."""
    t, w = t_release + math.sqrt(2 * H0 / G), math.sqrt(2 * G * H0)
    out = []
    while True:
        w *= E
        out.append((t, w if w >= V_MIN else 0.0))
        if w < V_MIN:
            return out
        t += 2 * w / G


def analytic_height(t, bounces, t_release=T_RELEASE):
    t1 = bounces[0][0]
    if t < t_release:
        return H0
    if t < t1:
        return H0 - G * (t - t_release) ** 2 / 2
    tk, wk = [b for b in bounces if b[0] <= t][-1]
    return wk * (t - tk) - G * (t - tk) ** 2 / 2 if wk else 0.0


def run_ball(fmu, t_release=T_RELEASE, n=400, t_end=4.0):
    with FMUSystem(fmu, parameters={"t_release": t_release}) as s:
        times = np.linspace(t_end / n, t_end, n)
        out = np.empty((n, 4))
        s.record(times, out)
        return times, out, list(s._ode.events.event_log), s.settings


def test_state_and_time_events_give_the_analytic_bounces(ball_fmus):
    times, out, log, settings = run_ball(ball_fmus["state"])
    assert settings["interface"] == "model-exchange"
    assert "event handling" in settings["integrator"]
    assert settings["integrator_reason"] == "the FMU declares 1 event indicator: the event path"
    bounces = analytic_bounces()
    assert log[0] == (T_RELEASE, "time")  # the time event, exactly when announced
    located = [t for t, kind in log if kind == "state"]
    assert len(located) == len(bounces) == 11
    assert np.max(np.abs(np.array(located) - [t for t, _ in bounces])) < 1e-10
    # the peaks between bounces from the located times, e^{2k} h0
    w = G * np.diff(located) / 2
    assert np.allclose(w ** 2 / (2 * G), H0 * E ** (2 * np.arange(1, len(w) + 1)), rtol=1e-9)
    h = np.array([analytic_height(t, bounces) for t in times])
    assert np.max(np.abs(out[:, 0] - h)) < 1e-9
    assert np.all(out[times > bounces[-1][0], :2] == 0.0)  # at rest after the last bounce
    assert np.allclose(out[times < T_RELEASE], [H0, 0.0, 0.0, 0.0])  # held until the time event


def test_the_event_path_is_the_same_without_the_compiled_loop(ball_fmus, monkeypatch):
    a = run_ball(ball_fmus["state"], n=50)
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    b = run_ball(ball_fmus["state"], n=50)
    assert np.array_equal(a[1], b[1]) and a[2] == b[2]


def test_step_events_take_the_event_path_from_the_first_one(ball_fmus):
    """An FMU without event indicators or time events runs on the compiled loop until it asks
    for event mode after a step; that advance is repeated on the event path."""
    with FMUSystem(ball_fmus["step"], parameters={"t_release": 0.0}) as s:
        assert not s._ode.with_events and "compiled" in s.settings["integrator_reason"]
        times = np.linspace(0.01, 1.5, 150)
        out = np.empty((150, 4))
        s.record(times, out)
        assert s._ode.with_events
        assert s.settings["integrator_reason"] == "the FMU asks for event mode after a step: the event path"
        log = list(s._ode.events.event_log)
    t1 = math.sqrt(2 * H0 / G)
    assert log and all(kind == "step" for _, kind in log)
    assert t1 < log[0][0] < t1 + 0.01  # at the end of the first step that went below the floor
    after = times > log[0][0]
    assert out[after][0, 1] > 0 and np.min(out[:, 0]) > -0.05  # it bounced


def test_a_snapshot_is_refused_on_the_event_path(ball_fmus):
    with FMUSystem(ball_fmus["state"]) as s:
        with pytest.raises(PysweepError, match="event path"):
            s.snapshot()
