"""`triaxlab report RESULT.h5 | STUDY_DIR | FIT_DIR`: one multi-page PDF, as a lab's report takes it.

A run's report: the run (what ran, its provenance: versions, hashes, overrides, the
law), the material, the stages as run (kinds, labels, how each ended), the test
sheet, the --verify figures where the run computed them, then every report picture.
A study folder's: the study, one page a case (its inputs and outputs from the
index), and the study's own pictures. A fit folder's: the fitted parameters with
their intervals and what the tests do not determine, then the fit's pictures.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .plot import PictureOptions, pyplot, report_figures, styled
from .result import Result, check_destination
from .sheet import SHEET_RUN, sheet_lines

#: an A4 page, portrait (inches)
PAGE = (8.27, 11.69)
#: lines of text a page holds
LINES_PER_PAGE = 62


def write_report(result: Result, dest: str | Path, *, overwrite: bool = False) -> Path:
    """Write the report of a run to dest (a PDF), atomically; an existing file is replaced only with overwrite."""
    figures = list(report_figures(result, options=PictureOptions()).values())
    return _write_pages(_text_pages(result), figures, Path(dest), overwrite, title=str(result.attrs.get("name", "")))


def report_lines(result: Result) -> dict[str, list[str]]:
    """The report's text, by page title."""
    return dict(_text_pages(result))


def _chunks(lines: list[str]) -> list[list[str]]:
    return [lines[i : i + LINES_PER_PAGE] for i in range(0, max(len(lines), 1), LINES_PER_PAGE)]


def _text_pages(result: Result) -> list[tuple[str, list[str]]]:
    a = result.attrs
    resolved = result.resolved_protocol()
    versions = json.loads(a["versions"]) if a.get("versions") else {}
    run = [
        f"name: {a.get('name', '')}",
        f"description: {a.get('description', '')}",
        f"status: {result.status}" + (f" ({result.stopped_reason})" if result.stopped_reason else ""),
        f"law: {a.get('law', '')} (version {a.get('law_version', '1')})",
        f"stress path: {a.get('stress_path', '')}",
        f"solver: {a.get('solver', '')}",
        f"protocol file: {a.get('protocol_file', '')}",
        f"protocol sha256: {a.get('protocol_sha256', '')}",
        f"material: {a.get('material', '')}; file {a.get('material_file', '')}",
        f"material sha256: {a.get('material_sha256', '')}",
        f"overrides (--set): {', '.join(json.loads(a.get('overrides', '[]'))) or 'none'}",
        f"created: {a.get('created', '')}",
        "versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()),
        "",
        "the protocol as given:",
        *str(a.get("protocol", "")).splitlines(),
    ]
    material = [f"{k:<22} {_value(v)}" for k, v in resolved.get("material", {}).items() if k not in ("warnings",)]
    stages = [f"{'#':>3} {'kind':<12} {'label':<20} {'start':>12} {'end':>12} {'eps_a end':>10} {'q end':>11}  ended by"]
    for s in result.stages:
        stages.append(
            f"{s.index:3d} {s.kind:<12} {(s.label or '')[:20]:<20} {s.start_time:12.5g} {s.end_time:12.5g} "
            f"{s.axial_strain_end * 100:9.4f}% {s.q_end / 1e3:9.4g}kPa  {s.reason}"
        )
        stages.append(f"    from {s.origin}; status {s.status}")
    stages.append("")
    stages.append("times in s; strains in %; q in kPa")
    sheet = sheet_lines(result.sheet()) + ["", "figures:"] + [f"  {name}: {meaning} [{unit}]" for name, (unit, meaning) in SHEET_RUN.items()]
    pages = [("The run", run), ("The material (SI)", material), ("The stages as run", stages), ("The test sheet", sheet)]
    verification = result.verification_summary()
    if verification:
        lines = [
            f"against rtol = {verification['against']['rtol']:.0e}, atol = {verification['against']['atol']:.0e}",
            f"largest eps_a difference: {verification['max_axial_strain_difference'] * 100:.3e} %",
            f"largest q difference: {verification['max_q_difference_Pa'] / 1e3:.3e} kPa ({verification['max_q_relative_difference']:.3e} of the stage's largest q)",
            "",
            "per stage: index, eps_a difference (%), q difference (kPa), relative",
        ] + [f"  {s['index']:3d} {s['max_axial_strain'] * 100:.3e} {s['max_q'] / 1e3:.3e} {s['max_q_relative']:.3e}" for s in verification["stages"]]
        pages.append(("The error estimate (--verify)", lines))
    return pages


