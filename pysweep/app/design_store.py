"""The resumable store of evaluated designs (``pysweep optimise``): a JSON-lines file, locked,
checksummed and validated like the chart store (``pysweep.runner.execution.ColumnStore``).

Layout: the first line is the header ``{"kind": "pysweep design store", "version": 2,
"settings": {...}, "checksum": sha256(settings)}``; then one line per design ``{"key", "design",
"result", "checksum"}``, appended and fsynced as each evaluation finishes. A record's checksum is
the sha256 of its key, design and result together with the settings' digest, so a record moved
from another store, or edited, does not match.

A store trusts nothing it reads back:

* a path that exists and is not a design store is refused, with or without ``fresh``, and
  nothing is changed or deleted (``--fresh --store precious.txt`` does not delete a file);
* the store is locked while it is open (``fcntl.flock`` on ``.NAME.lock``, the chart store's lock,
  ``pysweep.runner.execution``): a second run, or a ``--fresh`` of one, is refused "in use by PID …";
* a header that is not one (a list, a dict without the settings, a bad checksum) is refused;
  other settings are refused (``StoreMismatchError``);
* a record that is not valid JSON, not a record (``{"x": 1}``, a list), whose key is not its
  design's, or whose checksum does not match is dropped and its design recomputed; so are both
  copies of a design stored twice with different results (identical copies are kept once). The
  dropped lines are moved to ``NAME.rejected`` (nothing is silently deleted) and the store is
  rewritten without them, atomically, under the lock. ``rejected`` says what was dropped and why;
* a line torn by a kill (the last one, without its newline) is dropped the same way.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import weakref
from pathlib import Path

import numpy as np

from pysweep.errors import InputError
from pysweep.results import Outcome
from pysweep.runner.execution import (
    StoreCorruptError,
    StoreMismatchError,
    _acquire_lock,
    _lock_path,
    _release_lock,
    _settings_diff,
    lock_inode,
)

KIND = "pysweep design store"
VERSION = 2
HEADER_BYTES = 1 << 20  # a header line is a few kB: a longer first line is not a design store's


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, allow_nan=True).encode()).hexdigest()


def _plain(obj):
    """JSON-ready Python values (numpy scalars and arrays converted), so that a record in memory
    equals the same record read back."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    return obj


def design_key(design: dict) -> str:
    """Exact key of a design (hex of each float, sorted names)."""
    return json.dumps({k: float.hex(float(v)) for k, v in sorted(design.items())})


def record_checksum(settings_digest: str, key: str, design: dict, result: dict) -> str:
    return _digest({"settings": settings_digest, "key": key, "design": design, "result": result})


def _read_header(path: Path):
    """The parsed first line of ``path``, or None when it is not a design store's header."""
    try:
        with open(path, "rb") as fh:
            line = fh.readline(HEADER_BYTES)
        head = json.loads(line.decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):  # RecursionError: "[[[[...", 1e5 deep
        return None
    return head if isinstance(head, dict) and head.get("kind") == KIND else None


def is_design_store(path) -> bool:
    """Whether ``path`` is a file whose first line is a design store's header (any version)."""
    p = Path(path)
    return p.is_file() and not p.is_symlink() and _read_header(p) is not None


def _refuse_foreign(path: Path) -> None:
    if (path.exists() or path.is_symlink()) and not is_design_store(path):
        what = "a folder" if path.is_dir() else "a link" if path.is_symlink() else "a file that is not a design store"
        raise InputError(f"--store {path} exists and is {what}; nothing was changed or deleted", value=str(path),
                         rule="--store names a pysweep design store (.jsonl) or a new path",
                         fix="choose another --store (a new path ending in .jsonl)")


