"""The compiled kernels against the numpy route: the same results to rounding, a batch case the same bits as
alone under either, and a choice that is checked and never costs start-up."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import triaxlab
from triaxlab import kernels
from triaxlab.laws import LAWS
from triaxlab.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "protocols").glob("*.yaml"))
#: the kernels take the numpy route's steps in another order of summation: a few ulp per operation,
#: accumulated over a Newton iteration or a quadrature panel, stays far below this
AGREEMENT = 1e-13

needs_numba = pytest.mark.skipif(not kernels.available(), reason="the compiled kernels need numba (triaxlab[fast])")


def _largest_difference(a, b) -> tuple[float, str]:
    worst, where = 0.0, ""
    for name in a.data:
        x, y = np.asarray(a.data[name], dtype=float), np.asarray(b.data[name], dtype=float)
        assert x.shape == y.shape, f"{name}: {x.shape} samples against {y.shape}"
        both = np.isfinite(x) & np.isfinite(y)
        assert np.array_equal(both, np.isfinite(x)), f"{name}: finite in one route only"
        scale = float(np.max(np.abs(x[both]))) if both.any() else 0.0
        if scale > 0:
            d = float(np.max(np.abs(x[both] - y[both]))) / scale
            if d > worst:
                worst, where = d, name
    return worst, where


@needs_numba
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_compiled_kernels_agree_with_numpy_on_every_shipped_protocol(path):
    protocol = load_protocol(path)
    variants = [protocol, protocol.with_solver(protocol.solver.preset("fast"))]
    if protocol.law is LAWS["unified"]:
        variants.append(replace(protocol, law=LAWS["rate_independent"]))
    for variant in variants:
        with kernels.using("numpy"):
            reference = triaxlab.run(variant)
        with kernels.using("compiled"):
            compiled = triaxlab.run(variant)
        assert [s.status for s in compiled.stages] == [s.status for s in reference.stages]
        worst, where = _largest_difference(reference, compiled)
        # A law with memory is integrated by an adaptive method in time, whose step choices turn a
        # difference of rounding into one of its tolerance: there the routes agree to the solver's rtol.
        bound = AGREEMENT if variant.law.memoryless else 10 * variant.solver.rtol
        assert worst <= bound, f"{path.stem}: {where} differs by {worst:.1e} of its largest value"


@needs_numba
def test_the_compiled_route_is_the_one_that_ran():
    """The kernels must actually run: a creep's panels and its drained loading go through them."""
    import triaxlab.kernels.unified as compiled_kernels

    calls = {"panels": 0, "drained": 0}
    original_panels, original_drained = compiled_kernels.creep_panels, compiled_kernels.drained_stress

    def panels(*args):
        calls["panels"] += 1
        return original_panels(*args)

    def drained(*args):
        calls["drained"] += 1
        return original_drained(*args)

    protocol = load_protocol(ROOT / "protocols" / "creep_24h.yaml")
    with pytest.MonkeyPatch.context() as mp, kernels.using("compiled"):
        mp.setattr(compiled_kernels, "creep_panels", panels)
        mp.setattr(compiled_kernels, "drained_stress", drained)
        triaxlab.run(protocol)
    assert calls["panels"] >= 1 and calls["drained"] >= 1
    calls.update(panels=0, drained=0)
    with pytest.MonkeyPatch.context() as mp, kernels.using("numpy"):
        mp.setattr(compiled_kernels, "creep_panels", panels)
        mp.setattr(compiled_kernels, "drained_stress", drained)
        triaxlab.run(protocol)
    assert calls == {"panels": 0, "drained": 0}


