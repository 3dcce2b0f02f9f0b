"""Laboratory data in: CSV files of a triaxial test, with the unit of every column.

A file has `#` comment lines, optionally a metadata block (as lab-software
exports have), one header row naming the columns with their units in brackets
or parentheses (`q [kPa]`, `Axial Strain (%)`), then one row per reading.
Units come from the header or from the column map, never from a guess.
"""

from __future__ import annotations

import array
import csv
import io
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from . import units
from .errors import InputError
from .suggest import did_you_mean

#: quantity -> (dimension, header names recognised without a column map, lower case, units stripped)
QUANTITIES: dict[str, tuple[units.Dimension, tuple[str, ...]]] = {
    "time": (units.TIME, ("time", "t", "time since start of test", "elapsed time", "test time")),
    "axial_strain": (units.DIMENSIONLESS, ("axial strain", "axial_strain", "eps_a", "epsilon_a", "ea", "εa", "ε_a")),
    "q": (units.PRESSURE, ("q", "deviator stress", "deviatoric stress", "deviatoric_stress", "deviator")),
    "cell_pressure": (
        units.PRESSURE,
        ("radial pressure", "cell pressure", "cell_pressure", "sigma3", "σ3", "radial stress", "effective radial stress"),
    ),
    # The logger's stage counter: a plain number, read to check the data against its protocol's stages.
    "stage": (units.DIMENSIONLESS, ("stage number", "stage", "stage no", "stage no.")),
}
#: quantities that are plain counts: their header needs no unit
UNITLESS = ("stage",)
#: the spellings a column map may use for each quantity
QUANTITY_ALIASES = {"deviatoric_stress": "q", "deviator_stress": "q", "radial_pressure": "cell_pressure", "sigma3": "cell_pressure"}
#: units written in lab sheets that mean "a plain fraction"
_FRACTION_UNITS = {"-", "1", ""}
_BRACKETS = re.compile(r"[\[(]([^\])]*)[\])]")
MAX_BYTES = 256 * 2**20
#: rows looked at together when looking for the header (metadata blocks are shorter)
HEADER_WINDOW = 200


@dataclass(frozen=True)
class ColumnSyntax:
    """How the user names a column where the file's header alone does not say: the advice of a message."""

    name: Callable[[str, str], str]  # (quantity, header) -> how to say "this header is this quantity"
    unit: Callable[[str, str, str], str] | None  # (quantity, header, unit) -> how to give a unit; None: only in the header


#: a fit file's `columns:` map
FIT_FILE_COLUMNS = ColumnSyntax(
    name=lambda q, h: f"name it in the test's column map, e.g. columns: {{{q}: '{h}'}}",
    unit=lambda q, h, u: f"or give it in the column map: {{{q}: {{column: '{h}', unit: {u}}}}}",
)
#: the command line's --column QUANTITY=HEADER
OPTION_COLUMNS = ColumnSyntax(name=lambda q, h: f"name it with --column {q}='{h}'", unit=None)


@dataclass(frozen=True)
class Column:
    """Where one quantity is read from: the header text, and its unit (from the header or the map)."""

    header: str
    unit: str | None = None


@dataclass
class LabData:
    """One test's readings in SI, with the file line of every row for messages."""

    file: str
    columns: dict[str, str]  # quantity -> header it came from
    values: dict[str, np.ndarray]  # quantity -> SI values
    lines: np.ndarray  # 1-based file line of each row
    skipped: list[int] = field(default_factory=list)  # lines skipped for an empty or NaN value
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(self.lines.size)

    def has(self, quantity: str) -> bool:
        return quantity in self.values

    def __getitem__(self, quantity: str) -> np.ndarray:
        return self.values[quantity]

    def select(self, mask: np.ndarray) -> "LabData":
        """The rows where mask holds."""
        return LabData(self.file, self.columns, {k: v[mask] for k, v in self.values.items()}, self.lines[mask], self.skipped, self.metadata)

    def notes(self) -> list[str]:
        if not self.skipped:
            return []
        shown = ", ".join(str(n) for n in self.skipped[:5]) + (", ..." if len(self.skipped) > 5 else "")
        return [f"{self.file}: skipped {len(self.skipped)} row(s) with an empty or NaN value (line {shown})"]


