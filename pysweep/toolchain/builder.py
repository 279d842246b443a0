"""Compile, pack, validate and cache FMUs.

``build_fmu`` turns a Modelica model into ``<cache>/<identifier>-<hash>.fmu``. The hash covers the
.mo files of the model's folder, the front-end version, the glue C sources, this package's Python
sources and the C compiler's version, so editing any of them rebuilds and nothing else does. An FMU
is written to a temporary name, validated, then renamed: a failed build leaves nothing behind.

The binary (``binaries/linux64/<identifier>.so``) exports exactly the 44 FMI 2.0 functions
(``-fvisibility=hidden``; the glue marks the FMI functions with ``FMI2_Export``) and is bound to the
oldest glibc symbol versions (``pysweep_glibc.h``, force-included): on x86_64 it needs glibc symbol
versions <= GLIBC_2.2.5 (a compiler with stack protection on by default adds GLIBC_2.4). The
shipped ``sources/`` build with any C99 compiler (``fmpy compile``); the shipped ``fmi2Functions.h``
honours ``FMI2_FUNCTION_PREFIX``, and the glue's internal symbols carry the model identifier, so the
sources of several pysweep FMUs link into one program.

The GUID is a hash of modelDescription.xml (with the GUID left out) and of every file in
``sources/``: the same model gives the same GUID whatever compiler or flags built the binary.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
import uuid
import zipfile
from pathlib import Path

import fmpy
from fmpy.validation import validate_fmu

from pysweep.errors import BuildError, InputError, ModelicaError, PysweepError, ToolchainError, UnknownNameError
from pysweep.toolchain.annotations import read_experiment
from pysweep.toolchain.archive import check_fmu_archive
from pysweep.toolchain.cache import BuiltFMU, writable_cache
from pysweep.toolchain.compiler import RUMOCA_VERSION, c_identifier, compile_model, default_model_name
from pysweep.toolchain.description import model_config_h, model_description_xml, model_glue_c
from pysweep.toolchain.fmi3 import stage_documentation, stage_fmu3
from pysweep.toolchain.openmodelica import build_with_openmodelica
from pysweep.toolchain.resources import GLIBC_HEADER, MODELICA_DIR, glue_sources

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror"]
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"

# fmpy's copy of fmi2Functions.h drops the standard's FMI2_FUNCTION_PREFIX handling; the FMU ships
# it with that handling restored, so its sources can be compiled with a prefix.
_NO_PREFIX = "#define fmi2FullName(name) name\n"
_WITH_PREFIX = """#if defined(FMI2_FUNCTION_PREFIX)
#define fmi2Paste(a,b)     a ## b
#define fmi2PasteB(a,b)    fmi2Paste(a,b)
#define fmi2FullName(name) fmi2PasteB(FMI2_FUNCTION_PREFIX, name)
#else
#define fmi2FullName(name) name
#endif
"""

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

        return version("pysweep-fmu")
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


def compiler_version(cc: str) -> str:
    """``cc --version`` (part of every build hash); ToolchainError if it does not run."""
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise ToolchainError(f"the C compiler {cc} does not run: {exc}", missing=cc) from exc



STALE_BUILD_S = 3600.0  # a temporary build folder this old was left by a killed process


def _remove_stale_builds(folder: Path) -> None:
    """Remove the temporary build folders a killed process left (no live build takes an hour)."""
    for d in folder.glob("pysweep-cc-*"):
        try:
            if d.is_dir() and time.time() - d.stat().st_mtime > STALE_BUILD_S:
                shutil.rmtree(d, ignore_errors=True)
        except OSError:
            pass


def compile_library(source: str, cc: str, flags: list[str], target: Path, what: str) -> None:
    """Compile one C ``source`` into the shared library ``target`` (``cc flags -o target src -lm``),
    atomically: built in a temporary folder next to it and moved into place, so concurrent
    builders of the same content never see a partial file. PysweepError with the compiler's
    message (``what``: e.g. "the HBM kernels") if it fails."""
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_builds(target.parent)
    with tempfile.TemporaryDirectory(prefix="pysweep-cc-", dir=target.parent) as tmp:
        src = Path(tmp) / "source.c"
        src.write_text(source)
        so = Path(tmp) / target.name
        r = subprocess.run([cc, *flags, "-o", str(so), str(src), "-lm"], capture_output=True, text=True)
        if r.returncode != 0:
            raise PysweepError(f"compiling {what} failed: {r.stderr.strip()[:2000]}")
        os.replace(so, target)


def compile_sources_library(trees, cc: str, compile_flags: list[str], link_flags: list[str], target: Path,
                            what: str) -> None:
    """Compile several source trees into one shared library ``target``, atomically as
    ``compile_library``. ``trees``: ``SourceTree``s (``pysweep.toolchain.ccache``), each written to
    its own folder, every file of its ``compile`` compiled as its own translation unit with
    ``compile_flags``, the tree's own flags and forced includes and ``-I`` its own folder only; all
    linked with ``link_flags``. PysweepError with the compiler's message if a step fails."""
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_builds(target.parent)
    with tempfile.TemporaryDirectory(prefix="pysweep-cc-", dir=target.parent) as tmp:
        root, objects = Path(tmp), []
        for k, tree in enumerate(trees):
            folder = root / f"tree{k}"
            for name, data in tree.files:
                (folder / name).parent.mkdir(parents=True, exist_ok=True)
                (folder / name).write_bytes(data)
            forced = [a for h in tree.forced_includes for a in ("-include", h)]
            for name in tree.compile:
                objects.append(_compile_object(cc, [*compile_flags, *tree.flags, *forced, "-I", str(folder)],
                                               folder / name, what))
        so = root / target.name
        r = subprocess.run([cc, *link_flags, "-o", str(so), *map(str, objects), "-lm"], capture_output=True, text=True)
        if r.returncode != 0:
            raise PysweepError(f"linking {what} failed: {r.stderr.strip()[:2000]}")
        os.replace(so, target)


