"""Bad input, table-driven: every row exits 2 with one line ``pysweep CMD: error: ...`` on stderr,
no traceback, and writes nothing (the outputs are checked before any computation)."""
import os
import zipfile
from pathlib import Path

import pytest

from pysweep.cli import main

UNWRITABLE = "/proc/pysweep-test"  # not writable even by root

CASES = [
    # a value given twice or left out is refused, not silently chosen or dropped (re-probe of issue 25)
    ("bifurcation --F 0:500:11 --F 0:100:3", "--F is given twice"),
    ("simulate --set F=1 --set F=2", "F is given twice"),
    ("phase --F 1,,2", "empty item"),
    ("simulate --stop-time 1 --output-interval 5e-324", "above the budget"),
    ("simulate --forcing-frequency nope --stop-time 1", "unknown parameter name 'nope'"),
    # non-finite or out-of-rule numbers
    ("simulate --set F=inf", "not finite"),
    ("simulate --set F=nan", "not finite"),
    ("simulate --set F", "NAME=VALUE"),
    ("simulate --set F=abc", "not a number"),
    ("simulate --start xH=inf", "not finite"),
    ("simulate --stop-time inf", "not finite"),
    ("simulate --stop-time nan", "not finite"),
    ("simulate --stop-time -1", "not > 0"),
    ("simulate --output-interval 0", "not > 0"),
    ("simulate --tolerance -1", "tolerance"),
    ("simulate --interface bogus", "invalid choice"),
    ("simulate --set krnl9=1 --stop-time 1", "krnl2"),
    ("lyapunov --t-transient inf", "not finite"),
    ("lyapunov --t-transient -5", "negative"),
    ("lyapunov --set F=inf", "not finite"),
    ("lyapunov --n-periods -1", "out of range"),
    ("lyapunov --n-periods 1e12", "whole number"),
    ("frf --F nan", "unrecognized arguments"),
    ("frf --set F=nan", "not finite"),
    ("frf --Omega 0:0:1", "<= 0"),
    ("frf --Omega nan:1:3", "not finite"),
    ("frf --Omega -1:1:3", "<= 0"),
    ("frf --set F=300 --set Omega=1.6 --no-sweep", "swept axis"),
    ("stability --F 0:100:1e12", "points"),
    ("stability --F 0:300:0", "0 points"),
    ("stability --Omega -1:1:3", "<= 0"),
    ("stability --F 0:100:3 --Omega 0:2:5", "Omega"),
    ("stability --n-steps 0", "n-steps"),
    ("bifurcation --F 0:500:1e12", "points"),
    ("bifurcation --F 0:500:2.5", "whole number"),
    ("bifurcation --F 0:500", "start:stop:count"),
    ("bifurcation --F 0:500:11 --Omega 1:2:3", "one of --F, --Omega, --vary"),
    ("bifurcation --vary krnl3=0:1:3", "krnl3"),
    ("bifurcation --set krnl3=1", "krnl3"),
    ("bifurcation --states ,", "names no state"),
    ("jumps --rel-jump 0", "not > 0"),
    ("phase --F 1,x", "not a number"),
    ("chart --scheduler not-an-address", "scheduler"),
    ("chart --scheduler tcp://127.0.0.1:1", "could not be reached"),
    ("chart --workers 0", "out of range"),
    ("chart --Omega 0:2:5", "<= 0"),
    ("chart --Omega 1.6:1.7:2 --F 100:200:2 --set Omega=3", "axis of the chart"),
    ("study --vary F=1,2 --Omega 1.6:1.7:2 --F 100:200:2", "axis"),
    ("study --vary krnl2", "NAME=VALUES"),
    ("paper --workers 0", "out of range"),
    # outputs: suffix, a file in the way, unwritable, a folder where a file goes
    ("simulate --out r.txt", "unknown suffix"),
    ("simulate --figure r.xyz", "unknown suffix"),
    ("lyapunov --figure r.xyz", "unknown suffix"),
    ("frf --out r.csv", "unknown suffix"),
    ("simulate --out inputs/afile/r.nc", "is a file"),
    ("simulate --out inputs/dir.nc", "is a folder"),
    (f"simulate --out {UNWRITABLE}/r.nc", "not writable"),
    (f"simulate --figure {UNWRITABLE}/r.png", "not writable"),
    (f"bifurcation --out {UNWRITABLE}/b.nc", "not writable"),
    ("chart --store inputs/afile/x.zarr", "is a file"),
    (f"chart --store {UNWRITABLE}/x.zarr", "not writable"),
    ("chart --fresh --store inputs/userfiles.zarr", "not a Zarr store"),
    ("simulate --out inputs/userfiles.zarr", "not a Zarr store"),
    ("paper --out inputs/afile/p", "is a file"),
    ("build --cache-dir inputs/afile/cache", "is a file"),
    (f"build --cache-dir {UNWRITABLE}", "not writable"),
    # FMUs that cannot be used
    ("simulate --fmu inputs/missing.fmu", "does not exist"),
    ("simulate --fmu inputs/dir.fmu", "not a file"),
    ("simulate --fmu inputs/notzip.fmu", "not a zip"),
    ("simulate --fmu inputs/noxml.fmu", "modelDescription"),
    ("simulate --fmu inputs/badxml.fmu", "modelDescription"),
    ("simulate --fmu inputs/nobinary.fmu", "no binary"),
    ("simulate --fmu inputs/brokenbin.fmu", "cannot be instantiated"),
    ("simulate --fmu inputs/guid.fmu", "GUID is {00000000-0000-0000-0000-000000000000}"),
    ("bifurcation --fmu inputs/guid.fmu", "GUID"),
    ("lyapunov --fmu inputs/brokenbin.fmu", "cannot be instantiated"),
    ("chart --fmu inputs/nobinary.fmu", "no binary"),
    # Modelica files that cannot be read
    ("simulate --mo inputs/missing.mo --model M", "does not exist"),
    ("simulate --mo inputs/latin1.mo --model M", "UTF-8"),
    ("simulate --mo inputs/modir.mo --model M", "is a folder"),
    ("build --mo inputs/latin1.mo --model M", "UTF-8"),
    ("frf --mo inputs/latin1.mo --model M", "UTF-8"),
    # the old dialect is refused, never guessed (no abbreviations: --output is not --output-interval)
    ("simulate --output r.nc", "unrecognized arguments"),
    ("bifurcation --grid 0:500:11", "unrecognized arguments"),
    ("chart --omega 1.4:2:3", "unrecognized arguments"),
    # --json does not turn an error into output
    ("simulate --json --set F=inf", "not finite"),
    # the swept parameter is not also --set; tolerances FMI accepts; whole counts in the message
    ("bifurcation --F 0:300:5 --set F=3", "beside the swept --F"),
    ("phase --Omega 1.5,1.6 --set Omega=1.7", "beside the swept --Omega"),
    ("bifurcation --vary krnl2=1e-8:3e-8:3 --set krnl2=2e-8", "beside the swept --vary krnl2"),
    ("simulate --tolerance 1", "relative tolerance in (0, 0.1]"),
    ("lyapunov --tolerance 0.5", "relative tolerance in (0, 0.1]"),
    ("export --tolerance 1", "relative tolerance in (0, 0.1]"),
    ("export --step-size 0", "not > 0"),
    ("bifurcation --F 0:500:100001", "has 100001 points"),
    # total work: estimated memory or output above --budget (default 4 GB), refused up front
    ("stability --F 0:500:100000 --Omega 1.4:2:100000", "needs about 3.2 TB of memory or output, above the budget"),
    ("export --stop-time 100 --step-size 1e-12", "above the budget of 4 GB"),
    ("chart --F 0:500:100000 --Omega 1.4:2:100000", "above the budget"),
    ("study --vary krnl2=1e-8,2e-8 --F 0:500:10000 --Omega 1.4:2:10000", "above the budget"),
    ("bifurcation --n-periods 10000000", "above the budget"),
    ("phase --F 100 --n-periods 1000000 --samples-per-period 1000", "above the budget"),
    ("lyapunov --n-periods 10000000 --dt 0.0001", "above the budget"),
    ("simulate --stop-time 1e6 --output-interval 1e-5 --out r.csv --budget 100MB", "above the budget of 100 MB"),
    ("frf --Omega 0.5:2.5:100000 --n-periods 10000000", "above the budget"),
    ("stability --budget 0", "not a size > 0"),
    ("stability --budget lots", "not a size"),
    # FMUs that cannot be used: FMI 3.0 too, and unsafe zip entries
    ("simulate --fmu inputs/absolute.fmu", "unsafe path"),
    ("simulate --fmu inputs/dotdot.fmu", "unsafe path"),
    ("simulate --fmu inputs/token3.fmu", "wrong instantiationToken"),
    ("simulate --fmu inputs/garbage3.fmu", "cannot be instantiated"),
    ("lyapunov --fmu inputs/token3.fmu", "instantiation token"),
    ("frf --fmu inputs/absolute.fmu", "unsafe path"),
]