def split_header(text: str) -> tuple[str, str | None]:
    """'Axial Strain (%)' -> ('axial strain', '%'); the first bracketed group that is a unit wins."""
    unit = None
    for match in _BRACKETS.finditer(text):
        candidate = match.group(1).strip()
        if _unit_factor(candidate) is not None:
            unit = candidate
            name = text[: match.start()]
            break
    else:
        name = _BRACKETS.sub("", text)
    return " ".join(name.strip().lower().split()), unit


def _unit_factor(unit: str) -> tuple[float, units.Dimension] | None:
    if unit.strip() in _FRACTION_UNITS:
        return 1.0, units.DIMENSIONLESS
    try:
        q = units.parse_quantity(f"1 {unit}")
    except units.UnitError:
        return None
    return q.value, q.dimension


def parse_columns(raw: Any, where: str) -> dict[str, Column]:
    """A column map: quantity -> header text, or quantity -> {column: header, unit: unit}."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise InputError("expected a mapping of quantity to column header, e.g. {q: 'q [kPa]'}", file=where)
    out: dict[str, Column] = {}
    for key, value in raw.items():
        quantity = QUANTITY_ALIASES.get(key, key)
        if quantity not in QUANTITIES:
            tail = did_you_mean(key, list(QUANTITIES) + list(QUANTITY_ALIASES), f"; known quantities: {', '.join(QUANTITIES)}")
            raise InputError(f"unknown quantity '{key}'{tail}", file=where, path=("columns", key))
        if isinstance(value, str):
            out[quantity] = Column(value)
        elif isinstance(value, dict) and "column" in value and set(value) <= {"column", "unit"}:
            unit = value.get("unit")
            if unit is not None and _unit_factor(str(unit)) is None:
                raise InputError(f"unknown unit '{unit}'", file=where, path=("columns", key, "unit"))
            out[quantity] = Column(str(value["column"]), None if unit is None else str(unit))
        else:
            raise InputError(
                "expected the column header as text, or {column: HEADER, unit: UNIT}", file=where, path=("columns", key)
            )
    return out


def read_lab_data(
    path: str | Path,
    columns: dict[str, Column] | None = None,
    *,
    required: tuple[str, ...] = ("axial_strain", "q"),
    syntax: ColumnSyntax = FIT_FILE_COLUMNS,
) -> LabData:
    """Read a lab CSV into SI arrays; InputError names the file, the line and the column of any problem.

    Parameters
    ----------
    path: the CSV file: metadata lines (optional), one header row naming each column with its unit, numeric rows.
    columns: which column is which quantity, where the header alone does not say (e.g. {"axial_strain": Column("Ax. strain [%]")}).
    required: the quantities the file must have.
    syntax: how the user names columns (a fit file's map, or --column): what the messages advise.
    """
    path = Path(path)
    shown = str(path)
    text = _read_text(path, shown)
    stream = _rows(text, shown)
    # Rows are read until the header and the row after it are found; the data rows then stream on.
    rows: list[tuple[int, list[str]]] = []
    header_at = None
    for row in stream:
        rows.append(row)
        header_at = _find_header(rows[-HEADER_WINDOW:])
        if header_at is not None:
            header_at += max(0, len(rows) - HEADER_WINDOW)
            break
    if header_at is None:
        raise InputError(
            "no header row followed by numeric rows found; the file needs one header row naming the columns "
            "with units, e.g. 'Axial Strain (%),q [kPa]'",
            file=shown,
        )
    metadata = _metadata(rows[:header_at])
    header_line, header = rows[header_at]
    data_rows = itertools.chain(rows[header_at + 1 :], stream)
    picked = _pick_columns(header, columns or {}, required, shown, header_line, syntax)

    # European exports: fields separated by ';' and decimal commas ("0,25").
    first = list(itertools.islice(data_rows, 20))
    data_rows = itertools.chain(first, data_rows)
    decimal_comma = _delimiter(text) == ";" and any("," in f for _, row in first for f in row)
    # Typed arrays, not lists of Python floats: a reading costs its 8 bytes, not a boxed number and a pointer.
    values: dict[str, array.array] = {q: array.array("d") for q in picked}
    lines = array.array("q")
    skipped: list[int] = []
    for line, fields_ in data_rows:
        if len(fields_) < len(header):
            if all(not f.strip() for f in fields_):
                continue
        row: dict[str, float] = {}
        missing = False
        for quantity, (index, factor) in picked.items():
            cell = fields_[index].strip() if index < len(fields_) else ""
            if cell == "" or cell.lower() in ("nan", "na", "n/a"):
                missing = True
                continue
            try:
                number = float(cell.replace(",", ".") if decimal_comma else cell)
            except ValueError:
                raise InputError(
                    f"'{cell}' is not a number (column '{header[index].strip()}'); fix or remove the row",
                    file=shown,
                    line=line,
                ) from None
            if not math.isfinite(number):
                raise InputError(f"'{cell}' is not a finite number (column '{header[index].strip()}')", file=shown, line=line)
            row[quantity] = number * factor
        if missing:
            skipped.append(line)
            continue
        for quantity, number in row.items():
            values[quantity].append(number)
        lines.append(line)
    if not lines:
        raise InputError("has a header but no complete data rows", file=shown, line=header_line)
    arrays = {q: np.frombuffer(v, dtype=float).copy() for q, v in values.items()}
    lines_arr = np.frombuffer(lines, dtype=np.int64).copy()
    if "time" in arrays:
        back = np.nonzero(np.diff(arrays["time"]) < 0)[0]
        if back.size:
            k = int(back[0]) + 1
            raise InputError(
                f"time goes backwards ({arrays['time'][k - 1]:g} s to {arrays['time'][k]:g} s); "
                "the rows must be in the order they were logged",
                file=shown,
                line=int(lines_arr[k]),
            )
    return LabData(shown, {q: header[i].strip() for q, (i, _) in picked.items()}, arrays, lines_arr, skipped, metadata)


def _read_text(path: Path, shown: str) -> str:
    if not path.exists():
        raise InputError("data file not found; check the path", file=shown)
    if not path.is_file():
        raise InputError("is not a regular file; give a CSV file", file=shown)
    if path.stat().st_size > MAX_BYTES:
        raise InputError(f"is larger than {MAX_BYTES // 2**20} MiB; thin the data before fitting", file=shown)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot be read ({exc.strerror or exc}); check its permissions", file=shown) from None
    if b"\x00" in raw:
        raise InputError("is a binary file, not a CSV text file", file=shown)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        # Lab-software exports are often latin-1 (degree signs, micro signs).
        return raw.decode("latin-1")


def _delimiter(text: str) -> str:
    """The field separator: the most frequent of ',', ';' and tab in the last line before the data (the header)."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    sample = lines[min(len(lines) - 1, _header_guess(lines))] if lines else ""
    return max((",", ";", "\t"), key=sample.count) if sample else ","


def _header_guess(lines: list[str]) -> int:
    for i, ln in enumerate(lines[:-1]):
        nxt = lines[i + 1]
        if any(ch.isdigit() for ch in nxt) and sum(ch.isalpha() for ch in ln) > sum(ch.isalpha() for ch in nxt):
            return i
    return 0


def _rows(text: str, shown: str = "<data>") -> Iterator[tuple[int, list[str]]]:
    """The file's rows that hold something, with their line numbers, one at a time: a file of millions of
    readings is never held as lists of fields (its numbers are what is kept)."""
    delimiter = _delimiter(text)
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    while True:
        try:
            fields_ = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            # A field past the reader's limit (131,072 characters), a stray NUL: the file's fault, named by its line.
            raise InputError(f"cannot be read as CSV ({exc}); a lab export has short numeric fields: check the file", file=shown, line=reader.line_num) from None
        if not fields_ or fields_[0].lstrip().startswith("#") or not any(f.strip() for f in fields_):
            continue
        yield reader.line_num, fields_


def _is_number(text: str) -> bool:
    try:
        float(text.replace(",", "."))  # a decimal comma counts as a number here
        return True
    except ValueError:
        return False


def _find_header(rows: list[tuple[int, list[str]]]) -> int | None:
    """The first row of two or more fields followed by a row of as many fields, mostly numbers."""
    for i in range(len(rows) - 1):
        head = rows[i][1]
        nxt = rows[i + 1][1]
        if len(head) < 2 or len(nxt) != len(head):
            continue
        if sum(_is_number(f) for f in head) > len(head) // 2:
            continue
        if sum(_is_number(f) for f in nxt) > len(nxt) // 2:
            return i
    return None


def _metadata(rows: list[tuple[int, list[str]]]) -> dict[str, str]:
    out = {}
    for _, fields_ in rows:
        if len(fields_) >= 2 and fields_[0].strip():
            out[fields_[0].strip().rstrip(":")] = fields_[1].strip()
    return out


def _pick_columns(
    header: list[str], columns: dict[str, Column], required: tuple[str, ...], shown: str, line: int, syntax: ColumnSyntax
) -> dict[str, tuple[int, float]]:
    """quantity -> (column index, factor to SI), for every quantity found."""
    parsed = [split_header(h) for h in header]
    exact = {h.strip(): i for i, h in enumerate(header)}
    picked: dict[str, tuple[int, float]] = {}
    for quantity, (dim, names) in QUANTITIES.items():
        if quantity in columns:
            col = columns[quantity]
            if col.header.strip() in exact:
                index = exact[col.header.strip()]
            else:
                by_name = [i for i, (name, _) in enumerate(parsed) if name == split_header(col.header)[0]]
                if not by_name:
                    names = [h.strip() for h in header]
                    tail = did_you_mean(col.header, names, f"; the columns are: {', '.join(names)}")
                    raise InputError(f"no column '{col.header}' for {quantity}{tail}", file=shown, line=line)
                index = by_name[0]
            unit = col.unit if col.unit is not None else parsed[index][1]
        else:
            found = [i for i, (name, _) in enumerate(parsed) if name in names]
            if not found:
                continue
            index = found[0]
            unit = parsed[index][1]
        if unit is None and quantity in UNITLESS:
            unit = "1"
        if unit is None:
            bracketed = _BRACKETS.findall(header[index])
            if bracketed:
                raise InputError(
                    f"column '{header[index].strip()}' ({quantity}): '{bracketed[0]}' is not a unit triaxlab knows; "
                    f"write it as e.g. '{_example_unit(dim)}'" + (", or give the unit in the column map" if syntax.unit else " in the header"),
                    file=shown,
                    line=line,
                )
            head = header[index].strip()
            tail = f", {syntax.unit(quantity, head, _example_unit(dim))}" if syntax.unit else ""
            raise InputError(
                f"column '{head}' ({quantity}) has no unit; write it in the header, e.g. '{head} [{_example_unit(dim)}]'{tail}",
                file=shown,
                line=line,
            )
        factor_dim = _unit_factor(unit)
        if factor_dim is None or factor_dim[1] != dim:
            got = "an unknown unit" if factor_dim is None else units.DIMENSION_NAMES.get(factor_dim[1], ("another dimension",))[0]
            raise InputError(
                f"column '{header[index].strip()}' is read as {quantity}, which needs {units.describe(dim)}, "
                f"but its unit '{unit}' is {got}",
                file=shown,
                line=line,
            )
        picked[quantity] = (index, factor_dim[0])
    missing = [q for q in required if q not in picked]
    if missing:
        names = ", ".join(h.strip() for h in header)
        raise InputError(
            f"no column for {', '.join(missing)} (the columns are: {names}); {syntax.name(missing[0], '<header>')}",
            file=shown,
            line=line,
        )
    return picked


def _example_unit(dim: units.Dimension) -> str:
    return {units.TIME: "s", units.PRESSURE: "kPa", units.DIMENSIONLESS: "%"}.get(dim, "SI")
