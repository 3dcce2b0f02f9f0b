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


_NAMES = {"cell_pressure": "cell pressure σ3", "dq": "load step Δq"}


def shown(column: str, known: dict[str, str] | None = None, units: str = "lab") -> tuple[str, float]:
    """(axis label with its unit, factor from SI) for an index column, by its one declared quantity."""
    import re

    from .index_columns import quantity_of
    from .sweep import is_output_column

    q = quantity_of(column, known or {})
    unit, k = (q.lab, q.factor) if units == "lab" else (q.si, 1.0)
    tail = f" ({unit})" if unit and unit != "1" else ""
    if is_output_column(column):
        m = re.fullmatch(r"(.*?)(?:_(\d+))?", column)
        stem, stage = m.group(1), m.group(2)
        where = f" of stage {stage}" if stage else ""
        return f"{stem.replace('_', ' ')}{where}{tail}", k
    last = re.split(r"[.\]]", column)[-1].lstrip(".") or column
    name = _NAMES.get(last, last.replace("_", " "))
    where = f" ({column})" if "stages[" in column else ""
    return f"{name}{where}{tail}", k


def _log_spaced(values: np.ndarray) -> bool:
    v = np.unique(values[np.isfinite(values)])
    if v.size < 3 or np.any(v <= 0):
        return bool(v.size >= 2 and np.all(v > 0) and v.max() / v.min() > 100)
    ratios = v[1:] / v[:-1]
    return bool(np.allclose(ratios, ratios[0], rtol=1e-6) and ratios[0] > 1.5) or v.max() / v.min() > 100


def plot_index(
    index: Path,
    y: str = "axial_strain_end",
    x: str | None = None,
    x2: str | None = None,
    out: Path | None = None,
    *,
    overwrite: bool = False,
    fmt: str = "png",
) -> Path:
    """Write the study picture (see study_figure) beside the index, or to out, as `fmt`; return its path.

    An existing picture is replaced only with overwrite, as every file triaxlab writes (checked before drawing).
    """
    from .plot import save
    from .result import check_destination

    stem = out if out is not None else Path(index).with_name(f"{Path(index).stem}_{y}")
    check_destination(Path(stem).parent / f"{Path(stem).name}.{fmt}", overwrite)
    fig = study_figure(index, y, x, x2)
    return save(fig, stem, overwrite=overwrite, formats=(fmt,))[0]