def _rezip(src: Path, dst: Path, edit, extra: tuple[str, bytes] | None = None) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = edit(item.filename, zin.read(item.filename))
            if data is not None:
                zout.writestr(item, data)
        if extra is not None:
            zout.writestr(zipfile.ZipInfo(extra[0]), extra[1])


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, fmus):
    d = tmp_path_factory.mktemp("bad") / "inputs"
    d.mkdir()
    good = Path(fmus["linear"])
    (d / "afile").write_text("a file, not a folder")
    (d / "dir.nc").mkdir()
    (d / "dir.fmu").mkdir()
    (d / "modir.mo").mkdir()
    (d / "userfiles.zarr").mkdir()
    (d / "userfiles.zarr" / "thesis.tex").write_text("precious")
    (d / "notzip.fmu").write_text("not a zip")
    with zipfile.ZipFile(d / "noxml.fmu", "w") as z:
        z.writestr("readme.txt", "no model description")
    _rezip(good, d / "badxml.fmu", lambda n, b: b"<fmiModelDescription" if n == "modelDescription.xml" else b)
    _rezip(good, d / "nobinary.fmu", lambda n, b: None if n.startswith("binaries/") else b)
    _rezip(good, d / "brokenbin.fmu", lambda n, b: b"\x7fELF garbage" if n.endswith(".so") else b)
    import re

    _rezip(good, d / "guid.fmu", lambda n, b: re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', b)
           if n == "modelDescription.xml" else b)
    _rezip(good, d / "absolute.fmu", lambda n, b: b, extra=("/tmp/pysweep-test-absolute.txt", b"outside"))
    _rezip(good, d / "dotdot.fmu", lambda n, b: b, extra=("resources/../../outside.txt", b"outside"))
    from pysweep.toolchain import build_fmu

    good3 = Path(build_fmu("linear", fmi_version=3).path)
    _rezip(good3, d / "token3.fmu", lambda n, b: re.sub(rb'instantiationToken="[^"]*"',
                                                       b'instantiationToken="{00000000-0000-0000-0000-000000000000}"', b)
           if n == "modelDescription.xml" else b)
    _rezip(good3, d / "garbage3.fmu", lambda n, b: b"\x7fELF garbage" if n.endswith(".so") else b)
    (d / "latin1.mo").write_bytes("model M \"caf\xe9\" Real x(start = 1); equation der(x) = -x; end M;".encode("latin-1"))
    return d


