"""``pysweep.runner.execution.task_graph``: client threads take turns and their tasks run side by side on
one executor; the record's dependencies are the program's; an error anywhere stops the whole graph
at once; ``critical_path`` reads a record (checked on a graph whose answer is known by hand)."""
import os
import time

import pytest

from pysweep.runner.execution import (
    call,
    concurrently,
    critical_path,
    current_graph,
    run_columns,
    spawn,
    start,
    task_graph,
)


def _square(x):
    time.sleep(0.05)
    return x * x


def _sleep(seconds):
    time.sleep(seconds)
    return os.getpid()


def _part(k):
    got = {}
    run_columns(_square, [(i, i + k) for i in range(3)], workers=2, on_result=got.__setitem__)
    return call(_square, sum(got.values()))


def test_critical_path_of_a_known_graph():
    # client 0 (1 s) -> tasks 1 (5 s) and 2 (2 s); client 3 (1 s) after both; task 4 (3 s) after 3
    nodes = [dict(id=0, kind="client", deps=[], duration=1.0), dict(id=1, kind="task", deps=[0], duration=5.0),
             dict(id=2, kind="task", deps=[0], duration=2.0), dict(id=3, kind="client", deps=[0, 1, 2], duration=1.0),
             dict(id=4, kind="task", deps=[3], duration=3.0)]
    cp = critical_path(nodes, workers=(1, 2, 100))
    assert cp["longest_path_s"] == 10.0 and cp["path"] == [0, 1, 3, 4]
    assert cp["work_s"] == 10.0 and cp["client_s"] == 2.0 and cp["tasks"] == 3
    assert cp["bounds_s"] == {1: 10.0, 2: 10.0, 100: 10.0}
    wide = nodes[:1] + [dict(id=i, kind="task", deps=[0], duration=1.0) for i in range(1, 41)]
    assert critical_path(wide, workers=(4, 64))["bounds_s"] == {4: 10.0, 64: 2.0}


def test_threads_of_a_graph_give_the_serial_values_and_record_their_dependencies():
    serial = [_part(0), _part(10)]
    assert current_graph() is None and start(_square, 3).result() == 9  # outside a graph: at once
    with task_graph(2) as graph:
        together = concurrently(lambda: _part(0), lambda: _part(10))
        late = spawn(_part, 20)  # never waited for: the block waits for it
    assert together == serial and late.result() == _part(20)
    tasks = [n for n in graph.nodes if n["kind"] == "task"]
    assert len(tasks) == 12 and all(n["duration"] >= 0.05 and n["worker"] for n in tasks)
    nodes = {n["id"]: n for n in graph.nodes}

    def ancestors(node):
        seen, todo = set(), list(node["deps"])
        while todo:
            i = todo.pop()
            if i not in seen:
                seen.add(i)
                todo += nodes[i]["deps"]
        return sorted(nodes[i]["name"] for i in seen if nodes[i]["kind"] == "task")

    sums = [n for n in tasks if n["name"] == "_square"]  # each part's last task, after its three columns
    assert [ancestors(n) for n in sums[:2]] == [["columns"] * 3] * 2
    # the late part was started after the first two had finished: all their tasks come before it
    assert ancestors(sums[2]) == ["_square"] * 2 + ["columns"] * 9
    assert critical_path(graph.nodes)["longest_path_s"] >= 0.1  # at least a column and the sum, in turn


def _fails():
    time.sleep(0.5)
    raise RuntimeError("boom in a thread")


def test_an_error_in_one_thread_stops_every_task_and_is_raised():
    t0 = time.time()
    with pytest.raises(RuntimeError, match="boom in a thread"):
        with task_graph(2):
            spawn(lambda: [start(_sleep, 60) for _ in range(2)][0].result())
            spawn(_fails)
            call(_sleep, 60)
    assert time.time() - t0 < 30  # the 60 s tasks were stopped, not awaited
    assert current_graph() is None
