"""Resource limits around the Modelica front end: a model must not take the machine down.

rumoca is native code: a huge array (``Real x[100000000]``) makes it allocate without bound, and a
deeply nested expression (20 000 parentheses) overflows its stack and kills the process with
SIGSEGV. So :func:`run_limited` runs the front end in a forked child with an address-space limit
(``RLIMIT_AS``: the child's size at the fork plus ``PYSWEEP_FRONTEND_MEMORY``, default 4 GiB) and a
time limit (``PYSWEEP_FRONTEND_TIMEOUT``, default 600 s); a crash, a ``MemoryError`` or a limit
becomes one :class:`InputError` naming the model, the limit and the fix. Before that,
:func:`check_declared_sizes` refuses, without starting the front end, declarations whose literal
array sizes add up to more than ``PYSWEEP_FRONTEND_MAX_SCALARS`` (default 100 000) scalars.

The child returns exactly what the function returns in-process (pickled through a pipe), so the
build is unchanged; a fork costs milliseconds, not an interpreter start.
"""
from __future__ import annotations

import faulthandler
import logging
import os
import pickle
import re
import resource
import select
import signal
import sys
import tempfile
import time
from pathlib import Path

from pysweep.errors import InputError

MEMORY_ENV = "PYSWEEP_FRONTEND_MEMORY"
TIMEOUT_ENV = "PYSWEEP_FRONTEND_TIMEOUT"
SCALARS_ENV = "PYSWEEP_FRONTEND_MAX_SCALARS"
DEFAULT_MEMORY = 4 << 30
DEFAULT_TIMEOUT = 600.0
DEFAULT_MAX_SCALARS = 100_000

_SIZE = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*(|B|KB|MB|GB|KiB|MiB|GiB|TiB)\s*$", re.I)
_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "kib": 1 << 10, "mib": 1 << 20,
          "gib": 1 << 30, "tib": 1 << 40}
# a declaration's literal array sizes: ``Real x[1000, 3]`` or ``Real[1000] x`` (parameter-sized
# arrays are bounded by the child's limits instead)
_ARRAY = re.compile(r"\b(?:Real|Integer|Boolean)\s*(?:\[([\d\s,]+)\]\s*[A-Za-z_]\w*|[A-Za-z_]\w*\s*\[([\d\s,]+)\])")
_NOT_CODE = re.compile(r"""('(?:[^'\\]|\\.)*')|"(?:[^"\\]|\\.)*"|//[^\n]*|/\*.*?\*/""", re.DOTALL)


