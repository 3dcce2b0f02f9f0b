"""What the optimum alone does not say: systematic misfit, implausible values, and the cost of an assumed rate."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from .spec import FitSpec

#: a runs test this many standard deviations below the runs expected of random signs says "systematic"
SYSTEMATIC_Z = -3.0
#: friction angles above this (degrees) are beyond any sand's
PLAUSIBLE_PHI = 57.0
#: M this much above the largest measured q/p' is extrapolated past the data
PAST_DATA = 1.15
#: the factors on an assumed strain rate whose effect on the fit is reported
RATE_FACTORS = (10.0, 0.1)


def runs_test(residuals: np.ndarray) -> dict[str, float]:
    """Wald-Wolfowitz runs test on the residuals' signs, in the order of the readings.

    Random noise changes sign often; a model that misses the data's shape leaves long
    runs of one sign, far fewer than expected.
    """
    signs = np.sign(residuals[residuals != 0])
    n1, n2 = int(np.count_nonzero(signs > 0)), int(np.count_nonzero(signs < 0))
    n = n1 + n2
    runs = 1 + int(np.count_nonzero(np.diff(signs) != 0)) if n else 0
    if n1 == 0 or n2 == 0 or n < 10:
        return {"runs": runs, "runs_expected": float("nan"), "runs_z": float("nan"), "systematic": n >= 10}
    mu = 2.0 * n1 * n2 / n + 1.0
    var = (mu - 1.0) * (mu - 2.0) / (n - 1.0)
    z = (runs - mu) / math.sqrt(var) if var > 0 else 0.0
    return {"runs": runs, "runs_expected": mu, "runs_z": z, "systematic": bool(z < SYSTEMATIC_Z)}


def friction_angle(M: float) -> float:
    """The triaxial compression friction angle (degrees) implied by M = 6 sin(phi) / (3 - sin(phi))."""
    s = 3.0 * M / (6.0 + M)
    return math.degrees(math.asin(s)) if -1.0 <= s <= 1.0 else float("nan")


def largest_stress_ratio(test) -> float | None:
    """The largest measured q/p' of a drained test with q readings (p' = sigma3 + q/3)."""
    data, protocol = test.data, test.protocol
    if not data.has("q") or protocol.path != "drained":
        return None
    sigma3 = data["cell_pressure"] if data.has("cell_pressure") else protocol.confining
    p = sigma3 + data["q"] / 3.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(p > 0, data["q"] / p, np.nan)
    return float(np.nanmax(ratio)) if np.any(np.isfinite(ratio)) else None


def plausibility_notes(spec: FitSpec, values: dict[str, float], warnings: tuple[str, ...]) -> list[str]:
    notes = []
    M = values.get("M")
    if M is not None:
        phi = friction_angle(M)
        text = f"M = {M:.4g} implies a friction angle phi' = {phi:.3g} degrees in triaxial compression"
        if phi > PLAUSIBLE_PHI or not math.isfinite(phi):
            notes.append(text + ", high for a sand (peak angles mostly lie between 30 and 55 degrees): check the data's units and the window")
        ratios = [r for r in (largest_stress_ratio(t) for t in spec.tests) if r is not None]
        if ratios and M > PAST_DATA * max(ratios):
            notes.append(
                f"M = {M:.4g} exceeds the largest measured q/p' ({max(ratios):.3g}): the fitted curve rises past the data "
                "beyond the readings, where nothing constrains it"
            )
    notes += [f"the fitted material: {w}" for w in warnings]
    return notes


def systematic_notes(tests) -> list[str]:
    notes = []
    for t in tests:
        for name, figs in t.quantities.items():
            if figs.get("systematic"):
                notes.append(
                    f"the {name} residuals of test {t.name} are systematic ({figs['runs']} runs of one sign where "
                    f"{figs['runs_expected']:.0f} are expected of noise, z = {figs['runs_z']:.1f}): the model does not describe "
                    "these data in shape, and the intervals, which assume it does, understate the uncertainty"
                )
    return notes


def clockless_tests(spec: FitSpec) -> list[int]:
    """Tests whose data has no time column, run under a rate-dependent law: their rate is assumed."""
    return [i for i, t in enumerate(spec.tests) if not t.data.has("time") and t.protocol.viscous]


def with_rates_scaled(spec: FitSpec, which: list[int], factor: float) -> FitSpec:
    tests = list(spec.tests)
    for i in which:
        p = tests[i].protocol
        stages = tuple(replace(s, rate=s.rate * factor) if s.kind == "strain_rate" and s.rate else s for s in p.stages)
        tests[i] = replace(tests[i], protocol=replace(p, stages=stages))
    return spec.with_tests(tuple(tests))


def assumed_rate_shifts(spec: FitSpec, optimum: dict[str, float], progress=None) -> dict[str, Any]:
    """Each parameter's value when the assumed rate of the clockless tests is 10x and 0.1x: how much it rests on the assumption."""
    from .objective import Objective
    from .optimize import minimise

    which = clockless_tests(spec)
    if not which:
        return {}
    out: dict[str, Any] = {"tests": [spec.tests[i].name for i in which], "factors": {}}
    for factor in RATE_FACTORS:
        if progress:
            progress(f"refitting with the assumed strain rate x{factor:g}")
        scaled = with_rates_scaled(spec, which, factor)
        start = tuple(replace(p, start=optimum[p.name]) for p in spec.parameters)
        scaled = replace(scaled, parameters=start, options=replace(spec.options, starts=1, polish=1, cross_validate=False))
        obj = Objective(scaled)
        opt = minimise(scaled, None, obj)
        values = obj.values(opt.z)
        out["factors"][f"{factor:g}"] = {
            name: {"value": v, "relative_shift": v / optimum[name] - 1.0 if optimum[name] else float("nan")} for name, v in values.items()
        }
    return out


def rate_note(shifts: dict[str, Any], parameters: dict[str, dict]) -> str | None:
    if not shifts:
        return None
    parts = []
    for factor, values in shifts["factors"].items():
        moved = ", ".join(f"{n} {v['relative_shift'] * 100:+.3g} %" for n, v in values.items())
        parts.append(f"x{factor}: {moved}")
    outside = sorted(
        {n for values in shifts["factors"].values() for n, v in values.items() if not parameters[n]["ci95"][0] <= v["value"] <= parameters[n]["ci95"][1]}
    )
    tail = (
        f"; {', '.join(outside)} move outside their 95 % intervals, so the intervals rest on the assumed rate"
        if outside
        else "; every shift stays inside the 95 % intervals"
    )
    return (
        f"{', '.join(shifts['tests'])} have no time column, so their strain rate is the protocol's assumption; refitted at "
        + "; ".join(parts)
        + tail
        + ". Where the rate is unknown and these shifts matter, fit with model: {law: rate_independent}"
    )