STEPPED = {
    # stress ramps on both paths, each ending on another condition: a strain target, a rate, the runaway
    "ramp to a strain": "path: drained\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - stress_rate: {rate: 20 kPa/min, until: {axial_strain: 0.5 %}}\n",
    "ramp at constant p": "path: constant_p\ninitial: {p: 100 kPa}\nstages:\n  - stress_rate: {rate: 10 kPa/min, until: {strain_rate_above: 1e-4 /s}}\n",
    "ramp to runaway": "path: drained\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - stress_rate: {rate: 50 kPa/min, until: {q: 600 kPa}}\n",
    # creeps the quadrature leaves to the steps: through gamma = 0, and one watching for a rising rate
    "creep through gamma = 0": (
        "path: drained\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - strain_rate: {rate: -0.1 %/min, until: {q: -20 kPa}}\n"
        "  - creep: {q: 60 kPa, duration: 1 h}\n"
    ),
    "creep watching a rate": "path: drained\ninitial: {cell_pressure: 100 kPa}\nstages:\n  - creep: {q: 140 kPa, until: {strain_rate_above: 1e-3 /s}, duration: 1 d}\n",
}


@needs_numba
@pytest.mark.parametrize("name", list(STEPPED))
def test_stepped_stages_agree_and_run_compiled(name):
    """Stress ramps and the creeps the quadrature does not cover take the compiled Rosenbrock step: the same
    steps as numpy's (the same floats in the same order), to rounding, with the same ends."""
    import triaxlab.kernels.unified as compiled_kernels
    from triaxlab.protocol import protocol_from_text

    protocol = protocol_from_text(f"triaxlab: 1\nmaterial: toyoura\n{STEPPED[name]}")
    calls = {"steps": 0}
    original = compiled_kernels.stress_step

    def counted(*args):
        calls["steps"] += 1
        return original(*args)

    with kernels.using("numpy"):
        reference = triaxlab.run(protocol)
    with pytest.MonkeyPatch.context() as mp, kernels.using("compiled"):
        mp.setattr(compiled_kernels, "stress_step", counted)
        compiled = triaxlab.run(protocol)
    assert calls["steps"] > 10
    assert [(s.status, s.reason) for s in compiled.stages] == [(s.status, s.reason) for s in reference.stages]
    worst, where = _largest_difference(reference, compiled)
    assert worst <= AGREEMENT, f"{name}: {where} differs by {worst:.1e} of its largest value"


@needs_numba
@pytest.mark.parametrize("name", ["fig3_yurakucho_multistage_creep", "fig6a_miho_rate_jumps", "creep_24h"])
def test_a_batch_case_is_the_same_bits_as_alone_under_the_compiled_kernels(name):
    protocol = load_protocol(ROOT / "protocols" / f"{name}.yaml")
    rng = np.random.default_rng(5)
    A0 = protocol.material.A0 * (1 + 0.05 * rng.standard_normal(5))
    M = protocol.material.M * (1 + 0.01 * np.arange(5))
    with kernels.using("compiled"):
        batch = triaxlab.run_batch(protocol, {"material.A0": A0, "material.M": M})
        for i in range(5):
            alone = triaxlab.run(replace(protocol, material=protocol.material.with_values(A0=float(A0[i]), M=float(M[i]))))
            for dataset in ("time", "axial_strain", "deviatoric_stress", "shear_strain_rate"):
                assert np.array_equal(alone[dataset], batch.samples(dataset, i)), (i, dataset)


