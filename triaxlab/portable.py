"""Paths as a shared file records them: relative to where the file lies, never a home folder of this machine."""

from __future__ import annotations

import os
from pathlib import Path

#: the provenance attributes that hold paths of the user's files
PATH_ATTRIBUTES = ("protocol_file", "material_file")


def portable_path(path: str, start: str | Path) -> str:
    """`path` relative to the folder `start` (where the file that records it lies); its name alone where no
    relative path joins them (another drive) or it is not a file path ('<mapping>', a shipped name)."""
    if not path or path.startswith("<"):
        return path
    p = Path(path)
    if not p.is_absolute():
        p = Path.cwd() / p
    try:
        return Path(os.path.relpath(p, Path(start).resolve())).as_posix()
    except ValueError:
        return p.name


def portable_attributes(attrs: dict, start: str | Path) -> dict:
    """A provenance with its file paths relative to `start` (their sha256 attributes stay beside them)."""
    return {k: portable_path(v, start) if k in PATH_ATTRIBUTES and isinstance(v, str) else v for k, v in attrs.items()}


#: the keys of a fit's report and fitted material that hold paths of the user's files
PATH_KEYS = ("fit_file", "data")


def portable_tree(value, start: str | Path):
    """A report's mapping with every path under PATH_KEYS made relative to `start`."""
    if isinstance(value, dict):
        return {k: portable_path(v, start) if k in PATH_KEYS and isinstance(v, str) else portable_tree(v, start) for k, v in value.items()}
    if isinstance(value, list):
        return [portable_tree(v, start) for v in value]
    return value
