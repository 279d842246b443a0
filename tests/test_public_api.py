"""Every name the package advertises resolves, and the lazy import keeps ``import pysweep`` light."""
import subprocess
import sys


def test_every_exported_name_resolves():
    import pysweep

    missing = [n for n in pysweep.__all__ if getattr(pysweep, n, None) is None]
    assert not missing and len(pysweep.__all__) >= 30


def test_import_pysweep_does_not_load_the_heavy_modules():
    code = "import sys, pysweep; print(sorted(m for m in ('casadi', 'fmpy', 'matplotlib', 'xarray') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