@needs_numba
def test_many_creeps_mixing_the_compiled_form_and_the_general_one_take_each_case_as_alone():
    """A creep that relaxes to q = 0 (rest at gamma = 0) has no compiled form (its rate is the plain difference):
    among cases that do, it keeps numpy's steps, and every case is the same bits as alone."""
    from triaxlab.solve.equilibrium import equilibrium_strains
    from triaxlab.solve.gauss_creep import GaussCreep
    from triaxlab.parameters import stack_parameters

    protocol = load_protocol(ROOT / "protocols" / "quickstart.yaml")
    base = protocol.model_parameters()
    law = LAWS["unified"]
    p = 100e3
    gamma0 = np.array([1e-4, 3e-4, 1e-3])
    q = np.array([0.5, 0.7, 0.0]) * base.M * p
    each = [base.with_options(A0=base.A0 * f) for f in (1.1, 0.9, 1.0)]
    pars = stack_parameters(each)
    gamma_eq = equilibrium_strains(pars, gamma0, q, np.full(3, p), law)
    times = np.geomspace(1e-3, 1e5, 60)
    with kernels.using("compiled"):
        many = GaussCreep(pars, q, np.full(3, p), gamma0, gamma_eq, np.full(3, 1e-8), law=law)
        assert list(many._compiled) == [True, True, False]
        owner = np.repeat(np.arange(3), times.size)
        gamma_many, _ = many.strain_and_distance_at(np.tile(times, 3), owner)
        for k in range(3):
            alone = GaussCreep(each[k], float(q[k]), p, float(gamma0[k]), float(gamma_eq[k]), 1e-8, law=law)
            assert np.array_equal(alone.strain_at(times), gamma_many[k * times.size : (k + 1) * times.size]), k
    with kernels.using("numpy"):
        numpy_route = GaussCreep(pars, q, np.full(3, p), gamma0, gamma_eq, np.full(3, 1e-8), law=law)
        gamma_numpy, _ = numpy_route.strain_and_distance_at(np.tile(times, 3), owner)
    scale = np.repeat([np.max(np.abs(gamma_numpy[k * times.size : (k + 1) * times.size])) for k in range(3)], times.size)
    assert np.max(np.abs(gamma_many - gamma_numpy) / scale) <= AGREEMENT


def test_the_choice_of_kernels_is_checked(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="expected one of numpy, compiled, auto, got 'fortran'"):
        kernels.use("fortran")
    env = dict(os.environ, TRIAXLAB_KERNELS="fortran")
    done = subprocess.run([sys.executable, "-m", "triaxlab.cli", "run", str(ROOT / "protocols" / "quickstart.yaml"), "-o", str(tmp_path / "q.h5")],
                          capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == 2
    assert "TRIAXLAB_KERNELS='fortran'" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "q.h5").exists()
    # Without numba: the compiled kernels are refused with the extra to install; auto falls back to numpy.
    monkeypatch.setattr(kernels, "available", lambda: False)
    with pytest.raises(kernels.KernelsUnavailable, match=r'pip install "triaxlab\[fast\]"'):
        kernels.use("compiled")
    with kernels.using("auto"):
        assert kernels.in_use() == "numpy"


@needs_numba
def test_a_result_says_which_kernels_ran(tmp_path):
    import h5py
    import json

    for choice in ("numpy", "compiled"):
        with kernels.using(choice):
            triaxlab.run(ROOT / "protocols" / "fig7a_miho_50kPa.yaml").write_hdf5(tmp_path / f"{choice}.h5")
        with h5py.File(tmp_path / f"{choice}.h5") as f:
            assert json.loads(f.attrs["solver"])["kernels"] == choice


def test_help_imports_neither_numpy_nor_numba():
    code = (
        "import sys\nfrom triaxlab.cli import app\ntry:\n    app(['--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in ('numpy', 'numba') if m in sys.modules))"
    )
    env = dict(os.environ, TRIAXLAB_KERNELS="compiled")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_a_numba_that_does_not_load_is_told_or_passed_over(monkeypatch):
    """An installed but broken numba: `compiled` says what failed and what to do; `auto` and the fit's
    preference run on numpy instead of failing in the middle of the work."""
    monkeypatch.setattr(kernels, "available", lambda: True)
    monkeypatch.setattr(kernels, "_load_error", lambda: "ImportError: libllvmlite.so: cannot open shared object file")
    with kernels.using("auto"):
        assert kernels.in_use() == "numpy"
    with pytest.raises(kernels.KernelsUnavailable, match="numba is installed but does not load .*libllvmlite.*reinstall"):
        with kernels.using("compiled"):
            kernels.compiled()
    # The fit's preference, where nothing was chosen (the default, numpy, in force):
    with kernels.using("numpy"):
        monkeypatch.setattr(kernels, "chosen", lambda: False)
        with kernels.where_it_pays():
            assert kernels.in_use() == "numpy"
