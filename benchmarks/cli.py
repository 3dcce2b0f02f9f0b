"""Start-up and end-to-end times of the command, against the imports it cannot avoid, side by side.

    python benchmarks/cli.py        # prints medians and ratios (the table of docs/performance.md)

Also measures the peak resident memory of a run that writes 1,000,000 samples.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNS = 7


def triaxlab_cmd() -> list[str]:
    exe = shutil.which("triaxlab")
    return [exe] if exe else [sys.executable, "-m", "triaxlab.cli"]


def median_time(cmd: list[str], runs: int = RUNS) -> float:
    subprocess.run(cmd, capture_output=True, check=False)  # warm-up
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def peak_memory_of_million_samples() -> tuple[float, int]:
    protocol = """\
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
output: {max_strain_interval: 1e-8}
stages:
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}
"""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "million.yaml"
        path.write_text(protocol)
        code = (
            "import resource, sys, triaxlab, h5py\n"
            f"r = triaxlab.run({str(path)!r}); r.write_hdf5({str(Path(tmp) / 'm.h5')!r})\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, r['time'].size)\n"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
        return int(out[0]) / 1024.0, int(out[1])


def main() -> None:
    cmd = triaxlab_cmd()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "q.h5"
        rows = {
            "python -c 'import numpy, h5py, yaml'": median_time([sys.executable, "-c", "import numpy, h5py, yaml"]),
            "python -c 'import typer'": median_time([sys.executable, "-c", "import typer"]),
            "triaxlab --help": median_time(cmd + ["--help"]),
            "triaxlab run protocols/quickstart.yaml": median_time(cmd + ["run", str(ROOT / "protocols/quickstart.yaml"), "-o", str(out), "--overwrite", "--quiet"]),
        }
    base_run = rows["python -c 'import numpy, h5py, yaml'"]
    base_help = rows["python -c 'import typer'"]
    mem, n = peak_memory_of_million_samples()
    lines = [
        f"Medians of {RUNS} runs after a warm-up, on {os.cpu_count()} cores, Python {sys.version.split()[0]}.",
        "",
        "| command | median (ms) | ratio to its baseline |",
        "|---|---|---|",
        f"| python -c 'import numpy, h5py, yaml' | {base_run * 1e3:.0f} | 1 |",
        f"| triaxlab run protocols/quickstart.yaml (no plot) | {rows['triaxlab run protocols/quickstart.yaml'] * 1e3:.0f} | {rows['triaxlab run protocols/quickstart.yaml'] / base_run:.2f} (target ≤ 2.5) |",
        f"| python -c 'import typer' | {base_help * 1e3:.0f} | 1 |",
        f"| triaxlab --help | {rows['triaxlab --help'] * 1e3:.0f} | {rows['triaxlab --help'] / base_help:.2f} (target ≤ 1.5) |",
        "",
        f"Peak resident memory of a run that writes {n:,} samples: {mem:.0f} MB (target ≤ 250 MB).",
    ]
    text = "\n".join(lines) + "\n"
    print(text)


if __name__ == "__main__":
    main()
