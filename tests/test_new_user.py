"""What a new user hits first: implausible values warned about, limits reported as limits, numbers that mean something."""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import triaxlab
from triaxlab.cli import app
from triaxlab.protocol import protocol_from_text

runner = CliRunner()


def protocol(stages: str, material: str = "miho", initial: str = "{cell_pressure: 50 kPa}") -> str:
    return f"triaxlab: 1\nmaterial: {material}\ninitial: {initial}\nstages:\n{stages}"


def test_implausible_values_warn_but_run():
    text = protocol(
        "  - strain_rate: {rate: 200 %/s, until: {axial_strain: 60 %}}\n",
        material="{base: miho, d50: 0.2 m, mu1: 1.0}",
        initial="{cell_pressure: 0.5 Pa}",
    )
    warnings = " | ".join(protocol_from_text(text).warnings)
    for fragment in ("d50 = 200 mm", "mu1 = 1 is below mu_s", "0.5 Pa lies outside", "60 % is beyond", "faster than any triaxial test"):
        assert fragment in warnings


def test_shipped_material_with_its_own_mu1_is_not_warned_about():
    assert protocol_from_text(protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n")).warnings == ()


def test_validate_prints_the_warnings(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n", initial="{cell_pressure: 200 MPa}"))
    res = runner.invoke(app, ["validate", str(path)])
    assert res.exit_code == 0
    assert "warning: initial: the confining pressure" in res.output
