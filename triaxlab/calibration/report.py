"""What a fit found: parameters with intervals, per-test figures, identifiability, and the fitted material."""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..version import VERSION as __version__
from ..materials import FIELDS, Material
from .forward import Q, QUANTITY_NAMES, QUANTITY_UNITS, STRAIN, Prediction
from .objective import Objective
from .determinacy import Determinacy
from .posterior import RHAT_MIXED
from .diagnostics import plausibility_notes, runs_test, systematic_notes
from .optimize import Optimum, Statistics
from .spec import VISCOUS_FIELDS, FitSpec, si_unit_of

#: a 95 % interval wider than this share of the bounds means "not constrained"
WIDE = 0.5
CORRELATED = 0.98
#: the viscous part is negligible when it stays under this share of q in every test
VISCOUS_NEGLIGIBLE = 0.01

#: how a value is shown: (unit, factor from SI)
DISPLAY = {"d50": ("mm", 1e3), "particle_density": ("kg/m^3", 1.0), "p_ref": ("kPa", 1e-3), "gamma_r1": ("%", 100.0), "gamma_r2": ("%", 100.0), "void_ratio": ("1", 1.0)}


@dataclass
class TestFigures:
    name: str
    data_file: str
    points: int
    compared: int
    rows_skipped: int
    rows_outside_window: int
    quantities: dict[str, dict[str, float]]
    max_viscous_share: float
    failure: str = ""
    at_discontinuity: int = 0  # readings not compared: at an instant where the model has two values

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "data": self.data_file,
            "points": self.points,
            "compared": self.compared,
            "rows_skipped": self.rows_skipped,
            "rows_outside_window": self.rows_outside_window,
            "quantities": self.quantities,
            "max_viscous_share": self.max_viscous_share,
            "readings_at_discontinuity": self.at_discontinuity,
            "failure": self.failure,
        }


@dataclass
class FitResult:
    """Everything fit.json holds, plus the fitted Material and the predictions for pictures."""

    name: str
    spec: FitSpec
    parameters: dict[str, dict[str, Any]]
    correlation: np.ndarray
    tests: list[TestFigures]
    identifiability: list[str]
    material: Material
    cost: float
    starts: list[dict[str, Any]]
    evaluations: int
    forward_runs: int
    wall_time_s: float
    predictions: list[Prediction] = field(default_factory=list, repr=False)
    cross_validation: list[dict[str, Any]] = field(default_factory=list)
    created: str = ""
    assumed_rate: dict[str, Any] = field(default_factory=dict)  # the parameters refitted at 10x and 0.1x an assumed rate
    posterior: Any = None  # the Bayesian route's Posterior, where it was sampled
    total_time_s: float = 0.0  # the whole fit: optimum, profiles, cross-validation, assumed-rate refits, sampling

    @property
    def values(self) -> dict[str, float]:
        return {k: v["value"] for k, v in self.parameters.items()}

    def as_dict(self) -> dict[str, Any]:
        names = list(self.parameters)
        return {
            "name": self.name,
            "fit_file": self.spec.file,
            "triaxlab_version": __version__,
            "created": self.created,
            "parameters": self.parameters,
            # null where a parameter is not determined: it has no correlation with the others
            "correlation": {"parameters": names, "matrix": [[None if not math.isfinite(x) else x for x in row] for row in np.round(self.correlation, 6).tolist()]},
            "tests": [t.as_dict() for t in self.tests],
            "identifiability": self.identifiability,
            "cost": self.cost,
            "loss": self.spec.options.loss,
            "starts": self.starts,
            "evaluations": self.evaluations,
            "forward_runs": self.forward_runs,
            "wall_time_s": self.wall_time_s,
            "total_time_s": self.total_time_s,
            "cross_validation": self.cross_validation,
            "assumed_rate": self.assumed_rate,
            "posterior": self.posterior.as_dict() if self.posterior is not None else None,
            "material": material_mapping(self.material),
        }

    def summary_lines(self) -> list[str]:
        whole = self.total_time_s
        lines = [f"{self.name}: {len(self.tests)} test(s), {len(self.parameters)} parameter(s); the optimum: "
                 f"{self.forward_runs} forward runs in {self.wall_time_s:.2f} s"
                 + (f"; the whole fit (with intervals, checks and refits) {whole:.2f} s" if whole > self.wall_time_s else "")]
        for name, p in self.parameters.items():
            flag = "  (at a bound)" if p["at_bound"] else ""
            low, high = (shown(name, v) for v in p["ci95"])
            value = shown(name, p["value"])
            if not p["determined"]:
                reach = {"neither": "any value in", "below": "bounded below only,", "above": "bounded above only,"}[p["bounded"]]
                lines.append(f"  {name:<10} = {value}: NOT DETERMINED by these tests ({reach} [{low}, {high}] fits within the noise)")
                continue
            how = " (profile)" if p["ci95_method"] == "profile" else ""
            lines.append(f"  {name:<10} = {value} +/- {shown(name, p['stderr'])}, 95 % interval [{low}, {high}]{how}{flag}")
        for t in self.tests:
            parts = []
            for q, f in t.quantities.items():
                parts.append(f"{q}: RMS {_g(f['rms'])} {f['unit']}, largest {_g(f['max_abs'])} {f['unit']}, R^2 {f['r2']:.4f}")
            skipped = f" ({t.rows_skipped} rows with an empty or NaN value skipped)" if t.rows_skipped else ""
            if t.at_discontinuity:
                skipped += f" ({t.at_discontinuity} at a stage's start left out: the model has two values there)"
            lines.append(f"  test {t.name}: {t.compared} points{skipped}; " + "; ".join(parts))
            if t.failure:
                lines.append(f"    the run stopped early: {t.failure}")
        for cv in self.cross_validation:
            for other, figs in cv["predicts"].items():
                parts = [f"{q}: RMS {_g(f['rms'])} {f['unit']}, R^2 {f['r2']:.4f}" for q, f in figs.items()]
                lines.append(f"  fitted to {cv['fitted_to']} alone, predicts {other}: " + "; ".join(parts))
        if self.posterior is not None:
            post = self.posterior
            lines.append(
                f"  posterior ({post.chain.shape[1]} walkers x {post.chain.shape[0]} steps, {post.forward_runs} forward runs "
                f"in {post.wall_time_s:.1f} s, acceptance {post.acceptance:.2f}):"
            )
            for name, p in post.summary.items():
                low, high = (shown(name, v) for v in p["ci95"])
                spans = "  (spans its prior: not determined)" if p["spans_prior"] else ""
                lines.append(f"  {name:<10} median {shown(name, p['median'])}, 95 % credible [{low}, {high}], ESS {p['ess']:.0f}, R-hat {p['rhat']:.3f}{spans}")
            worst = max((p["rhat"] for p in post.summary.values() if math.isfinite(p["rhat"])), default=float("nan"))
            if worst > RHAT_MIXED:
                lines.append(f"  note: the chains have not mixed (R-hat up to {worst:.2f}, above {RHAT_MIXED}): the credible intervals are rough; run more steps (--steps)")
        for note in self.identifiability:
            lines.append(f"  note: {note}")
        return lines


