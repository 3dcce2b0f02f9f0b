"""The one "did you mean" of every message that refuses a name."""

from __future__ import annotations

import difflib
from typing import Iterable


def closest(name: str, known: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The known name closest to `name`, or None where none is close."""
    hint = difflib.get_close_matches(str(name), list(known), n=1, cutoff=cutoff)
    return hint[0] if hint else None


def did_you_mean(name: str, known: Iterable[str], otherwise: str = "", cutoff: float = 0.6) -> str:
    """"; did you mean 'x'?" for the known name closest to `name`, or `otherwise` where none is close."""
    hint = closest(name, known, cutoff)
    return f"; did you mean '{hint}'?" if hint else otherwise
