"""Where the build finds its inputs: the shipped Modelica library and the FMI C sources.

In a wheel or sdist install they are package data (``pysweep/toolchain/modelica``,
``pysweep/toolchain/csrc``, mapped there from the repository's top-level ``modelica/`` and ``fmu/``
folders by ``setup.py``); in a source checkout (editable install, tests) they are read from those
top-level folders directly, so the repository keeps one copy.
"""
from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent
_REPO = _HERE.parent.parent


def _first_existing(*candidates: Path) -> Path:
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


#: The shipped Modelica library (packages ``NVAI`` and ``Oracles``).
MODELICA_DIR = _first_existing(_HERE / "modelica", _REPO / "modelica")
#: The FMI C sources: ``common/`` the core both glues share (state machine, tolerance rule,
#: identity, checks, Dormand–Prince 5(4), FMU states), ``fmi2/`` and ``fmi3/`` the thin API files.
C_SOURCE_DIR = _first_existing(_HERE / "csrc", _REPO / "fmu")
COMMON_DIR = C_SOURCE_DIR / "common"
API_DIRS = {2: C_SOURCE_DIR / "fmi2", 3: C_SOURCE_DIR / "fmi3"}
#: compiled into every FMU, beside the API file ``fmi<version>/fmi<version>_glue.c``
COMMON_SOURCES = ("glue_core.c", "dopri5.c")
COMMON_HEADERS = ("glue_core.h", "dopri5.h", "model.h")
#: force-included into every translation unit of the shipped binary (the glibc baseline)
GLIBC_HEADER = "pysweep_glibc.h"


def glue_sources(fmi_version: int) -> dict[str, Path]:
    """The glue's files an FMU of ``fmi_version`` ships in ``sources/`` (flat: name -> file), the
    C files (API file first, then the core) before the headers."""
    api = API_DIRS[fmi_version] / f"fmi{fmi_version}_glue.c"
    files = {api.name: api}
    files.update({f: COMMON_DIR / f for f in COMMON_SOURCES + COMMON_HEADERS + (GLIBC_HEADER,)})
    return files
