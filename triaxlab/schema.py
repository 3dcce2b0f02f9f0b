"""Checks shared by every part of a protocol: keys, quantities with units, physical ranges."""

from __future__ import annotations

import re
from typing import Any

from . import units
from .errors import InputError
from .yamlsource import Document
from .suggest import did_you_mean

#: the physical range of values, checked before any work: outside, a run means nothing or never ends
RANGES = {
    "strain_rate_below": (1e-20, 1e3, "1/s"),
    "strain_rate_above": (1e-20, 1e3, "1/s"),
    "time": (1e-9, 1e15, "s"),
    "duration": (1e-9, 1e15, "s"),
    "q": (0.0, 1e10, "Pa"),
    "p": (0.0, 1e10, "Pa"),
    "dq": (0.0, 1e10, "Pa"),
    "confining": (1e-6, 1e10, "Pa"),
    "strain_rate": (1e-20, 1e3, "1/s"),
    "stress_rate": (1e-20, 1e12, "Pa/s"),
}


#: a key that is the digits after a decimal comma, with a unit: `0,1 %/min` read as `0` and a key `1 %/min`
_DECIMAL_COMMA = re.compile(r"^\s*\d+\s*[^\s\d].*$")


def check_keys(doc: Document, mapping: dict, allowed, path: tuple, required=()) -> None:
    """Unknown keys refused with the nearest allowed one suggested; required keys present."""
    for key in mapping:
        if key not in allowed:
            tail = did_you_mean(str(key), allowed, f"; allowed: {', '.join(allowed)}")
            if _DECIMAL_COMMA.match(str(key)):
                # `{rate: 0,1 %/min}`: the comma ended the value and began a key.
                tail = f"; a decimal comma? Inside {{...}} a comma separates entries: write the number with a decimal point ('0.5 %/min', not '0,5 %/min')"
            raise doc.error(f"unknown key '{key}'{tail}", path + (key,))
    for key in required:
        if key not in mapping:
            raise doc.error(f"missing required key '{key}'", path)


def describe_value(value: Any) -> str:
    """A value as an error message names it: 'a mapping', "the text 'x'", 'int 3'."""
    if value is None:
        return "nothing"
    return {dict: "a mapping", list: "a list", str: f"the text {value!r}", bool: "a boolean"}.get(
        type(value), f"{type(value).__name__} {value!r}"
    )


class Checker:
    """Validates the parts of one document, each error naming the file, the line and the field."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.specimen_height: float | None = None  # m, for rates given as a displacement rate

    def error(self, message: str, path: tuple) -> InputError:
        return self.doc.error(message, path)

    def mapping(self, value: Any, path: tuple, what: str) -> dict:
        if not isinstance(value, dict):
            raise self.error(f"expected a mapping ({what}), got {describe_value(value)}", path)
        return value

    def keys(self, mapping: dict, allowed, path: tuple, required=()) -> None:
        check_keys(self.doc, mapping, allowed, path, required)

    def quantity(self, value: Any, dim: units.Dimension, path: tuple, *, positive=False, nonzero=False) -> float:
        """`value` in SI, its unit checked against `dim`."""
        try:
            number = units.to_si(value, dim)
        except units.UnitError as exc:
            raise self.error(str(exc), path) from None
        if positive and not number > 0:
            raise self.error(f"must be positive, got {value!r}; give {units.describe(dim)}", path)
        if nonzero and number == 0:
            raise self.error(f"must not be zero; give {units.describe(dim)}", path)
        return number

    def in_range(self, name: str, number: float, given: Any, where: tuple) -> None:
        """`number` within RANGES[name] in size."""
        lo, hi, unit = RANGES[name]
        if not lo <= abs(number) <= hi:
            raise self.error(f"must lie between {lo:g} and {hi:g} {unit} in size, got {given!r}", where)

    def whole(self, value: Any, path: tuple, what: str) -> int:
        """A whole number of at least 1."""
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self.error(f"'{what}' must be a whole number of at least 1, got {describe_value(value)}", path)
        return value

    def label(self, body: dict, where: tuple, example: str = "") -> str:
        """A stage's own label (label: ...), or ''."""
        if "label" not in body:
            return ""
        if not isinstance(body["label"], str) or not body["label"].strip() or len(body["label"]) > 200:
            tail = f", e.g. label: {example}" if example else ""
            raise self.error(f"a stage's label is a short text (up to 200 characters){tail}", where + ("label",))
        return body["label"].strip()

    def origins(self, where: tuple) -> tuple[tuple[tuple, str], ...]:
        """The fields under `where` set from the command line, as (path inside, the option)."""
        return tuple((path[len(where):], origin) for path, origin in self.doc.origins.items() if path[: len(where)] == where)
