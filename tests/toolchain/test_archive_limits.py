"""A zip bomb is refused before anything is read or unpacked: a small FMU that declares GiBs of
contents, a member compressed 1000 : 1, and a total above the budget (overridable with
PYSWEEP_FMU_UNZIP_LIMIT) give one InputError; through the CLI, one line and exit 2, fast, nothing
written."""
import os
import shutil
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from pysweep.errors import InputError
from pysweep.fmi.file import FMUFile
from pysweep.toolchain.archive import LIMIT_VARIABLE, check_fmu_archive

GIB = 1 << 30


def _declare(path: Path, member: str, size: int) -> None:
    """Rewrite the uncompressed size the archive declares for ``member`` (local header and central
    directory), as a zip bomb declares its real size: the archive itself stays small."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        local = zf.getinfo(member).header_offset
    assert data[local:local + 4] == b"PK\x03\x04"
    struct.pack_into("<I", data, local + 22, size)
    central = data.rfind(b"PK\x01\x02", 0, len(data))
    while data[central + 46:central + 46 + len(member)] != member.encode():
        central = data.rfind(b"PK\x01\x02", 0, central)
    struct.pack_into("<I", data, central + 24, size)
    path.write_bytes(bytes(data))


@pytest.fixture()
def bomb(fmus, tmp_path):
    """A genuine FMU (Duffing) with one more member that declares 3 GiB."""
    path = tmp_path / "bomb.fmu"
    shutil.copy(fmus["duffing"], path)
    with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("resources/zeros.bin", bytes(1 << 16))
    _declare(path, "resources/zeros.bin", 3 * GIB)
    assert path.stat().st_size < 200_000
    return path


def test_declared_gibs_are_refused_before_reading(bomb):
    with zipfile.ZipFile(bomb) as zf:  # what extraction would be asked to write
        assert zf.getinfo("resources/zeros.bin").file_size == 3 * GIB
    with pytest.raises(InputError, match=r"declares 3 GiB of contents \(a zip bomb\?\)") as info:
        check_fmu_archive(bomb)
    assert "at most 1 GiB unpacked" in str(info.value) and LIMIT_VARIABLE in info.value.fix
    with pytest.raises(InputError, match="zip bomb"):
        FMUFile(bomb)  # the FMI layer checks before it reads the model description


def test_a_member_compressed_1000_to_1_is_refused(tmp_path):
    path = tmp_path / "ratio.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", "<fmiModelDescription/>")
        zf.writestr("resources/zeros.bin", bytes(32 << 20))  # 32 MiB of zeros: ~32 kB compressed
    with pytest.raises(InputError, match="members above 1 MiB compress at most 200:1"):
        check_fmu_archive(path)


def test_the_budget_is_stated_and_overridable(tmp_path, monkeypatch):
    path = tmp_path / "big.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("resources/noise.bin", os.urandom(20 << 20))  # incompressible: an honest 20 MiB
    check_fmu_archive(path)
    monkeypatch.setenv(LIMIT_VARIABLE, str(16 << 20))
    with pytest.raises(InputError, match=r"(?s)declares 20 MiB .* at most 16 MiB unpacked"):
        check_fmu_archive(path)
    monkeypatch.setenv(LIMIT_VARIABLE, "1e9")
    check_fmu_archive(path)
    monkeypatch.setenv(LIMIT_VARIABLE, "lots")
    with pytest.raises(InputError, match="not a positive number of bytes"):
        check_fmu_archive(path)


def test_shipped_fmus_are_far_inside_the_limits(fmus):
    for path in fmus.values():
        check_fmu_archive(path)
        with zipfile.ZipFile(path) as zf:
            assert sum(m.file_size for m in zf.infolist()) < 8 << 20


def test_the_cli_refuses_a_bomb_in_one_line_with_exit_2(bomb, tmp_path):
    out = tmp_path / "out" / "sim.csv"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pysweep", "simulate", "--fmu", str(bomb), "--out", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "zip bomb" in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert not out.parent.exists()
    print(f"refused in {elapsed:.1f} s: {lines[0]}")
