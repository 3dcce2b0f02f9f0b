"""Report pictures of a run. matplotlib is imported here only, and only when a picture is asked for.

One figure set per run: q against axial strain with the quasi-static reference,
the stress path p'-q with the critical state line q = M p', the stress ratio q/p'
and the mobilised friction angle against axial strain, axial strain and q against
time, the strain rate against time, and the creep strain against log time since
the step for every creep stage (t50 and t90 marked). Stage boundaries are marked
and labelled where they do not crowd each other; axes are in kPa and % (or SI);
time axes are in s, min, h or d to suit the test.

The pictures go into a paper as they are: a style file's size and dpi hold, or
`size` sets the width (85 mm for one journal column, 180 mm for two) with fonts
that stay legible there; PDF and SVG keep their text as text (TrueType fonts, no
paths); the colours are Okabe and Ito's, which colour-blind readers tell apart,
with line styles that separate the curves in greyscale; the title can be left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import GAMMA_PER_AXIAL
from .result import Result

PANELS = ("q_strain", "stress_path", "stress_ratio", "friction_angle", "strain_time", "q_time", "rate_time", "creep")
FORMATS = ("png", "pdf", "svg")
#: Okabe and Ito's colour-blind-safe colours (black first), each with its own line style for greyscale
COLOURS = ("#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442")
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)))
#: the figure's size where neither a style nor `size` gives one (inches)
DEFAULT_SIZE = (7.5, 5.0)
#: journals' column widths, for the size option's help
JOURNAL_WIDTHS = {"one column": "85 mm", "two columns": "180 mm"}
#: stage labels closer than this share of the axis width are left out (the marks stay)
LABEL_SPACING = 0.04


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def styled(style: str | Path | None):
    """A context in which the user's matplotlib style (a file or a style name) applies, and only there,
    over the defaults that journals ask for (editable text in PDF and SVG, colour-blind-safe colours)."""
    from contextlib import ExitStack

    plt = pyplot()
    from cycler import cycler

    stack = ExitStack()
    stack.enter_context(plt.rc_context({
        "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none",
        "axes.prop_cycle": cycler(color=list(COLOURS)) + cycler(linestyle=list(LINESTYLES)),
        "figure.figsize": list(DEFAULT_SIZE), "savefig.dpi": 150,
    }))
    if style is not None:
        stack.enter_context(plt.style.context(str(style)))
    return stack


@dataclass(frozen=True)
class PictureOptions:
    """How the pictures are drawn: format, units, a style file, the width (inches; None: the style's or the
    default size) and whether a title is drawn (papers carry it in the caption)."""

    fmt: str = "png"
    units: str = "lab"
    style: str | Path | None = None
    width: float | None = None
    title: bool = True


def width_from_text(text: str) -> float:
    """A figure width such as '85mm', '85 mm', '8.5 cm' or '3.5 in', in inches."""
    import re

    from .errors import InputError

    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(mm|cm|in)\s*", str(text))
    if not match:
        raise InputError(f"a figure width with its unit (mm, cm or in), e.g. 85mm (one journal column) or 180mm (two); got {text!r}", file="--size")
    inches = float(match.group(1)) / {"mm": 25.4, "cm": 2.54, "in": 1.0}[match.group(2)]
    if not 1.0 <= inches <= 20.0:
        raise InputError(f"a figure width between 25 mm and 500 mm, got {text!r}", file="--size")
    return inches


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


def report_figures(result: Result, data=None, units: str = "lab", style: str | Path | None = None, options: PictureOptions | None = None) -> dict:
    """panel name -> matplotlib Figure; the creep panel only when the run has creep stages."""
    options = options or PictureOptions(units=units, style=style)
    with styled(options.style):
        return _report_figures(result, data, options)


def _report_figures(result: Result, data, options: PictureOptions) -> dict:
    import textwrap

    from .sheet import friction_angle, material_M

    plt = pyplot()
    u = units_of(options.units)
    d = result.data
    s_unit, s_k = u["stress"]
    e_unit, e_k = u["strain"]
    r_unit, r_k = u["rate"]
    t_name, t_k = time_unit(float(d["time"][-1]) if d["time"].size else 1.0)
    eps, q, t, p = d["axial_strain"] * e_k, d["deviatoric_stress"] * s_k, d["time"] / t_k, d["mean_effective_stress"] * s_k
    M = material_M(result)
    size = (options.width, options.width * 2.0 / 3.0) if options.width else tuple(plt.rcParams["figure.figsize"])
    rc = {}
    if options.width:  # legible at a journal's column width: 8 pt at one column, 9 pt at two
        base = 8.0 if options.width < 4.5 else 9.0
        rc = {"font.size": base, "axes.labelsize": base, "axes.titlesize": base, "legend.fontsize": base - 1, "xtick.labelsize": base - 1, "ytick.labelsize": base - 1}
    figures = {}
    with plt.rc_context(rc):
        title = textwrap.fill(title_of(result), width=max(30, int(size[0] * 11))) if options.title else ""

        def axes(name: str, xlabel: str, ylabel: str):
            fig, ax = plt.subplots(figsize=size)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            if title:
                ax.set_title(title, fontsize="small")
            ax.grid(alpha=0.3)
            figures[name] = fig
            return ax

        starts = _stage_starts(result)
        # q against axial strain, with the quasi-static reference and the stage starts
        ax = axes("q_strain", f"axial strain εa ({e_unit})", f"deviatoric stress q ({s_unit})")
        ax.plot(eps, q, color=COLOURS[0], ls=LINESTYLES[0], lw=1.3, label="q (model)")
        ax.plot(eps, d["quasi_static_stress"] * s_k, color=COLOURS[3], ls=LINESTYLES[1], lw=1.0, label="quasi-static reference q$^s$")
        _label_points(ax, result, starts, eps, q)
        if data is not None and data.has("q") and data.has("axial_strain"):
            ax.plot(data["axial_strain"] * e_k, data["q"] * s_k, "o", ms=3, mfc="none", color=COLOURS[2], ls="none", label=f"measured ({Path(data.file).name})")
        ax.legend(fontsize="small")

        # the stress path, with the critical state line q = M p' and each stage's end
        ax = axes("stress_path", f"mean effective stress p' ({s_unit})", f"deviatoric stress q ({s_unit})")
        ax.plot(p, q, color=COLOURS[0], ls=LINESTYLES[0], lw=1.3, label="stress path")
        samples = (result.stage_samples(s.index, from_start=True) for s in result.stages)
        ends = [int(sel[-1]) for sel in samples if sel.size]
        ax.plot(p[ends], q[ends], "s", ms=4, color=COLOURS[2], ls="none", label="stage ends")
        if M is not None:
            top = float(np.max(p)) * 1.05 if p.size else 1.0
            ax.plot([0.0, top], [0.0, M * top], color=COLOURS[1], ls=LINESTYLES[1], lw=1.0, label=f"critical state line q = M p' (M = {M:.4g})")
        ax.set_xlim(left=0.0)
        ax.legend(fontsize="small")

        # the stress ratio and the mobilised friction angle, with M and the angle it implies
        ratio = d["deviatoric_stress"] / d["mean_effective_stress"]
        ax = axes("stress_ratio", f"axial strain εa ({e_unit})", "stress ratio q/p'")
        ax.plot(eps, ratio, color=COLOURS[0], ls=LINESTYLES[0], lw=1.3, label="q/p'")
        if M is not None:
            ax.axhline(M, color=COLOURS[1], ls=LINESTYLES[1], lw=1.0, label=f"M = {M:.4g}")
        ax.legend(fontsize="small")
        ax = axes("friction_angle", f"axial strain εa ({e_unit})", "mobilised friction angle φ' (°)")
        ax.plot(eps, [friction_angle(x) for x in ratio], color=COLOURS[0], ls=LINESTYLES[0], lw=1.3, label="φ'")
        if M is not None:
            ax.axhline(friction_angle(M), color=COLOURS[1], ls=LINESTYLES[1], lw=1.0, label=f"φ' of M = {friction_angle(M):.3g}°")
        ax.legend(fontsize="small")

        # axial strain and q against time, with the stage boundaries
        for name, y, ylabel, measured in (
            ("strain_time", eps, f"axial strain εa ({e_unit})", "axial_strain"),
            ("q_time", q, f"deviatoric stress q ({s_unit})", "q"),
        ):
            ax = axes(name, f"time t ({t_name})", ylabel)
            ax.plot(t, y, color=COLOURS[0], ls=LINESTYLES[0], lw=1.3, label="model")
            if data is not None and data.has("time") and data.has(measured):
                k = e_k if measured == "axial_strain" else s_k
                ax.plot(data["time"] / t_k, data[measured] * k, "o", ms=3, mfc="none", color=COLOURS[2], ls="none", label=f"measured ({Path(data.file).name})")
            _mark_stages(ax, result, t_k)
            ax.legend(fontsize="small")

        # the strain rate's size on a log scale: loading and unloading apart, rest (relaxation) left out
        ax = axes("rate_time", f"time t ({t_name})", f"axial strain rate |dεa/dt| ({r_unit})")
        rate = d["shear_strain_rate"] / GAMMA_PER_AXIAL * r_k
        for sign, label, colour, style in ((1, "loading", COLOURS[0], LINESTYLES[0]), (-1, "unloading", COLOURS[2], LINESTYLES[1])):
            shown = np.where(sign * rate > 0, np.abs(rate), np.nan)
            if np.any(np.isfinite(shown)):
                ax.plot(t, shown, color=colour, ls=style, lw=1.2, label=label)
        if np.any(rate != 0):
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "the strain rate is zero throughout", transform=ax.transAxes, ha="center")
        _mark_stages(ax, result, t_k)
        ax.legend(fontsize="small")

        # creep strain against log time since the step, one curve per creep stage, t50 and t90 marked
        creeps = [s for s in result.stages if s.kind == "creep" and s.end_time > s.start_time]
        if creeps:
            figures_of = {f_s.index: f for f_s, f in zip(result.stages, result.stage_figures())}
            ax = axes("creep", "time since the stage started (s)", f"creep strain Δεa ({e_unit})")
            for i, s in enumerate(creeps):
                sel = (d["stage"] == s.index) & (d["time"] > s.start_time)
                if not np.any(sel):
                    continue
                e0 = float(d["axial_strain"][np.argmax(d["stage"] == s.index)])
                tt, de = d["time"][sel] - s.start_time, (d["axial_strain"][sel] - e0) * e_k
                colour, style = COLOURS[i % len(COLOURS)], LINESTYLES[i % len(LINESTYLES)]
                ax.semilogx(tt, de, color=colour, ls=style, label=f"{_stage_text(s)}: q = {s.q_end * s_k:.4g} {s_unit}")
                for key, marker in (("t50", "o"), ("t90", "^")):
                    tm = figures_of[s.index][key]
                    if np.isfinite(tm) and tm > 0:
                        ax.plot([tm], [np.interp(tm, tt, de)], marker, ms=5, color=colour, ls="none", label=key if i == 0 else None)
            ax.legend(fontsize="small")
        for fig in figures.values():
            fig.tight_layout()
    return figures


def _stage_text(s) -> str:
    return f"{s.index} {s.kind}" + (f" ({s.label})" if s.label else "") + (f", cycle {s.cycle}" if s.cycle else "")


def _stage_starts(result: Result) -> list:
    """The stages whose starts are labelled: all but the first, and of a cyclic stage its first leg a cycle."""
    out, seen = [], set()
    for s in result.stages[1:]:
        if s.cycle:
            key = (s.origin.split(" (")[0], s.cycle)
            if key in seen:
                continue
            seen.add(key)
        out.append(s)
    return out


def _sparse(xs: list[float], span: float) -> list[bool]:
    """Which of the positions xs (in order of the stages) to label: none closer than LABEL_SPACING of the
    span to one labelled already."""
    keep, placed = [], []
    for x in xs:
        ok = all(abs(x - y) >= LABEL_SPACING * span for y in placed)
        keep.append(ok)
        if ok:
            placed.append(x)
    return keep


def _label_points(ax, result: Result, stages: list, x: np.ndarray, y: np.ndarray) -> None:
    """Each stage start marked on the curve, labelled where labels do not crowd each other."""
    at = [int(np.argmax(result.data["stage"] == s.index)) for s in stages]
    span = float(np.ptp(x)) if x.size else 1.0
    for s, k, label in zip(stages, at, _sparse([float(x[k]) for k in at], span or 1.0)):
        ax.plot(x[k], y[k], "o", ms=3, color=COLOURS[2], ls="none")
        if label:
            ax.annotate(_stage_text(s), (x[k], y[k]), textcoords="offset points", xytext=(4, -10), fontsize="x-small", color=COLOURS[2])


def _mark_stages(ax, result: Result, t_k: float) -> None:
    """A dotted line at each stage change, labelled with the new stage's kind (and label) where the labels
    do not crowd each other."""
    low, top = ax.get_ylim()
    stages = _stage_starts(result)
    xs = [s.start_time / t_k for s in stages]
    span = (float(result.data["time"][-1]) / t_k) if result.data["time"].size else 1.0
    for i, (s, x, label) in enumerate(zip(stages, xs, _sparse(xs, span or 1.0))):
        ax.axvline(x, color="0.55", ls=":", lw=0.8)
        if label:
            # Three heights in turn, so that labels of stages close in time do not overprint.
            y = top - (i % 3) * 0.28 * (top - low)
            ax.text(x, y, " " + _stage_text(s), rotation=90, va="top", ha="left", fontsize="x-small", color="0.35")


def plot_result(
    result: Result,
    stem: str | Path,
    data=None,
    overwrite: bool = False,
    fmt: str = "png",
    units: str = "lab",
    style: str | Path | None = None,
    options: PictureOptions | None = None,
) -> list[Path]:
    """Write the report pictures as <stem>_<panel>.<fmt>; return their paths.

    data: measured points (a LabData) drawn over the pictures. units: 'lab' (kPa, %)
    or 'si'. style: a matplotlib style file or name. options (PictureOptions), where
    given, replaces fmt, units and style and adds the width and the title switch. An
    existing picture is replaced only with overwrite.
    """
    options = options or PictureOptions(fmt, units, style)
    if options.fmt not in FORMATS:
        from .errors import InputError

        raise InputError(f"the picture format is png, pdf or svg, got {options.fmt!r}", file="--format")
    stem = Path(stem)
    paths = []
    with styled(options.style):
        for name, fig in report_figures(result, data, options=options).items():
            paths.extend(save(fig, stem.parent / f"{stem.name}_{name}", overwrite=overwrite, formats=(options.fmt,), layout=False))
    return paths


def save(fig, stem: str | Path, pdf: bool = False, *, overwrite: bool = False, formats: tuple[str, ...] | None = None, layout: bool = True) -> list[Path]:
    """Write <stem>.png (and <stem>.pdf, or the given formats) atomically, and close the figure.

    Text stays text in PDF and SVG (TrueType fonts, no paths), as journals ask. The dpi is the style's
    (savefig.dpi) where it sets one, else 150. An existing file is replaced only with overwrite, as for
    every file triaxlab writes.
    """
    from .atomic import atomic_output
    from .result import check_destination

    stem = Path(stem)
    if layout:
        fig.tight_layout()
    formats = formats or (("png", "pdf") if pdf else ("png",))
    paths = [stem.parent / f"{stem.name}.{fmt}" for fmt in formats]
    try:
        for path in paths:
            check_destination(path, overwrite)
        plt = pyplot()
        dpi = plt.rcParams["savefig.dpi"]
        with plt.rc_context({"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none"}):
            for path, fmt in zip(paths, formats):
                with atomic_output(path, overwrite=overwrite) as tmp:
                    fig.savefig(tmp, format=fmt, dpi=dpi if isinstance(dpi, (int, float)) else 150)
    finally:
        pyplot().close(fig)
    return paths
