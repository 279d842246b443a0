"""How a model declares its forcing: the one rule, for FMUs (their variables' descriptions,
``pysweep.fmi``) and for the equations compiled from Modelica (``pysweep.equations.modelfunctions``) alike.

A periodically forced model declares its forcing-frequency parameter by that parameter's
description, the Modelica description string, which every exporter writes into the FMU's
``modelDescription.xml``: a settable parameter whose description begins with "forcing frequency"
or "excitation frequency" (any case; e.g. ``parameter Real w = 2 "forcing frequency";``). Its
forcing amplitude likewise, with "forcing amplitude" or "excitation amplitude" (the parameter a
sweep varies when none is named). Exactly one such parameter declares it; none or several
declare nothing, and then the name must be given (``FMUSystem(..., forcing_frequency="w")``,
``--forcing-frequency w``). No name is guessed here: a table of usual names is the application's
fallback (``pysweep.app.defaults``), not the library's.
"""
from __future__ import annotations

FREQUENCY_WORDS = ("forcing frequency", "excitation frequency")
AMPLITUDE_WORDS = ("forcing amplitude", "excitation amplitude")


def declared(descriptions: dict, words: tuple) -> str | None:
    """The one name whose description begins with one of ``words`` (case-insensitive), else None.
    ``descriptions``: {parameter name: description or None}, the settable parameters only."""
    hits = [n for n, d in descriptions.items() if (d or "").strip().lower().startswith(words)]
    return hits[0] if len(hits) == 1 else None


def declared_frequency(descriptions: dict) -> str | None:
    """The declared forcing-frequency parameter (module docstring), or None."""
    return declared(descriptions, FREQUENCY_WORDS)


def declared_amplitude(descriptions: dict) -> str | None:
    """The declared forcing-amplitude parameter (module docstring), or None."""
    return declared(descriptions, AMPLITUDE_WORDS)
