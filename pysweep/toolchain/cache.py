"""Where built FMUs are kept, and what a build returns.

The default cache is the user's cache directory (``$XDG_CACHE_HOME/pysweep/fmus``, else
``~/.cache/pysweep/fmus``, through platformdirs); ``$PYSWEEP_CACHE_DIR`` or an explicit
``cache_dir`` overrides it. FMUs are named by a hash of everything that goes into them, so a cache
can be shared and deleted freely.
"""
from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import platformdirs

from pysweep.errors import InputError

CACHE_ENV = "PYSWEEP_CACHE_DIR"


@dataclass(frozen=True)
class BuiltFMU:
    """Result of ``build_fmu``: ``path`` of the FMU, the Modelica ``model`` name, whether it was
    ``reused`` from the cache, and the build ``hash``."""

    path: Path
    model: str
    reused: bool
    hash: str


def kernel_cache_dir() -> Path:
    """``<FMU cache>/kernels``: the compiled kernels generated from a model (HBM, variational)."""
    return default_cache_dir() / "kernels"


def default_cache_dir() -> Path:
    # asked for before every compiled record/twin loop call: platformdirs costs ~15 us a call, so
    # the answer is kept per value of the environment variables it depends on
    return _cache_dir_for(os.environ.get(CACHE_ENV), os.environ.get("XDG_CACHE_HOME"), os.environ.get("HOME"))


@functools.lru_cache(maxsize=8)
def _cache_dir_for(env: str | None, xdg_cache_home: str | None, home: str | None) -> Path:
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_cache_dir("pysweep", appauthor=False)) / "fmus"


def writable_cache(cache_dir: str | Path | None) -> Path:
    """The cache directory to use, created if needed and checked for writability (a clear
    ``InputError`` naming the directory, not a traceback after the compilation)."""
    cache = Path(cache_dir).expanduser() if cache_dir else default_cache_dir()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=cache, prefix=".probe-"):
            pass
    except OSError as exc:
        raise InputError(f"the FMU cache directory {cache} is not writable ({exc.strerror or exc})",
                         value=str(cache), rule="the cache directory must be writable",
                         fix=f"pass --cache-dir DIR or set {CACHE_ENV} to a writable directory") from exc
    return cache


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
