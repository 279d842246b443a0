"""The build: Modelica source → compiled model → validated FMU.

The front-end driver (``compiler``: rumoca and its workarounds), the model description
(``description``), the generated C glue, compile/pack/validate (``builder``), the FMU cache
(``cache``), the OpenModelica backend (``openmodelica``). Nothing here imports the analyses.
"""
from pysweep.toolchain.builder import MODELS, build_fmu, resolve_model
from pysweep.toolchain.cache import BuiltFMU, default_cache_dir
from pysweep.toolchain.compiler import CompiledModel, compile_model
from pysweep.toolchain.resources import MODELICA_DIR

__all__ = ["MODELS", "MODELICA_DIR", "BuiltFMU", "CompiledModel", "build_fmu", "compile_model",
           "default_cache_dir", "resolve_model"]
