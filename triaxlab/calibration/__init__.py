"""Calibration: fit material parameters to a user's own laboratory tests.

    result = triaxlab.fit("my_sand_fit.yaml")
    result.parameters["M"]["ci95"], result.material, result.as_dict()
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path


from .. import kernels
from .determinacy import analyse
from .diagnostics import assumed_rate_shifts, rate_note
from .objective import Objective
from .optimize import Optimum, Progress, minimise, statistics
from .report import FitResult, build_result, material_mapping, test_figures
from .spec import FitSpec, load_fit

__all__ = ["fit", "load_fit", "FitSpec", "FitResult", "material_mapping"]


def fit(
    spec: FitSpec | str | Path,
    *,
    starts: int | None = None,
    progress: Progress | None = None,
    workers: int = 1,
    sample: bool = False,
    steps: int | None = None,
    walkers: int | None = None,
) -> FitResult:
    """Fit the parameters of a fit file (a path or a loaded FitSpec) to its tests.

    Parameters
    ----------
    spec: the fit file, or a FitSpec from `load_fit`.
    starts: the number of multistart candidates (overrides `options.starts`).
    progress: called with a short message as the fit advances.
    workers: processes for refining several starts at once, and for the posterior's walkers.
    sample: also sample the posterior (the Bayesian route; needs emcee): `result.posterior`.
    steps, walkers: the sampler's steps per walker and number of walkers (default: the fit file's options).
    """
    clock = time.perf_counter()
    if not isinstance(spec, FitSpec):
        spec = load_fit(spec, starts=starts)
    elif starts is not None:
        spec = spec.with_options(starts=starts, polish=min(spec.options.polish, starts))
    obj = Objective(spec)
    opt = minimise(spec, progress, obj, workers)
    predictions = obj.predictions(opt.z, viscous_share=True)
    stats = statistics(obj, opt, predictions)
    det = analyse(obj, opt, stats.dof, progress)
    held = tuple(j for j, prof in det.profiles.items() if not prof.determined)
    if held:
        stats = statistics(obj, opt, predictions, held)
    result = build_result(spec, obj, opt, stats, predictions, det)
    if spec.options.cross_validate and len(spec.tests) > 1:
        result.cross_validation = cross_validate(spec, opt, progress)
        result.identifiability += cross_validation_notes(spec, result.cross_validation)
    result.assumed_rate = assumed_rate_shifts(spec, result.values, progress)
    note = rate_note(result.assumed_rate, result.parameters)
    if note:
        result.identifiability.append(note)
    if sample:
        from .forward import Q, STRAIN
        from .posterior import sample as sample_posterior

        codes = {"q": Q, "axial_strain": STRAIN}
        # Tens of thousands of forward runs: the compiled kernels pay for their loading many times over.
        with kernels.where_it_pays():
            result.posterior = sample_posterior(
                obj,
                opt.z,
                [j for j, p in enumerate(spec.parameters) if not result.parameters[p.name]["determined"]],
                steps=steps or spec.options.steps,
                walkers=walkers or spec.options.walkers,
                seed=spec.options.seed,
                noise={codes[k]: v for k, v in spec.options.noise},
                progress=progress,
                covariance=det.covariance_unit,
                workers=workers,
            )
    result.total_time_s = time.perf_counter() - clock
    return result


def cross_validation_notes(spec: FitSpec, folds: list[dict]) -> list[str]:
    """A parameter at a bound in a fit to one test alone: that test alone cannot place it."""
    notes = []
    for fold in folds:
        for p in spec.parameters:
            z = p.to_unit(fold["parameters"][p.name])
            if z <= 1e-3 or z >= 1 - 1e-3:
                side = "lower" if z <= 0.5 else "upper"
                notes.append(f"fitted to {fold['fitted_to']} alone, {p.name} ends at its {side} bound: that test alone cannot place it")
    return notes


def cross_validate(spec: FitSpec, opt: Optimum, progress: Progress | None = None) -> list[dict]:
    """Fit to each test alone (from the joint optimum) and predict the others: how far one test carries."""
    out = []
    for i, test in enumerate(spec.tests):
        if progress:
            progress(f"cross-validation: fitting to {test.name} alone")
        one = replace(spec.with_tests((test,)), options=replace(spec.options, starts=1, polish=1, cross_validate=False))
        user = [replace(p, start=p.from_unit(z)) for p, z in zip(spec.parameters, opt.z)]
        one = replace(one, parameters=tuple(user))
        obj_one = Objective(one)
        opt_one = minimise(one, None, obj_one)
        values = obj_one.values(opt_one.z)
        full = Objective(spec)
        preds = full.predictions(opt_one.z)
        predicts = {}
        for k, other in enumerate(spec.tests):
            if k == i:
                continue
            predicts[other.name] = test_figures(k, full, preds[k]).quantities
        out.append({"fitted_to": test.name, "parameters": values, "predicts": predicts})
    return out
