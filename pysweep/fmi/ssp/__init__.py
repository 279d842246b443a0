"""Systems of connected component FMUs in SSP 1.0 (System Structure and Parameterization).

``wire_by_name`` connects component FMUs by port name (the project's machine, hand-arm system
and absorber are composed into a ``SystemDescription`` by ``pysweep.app.compose``); ``write_ssp``
writes a system as a ``.ssp`` (SystemStructure.ssd, the FMUs under resources/, the parameter set as
.ssv) that FMPy and libcosim run; ``read_ssp`` reads an SSP back into the same pure-data description,
with each component's FMU interface (ports, units, feedthrough), for pysweep's own analyses;
``check_system`` states the rules a system must satisfy.
"""
from pysweep.fmi.ssp.compose import wire_by_name
from pysweep.fmi.ssp.interface import FMUInterface, Port, read_interface
from pysweep.fmi.ssp.ssd import extract_ssp, read_ssp, write_ssp
from pysweep.fmi.ssp.system import Component, Connection, ParameterSet, SystemDescription, algebraic_loop, check_system

__all__ = ["Component", "Connection", "FMUInterface", "ParameterSet", "Port", "SystemDescription", "algebraic_loop",
           "check_system", "extract_ssp", "read_interface", "read_ssp", "wire_by_name", "write_ssp"]
