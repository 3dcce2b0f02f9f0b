"""The library entry point: `run(protocol) -> Result`, usable from a notebook as from the CLI."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import model
from .errors import InputError
from .laws import ConstitutiveLaw
from .protocol import Protocol, protocol_from_document
from .yamlsource import Document, load_file, parse_text
from .result import Result, StageRecord, run_time, provenance as provenance_of
from .sequencer import Progress, StageRun, run_stages, stitch
from .solve.common import Context, State
from .stages import KINDS


def run(
    protocol: Protocol | str | Path | Mapping[str, Any],
    *,
    overrides: str | Sequence[str] | None = None,
    accuracy: str | None = None,
    progress: Progress | None = None,
    verify: bool = False,
    start: Result | None = None,
) -> Result:
    """Run a protocol and return its Result.

    Parameters
    ----------
    protocol: a Protocol; the path of a protocol file; a protocol's YAML text; or a
        mapping with the same content (so that a loop or a notebook needs no files).
    overrides: `--set`-style assignments, e.g. ["initial.cell_pressure=80 kPa"] (one string is one assignment).
    accuracy: a solver preset (fast, default, high, reference), overriding the protocol's.
    progress: called as progress(stage_index, n_stages, kind) before each stage.
    verify: also run the protocol at 100x tighter tolerances and compare on this run's samples;
        the estimate is `result.verification` (and the `verify` attribute of its file).
    start: an earlier run's Result to go on from: the protocol's stages start from its last sample (its time,
        strain, q, rate and the law's internal state) instead of the isotropic start. The law must be the same.
    """
    if not isinstance(protocol, Protocol):
        protocol = protocol_from_any(protocol, _overrides(overrides), accuracy)
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be a function progress(i, n, kind), got {type(progress).__name__}", file="progress=")
    state = start_state(start, protocol) if start is not None else None
    runs, ctx = run_stages(protocol, progress, state)
    result = result_of(protocol, runs, ctx, start=state)
    if verify:
        from .verify import verify as verify_run

        result.verification = verify_run(protocol, result, functools.partial(run, start=start))
    return result


def start_state(result: Result, protocol: Protocol) -> State:
    """The state a run goes on from: the last sample of an earlier run of the same law."""
    if not isinstance(result, Result):
        raise InputError(f"start must be the Result of an earlier run, got {type(result).__name__}", file="start=")
    ran = result.law.name if result.law is not None else result.attrs.get("law", "unified")
    if ran != protocol.law.name:
        raise InputError(f"start is a run of law {ran}, and the protocol runs law {protocol.law.name}; go on with the same law", file="start=")
    if not result.data["time"].size:
        raise InputError("start has no samples to go on from", file="start=")
    last = {name: float(values[-1]) for name, values in result.data.items() if np.ndim(values) == 1 and values.size}
    p, q = last["mean_effective_stress"], last["deviatoric_stress"]
    confining = p - q / 3.0 if protocol.path == "drained" else p
    return State(last["time"], last["shear_strain"], q, last["shear_strain_rate"], confining, tuple(last[d.name] for d in protocol.law.state))


def result_of(protocol: Protocol, runs: list[StageRun], ctx: Context, data: dict[str, np.ndarray] | None = None, *, provenance: bool = True, start: State | None = None) -> Result:
    """The Result of a protocol's stage runs; `data` where its datasets are computed already (a batch)."""
    if data is None:
        raw = stitch(runs, protocol.initial_pressure, protocol.confining, ctx.law.initial_state(ctx.par), start)
        data = derive_fields(ctx.law, ctx.par, ctx.path, raw)
        if protocol.specimen is not None:
            data.update(specimen_fields(protocol.specimen, data))
    if not protocol.cyclic:
        data = {k: v for k, v in data.items() if k != "cycle"}
    rows = _stage_rows(data["stage"], runs)
    stages = [_record(run, data, ctx.par, sel) for run, sel in zip(runs, rows)]
    # Built when first read (writing the file reads it), stamped with the time of the run.
    attrs = functools.partial(provenance_of, protocol, created=run_time()) if provenance else {}
    return Result(data, stages, attrs, warnings=list(protocol.warnings), law_datasets=law_datasets(ctx.law), law=ctx.law, protocol=protocol)


def law_datasets(law: ConstitutiveLaw) -> dict[str, tuple[str, str]]:
    """name -> (unit, meaning) of the datasets a law adds to a result, its internal state's included."""
    return {d.name: (d.unit, d.meaning) for d in law.datasets + law.state}


def document_from_any(source: Protocol | str | Path | Mapping[str, Any]) -> tuple[Document, Path]:
    """The document of a protocol given in any form `run` accepts, and the folder its relative paths start from."""
    if isinstance(source, Protocol):
        base = Path(source.source_file).resolve().parent if source.source_file and Path(source.source_file).exists() else Path.cwd()
        return Document(source.document, source.source_file), base
    if isinstance(source, Mapping):
        return Document(_plain_mapping(source), "<mapping>"), Path.cwd()
    if isinstance(source, str) and ("\n" in source or source.lstrip().startswith("triaxlab:")):
        return parse_text(source, "<protocol>"), Path.cwd()
    if isinstance(source, (str, Path)):
        return load_file(source), Path(source).resolve().parent
    raise InputError(f"protocol must be a path, YAML text, a mapping or a Protocol, got {type(source).__name__}", file="protocol=")


def protocol_from_any(source: str | Path | Mapping[str, Any], overrides: list[str] | None = None, accuracy: str | None = None) -> Protocol:
    """A Protocol from a file path, YAML text or a mapping."""
    doc, base_dir = document_from_any(source)
    return protocol_from_document(doc, overrides, accuracy, base_dir=base_dir)


def _plain_mapping(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain_mapping(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_mapping(v) for v in value]
    return value


def _overrides(overrides: str | Sequence[str] | None) -> list[str] | None:
    if overrides is None:
        return None
    if isinstance(overrides, str):
        return [overrides]
    items = list(overrides)
    for item in items:
        if not isinstance(item, str):
            raise InputError(f"overrides are strings such as 'initial.cell_pressure=80 kPa', got {item!r}", file="overrides=")
    return items


def derive_fields(law: ConstitutiveLaw, par: model.ModelParameters, path: model.StressPath, raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every dataset of the result from (time, gamma, q, gamma_dot) and the law's internal state, in one
    vectorised evaluation; the law gives q^s, q^v and the datasets of its own."""
    gamma = raw["shear_strain"]
    q = raw["deviatoric_stress"]
    rate = raw["shear_strain_rate"]
    # Each sample's own confining pressure where the raw data carries it (it differs in consolidate stages).
    p = path.p(q, raw.get("confining"))
    state = {d.name: raw[d.name] for d in law.state}
    own = law.derived(par, gamma, rate, p, q, state)
    qs = own["quasi_static_stress"]
    return (
        {
            "time": raw["time"],
            "stage": raw["stage"],
            "axial_strain": gamma / model.GAMMA_PER_AXIAL,
            "shear_strain": gamma,
            "shear_strain_rate": rate,
            "deviatoric_stress": q,
            "mean_effective_stress": p,
            "quasi_static_stress": qs,
            "viscous_stress": own["viscous_stress"],
            "friction": q / (model.SQRT3 * p),
            "mobilized_friction": qs / (model.SQRT3 * p),
        }
        | {d.name: own[d.name] for d in law.datasets}
        | state
        | ({"cycle": raw["cycle"]} if "cycle" in raw else {})
    )


def specimen_fields(specimen: tuple[float, float], data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Axial displacement and forces of a specimen (height, diameter) under the model's incompressible
    kinematics (no volumetric strain): the area grows as A0 / (1 - eps_a)."""
    height, diameter = specimen
    eps = data["axial_strain"]
    area = np.pi * diameter**2 / 4.0 / (1.0 - eps)
    q = data["deviatoric_stress"]
    sigma3 = data["mean_effective_stress"] - q / 3.0
    return {"axial_displacement": eps * height, "axial_force": (q + sigma3) * area, "deviator_force": q * area}


def viscous_share(data: dict[str, np.ndarray], sel: slice, strain_controlled: bool = False) -> float:
    """How large the viscous part gets in a stage, against the stage's stress level.

    max |q^v| over max |q|, the state the stage starts from included: bounded, and
    meaningful for a q that passes through zero (unloading) or starts from it (the
    first stage). Under strain control a jump of q at the stage's start is a change
    of the viscous part alone (a rate jump, a relaxation's drop to q^s), and counts.
    """
    if sel.start >= sel.stop:
        return 0.0
    first, idx = sel.start, slice(max(sel.start - 1, 0), sel.stop)
    jump = 0.0
    if first > 0 and strain_controlled:
        jump = abs(float(data["deviatoric_stress"][first] - data["deviatoric_stress"][first - 1]))
    top = float(np.max(np.abs(data["deviatoric_stress"][idx])))
    if top == 0.0:
        return 0.0
    return max(float(np.max(np.abs(data["viscous_stress"][idx]))), jump) / top


def _stage_rows(stage: np.ndarray, runs: list[StageRun]) -> list[slice]:
    """Each run's samples, a slice: a run's samples hold its stages in order (stitch joins them so)."""
    indices = [run.index for run in runs]
    starts = np.searchsorted(stage, indices, side="left").tolist()
    stops = np.searchsorted(stage, indices, side="right").tolist()
    return [slice(a, b) for a, b in zip(starts, stops)]


def _record(run: StageRun, data: dict[str, np.ndarray], par: model.ModelParameters, sel: slice) -> StageRecord:
    out = run.output
    I = data["inertial_number"][sel] if "inertial_number" in data else None
    if out.t.size:
        t_end, gamma, q, _ = out.end
        t_end += run.t_start
        eps = gamma / model.GAMMA_PER_AXIAL
    else:
        # A stage that could not start: it ends where the previous one did.
        before = data["time"] <= run.t_start
        t_end = run.t_start
        eps = float(data["axial_strain"][before][-1])
        q = float(data["deviatoric_stress"][before][-1])
    share = viscous_share(data, sel, KINDS[run.kind].strain_controlled)
    return StageRecord(
        index=run.index,
        kind=run.kind,
        origin=run.label,
        label=run.name,
        start_time=run.t_start,
        end_time=t_end,
        reason=out.reason,
        status=str(out.status),
        axial_strain_end=eps,
        q_end=q,
        # NaN where the law has no inertial number
        max_inertial_ratio=math.nan if I is None else float(I.max() / par.I0) if I.size else 0.0,
        max_viscous_share=share,
        notes="\n".join(out.notes),
        cycle=run.cycle,
    )
