"""Report pictures of a run. matplotlib is imported here only, and only when a picture is asked for.

One figure set per run: q against axial strain with the quasi-static reference,
axial strain and q against time, the signed strain rate against time, and the
creep strain against log time since the step for every creep stage. Stage
boundaries are marked and labelled; axes are in kPa and % (or SI); time axes are
in s, min, h or d to suit the test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .model import GAMMA_PER_AXIAL
from .result import Result

PANELS = ("q_strain", "strain_time", "q_time", "rate_time", "creep")
FORMATS = ("png", "pdf", "svg")


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def styled(style: str | Path | None):
    """A context in which the user's matplotlib style (a file or a style name) applies, and only there."""
    from contextlib import nullcontext

    return pyplot().style.context(str(style)) if style is not None else nullcontext()


def plot_destinations(stem: str | Path, fmt: str = "png") -> list[Path]:
    """The files plot_result may write for a stem (the creep picture only when there are creep stages)."""
    stem = Path(stem)
    return [stem.parent / f"{stem.name}_{panel}.{fmt}" for panel in PANELS]


def time_unit(t_max: float) -> tuple[str, float]:
    """The unit that suits a test's length: (name, seconds per unit)."""
    if t_max <= 300:
        return "s", 1.0
    if t_max <= 5 * 3600:
        return "min", 60.0
    if t_max <= 3 * 86400:
        return "h", 3600.0
    return "d", 86400.0


def units_of(units: str) -> dict[str, tuple[str, float]]:
    if units == "si":
        return {"stress": ("Pa", 1.0), "strain": ("1", 1.0), "rate": ("1/s", 1.0)}
    return {"stress": ("kPa", 1e-3), "strain": ("%", 100.0), "rate": ("%/min", 100.0 * 60.0)}


def title_of(result: Result) -> str:
    """Sand, path, confining stress and the rates of the run, as a report's caption would say."""
    attrs = result.attrs
    path = attrs.get("stress_path", "")
    d = result.data
    sigma3 = (d["mean_effective_stress"] - (d["deviatoric_stress"] / 3.0 if path == "drained" else 0.0)) / 1e3
    shear = [s for s in result.stages if s.kind != "consolidate"]
    at = int(np.argmax(d["stage"] == shear[0].index)) if shear and np.any(d["stage"] == shear[0].index) else 0
    confining = f"σ3 = {sigma3[at]:.4g} kPa" if path == "drained" else f"p' = {sigma3[at]:.4g} kPa"
    if abs(sigma3[at] - sigma3[0]) > 1e-9 * abs(sigma3[0]):
        confining += f" (consolidated from {sigma3[0]:.4g} kPa)"
    strain_rates = _strain_rates(result)
    rate_text = f", εa rates {', '.join(f'{r:.3g}' for r in strain_rates)} %/min" if strain_rates else ""
    return f"{attrs.get('name', '')}: {attrs.get('material', '')}, {path}, {confining}{rate_text}"


def _strain_rates(result: Result) -> list[float]:
    """The prescribed axial strain rates of the strain_rate stages, in %/min, as run."""
    out = []
    for s in result.stages:
        if s.kind != "strain_rate":
            continue
        sel = (result["stage"] == s.index) & (result["time"] > s.start_time)
        if np.any(sel):
            rate = float(result["shear_strain_rate"][sel][0]) / GAMMA_PER_AXIAL * 100 * 60
            if rate not in out:
                out.append(rate)
    return out


def report_figures(result: Result, data=None, units: str = "lab", style: str | Path | None = None) -> dict:
    """panel name -> matplotlib Figure; the creep panel only when the run has creep stages."""
    with styled(style):
        return _report_figures(result, data, units)


