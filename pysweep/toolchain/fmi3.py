"""Staging of the FMI 3.0 FMU (``fmu/fmi3``: the FMI 3.0 ME + CS API over the glue core of
``fmu/common`` that the FMI 2.0 FMU uses too) and of the documentation both versions carry.

The FMI 3.0 FMU has the FMI 2.0 value references plus ``time``; its binary is in
``binaries/x86_64-linux`` and its sources are described by ``sources/buildDescription.xml``.
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import uuid
from pathlib import Path

import fmpy

from pysweep.errors import BuildError, ToolchainError
from pysweep.toolchain.annotations import Experiment, model_sources, read_documentation, read_experiment
from pysweep.toolchain.description import (
    build_description_xml,
    documentation_html,
    model_config_h,
    model_description_xml3,
    model_glue_c,
)
from pysweep.toolchain.resources import GLIBC_HEADER, glue_sources

FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")


def fmi3_header_dir() -> Path:
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi3Functions.h").exists():
        raise ToolchainError("FMI 3.0 headers not found in the fmpy package", missing="fmpy/c-code")
    return path


def stage_documentation(compiled, stage: Path, experiment: Experiment) -> None:
    """``documentation/index.html`` from the model's Documentation annotation, and the model's own
    .mo sources (its file, the files of the classes it extends, the package.mo) beside it."""
    docs = stage / "documentation"
    docs.mkdir(parents=True, exist_ok=True)
    info = read_documentation(compiled.mo_path) if compiled.mo_path else None
    (docs / "index.html").write_text(documentation_html(compiled, info, experiment))
    if compiled.mo_path:
        (docs / "modelica").mkdir(exist_ok=True)
        for mo in model_sources(compiled.mo_path):
            shutil.copy(mo, docs / "modelica" / mo.name)


_TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def content_token(compiled, sources: Path, experiment, version: str) -> str:
    """The instantiation token: a hash of the model description (its token a placeholder) and of
    the source files staged with the placeholder token."""
    desc = model_description_xml3(compiled, _TOKEN_PLACEHOLDER, version=version, experiment=experiment)
    h = hashlib.sha256(b"pysweep-token-3\0" + desc.encode() + b"\0")
    for f in sorted(p for p in sources.iterdir() if p.is_file()):
        h.update(f.name.encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"


def stage_fmu3(compiled, token: str | None, stage: Path, cc: str, cflags: list[str], *, version: str) -> None:
    """Write sources, compile the binary and write the XML of the FMI 3.0 FMU into ``stage``."""
    experiment = read_experiment(compiled.mo_path) if compiled.mo_path else Experiment()
    sources = stage / "sources"
    binaries = stage / "binaries" / "x86_64-linux"
    sources.mkdir(parents=True)
    binaries.mkdir(parents=True)
    c_files = []
    for name, text in (("model_rhs.c", compiled.rhs_c), ("model_calc.c", compiled.calc_c),
                       ("model_out.c", compiled.out_c), ("model_glue.c", model_glue_c(compiled))):
        if text:
            (sources / name).write_text(text)
            c_files.append(name)
    (sources / "model_config.h").write_text(model_config_h(compiled, token or _TOKEN_PLACEHOLDER, experiment))
    for name, f in glue_sources(3).items():
        shutil.copy(f, sources / name)
    c_files += [name for name in glue_sources(3) if name.endswith(".c")]
    headers = fmi3_header_dir()
    for f in FMI3_HEADERS:
        shutil.copy(headers / f, sources / f)
    if token is None:  # from the description and the sources only: equal with any compiler and flags
        token = content_token(compiled, sources, experiment, version)
        (sources / "model_config.h").write_text(model_config_h(compiled, token, experiment))
    so = binaries / f"{compiled.identifier}.so"
    # the oldest glibc symbol versions, as the FMI 2.0 binary (pysweep_glibc.h)
    cmd = [cc, *cflags, "-include", GLIBC_HEADER, "-I", str(sources), "-o", str(so),
           *[str(sources / f) for f in c_files], "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"compiling the FMI 3.0 binary of {compiled.name} failed ({Path(cc).name} exit {proc.returncode})",
            detail=(proc.stderr or proc.stdout).strip(),
        )
    (sources / "buildDescription.xml").write_text(build_description_xml(compiled, c_files))
    (stage / "modelDescription.xml").write_text(
        model_description_xml3(compiled, token, version=version, experiment=experiment))
    stage_documentation(compiled, stage, experiment)