def _g(x: float) -> str:
    return f"{x:.4g}"


def build_result(
    spec: FitSpec, obj: Objective, opt: Optimum, stats: Statistics, predictions: list[Prediction], det: Determinacy | None = None
) -> FitResult:
    values = obj.values(opt.z)
    parameters: dict[str, dict[str, Any]] = {}
    for j, p in enumerate(spec.parameters):
        v = values[p.name]
        se = float(stats.stderr_coord[j])
        half = stats.t95 * se
        if p.log:
            wide = min(half, 700.0) if math.isfinite(half) else 700.0  # past exp's range the interval is the bounds anyway
            ci = [v * math.exp(-wide), v * math.exp(wide)]
            stderr = v * se
        else:
            ci = [v - half, v + half]
            stderr = se
        # Never past the bounds: every value inside them is a valid material, none outside was tried.
        ci = [max(ci[0], p.low), min(ci[1], p.high)]
        method, determined, bounded = "linearised", True, "both"
        prof = det.profiles.get(j) if det is not None else None
        if prof is not None:
            method = "profile"
            ci = [p.from_unit(prof.low if prof.low is not None else 0.0), p.from_unit(prof.high if prof.high is not None else 1.0)]
            determined = prof.determined
            # The standard error that goes with the profile interval (in the coordinate it is symmetric in).
            stderr = (ci[1] - ci[0]) / (2 * stats.t95) if not p.log else v * math.log(ci[1] / ci[0]) / (2 * stats.t95)
            bounded = {(True, True): "both", (True, False): "below", (False, True): "above", (False, False): "neither"}[
                (prof.low is not None, prof.high is not None)
            ]
        parameters[p.name] = {
            "value": v,
            "stderr": stderr if determined else None,
            "ci95": ci,
            "ci95_method": method,
            "determined": determined,
            "bounded": bounded,
            "unit": si_unit_of(p.name),
            "bounds": [p.low, p.high],
            "scale": "log" if p.log else "linear",
            "at_bound": bool(opt.z[j] <= 1e-3 or opt.z[j] >= 1 - 1e-3),
            "relative_sensitivity": float(stats.sensitivity[j]),
        }
    tests = [test_figures(i, obj, pred) for i, pred in enumerate(predictions)]
    notes = identifiability(spec, stats, parameters, tests, opt, det, obj)
    material = fitted_material(spec, values, tests, parameters)
    notes += systematic_notes(tests) + plausibility_notes(spec, values, tuple(material.warnings))
    starts = [
        {
            "start": {p.name: p.from_unit(z) for p, z in zip(spec.parameters, s.z0)},
            "screen_cost": s.screen_cost,
            "refined": s.z is not None,
            "cost": s.cost if s.z is not None else None,
            "optimum": {p.name: p.from_unit(z) for p, z in zip(spec.parameters, s.z)} if s.z is not None else None,
        }
        for s in opt.starts
    ]
    return FitResult(
        name=spec.name,
        spec=spec,
        parameters=parameters,
        correlation=stats.correlation,
        tests=tests,
        identifiability=notes,
        material=material,
        cost=opt.cost,
        starts=starts,
        evaluations=opt.evaluations,
        forward_runs=opt.forward_runs,
        wall_time_s=opt.wall_time_s,
        predictions=predictions,
        created=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    )




