"""A study's results in few files: one shard per task while it runs, one study file when it ends.

Both hold cases end to end in the contiguous ragged layout of netCDF's CF
conventions: every sample dataset runs along one `sample` dimension, and
`row_size[case]` says how many samples each case has (a case that failed has
none). A shard appears whole or not at all (written beside its name, then
renamed) and says which cases it holds and with which inputs (`case_id`, the
hash of each case's resolved protocol), so a half-written or stale shard is
never taken for a result. `study.h5` also carries the index's columns, so that
`open_study` gives inputs, scalar outputs and samples as one xarray dataset.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

from .atomic import atomic_hdf5, atomic_output
from .errors import InputError, OutputError
from .result import DATASETS, OPTIONAL_DATASETS

SHARDS = "shards"
STUDY_FILE = "study.h5"
#: the sample datasets of a study, in the order they are written
SAMPLE_FIELDS = {**DATASETS, **OPTIONAL_DATASETS}
#: samples copied at once when shards are merged: the merge's memory does not grow with the study
COPY_CHUNK = 1 << 20
#: bytes of chunk cache per dataset of the files a merge reads and writes
CHUNK_CACHE = 1 << 20


@dataclass
class StoredCase:
    """One case as a task leaves it: its index row, and its samples if it ran."""

    number: int
    identity: str
    row: dict[str, Any]
    data: dict[str, np.ndarray] | None = None


def _netcdf_dimension(f, name: str, size: int):
    """A dimension without values (netCDF's convention, which xarray reads as a plain dimension)."""
    dim = f.create_dataset(name, (size,), dtype="f4", chunks=(max(1, min(size, 65536)),) if size else None)
    dim.make_scale()
    dim.attrs["NAME"] = np.bytes_(f"This is a netCDF dimension but not a netCDF variable.{size:10d}")
    return dim


def write_shard(folder: Path, cases: list[StoredCase]) -> str:
    """Write the cases of one task as one shard (atomically); returns its name relative to the study folder."""
    import h5py

    digest = hashlib.sha256("".join(f"{c.number}:{c.identity};" for c in cases).encode()).hexdigest()[:12]
    name = f"{SHARDS}/shard{cases[0].number:06d}-{digest}.h5"
    dest = folder / name
    dest.parent.mkdir(exist_ok=True)
    sizes = np.array([c.data["time"].size if c.data is not None else 0 for c in cases], dtype=np.int64)
    fields = [k for k in SAMPLE_FIELDS if any(c.data is not None and k in c.data for c in cases)]
    text = h5py.string_dtype("utf-8")
    with atomic_hdf5(dest, overwrite=True) as f:
        case = f.create_dataset("case", data=np.array([c.number for c in cases], dtype=np.int64))
        case.make_scale("case")
        for key, values in (("case_id", [c.identity for c in cases]), ("row", [json.dumps(c.row, default=_plain) for c in cases])):
            f.create_dataset(key, data=np.array(values, dtype=object), dtype=text).dims[0].attach_scale(case)
        f.create_dataset("row_size", data=sizes).dims[0].attach_scale(case)
        sample = _netcdf_dimension(f, "sample", int(sizes.sum()))
        for key in fields:
            parts = [c.data[key] if key in c.data else np.full(c.data["time"].size, np.nan) for c in cases if c.data is not None]
            ds = f.create_dataset(key, data=np.concatenate(parts) if parts else np.zeros(0))
            ds.dims[0].attach_scale(sample)
        f.attrs["complete"] = np.int8(1)
    return name


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


class Shelf:
    """The cases each stored file holds (read once per file), to verify rows and rebuild lost ones."""

    #: files whose case lists are kept: the cases are met in order, a few files at a time
    KEEP = 8

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._files: dict[str, dict[int, tuple[int, str]] | None] = {}

    def cases(self, name: str) -> dict[int, tuple[int, str]] | None:
        """case number -> (position, id) in a stored file; None if it is missing, damaged or incomplete."""
        if name in self._files:
            self._files[name] = self._files.pop(name)  # the most recently used last
        else:
            while len(self._files) >= self.KEEP:
                del self._files[next(iter(self._files))]
            self._files[name] = _read_cases(self.folder / name)
        return self._files[name]

    def holds(self, name: str, number: int, identity: str) -> bool:
        found = (self.cases(name) or {}).get(number)
        return found is not None and found[1] == identity

    def row(self, name: str, number: int) -> dict[str, Any]:
        """The index row stored with a case (a shard keeps it whole, the study file as its columns)."""
        import h5py

        position, _ = self.cases(name)[number]
        with h5py.File(self.folder / name, "r") as f:
            if "row" in f:
                return json.loads(f["row"].asstr()[position])
            row = {}
            for key, ds in f.items():
                if isinstance(ds, h5py.Dataset) and ds.ndim == 1 and ds.shape[0] == f["case"].shape[0] and key not in ("row_size",):
                    value = ds[position]
                    row[key] = value.decode() if isinstance(value, bytes) else ("" if isinstance(value, float) and np.isnan(value) else value)
            row["case"] = int(row["case"])
            return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}

    def scan(self) -> dict[int, list[tuple[str, str]]]:
        """Every verified stored file's cases: number -> [(file, id)], for cases whose rows were lost."""
        found: dict[int, list[tuple[str, str]]] = {}
        names = [f"{SHARDS}/{p.name}" for p in sorted((self.folder / SHARDS).glob("shard*.h5"))]
        for name in names + [STUDY_FILE]:
            for number, (_, identity) in (self.cases(name) or {}).items():
                found.setdefault(number, []).append((name, identity))
        return found


