"""How much address space the process may take, against what triaxlab needs to start.

Under a tight `ulimit -v` the shared libraries (OpenBLAS, HDF5, LLVM) fail while
they load or start, from C, where Python cannot catch it: OpenBLAS ends the process
with its own message. Checked before they load, the shortfall is one line and
the out-of-memory exit code.
"""

from __future__ import annotations

MIB = 1 << 20
#: measured on the quick-start protocol (Linux x86_64): numpy, scipy, h5py and matplotlib loaded, with a margin
NEEDS = 176 * MIB
#: ... and with the compiled kernels, LLVM and numba besides
NEEDS_COMPILED = 512 * MIB


def address_space_limit() -> int | None:
    """The process's soft limit on its address space in bytes (`ulimit -v`); None where there is none."""
    try:
        import resource
    except ImportError:  # not a POSIX system: no such limit
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return None if soft == resource.RLIM_INFINITY or soft < 0 else int(soft)


def fits(need: int) -> bool:
    limit = address_space_limit()
    return limit is None or limit >= need


def shortfall(need: int) -> str | None:
    """The message when the limit is below `need`, else None."""
    limit = address_space_limit()
    if limit is None or limit >= need:
        return None
    return (
        f"out of memory: the process may use {limit / MIB:.0f} MB of address space (ulimit -v) and triaxlab needs "
        f"at least {need / MIB:.0f} MB to load its libraries; raise the limit (ulimit -v {need // 1024}) and run again"
    )