def test_figures(index: int, obj: Objective, pred: Prediction) -> TestFigures:
    """RMS, largest residual and R^2 per compared quantity, in the data's units (kPa, %)."""
    test = obj.spec.tests[index]
    model = obj.models[index]
    measured = model.measured(pred.quantity)
    quantities = {}
    for code in (Q, STRAIN):
        sel = pred.compared & (pred.quantity == code)
        if not np.any(sel):
            continue
        unit, k = QUANTITY_UNITS[code]
        err = (pred.value[sel] - measured[sel]) * k
        data = measured[sel] * k
        sst = float(np.sum((data - data.mean()) ** 2))
        sse = float(err @ err)
        quantities[QUANTITY_NAMES[code]] = {
            "unit": unit,
            "points": int(sel.sum()),
            "rms": float(np.sqrt(sse / sel.sum())),
            "max_abs": float(np.max(np.abs(err))),
            "r2": 1.0 - sse / sst if sst > 0 else float("nan"),
        } | runs_test(err)
    return TestFigures(
        name=test.name,
        data_file=test.data.file,
        points=model.n,
        compared=int(pred.compared.sum()),
        rows_skipped=len(test.data.skipped),
        rows_outside_window=test.rows_outside_window,
        quantities=quantities,
        max_viscous_share=pred.max_viscous_share,
        failure=pred.failure,
        at_discontinuity=pred.at_discontinuity,
    )


def identifiability(
    spec: FitSpec,
    stats: Statistics,
    parameters: dict,
    tests: list[TestFigures],
    opt: Optimum,
    det: Determinacy | None = None,
    obj: Objective | None = None,
) -> list[str]:
    """Plain statements of what the tests cannot pin down, and which further test would (asked of the law)."""
    from .probes import suggestions

    notes = []
    names = list(parameters)
    share = max((t.max_viscous_share for t in tests), default=0.0)
    undetermined = [j for j, n in enumerate(names) if not parameters[n]["determined"]]
    ways = suggestions(obj, opt.z, det, undetermined) if det is not None and obj is not None else {}
    traded = set()
    for w in det.weak if det is not None else []:
        if len(w.names) >= 2:
            traded.update(w.names)
            notes.append(f"{w.describe()} trade off: the tests determine a combination of them, not each one")
    for j in undetermined:
        name = names[j]
        par = parameters[name]
        low, high = (shown(name, v) for v in par["ci95"])
        text = {
            "neither": f"{name} is not determined: any value within its bounds [{low}, {high}] fits within the noise",
            "below": f"{name} is bounded below only: any value from {low} up to its upper bound {high} fits within the noise",
            "above": f"{name} is bounded above only: any value from its lower bound {low} up to {high} fits within the noise",
        }[par["bounded"]]
        if name in VISCOUS_FIELDS and share < VISCOUS_NEGLIGIBLE:
            text += f" (the viscous share q^v/q stays under {VISCOUS_NEGLIGIBLE * 100:.0f} % in every test, largest {share * 100:.2g} %)"
        partners = det.partners(j, names) if det is not None else []
        if ways.get(j):
            text += "; " + " or ".join(ways[j][:2]) + " would determine it"
        elif partners:
            text += (
                f"; no further test of the kinds tried separates it from {', '.join(partners)} (they act on the results together): "
                "fix one of them at a measured or published value"
            )
        else:
            text += "; none of the further tests tried would determine it: fix it at a measured or published value"
        notes.append(text)
    if undetermined:
        # Before the next lab test: which outputs of a planned test depend on these at all.
        notes.append(
            "to plan a test that determines " + ", ".join(names[j] for j in undetermined) + ", a study with "
            "sample: {method: saltelli} ranks every output's dependence on each parameter (Sobol' indices; docs/studies.md)"
        )
    for j, name in enumerate(names):
        if parameters[name]["determined"] and parameters[name]["ci95_method"] == "linearised":
            width = 2 * stats.t95 * float(stats.stderr_coord[j]) / spec.parameters[j].span
            if math.isfinite(width) and width > WIDE:
                notes.append(f"{name} is poorly constrained (its 95 % interval spans {min(width, 9.99) * 100:.0f} % of the bounds)")
        if parameters[name]["at_bound"]:
            side = "lower" if opt.z[j] <= 0.5 else "upper"
            notes.append(f"{name} ended at its {side} bound ({shown(name, parameters[name]['value'])}); widen the bounds or check the data")
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            r = float(stats.correlation[a, b])
            if abs(r) > CORRELATED and not {names[a], names[b]} <= traded:
                notes.append(f"{names[a]} and {names[b]} are strongly correlated (r = {r:+.3f}): the tests constrain a combination of the two")
    refined = [s for s in opt.starts if s.z is not None]
    if len(refined) >= 2:
        costs = sorted(s.cost for s in refined)
        if costs[1] > costs[0] * 1.01 + 1e-300:
            notes.append(
                f"the refined starts ended at different optima (costs {costs[0]:.4g} and {costs[1]:.4g}); the best is kept, "
                "more starts (--starts) make a missed one less likely"
            )
    if det is not None and any(p.better is not None for p in det.profiles.values()):
        notes.append("a profile found a lower cost than the optimum reported: the fit did not converge; more starts (--starts) or a tighter tolerance may find it")
    return notes