def _read_cases(path: Path) -> dict[int, tuple[int, str]] | None:
    if not path.is_file() or path.stat().st_size == 0:
        return None
    try:
        import h5py

        with h5py.File(path, "r") as f:
            if not f.attrs.get("complete") or "row_size" not in f or "time" not in f:
                return None
            numbers = f["case"][()]
            ids = f["case_id" if "case_id" in f else "id"].asstr()[()]
            if int(f["row_size"][()].sum()) != f["time"].shape[0]:
                return None
            return {int(n): (i, str(cid)) for i, (n, cid) in enumerate(zip(numbers, ids))}
    except (OSError, KeyError, ValueError):
        return None


class ColumnWriter:
    """Per-case columns appended a block of rows at a time (numbers as float, the rest as text), so that
    writing the index of 100,000 cases holds one block, not the study."""

    BLOCK = 4096

    def __init__(self, f, columns: list[str], numeric: set[str], case_scale=None):
        import h5py

        self.f, self.columns, self.numeric = f, columns, numeric
        self.text = h5py.string_dtype("utf-8")
        self.block: dict[str, list] = {c: [] for c in columns}
        self.n = 0
        self.datasets = {}
        for c in columns:
            kind = dict(dtype="f8") if c in numeric else dict(dtype=self.text)
            self.datasets[c] = f.create_dataset(c, shape=(0,), maxshape=(None,), chunks=(self.BLOCK,), **kind)

    def add(self, row: dict[str, Any]) -> None:
        for c in self.columns:
            self.block[c].append(row.get(c, ""))
        if len(self.block[self.columns[0]]) >= self.BLOCK:
            self.flush()

    def flush(self) -> None:
        m = len(self.block[self.columns[0]])
        if not m:
            return
        for c, ds in self.datasets.items():
            ds.resize((self.n + m,))
            values = self.block[c]
            ds[self.n : self.n + m] = _floats(values) if c in self.numeric else np.array([str(v) for v in values], dtype=object)
            values.clear()
        self.n += m

    def close(self, scale_name: str = "case"):
        """Flush, make `scale_name` the dimension scale and attach every other column to it."""
        self.flush()
        scale = self.datasets[scale_name]
        scale.make_scale(scale_name)
        for c, ds in self.datasets.items():
            if c != scale_name:
                ds.dims[0].attach_scale(scale)
        return scale


