"""Materials: Eq. (12), the gamma_r2 warning, the ways a protocol names a material, and physical checks."""

import math

import pytest

from triaxlab.materials import SQRT3, eq12_gamma_r2, load_material_file
from triaxlab.resources import shipped_dir

from helpers import make_protocol

HEAD = "triaxlab: 1\ninitial: {cell_pressure: 50 kPa}\nstages:\n  - creep: {dq: 1 kPa, duration: 1 s}\n"


def shipped(name):
    return load_material_file(shipped_dir("materials") / f"{name}.yaml")


def test_table1_values_and_void_ratio():
    m = shipped("miho")
    assert m.void_ratio == pytest.approx(0.938 - 0.851 * (0.938 - 0.571))
    assert m.d50 == pytest.approx(0.161e-3)
    assert m.gamma_r1 == pytest.approx(0.002)
    assert m.mu_s == pytest.approx(2.267 / math.sqrt(3))


def test_gamma_r2_derived_by_eq12_when_omitted():
    text = shipped_dir("materials").joinpath("toyoura.yaml").read_text().replace("gamma_r2: 0.33 %", "")
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.yaml"
        path.write_text(text)
        m = load_material_file(path)
    assert m.gamma_r2_derived
    assert m.gamma_r2 == pytest.approx(m.M * (1 + m.void_ratio) ** 3 / (SQRT3 * m.A0), rel=1e-14)
    assert m.implied_critical_ratio == pytest.approx(m.M, rel=1e-12)  # Eq. (12) makes q^s -> M p'
    assert not m.warnings


def test_gamma_r2_that_disagrees_with_eq12_warns_with_the_implied_ratio():
    y = shipped("yurakucho")
    assert y.gamma_r2 == pytest.approx(0.0048)
    assert eq12_gamma_r2(y.M, y.void_ratio, y.A0) == pytest.approx(0.0046, abs=5e-5)
    assert len(y.warnings) == 1 and "2.098" in y.warnings[0] and "M = 2.01" in y.warnings[0]
    assert not shipped("miho").warnings and not shipped("toyoura").warnings  # within 2 %


def test_material_named_by_file_path_relative_to_protocol(tmp_path):
    (tmp_path / "sand.yaml").write_text(shipped_dir("materials").joinpath("miho.yaml").read_text().replace("M: 2.267", "M: 2.2"))
    proto_path = tmp_path / "p.yaml"
    proto_path.write_text("material: sand.yaml\n" + HEAD)
    from triaxlab.protocol import load_protocol

    p = load_protocol(proto_path)
    assert p.material.M == 2.2


def test_inline_overrides_of_a_named_material_keep_the_rest():
    p = make_protocol("material: {base: miho, mu1: 1.3, I0_pressure_unit: Pa}\n" + HEAD)
    m = p.material
    assert m.mu1 == 1.3 and m.I0_si == pytest.approx(4e-7)
    assert m.A0 == 1105 and m.gamma_r2 == pytest.approx(0.0051)


def test_each_parameter_is_declared_once_and_a_material_reads_it():
    """A parameter of the equations is a ModelParameters field; the material schema and reading follow from it."""
    from triaxlab.materials import FIELDS, PARAMETER_FIELDS, Material
    from triaxlab.model import NUMERIC_FIELDS

    assert PARAMETER_FIELDS == set(NUMERIC_FIELDS) - {"void_ratio"}
    assert PARAMETER_FIELDS <= set(FIELDS), "every parameter has its place in the material file"
    m = Material("x", 0.6, 0.9, 0.5, values=(("M", 1.3),))
    assert m.M == 1.3 and math.isnan(m.A0)
    with pytest.raises(AttributeError, match="no field 'Mu'"):
        m.Mu
    changed = m.with_values(A0=900.0, gamma_d=0.01, description="y")
    assert (changed.M, changed.A0, changed.description, changed.law_values) == (1.3, 900.0, "y", (("gamma_d", 0.01),))
