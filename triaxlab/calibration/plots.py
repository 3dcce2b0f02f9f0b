"""Pictures of a fit: measured against fitted with residuals underneath, one per test; the parameter correlations."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from .forward import Q, STRAIN
from .report import FitResult


def plot_fit(result: FitResult, folder: Path, fmt: str = "png") -> list[Path]:
    """Write <test>.<fmt> for every test and correlation.<fmt> into folder; return the paths."""
    from ..api import run
    from ..plot import pyplot, time_unit

    plt = pyplot()
    paths = []
    for i, test in enumerate(result.spec.tests):
        pred = result.predictions[i]
        data = test.data
        curve = run(replace(test.protocol, material=_test_material(result, i)))
        codes = [c for c in (Q, STRAIN) if np.any(pred.compared & (pred.quantity == c))]
        fig, axes = plt.subplots(2, len(codes), figsize=(6.4 * len(codes), 6.4), squeeze=False, sharex="col",
                                 gridspec_kw={"height_ratios": [3, 1]})
        for col, code in enumerate(codes):
            top, bottom = axes[0, col], axes[1, col]
            sel = pred.compared & (pred.quantity == code)
            scale = 1.0
            if code == Q:
                x = data["axial_strain"] * 100
                xm = curve["axial_strain"] * 100
                y, ym, k, ylabel = data["q"], curve["deviatoric_stress"], 1e-3, "deviatoric stress q (kPa)"
                xlabel = "axial strain $\\varepsilon_a$ (%)"
            else:
                tunit, scale = time_unit(float(np.max(curve["time"])))
                x = (data["time"] - test.time_offset) / scale
                xm = curve["time"] / scale
                y, ym, k, ylabel = data["axial_strain"], curve["axial_strain"], 100.0, "axial strain $\\varepsilon_a$ (%)"
                xlabel = f"time t ({tunit})"
            top.plot(xm, ym * k, "-", color="C0", lw=1.4, label="fitted model")
            top.plot(x[sel], y[sel] * k, "o", ms=3, mfc="none", color="k", label="measured (compared)")
            outside = _outside_window(test, code, scale if code == STRAIN else 1.0)
            if outside is not None:
                top.plot(outside[0], outside[1] * k, "o", ms=2.5, color="0.65", label="measured, outside the window")
            figs = result.tests[i].quantities.get("q" if code == Q else "axial_strain")
            if figs:
                top.set_title(f"RMS {figs['rms']:.3g} {figs['unit']}, R$^2$ = {figs['r2']:.4f}", fontsize=10)
            top.set_ylabel(ylabel)
            top.grid(alpha=0.3)
            top.legend(fontsize=8)
            resid = (pred.value - (data["q"] if code == Q else data["axial_strain"])) * k
            bottom.axhline(0.0, color="0.5", lw=0.8)
            bottom.plot(x[sel], resid[sel], ".", ms=3, color="C3")
            bottom.set_ylabel("model - measured\n(" + ("kPa" if code == Q else "%") + ")")
            bottom.set_xlabel(xlabel)
            bottom.grid(alpha=0.3)
        confining = "$\\sigma_3$" if test.protocol.path == "drained" else "p'"
        fig.suptitle(f"{result.name}: test {test.name} ({test.protocol.path}, {confining} = {test.protocol.confining / 1e3:.4g} kPa)")
        paths.append(_save(fig, folder / f"{_safe(test.name)}.{fmt}"))
    paths.append(plot_correlation(result, folder / f"correlation.{fmt}"))
    return paths


def plot_correlation(result: FitResult, path: Path) -> Path:
    from ..plot import pyplot

    plt = pyplot()
    names = list(result.parameters)
    n = len(names)
    fig, ax = plt.subplots(figsize=(1.2 * n + 2.4, 1.0 * n + 1.8))
    im = ax.imshow(result.correlation, vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(n), names)
    ax.set_yticks(range(n), names)
    for a in range(n):
        for b in range(n):
            r = result.correlation[a, b]
            text = f"{r:+.2f}" if np.isfinite(r) else "n.d."  # a parameter the tests do not determine
            ax.text(b, a, text, ha="center", va="center", color="white" if np.isfinite(r) and abs(r) > 0.6 else "black", fontsize=9)
    fig.colorbar(im, ax=ax, label="correlation")
    # Two lines, so that the title fits over a small matrix; n.d.: not determined by the tests.
    ax.set_title(f"{result.name}\nparameter correlations at the optimum", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _outside_window(test, code, scale: float):
    """(x, y) of the rows the window left out, in the picture's x units; None when there are none."""
    full = test.all_data
    if full is None or not test.window:
        return None
    keep = np.ones(full.size, dtype=bool)
    for key, low, high in test.window:
        keep &= (full[key] >= low) & (full[key] <= high)
    if keep.all():
        return None
    if code == Q:
        return full["axial_strain"][~keep] * 100, full["q"][~keep]
    if not full.has("time"):
        return None
    return (full["time"][~keep] - test.time_offset) / scale, full["axial_strain"][~keep]


def _test_material(result: FitResult, i: int):
    return result.spec.tests[i].protocol.material.with_values(**result.values)


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def _save(fig, path: Path) -> Path:
    from ..plot import save

    fmt = path.suffix[1:]
    return save(fig, path.with_suffix(""), formats=(fmt,), overwrite=True)[0]
