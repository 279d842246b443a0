"""pysweep: nonlinear-vibration analysis of lumped models exchanged as FMUs.

The public API, re-exported here and imported on first use (so that ``import pysweep`` stays fast):

- build: ``build_fmu``, ``compile_model``, ``simulate``
- time domain (any FMI 2.0/3.0 FMU, co-simulation or model exchange): ``FMUSystem``, ``open_system``,
  ``StroboscopicMap``, ``periodic_orbit``, ``stroboscopic_period``, ``bifurcation``, ``run_column``,
  ``phase_portrait``, ``find_extrema``, ``detect_jumps``, ``sweep_jumps``, ``lyapunov_spectrum``,
  ``floquet_spectrum``, ``classify``, ``TwinRuns``, ``variational_spectrum``
- harmonic balance: ``ModelFunctions``, ``FMUModelFunctions``, ``HBMProblem``,
  ``frequency_response``, ``force_response``, ``select_harmonics``, ``stability_chart``
- charts and studies: ``lyapunov_chart``, ``parametric_study``, ``reproduce_paper``
- errors: ``PysweepError`` and its family.

(The single-direction sweep is ``pysweep.timedomain.sweep.sweep``; it is not re-exported because its name is
that of its module.)
"""
from importlib import import_module

from pysweep._version import __version__

_EXPORTS = {
    "BuiltFMU": "pysweep.toolchain", "build_fmu": "pysweep.toolchain", "CompiledModel": "pysweep.toolchain",
    "compile_model": "pysweep.toolchain",
    "SimulationResult": "pysweep.app.simulate", "simulate": "pysweep.app.simulate",
    "BuildError": "pysweep.errors", "FMICallError": "pysweep.errors", "InputError": "pysweep.errors",
    "ModelicaError": "pysweep.errors", "PysweepError": "pysweep.errors", "ToolchainError": "pysweep.errors",
    "UnknownNameError": "pysweep.errors", "RunError": "pysweep.errors",
    "FMUSystem": "pysweep.fmi.system", "open_system": "pysweep.fmi.system",
    "StroboscopicMap": "pysweep.timedomain.periodic", "periodic_orbit": "pysweep.timedomain.periodic",
    "stroboscopic_period": "pysweep.timedomain.periodic",
    "bifurcation": "pysweep.timedomain.sweep", "run_column": "pysweep.timedomain.sweep",
    "phase_portrait": "pysweep.timedomain.sweep",
    "find_extrema": "pysweep.timedomain.sampling",
    "detect_jumps": "pysweep.timedomain.jumps", "sweep_jumps": "pysweep.timedomain.jumps",
    "lyapunov_spectrum": "pysweep.timedomain.lyapunov", "floquet_spectrum": "pysweep.timedomain.lyapunov",
    "classify": "pysweep.timedomain.lyapunov", "TwinRuns": "pysweep.timedomain.lyapunov",
    "variational_spectrum": "pysweep.timedomain.variational",
    "ModelFunctions": "pysweep.equations.modelfunctions", "FMUModelFunctions": "pysweep.equations.modelfunctions",
    "HBMProblem": "pysweep.hbm.residual",
    "frequency_response": "pysweep.hbm.frf", "force_response": "pysweep.hbm.frf",
    "select_harmonics": "pysweep.hbm.frf", "frf_analysis": "pysweep.hbm.frf",
    "stability_chart": "pysweep.charts.stability_chart",
    "lyapunov_chart": "pysweep.charts.lyapunov_chart",
    "parametric_study": "pysweep.app.studies",
    "reproduce_paper": "pysweep.app.paper",
}
__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pysweep' has no attribute {name!r}")
