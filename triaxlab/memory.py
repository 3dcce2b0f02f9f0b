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
    return shortfall(need) is None


def shortfall(need: int) -> str | None:
    """The message when the limit is below `need`, else None."""
    limit = address_space_limit()
    if limit is None or limit >= need:
        return None
    return (
        f"out of memory: the process may use {limit / MIB:.0f} MB of address space (ulimit -v) and triaxlab needs "
        f"at least {need / MIB:.0f} MB to load its libraries; raise the limit (ulimit -v {need // 1024}) and run again"
    )


#: allocations up to this size come from the heap (glibc's default sends those above 128 kB to mmap, at first)
HEAP_ALLOCATIONS_UP_TO = 32 * MIB
#: ... and the heap keeps this much freed memory before it gives any back
HEAP_KEEPS = 64 * MIB
_heap_kept = False


def keep_freed_memory() -> None:
    """Let the C library keep the memory a batch frees for the batch's next arrays.

    glibc maps an allocation above its threshold (128 kB, then as large as the largest
    block freed so far) afresh and returns it to the system when freed, so the next array
    of that size faults in new pages, each zeroed by the kernel. A posterior's thousands
    of batches of a few dozen cases make and free arrays of 10^4 to 10^5 values stage
    after stage; kept in the heap, they cost 30 times fewer page faults and 0.85 of the
    time. (A batch of 10,000 cases, whose arrays are larger than the heap keeps, gains
    nothing, and is left to glibc's own rule.) The process then holds up to HEAP_KEEPS
    of freed memory. Once a process, where glibc is the C library (elsewhere nothing changes).
    """
    global _heap_kept
    if _heap_kept:
        return
    _heap_kept = True
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)
        libc.mallopt(M_MMAP_THRESHOLD, HEAP_ALLOCATIONS_UP_TO)
        libc.mallopt(M_TRIM_THRESHOLD, HEAP_KEEPS)
    except (OSError, AttributeError):  # not glibc
        pass
