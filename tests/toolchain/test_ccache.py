"""The one run-time C compile cache (pysweep.toolchain.ccache): keyed by source, compiler and flags, reused,
falls back through flag sets, and says why when it cannot compile."""
from __future__ import annotations

import ctypes

import pytest

from pysweep.errors import ToolchainError
from pysweep.toolchain.ccache import CompileError, compiled_library

SOURCE = "int pysweep_answer(int x) { return 2 * x + 1; }\n"
FLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Werror"]


def _call(lib, x):
    f = lib.library.pysweep_answer
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_int]
    return f(x)


def test_compiled_once_then_reused(tmp_path):
    a = compiled_library(SOURCE, [FLAGS], prefix="t", what="the test library", cache_dir=tmp_path)
    b = compiled_library(SOURCE, [FLAGS], prefix="t", what="the test library", cache_dir=tmp_path)
    assert not a.reused and b.reused and a.path == b.path and a.path.parent == tmp_path
    assert a.path.name.startswith("t-") and a.path.suffix == ".so"
    assert [p.name for p in tmp_path.iterdir()] == [a.path.name]  # no temporary files left
    assert _call(b, 20) == 41


def test_other_source_or_flags_is_another_library(tmp_path):
    a = compiled_library(SOURCE, [FLAGS], prefix="t", what="x", cache_dir=tmp_path)
    b = compiled_library(SOURCE + "\n", [FLAGS], prefix="t", what="x", cache_dir=tmp_path)
    c = compiled_library(SOURCE, [[*FLAGS, "-O3"]], prefix="t", what="x", cache_dir=tmp_path)
    assert len({a.path, b.path, c.path}) == 3 and not (b.reused or c.reused)


def test_falls_back_to_the_next_flag_set(tmp_path):
    lib = compiled_library(SOURCE, [[*FLAGS, "-fno-such-flag"], FLAGS], prefix="t", what="x", cache_dir=tmp_path)
    assert lib.flags == tuple(FLAGS) and _call(lib, 1) == 3


def test_compile_error_and_missing_compiler_are_reported(tmp_path, monkeypatch):
    with pytest.raises(CompileError, match="compiling the broken library failed"):
        compiled_library("int f( {", [FLAGS], prefix="t", what="the broken library", cache_dir=tmp_path)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(ToolchainError, match="no C compiler"):
        compiled_library(SOURCE, [FLAGS], prefix="t", what="x", cache_dir=tmp_path)


