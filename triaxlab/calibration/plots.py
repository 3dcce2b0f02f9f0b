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


def plot_posterior(result: FitResult, folder: Path, fmt: str = "png") -> list[Path]:
    """posterior_corner.<fmt> (marginals and pairs of the samples) and one posterior-predictive picture per test."""
    from ..plot import pyplot
    from .report import DISPLAY

    from matplotlib.ticker import ScalarFormatter

    plt = pyplot()
    post = result.posterior
    flat = post.chain[post.burn_in :].reshape(-1, post.chain.shape[2])
    n = flat.shape[1]
    shown = []
    for j, name in enumerate(post.names):
        unit, k = DISPLAY.get(name, ("", 1.0))
        x = flat[:, j]
        # A log axis only where the samples span a decade: over a narrow range its ticks say nothing.
        log = result.parameters[name]["scale"] == "log" and x.min() > 0 and x.max() / x.min() > 10
        shown.append((flat[:, j] * k, f"{name}" + (f" ({unit})" if unit and unit != "1" else ""), log))
    size = 1.9 * n + 0.8
    fig, axes = plt.subplots(n, n, figsize=(size, size), squeeze=False)
    for a in range(n):
        for b in range(n):
            ax = axes[a, b]
            if b > a:
                ax.set_visible(False)
                continue
            xa, xlabel, xlog = shown[b]
            if a == b:
                bins = np.geomspace(xa.min(), xa.max(), 40) if xlog and xa.min() > 0 else 40
                ax.hist(xa, bins=bins, color="C0", histtype="stepfilled", alpha=0.6)
                lo, med, hi = np.percentile(xa, [2.5, 50, 97.5])
                for v, ls in ((lo, ":"), (med, "-"), (hi, ":")):
                    ax.axvline(v, color="k", ls=ls, lw=0.9)
                ax.set_yticks([])
            else:
                ya, _, ylog = shown[a]
                ax.plot(xa, ya, ",", color="C0", alpha=0.3, rasterized=True)
                if ylog:
                    ax.set_yscale("log")
            if xlog:
                ax.set_xscale("log")
            if a == n - 1:
                ax.set_xlabel(xlabel, fontsize=8)
            else:
                ax.set_xticklabels([])
            if b == 0 and a > 0:
                ax.set_ylabel(shown[a][1], fontsize=8)
            ax.tick_params(labelsize=7)
            if not xlog and isinstance(ax.xaxis.get_major_formatter(), ScalarFormatter):
                ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useOffset=False)
    fig.tight_layout()
    fig.suptitle(f"{result.name}: posterior (median and 95 % credible interval dotted)", fontsize=10)
    paths = [_save(fig, folder / f"posterior_corner.{fmt}")]
    for i, test in enumerate(result.spec.tests):
        band = post.predictive[i]
        data = test.data
        for code in (Q, STRAIN):
            sel = band["quantity"] == code
            if not np.any(sel):
                continue
            if code == Q and data.has("axial_strain"):
                x, xlabel, y, k, ylabel = data["axial_strain"] * 100, "axial strain $\\varepsilon_a$ (%)", data["q"], 1e-3, "q (kPa)"
            elif data.has("time"):
                x, xlabel = data["time"] - test.time_offset, "time t (s)"
                y, k, ylabel = (data["q"], 1e-3, "q (kPa)") if code == Q else (data["axial_strain"], 100.0, "axial strain (%)")
            else:
                continue
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            order = np.argsort(x[sel], kind="stable")
            xs = x[sel][order]
            ax.fill_between(xs, band["low"][sel][order] * k, band["high"][sel][order] * k, color="C0", alpha=0.3, label="95 % posterior-predictive band (model)")
            ax.plot(xs, band["median"][sel][order] * k, "-", color="C0", lw=1.2, label="posterior median")
            ax.plot(x[sel], y[sel] * k, "o", ms=2.5, mfc="none", color="k", label="measured")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            ax.set_title(f"{result.name}: test {test.name}, posterior predictive", fontsize=10)
            fig.tight_layout()
            suffix = "" if code == Q else "_strain"
            paths.append(_save(fig, folder / f"posterior_{_safe(test.name)}{suffix}.{fmt}"))
    return paths