def _compile_object(cc: str, flags: list[str], source: Path, what: str) -> Path:
    obj = source.parent / f"{source.name}.o"
    r = subprocess.run([cc, *flags, "-c", "-o", str(obj), str(source)], capture_output=True, text=True)
    if r.returncode != 0:
        raise PysweepError(f"compiling {what} failed ({source.name}): {r.stderr.strip()[:2000]}")
    return obj


def fmi2_header_dir() -> Path:
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise ToolchainError("FMI 2.0 headers not found in the fmpy package", missing="fmpy/c-code")
    return path


def fmi2_functions_h() -> str:
    """fmpy's fmi2Functions.h with the standard's ``FMI2_FUNCTION_PREFIX`` macros."""
    text = (fmi2_header_dir() / "fmi2Functions.h").read_text()
    if "FMI2_FUNCTION_PREFIX)" in text:  # a copy that already honours the prefix
        return text
    if text.count(_NO_PREFIX) != 1:
        raise ToolchainError("fmpy's fmi2Functions.h has an unexpected form (fmi2FullName)",
                             missing="an fmi2Functions.h that honours FMI2_FUNCTION_PREFIX")
    return text.replace(_NO_PREFIX, _WITH_PREFIX)


def content_guid(description_without_guid: str, sources: dict[str, bytes]) -> str:
    """GUID from the model description (its GUID replaced by a placeholder) and the source files:
    the same model and sources give the same GUID with any compiler and flags."""
    h = hashlib.sha256(b"pysweep-guid-1\0" + description_without_guid.encode() + b"\0")
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + hashlib.sha256(sources[name]).digest())
    return "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"


