"""What each column of a study's index holds: one declared quantity, converted only by it.

A varied input keeps the quantity its values were written in (a displacement rate
in mm/min stays a velocity, never an axial strain rate); an output's quantity is
fixed by its name. The sweep records each column's quantity and SI unit in
index.h5; pictures and exports read them from there, and label and convert by them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from . import units


@dataclass(frozen=True)
class Quantity:
    name: str  # what it is, as an axis names it
    si: str  # the unit the index holds it in
    lab: str  # the unit it is shown in (lab units)
    factor: float  # from SI to lab units


QUANTITIES: dict[str, Quantity] = {
    q.name: q
    for q in (
        Quantity("pressure", "Pa", "kPa", 1e-3),
        Quantity("strain", "1", "%", 100.0),
        Quantity("axial strain rate", "1/s", "%/min", 6000.0),
        Quantity("shear strain rate", "1/s", "1/s", 1.0),
        Quantity("time", "s", "s", 1.0),
        Quantity("ratio", "1", "%", 100.0),
        Quantity("velocity", "m/s", "mm/min", 6e4),
        Quantity("length", "m", "mm", 1e3),
        Quantity("density", "kg/m^3", "kg/m^3", 1.0),
        Quantity("pressure rate", "Pa/s", "kPa/min", 0.06),
        Quantity("number", "1", "1", 1.0),
        Quantity("text", "", "", 1.0),
    )
}

#: an output column's quantity, by the name it has without its stage number
OUTPUT_QUANTITY = {
    "axial_strain_end": "strain", "axial_strain_start": "strain", "delta_axial_strain": "strain",
    "q_start": "pressure", "q_end": "pressure",
    "axial_strain_rate_end": "axial strain rate", "shear_strain_rate_end": "shear strain rate",
    "t50": "time", "t90": "time", "time_to_quasi_static": "time",
    "q_jump": "ratio", "peak_viscous_share": "ratio",
    "label": "text", "case": "number", "id": "text", "status": "text", "message": "text", "file": "text",
}
_BY_DIMENSION = {
    units.PRESSURE: "pressure", units.RATE: "axial strain rate", units.TIME: "time", units.LENGTH: "length",
    units.DENSITY: "density", units.VELOCITY: "velocity", units.PRESSURE_RATE: "pressure rate",
}
#: dimensionless inputs that are strains (shown in %): the rest are plain numbers
_STRAIN_FIELDS = ("axial_strain", "gamma_r1", "gamma_r2", "relative_density")


def output_quantity(column: str) -> str | None:
    stem = re.fullmatch(r"(.*?)(?:_\d+)?", column).group(1)
    return OUTPUT_QUANTITY.get(column) or OUTPUT_QUANTITY.get(stem)


def input_quantity(column: str, dimension) -> str:
    """The quantity of a varied input from the dimension of the values the study gives it."""
    if dimension is None:
        return "text"
    if dimension == units.DIMENSIONLESS:
        last = re.split(r"[.\]]", column)[-1]
        return "strain" if last in _STRAIN_FIELDS else "number"
    return _BY_DIMENSION.get(dimension, "number")


def declared(index: Path) -> dict[str, str]:
    """The quantity of every column, as the sweep recorded it in index.h5 beside the index (empty without one)."""
    path = Path(index).with_name("index.h5")
    if not path.is_file():
        return {}
    import h5py

    out = {}
    try:
        with h5py.File(path, "r") as f:
            for name in f:
                q = f[name].attrs.get("quantity")
                if q is not None:
                    out[name] = q.decode() if isinstance(q, bytes) else str(q)
    except OSError:
        return {}
    return out


def quantity_of(column: str, known: dict[str, str]) -> Quantity:
    """A column's quantity: as recorded, else fixed by its name (outputs), else a plain number."""
    name = known.get(column) or output_quantity(column) or "number"
    return QUANTITIES.get(name, QUANTITIES["number"])
