"""The garbage collector held off while many cases are solved together.

A batch makes hundreds of thousands of small, long-lived objects (plans, stage
outputs, their arrays), and each of Python's full collections walks all of them
again, about a tenth of a large batch's time. The model's objects form no
reference cycles for the collector to find, so it is paused for the batch and
restored after, to what it was before (nested and concurrent batches included).
"""

from __future__ import annotations

import gc
import threading
from contextlib import contextmanager
from typing import Iterator

_lock = threading.Lock()
_holders = 0
_was_enabled = False


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause automatic garbage collection for the block (the first to enter pauses it, the last to leave restores it)."""
    global _holders, _was_enabled
    with _lock:
        if _holders == 0:
            _was_enabled = gc.isenabled()
            gc.disable()
        _holders += 1
    try:
        yield
    finally:
        with _lock:
            _holders -= 1
            if _holders == 0 and _was_enabled:
                gc.enable()
