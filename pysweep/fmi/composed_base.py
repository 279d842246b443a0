"""What the composed systems of an SSP share (``pysweep.fmi.composed``: the Model Exchange
composition, ``pysweep.fmi.composed_cs``: the co-simulation master): the SSP read and checked once
per content (``SSPFile``: its ``Composition`` and ``ModelInfo``), and ``ComposedBase`` (the
parameters by the system's names, the forcing parameters, a unit's instance and values, writing
open inputs, closing)."""
from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np

from pysweep.dynamics.protocol import SystemBase
from pysweep.errors import InputError
from pysweep.fmi.composition import ME, checked_parameters, compose_system, forcing_of, write_variables
from pysweep.fmi.instance import open_instance
from pysweep.toolchain.cache import file_sha256

_LOCK = threading.Lock()
_OPENED: dict = {}


class SSPFile:
    """SSPFile(path): an SSP on disk, read and checked once per content (``open``).

    Attributes: path (resolved), sha256, description (``SystemDescription``), composition
    (``pysweep.fmi.composition.Composition``), info (its ``ModelInfo``), folder (where its FMUs are
    unpacked; removed at exit).

    Raises:
        InputError: not a readable SSP 1.0 file, or a rule of the system broken (a missing FMU,
            unit-mismatched ports, an unconnected input, an algebraic loop, ...).
    """

    def __init__(self, path):
        from pysweep.fmi.ssp.ssd import read_ssp

        p = Path(path)
        if not p.is_file():
            raise InputError(f"no SSP file at {str(path)!r}", value=str(path), rule="the path of an existing .ssp file",
                             fix="write one with pysweep compose")
        self.path = p.resolve()
        self.sha256 = file_sha256(self.path)
        self.folder = tempfile.mkdtemp(prefix="pysweep-ssp-")
        atexit.register(shutil.rmtree, self.folder, ignore_errors=True)
        self.description = read_ssp(self.path, self.folder)
        self.composition = compose_system(self.description)
        self.info = self.composition.info

    @classmethod
    def open(cls, path) -> SSPFile:
        """The SSPFile of ``path``, shared by every system of the same content in this process."""
        p = Path(path)
        key = f"{p.resolve()}:{file_sha256(p)}" if p.is_file() else str(p)
        with _LOCK:
            found = _OPENED.get(key)
        if found is None:
            found = cls(p)
            with _LOCK:
                _OPENED[key] = found
        return found

    def __repr__(self) -> str:
        return f"SSPFile({self.path.name}, {len(self.composition.units)} components, {self.sha256[:12]})"


def read_composed_info(path):
    """The ``ModelInfo`` of the system in the SSP at ``path`` (``pysweep.fmi.check.read_info``'s
    answer for an .ssp)."""
    return SSPFile.open(path).info


class ComposedBase(SystemBase):
    """What the composed systems (``ComposedSystem``, and the co-simulation master
    ``pysweep.fmi.composed_cs.CoSimulatedSystem``) share: the SSP file and its composition, the
    forcing parameters, the parameters by the system's names, a unit's instance and values, writing
    open inputs, closing."""

    interface: str = ME
    _counter = 0

    def _open_file(self, ssp) -> None:
        self.file = ssp if isinstance(ssp, SSPFile) else SSPFile.open(ssp)
        self.composition = self.file.composition
        self.info, self.fmu_path, self.fmi_version = self.file.info, self.file.path, self.file.info.fmi_version
        self._insts = [None] * len(self.composition.units)
        self._fresh = [True] * len(self.composition.units)

    def _forcing(self, frequency, amplitude) -> tuple:
        declared = forcing_of(self.composition)
        out = []
        for given, own in zip((frequency, amplitude), declared):
            if given is not None:
                given = self.composition.parameter(given)
            out.append(given if given is not None else own)
        return tuple(out)

    def _instantiate(self, i: int) -> None:
        unit = self.composition.units[i]
        if self._insts[i] is not None:
            self._insts[i].free()
        ComposedBase._counter += 1
        self._insts[i] = open_instance(unit.file, self.interface, f"{unit.name}_{ComposedBase._counter}",
                                       self._unit_library(i))
        self._fresh[i] = True

    def _unit_library(self, i: int) -> tuple | None:
        """``(path, prefix)`` of the fused library unit i is instantiated from, or None: its binary."""
        return None

    # ------------------------------------------------------------------ parameters
    def configure(self, parameters: dict | None = None, start_values: dict | None = None) -> None:
        """configure(parameters, start_values=None): replace the parameter set given over the SSP's
        default set; effective at the next ``reinit``. A composed system takes no other start
        values (its states are the ``reinit`` state)."""
        if start_values:
            raise InputError(f"start values {sorted(start_values)} for a composed system", value=sorted(start_values),
                             rule="a composed system's start is its state (reinit(state))",
                             fix="give the states to reinit, or parameters to configure")
        self.parameters = checked_parameters(self.composition, dict(parameters or {}))

    def set_parameters(self, **values: float) -> None:
        self.parameters = {**self.parameters, **checked_parameters(self.composition, values)}

    @property
    def start_values(self) -> dict:
        return {}

    def parameter_value(self, name: str) -> float:
        key = self.composition.parameter(name)
        return self.parameters.get(key, self.composition.defaults[key])

    def _unit_values(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        unit = self.composition.units[i]
        names = list(unit.values)
        vr = np.array([unit.info.variables[n].vr for n in names], dtype=np.uint32)
        vals = np.array([self.parameters.get(unit.settable[n], unit.values[n]) for n in names], dtype=float)
        return vr, vals

    def write(self, names, values) -> None:
        """write(names, values): set unconnected inputs (or other settable variables) of the
        components now."""
        write_variables(self.composition, self._insts, names, values, self.t)

    def input_slope_mode(self, names):
        """None: a composed system holds its unconnected inputs over each step."""
        return None

    def close(self) -> None:
        insts, self._insts = getattr(self, "_insts", None) or [], []
        for inst in insts:
            if inst is not None:
                inst.free()
