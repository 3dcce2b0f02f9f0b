"""Worker processes for every pool (a sweep's cases, a fit's refinements): one discipline for all.

A worker is deaf to Ctrl-C (the coordinator handles it and says what was written),
ends on SIGTERM, and dies with its coordinator, even when that was killed outright.
"""

from __future__ import annotations

import os
import time


def worker_pool(workers: int, setup=None, setup_args: tuple = ()):
    """A ProcessPoolExecutor whose workers follow the discipline above; each then runs setup(*setup_args) once
    (the state its tasks share, built once a worker rather than sent with every task)."""
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, initializer=worker_init, initargs=(os.getpid(), setup, setup_args))


def worker_init(parent: int, setup=None, setup_args: tuple = ()) -> None:
    """A pool worker: deaf to Ctrl-C (the coordinator handles it), killed by SIGTERM, and gone with its parent."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        # Where the kernel cannot tell us (not Linux), notice the parent's death ourselves.
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
    if setup is not None:
        setup(*setup_args)
