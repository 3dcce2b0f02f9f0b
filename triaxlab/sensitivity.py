"""Which parameters matter for a test: Sobol' first- and total-order indices of a study's outputs.

A study with `sample: {method: saltelli, n: N}` draws Saltelli's design over its
ranges (N (D + 2) cases for D parameters, through SALib, the well-kept library
for exactly this); once its sweep has run, each numeric output column of the
index gets S1 and ST for every varied parameter, with 95 % confidence intervals
by bootstrap, written to `sensitivity.csv` (output, parameter, S1, S1_conf, ST,
ST_conf) and drawn as a bar chart of the study's plot output. SALib is an
optional extra (`pip install 'triaxlab[sensitivity]'`), imported only here.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

SENSITIVITY_FILE = "sensitivity.csv"
COLUMNS = ("output", "parameter", "S1", "S1_conf", "ST", "ST_conf")


def _salib():
    try:
        from SALib.analyze import sobol as analyze
        from SALib.sample import sobol as sample
    except ImportError:
        raise InputError("a saltelli study needs SALib: pip install 'triaxlab[sensitivity]'", file="sample.method") from None
    return sample, analyze


def problem_of(names: list[str]) -> dict[str, Any]:
    """SALib's problem over the unit cube (the study maps each unit coordinate onto its own range)."""
    return {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}


def saltelli_points(names: list[str], n: int, seed: int = 0) -> np.ndarray:
    """Saltelli's design in the unit cube: n (D + 2) rows (first and total orders, no second)."""
    sample, _ = _salib()
    return sample.sample(problem_of(names), n, calc_second_order=False, scramble=True, seed=seed)


def design_size(n: int, d: int) -> int:
    """The cases of a Saltelli design of base size n over d parameters."""
    return n * (d + 2)


def sobol_indices(names: list[str], y: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST, ST_conf per parameter from the outputs y of a Saltelli design (in its order)."""
    _, analyze = _salib()
    found = analyze.analyze(problem_of(names), np.asarray(y, dtype=float), calc_second_order=False, print_to_console=False, seed=seed)
    return {k: np.asarray(found[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def write_sensitivity(outdir: Path, names: list[str], index_rows: list[dict], output_columns: list[str], seed: int = 0) -> tuple[Path, list[str]]:
    """sensitivity.csv from a finished Saltelli study's index rows (case order): one row per output and
    parameter. Returns the file and notes on outputs left out (not finite in every case, or constant)."""
    from .atomic import atomic_output

    rows = sorted(index_rows, key=lambda r: int(r["case"]))
    notes, table = [], []
    for column in output_columns:
        y = np.array([_number(r.get(column)) for r in rows])
        if not np.all(np.isfinite(y)):
            notes.append(f"{column}: no value in {int(np.sum(~np.isfinite(y)))} of {y.size} cases; no indices")
            continue
        if np.ptp(y) == 0.0:
            table.extend((column, name, 0.0, 0.0, 0.0, 0.0) for name in names)
            continue
        found = sobol_indices(names, y, seed)
        for i, name in enumerate(names):
            table.append((column, name, *(float(found[k][i]) for k in ("S1", "S1_conf", "ST", "ST_conf"))))
    dest = outdir / SENSITIVITY_FILE
    with atomic_output(dest, overwrite=True) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for row in table:
            writer.writerow([row[0], row[1]] + [repr(x) for x in row[2:]])
    return dest, notes


def read_sensitivity(path: Path) -> list[dict[str, Any]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return [{k: (float(v) if k not in ("output", "parameter") else v) for k, v in row.items()} for row in csv.DictReader(fh)]


def plot_sensitivity(path: Path, output: str, stem: Path, *, fmt: str = "png", overwrite: bool = True) -> list[Path]:
    """A bar chart of one output's S1 and ST per parameter, with their 95 % intervals."""
    from .plot import COLOURS, pyplot, save, styled

    rows = [r for r in read_sensitivity(path) if r["output"] == output]
    if not rows:
        raise InputError(f"no indices for {output!r} in {path.name}; the outputs with indices are listed there", file=str(path))
    with styled(None):
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(rows) + 2.0), 3.6))
        x = np.arange(len(rows))
        ax.bar(x - 0.18, [r["S1"] for r in rows], 0.36, yerr=[r["S1_conf"] for r in rows], color=COLOURS[1], label="first order S1", capsize=3)
        ax.bar(x + 0.18, [r["ST"] for r in rows], 0.36, yerr=[r["ST_conf"] for r in rows], color=COLOURS[2], hatch="//", label="total order ST", capsize=3)
        ax.set_xticks(x, [r["parameter"] for r in rows], rotation=20, ha="right")
        ax.set_ylabel("Sobol' index")
        ax.set_title(f"which parameters {output} depends on", fontsize="small")
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.legend(fontsize="small")
        ax.grid(axis="y", alpha=0.3)
        return save(fig, stem, overwrite=overwrite, formats=(fmt,))


def _number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan
