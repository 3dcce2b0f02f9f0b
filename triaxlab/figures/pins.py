"""Pinned curves: each figure's runs sampled at fixed points, stored with the package and compared."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..resources import shipped_dir
from .claims import Claim, fig4_map
from .registry import Figure
from .runs import Run

PINNED_FRACTIONS = (0.0, 0.1, 0.5, 1.0)  # of each stage's duration
PIN_RTOL = 1e-6
PIN_ATOL_STRAIN = 1e-10


def pin_result(result) -> list[list[list[float]]]:
    """Per stage, [t, eps_a, q] at fixed fractions of the stage's duration."""
    out = []
    for s in result.stages:
        # From the state at the stage's start, after any jump.
        sel = result.stage_samples(s.index, from_start=True)
        if not sel.size:
            out.append([])
            continue
        t = result["time"][sel]
        eps = result["axial_strain"][sel]
        q = result["deviatoric_stress"][sel]
        rows = [[float(t[0]), float(eps[0]), float(q[0])]]
        for frac in PINNED_FRACTIONS[1:]:
            tt = s.start_time + frac * (s.end_time - s.start_time)
            rows.append([tt, float(np.interp(tt, t, eps)), float(np.interp(tt, t, q))])
        out.append(rows)
    return out


def pin(fig: Figure, runs: dict[str, Run]) -> dict:
    if fig.key == "fig4":
        m = fig4_map(runs)
        return {"fig4": m.ratio[:, ::20].tolist()}
    return {name: pin_result(r.result) for name, r in runs.items()}


def compare_pinned(current: dict, pinned: dict) -> list[Claim]:
    """One check per protocol: the largest relative change against the pinned values."""
    checks = []
    for name, ref in pinned.items():
        cur = current.get(name)
        if cur is None:
            checks.append(Claim(f"pinned curve {name}", "missing from this run", False, subject=name))
            continue
        a, b = flatten(cur), flatten(ref)
        if a.shape != b.shape:
            checks.append(Claim(f"pinned curve {name}", f"{a.size} values against {b.size} pinned", False, subject=name))
            continue
        scale = np.maximum(np.abs(b), PIN_ATOL_STRAIN / PIN_RTOL)
        moved = float(np.max(np.abs(a - b) / scale)) if a.size else 0.0
        checks.append(Claim(f"pinned curve {name} within {PIN_RTOL:g} relative", f"largest change {moved:.2g}", moved <= PIN_RTOL, subject=name))
    return checks


def flatten(values) -> np.ndarray:
    flat: list[float] = []

    def walk(v):
        if isinstance(v, (list, tuple)):
            for x in v:
                walk(x)
        else:
            flat.append(float(v))

    walk(values)
    return np.array(flat)


def pinned_path(key: str, directory: Path | None = None) -> Path:
    return (directory or shipped_dir("pinned")) / f"{key}.json"


def load_pinned(key: str, directory: Path | None = None) -> dict | None:
    path = pinned_path(key, directory)
    return json.loads(path.read_text()) if path.exists() else None