def test_every_run_time_library_goes_through_the_cache():
    """No other module compiles C at run time (the FMU build is the builder's)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "pysweep"
    users = sorted(str(p.relative_to(root)) for p in root.rglob("*.py")
                   if "compile_library(" in p.read_text() and (p.parts[-2] != "toolchain" or p.name == "ccache.py"))
    assert users == ["toolchain/ccache.py"]


# a library of two trees: one with a prefix macro and a header, one calling it
_UNIT = (("answer.c", b'#include "answer.h"\nint PREFIXED(answer)(int x) { return SCALE * x + 1; }\n'),
         ("answer.h", b"#define SCALE 2\n#define CAT(a, b) a##b\n#define XCAT(a, b) CAT(a, b)\n"
                      b"#define PREFIXED(n) XCAT(PFX, n)\n"))
_MAIN = (("main.c", b"int u0_answer(int);\nint pysweep_answer(int x) { return u0_answer(x) + 100; }\n"),)


def _trees(unit=_UNIT, flags=("-DPFX=u0_",)):
    from pysweep.toolchain.ccache import SourceTree

    return [SourceTree(unit, ("answer.c",), flags), SourceTree(_MAIN, ("main.c",))]


def test_a_library_of_several_source_trees_is_compiled_once_and_keyed_by_every_file(tmp_path):
    from pysweep.toolchain.ccache import compiled_sources_library

    link = ["-shared", "-fPIC"]
    a = compiled_sources_library(_trees(), ["-std=c99", "-O2", "-fPIC"], link, prefix="m", what="x", cache_dir=tmp_path)
    b = compiled_sources_library(_trees(), ["-std=c99", "-O2", "-fPIC"], link, prefix="m", what="x", cache_dir=tmp_path)
    assert not a.reused and b.reused and a.path == b.path and _call(b, 20) == 141
    assert [p.name for p in tmp_path.iterdir()] == [a.path.name]  # no temporary files left
    # a header (not compiled itself) is part of the key, as the tree's own flags
    header = (_UNIT[0], ("answer.h", _UNIT[1][1].replace(b"SCALE 2", b"SCALE 3")))
    c = compiled_sources_library(_trees(header), ["-std=c99", "-O2", "-fPIC"], link, prefix="m", what="x",
                                 cache_dir=tmp_path)
    assert not c.reused and c.path != a.path and _call(c, 20) == 161
    # the prefix undefined: the symbol is missing at the link (-z defs), nothing is left in the cache
    n = len(list(tmp_path.iterdir()))
    with pytest.raises(CompileError, match="(?s)linking x failed.*u0_answer"):
        compiled_sources_library(_trees(flags=()), ["-std=c99", "-O2", "-fPIC"], [*link, "-Wl,-z,defs"], prefix="m",
                                 what="x", cache_dir=tmp_path)
    with pytest.raises(CompileError, match="compiling x failed \\(answer.c\\)"):
        compiled_sources_library(_trees(((_UNIT[0][0], b"int f( {"), _UNIT[1])), ["-std=c99"], link, prefix="m",
                                 what="x", cache_dir=tmp_path)
    assert len(list(tmp_path.iterdir())) == n


def test_a_library_that_fails_to_build_is_not_compiled_again_in_the_process(tmp_path, monkeypatch):
    from pysweep.toolchain import ccache

    broken = _trees(((_UNIT[0][0], b"int f( {"), _UNIT[1]))
    with pytest.raises(CompileError, match="compiling x failed") as first:
        ccache.compiled_sources_library(broken, ["-std=c99"], ["-shared"], prefix="m", what="x", cache_dir=tmp_path)

    def compiler(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(ccache, "compile_sources_library", compiler)
    with pytest.raises(CompileError) as again:
        ccache.compiled_sources_library(broken, ["-std=c99"], ["-shared"], prefix="m", what="x", cache_dir=tmp_path)
    assert str(again.value) == str(first.value)


def test_a_cached_library_cut_short_is_compiled_again_not_loaded(tmp_path):
    """Loading a truncated ELF library kills the process (SIGBUS): such a cache entry is rebuilt."""
    a = compiled_library(SOURCE, [FLAGS], prefix="t", what="the test library", cache_dir=tmp_path / "a")
    cut = tmp_path / "b" / a.path.name
    cut.parent.mkdir()
    cut.write_bytes(a.path.read_bytes()[: a.path.stat().st_size // 2])
    b = compiled_library(SOURCE, [FLAGS], prefix="t", what="the test library", cache_dir=tmp_path / "b")
    assert b.path == cut and not b.reused and _call(b, 20) == 41
    assert cut.stat().st_size == a.path.stat().st_size


def test_a_build_folder_left_by_a_killed_process_is_removed_by_the_next_build(tmp_path):
    import os
    import time

    from pysweep.toolchain.builder import STALE_BUILD_S

    old, live = tmp_path / "pysweep-cc-killed", tmp_path / "pysweep-cc-building"
    for d in (old, live):
        d.mkdir()
        (d / "source.c").write_text("int f;\n")
    past = time.time() - STALE_BUILD_S - 60
    os.utime(old, (past, past))
    compiled_library(SOURCE, [FLAGS], prefix="t", what="x", cache_dir=tmp_path)
    assert not old.exists() and live.exists()  # a folder of a build that may still run is kept
