"""Physical values written as numbers (SI) or strings such as "50 kPa" or "0.0625 %/min".

Every value is converted to SI once, at load time, and its dimension is checked
against what the field expects. Dimensions are exponents of (mass, length, time).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .suggest import closest

Dimension = tuple[int, int, int]

DIMENSIONLESS: Dimension = (0, 0, 0)
PRESSURE: Dimension = (1, -1, -2)
TIME: Dimension = (0, 0, 1)
RATE: Dimension = (0, 0, -1)
LENGTH: Dimension = (0, 1, 0)
DENSITY: Dimension = (1, -3, 0)
PRESSURE_RATE: Dimension = (1, -1, -3)
VELOCITY: Dimension = (0, 1, -1)

DIMENSION_NAMES: dict[Dimension, tuple[str, str]] = {
    DIMENSIONLESS: ("a plain number or a percentage", "0.5 %"),
    PRESSURE: ("a pressure", "50 kPa"),
    TIME: ("a time", "300 s"),
    RATE: ("a rate", "0.0625 %/min"),
    LENGTH: ("a length", "0.161 mm"),
    DENSITY: ("a density", "2663 kg/m^3"),
    PRESSURE_RATE: ("a stress rate", "2 kPa/min"),
    VELOCITY: ("a displacement rate", "0.1 mm/min"),
}

# name -> (factor to SI, dimension)
_UNITS: dict[str, tuple[float, Dimension]] = {
    "1": (1.0, DIMENSIONLESS),
    "%": (0.01, DIMENSIONLESS),
    "Pa": (1.0, PRESSURE),
    "kPa": (1e3, PRESSURE),
    "MPa": (1e6, PRESSURE),
    "GPa": (1e9, PRESSURE),
    "bar": (1e5, PRESSURE),
    "atm": (101325.0, PRESSURE),
    "s": (1.0, TIME),
    "ms": (1e-3, TIME),
    "min": (60.0, TIME),
    "h": (3600.0, TIME),
    "d": (86400.0, TIME),
    "day": (86400.0, TIME),
    "m": (1.0, LENGTH),
    "cm": (1e-2, LENGTH),
    "mm": (1e-3, LENGTH),
    "um": (1e-6, LENGTH),
    "µm": (1e-6, LENGTH),
    "kg": (1.0, (1, 0, 0)),
    "g": (1e-3, (1, 0, 0)),
    "t": (1e3, (1, 0, 0)),
    "N": (1.0, (1, 1, -2)),
    "kN": (1e3, (1, 1, -2)),
    "MN": (1e6, (1, 1, -2)),
    # Imperial pressures of US laboratory sheets
    "psi": (6894.757293168, PRESSURE),
    "ksi": (6894757.293168, PRESSURE),
    "psf": (47.88025898, PRESSURE),
    "ksf": (47880.25898, PRESSURE),
    "tsf": (95760.51796, PRESSURE),
    "ft": (0.3048, LENGTH),
    "in": (0.0254, LENGTH),
}
#: spellings written in lab sheets, read as the unit they mean
_ALIASES: dict[str, str] = {
    "percent": "%", "pct": "%",
    "sec": "s", "secs": "s", "second": "s", "seconds": "s",
    "mins": "min", "minute": "min", "minutes": "min",
    "hr": "h", "hrs": "h", "hour": "h", "hours": "h",
    "days": "d",
    "micron": "um", "microns": "um", "μm": "um",
}
#: unambiguous lower-case spellings: 'kpa' is kPa, but 'm' and 'M...' stay case-sensitive
_CASELESS: dict[str, str] = {name.lower(): name for name in ("Pa", "kPa", "MPa", "GPa", "bar", "atm", "psi", "ksi", "psf", "ksf", "tsf", "kN", "MN")}
#: what a bare number of each dimension most likely meant, for the error message
LIKELY_UNIT: dict[Dimension, str] = {
    PRESSURE: "kPa",
    TIME: "s",
    RATE: "%/min",
    LENGTH: "mm",
    DENSITY: "kg/m^3",
    PRESSURE_RATE: "kPa/min",
    VELOCITY: "mm/min",
}
#: the SI spelling of each dimension, for values written back into a protocol
SI_UNIT: dict[Dimension, str] = {PRESSURE: "Pa", TIME: "s", RATE: "1/s", LENGTH: "m", DENSITY: "kg/m^3", PRESSURE_RATE: "Pa/s", VELOCITY: "m/s"}


class SI(float):
    """A number already in SI, from inside triaxlab (a base material's field, a study's value)."""

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_FACTOR = re.compile(r"^([A-Za-zµ%1]+)(?:\^?([-+]?\d+))?$")


class UnitError(ValueError):
    """A value whose unit is unknown or of the wrong dimension; the message says what to write."""


@dataclass(frozen=True)
class Quantity:
    value: float
    dimension: Dimension


def _canonical(token: str) -> str | None:
    if token in _UNITS:
        return token
    if token in _ALIASES:
        return _ALIASES[token]
    lower = token.lower()
    if lower in _ALIASES:
        return _ALIASES[lower]
    return _CASELESS.get(lower)


def _suggest(token: str) -> str:
    names = list(_UNITS) + list(_ALIASES)
    hint = closest(token, names)
    if hint is None:
        lower = {n.lower(): n for n in reversed(names)}
        near = closest(token.lower(), lower)
        hint = lower[near] if near is not None else None
    return f"; did you mean '{hint}'?" if hint else "; known units include kPa, MPa, psi, %, s, min, h, d, mm"


def _parse_unit(text: str) -> tuple[float, Dimension]:
    factor = 1.0
    dims = [0, 0, 0]
    text = text.replace("²", "^2").replace("³", "^3")
    # Units in words may be separated from a '/' by spaces: '0.1 percent / min'.
    parts = re.split(r"(/)", text.replace(" ", "").replace("·", "*"))
    sign = 1
    for part in parts:
        if part == "/":
            sign = -1
            continue
        for token in filter(None, part.split("*")):
            match = _FACTOR.match(token)
            name = _canonical(match.group(1)) if match else None
            if name is None:
                raise UnitError(f"unknown unit '{token}'{_suggest(match.group(1) if match else token)}")
            scale, dim = _UNITS[name]
            power = int(match.group(2)) if match.group(2) else 1
            factor *= scale ** (sign * power)
            for i in range(3):
                dims[i] += sign * power * dim[i]
    return factor, (dims[0], dims[1], dims[2])


def parse_quantity(value: object) -> Quantity:
    """Turn a number (taken as SI) or a string "number unit" into a Quantity."""
    if isinstance(value, bool):
        raise UnitError("expected a number or a 'value unit' string, got a boolean")
    if isinstance(value, (int, float)):
        if not math.isfinite(value):
            raise UnitError(f"expected a finite number, got {value}")
        return Quantity(float(value), DIMENSIONLESS)
    if not isinstance(value, str):
        raise UnitError(f"expected a number or a 'value unit' string, got {type(value).__name__}")
    match = _NUMBER.match(value)
    if not match:
        raise UnitError(f"'{value}' is not a number followed by a unit")
    number = float(match.group(1))
    if not math.isfinite(number):
        raise UnitError(f"'{value}' is not a finite number")
    unit = match.group(2)
    if not unit:
        return Quantity(number, DIMENSIONLESS)
    factor, dims = _parse_unit(unit)
    return Quantity(number * factor, dims)


def to_si(value: object, expected: Dimension) -> float:
    """Convert `value` to SI, checking it has the expected dimension.

    A dimensional value must carry its unit: a bare number is refused (except 0,
    the same in every unit), with the unit it most likely meant in the message.
    """
    if type(value) is SI and math.isfinite(value):  # converted already (a base material's field): nothing to parse
        return float(value)
    quantity = parse_quantity(value)
    if isinstance(value, SI):
        return float(value)
    if isinstance(value, (int, float)):
        if expected != DIMENSIONLESS and quantity.value != 0:
            raise UnitError(f"a bare number has no unit: {bare_number_advice(float(value), expected)} "
                            "(bare numbers are not read as SI, so that 100 never silently means 100 Pa)")
        return quantity.value
    if quantity.dimension != expected:
        name, example = DIMENSION_NAMES.get(expected, ("a value", ""))
        got = DIMENSION_NAMES.get(quantity.dimension, ("a value of another dimension", ""))[0]
        number = _NUMBER.match(str(value))
        close = closest(number.group(2), UNITS_OF.get(expected, ())) if number else None
        hint = f"; did you mean '{number.group(1)} {close}'?" if close else ""
        raise UnitError(f"expected {name} (for example '{example}'), got '{value}', which is {got}{hint}")
    return quantity.value


#: the units a value of each dimension is usually written in: the candidates of a "did you mean"
UNITS_OF: dict[Dimension, tuple[str, ...]] = {
    PRESSURE: ("Pa", "kPa", "MPa", "bar", "psi", "kN/m^2"),
    TIME: ("s", "min", "h", "d"),
    RATE: ("%/min", "%/h", "%/s", "%/d", "1/s", "1/min", "1/h"),
    LENGTH: ("mm", "m", "um", "cm"),
    PRESSURE_RATE: ("kPa/min", "kPa/h", "Pa/s", "kPa/s"),
    VELOCITY: ("mm/min", "mm/h", "mm/s", "m/s"),
}


def bare_number_advice(value: float, expected: Dimension) -> str:
    """What a bare number would mean in each unit it is likely written in, so that following the advice
    cannot silently change the value by orders of magnitude (1e-8 meant as 1/s is not 1e-8 %/min)."""
    if expected == RATE:
        return (f"as '{value:g} 1/s' it is {value * 6000:.3g} %/min; as '{value:g} %/min' it is {value / 6000:.3g} 1/s: "
                "write the unit you mean")
    if expected == TIME:
        return f"write '{value:g} s', '{value:g} min' or '{value:g} h', whichever you mean"
    likely = LIKELY_UNIT.get(expected, "SI units")
    return f"write it with one, e.g. '{value:g} {likely}'"


def with_si_unit(value: float, dimension: Dimension) -> object:
    """A value as a protocol may hold it: a bare number if dimensionless, else 'value SI-unit'."""
    if dimension == DIMENSIONLESS:
        return value
    return f"{value!r} {SI_UNIT[dimension]}"


def pressure_text(pa: float) -> str:
    """A pressure as messages give it: in kPa, to four significant digits."""
    return f"{pa / 1e3:.4g} kPa"


def describe(expected: Dimension) -> str:
    name, example = DIMENSION_NAMES.get(expected, ("a value", ""))
    return f"{name} (for example '{example}')"
