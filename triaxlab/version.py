"""The installed version of triaxlab, from the package's metadata (pyproject.toml is its one source)."""

from __future__ import annotations

from importlib import metadata

try:
    VERSION = metadata.version("triaxlab")
except metadata.PackageNotFoundError:  # run from a source tree that was never installed
    VERSION = "0+unknown"
