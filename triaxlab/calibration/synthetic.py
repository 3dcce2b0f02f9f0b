"""Virtual lab data: a protocol run with known parameters, read like a data logger and written as a lab export.

Used to test a calibration against known truth: the model is sampled at fixed
logger times, Gaussian noise is added, and the readings are written in the layout
of a GDSLAB export (a metadata block, then a header row beginning `Stage Number`,
latin-1 encoded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import GAMMA_PER_AXIAL
from ..protocol import Protocol
from ..batch import solve_protocols
from .forward import stage_at_times


def logger_readings(protocol: Protocol, every: float) -> dict[str, np.ndarray]:
    """The model at t = 0, every, 2 every, ... up to the end of the run (SI), with the stage of each reading.

    A reading at the instant of a stage change takes the new stage's value, as a
    logger that samples just after the change would.
    """
    runs, ctx = solve_protocols([protocol]).solution(0)
    runs = [r for r in runs if r.output.t.size]
    t_end = runs[-1].t_start + float(runs[-1].output.t[-1])
    times = np.arange(0.0, t_end * (1 + 1e-12), every)
    starts = np.array([r.t_start for r in runs])
    stage = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(runs) - 1)
    strain = np.empty(times.size)
    q = np.empty(times.size)
    for k in np.unique(stage):
        sel = stage == k
        gamma, q[sel] = stage_at_times(ctx, runs[k], protocol.stages[runs[k].index], times[sel] - runs[k].t_start)
        strain[sel] = gamma / GAMMA_PER_AXIAL
    return {"time": times, "axial_strain": strain, "q": q, "stage": np.array([runs[k].index for k in stage]),
            "cell_pressure": np.full(times.size, protocol.confining)}


def add_noise(readings: dict[str, np.ndarray], rng: np.random.Generator, *, q_relative: float = 0.005, strain: float = 1e-5) -> dict[str, np.ndarray]:
    """Gaussian noise: q_relative of each q reading (a load cell's accuracy of reading), and `strain` absolute on axial strain."""
    out = dict(readings)
    out["q"] = readings["q"] * (1.0 + q_relative * rng.standard_normal(readings["q"].size))
    out["axial_strain"] = readings["axial_strain"] + strain * rng.standard_normal(readings["axial_strain"].size)
    return out


def write_gdslab_csv(readings: dict[str, np.ndarray], path: str | Path, *, test_name: str = "synthetic") -> Path:
    """Write readings as a GDSLAB-style export (latin-1, metadata block, 'Stage Number' header)."""
    path = Path(path)
    lines = [
        '"Test Name:","' + test_name + '"',
        '"Data source:","triaxlab synthetic logger"',
        '"Temperature:","20 °C"',
        '"Specimen diameter (mm):","50"',
        "",
        "Stage Number,Time since start of test (s),Axial Strain (%),Deviator Stress (kPa),Radial Pressure (kPa)",
    ]
    for s, t, e, q, c in zip(readings["stage"], readings["time"], readings["axial_strain"], readings["q"], readings["cell_pressure"]):
        lines.append(f"{int(s) + 1},{float(t)!r},{float(e) * 100!r},{float(q) / 1e3!r},{float(c) / 1e3!r}")
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("latin-1"))
    return path