def merge(folder: Path, rows: Iterable[dict[str, Any]], columns: list[str], numeric: set[str], attrs: dict[str, Any]) -> Path:
    """Write study.h5 from the rows in case order (each row's `file` says where its case's samples are).

    Samples are copied in runs of consecutive cases from one source, COPY_CHUNK at a
    time, and the per-case columns a block at a time: memory does not grow with the
    study. The study file appears whole, then replaces the old one (which may be a source).
    """
    import h5py

    dest = folder / STUDY_FILE
    _check_space(folder)
    shelf = Shelf(folder)
    with atomic_output(dest, overwrite=True) as tmp:
        # A small chunk cache: the copy streams through each chunk once (the default cache is 8 MiB a dataset).
        with h5py.File(tmp, "w", rdcc_nbytes=CHUNK_CACHE) as out, _Sources(folder) as sources:
            table = ColumnWriter(out, ["case"] + [c for c in columns if c != "case"] + ["row_size"], numeric | {"case", "row_size"})
            samples = _SampleWriter(out)
            for row in rows:
                name, number = row.get("file", ""), int(row["case"])
                size = 0
                if name and row.get("status") != "failed" and shelf.holds(name, number, row.get("id", "")):
                    start, size = sources.span(name, shelf.cases(name)[number][0])
                    samples.take(sources, name, start, size)
                table.add({**row, "file": STUDY_FILE if size else "", "row_size": size})
            samples.finish()
            scale = table.close()
            out["row_size"].attrs["sample_dimension"] = "sample"
            out["id"].attrs["long_name"] = "the case's identity: the hash of its resolved protocol"
            out.attrs.update(attrs)
            out.attrs["complete"] = np.int8(1)
            del scale
    return dest


