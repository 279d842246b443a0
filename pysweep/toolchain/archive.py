"""Limits on what an FMU archive may unpack to, checked before anything is read or extracted.

A zip declares every member's uncompressed size, and Python's ``zipfile`` (which FMPy's
``extract`` and ``read_model_description`` use) never produces more bytes than a member declares,
so the declared sizes bound what extraction can write. ``check_fmu_archive`` refuses, with one
``InputError``:

- more than ``MAX_MEMBERS`` members;
- a declared total above the budget: ``PYSWEEP_FMU_UNZIP_LIMIT`` bytes if set, else ``MAX_UNZIPPED``;
- a member larger than ``RATIO_FLOOR`` that is compressed more than ``MAX_RATIO`` : 1 (deflate
  reaches ~1000 : 1 only on degenerate data such as runs of zeros; a compiled binary or an XML file
  compresses 3-20 : 1).

Genuine FMUs are far inside these limits (pysweep's own: < 1 MB unpacked); a genuine large one can
raise the budget with the environment variable.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

from pysweep.errors import InputError

MAX_UNZIPPED = 1 << 30  # 1 GiB
MAX_MEMBERS = 65536
MAX_RATIO = 200
RATIO_FLOOR = 1 << 20  # members below 1 MiB may be compressed arbitrarily well
LIMIT_VARIABLE = "PYSWEEP_FMU_UNZIP_LIMIT"


def unzip_budget() -> int:
    """The byte budget of one FMU's unpacked contents (``PYSWEEP_FMU_UNZIP_LIMIT`` or 1 GiB)."""
    text = os.environ.get(LIMIT_VARIABLE)
    if text is None:
        return MAX_UNZIPPED
    try:
        value = int(float(text))
    except (ValueError, OverflowError):
        value = -1
    if value <= 0:
        raise InputError(f"{LIMIT_VARIABLE}={text!r} is not a positive number of bytes", value=text,
                         rule="a byte count > 0", fix=f"e.g. {LIMIT_VARIABLE}=4e9, or unset it for 1 GiB")
    return value


def _gib(n: float) -> str:
    return f"{n / (1 << 30):.3g} GiB" if n >= 1 << 30 else f"{n / (1 << 20):.3g} MiB"


def check_fmu_archive(path: str | Path) -> None:
    """Refuse (InputError) an FMU whose declared contents exceed the limits above; a file that is
    not a zip is left to the reader (which reports it)."""
    p = Path(path)
    try:
        with zipfile.ZipFile(p) as zf:
            members = zf.infolist()
    except (OSError, zipfile.BadZipFile):
        return
    fix = f"check where the FMU comes from; if it is genuine, raise the budget with {LIMIT_VARIABLE}=BYTES"
    if len(members) > MAX_MEMBERS:
        raise InputError(f"FMU {p.name} has {len(members)} archive members", value=len(members),
                         rule=f"at most {MAX_MEMBERS} members", fix="check where the FMU comes from")
    budget = unzip_budget()
    total = sum(m.file_size for m in members)
    if total > budget:
        raise InputError(f"FMU {p.name} ({_gib(p.stat().st_size)}) declares {_gib(total)} of contents (a zip bomb?)",
                         value=total, rule=f"at most {_gib(budget)} unpacked", fix=fix)
    for m in members:
        if m.file_size > RATIO_FLOOR and m.file_size > MAX_RATIO * max(m.compress_size, 1):
            raise InputError(f"FMU {p.name}: member {m.filename!r} declares {_gib(m.file_size)} from "
                             f"{m.compress_size} compressed bytes (a zip bomb?)", value=m.filename,
                             rule=f"members above {_gib(RATIO_FLOOR)} compress at most {MAX_RATIO}:1", fix=fix)
