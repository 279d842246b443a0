import pytest


@pytest.fixture(scope="session")
def nvai():
    from pysweep.equations.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("nondimensional")


@pytest.fixture(scope="session")
def duffing():
    from pysweep.equations.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("duffing")
