import pytest


@pytest.fixture(scope="session")
def nvai():
    """The shipped nondimensional model's functions (as tests/hbm has it; the root's ``nvai`` is an FMU system)."""
    from pysweep.equations.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("nondimensional")
