"""AGS4 export of a run: the data-transfer format of site investigation and laboratory testing.

`triaxlab export RESULT.h5 --ags4` writes an AGS 4.1.1 file with the triaxial
effective-stress groups: TREG (the test, general: type, condition, the friction
angle) and TRET (one row per stage of shear: its cell and consolidation pressures,
strain rate, the deviator stress and axial strain at its peak, q_max/2's strain and
secant modulus), with the groups AGS4 requires around them (PROJ, TRAN, LOCA,
SAMP, ABBR, TYPE, UNIT). A virtual specimen has no borehole: it is location
TRIAXLAB, sample 1 at depth 0. The file passes python-ags4's checker (the
optional extra `triaxlab[ags]`; the writer itself needs nothing beyond the package).
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path
from typing import Any

from .result import Result, check_destination
from .version import VERSION

AGS_EDITION = "4.1.1"
LOCATION = "TRIAXLAB"
#: the stage kinds that are a stage of shear in AGS4's sense (TRET rows)
SHEAR_KINDS = ("strain_rate", "stress_rate", "creep")

_KEYS = [("LOCA_ID", "", "ID"), ("SAMP_TOP", "m", "2DP"), ("SAMP_REF", "", "X"), ("SAMP_TYPE", "", "PA"), ("SAMP_ID", "", "ID"),
         ("SPEC_REF", "", "X"), ("SPEC_DPTH", "m", "2DP")]
TYPES = {
    "ID": "Unique identifier", "X": "Text", "PA": "Text listed in ABBR Group", "DT": "Date time in international format",
    "0DP": "Value; 0 decimal places", "1DP": "Value; 1 decimal place", "2DP": "Value; 2 decimal places", "3DP": "Value; 3 decimal places",
}
UNITS = {"m": "metre", "mm": "millimetre", "kPa": "kilopascal", "%": "percentage", "%/hr": "percentage per hour", "MPa": "megapascal",
         "deg": "degree (angle)", "yyyy-mm-dd": "year month day"}
ABBREVIATIONS = [
    ("SAMP_TYPE", "U", "Undisturbed sample - open drive"),
    ("TREG_TYPE", "CID", "Consolidated isotropically drained"),
    ("TREG_COND", "REMOULDED", "Remoulded"),
]


def write_ags4(result: Result, dest: str | Path, *, overwrite: bool = False, project: str = "triaxlab") -> Path:
    """Write the run as an AGS4 file, atomically; an existing file is replaced only with overwrite."""
    from .atomic import atomic_output

    dest = Path(dest)
    check_destination(dest, overwrite)
    text = ags4_text(result, project=project)
    with atomic_output(dest, overwrite=overwrite) as tmp:
        Path(tmp).write_text(text, encoding="utf-8", newline="")
    return dest


def ags4_text(result: Result, *, project: str = "triaxlab") -> str:
    """The AGS4 file's text (CRLF line ends, every field quoted, as the format requires)."""
    sheet = result.sheet()
    run, stages = sheet["run"], sheet["stages"]
    d = result.data
    name = str(result.attrs.get("name", "run"))
    specimen = _specimen(result)
    key_values = [LOCATION, 0.0, "1", "U", f"{LOCATION}-1", name[:20] or "1", 0.0]
    groups: list[str] = []

    def group(code: str, headings: list[tuple[str, str, str]], rows: list[list[Any]]) -> None:
        lines = [_line("GROUP", [code]), _line("HEADING", [h for h, _, _ in headings]), _line("UNIT", [u for _, u, _ in headings]),
                 _line("TYPE", [t for _, _, t in headings])]
        lines += [_line("DATA", [_cell(v, t) for v, (_, _, t) in zip(row, headings)]) for row in rows]
        groups.append("\r\n".join(lines))

    group("PROJ", [("PROJ_ID", "", "ID"), ("PROJ_NAME", "", "X")], [[project, f"triaxlab virtual triaxial tests: {name}"]])
    group("TRAN", [("TRAN_ISNO", "", "X"), ("TRAN_DATE", "yyyy-mm-dd", "DT"), ("TRAN_PROD", "", "X"), ("TRAN_STAT", "", "X"), ("TRAN_DESC", "", "X"),
                   ("TRAN_AGS", "", "X"), ("TRAN_RECV", "", "X"), ("TRAN_DLIM", "", "X"), ("TRAN_RCON", "", "X")],
          [["1", _dt.date.today().isoformat(), f"triaxlab {VERSION}", "Draft", "Simulated triaxial test (a constitutive model, not a specimen)", AGS_EDITION, "the user of triaxlab", "|", "+"]])
    group("ABBR", [("ABBR_HDNG", "", "X"), ("ABBR_CODE", "", "X"), ("ABBR_DESC", "", "X")], [list(a) for a in ABBREVIATIONS])
    group("TYPE", [("TYPE_TYPE", "", "X"), ("TYPE_DESC", "", "X")], [[k, v] for k, v in TYPES.items()])
    group("UNIT", [("UNIT_UNIT", "", "X"), ("UNIT_DESC", "", "X")], [[k, v] for k, v in UNITS.items()])
    group("LOCA", [("LOCA_ID", "", "ID"), ("LOCA_REM", "", "X")], [[LOCATION, "virtual specimen: no borehole"]])
    group("SAMP", _KEYS[:5], [key_values[:5]])
    law = result.attrs.get("law", "")
    group(
        "TREG",
        _KEYS + [("SPEC_DESC", "", "X"), ("TREG_TYPE", "", "PA"), ("TREG_COND", "", "PA"), ("TREG_PHI", "deg", "1DP"), ("TREG_FCR", "", "X"),
                 ("TREG_REM", "", "X"), ("TREG_METH", "", "X")],
        [key_values + [f"{result.attrs.get('material', '')} sand (model parameters)", "CID", "REMOULDED", run.get("phi_peak", math.nan), "Maximum stress ratio q/p'",
                       _remark(result), f"triaxlab {VERSION}, law {law}"]],
    )
    rows = []
    confining = d["mean_effective_stress"] - d["deviatoric_stress"] / 3.0 if result.attrs.get("stress_path") == "drained" else d["mean_effective_stress"]
    first_shear = True
    for row, s in zip(stages, result.stages):
        if s.kind not in SHEAR_KINDS:
            continue
        sel = result.stage_samples(s.index, from_start=True)
        if not sel.size:
            continue
        cell = float(confining[sel[0]]) / 1e3
        rows.append(key_values + [
            str(s.index), specimen[1], specimen[0], cell, cell, row["axial_strain_rate_end"] * 100 * 3600,
            row["axial_strain_at_q_max"] * 100, row["q_max"] / 1e3,
            f"stage {s.index} {s.kind}" + (f" ({s.label})" if s.label else "") + f": {s.reason}",
            float(d["mean_effective_stress"][sel].max()) / 1e3,
            _half_strain(run) if first_shear else math.nan, run.get("E50", math.nan) / 1e6 if first_shear else math.nan,
        ])
        first_shear = False
    group(
        "TRET",
        _KEYS + [("TRET_TESN", "", "X"), ("TRET_SDIA", "mm", "2DP"), ("TRET_LEN", "mm", "2DP"), ("TRET_CONP", "kPa", "0DP"), ("TRET_CELL", "kPa", "0DP"),
                 ("TRET_STRR", "%/hr", "1DP"), ("TRET_STRN", "%", "1DP"), ("TRET_DEVF", "kPa", "0DP"), ("TRET_REM", "", "X"),
                 ("TRET_MEAN", "kPa", "0DP"), ("TRET_EP50", "%", "2DP"), ("TRET_E50", "MPa", "2DP")],
        rows,
    )
    return "\r\n\r\n".join(groups) + "\r\n"


def _specimen(result: Result) -> tuple[float, float]:
    """(height, diameter) in mm from the resolved protocol, NaN where the protocol gives no specimen."""
    spec = result.resolved_protocol().get("specimen")
    return (float(spec["height"]) * 1e3, float(spec["diameter"]) * 1e3) if spec else (math.nan, math.nan)


def _half_strain(run: dict) -> float:
    """The axial strain (%) at q_max/2: (q_max/2) / E50 from the start of shear."""
    e50 = run.get("E50", math.nan)
    return (run["q_max"] / 2) / e50 * 100 if e50 and math.isfinite(e50) else math.nan


def _remark(result: Result) -> str:
    return f"protocol sha256 {result.attrs.get('protocol_sha256', '')}; {result.status}"


def _cell(value: Any, kind: str) -> str:
    if isinstance(value, float):
        if not math.isfinite(value):
            return ""
        if kind.endswith("DP"):
            return f"{value:.{int(kind[0])}f}"
        return repr(value)
    return str(value)


def _line(tag: str, fields: list[str]) -> str:
    return ",".join('"' + str(x).replace('"', '""') + '"' for x in [tag, *fields])
