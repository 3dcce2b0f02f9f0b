"""Calibration: fit material parameters to a user's own laboratory tests.

    result = triaxlab.fit("my_sand_fit.yaml")
    result.parameters["M"]["ci95"], result.material, result.as_dict()
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path


from .determinacy import analyse
from .objective import Objective
from .optimize import Optimum, Progress, minimise, statistics
from .report import FitResult, build_result, material_mapping, test_figures
from .spec import FitSpec, load_fit

__all__ = ["fit", "load_fit", "FitSpec", "FitResult", "material_mapping"]


def fit(spec: FitSpec | str | Path, *, starts: int | None = None, progress: Progress | None = None, workers: int = 1) -> FitResult:
    """Fit the parameters of a fit file (a path or a loaded FitSpec) to its tests.

    Parameters
    ----------
    spec: the fit file, or a FitSpec from `load_fit`.
    starts: the number of multistart candidates (overrides `options.starts`).
    progress: called with a short message as the fit advances.
    workers: processes for refining several starts at once.
    """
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
    return result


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
