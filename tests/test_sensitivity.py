"""Sobol' indices: the closed form of an additive function, and a rate-independent test's viscous parameters."""

from __future__ import annotations

import numpy as np
import pytest

from triaxlab.sensitivity import COLUMNS, read_sensitivity, saltelli_points, sobol_indices
from triaxlab.study import load_study
from triaxlab.sweep import sweep


def test_first_order_indices_of_an_additive_function_match_their_closed_form():
    # f = 4 x1 + 2 x2 + 0 x3 with x uniform on [0, 1]: Var(a x) = a^2 / 12, so S1 = ST = a^2 / sum(a^2).
    names = ["x1", "x2", "x3"]
    x = saltelli_points(names, 1024, seed=1)
    assert x.shape == (1024 * 5, 3) and x.min() >= 0 and x.max() <= 1
    found = sobol_indices(names, 4 * x[:, 0] + 2 * x[:, 1] + 0 * x[:, 2], seed=1)
    exact = np.array([16, 4, 0]) / 20
    for key in ("S1", "ST"):
        assert np.all(np.abs(found[key] - exact) <= np.maximum(found[key + "_conf"], 0.02)), (key, found[key])
    assert found["ST"][2] == pytest.approx(0.0, abs=1e-12)


def test_a_rate_independent_protocol_does_not_depend_on_the_viscous_parameters(tmp_path):
    (tmp_path / "base.yaml").write_text(
        "triaxlab: 1\nmaterial: toyoura\nmodel: {law: rate_independent}\ninitial: {cell_pressure: 100 kPa}\n"
        "stages:\n  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}\n"
    )
    (tmp_path / "study.yaml").write_text(
        "triaxlab_study: 1\nprotocol: base.yaml\nvary:\n  material.A0: {log: [500, 2000]}\n  material.I0: {log: [1e-9, 1e-6]}\n"
        "  material.mu1: {linear: [1.0, 1.5]}\nsample: {method: saltelli, n: 16, seed: 2}\noutputs: {plot: q_end_0}\n"
    )
    study = load_study(tmp_path / "study.yaml")
    assert study.size == 16 * (3 + 2) and study.sensitivity
    summary = sweep(study, tmp_path / "out", progress=False)
    assert summary.failed == 0 and summary.sensitivity == tmp_path / "out" / "sensitivity.csv"
    assert summary.sensitivity.read_text().splitlines()[0] == ",".join(COLUMNS)
    rows = {(r["output"], r["parameter"]): r for r in read_sensitivity(summary.sensitivity)}
    for name in ("material.I0", "material.mu1"):
        r = rows[("q_end_0", name)]
        assert abs(r["S1"]) <= r["S1_conf"] + 1e-12 and abs(r["ST"]) <= r["ST_conf"] + 1e-12
    assert rows[("q_end_0", "material.A0")]["ST"] > 0.5
