"""Merged modifications ``k(unit = "1") = v``: the pinned front end drops them, the build splits
them (``pysweep/toolchain/modifiers.py``), and the library is written in that form only."""
import re

import pytest

from pysweep.toolchain import MODELICA_DIR, compile_model
from pysweep.toolchain.modifiers import split_merged_modifiers

BASE = ('within Pm;\nmodel Base\n  parameter Real k(unit = "N/m") = 2;\n  parameter Real m(unit = "kg") = 1;\n'
        '  Real x(start = 1, fixed = true);\nequation\n  m*der(x) = -k*x;\nend Base;\n')


def test_the_pinned_front_end_itself_drops_a_merged_modification(tmp_path):
    """Why the rewrite exists (if rumoca fixes it, this test says so and the rewrite can go)."""
    import rumoca

    (tmp_path / "Pm").mkdir()
    (tmp_path / "Pm" / "Base.mo").write_text(BASE)
    (tmp_path / "Pm" / "M.mo").write_text('within Pm;\nmodel M\n  extends Base(k(unit = "1") = 7);\nend M;\n')
    flat = rumoca.Session().load(str(tmp_path / "Pm" / "M.mo"), model="Pm.M").codegen("flat-modelica").files[0].content
    assert re.search(r'parameter Real k\(unit = "N/m".*\) = 2;', flat), flat


def test_split_keeps_meaning_final_lines_and_everything_else():
    text = ('model M "a (b) = c"\n  extends B(final mH(unit = "1") = 1, ms(unit = "1") = 0,\n'
            '    cH(unit = "1") = 2*zeta1, x(unit="1"), k = (1+2), // extends Q(a(u=1) = 2)\n'
            '    q(start = f(1, 2)) = g(3, 4) "d(x) = 1", w(unit="1") == 2);\n'
            '  /* extends C(z(unit="1") = 3) */\n  Real r(unit = "m") = 3;\nend M;\n')
    out = split_merged_modifiers(text)
    assert out.count("\n") == text.count("\n")
    assert 'extends B(final mH = 1, mH(unit = "1"), ms = 0, ms(unit = "1"),' in out
    assert 'cH = 2*zeta1, cH(unit = "1"), x(unit="1"), k = (1+2), // extends Q(a(u=1) = 2)' in out
    assert 'q = g(3, 4) "d(x) = 1", q(start = f(1, 2)), w(unit="1") == 2);' in out
    assert '/* extends C(z(unit="1") = 3) */' in out and 'Real r(unit = "m") = 3;' in out
    assert split_merged_modifiers(out) == out


def test_merged_final_modification_compiles_with_its_binding_unit_and_finality(tmp_path):
    (tmp_path / "Pm").mkdir()
    (tmp_path / "Pm" / "Base.mo").write_text(BASE)
    (tmp_path / "Pm" / "M.mo").write_text('within Pm;\nmodel M\n  extends Base(k(unit = "1") = 2*z, '
                                          'final m(unit = "1") = 1);\n  parameter Real z(unit = "1") = 3;\nend M;\n')
    model = compile_model(tmp_path / "Pm" / "M.mo")
    p = {v.name: v for v in model.parameters}
    assert (p["k"].unit, p["k"].expression, p["k"].settable) == ("1", "(2 * z)", False)
    assert (p["m"].unit, p["m"].value, p["m"].settable) == ("1", 1.0, False)
    assert model.default_parameters()["k"] == 6.0


def test_an_error_after_a_rewritten_line_keeps_its_line_number(tmp_path):
    from pysweep.errors import ModelicaError

    (tmp_path / "Pm").mkdir()
    (tmp_path / "Pm" / "Base.mo").write_text(BASE)
    (tmp_path / "Pm" / "M.mo").write_text('within Pm;\nmodel M\n  extends Base(k(unit = "1") = 2,\n'
                                          '    m(unit = "1") = 1);\n  parameter Real z(unit = "1") = 3\nend M;\n')
    with pytest.raises(ModelicaError) as err:
        compile_model(tmp_path / "Pm" / "M.mo")
    assert err.value.line == 6 and str(tmp_path / "Pm" / "M.mo") in str(err.value.file)


def test_the_library_uses_the_merged_form_only():
    """issue 27: `k = v, k(unit = ...)` (which the `modelica` front end on PyPI misreads) nowhere."""
    split = re.compile(r"\b(\w+)\s*=\s*[^,()]+(?:\([^()]*\))?[^,()]*,\s*\1\s*\(")
    offenders = [str(f.relative_to(MODELICA_DIR)) for f in MODELICA_DIR.rglob("*.mo")
                 if split.search(re.sub(r"//[^\n]*", "", f.read_text()))]
    assert not offenders
    assert "final mH(unit = \"1\") = 1" in (MODELICA_DIR / "NVAI" / "HIMHASNVAINondimensional.mo").read_text()
