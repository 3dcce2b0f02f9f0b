"""The error each accuracy preset delivers on every stage kind, against an independent reference.

    python benchmarks/stage_kind_errors.py

Each case runs at fast, default and high, and under `reference` (rtol 1e-12, the exact
creep quadrature). A run's samples lie on a clock that does not depend on the solver's
steps, so the two share their sample times; on each shared sample the axial strain is
compared, relative to the stage's largest axial strain. The figure per case is the
largest over its stages and samples: what the presets table in docs/performance.md bounds.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from helpers import STEPPED_CASES as CASES  # noqa: E402
from helpers import sample_error as error  # noqa: E402
from helpers import stepped_protocol as protocol  # noqa: E402

import triaxlab  # noqa: E402

def main() -> None:
    presets = ("fast", "default", "high")
    print("| case | " + " | ".join(presets) + " |")
    print("|---|" + "---|" * len(presets))
    largest = dict.fromkeys(presets, 0.0)
    for name, case in CASES.items():
        text = protocol(case)
        ref = triaxlab.run(text, accuracy="reference")
        row = []
        for preset in presets:
            e = error(triaxlab.run(text, accuracy=preset), ref)
            largest[preset] = max(largest[preset], e)
            row.append(f"{e:.2g}")
        print(f"| {name} | " + " | ".join(row) + " |", flush=True)
    print("| largest | " + " | ".join(f"{largest[p]:.2g}" for p in presets) + " |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
