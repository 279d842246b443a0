import pytest


@pytest.fixture(scope="session")
def fmus():
    """Paths of the shipped models' FMUs, built (or reused from the cache) once per session."""
    from pysweep.toolchain import MODELS, build_fmu

    return {name: build_fmu(name).path for name in MODELS}


@pytest.fixture(scope="module")
def nvai(fmus):
    """An ``FMUSystem`` of the shipped nondimensional model, one per test module (tests/hbm has its
    own ``nvai``: the model functions)."""
    from pysweep.fmi.system import FMUSystem

    s = FMUSystem(fmus["nondimensional"])
    yield s
    s.close()


@pytest.fixture(scope="session")
def nvai_functions():
    """The shipped nondimensional model's equations as functions (``pysweep.equations``); tests/hbm
    names them ``nvai``."""
    from pysweep.equations.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("nondimensional")


@pytest.fixture(scope="session")
def duffing_functions():
    """The Duffing oracle's equations as functions; tests/hbm names them ``duffing``."""
    from pysweep.equations.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("duffing")
