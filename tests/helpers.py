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
