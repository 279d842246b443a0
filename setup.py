"""Package layout for setuptools (the metadata is in pyproject.toml).

The installed distribution has one top-level package, ``pysweep``. The repository's top-level
``modelica/`` (the Modelica library) and ``fmu/`` (the FMI C sources) are mapped into it as
``pysweep/toolchain/modelica`` and ``pysweep/toolchain/csrc``, so a wheel can build FMUs without the
source tree; in a checkout ``pysweep.toolchain.resources`` reads the top-level folders directly.
"""
from pathlib import Path

from setuptools import find_packages, setup

packages = find_packages(include=["pysweep", "pysweep.*"])
data_roots = {"pysweep.toolchain.modelica": "modelica", "pysweep.toolchain.csrc": "fmu"}
data_packages = {}
for package, folder in data_roots.items():
    for d in [Path(folder), *sorted(p for p in Path(folder).rglob("*") if p.is_dir())]:
        if "__pycache__" not in d.parts:
            data_packages[".".join([package, *d.relative_to(folder).parts])] = d.as_posix()

setup(
    packages=packages + list(data_packages),
    package_dir=data_packages,
    package_data={p: ["*.mo", "package.order", "*.md", "*.c", "*.h", "*.html"] for p in data_packages},
)
