"""model_outputs (the generated model_glue.c) evaluates the outputs' expressions of model_out.c with
q = [p, x, dx] read in place instead of copied (pysweep/toolchain/description.py, _outputs_in_place).

Oracle: rumoca's own ``<identifier>__out_derivative_rhs(t, z, q, y)`` in the same FMU's model_out.c
(the function model_outputs called before), on the same values: bit for bit, over every shipped
model with computed outputs and the composed system's components, at values that exercise signs,
magnitudes and signed zeros.
"""
import shutil
import subprocess
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

from pysweep.toolchain.description import _outputs_in_place

MAIN = r"""
#include <stdio.h>
#include <string.h>
#include "model.h"
int OUT_RHS(double time, const double *y, const double *p, double *out);

static unsigned long long seed = 88172645463325252ull;
static double draw(int k)
{
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 1e-300, -1e300};
    seed ^= seed << 13; seed ^= seed >> 7; seed ^= seed << 17;
    if (seed % 7 == 0) return special[seed % 6];
    return ((double)(seed >> 11) / 9007199254740992.0 - 0.5) * (k % 3 == 0 ? 1e3 : k % 3 == 1 ? 1.0 : 1e-3);
}

int main(void)
{
    double p[MODEL_PARAMS_ALLOC], x[MODEL_STATES_ALLOC], dx[MODEL_STATES_ALLOC];
    double q[MODEL_N_PARAMS + 2 * MODEL_N_STATES], z[MODEL_N_OUTPUTS] = {0};
    double a[MODEL_N_OUTPUTS], b[MODEL_N_OUTPUTS];
    int trial, i;
    for (trial = 0; trial < 20000; trial++) {
        double t = draw(trial);
        for (i = 0; i < MODEL_N_PARAMS; i++) p[i] = draw(i + trial);
        for (i = 0; i < MODEL_N_STATES; i++) { x[i] = draw(i + trial + 1); dx[i] = draw(i + trial + 2); }
        memcpy(q, p, sizeof(double) * MODEL_N_PARAMS);
        memcpy(q + MODEL_N_PARAMS, x, sizeof(double) * MODEL_N_STATES);
        memcpy(q + MODEL_N_PARAMS + MODEL_N_STATES, dx, sizeof(double) * MODEL_N_STATES);
        memset(a, 0x55, sizeof(a)); memset(b, 0x55, sizeof(b));
        if (OUT_RHS(t, z, q, a) != model_outputs(t, x, p, dx, b) || memcmp(a, b, sizeof(a)) != 0) {
            printf("differ at trial %d\n", trial);
            return 1;
        }
    }
    printf("identical\n");
    return 0;
}
"""


def _models_with_outputs(fmus):
    from pysweep.app.compose import compose

    paths = dict(fmus)
    paths.update({c.name: c.interface.path for c in compose().components})
    out = {}
    for name, path in paths.items():
        with zipfile.ZipFile(path) as zf:
            if "sources/model_out.c" in zf.namelist():
                out[name] = Path(path)
    return out


@pytest.fixture(scope="module")
def with_outputs(fmus):
    found = _models_with_outputs(fmus)
    assert {"Machine", "HandArm", "Absorber", "nondimensional"} <= set(found)
    return found


def test_model_outputs_reads_p_x_dx_in_place(with_outputs, tmp_path):
    """No copy of q and no call of the helper: the generated model_outputs reads the arguments."""
    for name, path in with_outputs.items():
        with zipfile.ZipFile(path) as zf:
            glue = zf.read("sources/model_glue.c").decode()
        body = glue[glue.index("int model_outputs("):]
        body = body[:body.index("\n}\n")]
        assert "__out_derivative_rhs" not in body and "memcpy" not in body, name
        assert "dx[" in body or "x[" in body, name  # the outputs read states or derivatives


def test_model_outputs_equals_the_helper_bit_for_bit(with_outputs, tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    for name, path in with_outputs.items():
        dest = tmp_path / name
        with zipfile.ZipFile(path) as zf:
            zf.extractall(dest)
            ident = next(n for n in zf.namelist() if n.startswith("binaries/linux64/")).split("/")[-1][:-3]
        src = dest / "sources"
        (dest / "main.c").write_text(MAIN)
        exe = dest / "check"
        models = sorted(str(f) for f in src.glob("model_*.c"))
        subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-DOUT_RHS={ident}__out_derivative_rhs",
                        "-I", str(src), "-o", str(exe), str(dest / "main.c"), *models, "-lm"], check=True)
        run = subprocess.run([str(exe)], capture_output=True, text=True)
        assert run.returncode == 0 and run.stdout.strip() == "identical", (name, run.stdout, run.stderr)


HELPER = """int M__out_derivative_rhs(
    double time,
    const double *y,
    const double *p,
    double *out)
{
    (void)time;
    (void)y;
    (void)p;
    double __out[RUMOCA_M__OUT_DERIVATIVE_LEN];
    {
    const double __r0 = BODY;
    __out[0] = __r0;
    }
    out[0] = __out[0];
    return 0;
}
"""


@pytest.mark.parametrize("expr, expected", [
    ("p[1]", "p[1]"), ("p[2]", "x[0]"), ("p[3]", "x[1]"), ("p[4]", "dx[0]"), ("sin(p[5])", "sin(dx[1])"),
])
def test_each_read_of_q_goes_to_its_array(expr, expected):
    model = SimpleNamespace(identifier="M", out_c=HELPER.replace("BODY", expr))
    lines = _outputs_in_place(model, n=2, np_=2, ny=1)
    assert f"    const double __r0 = {expected};" in lines
    assert "    double __out[1];" in lines


@pytest.mark.parametrize("expr", ["y[0]", "p[6]", "p[i]", "helper(p[1])", "RUMOCA_OTHER"])
def test_an_unknown_shape_keeps_the_copy_of_q(expr):
    """A read of y, an index beyond q, a computed index or a name of model_out.c's own: None."""
    model = SimpleNamespace(identifier="M", out_c=HELPER.replace("BODY", expr))
    assert _outputs_in_place(model, n=2, np_=2, ny=1) is None
