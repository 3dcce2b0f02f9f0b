"""Plots of a run. matplotlib is imported here only, and only when a plot is asked for."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .result import Result


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


PANELS = ("q_strain", "strain_time", "rate_time")


def plot_destinations(stem: str | Path) -> list[Path]:
    """The files plot_result writes for a stem."""
    stem = Path(stem)
    return [stem.parent / f"{stem.name}_{panel}.png" for panel in PANELS]


def plot_result(result: Result, stem: str | Path, data=None, overwrite: bool = False) -> list[Path]:
    """Write <stem>_q_strain.png, <stem>_strain_time.png and <stem>_rate_time.png; return their paths.

    data: measured points (a LabData) drawn over the q-strain and strain-time pictures.
    An existing picture is replaced only with overwrite.
    """
    plt = pyplot()
    stem = Path(stem)
    d = result.data
    eps = d["axial_strain"] * 100
    t = d["time"]
    title = str(result.attrs.get("name", ""))
    paths = []

    def panel(xlabel: str, ylabel: str):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        return fig, ax

    fig, ax = panel("axial strain $\\varepsilon_a$ (%)", "deviatoric stress q (kPa)")
    ax.plot(eps, d["deviatoric_stress"] / 1e3, "k-", lw=1.2, label="simulated q")
    ax.plot(eps, d["quasi_static_stress"] / 1e3, "g-", lw=1.0, label="quasi-static reference q$^s$")
    if data is not None and data.has("q"):
        ax.plot(data["axial_strain"] * 100, data["q"] / 1e3, "o", ms=3, mfc="none", color="C3", label=f"measured ({Path(data.file).name})")
    ax.legend()
    paths.append(_save(fig, stem, "q_strain", overwrite))

    fig, ax = panel("time t (s)", "axial strain $\\varepsilon_a$ (%)")
    ax.plot(t, eps, "k-", lw=1.2, label="simulated")
    if data is not None and data.has("time"):
        ax.plot(data["time"], data["axial_strain"] * 100, "o", ms=3, mfc="none", color="C3", label=f"measured ({Path(data.file).name})")
        ax.legend()
    paths.append(_save(fig, stem, "strain_time", overwrite))

    fig, ax = panel("time t (s)", "log$_{10}$ shear strain rate (1/s)")
    rate = np.abs(d["shear_strain_rate"])
    shown = rate > 0
    ax.plot(t[shown], np.log10(rate[shown]), "k.", ms=2)
    ax.axhline(-8, color="0.5", ls="--", lw=0.8, label="quasi-static threshold 1e-8 1/s")
    ax.legend()
    paths.append(_save(fig, stem, "rate_time", overwrite))
    return paths


def _save(fig, stem: Path, suffix: str, overwrite: bool) -> Path:
    return save(fig, stem.parent / f"{stem.name}_{suffix}", overwrite=overwrite)[0]


def save(fig, stem: str | Path, pdf: bool = False, *, overwrite: bool = False, formats: tuple[str, ...] | None = None) -> list[Path]:
    """Write <stem>.png (and <stem>.pdf, or the given formats) atomically, and close the figure.

    An existing file is replaced only with overwrite, as for every file triaxlab writes.
    """
    from .atomic import atomic_output
    from .result import check_destination

    stem = Path(stem)
    fig.tight_layout()
    formats = formats or (("png", "pdf") if pdf else ("png",))
    paths = [stem.parent / f"{stem.name}.{fmt}" for fmt in formats]
    try:
        for path in paths:
            check_destination(path, overwrite)
        for path, fmt in zip(paths, formats):
            with atomic_output(path, overwrite=overwrite) as tmp:
                fig.savefig(tmp, format=fmt, dpi=120)
    finally:
        pyplot().close(fig)
    return paths