def _finite_number(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:  # an integer of hundreds of digits
        return False


def _valid_design(design) -> bool:
    return isinstance(design, dict) and bool(design) and all(
        isinstance(k, str) and _finite_number(v) for k, v in design.items())


def _open_new_or_append(path: Path):
    """``path`` opened to append, never through a link (refused in one line): a side file."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                     0o644)
    except OSError as exc:
        raise InputError(f"cannot write the store's side file {path} ({exc.strerror or exc})", value=str(path),
                         rule="a store's side files are plain files, never links",
                         fix=f"remove {path}, or choose another --store") from None
    import stat

    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise InputError(f"the store's side file {path} is not a plain file", value=str(path),
                         rule="a store's side files are plain files", fix=f"remove {path}, or choose another --store")
    return os.fdopen(fd, "a", encoding="utf-8")


class DesignStore:
    """A resumable, locked, checksummed store of evaluated designs (see the module docstring).

    ``DesignStore(path, settings, fresh=False)``; ``path=None`` keeps the records in memory only.
    Attributes: ``results`` {key: {"design", "result"}}, ``n_resumed`` (records read back),
    ``rejected`` (list of "line N: reason" of what was dropped). The lock is held until
    ``close()`` (or garbage collection, or the end of the process).
    """

    def __init__(self, path, settings: dict, *, fresh: bool = False):
        self.path = None if path is None else Path(path)
        self.settings = json.loads(json.dumps(_plain(settings), sort_keys=True))
        self.digest = _digest(self.settings)
        self.results: dict[str, dict] = {}
        self.order: list[str] = []
        self.n_resumed = 0
        self.rejected: list[str] = []
        self._finalizer = None
        self._held = None  # the descriptor whose lock holds the store file itself (``lock_inode``)
        if self.path is None:
            return
        _refuse_foreign(self.path)  # before the lock: a foreign path is never touched
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = _acquire_lock(self.path)
        except OSError as exc:
            raise InputError(f"cannot create the store {self.path} ({exc.strerror or exc})", value=str(self.path),
                             rule="the store's folder must be writable", fix="choose another --store") from exc
        self._finalizer = weakref.finalize(self, _release_lock, fd, _lock_path(self.path), os.getpid())
        self._pid = os.getpid()
        try:
            _refuse_foreign(self.path)  # re-checked under the lock
            if self.path.exists():  # a run whose lock file was deleted under it still holds its store
                self._held = lock_inode(self.path)
            if fresh and self.path.exists():
                self.path.unlink()
            if self.path.exists():
                self._load()
            else:
                self._rewrite()
        except BaseException:
            self.close()
            raise

    # -- reading ---------------------------------------------------------------------------------

    def _header(self) -> dict:
        return {"kind": KIND, "version": VERSION, "settings": self.settings, "checksum": self.digest}

    def _load(self) -> None:
        try:
            text = self.path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise StoreCorruptError(self.path, f"not UTF-8 text (byte {exc.start})") from None
        lines = text.split("\n")
        head = _read_header(self.path)
        if head.get("version") != VERSION:
            raise StoreCorruptError(self.path, f"written by another pysweep version ({head.get('version', 1)!r}, "
                                               f"records without checksums); this one reads version {VERSION}")
        stored = head.get("settings")
        if not isinstance(stored, dict) or head.get("checksum") != _digest(stored):
            raise StoreCorruptError(self.path, "its header's settings do not match their checksum")
        if stored != self.settings:
            raise StoreMismatchError(self.path, _settings_diff(stored, self.settings))
        seen: dict[str, list] = {}
        bad: list[int] = []
        for number, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            parsed = self._parse(line)
            rec, why = parsed.value, parsed.message
            if not parsed.success:
                torn = number == len(lines) and not text.endswith("\n")
                self.rejected.append(f"line {number}: {'torn by a kill' if torn else why}")
                bad.append(number)
                continue
            seen.setdefault(rec["key"], []).append((number, rec))
        for key, copies in seen.items():
            if any(c["result"] != copies[0][1]["result"] for _, c in copies[1:]):
                self.rejected += [f"line {n}: design stored {len(copies)} times with different results" for n, _ in copies]
                bad += [n for n, _ in copies]
                continue
            if len(copies) > 1:
                self.rejected += [f"line {n}: a second copy of the design of line {copies[0][0]}" for n, _ in copies[1:]]
                bad += [n for n, _ in copies[1:]]
            self._remember(key, copies[0][1]["design"], copies[0][1]["result"])
        self.n_resumed = len(self.results)
        if bad or not text.endswith("\n"):
            self._set_aside([lines[n - 1] for n in sorted(bad)])

    def _parse(self, line: str) -> Outcome:
        """An ``Outcome``: the record of a valid record line, else None with why."""
        try:
            rec = json.loads(line)
        except (ValueError, RecursionError):
            return Outcome(None, "not JSON")
        if not isinstance(rec, dict) or set(rec) != {"key", "design", "result", "checksum"}:
            return Outcome(None, "not a design record")
        key, design, result = rec["key"], rec["design"], rec["result"]
        if not (isinstance(key, str) and _valid_design(design) and isinstance(result, dict)):
            return Outcome(None, "not a design record")
        if key != design_key(design):
            return Outcome(None, "its key is not its design's")
        if rec["checksum"] != record_checksum(self.digest, key, design, result):
            return Outcome(None, "its checksum does not match (edited, or from another store)")
        return Outcome(rec, "ok")

    def _set_aside(self, dropped: list[str]) -> None:
        """Move the dropped lines to NAME.rejected and rewrite the store with the good records."""
        if dropped:
            side = self.path.with_name(self.path.name + ".rejected")
            with _open_new_or_append(side) as fh:
                fh.write("\n".join(dropped) + "\n")
        self._rewrite()

    # -- writing ---------------------------------------------------------------------------------

    def _record_line(self, key: str) -> dict:
        r = self.results[key]
        return {"key": key, "design": r["design"], "result": r["result"],
                "checksum": record_checksum(self.digest, key, r["design"], r["result"])}

    def _rewrite(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)  # a leftover of a killed run of this PID, or a planted link: removed, never followed
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        held = os.dup(fd)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(self._header()) + "\n")
            for k in self.order:
                fh.write(json.dumps(self._record_line(k)) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a new inode: no one else can hold it
        os.replace(tmp, self.path)
        if self._held is not None:
            os.close(self._held)
        self._held = held

    def _remember(self, key, design, result) -> None:
        if key not in self.results:
            self.order.append(key)
        self.results[key] = {"design": design, "result": result}

    def append(self, design: dict, result: dict) -> None:
        """Store a new design's result (a design already stored is refused: use ``replace``)."""
        design, result = _plain(design), _plain(result)
        key = design_key(design)
        if key in self.results:
            raise ValueError(f"design {design} is already stored")
        self._remember(key, design, result)
        if self.path is not None:
            with os.fdopen(os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC),
                           "a", encoding="utf-8") as fh:
                fh.write(json.dumps(self._record_line(key)) + "\n")
                fh.flush()
                os.fsync(fh.fileno())

    def replace(self, design: dict, result: dict) -> None:
        """Replace a stored design's result (the store is rewritten atomically)."""
        design, result = _plain(design), _plain(result)
        self._remember(design_key(design), design, result)
        if self.path is not None:
            self._rewrite()

    def get(self, design: dict):
        r = self.results.get(design_key(design))
        return None if r is None else r["result"]

    def records(self) -> list[dict]:
        return [self.results[k] for k in self.order]

    def close(self) -> None:
        """Release the lock (idempotent)."""
        if self._finalizer is not None:
            self._finalizer()
        if self._held is not None and self._pid == os.getpid():
            os.close(self._held)
        self._held = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
