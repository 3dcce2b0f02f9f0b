"""Output files that appear whole or not at all: written beside the destination, then renamed."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .errors import InputError


def remove_stale_parts(dest: Path) -> list[Path]:
    """Temporary files of dest left by a writer that was killed (SIGKILL, power loss): its pid is gone."""
    import re

    pattern = re.compile(rf"^\.{re.escape(dest.name)}\.(\d+)\..*\.part$")
    removed = []
    try:
        candidates = list(dest.parent.glob(f".{dest.name}.*.part"))
    except OSError:
        return removed
    for path in candidates:
        match = pattern.match(path.name)
        if not match or _alive(int(match.group(1))):
            continue
        try:
            path.unlink()
            removed.append(path)
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_output(dest: str | Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary path in dest's folder; once the block succeeds it becomes dest.

    An existing dest is replaced only with `overwrite`; otherwise it is never
    clobbered, not even by a file that appeared while the block ran. On any
    error or signal the temporary file is removed and dest is untouched.
    """
    dest = Path(dest)
    tmp: Path | None = None
    remove_stale_parts(dest)
    try:
        # The writer's pid is in the name, so that a later run can tell a stale file from a live one.
        fd, name = tempfile.mkstemp(prefix=f".{dest.name}.{os.getpid()}.", suffix=".part", dir=dest.parent)
        os.close(fd)
        tmp = Path(name)
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); what triaxlab writes follows the umask like any file.
        os.chmod(tmp, 0o666 & ~current_umask())
        if overwrite:
            os.replace(tmp, dest)
        else:
            try:
                os.link(tmp, dest)
            except FileExistsError:
                raise InputError("exists already; pass --overwrite (overwrite=True from Python) to replace it, or choose another -o", file=str(dest)) from None
            tmp.unlink()
        tmp = None
    finally:
        if tmp is not None and tmp.exists():
            tmp.unlink()


@contextmanager
def atomic_hdf5(dest: str | Path, *, overwrite: bool = False):
    """Yield an open h5py.File whose content becomes dest atomically.

    The file is built in memory and written with plain file I/O: a full disk or a
    file-size limit then surfaces as one OSError, where HDF5 writing to disk would
    print an error for every object it fails to flush (and may crash).
    """
    import io

    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        yield f
    data = buffer.getbuffer()
    with atomic_output(dest, overwrite=overwrite) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
