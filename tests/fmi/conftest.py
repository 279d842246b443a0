import pytest


@pytest.fixture(scope="session")
def vdp_fmu(tmp_path_factory):
    """The hand-written foreign FMI 2.0 Van der Pol FMU (``tests/vanderpol_fmu.py``)."""
    from tests.vanderpol_fmu import build_vanderpol_fmu

    return build_vanderpol_fmu(tmp_path_factory.mktemp("vanderpol"))


@pytest.fixture(scope="session")
def nvai_fmi3():
    """pysweep's FMI 3.0 FMU of the nondimensional NVAI model (Model Exchange + Co-Simulation)."""
    from pysweep.toolchain import build_fmu

    return build_fmu("nondimensional", fmi_version=3).path
