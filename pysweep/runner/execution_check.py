"""Where a run executes, checked before anything is created or deleted: ``workers`` (local
processes) and ``scheduler`` (a Dask address). Light on purpose (no numerical library but numpy's
integer type): the command line calls it before it imports an analysis. ``pysweep.runner.execution``
re-exports both functions."""
from __future__ import annotations

import socket
from urllib.parse import urlsplit

import numpy as np

from pysweep.errors import InputError

_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def check_execution(*, workers=1, scheduler=None, reach: bool = True, timeout: float = 5.0) -> None:
    """Validate ``workers`` and ``scheduler`` before anything is created or deleted (the hook a
    chart calls before opening its store).

    Keywords:
        workers: None (one per CPU) or a whole number >= 1.
        scheduler: None, a dask Client/cluster object, or an address ``[scheme://]host:port``.
        reach: for a TCP address, check that something listens there (within ``timeout`` s).

    Raises:
        InputError: naming the value, the rule and the fix.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1):
        raise InputError(f"workers = {workers!r} is not a positive whole number", value=workers,
                         rule="workers >= 1 (or None: one per CPU)", fix="--workers 2")
    if scheduler is None or not isinstance(scheduler, str):
        return
    require_distributed()
    text = scheduler.strip()
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in _SCHEMES or (parts.scheme != "inproc" and (not parts.hostname or port is None)):
        raise InputError(f"--scheduler {scheduler!r} is not a Dask scheduler address", value=scheduler,
                         rule="[tcp://]host:port (port 1-65535)", fix="e.g. --scheduler tcp://127.0.0.1:8786")
    if reach and parts.scheme in ("tcp", "tls", "ws", "wss"):
        try:
            socket.create_connection((parts.hostname, port), timeout=timeout).close()
        except OSError as exc:
            raise InputError(
                f"the Dask scheduler at {scheduler} could not be reached within {timeout:g} s ({exc.strerror or exc})",
                value=scheduler, rule="--scheduler is the address of a running dask scheduler",
                fix="start one (dask scheduler; dask worker ADDRESS) and pass its address, "
                "or omit --scheduler to use local processes",
            ) from exc


def require_distributed() -> None:
    """Dask's ``distributed`` is an optional dependency (the ``dask`` extra): refuse clearly without it."""
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise InputError("a Dask scheduler needs the 'distributed' package, which is not installed",
                         value="distributed", rule="--scheduler runs on Dask: install pysweep's dask extra",
                         fix="pip install 'pysweep-fmu[dask]', or omit --scheduler to use local processes")
