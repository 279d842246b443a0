"""The one run-time C compile cache: every piece of C that pysweep compiles while it runs goes
through ``compiled_library`` (the FMI loops of ``pysweep.fmi.native``, the variational kernels of
``pysweep.timedomain.variational``, the HBM kernels of ``pysweep.hbm.kernels``). FMUs are built elsewhere
(``pysweep.toolchain``); this is for the shared libraries an analysis makes for itself.

A library is named ``<prefix>-<digest>.so`` in ``<FMU cache>/kernels`` (``kernel_cache_dir``),
the digest being the sha256 of its source, the compiler's ``--version`` and the flags, so the
cache can be shared and deleted freely and a changed compiler or source never finds a stale
library. It is compiled atomically (``pysweep.toolchain.builder.compile_library``: built in a
temporary folder and moved into place), so concurrent processes building the same content never
see a partial file, and loaded once per process.
"""
from __future__ import annotations

import ctypes
import hashlib
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pysweep.errors import PysweepError
from pysweep.toolchain.builder import compile_library, compile_sources_library, compiler_version, find_c_compiler
from pysweep.toolchain.cache import kernel_cache_dir

__all__ = ["CompiledLibrary", "CompileError", "SourceTree", "compiled_library", "compiled_sources_library",
           "kernel_cache_dir"]


class CompileError(PysweepError):
    """A run-time library did not compile or load (the compiler's message); the caller then uses
    its reference path and says why."""


@dataclass(frozen=True)
class CompiledLibrary:
    """A loaded run-time library: ``path`` in the cache, ``reused`` (found there, not built now),
    ``compiler`` (the path of the C compiler), ``flags`` (the set that compiled it) and the
    ``ctypes.CDLL``."""

    path: Path
    reused: bool
    compiler: str
    flags: tuple
    library: ctypes.CDLL


_loaded: dict[str, ctypes.CDLL] = {}
_lock = threading.Lock()
# libraries of several trees that failed to compile or link in this process (the message), so that
# every clone or member of a system whose fused build fails does not compile it again
_failed: dict[Path, str] = {}


def digest_of(source: str, version: str, flags: Sequence[str]) -> str:
    """The cache key of one library: sha256 of the source, the compiler's version and the flags."""
    return hashlib.sha256("\0".join([source, version, " ".join(flags)]).encode()).hexdigest()


def compiled_library(source: str, flag_sets: Sequence[Sequence[str]], *, prefix: str, what: str,
                     cache_dir=None, cc: str | None = None) -> CompiledLibrary:
    """compiled_library(source, flag_sets, *, prefix, what, cache_dir=None, cc=None) -> CompiledLibrary

    The shared library of C ``source``, from the cache or compiled now with the first of
    ``flag_sets`` that is cached or compiles (e.g. with OpenMP, then without), and loaded.

    Keywords:
        prefix: the file name's start (``<prefix>-<digest[:24]>.so``); what: its name in messages.
        cache_dir: default ``kernel_cache_dir()``; cc: the compiler (default ``$CC`` or gcc).

    Raises:
        ToolchainError: no C compiler, or it does not run.
        CompileError: no flag set compiles (the last compiler message), or the library does not load.
    """
    cc = find_c_compiler(cc)
    version = compiler_version(cc)
    cache = Path(cache_dir) if cache_dir else kernel_cache_dir()
    errors = []
    for flags in flag_sets:
        target = cache / f"{prefix}-{digest_of(source, version, flags)[:24]}.so"
        reused = target.is_file() and _intact(target)
        if not reused:
            try:
                compile_library(source, cc, list(flags), target, what)
            except (PysweepError, OSError) as exc:
                errors.append(str(exc))
                continue
        return CompiledLibrary(target, reused, cc, tuple(flags), _load(target, what))
    raise CompileError(errors[-1] if errors else f"no flags to compile {what} with")


@dataclass(frozen=True)
class SourceTree:
    """One source tree of a multi-file library (e.g. an FMU's ``sources/``): its files as
    ``(relative name, bytes)`` pairs, the ones compiled as translation units (``compile``), and
    their own compiler flags (e.g. ``-D`` definitions) and forced includes (``-include``)."""

    files: tuple
    compile: tuple
    flags: tuple = ()
    forced_includes: tuple = ()

    def digest(self) -> str:
        h = hashlib.sha256()
        for part in (*self.compile, "\0", *self.flags, "\0", *self.forced_includes, "\0"):
            h.update(part.encode() + b"\0")
        for name, data in sorted(self.files):
            h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
        return h.hexdigest()


def compiled_sources_library(trees: Sequence[SourceTree], compile_flags: Sequence[str], link_flags: Sequence[str],
                             *, prefix: str, what: str, cache_dir=None, cc: str | None = None) -> CompiledLibrary:
    """compiled_sources_library(trees, compile_flags, link_flags, *, prefix, what, cache_dir=None,
    cc=None) -> CompiledLibrary

    As ``compiled_library`` for a library of several translation units: every tree's ``compile``
    files, compiled with ``compile_flags`` and linked with ``link_flags``
    (``pysweep.toolchain.builder.compile_sources_library``). The cache key covers every file of
    every tree, its own flags and forced includes, both flag sets and the compiler's version.

    Raises: ToolchainError (no C compiler), CompileError (a step fails, or it does not load).
    """
    cc = find_c_compiler(cc)
    version = compiler_version(cc)
    cache = Path(cache_dir) if cache_dir else kernel_cache_dir()
    key = "\0".join([*(t.digest() for t in trees), " ".join(compile_flags), "|", " ".join(link_flags)])
    target = cache / f"{prefix}-{digest_of(key, version, ())[:24]}.so"
    if target in _failed:
        raise CompileError(_failed[target])
    reused = target.is_file() and _intact(target)
    if not reused:
        try:
            compile_sources_library(trees, cc, list(compile_flags), list(link_flags), target, what)
        except PysweepError as exc:  # the compiler's answer: the same for the same key
            _failed[target] = str(exc)
            raise CompileError(str(exc)) from None
        except OSError as exc:
            raise CompileError(str(exc)) from None
    return CompiledLibrary(target, reused, cc, tuple(compile_flags), _load(target, what))


def _intact(target: Path) -> bool:
    """False for a cached 64-bit ELF library cut short (its section headers, at its end, past the
    end of the file): loading one maps past the end of the file and the process dies of SIGBUS, so
    it is compiled again. Another file is left to the loader, which says what it is."""
    try:
        with open(target, "rb") as f:
            head = f.read(64)
        size = target.stat().st_size
    except OSError:
        return False
    if head[:5] != b"\x7fELF\x02":
        return True
    order = "little" if head[5:6] == b"\x01" else "big"
    offset, entry, count = (int.from_bytes(head[a:b], order) for a, b in ((0x28, 0x30), (0x3A, 0x3C), (0x3C, 0x3E)))
    return len(head) == 64 and offset + entry * count <= size


def _load(target: Path, what: str) -> ctypes.CDLL:
    key = str(target)
    with _lock:
        lib = _loaded.get(key)
        if lib is None:
            try:
                lib = ctypes.CDLL(key)
            except OSError as exc:
                raise CompileError(f"{what} at {target} does not load ({exc})") from exc
            _loaded[key] = lib
        return lib