def _files(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize("command, needle", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_clean_line(command, needle, inputs, monkeypatch, capsys):
    work = inputs.parent
    monkeypatch.chdir(work)
    before = _files(work)
    rc = main(command.split())
    assert os.getcwd() == str(work)  # fmpy leaves the cwd in the binaries folder of an FMU it fails to load
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith(f"pysweep {command.split()[0]}: error: "), err
    assert needle in lines[0] and "Traceback" not in err
    assert out == ""
    assert _files(work) == before  # nothing written, nothing deleted
    assert (inputs / "userfiles.zarr" / "thesis.tex").read_text() == "precious"
    assert not Path("/tmp/pysweep-test-absolute.txt").exists() and not (work.parent / "outside.txt").exists()


def test_the_table_is_large_enough():
    assert len(CASES) >= 40 and len({c for c, _ in CASES}) == len(CASES)


def test_debug_shows_the_traceback(capsys):
    assert main(["simulate", "--set", "F=inf", "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_the_fmu_probe_leaves_no_folder(inputs, monkeypatch, tmp_path):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for name in ("guid.fmu", "brokenbin.fmu", "token3.fmu", "garbage3.fmu"):
        assert main(["simulate", "--fmu", str(inputs / name), "--out", str(tmp_path / "r.nc")]) == 2
    assert list(tmp_path.iterdir()) == []


def test_a_folder_of_user_files_named_zarr_is_not_replaced(tmp_path, capsys):
    folder = tmp_path / "mine.zarr"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep")
    assert main(["simulate", "--stop-time", "1", "--out", str(folder)]) == 2
    assert "not a Zarr store" in capsys.readouterr().err and (folder / "notes.txt").read_text() == "keep"
