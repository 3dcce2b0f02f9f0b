"""Errors a user can act on, and the exit codes that tell them apart."""

from __future__ import annotations

EXIT_OK = 0
#: a fault of the program itself, not of the input
EXIT_INTERNAL = 1
EXIT_INVALID_INPUT = 2
EXIT_MODEL_LIMIT = 3
#: a sweep finished, but some of its cases failed (the index's message column says why)
EXIT_CASES_FAILED = 4
#: the output could not be written: the disk is full, a file-size limit, an I/O error
EXIT_OUTPUT_ERROR = 5
#: the machine ran out of memory (or the process's memory limit was reached)
EXIT_OUT_OF_MEMORY = 6
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


def format_path(path: tuple) -> str:
    """('stages', 2, 'until', 'q') -> 'stages[2].until.q'."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


class InputError(Exception):
    """Invalid protocol, material or option. One line: where, what, and what to change."""

    exit_code = EXIT_INVALID_INPUT

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        path: tuple = (),
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.path = path

    def located(self, *, file: str | None = None, line: int | None = None, path: tuple | None = None) -> "InputError":
        """Fill in location details that were not known where the error was raised."""
        return InputError(
            self.message,
            file=self.file or file,
            line=self.line if self.line is not None else line,
            path=self.path or (path or ()),
        )

    def __str__(self) -> str:
        where = ""
        if self.file:
            where = self.file
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        field = format_path(self.path)
        if field:
            where += f"{field}: "
        return where + self.message


#: errno values of a full disk or a file-size limit: retrying the next write will not help
OUTPUT_FULL = (28, 27, 122)  # ENOSPC, EFBIG, EDQUOT


class OutputError(InputError):
    """An output that could not be written (a full disk, a file-size limit): one line, and what to do."""

    exit_code = EXIT_OUTPUT_ERROR


def storage_errno(exc: BaseException) -> int | None:
    """The errno of a write that failed for want of space (ENOSPC, EFBIG, EDQUOT), where `exc` is one: an OSError,
    or the RuntimeError that HDF5 raises through h5py with the errno only in its text."""
    import re

    if isinstance(exc, OSError) and exc.errno in OUTPUT_FULL:
        return exc.errno
    if isinstance(exc, (OSError, RuntimeError)):
        m = re.search(r"errno = (\d+)", str(exc))
        if m and int(m.group(1)) in OUTPUT_FULL:
            return int(m.group(1))
    return None


def output_error(exc: OSError, dest) -> OutputError:
    """An OSError met while writing dest, said plainly."""
    reason = exc.strerror or str(exc)
    hint = "free space, or write elsewhere with -o" if exc.errno in OUTPUT_FULL else "check the folder and its permissions"
    return OutputError(f"could not be written: {reason}; {hint}; nothing was left in its place", file=str(dest))
