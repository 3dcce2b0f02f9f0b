"""Size and speed of result files, plain against compressed, measured side by side.

    python benchmarks/hdf5_compression.py

A 30-day creep sampled every second is about 2.6 million samples; this uses one
day at 1 s (86,401 samples) and a 10-day run at 1 s (864,001 samples), writes each
both ways, and reads one stage back.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

import triaxlab
import triaxlab.result as result_module

TEXT = (
    "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\noutput: {max_interval: 1 s}\n"
    "stages:\n  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}\n  - creep: {dq: 10 kPa, duration: DAYS d}\n"
)


def measure(days: int, folder: Path) -> list[str]:
    r = triaxlab.run(TEXT.replace("DAYS", str(days)))
    rows = []
    sizes = {}
    for label, threshold in (("plain", 10**12), ("gzip 1 + shuffle", result_module.COMPRESS_ABOVE)):
        result_module.COMPRESS_ABOVE = threshold
        path = folder / f"{days}_{label.split()[0]}.h5"
        clock = time.perf_counter()
        r.write_hdf5(path, overwrite=True)
        write = time.perf_counter() - clock
        clock = time.perf_counter()
        with h5py.File(path) as f:
            stage = f["stage"][()]
            sel = np.nonzero(stage == 1)[0]
            f["axial_strain"][sel[0] : sel[-1] + 1]
        read = time.perf_counter() - clock
        sizes[label] = path.stat().st_size
        rows.append(f"| {days} d, {r['time'].size:,} samples | {label} | {path.stat().st_size / 2**20:.1f} MB | {write:.2f} s | {read * 1e3:.0f} ms |")
    result_module.COMPRESS_ABOVE = 8192
    rows.append(f"| | ratio | {sizes['gzip 1 + shuffle'] / sizes['plain']:.2f} | | |")
    return rows


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        lines = ["| run | layout | file size | write | read the creep stage's strain |", "|---|---|---|---|---|"]
        for days in (1, 10):
            lines += measure(days, Path(tmp))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
