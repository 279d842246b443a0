"""The Modelica front end under resource limits (pysweep.toolchain.frontend_limits): a model that would
exhaust memory or crash the native front end is refused with one line, and a normal model compiles
to exactly what the front end gives in-process."""
import subprocess
import sys

import pytest

from pysweep.errors import InputError
from pysweep.toolchain import compile_model
from pysweep.toolchain.builder import resolve_model
from pysweep.toolchain.compiler import _compile_in_this_process
from pysweep.toolchain.frontend_limits import MEMORY_ENV, SCALARS_ENV, TIMEOUT_ENV

DEEP = "model M\n  Real x(start = 1);\nequation\n  der(x) = -" + "(" * 20000 + "x" + ")" * 20000 + ";\nend M;\n"
LITERAL_ARRAY = ("model M\n  Real x[100000000](each start = 1);\nequation\n"
                 "  for i in 1:100000000 loop der(x[i]) = -x[i]; end for;\nend M;\n")
PARAMETER_ARRAY = ("model M\n  parameter Integer n = 100000000;\n  Real x[n](each start = 1);\nequation\n"
                   "  for i in 1:n loop der(x[i]) = -x[i]; end for;\nend M;\n")
SMALL = "model M\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend M;\n"


def _mo(tmp_path, text):
    path = tmp_path / "M.mo"
    path.write_text(text)
    return path


def test_an_expression_that_crashes_the_front_end_is_refused_in_one_line(tmp_path):
    # before: SIGSEGV inside rumoca's native module took the whole process down (exit 139)
    with pytest.raises(InputError, match=r"front end crashed \(SIGSEGV\).*on model M") as info:
        compile_model(_mo(tmp_path, DEEP), "M")
    assert "\n" not in info.value.message and "intermediate variables" in str(info.value)


def test_a_literal_huge_array_is_refused_before_the_front_end_starts(tmp_path):
    # before: the build grew to 22 GB of memory
    with pytest.raises(InputError, match="declares 100000000 scalar variables") as info:
        compile_model(_mo(tmp_path, LITERAL_ARRAY), "M")
    assert "Real x[100000000]" in info.value.message and SCALARS_ENV in str(info.value)


def test_a_parameter_sized_huge_array_hits_the_memory_limit(tmp_path, monkeypatch):
    monkeypatch.setenv(MEMORY_ENV, "512MiB")
    with pytest.raises(InputError, match="ran out of memory under its limit of 0.5 GiB on model M") as info:
        compile_model(_mo(tmp_path, PARAMETER_ARRAY), "M")
    assert MEMORY_ENV in str(info.value)


def test_the_time_limit_ends_the_front_end(tmp_path, monkeypatch):
    monkeypatch.setenv(TIMEOUT_ENV, "0.001")
    with pytest.raises(InputError, match=r"did not finish within the time limit of 0.001 s on model M"):
        compile_model(_mo(tmp_path, SMALL), "M")


@pytest.mark.parametrize("name, value", [(MEMORY_ENV, "lots"), (TIMEOUT_ENV, "-1"), (SCALARS_ENV, "nan")])
def test_a_bad_limit_setting_is_refused_naming_it(tmp_path, monkeypatch, name, value):
    monkeypatch.setenv(name, value)
    with pytest.raises(InputError, match=name):
        compile_model(_mo(tmp_path, SMALL), "M")


def test_the_child_gives_exactly_the_in_process_result_for_a_shipped_model():
    path, model = resolve_model("nondimensional")
    assert compile_model(path, model) == _compile_in_this_process(path.resolve(), model)


def test_the_cli_refuses_the_crashing_model_with_exit_2_and_one_line(tmp_path):
    mo = _mo(tmp_path, DEEP)
    proc = subprocess.run([sys.executable, "-m", "pysweep", "build", "--mo", str(mo), "--model", "M",
                           "--cache-dir", str(tmp_path / "cache")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "front end crashed" in proc.stderr
