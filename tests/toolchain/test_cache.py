"""Where FMUs are kept: the user cache by default, overridable, checked for writability."""
from __future__ import annotations

import os

import pytest

from pysweep.errors import InputError
from pysweep.toolchain import cache


def test_default_is_the_user_cache_not_the_install(monkeypatch, tmp_path):
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.default_cache_dir() == tmp_path / "xdg" / "pysweep" / "fmus"
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "mine"))
    assert cache.default_cache_dir() == tmp_path / "mine"


def test_the_remembered_default_follows_the_environment(monkeypatch, tmp_path):
    """default_cache_dir is kept per environment (it is asked for before every compiled loop call):
    a changed HOME, XDG_CACHE_HOME or PYSWEEP_CACHE_DIR gives the new directory at once, and going
    back gives the old one."""
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "h1"))
    assert cache.default_cache_dir() == tmp_path / "h1" / ".cache" / "pysweep" / "fmus"
    monkeypatch.setenv("HOME", str(tmp_path / "h2"))
    assert cache.default_cache_dir() == tmp_path / "h2" / ".cache" / "pysweep" / "fmus"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache.default_cache_dir() == tmp_path / "x" / "pysweep" / "fmus"
    monkeypatch.setenv(cache.CACHE_ENV, "~/mine")
    assert cache.default_cache_dir() == tmp_path / "h2" / "mine"
    monkeypatch.delenv(cache.CACHE_ENV)
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "h1"))
    assert cache.default_cache_dir() == tmp_path / "h1" / ".cache" / "pysweep" / "fmus"


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only directories")
def test_unwritable_cache_is_a_clear_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(InputError, match="not writable"):
        cache.writable_cache(ro / "fmus")


def test_cache_path_that_is_a_file_is_a_clear_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="not writable") as info:
        cache.writable_cache(f)
    assert "--cache-dir" in info.value.fix
