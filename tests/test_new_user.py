"""What a new user hits first: implausible values warned about, limits reported as limits, numbers that mean something."""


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


def run_cli(tmp_path, text, *args):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    out = tmp_path / "p.h5"
    return runner.invoke(app, ["run", str(path), "-o", str(out), *args]), out


def test_the_strain_limit_is_a_stop_and_no_stage_passes_it(tmp_path):
    res, out = run_cli(tmp_path, protocol("  - strain_rate: {rate: 10 %/min, until: {axial_strain: 200 %}}\n  - creep: {dq: 10 kPa, duration: 1 h}\n"))
    assert res.exit_code == 3
    assert "limit: axial strain reached 100 %" in res.output and "until: axial_strain" not in res.output
    result = triaxlab.run(tmp_path / "p.yaml")
    assert result["axial_strain"].max() <= 1.0 + 1e-12
    assert result.stages[0].status == "limit" and len(result.stages) == 1


def test_a_target_found_unreachable_after_stages_ran_keeps_them(tmp_path):
    text = protocol(
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n"
        "  - creep: {dq: 10 kPa, duration: 1 h}\n"
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.1 %}}\n"
    )
    res, out = run_cli(tmp_path, text)
    assert res.exit_code == 3, res.output
    assert out.exists()
    assert "unreachable" in res.output and "stages[2].until.axial_strain" in res.output and "is behind the current" in res.output
    result = triaxlab.run(tmp_path / "p.yaml")
    assert [s.status for s in result.stages] == ["ok", "ok", "unreachable"]
    assert result["time"].max() == pytest.approx(8 * 60 + 3600)


def test_an_unreachable_target_from_an_override_names_the_option(tmp_path):
    text = protocol("  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}\n  - creep: {dq: 10 kPa, until: {axial_strain: 0.6 %}}\n")
    res, out = run_cli(tmp_path, text, "--set", "stages[1].creep.until.axial_strain=5 %")
    assert res.exit_code == 3, res.output
    assert "unreachable: --set stages[1].creep.until.axial_strain=5 %" in res.output
    assert out.exists()


def test_an_input_error_in_the_first_stage_still_writes_nothing(tmp_path):
    res, out = run_cli(tmp_path, protocol("  - creep: {dq: 10 kPa, until: {axial_strain: 50 %}}\n"))
    assert res.exit_code == 2 and not out.exists()


def test_a_rate_jump_past_a_q_target_meets_it_at_once(tmp_path):
    text = protocol(
        "  - strain_rate: {rate: 0.0625 %/min, until: {q: 100 kPa}}\n"
        "  - strain_rate: {rate: 0.00625 %/min, until: {q: 99 kPa}}\n"
        "  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 2 %}}\n"
    )
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = triaxlab.run(path)
    assert result.stages[1].reason == "until: q"
    assert "carried q from 100 kPa" in result.stages[1].notes
    assert result.stages[1].end_time == result.stages[1].start_time
    assert result.complete


def test_shares_are_bounded_and_relaxation_is_not_called_rate_independent(tmp_path):
    text = protocol(
        "  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1 %}}\n"
        "  - relaxation: {duration: 10 min}\n"
        "  - strain_rate: {rate: -0.0625 %/min, until: {q: 0 kPa}}\n"
    )
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = triaxlab.run(path)
    for s in result.stages:
        assert 0 <= s.max_viscous_share <= 1.0
    assert result.stages[0].max_viscous_share < 0.5  # against the stage's largest q, not the q near zero at its start
    drop = result.stages[0].q_end - result.stages[1].q_end
    assert result.stages[1].max_viscous_share == pytest.approx(drop / result.stages[0].q_end, rel=1e-6)
    lines = "\n".join(result.summary_lines())
    assert "-0.000" not in lines
    assert "q dropped at once by" in lines
    from triaxlab.result import regime

    assert "rate-independent" not in regime(result.stages[1])


def test_written_files_follow_the_umask(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        res, out = run_cli(tmp_path, protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n"), "--plot")
        assert res.exit_code == 0, res.output
        for path in [out, *tmp_path.glob("*.png")]:
            assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
        os.umask(0o027)
        res, out2 = run_cli(tmp_path, protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n"), "-o", str(tmp_path / "b.h5"))
        assert stat.S_IMODE((tmp_path / "b.h5").stat().st_mode) == 0o640
    finally:
        os.umask(old)


def test_pictures_are_never_replaced_without_overwrite(tmp_path):
    text = protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n")
    res, out = run_cli(tmp_path, text, "--plot")
    assert res.exit_code == 0
    picture = tmp_path / "p_q_strain.png"
    out.unlink()
    picture.write_bytes(b"mine")
    res, out = run_cli(tmp_path, text, "--plot")
    assert res.exit_code == 2 and "p_q_strain.png: exists already; pass --overwrite" in res.output
    assert picture.read_bytes() == b"mine" and not out.exists()
    res, out = run_cli(tmp_path, text, "--plot", "--overwrite")
    assert res.exit_code == 0 and picture.read_bytes() != b"mine"


def test_reproduce_refuses_a_folder_that_holds_its_files(tmp_path):
    (tmp_path / "fig4.png").write_bytes(b"mine")
    res = runner.invoke(app, ["reproduce", "fig4", "-o", str(tmp_path)])
    assert res.exit_code == 2 and "pass --overwrite" in res.output
    assert (tmp_path / "fig4.png").read_bytes() == b"mine"


def test_plot_draws_an_existing_result_and_refuses_other_files(tmp_path):
    res, out = run_cli(tmp_path, protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n"))
    assert res.exit_code == 0
    res = runner.invoke(app, ["plot", str(out)])
    assert res.exit_code == 0, res.output
    from triaxlab.plot import PANELS

    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(f"p_{panel}.png" for panel in PANELS)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x89HDF not really")
    res = runner.invoke(app, ["plot", str(junk)])
    assert res.exit_code == 2 and "is not an HDF5 file" in res.output and "Traceback" not in res.output


def test_output_that_is_a_folder_is_refused_with_the_right_advice(tmp_path):
    for extra in ([], ["--overwrite"]):
        res, _ = run_cli(tmp_path, protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n"), "-o", str(tmp_path), *extra)
        assert res.exit_code == 2
        assert "is a folder; give a file name" in res.output and "pass --overwrite" not in res.output


def test_run_takes_text_a_mapping_and_one_override_string():
    text = protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n")
    a = triaxlab.run(text)
    b = triaxlab.run({"triaxlab": 1, "material": "miho", "initial": {"cell_pressure": "50 kPa"}, "stages": [{"creep": {"dq": "5 kPa", "duration": "1 min"}}]})
    np.testing.assert_array_equal(a["axial_strain"], b["axial_strain"])
    c = triaxlab.run(text, overrides="initial.cell_pressure=80 kPa")
    assert c["mean_effective_stress"][0] == pytest.approx(80e3)


def test_library_arguments_are_checked_with_keyword_messages():
    from triaxlab.errors import InputError

    text = protocol("  - creep: {dq: 5 kPa, duration: 1 min}\n")
    with pytest.raises(InputError, match="overrides="):
        triaxlab.run(text, overrides=[1])
    with pytest.raises(InputError, match="progress="):
        triaxlab.run(text, progress=42)
    with pytest.raises(InputError, match="protocol="):
        triaxlab.run(3.5)
