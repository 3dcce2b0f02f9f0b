"""Two source trees of triaxlab side by side: the shipped protocols' solve times and results.

    git worktree add /tmp/other <commit>
    python benchmarks/compare_trees.py /tmp/other            # against this checkout
    python benchmarks/compare_trees.py /tmp/other --results  # and the largest difference in any dataset
    python benchmarks/compare_trees.py /tmp/other --accuracy reference --results  # both under one preset

Each tree runs in its own process (PYTHONPATH), alternating three times; a
protocol's time is its best in-process solve (`triaxlab.run`, seven repeats after a
warm-up) over the three. With --results, every shipped protocol and every protocol
under tests/data is also run in four variants (as given, the rate-independent law,
`fast`, creep by stepping) under both trees, and the largest difference of any
dataset, relative to that dataset's largest value, is reported. With --accuracy, every
protocol runs under that preset, timed by its best of --repeats runs, and --results
compares that variant alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

TIMES = r'''
import json, sys, time
from pathlib import Path
import triaxlab
from triaxlab.protocol import load_protocol
out = {}
for path in sorted(Path(sys.argv[1]).glob("*.yaml")):
    try:
        proto = load_protocol(path, accuracy=sys.argv[2] or None)
    except Exception:
        continue  # a protocol this tree cannot read (a law or a field it does not have)
    triaxlab.run(proto)
    best = 1e9
    for _ in range(int(sys.argv[3])):
        t0 = time.perf_counter(); triaxlab.run(proto); best = min(best, time.perf_counter() - t0)
    out[path.stem] = best * 1e3
print(json.dumps(out))
'''

RESULTS = r'''
import sys, numpy as np
from pathlib import Path
import triaxlab
from triaxlab.protocol import load_protocol
root = Path(sys.argv[1])
out = {}
paths = sorted((root / "protocols").glob("*.yaml")) + sorted((root / "tests" / "data").glob("**/*.yaml"))
for path in paths:
    try:
        load_protocol(path)
    except Exception:
        continue  # not a protocol (a study, a fit file, a refused input)
    variants = (("", []), ("_rate_independent", ["model.viscous=false"]), ("_fast", ["solver.accuracy=fast"]), ("_stepping", ["solver.creep=stepping"]))
    if sys.argv[3]:
        variants = ((f"_{sys.argv[3]}", [f"solver.accuracy={sys.argv[3]}"]),)
    for tag, extra in variants:
        try:
            r = triaxlab.run(load_protocol(path, extra))
        except Exception:
            continue
        for k, v in r.data.items():
            out[f"{path.relative_to(root)}{tag}:{k}"] = np.asarray(v, dtype=float)
np.savez(sys.argv[2], **out)
'''


def run_in(tree: str, code: str, *args: str) -> str:
    env = dict(os.environ, PYTHONPATH=tree)
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if done.returncode:
        raise SystemExit(done.stderr)
    return done.stdout


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("other", help="the other source tree (a git worktree of another commit)")
    ap.add_argument("--results", action="store_true", help="also compare every dataset of every protocol")
    ap.add_argument("--accuracy", default="", help="run every protocol under this preset (fast, default, high, reference)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per protocol after the warm-up")
    args = ap.parse_args()
    trees = {"other": args.other, "this": str(ROOT)}
    times: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(3):
        for name, tree in trees.items():
            times[name].append(json.loads(run_in(tree, TIMES, str(ROOT / "protocols"), args.accuracy, str(args.repeats))))
    print("| protocol | other tree (ms) | this tree (ms) | this / other |")
    print("|---|---|---|---|")
    total = {k: 0.0 for k in trees}
    for key in [k for k in times["other"][0] if k in times["this"][0]]:
        best = {k: min(x[key] for x in times[k]) for k in trees}
        total = {k: total[k] + best[k] for k in trees}
        print(f"| {key} | {best['other']:.2f} | {best['this']:.2f} | {best['this'] / best['other']:.3f} |")
    print(f"| all | {total['other']:.1f} | {total['this']:.1f} | {total['this'] / total['other']:.3f} |")
    if args.results:
        with tempfile.TemporaryDirectory() as tmp:
            files = {k: str(Path(tmp) / f"{k}.npz") for k in trees}
            for name, tree in trees.items():
                run_in(tree, RESULTS, str(ROOT), files[name], args.accuracy)
            a, b = np.load(files["other"]), np.load(files["this"])
            shared = sorted(set(a.files) & set(b.files))
            worst, where = 0.0, ""
            for key in shared:
                x, y = a[key], b[key]
                if x.shape != y.shape:
                    worst, where = np.inf, f"{key} (a different number of samples)"
                    break
                scale = float(np.max(np.abs(x))) if x.size else 0.0
                d = float(np.max(np.abs(x - y))) / scale if scale > 0 else float(np.max(np.abs(x - y), initial=0.0))
                if d > worst:
                    worst, where = d, key
            print(f"\n{len(shared)} datasets compared ({len(set(a.files) ^ set(b.files))} in one tree only); largest difference {worst:.2g} ({where or 'none'})")


if __name__ == "__main__":
    main()
