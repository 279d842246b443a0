"""Wrong invocations found in review: each is a clear error (exit 2, no traceback), never a silently
wrong result."""
import pytest

from pysweep.cli import main

CASES = [
    (["stability", "--F", "0:100:3", "--omega", "1.5:1.6:2", "--n-steps", "0"], "n_steps"),
    (["stability", "--F", "0:100:3", "--omega", "0:2:5"], "Omega"),
    (["chart", "--omega", "1.6:1.7:2", "--F", "100:200:2", "--set", "Omega=3"], "axis of the chart"),
    (["study", "--parameter", "F", "--values", "1,2", "--omega", "1.6:1.7:2", "--F", "100:200:2"], "axis"),
    (["simulate", "--tolerance", "-1", "--stop-time", "1"], "tolerance"),
]


def test_negative_transient_time_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as info:
        main(["lyapunov", "--set", "F=100", "--t-transient", "-5"])
    assert info.value.code == 2 and "negative" in capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", CASES, ids=[c[0][0] + "-" + c[1] for c in CASES])
def test_clear_error(argv, needle, capsys, tmp_path, fmus):
    rc = main(argv + (["--out", str(tmp_path / "o")] if argv[0] in ("chart", "study") else []))
    err = capsys.readouterr().err
    assert rc == 2, err
    assert needle in err and "Traceback" not in err
