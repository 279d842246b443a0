"""What a worker process needs to rebuild a system: a recipe with ``open()`` (a configured system)
and ``states`` (its state names). An FMU's or an SSP's recipe is ``pysweep.fmi.system.SystemSpec``
(path, hash, settings: the worker opens the file itself); a system written in Python is its own
recipe when it pickles (:class:`PickledSystem`)."""
from __future__ import annotations

import pickle
from dataclasses import dataclass

from pysweep.errors import InputError


@dataclass(frozen=True)
class PickledSystem:
    """A Python system sent to the workers as it is: a clone taken when the recipe is made (so later
    changes of the original do not reach it); ``open()`` gives a fresh clone of that."""

    system: object

    @classmethod
    def of(cls, system) -> PickledSystem:
        """The recipe of ``system`` (one InputError if it cannot be pickled)."""
        snapshot = system.clone()
        try:
            pickle.dumps(snapshot)
        except Exception as exc:  # any failure of pickling: the system cannot leave this process
            name = type(system).__name__
            raise InputError(f"the system {name} cannot be sent to worker processes ({type(exc).__name__}: {exc})",
                             value=name, rule="a system run on workers is an FMU, an SSP or a picklable Python class",
                             fix="run it with workers=1 (CLI --workers 1), or make the class picklable") from None
        return cls(snapshot)

    @property
    def states(self) -> tuple:
        return tuple(self.system.state_names)

    def open(self):
        return self.system.clone()