def memory_limit() -> int:
    """Bytes of address space the front end may add (``PYSWEEP_FRONTEND_MEMORY``: 4GiB, 6e9, ...;
    0 = no limit)."""
    text = os.environ.get(MEMORY_ENV)
    if text is None:
        return DEFAULT_MEMORY
    m = _SIZE.match(text)
    if not m:
        raise InputError(f"{MEMORY_ENV}={text!r} is not a size", value=text,
                         rule="a size in bytes, e.g. 4GiB or 8e9 (0 = no limit)", fix=f"e.g. {MEMORY_ENV}=8GiB")
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def _env_number(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise InputError(f"{name}={text!r} is not a number > 0", value=text, rule="a finite number > 0",
                         fix=f"e.g. {name}={default:g}")
    return value


def check_declared_sizes(files, model: str) -> None:
    """Refuse, before the front end starts, more than ``PYSWEEP_FRONTEND_MAX_SCALARS`` scalars
    declared by literal array sizes in ``files`` (the model's folder)."""
    limit = int(_env_number(SCALARS_ENV, DEFAULT_MAX_SCALARS))
    total, biggest = 0, ("", 0)
    for path in files:
        try:
            text = _NOT_CODE.sub(" ", Path(path).read_text(errors="replace"))
        except OSError:
            continue  # unreadable files are the front end's to report
        for m in _ARRAY.finditer(text):
            n = 1
            for dim in (m.group(1) or m.group(2)).split(","):
                n *= int(dim) if dim.strip() else 1
            total += n
            if n > biggest[1]:
                biggest = (f"{Path(path).name}: {' '.join(m.group(0).split())}", n)
    if total > limit:
        raise InputError(
            f"model {model} declares {total} scalar variables in arrays (the largest: {biggest[0]}, "
            f"{biggest[1]} scalars), above the front end's limit of {limit}",
            value=total, rule=f"at most {SCALARS_ENV}={limit} array scalars",
            fix=f"use smaller arrays, or raise the limit with {SCALARS_ENV}=N if the machine has the memory")


def run_limited(function, *args, model: str):
    """``function(*args)`` in a forked child under the front end's memory and time limits: its
    return value, or its exception (a ``PysweepError`` from the child is raised as is)."""
    limit, timeout = memory_limit(), _env_number(TIMEOUT_ENV, DEFAULT_TIMEOUT)
    read_end, write_end = os.pipe()
    with tempfile.TemporaryFile() as errors:  # the child's stderr: native aborts print there
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child (its coverage is not collected)
            os.close(read_end)
            os.dup2(errors.fileno(), 2)
            _child(write_end, limit, function, args)
        os.close(write_end)
        data, timed_out = _read_all(read_end, timeout, pid)
        _, wait_status = os.waitpid(pid, 0)
        errors.seek(0)
        stderr = errors.read().decode(errors="replace")
    if timed_out:
        raise _limit_error(model, f"did not finish within the time limit of {timeout:g} s",
                           f"simplify the model, or raise the limit with {TIMEOUT_ENV}=SECONDS")
    outcome = None
    if data:
        try:
            outcome = pickle.loads(data)  # written by _child below, our own code
        except Exception:  # a truncated answer: the child died while writing
            outcome = None
    if outcome is None:
        if "memory allocation of" in stderr:  # Rust's abort on a failed allocation
            raise _limit_error(model, f"ran out of memory under its limit of {_gib(limit)}", _memory_fix(limit))
        raise _crash_error(model, wait_status, limit)
    if stderr:
        sys.stderr.write(stderr)
    kind, value, records = outcome
    for name, level, message in records:
        logging.getLogger(name).log(level, "%s", message)
    if kind == "ok":
        return value
    if kind == "memory":
        raise _limit_error(model, f"ran out of memory under its limit of {_gib(limit)}", _memory_fix(limit))
    raise _rebuilt(value)


def _read_all(fd: int, timeout: float, pid: int) -> tuple[bytes, bool]:
    chunks, deadline = [], time.monotonic() + timeout
    with os.fdopen(fd, "rb", buffering=0) as pipe:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([pipe], [], [], left)[0]:
                os.kill(pid, signal.SIGKILL)
                return b"", True
            chunk = pipe.read(1 << 20)
            if not chunk:
                return b"".join(chunks), False
            chunks.append(chunk)


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records: list[tuple[str, int, str]] = []

    def emit(self, record):
        self.records.append((record.name, record.levelno, record.getMessage()))


def _child(fd: int, limit: int, function, args) -> None:  # pragma: no cover - runs in the child
    status = 0
    faulthandler.disable()  # a native crash is reported by the parent, in one line
    try:
        if limit > 0:
            _limit_address_space(limit)
        collect = _Collect()
        root = logging.getLogger()
        root.handlers, root.level = [collect], logging.DEBUG  # the parent re-logs what is enabled there
        try:
            outcome = ("ok", function(*args))
        except MemoryError:
            outcome = ("memory", None)
        except Exception as exc:  # noqa: BLE001 - carried to the parent, which raises it
            outcome = ("error", _portable(exc))
        try:
            data = pickle.dumps((*outcome, collect.records))
        except MemoryError:
            data = pickle.dumps(("memory", None, []))
        with os.fdopen(fd, "wb") as pipe:
            pipe.write(data)
    except BaseException:
        status = 70
    finally:
        os._exit(status)


def _portable(exc: Exception) -> tuple:
    """(class, args, attributes) of an exception: rebuilt without calling ``__init__`` (whose
    keyword-only arguments pickle does not know), or a RuntimeError carrying its text."""
    recipe = (type(exc), exc.args, dict(exc.__dict__))
    try:
        pickle.dumps(recipe)
        return recipe
    except Exception:
        return (RuntimeError, (f"{type(exc).__name__}: {exc}",), {})


def _rebuilt(recipe: tuple) -> BaseException:
    cls, args, attributes = recipe
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(attributes)
    return exc


def _limit_address_space(extra: int) -> None:
    """RLIMIT_AS = the child's present size + ``extra`` (so a large parent is not penalised)."""
    size = 0
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                size = int(line.split()[1]) * 1024
    except OSError:
        pass
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    want = size + extra
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    if soft == resource.RLIM_INFINITY or want < soft:
        resource.setrlimit(resource.RLIMIT_AS, (want, hard))


def _gib(n: int) -> str:
    return f"{n / (1 << 30):g} GiB"


def _memory_fix(limit: int) -> str:
    return (f"make it smaller, or raise the limit with {MEMORY_ENV}="
            f"{_gib(max(2 * limit, 8 << 30)).replace(' ', '')} if the machine has the memory")


def _limit_error(model: str, what: str, fix: str) -> InputError:
    return InputError(f"the Modelica front end {what} on model {model}", value=model,
                      rule="the front end runs under a memory and a time limit", fix=fix)


def _crash_error(model: str, wait_status: int, limit: int) -> InputError:
    if os.WIFSIGNALED(wait_status):
        sig = os.WTERMSIG(wait_status)
        how = f"crashed ({signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else sig})"
    else:
        how = f"exited with status {os.waitstatus_to_exitcode(wait_status)}"
    return _limit_error(
        model, how + (f" under its memory limit of {_gib(limit)}" if limit else ""),
        "split deeply nested expressions (thousands of parentheses) with intermediate variables; "
        "for a large model, " + _memory_fix(limit))