class _Sources:
    """The open stored files a merge copies from, with each one's sample offsets."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.files: dict[str, Any] = {}
        self.offsets: dict[str, np.ndarray] = {}

    def __enter__(self) -> "_Sources":
        return self

    def __exit__(self, *exc) -> None:
        for f in self.files.values():
            f.close()

    #: files kept open at once: each open HDF5 file holds its own caches, and the cases come in order
    OPEN = 4

    def file(self, name: str):
        import h5py

        if name in self.files:
            self.files[name] = self.files.pop(name)  # the most recently used last
            return self.files[name]
        while len(self.files) >= self.OPEN:
            oldest = next(iter(self.files))
            self.files.pop(oldest).close()
        self.files[name] = h5py.File(self.folder / name, "r", rdcc_nbytes=CHUNK_CACHE)
        if name not in self.offsets:
            self.offsets[name] = np.concatenate([[0], np.cumsum(self.files[name]["row_size"][()])])
        return self.files[name]

    def span(self, name: str, position: int) -> tuple[int, int]:
        self.file(name)
        start = int(self.offsets[name][position])
        return start, int(self.offsets[name][position + 1]) - start


class _SampleWriter:
    """Sample datasets appended from runs of consecutive cases of one source."""

    def __init__(self, out):
        self.out = out
        self.n = 0
        self.datasets: dict[str, Any] = {}
        self.run: tuple[str, int, int] | None = None  # source, first sample, samples

    def take(self, sources: _Sources, name: str, start: int, size: int) -> None:
        if self.run and self.run[0] == name and self.run[1] + self.run[2] == start:
            self.run = (name, self.run[1], self.run[2] + size)
            return
        self._copy(sources)
        self.run = (name, start, size)
        self._sources = sources

    def _copy(self, sources: _Sources | None = None) -> None:
        if not self.run or not self.run[2]:
            return
        name, start, count = self.run
        src = (sources or self._sources).file(name)
        for key in SAMPLE_FIELDS:
            if key in src and key not in self.datasets:
                integer = key in ("stage", "cycle")
                self.datasets[key] = self.out.create_dataset(
                    key, shape=(self.n,), maxshape=(None,), chunks=(65536,), dtype="i4" if integer else "f8",
                    compression="gzip", compression_opts=1, shuffle=True, fillvalue=-1 if integer else np.nan,
                )
        for key, ds in self.datasets.items():
            ds.resize((self.n + count,))
            if key in src:
                for k in range(0, count, COPY_CHUNK):
                    m = min(COPY_CHUNK, count - k)
                    ds[self.n + k : self.n + k + m] = src[key][start + k : start + k + m]
        self.n += count
        self.run = None

    def finish(self) -> None:
        self._copy()
        sample = _netcdf_dimension(self.out, "sample", self.n)
        for key, ds in self.datasets.items():
            ds.resize((self.n,))
            unit, long_name = SAMPLE_FIELDS[key]
            ds.attrs.update(units=unit, long_name=long_name)
            ds.dims[0].attach_scale(sample)


def _floats(values: list) -> np.ndarray:
    """Numbers, with NaN for empty or non-numeric cells."""
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):
        try:
            out[i] = float(v) if v != "" else np.nan
        except (TypeError, ValueError):
            pass
    return out


def _check_space(folder: Path) -> None:
    """Before merging: room for a copy of what the shards hold (the merge writes it whole before any is removed)."""
    need = sum(p.stat().st_size for p in (folder / SHARDS).glob("*.h5")) if (folder / SHARDS).is_dir() else 0
    study = folder / STUDY_FILE
    need += study.stat().st_size if study.exists() else 0
    free = shutil.disk_usage(folder).free
    if need > free:
        raise OutputError(
            f"needs about {need / 1e6:.0f} MB to merge the study's shards into {STUDY_FILE}, and {free / 1e6:.0f} MB are free; "
            "free space and continue with --resume",
            file=str(folder),
        )


def remove_shards(folder: Path, keep: set[str] = frozenset()) -> None:
    """Shards that no row needs any more."""
    for path in (folder / SHARDS).glob("*.h5") if (folder / SHARDS).is_dir() else []:
        if f"{SHARDS}/{path.name}" not in keep:
            path.unlink()
    try:
        (folder / SHARDS).rmdir()
    except OSError:
        pass


def open_study(folder: str | Path):
    """A study's results as one xarray dataset: the varied inputs and scalar outputs along `case`,
    every sample along `sample` (`row_size[case]` of them per case, end to end). Read lazily."""
    try:
        import xarray as xr
    except ImportError:
        raise InputError("needs xarray and h5netcdf: pip install 'triaxlab[xarray]'", file="open_study") from None
    path = Path(folder) / STUDY_FILE
    if not path.exists():
        raise InputError(f"holds no {STUDY_FILE}; run the study with triaxlab sweep (or finish it with --resume)", file=str(folder))
    return xr.open_dataset(path, engine="h5netcdf")


def case_samples(dataset, case: int) -> Any:
    """The samples of one case of an open_study dataset, as a dataset along `sample`."""
    sizes = np.asarray(dataset["row_size"].values)
    position = int(np.nonzero(np.asarray(dataset["case"].values) == case)[0][0])
    start = int(sizes[:position].sum())
    return dataset.isel(sample=slice(start, start + int(sizes[position])))


def sorted_rows(journal: Path, columns: list[str]) -> Iterator[dict[str, Any]]:
    """The journal's rows in case order, the last row of each case winning, with memory for one offset a case."""
    import csv
    import io

    # Per case number, where its last row starts and how long it is (-1: no row): two integers a case.
    starts = np.full(1024, -1, dtype=np.int64)
    lengths = np.zeros(1024, dtype=np.int64)
    with open(journal, "rb") as fh:
        header = fh.readline()
        position = fh.tell()
        for line in fh:
            if line.endswith(b"\n"):
                try:
                    number = int(line.split(b",", 1)[0])
                except ValueError:
                    number = -1
                if number >= 0:
                    if number >= starts.size:
                        grow = max(number + 1, 2 * starts.size)
                        starts = np.concatenate([starts, np.full(grow - starts.size, -1, dtype=np.int64)])
                        lengths = np.concatenate([lengths, np.zeros(grow - lengths.size, dtype=np.int64)])
                    starts[number], lengths[number] = position, len(line)
            position += len(line)
        names = next(csv.reader([header.decode("utf-8")]))
        for number in np.nonzero(starts >= 0)[0]:
            start, length = int(starts[number]), int(lengths[number])
            fh.seek(start)
            line = fh.read(length).decode("utf-8")
            values = next(csv.reader(io.StringIO(line)))
            if len(values) != len(names):
                continue
            row = dict(zip(names, values))
            if row.get("status"):
                yield row


def fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
