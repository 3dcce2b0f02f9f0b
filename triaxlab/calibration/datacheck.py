"""A test's data checked against its protocol before any fit: data that cannot belong to the protocol is refused.

Every column the data has is compared with what the protocol prescribes: the cell
pressure (drained tests), the strain rate implied by time and strain in each
strain-controlled stage, the number of stages against a `Stage Number` column,
and the strain range against the protocol's strain targets (which also catches a
strain column 100x off its header's unit). Where they disagree by more than the
fit's `options.data_tolerance` (10 % unless set), the fit stops before it starts.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..labdata import LabData
from ..protocol import Protocol

#: the relative disagreement allowed between data and protocol unless the fit file sets one
DEFAULT_TOLERANCE = 0.10
#: readings in a stage needed before its rate is judged (fewer say little of the rate)
MIN_RATE_READINGS = 5


def check_data_against_protocol(data: LabData, protocol: Protocol, tolerance: float, test: str) -> None:
    """Raise InputError naming the data file, the column, both values and what to change, where they disagree."""
    hint = f"give test '{test}' the protocol its data was recorded with, or set options.data_tolerance if the difference is expected"
    _cell_pressure(data, protocol, tolerance, hint)
    stage_of_row = _stages(data, protocol, hint)
    _strain_range(data, protocol, tolerance, hint)
    _rates(data, protocol, tolerance, hint, stage_of_row)


def _kPa(x: float) -> str:
    return f"{x / 1e3:.4g} kPa"


def _cell_pressure(data: LabData, protocol: Protocol, tolerance: float, hint: str) -> None:
    if not data.has("cell_pressure") or protocol.path != "drained":
        return
    measured = float(np.median(data["cell_pressure"]))
    expected = protocol.confining
    if abs(measured - expected) > tolerance * max(abs(expected), 1.0):
        raise InputError(
            f"column '{data.columns['cell_pressure']}' gives a cell pressure of {_kPa(measured)} (median), but the protocol "
            f"{protocol.source_file or protocol.name} shears at sigma3 = {_kPa(expected)}; {hint}",
            file=data.file,
        )


def _stages(data: LabData, protocol: Protocol, hint: str) -> np.ndarray | None:
    """The protocol stage of each row from a Stage Number column (None without one); refuse more stages than the protocol has."""
    if not data.has("stage"):
        return None
    numbers = data["stage"]
    distinct = np.unique(numbers)
    shear = [i for i, s in enumerate(protocol.stages) if s.kind != "consolidate"]
    if distinct.size > len(protocol.stages):
        raise InputError(
            f"column '{data.columns['stage']}' numbers {distinct.size} stages, but the protocol "
            f"{protocol.source_file or protocol.name} has {len(protocol.stages)}; {hint}",
            file=data.file,
        )
    # A logger may or may not number the consolidation stages: fewer numbers than stages map onto the
    # stages that shear, where there are as many; else onto the first stages (a test stopped early).
    index = shear if distinct.size == len(shear) else list(range(len(protocol.stages)))
    order = {n: index[k] for k, n in enumerate(distinct)}
    return np.array([order[n] for n in numbers])


def _strain_targets(protocol: Protocol) -> list[float]:
    return [c.value for s in protocol.stages for c in s.until if c.kind == "axial_strain"]


def _strain_range(data: LabData, protocol: Protocol, tolerance: float, hint: str) -> None:
    targets = _strain_targets(protocol)
    last = protocol.stages[-1] if protocol.stages else None
    if (
        not data.has("axial_strain")
        or not targets
        or any(s.kind not in ("strain_rate", "consolidate") for s in protocol.stages)
        or last is None
        or last.condition("axial_strain") is None
    ):
        return  # a stress- or time-controlled stage, or a last stage that ends on q or time, can carry the strain anywhere
    reach = max(abs(t) for t in targets)
    largest = float(np.max(np.abs(data["axial_strain"])))
    column = data.columns["axial_strain"]
    if reach > 0 and largest > 0:
        ratio = largest / reach
        if 30 < ratio < 300 or 1 / 300 < ratio < 1 / 30:
            which = "x100 too large" if ratio > 1 else "x100 too small"
            raise InputError(
                f"column '{column}' reaches {largest * 100:.4g} % axial strain where the protocol's targets reach "
                f"{reach * 100:.4g} %: the strain looks {which} for its header's unit (a fraction written under '%', "
                "or the other way round); fix the unit in the header or the column map",
                file=data.file,
            )
        if largest > reach * (1 + tolerance) + 1e-6:
            raise InputError(
                f"column '{column}' reaches {largest * 100:.4g} % axial strain, past the protocol's last target "
                f"{reach * 100:.4g} %; extend the protocol's last stage to the data's end, or window the data "
                "(window: {axial_strain: [0, ...]})",
                file=data.file,
            )


def _rates(data: LabData, protocol: Protocol, tolerance: float, hint: str, stage_of_row: np.ndarray | None) -> None:
    """The rate implied by time and strain in each strain-controlled stage with readings of its own."""
    if not (data.has("time") and data.has("axial_strain")):
        return
    if stage_of_row is None:
        shear = [i for i, s in enumerate(protocol.stages) if s.kind != "consolidate"]
        if len(shear) != 1:
            return  # without stage numbers, the rows of each stage are known only once the protocol has run
        stage_of_row = np.full(data.size, shear[0])
    t, eps = data["time"], data["axial_strain"]
    for k, stage in enumerate(protocol.stages):
        if stage.kind != "strain_rate" or not stage.rate:
            continue
        rows = np.nonzero(stage_of_row == k)[0]
        if rows.size < MIN_RATE_READINGS or np.ptp(t[rows]) <= 0:
            continue
        implied = float(np.polyfit(t[rows], eps[rows], 1)[0])
        if abs(implied - stage.rate) > tolerance * abs(stage.rate):
            raise InputError(
                f"columns '{data.columns['time']}' and '{data.columns['axial_strain']}' give a strain rate of "
                f"{implied * 6000:.4g} %/min in stage {k + 1}, but the protocol's {stage.label} runs at "
                f"{stage.rate * 6000:.4g} %/min; {hint}",
                file=data.file,
            )
