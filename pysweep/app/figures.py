"""Figures drawn as tasks of a task graph (``pysweep.runner.execution.task_graph``): in a graph, ``draw``
renders the figure on a worker, in the background, and writes the file it sends back here (the
client's own code is the serial part of a run on a cluster, and drawing was most of it); outside a
graph it draws here, at once. The task graph's block waits for every figure before it ends."""
from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pysweep.runner.execution import call, current_graph, spawn


def _path_argument(args) -> int:
    for i, a in enumerate(args):
        if isinstance(a, Path):
            return i
    raise TypeError("draw(plot, *args): one of args is the figure's Path")


@dataclass(frozen=True)
class RenderTask:
    """One figure as a work item: ``plot(*args, **keywords)``, one of ``args`` the figure's Path."""

    plot: Callable
    args: tuple
    keywords: dict


def render(item: RenderTask) -> bytes:
    """``plot(*args, **keywords)`` with its path replaced by a temporary file; the file's bytes
    (module-level: a task)."""
    plot, args, keywords = item.plot, item.args, item.keywords
    i = _path_argument(args)
    with tempfile.TemporaryDirectory(prefix="pysweep-figure-") as tmp:
        path = Path(tmp) / f"figure{args[i].suffix}"
        written = plot(*args[:i], path, *args[i + 1:], **keywords)
        return Path(written).read_bytes()


def _write(path: Path, content: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    tmp.write_bytes(content)
    os.replace(tmp, path)


def _draw_on_a_worker(plot, args, keywords, path: Path, before) -> Path:
    content = call(render, RenderTask(plot, tuple(args), keywords), name=f"figure {path.suffix[1:]}")
    if before is not None:  # the same file drawn again: the later drawing is the one kept
        before.result()
    _write(path, content)
    return path


def draw(plot, *args, **keywords) -> Path:
    """``plot(*args, **keywords)`` (a ``pysweep.plots`` function; one of ``args`` is the figure's
    ``Path``): returns that path; in a task graph the file is there once the graph's block ends."""
    if current_graph() is None:
        return plot(*args, **keywords)
    path = Path(args[_path_argument(args)])
    graph = current_graph()
    drawn = _DRAWN.setdefault(id(graph), {})
    drawn[path] = spawn(_draw_on_a_worker, plot, args, keywords, path, drawn.get(path), name=f"figure {path.name}")
    return path


_DRAWN: dict = {}  # id(task graph) -> {path: the Handle of its latest drawing}
