"""Physical values written as numbers (SI) or strings such as "50 kPa" or "0.0625 %/min".

Every value is converted to SI once, at load time, and its dimension is checked
against what the field expects. Dimensions are exponents of (mass, length, time).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

Dimension = tuple[int, int, int]

DIMENSIONLESS: Dimension = (0, 0, 0)
PRESSURE: Dimension = (1, -1, -2)
TIME: Dimension = (0, 0, 1)
RATE: Dimension = (0, 0, -1)
LENGTH: Dimension = (0, 1, 0)
DENSITY: Dimension = (1, -3, 0)
PRESSURE_RATE: Dimension = (1, -1, -3)

DIMENSION_NAMES: dict[Dimension, tuple[str, str]] = {
    DIMENSIONLESS: ("a plain number or a percentage", "0.5 %"),
    PRESSURE: ("a pressure", "50 kPa"),
    TIME: ("a time", "300 s"),
    RATE: ("a rate", "0.0625 %/min"),
    LENGTH: ("a length", "0.161 mm"),
    DENSITY: ("a density", "2663 kg/m^3"),
    PRESSURE_RATE: ("a stress rate", "2 kPa/min"),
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
}

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_FACTOR = re.compile(r"^([A-Za-zµ%1]+)(?:\^?([-+]?\d+))?$")


class UnitError(ValueError):
    """A value whose unit is unknown or of the wrong dimension; the message says what to write."""


@dataclass(frozen=True)
class Quantity:
    value: float
    dimension: Dimension


def _parse_unit(text: str) -> tuple[float, Dimension]:
    factor = 1.0
    dims = [0, 0, 0]
    parts = re.split(r"(/)", text.replace(" ", "").replace("·", "*"))
    sign = 1
    for part in parts:
        if part == "/":
            sign = -1
            continue
        for token in filter(None, part.split("*")):
            match = _FACTOR.match(token)
            if not match or match.group(1) not in _UNITS:
                raise UnitError(f"unknown unit '{token}'")
            scale, dim = _UNITS[match.group(1)]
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
    unit = match.group(2)
    if not unit:
        return Quantity(number, DIMENSIONLESS)
    factor, dims = _parse_unit(unit)
    return Quantity(number * factor, dims)


def to_si(value: object, expected: Dimension) -> float:
    """Convert `value` to SI, checking it has the expected dimension.

    A bare number is accepted for any dimension and taken as already in SI.
    """
    quantity = parse_quantity(value)
    if isinstance(value, (int, float)):
        return quantity.value
    if quantity.dimension != expected:
        name, example = DIMENSION_NAMES.get(expected, ("a value", ""))
        got = DIMENSION_NAMES.get(quantity.dimension, ("a value of another dimension", ""))[0]
        raise UnitError(f"expected {name} (for example '{example}'), got '{value}', which is {got}")
    return quantity.value


def describe(expected: Dimension) -> str:
    name, example = DIMENSION_NAMES.get(expected, ("a value", ""))
    return f"{name} (for example '{example}')"
