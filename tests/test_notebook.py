"""The example notebook runs from top to bottom (nbclient), so it never shows what the code no longer does."""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "notebook" / "triaxlab_tour.ipynb"


def test_the_example_notebook_runs_and_shows_its_results():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    text = "\n".join(o.get("text", "") + str(o.get("data", {}).get("text/plain", "")) for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "('complete', 6)" in text
    assert "q_max = 253.1 kPa" in text
    A0 = float(text.split("A0 = ")[1].split(",")[0])
    assert abs(A0 / 1105.0 - 1) < 0.02  # the synthetic truth
    assert not any(o.get("output_type") == "error" for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
