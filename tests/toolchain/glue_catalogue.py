"""The misuse catalogue of ``glue_misuse.c`` as a table (tried / held / crash / silent wrong per
category), for any two FMUs of one FMI version, e.g. to measure an older glue that crashes:

    python tests/toolchain/glue_catalogue.py 3                      # this checkout's Duffing + NVAI FMUs
    python tests/toolchain/glue_catalogue.py 3 OLD_A.fmu OLD_B.fmu  # two other FMUs

Every case runs in a child process first (``GLUE_MISUSE_ISOLATE=1``), so a crash (a signal or a
sanitizer report) is counted against its case instead of ending the run. Cases whose serialized
state does not have the documented layout skip the field forgeries (they are not "tried")."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_glue_sanitizers import ENV, misuse_program, parse_cases, sanitized_binary  # noqa: E402


def catalogue(version: int, fmu_a: Path, fmu_b: Path, work: Path) -> tuple[dict, list[str]]:
    """{category: [tried, held, crash, wrong]} and the INFO lines of one isolated run."""
    exe = misuse_program("gcc", work)
    a, guid_a = sanitized_binary("gcc", fmu_a, work / "a")
    b, guid_b = sanitized_binary("gcc", fmu_b, work / "b")
    proc = subprocess.run([str(exe), str(version), str(a), guid_a, str(version), str(b), guid_b],
                          capture_output=True, text=True, timeout=3000,
                          env={**os.environ, **ENV, "GLUE_MISUSE_ISOLATE": "1"})
    table: dict[str, list[int]] = {}
    for name in parse_cases(proc.stdout):
        table.setdefault(name.split(":")[1] if ":" in name else name, [0, 0, 0, 0])[0] += 1
    for line in proc.stdout.splitlines():
        m = re.match(r"FAIL (\S+(?: \S+)*?): status (-?\d+), expected", line)
        if m:
            name = m.group(1)
            table[name.split(":")[1] if ":" in name else name][2 if m.group(2) == "-1" else 3] += 1
    for row in table.values():
        row[1] = row[0] - row[2] - row[3]
    return table, [line for line in proc.stdout.splitlines() if line.startswith("INFO")]


def main() -> None:
    version = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    if len(sys.argv) > 3:
        fmu_a, fmu_b = Path(sys.argv[2]), Path(sys.argv[3])
    else:
        from pysweep.toolchain import build_fmu

        fmu_a, fmu_b = (build_fmu(m, fmi_version=version).path for m in ("duffing", "nondimensional"))
    with tempfile.TemporaryDirectory(prefix="glue-catalogue-") as tmp:
        table, info = catalogue(version, fmu_a, fmu_b, Path(tmp))
    print(f"FMI {version}.0 misuse catalogue ({fmu_a.name}, {fmu_b.name})")
    print("| category | tried | held | crash | silent wrong |\n|---|---|---|---|---|")
    for cat, row in sorted(table.items()):
        print(f"| {cat} | " + " | ".join(map(str, row)) + " |")
    total = [sum(r[i] for r in table.values()) for i in range(4)]
    print("| **all** | " + " | ".join(map(str, total)) + " |")
    print("\n".join(info))


if __name__ == "__main__":
    main()
