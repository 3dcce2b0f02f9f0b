"""The paper's figures, reproduced: runs (runs.py), the paper's claims as checks (claims.py),
pinned curves (pins.py), drawing (drawing.py) and the registry (registry.py); `reproduce`
puts them together."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_output
from .claims import Claim
from .pins import compare_pinned, load_pinned, pin, pinned_path
from .registry import FIGURE_KEYS, FIGURES, Figure
from .runs import Run, run_protocols

__all__ = ["FIGURE_KEYS", "FIGURES", "Claim", "Figure", "Reproduction", "Run", "compare_pinned", "load_pinned", "pin", "refresh_pinned", "reproduce", "run_protocols"]


@dataclass
class Reproduction:
    figure: Figure
    runs: dict[str, Run]
    claims: list[Claim]
    pinned: list[Claim]
    files: list[Path]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.claims + self.pinned)


def reproduce(
    key: str, outdir: Path | None = None, *, pdf: bool = False, check: bool = True, pinned_dir: Path | None = None, overwrite: bool = False
) -> Reproduction:
    fig = FIGURES[key]
    if outdir is not None and not overwrite:
        _check_free(outdir, key, fig.protocols)
    runs = run_protocols(fig.protocols)
    files: list[Path] = []
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        for name, run in runs.items():
            files.append(run.result.write_hdf5(outdir / f"{name}.h5", overwrite=True))  # checked above
        files.extend(fig.draw(runs, outdir, pdf))
    claims = fig.claims(runs)
    pinned_checks: list[Claim] = []
    if check:
        pinned = load_pinned(key, pinned_dir)
        if pinned is None:
            pinned_checks.append(Claim(f"pinned data for {key}", "none found", False))
        else:
            pinned_checks = compare_pinned(pin(fig, runs), pinned)
    return Reproduction(fig, runs, claims, pinned_checks, files)


def _check_free(outdir: Path, key: str, protocols) -> None:
    """Before any run: this figure's files are not in the folder yet (or --overwrite was given)."""
    from ..errors import InputError

    if not outdir.is_dir():
        return
    taken = sorted(p.name for p in outdir.iterdir() if p.name.startswith(key + ".") or p.name in {f"{n}.h5" for n in protocols})
    if taken:
        raise InputError(f"holds {key}'s files already ({', '.join(taken[:3])}{', ...' if len(taken) > 3 else ''}); pass --overwrite to replace them, or choose another -o", file=str(outdir))


def refresh_pinned(key: str, directory: Path) -> list[str]:
    """Rewrite the pinned data of one figure; returns lines saying what moved and by how much."""
    fig = FIGURES[key]
    runs = run_protocols(fig.protocols)
    current = pin(fig, runs)
    old = load_pinned(key, directory)
    lines = []
    if old is None:
        lines.append(f"{key}: new pinned data")
    else:
        for c in compare_pinned(current, old):
            lines.append(f"{key}: pinned curve {c.subject}: {c.measured}")
    directory.mkdir(parents=True, exist_ok=True)
    with atomic_output(pinned_path(key, directory), overwrite=True) as tmp:
        tmp.write_text(json.dumps(current, indent=1) + "\n")
    return lines
