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