def resolve_model(model: str | None, mo_path: str | Path | None = None) -> tuple[Path, str]:
    """(file, class name) from a short name of ``MODELS``, a full class name of a shipped model, or
    an explicit ``mo_path``: a ``.mo`` file (the class name then defaults to the file's), or a
    Modelica library root or package folder (or its ``package.mo``) with a class name
    (``mo_path="modelica", model="NVAI.HIMHASNVAI"``: the file ``modelica/NVAI/HIMHASNVAI.mo``).
    Without ``mo_path`` the model must be named: the library has no default model."""
    if mo_path is not None:
        path = Path(mo_path).resolve()
        if path.name == "package.mo":
            path = path.parent
        if path.is_dir():
            return _class_file(path, model), model
        return path, model or default_model_name(path)
    if not model:
        raise InputError(f"no model given (model = {model!r}, no mo_path)", value=model,
                         rule="build a shipped model by name, or a class of your own with mo_path",
                         fix=f"name one of {', '.join(MODELS)}, or build_fmu(mo_path='my_model.mo')")
    if model in MODELS:
        rel, name = MODELS[model]
        return MODELICA_DIR / rel, name
    for rel, name in MODELS.values():
        if model == name:
            return MODELICA_DIR / rel, name
    raise UnknownNameError(model, "model", list(MODELS) + [n for _, n in MODELS.values()])


def _class_file(root: Path, model: str | None) -> Path:
    """The file of class ``A.B.C`` under a library root (``root/A/B/C.mo``) or package folder
    (``root`` named ``A``: ``root/B/C.mo``), one class per file as the library is laid out."""
    if not model or "." not in model:
        raise InputError(f"{root} is a folder: give the full class name of the model in it",
                         value=model, rule="--mo FOLDER needs --model Package.Class",
                         fix=f"e.g. --mo {root} --model NVAI.HIMHASNVAI")
    parts = model.split(".")
    candidates = [root.joinpath(*parts[:-1], parts[-1] + ".mo")]
    if root.name == parts[0]:
        candidates.insert(0, root.joinpath(*parts[1:-1], parts[-1] + ".mo"))
    for c in candidates:
        if c.is_file():
            return c
    raise ModelicaError(f"no file for class {model} under {root} (looked for {candidates[-1]})",
                        file=str(candidates[-1]), fix="one class per file: Package/Class.mo, with 'within Package;'")


