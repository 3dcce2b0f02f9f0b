"""Plots of a study index: a scalar output against one varied input (lines) or two (a heat map)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .errors import InputError


def read_index(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def _column(rows, name) -> np.ndarray:
    out = []
    for r in rows:
        try:
            out.append(float(r[name]))
        except (TypeError, ValueError):
            out.append(math.nan)
    return np.array(out)


def plot_index(index: Path, y: str = "axial_strain_end", x: str | None = None, x2: str | None = None, out: Path | None = None) -> Path:
    from .plot import pyplot, save

    columns, rows = read_index(index)
    params = [c for c in columns if c not in ("case", "id", "status", "message") and not c.startswith(("final_", "peak_", "q_end_", "time_to_"))]
    for name in (y, x, x2):
        if name is not None and name not in columns:
            raise InputError(f"no column '{name}'; columns: {', '.join(columns)}", file=str(index))
    x = x or (params[0] if params else None)
    if x is None:
        raise InputError("the index has no varied inputs to plot against", file=str(index))
    if x2 is None and len(params) >= 2:
        x2 = next(p for p in params if p != x)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    xv, zv = _column(rows, x), _column(rows, y)
    ok = np.array([r["status"] == "ok" for r in rows])
    categories = [r[x2] for r in rows] if x2 is not None else []
    if x2 is not None and np.all(np.isnan(_column(rows, x2))):
        # A second input that is a name (a material): one line each.
        for name in dict.fromkeys(categories):
            pick = np.array([c == name for c in categories])
            order = np.argsort(xv[pick])
            ax.plot(xv[pick][order], zv[pick][order], "o-", label=f"{x2} = {name}")
        ax.legend()
        ax.set_ylabel(y)
    elif x2 is None:
        order = np.argsort(xv)
        ax.plot(xv[order], zv[order], "o-")
        ax.set_ylabel(y)
    else:
        yv = _column(rows, x2)
        xs, ys = np.unique(xv), np.unique(yv)
        if xs.size * ys.size == len(rows):
            grid = np.full((ys.size, xs.size), np.nan)
            for a, b, z, good in zip(xv, yv, zv, ok):
                grid[np.searchsorted(ys, b), np.searchsorted(xs, a)] = z if good else np.nan
            mesh = ax.pcolormesh(xs, ys, grid, shading="nearest")
        else:
            mesh = ax.scatter(xv, yv, c=zv, s=25)
        fig.colorbar(mesh, ax=ax, label=y)
        ax.set_ylabel(f"{x2} (SI)")
        if np.all(yv[np.isfinite(yv)] > 0) and np.nanmax(yv) / np.nanmin(yv) > 100:
            ax.set_yscale("log")
    if np.all(xv[np.isfinite(xv)] > 0) and np.nanmax(xv) / np.nanmin(xv) > 100:
        ax.set_xscale("log")
    ax.set_xlabel(f"{x} (SI)")
    ax.set_title(f"{y} ({int((~ok).sum())} of {len(rows)} cases not ok)")
    ax.grid(alpha=0.3)
    stem = out if out is not None else Path(index).with_name(f"{Path(index).stem}_{y}")
    return save(fig, stem, overwrite=True)[0]  # a study's pictures are redrawn from its index
