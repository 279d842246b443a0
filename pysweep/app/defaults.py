"""The application's defaults, in one place: the paper's model and its names. The library takes
every model and every name from its arguments or from the model's own declarations
(``pysweep.dynamics.forcing``); only the application (paper, studies, exposure, command line)
falls back to these. A model's forcing frequency is never guessed by its name: it is the one the
model declares, or the one named (``--forcing-frequency NAME``)."""

MODEL = "nondimensional"  # the paper's model (pysweep build --model)
AMPLITUDE = "F"  # its forcing amplitude, the swept parameter of the paper's diagrams
FREQUENCY = "Omega"  # its forcing frequency