def _value(v) -> str:
    if isinstance(v, float):
        return "n/a" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


#: the cases a study's report gives a page each (a larger study's report says how many it left out)
MAX_CASE_PAGES = 500


def write_folder_report(folder: str | Path, dest: str | Path, *, overwrite: bool = False) -> Path:
    """The report of a study folder (index.csv) or a fit folder (fit.json), as one PDF."""
    from .errors import InputError

    folder = Path(folder)
    if (folder / "index.csv").is_file():
        pages, pictures = _study_pages(folder)
    elif (folder / "fit.json").is_file():
        pages, pictures = _fit_pages(folder)
    else:
        raise InputError("holds neither a study's index.csv nor a fit's fit.json; give a result file, a study folder or a fit folder", file=str(folder))
    return _write_pages(pages, pictures, Path(dest), overwrite, title=folder.name)


def _write_pages(pages: list[tuple[str, list[str]]], pictures: list, dest: Path, overwrite: bool, title: str) -> Path:
    """The text pages, then a page per picture (a matplotlib Figure, or a PNG file), as one PDF."""
    from matplotlib.backends.backend_pdf import PdfPages

    from .atomic import atomic_output

    check_destination(dest, overwrite)
    plt = pyplot()
    with styled(None), atomic_output(dest, overwrite=overwrite) as tmp:
        with PdfPages(tmp, metadata={"Title": f"triaxlab report: {title}", "Creator": "triaxlab"}) as pdf:
            for heading, lines in pages:
                for chunk in _chunks(lines):
                    fig = plt.figure(figsize=PAGE)
                    fig.text(0.07, 0.95, heading, fontsize=13, weight="bold", va="top")
                    fig.text(0.07, 0.92, "\n".join(chunk), fontsize=7.5, family="monospace", va="top")
                    pdf.savefig(fig)
                    plt.close(fig)
            for picture in pictures:
                if isinstance(picture, Path):
                    fig = plt.figure(figsize=PAGE)
                    ax = fig.add_axes([0.05, 0.25, 0.9, 0.65])
                    ax.imshow(plt.imread(str(picture)))
                    ax.set_axis_off()
                    fig.text(0.07, 0.95, picture.name, fontsize=10, va="top")
                else:
                    fig = picture
                    fig.set_size_inches(PAGE[0] - 1.0, (PAGE[0] - 1.0) * 2 / 3)
                pdf.savefig(fig)
                plt.close(fig)
    return dest


def _study_pages(folder: Path) -> tuple[list[tuple[str, list[str]]], list[Path]]:
    from .study_plot import read_index

    header, rows = read_index(folder / "index.csv")
    failed = sum(r.get("status") == "failed" for r in rows)
    pages = [("The study", [f"folder: {folder}", f"cases: {len(rows)} ({failed} failed)", "columns:", *(f"  {c}" for c in header)])]
    for row in rows[:MAX_CASE_PAGES]:
        pages.append((f"Case {row.get('case', '')}", [f"{k:<32} {v}" for k, v in row.items()]))
    if len(rows) > MAX_CASE_PAGES:
        pages.append(("Cases left out", [f"{len(rows) - MAX_CASE_PAGES} more cases: see index.csv"]))
    return pages, sorted(folder.glob("*.png"))


def _fit_pages(folder: Path) -> tuple[list[tuple[str, list[str]]], list[Path]]:
    report = json.loads((folder / "fit.json").read_text(encoding="utf-8"))
    lines = [f"fit: {report.get('name', folder.name)}", ""]
    for name, p in (report.get("parameters") or {}).items():
        ci = p.get("ci95") or [None, None]
        shown = "NOT DETERMINED" if p.get("determined") is False else f"95 % interval [{_value(ci[0])}, {_value(ci[1])}]"
        lines.append(f"{name:<16} {_value(p.get('value'))} {p.get('unit', '')}  {shown}")
    notes = report.get("identifiability") or []
    if notes:
        lines += ["", "what the tests determine:"] + [f"  {n}" for n in notes]
    rest = {k: v for k, v in report.items() if k not in ("parameters", "identifiability", "correlation", "predictions")}
    lines += ["", "the fit (fit.json):"] + [f"  {k}: {json.dumps(v)[:200]}" for k, v in rest.items()]
    return [("The fit", lines)], sorted(folder.glob("*.png"))
