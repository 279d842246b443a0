"""The application's defaults, in one place: the paper's model and its names. The library takes
every model and every name from its arguments or from the model's own declarations
(``pysweep.dynamics.forcing``); only the application (paper, studies, exposure, command line)
falls back to these. A model's forcing frequency is never guessed by its name: it is the one the
model declares, or the one named (``--forcing-frequency NAME``)."""

MODEL = "nondimensional"  # the paper's model (pysweep build --model)
AMPLITUDE = "F"  # its forcing amplitude, the swept parameter of the paper's diagrams
FREQUENCY = "Omega"  # its forcing frequency

#: the widest bracket a refinement locates a jump or an onset in the forcing amplitude to (nondimensional
#: F): the grid step / 16, and at most this (``pysweep.charts.refine``'s ``tolerance_cap``)
AMPLITUDE_REFINE_TOLERANCE = 0.5


def refine_tolerance_cap(parameter: str) -> float | None:
    """The application's cap on the refinement tolerance in ``parameter``: ``AMPLITUDE_REFINE_TOLERANCE``
    for the forcing amplitude ``AMPLITUDE``, else None (the grid step / 16 alone)."""
    return AMPLITUDE_REFINE_TOLERANCE if parameter == AMPLITUDE else None