def build_hash(mo_path: Path, cc: str, model: str, fmi_version: int = 2) -> str:
    h = hashlib.sha256(model.encode() + b"\0" + (b"" if fmi_version == 2 else b"fmi3\0"))
    for f in sorted(mo_path.parent.glob("*.mo")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    for name, f in sorted(glue_sources(fmi_version).items()):
        h.update(name.encode() + b"\0" + f.read_bytes())
    for f in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    h.update(compiler_version(cc).encode())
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
    fmi_version: int = 2,
) -> BuiltFMU:
    """Build (or reuse) the FMI 2.0 or 3.0 FMU (Model Exchange + Co-Simulation) of a Modelica model.

    Args:
        model: a short name from ``MODELS``, a shipped class name, or the class name inside
            ``mo_path`` (there it defaults to the file's name). Required without ``mo_path``: the
            library has no default model (the command line's is ``pysweep.app.defaults.MODEL``).
        mo_path: a ``.mo`` file of your own.
        cache_dir: where FMUs are kept (default: the user cache, see ``pysweep.toolchain.cache``).
        backend: ``"rumoca"`` (the project's own C path) or ``"openmodelica"`` (OMPython
            ``buildModelFMU``; needs ``omc`` on PATH).
        force: rebuild even if a cached FMU with the same hash exists.
        cc: the C compiler (default ``$CC`` or ``gcc``).
        fmi_version: 2 (default) or 3 (the glue in ``fmu/fmi3``: same integrator, same value
            references, plus ``time``).

    Returns:
        BuiltFMU with the FMU's path and whether it was reused.
    """
    if fmi_version not in (2, 3):
        raise InputError(f"unknown FMI version {fmi_version!r}", value=fmi_version,
                         rule="fmi_version is 2 or 3", fix="use --fmi-version 2 or --fmi-version 3")
    path, name = resolve_model(model, mo_path)
    if backend == "openmodelica" and fmi_version == 3:
        raise InputError("the OpenModelica backend builds FMI 2.0 only here", value=fmi_version,
                         rule="fmi_version 3 needs backend 'rumoca'", fix="use --backend rumoca")
    if backend == "openmodelica":
        return build_with_openmodelica(path, name, writable_cache(cache_dir))
    if backend != "rumoca":
        raise InputError(f"unknown build backend {backend!r}", value=backend,
                         rule="backend is 'rumoca' or 'openmodelica'", fix="use --backend rumoca")
    cc_path = find_c_compiler(cc)
    cache = writable_cache(cache_dir)
    if not path.is_file():
        raise ModelicaError(f"no Modelica file at {path}", file=str(path))
    digest = build_hash(path, cc_path, name, fmi_version)
    suffix = "" if fmi_version == 2 else "-fmi3"
    target = cache / f"{c_identifier(name)}{suffix}-{digest[:16]}.fmu"
    if target.exists() and not force:
        return BuiltFMU(target, name, True, digest)

    compiled = compile_model(path, name)
    with tempfile.TemporaryDirectory(prefix="pysweep-fmu-") as tmp:
        stage = Path(tmp) / "fmu"
        if fmi_version == 3:
            stage_fmu3(compiled, None, stage, cc_path, CFLAGS, version=_version())
        else:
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
    experiment = read_experiment(compiled.mo_path)
    sources = stage / "sources"
    binaries = stage / "binaries" / "linux64"
    sources.mkdir(parents=True)
    binaries.mkdir(parents=True)
    files: dict[str, bytes] = {"model_rhs.c": compiled.rhs_c.encode()}
    c_files = ["model_rhs.c"]
    if compiled.calc_c:
        files["model_calc.c"] = compiled.calc_c.encode()
        c_files.append("model_calc.c")
    if compiled.out_c:
        files["model_out.c"] = compiled.out_c.encode()
        c_files.append("model_out.c")
    files["model_glue.c"] = model_glue_c(compiled).encode()
    c_files.append("model_glue.c")
    for name, f in glue_sources(2).items():
        files[name] = f.read_bytes()
    c_files += [name for name in glue_sources(2) if name.endswith(".c")]
    headers = fmi2_header_dir()
    for f in FMI2_HEADERS:
        files[f] = fmi2_functions_h().encode() if f == "fmi2Functions.h" else (headers / f).read_bytes()
    version = _version()
    placeholder = dict(files, **{"model_config.h": model_config_h(compiled, _GUID_PLACEHOLDER, experiment).encode()})
    guid = content_guid(model_description_xml(compiled, _GUID_PLACEHOLDER, c_files, version=version,
                                              experiment=experiment), placeholder)
    files["model_config.h"] = model_config_h(compiled, guid, experiment).encode()
    for name, data in files.items():
        (sources / name).write_bytes(data)
    so = binaries / f"{compiled.identifier}.so"
    cmd = [cc, *CFLAGS, "-include", GLIBC_HEADER, "-I", str(sources), "-o", str(so),
           *[str(sources / f) for f in c_files], "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"compiling the FMU binary of {compiled.name} failed ({Path(cc).name} exit {proc.returncode})",
            detail=(proc.stderr or proc.stdout).strip(),
        )
    (stage / "modelDescription.xml").write_text(
        model_description_xml(compiled, guid, c_files, version=version, experiment=experiment)
    )
    stage_documentation(compiled, stage, experiment)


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
    check_fmu_archive(fmu_path)
    problems = validate_fmu(str(fmu_path))
    if problems:
        raise BuildError(f"the built FMU does not validate ({len(problems)} problems)",
                         detail="\n".join(problems))
