"""Compile, pack, validate and cache FMUs.

``build_fmu`` turns a Modelica model into ``<cache>/<identifier>-<hash>.fmu``. The hash covers the
.mo files of the model's folder, the front-end version, the glue C sources, this package's Python
sources and the C compiler's version, so editing any of them rebuilds and nothing else does. An FMU
is written to a temporary name, validated, then renamed: a failed build leaves nothing behind.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy
from fmpy.validation import validate_fmu

from pysweep.build.cache import BuiltFMU, writable_cache
from pysweep.build.compiler import RUMOCA_VERSION, c_identifier, compile_model, default_model_name
from pysweep.build.description import model_config_h, model_description_xml, model_glue_c, model_guid
from pysweep.build.openmodelica import build_with_openmodelica
from pysweep.build.resources import GLUE_DIR, MODELICA_DIR
from pysweep.errors import BuildError, InputError, ModelicaError, ToolchainError, UnknownNameError

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
GLUE_SOURCES = ("fmi2_glue.c", "dopri5.c")
GLUE_HEADERS = ("model.h", "dopri5.h")
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

#: The models this project ships: short name -> (file under modelica/, Modelica class name).
MODELS: dict[str, tuple[str, str]] = {
    "nondimensional": ("NVAI/HIMHASNVAINondimensional.mo", "NVAI.HIMHASNVAINondimensional"),
    "dimensional": ("NVAI/HIMHASNVAI.mo", "NVAI.HIMHASNVAI"),
    "no-absorber": ("NVAI/HIMHASNoAbsorberNondimensional.mo", "NVAI.HIMHASNoAbsorberNondimensional"),
    "no-absorber-dimensional": ("NVAI/HIMHASNoAbsorber.mo", "NVAI.HIMHASNoAbsorber"),
    "linear": ("Oracles/LinearOscillator.mo", "Oracles.LinearOscillator"),
    "duffing": ("Oracles/Duffing.mo", "Oracles.Duffing"),
    "lorenz": ("Oracles/Lorenz.mo", "Oracles.Lorenz"),
}


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("pysweep")
    except Exception:
        return "0+unknown"


def find_c_compiler(cc: str | None = None) -> str:
    cc = cc or os.environ.get("CC", "gcc")
    path = shutil.which(cc)
    if not path:
        raise ToolchainError(
            f"no C compiler: {cc!r} is not on PATH, and the FMU binary must be compiled from C",
            missing=f"a C compiler ({cc})",
            fix="install gcc (Debian: apt-get install gcc) or set CC to a C99 compiler",
        )
    return path


def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise ToolchainError(f"the C compiler {cc} does not run: {exc}", missing=cc) from exc


def fmi2_header_dir() -> Path:
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise ToolchainError("FMI 2.0 headers not found in the fmpy package", missing="fmpy/c-code")
    return path


def resolve_model(model: str | None, mo_path: str | Path | None = None) -> tuple[Path, str]:
    """(file, class name) from a short name of ``MODELS``, a full class name of a shipped model, or
    an explicit ``.mo`` path (the class name then defaults to the file's)."""
    if mo_path is not None:
        path = Path(mo_path).resolve()
        return path, model or default_model_name(path)
    model = model or "nondimensional"
    if model in MODELS:
        rel, name = MODELS[model]
        return MODELICA_DIR / rel, name
    for rel, name in MODELS.values():
        if model == name:
            return MODELICA_DIR / rel, name
    raise UnknownNameError(model, "model", list(MODELS) + [n for _, n in MODELS.values()])


def build_hash(mo_path: Path, cc: str, model: str) -> str:
    h = hashlib.sha256(model.encode() + b"\0")
    for f in sorted(mo_path.parent.glob("*.mo")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    for f in sorted(GLUE_DIR.glob("*.[ch]")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    for f in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    h.update(_compiler_version(cc).encode())
    h.update(" ".join(CFLAGS).encode())
    h.update(RUMOCA_VERSION.encode())
    return h.hexdigest()


def build_fmu(
    model: str | None = None,
    *,
    mo_path: str | Path | None = None,
    cache_dir: str | Path | None = None,
    backend: str = "rumoca",
    force: bool = False,
    cc: str | None = None,
) -> BuiltFMU:
    """Build (or reuse) the FMI 2.0 FMU (Model Exchange + Co-Simulation) of a Modelica model.

    Args:
        model: a short name from ``MODELS`` (default ``"nondimensional"``), a shipped class name, or
            the class name inside ``mo_path``.
        mo_path: a ``.mo`` file of your own.
        cache_dir: where FMUs are kept (default: the user cache, see ``pysweep.build.cache``).
        backend: ``"rumoca"`` (the project's own C path) or ``"openmodelica"`` (OMPython
            ``buildModelFMU``; needs ``omc`` on PATH).
        force: rebuild even if a cached FMU with the same hash exists.
        cc: the C compiler (default ``$CC`` or ``gcc``).

    Returns:
        BuiltFMU with the FMU's path and whether it was reused.
    """
    path, name = resolve_model(model, mo_path)
    if backend == "openmodelica":
        return build_with_openmodelica(path, name, writable_cache(cache_dir))
    if backend != "rumoca":
        raise InputError(f"unknown build backend {backend!r}", value=backend,
                         rule="backend is 'rumoca' or 'openmodelica'", fix="use --backend rumoca")
    cc_path = find_c_compiler(cc)
    cache = writable_cache(cache_dir)
    if not path.is_file():
        raise ModelicaError(f"no Modelica file at {path}", file=str(path))
    digest = build_hash(path, cc_path, name)
    target = cache / f"{c_identifier(name)}-{digest[:16]}.fmu"
    if target.exists() and not force:
        return BuiltFMU(target, name, True, digest)

    compiled = compile_model(path, name)
    with tempfile.TemporaryDirectory(prefix="pysweep-fmu-") as tmp:
        stage = Path(tmp) / "fmu"
        _stage_fmu(compiled, digest, stage, cc_path)
        partial = cache / f".{target.name}.{os.getpid()}.partial"
        try:
            _zip_dir(stage, partial)
            _validate(partial)
            os.replace(partial, target)
        finally:
            partial.unlink(missing_ok=True)
    return BuiltFMU(target, name, False, digest)


def _stage_fmu(compiled, digest: str, stage: Path, cc: str) -> None:
    guid = model_guid(compiled, digest)
    sources = stage / "sources"
    binaries = stage / "binaries" / "linux64"
    sources.mkdir(parents=True)
    binaries.mkdir(parents=True)
    (sources / "model_rhs.c").write_text(compiled.rhs_c)
    c_files = ["model_rhs.c"]
    if compiled.calc_c:
        (sources / "model_calc.c").write_text(compiled.calc_c)
        c_files.append("model_calc.c")
    (sources / "model_glue.c").write_text(model_glue_c(compiled))
    (sources / "model_config.h").write_text(model_config_h(compiled, guid))
    c_files.append("model_glue.c")
    for f in GLUE_SOURCES + GLUE_HEADERS:
        shutil.copy(GLUE_DIR / f, sources / f)
    c_files += list(GLUE_SOURCES)
    headers = fmi2_header_dir()
    for f in FMI2_HEADERS:
        shutil.copy(headers / f, sources / f)
    so = binaries / f"{compiled.identifier}.so"
    cmd = [cc, *CFLAGS, "-I", str(sources), "-o", str(so), *[str(sources / f) for f in c_files], "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"compiling the FMU binary of {compiled.name} failed ({Path(cc).name} exit {proc.returncode})",
            detail=(proc.stderr or proc.stdout).strip(),
        )
    (stage / "modelDescription.xml").write_text(
        model_description_xml(compiled, guid, c_files, version=_version())
    )
    for mo in compiled.source_files:
        docs = stage / "documentation" / "modelica"
        docs.mkdir(parents=True, exist_ok=True)
        shutil.copy(mo, docs / mo.name)


def _zip_dir(stage: Path, dest: Path) -> None:
    """Pack reproducibly (fixed entry times and order): the same sources give the same FMU bytes,
    so results stores keyed by the FMU's sha256 survive a rebuild."""
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(stage.rglob("*")):
            if f.is_file():
                info = zipfile.ZipInfo(f.relative_to(stage).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, f.read_bytes())


def _validate(fmu_path: Path) -> None:
    problems = validate_fmu(str(fmu_path))
    if problems:
        raise BuildError(f"the built FMU does not validate ({len(problems)} problems)",
                         detail="\n".join(problems))
