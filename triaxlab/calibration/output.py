"""A fit's output folder, written whole or not at all: built beside the destination, then renamed into place."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ..atomic import current_umask
from ..jsonout import dumps, plain
from ..portable import portable_tree
from ..errors import InputError
from .report import FitResult, material_mapping

MATERIAL_FILE = "material.yaml"
REPORT_FILE = "fit.json"
POSTERIOR_FILE = "posterior.h5"


#: marks a folder as a fit's own output: only such a folder is ever replaced
MARKER = ".triaxlab-fit"


def _ours(name: str) -> bool:
    return name in (MATERIAL_FILE, REPORT_FILE, POSTERIOR_FILE, MARKER) or Path(name).suffix in (".png", ".pdf", ".svg")


def check_output_folder(dest: Path, overwrite: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Before any work: the destination is free (or may be replaced) and its parent is writable.

    --overwrite replaces only a folder a fit wrote (it holds the marker and nothing else but a fit's
    files), never one that holds the fit's own inputs or anything else of the user's.
    """
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise InputError("exists and is not a folder; choose another -o", file=str(dest))
    if dest.exists() and not overwrite:
        raise InputError("exists already; pass --overwrite to replace the folder, or choose another -o", file=str(dest))
    if dest.exists():
        root = dest.resolve()
        inside = [p for p in inputs if root == Path(p).resolve() or root in Path(p).resolve().parents]
        if inside:
            raise InputError(
                f"holds the fit's own input {inside[0]}; --overwrite would delete it: choose another -o", file=str(dest)
            )
        entries = sorted(p.name for p in dest.iterdir())
        foreign = [n for n in entries if not _ours(n) or (dest / n).is_dir()]
        if MARKER not in entries or foreign:
            what = f"it holds {foreign[0]!r}, which a fit does not write" if foreign else "it is not a folder a fit wrote"
            raise InputError(f"is not replaced: {what}; --overwrite replaces only a fit's own output folder: choose another -o", file=str(dest))
    parent = dest.resolve().parent
    if not parent.is_dir():
        raise InputError(f"the folder {parent} does not exist; create it first", file=str(dest))
    if not os.access(parent, os.W_OK):
        raise InputError(f"the folder {parent} is not writable", file=str(dest))


def write_fit_folder(result: FitResult, dest: str | Path, *, overwrite: bool = False, plot: bool = False, fmt: str = "png") -> list[Path]:
    """Write material.yaml, fit.json (and pictures) into dest; return the files as they are in dest."""
    dest = Path(dest)
    check_output_folder(dest, overwrite, fit_inputs(result.spec))
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".part", dir=dest.resolve().parent))
    aside: Path | None = None
    try:
        os.chmod(tmp, 0o777 & ~current_umask())
        names = [MATERIAL_FILE, REPORT_FILE]
        (tmp / MARKER).write_text("written by triaxlab fit; --overwrite replaces only a folder holding this file\n", encoding="utf-8")
        (tmp / MATERIAL_FILE).write_text(material_yaml(result, dest.resolve()), encoding="utf-8")
        (tmp / REPORT_FILE).write_text(report_json(result, dest.resolve()), encoding="utf-8")
        if result.posterior is not None:
            from .posterior import write_posterior

            write_posterior(result.posterior, tmp / POSTERIOR_FILE)
            names.append(POSTERIOR_FILE)
        if plot:
            from .plots import plot_fit

            names += [p.name for p in plot_fit(result, tmp, fmt)]
            if result.posterior is not None:
                from .plots import plot_posterior

                names += [p.name for p in plot_posterior(result, tmp, fmt)]
        if dest.exists():
            aside = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.resolve().parent))
            os.rename(dest, aside / dest.name)
        os.rename(tmp, dest)
        tmp = None
        return [dest / n for n in names]
    except BaseException:
        if aside is not None and (aside / dest.name).exists() and not dest.exists():
            os.rename(aside / dest.name, dest)
        raise
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)


def fit_inputs(spec) -> tuple[Path, ...]:
    """Every file a fit reads: the fit file, the protocols and the data."""
    files = [Path(spec.file)] if spec.file and not spec.file.startswith("<") else []
    for t in spec.tests:
        files.append(Path(t.data.file))
        if t.protocol.source_file:
            files.append(Path(t.protocol.source_file))
    return tuple(files)


def report_json(result: FitResult, folder: Path | None = None) -> str:
    """fit.json: strict JSON (a value that is not finite is written as null); with `folder`, the user's
    files by paths relative to it (the fit's own folder), so that a shared report shows no home folder."""
    report = result.as_dict()
    return dumps(portable_tree(report, folder) if folder is not None else report, indent=2) + "\n"


def material_yaml(result: FitResult, folder: Path | None = None) -> str:
    import yaml

    head = (
        f"# {result.name}: fitted by triaxlab fit to {', '.join(t.name for t in result.tests)}.\n"
        "# Use it in a protocol as `material: path/to/material.yaml`, or with a specimen's own\n"
        "# density as `material: {base: path/to/material.yaml, void_ratio: 0.55}`.\n"
    )
    mapping = material_mapping(result.material)
    body = yaml.safe_dump(plain(portable_tree(mapping, folder) if folder is not None else mapping), sort_keys=False, allow_unicode=True, width=100)
    return head + body
