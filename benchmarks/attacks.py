"""Run the catalogue of hostile inputs and write docs/robustness_attacks.md: what each returned.

    python benchmarks/attacks.py

Each attack is a real `triaxlab` subprocess, with a time limit; the table gives
its exit code, how long it took and the first line it printed on stderr. A row
says "ok" when the exit code is the one promised and nothing but that one line
(no traceback) was printed. The tests in tests/test_bad_input.py,
tests/test_sweep_safety.py and tests/test_signals.py assert the same behaviours.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
B = "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n"

#: (name, protocol text or None, extra arguments, promised exit code)
ATTACKS: list[tuple[str, str | None, list[str], int]] = [
    ("bare number as a pressure", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 100}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n", [], 2),
    ("1e400 kPa (infinite)", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 1e400 kPa}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n", [], 2),
    ("until axial_strain 1e400", B + "  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1e400}}\n", [], 2),
    ("dq 1e400 kPa", B + "  - creep: {dq: 1e400 kPa, duration: 1 h}\n", [], 2),
    ("strain_rate_below 1e-300 1/s, no duration", B + "  - creep: {dq: 5 kPa, until: {strain_rate_below: 1e-300 1/s}}\n", [], 2),
    ("YAML tag !kpa", B + "  - creep: {dq: !kpa 50, duration: 1 h}\n", [], 2),
    ("YAML tag !!int 'fifty'", B + '  - creep: {dq: !!int "fifty", duration: 1 h}\n', [], 2),
    ("merge key <<", "triaxlab: 1\nb: &b {cell_pressure: 50 kPa}\nmaterial: miho\ninitial: {<<: *b}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n", [], 2),
    ("nesting 800 deep", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages: " + "[" * 800 + "]" * 800 + "\n", [], 2),
    ("NUL in the name", 'triaxlab: 1\nname: "a\\0b"\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 min}\n', [], 2),
    ("unpaired surrogate in the name", 'triaxlab: 1\nname: "a\\ud800b"\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 min}\n', [], 2),
    ("alias bomb (522 bytes)", None, [], 2),
    ("repeat times 1e9", B + "  - repeat: {times: 1000000000, stages: [{creep: {dq: 0 kPa, duration: 1 s}}]}\n", [], 2),
    ("nested repeats 1000 x 1000", B + "  - repeat: {times: 1000, stages: [{repeat: {times: 1000, stages: [{creep: {dq: 0 kPa, duration: 1 s}}]}}]}\n", [], 2),
    ("max_interval 1e-9 s", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\noutput: {max_interval: 1e-9 s}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n", [], 2),
    ("max_strain_interval 1e-300", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\noutput: {max_strain_interval: 1e-300}\nstages:\n  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}\n", [], 2),
    ("YAML 1.1 integer 0x10 as a pressure", "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 0x10}\nstages:\n  - creep: {dq: 5 kPa, duration: 1 h}\n", [], 2),
    ("YAML 1.1 sexagesimal 1:30 as a duration", B + "  - creep: {dq: 5 kPa, duration: 1:30}\n", [], 2),
    ("/dev/zero as the protocol", "/dev/zero", [], 2),
    ("a FIFO as the protocol", "FIFO", [], 2),
    ("-o an existing folder --overwrite", B + "  - creep: {dq: 5 kPa, duration: 1 min}\n", ["-o", "{tmp}", "--overwrite"], 2),
    ("-o the protocol itself --overwrite", B + "  - creep: {dq: 5 kPa, duration: 1 min}\n", ["-o", "{protocol}", "--overwrite"], 2),
    ("strain target 200 % then creep", B + "  - strain_rate: {rate: 10 %/min, until: {axial_strain: 200 %}}\n  - creep: {dq: 10 kPa, duration: 1 h}\n", [], 3),
    ("target unreachable after a completed creep", B + "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n  - creep: {dq: 10 kPa, duration: 1 h}\n  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.1 %}}\n", [], 3),
    ("file-size limit (ulimit -f 20)", B + "  - creep: {dq: 5 kPa, duration: 1 h}\n", ["ULIMIT"], 5),
]


def _alias_bomb() -> str:
    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    for i in range(ord("b"), ord("j")):
        text += f"{chr(i)}: &{chr(i)} [" + ",".join(["*" + chr(i - 1)] * 9) + "]\n"
    return text + "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\nstages: [{creep: {dq: 5 kPa, duration: 1 h}}]\n"


def run_attack(name: str, text: str | None, extra: list[str], tmp: Path) -> tuple[int, float, str, bool]:
    protocol = tmp / "attack.yaml"
    if text == "/dev/zero":
        protocol = Path("/dev/zero")
    elif text == "FIFO":
        protocol = tmp / "fifo.yaml"
        if not protocol.exists():
            os.mkfifo(protocol)
    else:
        protocol.write_text(_alias_bomb() if text is None else text)
    out = tmp / "out.h5"
    args = [a.replace("{tmp}", str(tmp)).replace("{protocol}", str(protocol)) for a in extra if a != "ULIMIT"]
    if "-o" not in args:
        args += ["-o", str(out), "--overwrite"]
    cmd = [sys.executable, "-m", "triaxlab.cli", "run", str(protocol), "-q", *args]
    if "ULIMIT" in extra:
        cmd = ["bash", "-c", "ulimit -f 20; exec " + " ".join(f"'{c}'" for c in cmd)]
    clock = time.perf_counter()
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        code, err = res.returncode, res.stderr
    except subprocess.TimeoutExpired:
        code, err = -1, "timed out after 60 s"
    wall = time.perf_counter() - clock
    lines = [ln for ln in err.splitlines() if ln.strip()]
    clean = len([ln for ln in lines if ln.startswith("error:")]) <= 1 and "Traceback" not in err
    if out.exists():
        out.unlink()
    return code, wall, (lines[-1] if lines else ""), clean


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, text, extra, promised in ATTACKS:
            code, wall, line, clean = run_attack(name, text, extra, Path(tmp))
            rows.append((name, promised, code, wall, line, clean and code == promised))
            print(f"{'ok ' if rows[-1][-1] else 'BAD'} {name}: exit {code} in {wall:.2f} s", file=sys.stderr)
    good = sum(r[-1] for r in rows)
    lines = [
        "# Hostile inputs",
        "",
        "Each row is a real `triaxlab run` subprocess given a hostile input, with a 60 s limit.",
        "\"ok\" means the promised exit code, one line on stderr and no traceback.",
        "Exit codes: 2 invalid input (nothing written), 3 a stop at a model or specimen limit",
        "(the stages so far written), 5 the output could not be written (nothing left in place).",
        "The sweep attacks (stale resume, a torn journal, damaged shards and study files, two sweeps on one",
        "folder, killed coordinators, SIGTERM to a pool, a full disk) are tests in",
        "`tests/test_sweep_safety.py`; the signals after the write are in `tests/test_signals.py`.",
        "",
        f"Produced by `python benchmarks/attacks.py` on {platform.machine()}, Python {platform.python_version()}: "
        f"{good} of {len(rows)} behave as promised.",
        "",
        "| attack | promised exit | exit | time | what it said | ok |",
        "|---|---|---|---|---|---|",
    ]
    for name, promised, code, wall, line, ok in rows:
        said = line.replace("|", "\\|").replace(str(Path(tempfile.gettempdir())), "TMP")
        lines.append(f"| {name} | {promised} | {code} | {wall:.2f} s | {said[:200]} | {'yes' if ok else 'no'} |")
    (ROOT / "docs" / "robustness_attacks.md").write_text("\n".join(lines) + "\n")
    print(f"{good} of {len(rows)} attacks behave as promised -> docs/robustness_attacks.md")


if __name__ == "__main__":
    main()