def study_figure(index: Path, y: str = "axial_strain_end", x: str | None = None, x2: str | None = None):
    """One picture of a study: y against x (lines), against x and x2 (a heat map when both are numbers
    on a full grid, else one line per value of x2). Cases that did not end ok are drawn apart."""
    from .plot import pyplot
    from .sweep import is_output_column

    from .index_columns import declared

    columns, rows = read_index(index)
    known = declared(index)
    params = [c for c in columns if not is_output_column(c)]
    for name in (y, x, x2):
        if name is not None and name not in columns:
            raise InputError(f"no column '{name}'; columns: {', '.join(columns)}", file=str(index))
    if not rows:
        raise InputError("the index has no rows to plot", file=str(index))
    # By default along x the first input with numbers: a text input (a material's name) groups the lines.
    numeric_params = [p for p in params if not np.all(np.isnan(_column(rows, p)))]
    x = x or (numeric_params[0] if numeric_params else params[0] if params else None)
    if x is None:
        raise InputError("the index has no varied inputs to plot against", file=str(index))
    if x2 is None:
        # The second axis is an input that varies on its own, not one zipped to x (which moves with it).
        xs_raw = [r[x] for r in rows]
        independent = [p for p in params if p != x and len(set(zip(xs_raw, (r[p] for r in rows)))) > len(set(xs_raw))]
        x2 = independent[0] if independent else None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    x_label, kx = shown(x, known)
    y_label, ky = shown(y, known)
    categories = None
    if np.all(np.isnan(_column(rows, x))):
        # Names along x (materials): one position each, labelled with the name.
        categories = list(dict.fromkeys(r[x] for r in rows))
        xv = np.array([categories.index(r[x]) for r in rows], dtype=float)
    else:
        xv = _column(rows, x) * kx
    zv = _column(rows, y) * ky
    status = [r["status"] for r in rows]
    ok = np.array([st == "ok" for st in status])
    numeric_x2 = x2 is not None and not np.all(np.isnan(_column(rows, x2)))
    if x2 is None or not numeric_x2 or not _full_grid(xv, _column(rows, x2)):
        groups = [(None, np.ones(len(rows), bool))]
        if x2 is not None:
            values = [r[x2] for r in rows]
            label2, k2 = shown(x2, known)
            groups = [(f"{label2} = {_fmt(v, k2)}", np.array([w == v for w in values])) for v in dict.fromkeys(values)]
        for i, (label, pick) in enumerate(groups):
            order = np.argsort(xv[pick])
            xs, zs, good = xv[pick][order], zv[pick][order], ok[pick][order]
            ax.plot(xs[good], zs[good], "o-", color=f"C{i % 10}", label=label)
        ax.set_ylabel(y_label)
        if len(groups) > 1:
            ax.legend(fontsize=8)
    else:
        label2, k2 = shown(x2, known)
        yv = _column(rows, x2) * k2
        xs, ys = np.unique(xv), np.unique(yv)
        grid = np.full((ys.size, xs.size), np.nan)
        for a, b, z, good in zip(xv, yv, zv, ok):
            grid[np.searchsorted(ys, b), np.searchsorted(xs, a)] = z if good else np.nan
        mesh = ax.pcolormesh(_edges(xs, _log_spaced(xv)), _edges(ys, _log_spaced(yv)), grid, shading="flat")
        fig.colorbar(mesh, ax=ax, label=y_label)
        ax.set_ylabel(label2)
        if _log_spaced(yv):
            ax.set_yscale("log")
    bad = ~ok
    if np.any(bad):
        # Cases that stopped early or failed: marked where they sit, never hidden among the others.
        yb = zv if not (numeric_x2 and x2 is not None and _full_grid(xv, _column(rows, x2))) else _column(rows, x2) * shown(x2, known)[1]
        ax.plot(xv[bad], np.where(np.isfinite(yb[bad]), yb[bad], np.nanmin(yb) if np.any(np.isfinite(yb)) else 0.0), "x", color="C3",
                ms=8, label="not ok: " + ", ".join(f"{n} {s}" for s, n in _counts([st for st, b in zip(status, bad) if b])))
        ax.legend(fontsize=8)
    if categories is not None:
        ax.set_xticks(range(len(categories)), categories)
    elif _log_spaced(xv):
        ax.set_xscale("log")
    ax.set_xlabel(x_label)
    counts = _counts(status)
    tail = "all ok" if len(counts) == 1 and counts[0][0] == "ok" else ", ".join(f"{n} {s}" for s, n in counts)
    ax.set_title(f"{y_label.split(' (')[0]} against {x_label.split(' (')[0]}: {len(rows)} cases, {tail}", fontsize=10)
    ax.grid(alpha=0.3)
    return fig


def export_index(index: Path, dest: Path, *, units: str = "lab", overwrite: bool = False) -> Path:
    """A study index as a spreadsheet reads it: every numeric column with its unit in the header
    (kPa, %, s in lab units; SI otherwise), text columns as they are."""
    from .atomic import atomic_output
    from .result import check_destination

    from .index_columns import declared, quantity_of

    columns, rows = read_index(index)
    known = declared(index)
    dest = Path(dest)
    check_destination(dest, overwrite)
    heads, factors = [], []
    for c in columns:
        q = quantity_of(c, known)
        numeric = q.name != "text" and c != "case" and any(_is_number(r.get(c, "")) for r in rows)
        unit, k = (q.lab, q.factor) if units == "lab" else (q.si, 1.0)
        heads.append(f"{c} [{unit}]" if numeric and unit else c)
        factors.append(k if numeric else None)
    with atomic_output(dest, overwrite=overwrite) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(heads)
        for r in rows:
            writer.writerow([_scaled(r.get(c, ""), k) for c, k in zip(columns, factors)])
    return dest


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except (TypeError, ValueError):
        return False


def _scaled(text: str, k: float | None) -> str:
    if k is None or k == 1.0 or not _is_number(text):
        return text
    return f"{float(text) * k:.12g}"


def _edges(centres: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges half-way between centres (in log where the axis is log), so each cell is centred on its value."""
    c = np.log10(centres) if log else centres
    if c.size == 1:
        e = np.array([c[0] - 0.5, c[0] + 0.5])
    else:
        mid = 0.5 * (c[1:] + c[:-1])
        e = np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
    return 10.0**e if log else e


def _full_grid(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.unique(a).size * np.unique(b).size == a.size)


def _counts(status: list[str]) -> list[tuple[str, int]]:
    from collections import Counter

    return sorted(Counter(status).items(), key=lambda kv: (kv[0] != "ok", kv[0]))


def _fmt(value: str, k: float) -> str:
    try:
        return f"{float(value) * k:.4g}"
    except ValueError:
        return value
