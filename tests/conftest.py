import pytest


@pytest.fixture(scope="session")
def fmus():
    """Paths of the shipped models' FMUs, built (or reused from the cache) once per session."""
    from pysweep.build import MODELS, build_fmu

    return {name: build_fmu(name).path for name in MODELS}