def _report_figures(result: Result, data, units: str) -> dict:
    plt = pyplot()
    u = units_of(units)
    d = result.data
    s_unit, s_k = u["stress"]
    e_unit, e_k = u["strain"]
    r_unit, r_k = u["rate"]
    t_name, t_k = time_unit(float(d["time"][-1]) if d["time"].size else 1.0)
    title = title_of(result)
    eps, q, t = d["axial_strain"] * e_k, d["deviatoric_stress"] * s_k, d["time"] / t_k
    figures = {}

    def axes(name: str, xlabel: str, ylabel: str):
        fig, ax = plt.subplots(figsize=(7.5, 5.0))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        figures[name] = fig
        return ax

    # q against axial strain, with the quasi-static reference and the stage starts
    ax = axes("q_strain", f"axial strain εa ({e_unit})", f"deviatoric stress q ({s_unit})")
    ax.plot(eps, q, "k-", lw=1.3, label="q (model)")
    ax.plot(eps, d["quasi_static_stress"] * s_k, "-", color="C2", lw=1.0, label="quasi-static reference q$^s$")
    for s in result.stages[1:]:
        k = int(np.argmax(d["stage"] == s.index))
        ax.plot(eps[k], q[k], "o", ms=4, color="C1")
        ax.annotate(_stage_text(s), (eps[k], q[k]), textcoords="offset points", xytext=(4, -10), fontsize=7, color="C1")
    if data is not None and data.has("q") and data.has("axial_strain"):
        ax.plot(data["axial_strain"] * e_k, data["q"] * s_k, "o", ms=3, mfc="none", color="C3", label=f"measured ({Path(data.file).name})")
    ax.legend(fontsize=8)

    # axial strain and q against time, with the stage boundaries
    for name, y, ylabel, measured in (
        ("strain_time", eps, f"axial strain εa ({e_unit})", "axial_strain"),
        ("q_time", q, f"deviatoric stress q ({s_unit})", "q"),
    ):
        ax = axes(name, f"time t ({t_name})", ylabel)
        ax.plot(t, y, "k-", lw=1.3, label="model")
        if data is not None and data.has("time") and data.has(measured):
            k = e_k if measured == "axial_strain" else s_k
            ax.plot(data["time"] / t_k, data[measured] * k, "o", ms=3, mfc="none", color="C3", label=f"measured ({Path(data.file).name})")
        _mark_stages(ax, result, t_k)
        ax.legend(fontsize=8)

    # the signed strain rate: relaxation (zero) and unloading (negative) stay visible
    ax = axes("rate_time", f"time t ({t_name})", f"axial strain rate dεa/dt ({r_unit})")
    rate = d["shear_strain_rate"] / GAMMA_PER_AXIAL * r_k
    nonzero = np.abs(rate[rate != 0])
    linthresh = float(nonzero.min()) if nonzero.size else 1e-12
    ax.plot(t, rate, "k.", ms=2, label="model")
    ax.set_yscale("symlog", linthresh=max(linthresh, float(nonzero.max()) * 1e-9) if nonzero.size else 1e-12)
    _mark_stages(ax, result, t_k)
    ax.legend(fontsize=8)

    # creep strain against log time since the step, one curve per creep stage
    creeps = [s for s in result.stages if s.kind == "creep" and s.end_time > s.start_time]
    if creeps:
        ax = axes("creep", "time since the stage started (s)", f"creep strain Δεa ({e_unit})")
        for i, s in enumerate(creeps):
            sel = (d["stage"] == s.index) & (d["time"] > s.start_time)
            if not np.any(sel):
                continue
            e0 = float(d["axial_strain"][np.argmax(d["stage"] == s.index)])
            ax.semilogx(d["time"][sel] - s.start_time, (d["axial_strain"][sel] - e0) * e_k, "-", color=f"C{i % 10}",
                        label=f"{_stage_text(s)}: q = {s.q_end * s_k:.4g} {s_unit}")
        ax.legend(fontsize=8)
    return figures


def _stage_text(s) -> str:
    return f"{s.index} {s.kind}" + (f" ({s.label})" if s.label else "")


def _mark_stages(ax, result: Result, t_k: float) -> None:
    """A dotted line at each stage change, labelled with the new stage's kind (and label)."""
    low, top = ax.get_ylim()
    for i, s in enumerate(result.stages[1:]):
        x = s.start_time / t_k
        ax.axvline(x, color="0.55", ls=":", lw=0.8)
        # Three heights in turn, so that labels of stages close in time do not overprint.
        y = top - (i % 3) * 0.28 * (top - low)
        ax.text(x, y, " " + _stage_text(s), rotation=90, va="top", ha="left", fontsize=7, color="0.35")


def plot_result(
    result: Result,
    stem: str | Path,
    data=None,
    overwrite: bool = False,
    fmt: str = "png",
    units: str = "lab",
    style: str | Path | None = None,
) -> list[Path]:
    """Write the report pictures as <stem>_<panel>.<fmt>; return their paths.

    data: measured points (a LabData) drawn over the pictures. units: 'lab' (kPa, %)
    or 'si'. style: a matplotlib style file or name. An existing picture is replaced
    only with overwrite.
    """
    if fmt not in FORMATS:
        from .errors import InputError

        raise InputError(f"the picture format is png, pdf or svg, got {fmt!r}", file="--format")
    stem = Path(stem)
    paths = []
    with styled(style):
        for name, fig in report_figures(result, data, units).items():
            paths.extend(save(fig, stem.parent / f"{stem.name}_{name}", overwrite=overwrite, formats=(fmt,)))
    return paths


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
                fig.savefig(tmp, format=fmt, dpi=150)
    finally:
        pyplot().close(fig)
    return paths
