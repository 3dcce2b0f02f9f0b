"""Where the shipped materials, protocols and pinned curves live: in the installed package, or in a source tree."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


#: where each kind of shipped file lives in a source tree
_SOURCE = {"materials": "materials", "protocols": "protocols"}


def shipped_dir(kind: str) -> Path:
    """kind is 'materials', 'protocols' or 'pinned' (the figures' pinned curves, package data)."""
    if kind == "pinned":
        return _PACKAGE / "pinned"
    installed = _PACKAGE / "shipped" / kind
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / _SOURCE[kind]
