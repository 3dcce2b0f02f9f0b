"""The package's stage solvers: importing this module registers each with its stage kind (@solves)."""

from . import consolidation, strain, stress  # noqa: F401
