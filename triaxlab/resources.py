"""Where the shipped materials and protocols live: in the installed package, or in a source tree."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def shipped_dir(kind: str) -> Path:
    """kind is 'materials' or 'protocols'."""
    installed = _PACKAGE / "shipped" / kind
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / kind
