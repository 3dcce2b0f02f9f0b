"""`triaxlab report RESULT.h5`: one multi-page PDF of a run, as a lab's report takes it.

Pages: the run (what ran, its provenance: versions, hashes, overrides, the law), the
material, the stages as run (kinds, labels, how each ended), the test sheet, the
--verify figures where the run computed them, then every report picture.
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
    from matplotlib.backends.backend_pdf import PdfPages

    from .atomic import atomic_output

    dest = Path(dest)
    check_destination(dest, overwrite)
    plt = pyplot()
    with styled(None), atomic_output(dest, overwrite=overwrite) as tmp:
        with PdfPages(tmp, metadata={"Title": f"triaxlab report: {result.attrs.get('name', '')}", "Creator": "triaxlab"}) as pdf:
            for title, lines in _text_pages(result):
                for chunk in _chunks(lines):
                    fig = plt.figure(figsize=PAGE)
                    fig.text(0.07, 0.95, title, fontsize=13, weight="bold", va="top")
                    fig.text(0.07, 0.92, "\n".join(chunk), fontsize=7.5, family="monospace", va="top")
                    pdf.savefig(fig)
                    plt.close(fig)
            for name, fig in report_figures(result, options=PictureOptions()).items():
                fig.set_size_inches(PAGE[0] - 1.0, (PAGE[0] - 1.0) * 2 / 3)
                pdf.savefig(fig)
                plt.close(fig)
    return dest


def report_lines(result: Result) -> dict[str, list[str]]:
    """The report's text, by page title."""
    return dict(_text_pages(result))


def _chunks(lines: list[str]) -> list[list[str]]:
    return [lines[i : i + LINES_PER_PAGE] for i in range(0, max(len(lines), 1), LINES_PER_PAGE)]


def _text_pages(result: Result) -> list[tuple[str, list[str]]]:
    a = result.attrs
    resolved = json.loads(a["protocol_resolved"]) if a.get("protocol_resolved") else {}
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
