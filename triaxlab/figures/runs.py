"""Running the shipped protocols behind a figure, and reading their stages."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..resources import shipped_dir


@dataclass
class Run:
    protocol: object
    result: object



def run_protocols(names, overrides: list[str] | None = None) -> dict[str, Run]:
    from ..api import run
    from ..protocol import load_protocol

    runs = {}
    for name in names:
        proto = load_protocol(shipped_dir("protocols") / f"{name}.yaml", overrides)
        runs[name] = Run(proto, run(proto))
    return runs


def stage_samples(result, index: int) -> np.ndarray:
    """A stage's own samples, as a mask; stage 0's isotropic start is left out where stage 0 jumps from it."""
    mask = np.zeros(result["time"].size, dtype=bool)
    mask[result.stage_samples(index, from_start=index == 0)] = True
    return mask


def jump(result, index: int, name: str = "deviatoric_stress") -> tuple[float, float]:
    """(value just before, value just after) the start of stage `index`."""
    k = int(np.argmax(result["stage"] == index))
    return float(result[name][k - 1]), float(result[name][k])
