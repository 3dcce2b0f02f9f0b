"""Sweep throughput, scaling, Dask overhead and coordinator memory, as ratios from one run.

    python benchmarks/sweep.py [--cases 1000] [--loop 20] [--dry 1000,100000]

- throughput: `triaxlab sweep --workers 1` over N creep cases, against a shell loop of
  `triaxlab run` over the first `--loop` of the same cases, extrapolated to N;
- scaling: `--workers 2` against `--workers 1`;
- overhead: `--scheduler local --workers 2` (a dask LocalCluster) against `--workers 2`;
- memory: the coordinator's peak resident memory in `--dry-run` mode at two study sizes;
- phases: one sweep in this process on 1 and on 2 workers, timed by phase (the tasks, the
  coordinator's CPU time meanwhile, and the finish that writes study.h5 and the index);
- scale (`--large N`, default 100000): a real sweep of N cases against one of --cases cases, serially:
  the coordinator's peak resident memory in both (its growth is the target), the most files the
  study folder held while it ran, and the files it holds at the end.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "protocols" / "studies" / "creep_base.yaml"


def triaxlab() -> list[str]:
    exe = shutil.which("triaxlab")
    return [exe] if exe else [sys.executable, "-m", "triaxlab.cli"]


def write_study(folder: Path, n: int) -> Path:
    study = folder / f"study_{n}.yaml"
    study.write_text(
        "triaxlab_study: 1\n"
        f"name: bench-{n}\n"
        f"protocol: {BASE}\n"
        "vary:\n"
        f"  initial.cell_pressure: {{log: [10 kPa, 100 kPa], num: {n}}}\n"
    )
    return study


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def peak_rss_mb(cmd: list[str]) -> float:
    code = (
        "import resource, subprocess, sys\n"
        f"subprocess.run({cmd!r}, check=True, capture_output=True)\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return int(out.split()[-1]) / 1024.0


def sweep_scale(cmd: list[str], folder: Path, n: int) -> dict:
    """One serial sweep of n cases: wall time, peak RSS, the most files in the folder while it ran, files at the end."""
    import threading

    study = write_study(folder, n)
    out = folder / f"scale_{n}"
    most = [0]
    running = [True]

    def count() -> None:
        while running[0]:
            if out.exists():
                most[0] = max(most[0], sum(len(files) for _, _, files in __import__("os").walk(out)))
            time.sleep(0.2)

    watcher = threading.Thread(target=count, daemon=True)
    watcher.start()
    t0 = time.perf_counter()
    rss = peak_rss_mb(cmd + ["sweep", str(study), "-o", str(out), "--quiet"])
    seconds = time.perf_counter() - t0
    running[0] = False
    watcher.join()
    final = sum(len(files) for _, _, files in __import__("os").walk(out))
    return {"cases": n, "seconds": seconds, "peak_rss_mb": rss, "most_files_while_running": most[0], "files_at_end": final,
            "study_h5_mb": (out / "study.h5").stat().st_size / 1e6}


def phases(study: Path, out: Path, workers: int) -> dict:
    """One sweep in this process, timed by phase: the tasks (with the coordinator's own CPU time
    meanwhile) and the finish (study.h5 and the index)."""
    import resource

    import triaxlab.sweep as sweeping
    from triaxlab.study import load_study

    marks: dict[str, float] = {}
    finish = sweeping._finish

    def timed_finish(*args, **kwargs):
        marks["tasks_end"] = time.perf_counter()
        marks["cpu"] = sum(resource.getrusage(resource.RUSAGE_SELF)[:2])
        result = finish(*args, **kwargs)
        marks["finish"] = time.perf_counter() - marks["tasks_end"]
        return result

    loaded = load_study(study)
    sweeping._finish = timed_finish
    try:
        cpu0 = sum(resource.getrusage(resource.RUSAGE_SELF)[:2])
        t0 = time.perf_counter()
        sweeping.sweep(loaded, out, workers=workers, progress=False)
    finally:
        sweeping._finish = finish
    return {"tasks_s": marks["tasks_end"] - t0, "finish_s": marks["finish"], "coordinator_cpu_during_tasks_s": marks["cpu"] - cpu0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--loop", type=int, default=20)
    ap.add_argument("--dry", default="1000,100000")
    ap.add_argument("--large", type=int, default=0, help="also run a real sweep of this many cases (e.g. 100000)")
    args = ap.parse_args()
    cmd = triaxlab()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        study = write_study(tmp, args.cases)
        t1 = timed(cmd + ["sweep", str(study), "-o", str(tmp / "w1"), "--quiet"])
        t2 = timed(cmd + ["sweep", str(study), "-o", str(tmp / "w2"), "--workers", "2", "--quiet"])
        try:
            import distributed  # noqa: F401

            td = timed(cmd + ["sweep", str(study), "-o", str(tmp / "dask"), "--workers", "2", "--scheduler", "local", "--quiet"])
        except ImportError:
            td = float("nan")
        # The shell way, on the first cases of the same study, with their pressures.
        import numpy as np

        pressures = np.logspace(4, 5, args.cases)[: args.loop]
        t0 = time.perf_counter()
        for i, p in enumerate(pressures):
            subprocess.run(cmd + ["run", str(BASE), "-o", str(tmp / f"loop_{i}.h5"), "--quiet", "--set", f"initial.cell_pressure={float(p)!r} Pa"], check=True)
        t_loop = (time.perf_counter() - t0) / args.loop * args.cases
        sizes = [int(x) for x in args.dry.split(",")]
        memory = {}
        for n in sizes:
            s = write_study(tmp, n)
            memory[n] = peak_rss_mb(cmd + ["sweep", str(s), "-o", str(tmp / f"dry_{n}"), "--dry-run", "--quiet"])
        timed_phases = {w: phases(study, tmp / f"phases_{w}", w) for w in (1, 2)}
        scale = {}
        if args.large:
            small, large = sweep_scale(cmd, tmp, args.cases), sweep_scale(cmd, tmp, args.large)
            scale = {"small": small, "large": large, "coordinator_growth_mb": large["peak_rss_mb"] - small["peak_rss_mb"]}
    result = {
        "cases": args.cases,
        "sweep_workers1_s": t1,
        "sweep_workers2_s": t2,
        "sweep_dask2_s": td,
        "shell_loop_extrapolated_s": t_loop,
        "throughput_ratio": t_loop / t1,
        "scaling_ratio": t1 / t2,
        "dask_overhead_ratio": td / t2,
        "dry_run_peak_rss_mb": memory,
        "phases_by_workers": timed_phases,
        "task_phase_scaling": timed_phases[1]["tasks_s"] / timed_phases[2]["tasks_s"],
        "scale": scale,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
