import csv
import textwrap

import pytest

from triaxlab.protocol import protocol_from_text


def make_protocol(body: str, **kw):
    """A protocol from YAML text (dedented)."""
    return protocol_from_text(textwrap.dedent(body), **kw)


@pytest.fixture
def write_protocol(tmp_path):
    def _write(body: str, name: str = "p.yaml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path

    return _write


def write_study(folder, vary: str, base: str, extra: str = ""):
    """base.yaml and a study.yaml varying `vary` (YAML lines) over it, in folder; returns the study's path."""
    (folder / "base.yaml").write_text(base)
    path = folder / "study.yaml"
    path.write_text(f"triaxlab_study: 1\nname: s\nprotocol: base.yaml\n{extra}vary:\n" + textwrap.indent(textwrap.dedent(vary), "  "))
    return path


def rows(path) -> list[dict]:
    """The rows of a study's index (or journal) CSV."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def start_on_terminal(cmd: list[str]):
    """Start cmd with its stderr on a pseudo-terminal, where triaxlab shows its progress; returns (process, terminal)."""
    import os
    import pty
    import subprocess

    terminal, child = pty.openpty()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=child)
    os.close(child)
    return proc, terminal


def read_terminal(terminal: int, until: str | None = None, timeout: float = 60.0) -> str:
    """What the process wrote to the terminal: up to the first `until`, or everything once it closes."""
    import os
    import select
    import time

    seen = b""
    deadline = time.monotonic() + timeout
    while until is None or until.encode() not in seen:
        ready, _, _ = select.select([terminal], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            raise TimeoutError(f"nothing like {until!r} within {timeout} s; got {seen[-500:]!r}")
        try:
            chunk = os.read(terminal, 65536)
        except OSError:  # the process closed its end
            break
        if not chunk:
            break
        seen += chunk
    return seen.decode("utf-8", errors="replace")
