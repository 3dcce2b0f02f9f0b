"""Run pictures that go into a paper as they are: size, fonts, editable text, the report's plots, sparse labels."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

import triaxlab
from triaxlab.cli import app
from triaxlab.errors import InputError
from triaxlab.plot import COLOURS, LINESTYLES, PANELS, PictureOptions, pyplot, report_figures, width_from_text

runner = CliRunner()


@pytest.fixture(scope="module")
def quickstart():
    return triaxlab.run("protocols/quickstart.yaml")


@pytest.fixture(autouse=True)
def close_figures():
    yield
    pyplot().close("all")


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_a_journal_width_sets_the_picture_size_and_the_title_can_go(tmp_path, quickstart):
    h5 = quickstart.write_hdf5(tmp_path / "q.h5")
    res = runner.invoke(app, ["plot", str(h5), "--size", "85mm", "--no-title", "-o", str(tmp_path / "col")])
    assert res.exit_code == 0, res.output
    width, height = _png_size(tmp_path / "col_q_strain.png")
    assert width == pytest.approx(85 / 25.4 * 150, abs=2) and height == pytest.approx(width * 2 / 3, abs=2)
    figures = report_figures(quickstart, options=PictureOptions(width=180 / 25.4, title=False))
    assert all(not ax.get_title() for fig in figures.values() for ax in fig.axes)
    assert figures["q_strain"].get_size_inches() == pytest.approx([180 / 25.4, 120 / 25.4])
    for text in ("85 mm", "3.5in", "8.5cm"):
        assert 3.3 < width_from_text(text) < 3.6
    with pytest.raises(InputError, match="85mm"):
        width_from_text("85")
    res = runner.invoke(app, ["plot", str(h5), "--size", "2 m", "-o", str(tmp_path / "x")])
    assert res.exit_code == 2 and "width" in res.output


def test_a_style_file_s_size_and_dpi_hold(tmp_path, quickstart):
    (tmp_path / "paper.mplstyle").write_text("figure.figsize: 4.0, 3.0\nsavefig.dpi: 200\n")
    h5 = quickstart.write_hdf5(tmp_path / "q.h5")
    res = runner.invoke(app, ["plot", str(h5), "--style", str(tmp_path / "paper.mplstyle"), "-o", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    assert _png_size(tmp_path / "s_q_strain.png") == (800, 600)


def test_pdf_and_svg_keep_their_text_as_text(tmp_path, quickstart):
    from triaxlab.plot import save, styled

    with styled(None):
        for fmt in ("pdf", "svg"):
            save(report_figures(quickstart)["q_strain"], tmp_path / "q_strain", formats=(fmt,))
    pdf = (tmp_path / "q_strain.pdf").read_bytes()
    assert b"/FontFile2" in pdf and b"/Type3" not in pdf  # TrueType programs embedded (Type 42), no Type 3
    svg = (tmp_path / "q_strain.svg").read_text()
    assert re.search(r"<text[^>]*>[^<]*deviatoric stress", svg)


def test_the_report_plots_are_drawn_with_safe_colours_and_distinct_lines(quickstart):
    figures = report_figures(quickstart)
    assert set(figures) == set(PANELS)
    path = figures["stress_path"].axes[0]
    labels = [line.get_label() for line in path.get_lines()]
    assert any(label.startswith("critical state line q = M p'") for label in labels)
    csl = next(line for line in path.get_lines() if line.get_label().startswith("critical state"))
    x, y = csl.get_data()
    assert y[-1] / x[-1] == pytest.approx(2.267)  # Miho's M
    ratio = figures["stress_ratio"].axes[0]
    assert any(np.allclose(line.get_ydata(), 2.267) for line in ratio.get_lines())
    creep = figures["creep"].axes[0]
    assert {"t50", "t90"} <= {line.get_label() for line in creep.get_lines()}
    # The two curves of the main picture differ in colour and in line style (greyscale).
    q_line, reference = figures["q_strain"].axes[0].get_lines()[:2]
    assert q_line.get_color() in COLOURS and reference.get_color() in COLOURS
    assert q_line.get_linestyle() != reference.get_linestyle()
    assert len(set(COLOURS)) == len(COLOURS) == len(LINESTYLES)


def test_stage_labels_do_not_crowd_each_other_on_a_cyclic_protocol():
    r = triaxlab.run("protocols/cyclic_loading.yaml")
    figures = report_figures(r)
    ax = figures["q_strain"].axes[0]
    labels = [t for t in ax.texts]
    assert 0 < len(labels) < len(r.stages) / 3
    xs = sorted(t.xy[0] for t in labels)
    span = np.ptp(r["axial_strain"] * 100)
    assert all(b - a >= 0.04 * span - 1e-12 for a, b in zip(xs, xs[1:]))
