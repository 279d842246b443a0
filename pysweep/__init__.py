"""pysweep: nonlinear-vibration analysis of lumped models exchanged as FMUs.

Public API: ``build_fmu``, ``compile_model``, ``simulate`` and the error family; the analysis
modules (``pysweep.system``, ``pysweep.sweep``, ``pysweep.lyapunov``, ``pysweep.hbm``, ...) are
imported on use. Names are resolved lazily so that ``fmu`` (the build) and ``pysweep`` can import
each other's pieces in any order.
"""
from importlib import import_module

_EXPORTS = {
    "BuiltFMU": "fmu.build", "build_fmu": "fmu.build",
    "CompiledModel": "fmu.compiler", "compile_model": "fmu.compiler",
    "SimulationResult": "pysweep.simulate", "simulate": "pysweep.simulate",
    "BuildError": "pysweep.errors", "FMICallError": "pysweep.errors", "InputError": "pysweep.errors",
    "ModelicaError": "pysweep.errors", "PysweepError": "pysweep.errors",
    "ToolchainError": "pysweep.errors", "UnknownNameError": "pysweep.errors",
}
__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pysweep' has no attribute {name!r}")
