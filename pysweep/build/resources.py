"""Where the build finds its inputs: the shipped Modelica library and the FMI C sources.

In a wheel or sdist install they are package data (``pysweep/build/modelica``,
``pysweep/build/csrc``, mapped there from the repository's top-level ``modelica/`` and ``fmu/``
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
#: The FMI C sources (``fmi2/``: state machine, ME, CS with Dormand–Prince 5(4), FMU state).
C_SOURCE_DIR = _first_existing(_HERE / "csrc", _REPO / "fmu")
GLUE_DIR = C_SOURCE_DIR / "fmi2"
