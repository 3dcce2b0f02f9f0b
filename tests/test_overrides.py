"""`--set KEY=VALUE`: paths, values as YAML, origins, and the document left as it was."""

from __future__ import annotations

import re

import pytest

from triaxlab.errors import InputError
from triaxlab.overrides import apply_overrides, parse_assignment, parse_path
from triaxlab.yamlsource import Document

BASE = {
    "material": "miho",
    "initial": {"cell_pressure": "50 kPa"},
    "stages": [{"strain_rate": {"rate": "0.1 %/min", "until": {"q": "100 kPa"}}}, {"creep": {"dq": "5 kPa", "duration": "1 h"}}],
}


def doc() -> Document:
    import copy

    return Document(copy.deepcopy(BASE), "p.yaml")


@pytest.mark.parametrize(
    "key, path",
    [
        ("initial.cell_pressure", ("initial", "cell_pressure")),
        ("stages[1].creep.dq", ("stages", 1, "creep", "dq")),
        ("a[0][2].b", ("a", 0, 2, "b")),
        ("_x1", ("_x1",)),
    ],
)
def test_paths(key, path):
    assert parse_path(key) == path


@pytest.mark.parametrize("key", ["", "a..b", "1a", "a[x]", "a[-1]", "a b", "a.[0]"])
def test_bad_paths_are_refused(key):
    with pytest.raises(ValueError):
        parse_path(key)


def test_values_are_read_as_yaml():
    assert parse_assignment("a=3") == (("a",), 3)
    assert parse_assignment("a=20 kPa") == (("a",), "20 kPa")
    assert parse_assignment("a={x: 1}") == (("a",), {"x": 1})
    assert parse_assignment("a=true") == (("a",), True)
    assert parse_assignment("a=b=c") == (("a",), "b=c")  # the first '=' splits
    assert parse_assignment("a=[1, 2") == (("a",), "[1, 2")  # not YAML: the text itself


@pytest.mark.parametrize(
    "text, fragment",
    [("initial.cell_pressure", "expected KEY=VALUE"), ("initial.cell_pressure=", "the value is empty"), ("x..y=1", "bad key")],
)
def test_bad_assignments_name_the_option(text, fragment):
    with pytest.raises(InputError, match=fragment) as info:
        parse_assignment(text)
    assert info.value.file == f"--set {text}"


def test_overrides_set_values_remember_their_origin_and_leave_the_document():
    base = doc()
    out = apply_overrides(base, ["initial.cell_pressure=80 kPa", "stages[1].creep.dq=10 kPa", "material.M=1.3", "solver.accuracy=fast"])
    assert out.data["initial"]["cell_pressure"] == "80 kPa"
    assert out.data["stages"][1]["creep"]["dq"] == "10 kPa"
    # A named material becomes {base: name} so that one of its fields can be set.
    assert out.data["material"] == {"base": "miho", "M": 1.3}
    assert out.data["solver"] == {"accuracy": "fast"}  # a missing mapping is made
    assert out.origin_of(("stages", 1, "creep", "dq")) == "--set stages[1].creep.dq=10 kPa"
    assert out.origin_of(("material", "M")) == "--set material.M=1.3"
    assert base.data == BASE and base.origins == {}
    assert out.file == "p.yaml"


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("stages[5].creep.dq=1 kPa", "index [5] is out of range"),
        ("initial.cell_pressure.unit=kPa", "'unit' cannot be set inside a value that is not a mapping"),
        ("stages.x=1", "'x' cannot be set inside a value that is not a mapping"),
    ],
)
def test_overrides_that_do_not_fit_the_document_are_refused(text, fragment):
    with pytest.raises(InputError, match=re.escape(fragment)) as info:
        apply_overrides(doc(), [text])
    assert info.value.file == f"--set {text}"
