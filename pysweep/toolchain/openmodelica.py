"""The OpenModelica backend: ``omc`` through OMPython's ``buildModelFMU``, for users who have it.

Not available on this project's own machines (see the toolchain facts); selected with
``build_fmu(..., backend="openmodelica")`` / ``pysweep build --backend openmodelica``.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from pysweep.errors import BuildError, ToolchainError
from pysweep.toolchain.cache import BuiltFMU, file_sha256


def build_with_openmodelica(mo_path: Path, model: str, cache: Path):
    omc = shutil.which("omc")
    if omc is None:
        raise ToolchainError(
            "the OpenModelica backend needs the OpenModelica compiler, and 'omc' is not on PATH",
            missing="omc (OpenModelica)",
            fix="install OpenModelica from openmodelica.org and put omc on PATH, then "
            "pip install OMPython; or use the default backend (--backend rumoca)",
        )
    try:
        from OMPython import OMCSessionZMQ
    except ImportError as exc:
        raise ToolchainError("the OpenModelica backend needs OMPython", missing="OMPython",
                             fix="pip install OMPython (or pip install 'pysweep[openmodelica]')") from exc
    with tempfile.TemporaryDirectory(prefix="pysweep-omc-") as tmp:
        session = OMCSessionZMQ()
        session.sendExpression(f'cd("{tmp}")')
        for f in sorted(mo_path.parent.glob("*.mo")):
            if not session.sendExpression(f'loadFile("{f.as_posix()}")'):
                raise BuildError(f"omc could not load {f}", detail=session.sendExpression("getErrorString()"))
        result = session.sendExpression(f'buildModelFMU({model}, version="2.0", fmuType="me_cs")')
        if not result or not Path(result).exists():
            raise BuildError(f"omc buildModelFMU({model}) failed", detail=session.sendExpression("getErrorString()"))
        digest = file_sha256(result)
        target = cache / f"{model.replace('.', '_')}-omc-{digest[:16]}.fmu"
        partial = cache / f".{target.name}.{os.getpid()}.partial"
        shutil.copy(result, partial)
        os.replace(partial, target)
    return BuiltFMU(target, model, False, digest)
