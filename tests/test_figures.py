"""The paper's figures as regression tests: pinned curves and the paper's claims."""

import json

import numpy as np

import pytest
from typer.testing import CliRunner

from triaxlab import figures
from triaxlab.figures import pins
from triaxlab.cli import app


@pytest.mark.parametrize("key", figures.FIGURE_KEYS)
def test_figure_matches_pinned_data_and_claims(key):
    rep = figures.reproduce(key, None, check=True)
    failed = [f"{c.statement}: {c.measured}" for c in rep.claims + rep.pinned if not c.ok]
    assert not failed, "\n".join(failed)
    assert rep.pinned  # the comparison really ran


def test_a_moved_curve_fails_the_pinned_check():
    fig = figures.FIGURES["fig6a"]
    moved = figures.run_protocols(fig.protocols, overrides=["material.A0=1106"])  # 0.09 % stiffer
    checks = figures.compare_pinned(figures.pin(fig, moved), figures.load_pinned("fig6a"))
    assert not all(c.ok for c in checks)
    assert "largest change" in checks[0].measured


def test_refresh_says_what_moved(tmp_path):
    original = figures.load_pinned("fig6b")
    name = next(iter(original))
    original[name][0][-1][2] *= 1.01  # q at the end of the first stage, off by 1 %
    (tmp_path / "fig6b.json").write_text(json.dumps(original))
    lines = figures.refresh_pinned("fig6b", tmp_path)
    assert any("largest change 0.0099" in line or "largest change 0.01" in line for line in lines), lines
    # The refreshed pins are this machine's run; the shipped ones another machine's. Rounding differs across
    # BLAS, libm and CPUs by a few ulp of each value's scale, so the two agree to 1e-12, far inside PIN_RTOL (1e-6).
    refreshed, shipped = (pins.flatten(list(figures.load_pinned("fig6b", d).values())) for d in (tmp_path, None))
    assert refreshed.shape == shipped.shape
    scale = np.maximum(np.abs(shipped), pins.PIN_ATOL_STRAIN / pins.PIN_RTOL)
    assert np.max(np.abs(refreshed - shipped) / scale) < 1e-12


def test_reproduce_command_draws_and_checks(tmp_path):
    res = CliRunner().invoke(app, ["reproduce", "fig6b", "--check", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "fig6b.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "fig6b_toyoura_rate_jumps.h5").exists()
    assert "[ok  ]" in res.output


def test_map_command(tmp_path):
    import h5py

    out = tmp_path / "map.h5"
    res = CliRunner().invoke(app, ["map", "yurakucho", "--pressures", "0.5 kPa, 50 kPa", "--rates", "1e-8 1/s, 1 1/s, 50", "-o", str(out)])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f["viscous_ratio"].shape == (2, 50)
        assert f["pressure"].attrs["units"] == "Pa"
    res = CliRunner().invoke(app, ["map", "yurakucho", "--pressures", "5 m"])
    assert res.exit_code == 2 and "expected a pressure" in res.output