def shown(name: str, value: float) -> str:
    """A parameter's value in the unit it is shown in (23.63 %, 0.45 mm)."""
    unit, k = DISPLAY.get(name, ("", 1.0))
    return f"{_g(value * k)}{' ' + unit if unit and unit != '1' else ''}"


def fitted_material(spec: FitSpec, values: dict[str, float], tests: list[TestFigures], parameters: dict) -> Material:
    base = spec.material.with_values(**values)
    source = {
        "fitted_by": f"triaxlab {__version__} fit",
        "fit_file": spec.file,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "fitted_to": [
            {"test": t.name, "data": t.data_file, "sha256": s.data_sha256, "material": dict(s.own_material)}
            for t, s in zip(tests, spec.tests)
        ],
        "how_well": {
            t.name: {q: f"RMS {_g(f['rms'])} {f['unit']}, R^2 {f['r2']:.4f}" for q, f in t.quantities.items()} for t in tests
        },
        "fitted_parameters": {
            name: {"value": p["value"], "ci95": p["ci95"]} for name, p in parameters.items()
        },
        "fixed_parameters": "all other fields as in the fit's starting material",
    }
    if spec.source is not None:
        source["data_source"] = spec.source
    if spec.material.source is not None:
        source["starting_material_source"] = spec.material.source
    from dataclasses import replace

    desc = spec.description or f"fitted to {', '.join(t.name for t in tests)}"
    return replace(base, name=spec.name, description=desc, source=source)


def material_mapping(m: Material) -> dict[str, Any]:
    """A material file's mapping, with units on every dimensional value: loadable by any protocol."""
    from .. import units

    out: dict[str, Any] = {"name": m.name, "description": m.description}
    for key, (dim, _, _) in FIELDS.items():
        value = m.void_ratio_given if key == "void_ratio" else getattr(m, key)
        if value is None or (isinstance(value, float) and math.isnan(value)) or (key == "gamma_r2" and m.gamma_r2_derived):
            continue
        if dim is None:
            out[key] = value
        elif key in DISPLAY and DISPLAY[key][0] != "1":
            out[key] = _in_unit(value, *DISPLAY[key], dim)
        elif dim == units.PRESSURE:
            out[key] = _in_unit(value, "Pa", 1.0, dim)
        else:
            out[key] = float(value)
    out.update({name: value for name, value in m.law_values})  # a law's own parameters (strains as ratios)
    out["source"] = m.source
    return out


def _in_unit(value: float, unit: str, factor: float, dim) -> str:
    """An SI value as "number unit": the shortest number that reads back as the same value, where one
    does (0.45 mm, not 0.45000000000000007 mm); else the nearest, within a rounding of it."""
    from .. import units

    value = float(value)
    x = value * factor
    for digits in range(1, 18):
        text = f"{x:.{digits}g} {unit}"
        if units.to_si(text, dim) == value:
            return text
    return f"{x!r} {unit}"
