"""Which arithmetic runs the inner loops: numpy (the default and the reference) or compiled kernels.

The compiled kernels (`pip install "triaxlab[fast]"`, numba) do the same steps as
the numpy code, sample by sample in machine code, and agree with it to rounding
(1e-13 relative on the shipped protocols, tested; a stage solved by adaptive steps
may choose other steps after a difference of rounding, and agrees to its tolerance). They pay where numpy's cost per call dominates: one case's
stages, run after run (a single run takes about 0.6 of its numpy time); a batch's
long arrays gain little, numpy's own loops being as quick there. Compiling is cached
on disk, but loading numba and its cache costs about a second a process, so a single
quick run from the command line is faster on numpy.

The choice is the process's: `use("compiled")`, or the environment variable
TRIAXLAB_KERNELS=compiled (which pool workers inherit). `auto` takes the compiled
kernels where numba is installed, numpy where not. Nothing here imports numba
until the compiled kernels are first asked for.
"""

from __future__ import annotations

import functools
import importlib.util
import os
from contextlib import contextmanager
from typing import Iterator

#: the choices, as `use` and TRIAXLAB_KERNELS take them
MODES = ("numpy", "compiled", "auto")
ENVIRONMENT = "TRIAXLAB_KERNELS"

#: what to do where numba is missing
NEEDS_NUMBA = 'the compiled kernels need numba: pip install "triaxlab[fast]"'

_mode: str | None = None
#: the decision `compiled` made, kept until `use` changes the mode (it is asked for on every evaluation)
_decision: bool | None = None


class KernelsUnavailable(RuntimeError):
    """The compiled kernels were asked for, but numba is not installed."""


@functools.cache
def available() -> bool:
    """Whether numba is installed (without importing it)."""
    return importlib.util.find_spec("numba") is not None


def mode() -> str:
    """The mode in force: `use`'s, else TRIAXLAB_KERNELS's, else numpy."""
    if _mode is not None:
        return _mode
    value = os.environ.get(ENVIRONMENT, "numpy").strip().lower() or "numpy"
    if value not in MODES:
        raise ValueError(f"{ENVIRONMENT}={value!r}: expected one of {', '.join(MODES)}; set it to one of them or unset it")
    return value


def compiled() -> bool:
    """Whether the compiled kernels run (a `compiled` mode without numba raises KernelsUnavailable; `auto`
    takes numpy where numba is missing or the process's address space is too small for LLVM).
    TRIAXLAB_KERNELS is read the first time this is asked; `use` decides again."""
    global _decision
    if _decision is None:
        _decision = _decide()
    return _decision


def _decide() -> bool:
    chosen = mode()
    if chosen == "numpy":
        return False
    if chosen == "compiled":
        if not available():
            raise KernelsUnavailable(NEEDS_NUMBA)
        broken = _load_error()
        if broken:
            raise KernelsUnavailable(f"numba is installed but does not load ({broken}); reinstall it (pip install --force-reinstall numba) or run on numpy")
        return True
    return available() and _room() and not _load_error()


@functools.cache
def _load_error() -> str:
    """Why numba does not load ("" where it does): an installed but broken numba or llvmlite."""
    try:
        import numba  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any failure to load is the same for us: no compiled kernels
        return f"{type(exc).__name__}: {exc}"
    return ""


def _room() -> bool:
    from ..memory import NEEDS_COMPILED, fits

    return fits(NEEDS_COMPILED)


def in_use() -> str:
    """The kernels that run: "compiled" or "numpy" (for provenance and reports)."""
    return "compiled" if compiled() else "numpy"


def use(choice: str) -> None:
    """Run the inner loops on `choice` ("numpy", "compiled" or "auto") from now on, in this process and
    in the worker processes it starts."""
    if choice not in MODES:
        raise ValueError(f"expected one of {', '.join(MODES)}, got {choice!r}")
    if choice == "compiled" and not available():
        raise KernelsUnavailable(NEEDS_NUMBA)
    _set(choice)
    os.environ[ENVIRONMENT] = choice


def _set(choice: str | None) -> None:
    global _mode, _decision
    _mode, _decision = choice, None


def chosen() -> bool:
    """Whether the kernels were chosen (by `use` or TRIAXLAB_KERNELS), not left to their default."""
    return _mode is not None or bool(os.environ.get(ENVIRONMENT, "").strip())


@contextmanager
def where_it_pays() -> Iterator[None]:
    """`auto` for a with-block of long work (a posterior's tens of thousands of forward runs) where no choice was
    made: the compiled kernels where they can run, numpy where not; the choice made, otherwise."""
    if chosen():
        yield
        return
    with using("auto"):
        yield


@contextmanager
def using(choice: str) -> Iterator[None]:
    """`use(choice)` for the duration of a with-block."""
    before_mode, before_env = _mode, os.environ.get(ENVIRONMENT)
    use(choice)
    try:
        yield
    finally:
        _set(before_mode)
        if before_env is None:
            os.environ.pop(ENVIRONMENT, None)
        else:
            os.environ[ENVIRONMENT] = before_env
