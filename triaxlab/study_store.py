"""A study's results in few files: one shard per task, and one study file that presents them as one.

A shard holds its task's cases end to end in the contiguous ragged layout of
netCDF's CF conventions: every sample dataset runs along one `sample` dimension,
compressed, and `row_size[case]` says how many samples each case has (a case
that failed has none). A shard appears whole or not at all (written beside its
name, then renamed) and says which cases it holds and with which inputs
(`case_id`, the hash of each case's resolved protocol), so a half-written or
stale shard is never taken for a result.

`study.h5` holds the index's columns along `case`, and every sample dataset as
an HDF5 virtual dataset: the cases in case order, each range read from the shard
that holds it (named relative to the study folder, so the folder can move). No
sample is copied, so finishing a study takes the same time however large it is,
and `open_study` gives inputs, scalar outputs and samples as one xarray dataset.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

from .atomic import atomic_hdf5, atomic_output
from .errors import InputError
from .result import DATASETS, OPTIONAL_DATASETS

SHARDS = "shards"
STUDY_FILE = "study.h5"
def sample_fields() -> dict[str, tuple[str, str]]:
    """The sample datasets a study may hold, in the order they are written, with (unit, meaning): the result's,
    every registered law's own, and the optional ones."""
    from .laws import LAWS

    laws = {d.name: (d.unit, d.meaning) for law in LAWS.values() for d in law.datasets + law.state}
    return {**DATASETS, **laws, **OPTIONAL_DATASETS}
#: samples in one compressed chunk of a shard
CHUNK_SAMPLES = 65536
#: bytes of chunk cache per dataset of the files written a block at a time (HDF5's default is 8 MiB a dataset)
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
    fields = [k for k in sample_fields() if any(c.data is not None and k in c.data for c in cases)]
    text = h5py.string_dtype("utf-8")
    with atomic_hdf5(dest, overwrite=True) as f:
        case = f.create_dataset("case", data=np.array([c.number for c in cases], dtype=np.int64))
        case.make_scale("case")
        for key, values in (("case_id", [c.identity for c in cases]), ("row", [json.dumps(c.row, default=_plain) for c in cases])):
            f.create_dataset(key, data=np.array(values, dtype=object), dtype=text).dims[0].attach_scale(case)
        f.create_dataset("row_size", data=sizes).dims[0].attach_scale(case)
        sample = _netcdf_dimension(f, "sample", int(sizes.sum()))
        total = int(sizes.sum())
        packing = {"chunks": (min(total, CHUNK_SAMPLES),), "compression": "gzip", "compression_opts": 1, "shuffle": True} if total else {}
        for key in fields:
            parts = [c.data[key] if key in c.data else np.full(c.data["time"].size, np.nan) for c in cases if c.data is not None]
            ds = f.create_dataset(key, data=np.concatenate(parts) if parts else np.zeros(0), **packing)
            ds.dims[0].attach_scale(sample)
        f.attrs["complete"] = np.int8(1)
    return name


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


@dataclass
class StoredFile:
    """What a complete stored file holds: case number -> (position, id), where each case's samples start
    (`offsets[position]`, with the total last), and which sample datasets it has."""

    cases: dict[int, tuple[int, str]]
    offsets: np.ndarray
    keys: frozenset[str]


class Shelf:
    """The cases each stored file holds (read once per file), to verify rows and rebuild lost ones."""

    #: files whose case lists are kept: the cases are met in order, a few files at a time
    KEEP = 8

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._files: dict[str, StoredFile | None] = {}

    def stored(self, name: str) -> StoredFile | None:
        """What a stored file holds; None if it is missing, damaged or incomplete."""
        if name in self._files:
            self._files[name] = self._files.pop(name)  # the most recently used last
        else:
            while len(self._files) >= self.KEEP:
                del self._files[next(iter(self._files))]
            self._files[name] = _read_stored(self.folder / name)
        return self._files[name]

    def cases(self, name: str) -> dict[int, tuple[int, str]] | None:
        """case number -> (position, id) in a stored file; None if it is missing, damaged or incomplete."""
        found = self.stored(name)
        return found.cases if found is not None else None

    def holds(self, name: str, number: int, identity: str) -> bool:
        found = (self.cases(name) or {}).get(number)
        return found is not None and found[1] == identity

    def row(self, name: str, number: int) -> dict[str, Any]:
        """The index row a shard stores with a case."""
        import h5py

        position, _ = self.cases(name)[number]
        with h5py.File(self.folder / name, "r") as f:
            return json.loads(f["row"].asstr()[position])

    def scan(self) -> dict[int, list[tuple[str, str]]]:
        """Every verified stored file's cases: number -> [(file, id)], for cases whose rows were lost."""
        found: dict[int, list[tuple[str, str]]] = {}
        names = [f"{SHARDS}/{p.name}" for p in sorted((self.folder / SHARDS).glob("shard*.h5"))]
        for name in names:
            for number, (_, identity) in (self.cases(name) or {}).items():
                found.setdefault(number, []).append((name, identity))
        return found


def _read_stored(path: Path) -> StoredFile | None:
    if not path.is_file() or path.stat().st_size == 0:
        return None
    try:
        import h5py

        with h5py.File(path, "r") as f:
            if not f.attrs.get("complete") or "row_size" not in f or "time" not in f:
                return None
            numbers = f["case"][()]
            ids = f["case_id" if "case_id" in f else "id"].asstr()[()]
            offsets = np.concatenate([[0], np.cumsum(f["row_size"][()])])
            if int(offsets[-1]) != f["time"].shape[0]:
                return None
            cases = dict(zip(numbers.tolist(), zip(range(numbers.size), map(str, ids.tolist()))))
            return StoredFile(cases, offsets, frozenset(key for key in sample_fields() if key in f))
    except (OSError, KeyError, ValueError):
        return None


#: HDF5 format from 1.8 on: attributes past 64 KiB are stored densely, so a scale attached to thousands of columns
#: (a protocol of hundreds of stages) does not overflow its reference list
LIBVER = ("v108", "latest")


class ColumnWriter:
    """Per-case columns appended a block of rows at a time (numbers as float, the rest as text), so that
    writing the index of 100,000 cases holds one block, not the study.

    `also` lists further (file, columns) to receive the same columns (each a subset of
    `columns`): each block's values are converted once, whatever the files.
    """

    BLOCK = 4096

    def __init__(self, f, columns: list[str], numeric: set[str], also: tuple = (), expected: int | None = None):
        import h5py

        self.columns, self.numeric = columns, numeric
        text = h5py.string_dtype("utf-8")
        # Chunks no larger than the study: a few cases of a protocol with hundreds of stages (thousands of
        # columns) must not each fill a block of 4,096 rows.
        chunk = max(1, min(self.BLOCK, expected if expected else self.BLOCK))
        self.rows: list[dict[str, Any]] = []
        self.n = 0
        self.files: list[dict[str, Any]] = []  # per file: column -> dataset
        for target, names in ((f, columns), *also):
            self.files.append(
                {
                    c: target.create_dataset(c, shape=(0,), maxshape=(None,), chunks=(chunk,), dtype="f8" if c in numeric else text)
                    for c in names
                }
            )

    def add(self, row: dict[str, Any]) -> None:
        # Rows are kept whole and split into columns a block at a time: one pass a column, not one a cell.
        self.rows.append(row)
        if len(self.rows) >= self.BLOCK:
            self.flush()

    def flush(self) -> None:
        m = len(self.rows)
        if not m:
            return
        for c in self.columns:
            values = [row.get(c, "") for row in self.rows]
            block = _floats(values) if c in self.numeric else np.array([str(v) for v in values], dtype=object)
            for datasets in self.files:
                if c in datasets:
                    datasets[c].resize((self.n + m,))
                    datasets[c][self.n : self.n + m] = block
        self.rows.clear()
        self.n += m

    def close(self, scale_name: str = "case") -> None:
        """Flush, make `scale_name` each file's dimension scale and attach every other column to it."""
        self.flush()
        for datasets in self.files:
            scale = datasets[scale_name]
            scale.make_scale(scale_name)
            for c, ds in datasets.items():
                if c != scale_name:
                    ds.dims[0].attach_scale(scale)


def link(
    folder: Path,
    rows: Iterable[dict[str, Any]],
    columns: list[str],
    numeric: set[str],
    attrs: dict[str, Any],
    sink=None,
    index=None,
    expected: int | None = None,
) -> tuple[Path, set[str]]:
    """Write study.h5 from the rows in case order (each row's `file` names the shard that holds its case);
    `sink`, if given, receives each row as written (its `file` empty where no shard holds the case), and
    `index`, an open HDF5 file, the same per-case columns as study.h5.

    The per-case columns are written a block at a time, and each sample dataset is a
    virtual dataset mapping runs of consecutive cases to their shards: memory and time
    do not grow with the samples. Returns the study file and the shards it uses.
    """
    import h5py

    dest = folder / STUDY_FILE
    shelf = Shelf(folder)
    runs: list[list] = []  # [shard, first sample there, samples, first sample in the study]
    fields: dict[str, Any] = {}  # sample dataset -> dtype, from the shards that have it
    lengths: dict[str, int] = {}
    keys: dict[str, set[str]] = {}  # the sample datasets each shard has
    used: set[str] = set()
    n_samples = 0
    with atomic_output(dest, overwrite=True) as tmp:
        with h5py.File(tmp, "w", rdcc_nbytes=CHUNK_CACHE, libver=LIBVER) as out:
            also = ((index, columns),) if index is not None else ()
            table = ColumnWriter(out, ["case"] + [c for c in columns if c != "case"] + ["row_size"], numeric | {"case", "row_size"}, also, expected)
            for row in rows:
                name, number = row.get("file", ""), int(row["case"])
                size = 0
                if name and row.get("status") != "failed" and shelf.holds(name, number, row.get("id", "")):
                    shard = shelf.stored(name)
                    if name not in lengths:
                        lengths[name], keys[name] = int(shard.offsets[-1]), shard.keys
                        if shard.keys - fields.keys():
                            with h5py.File(folder / name, "r") as src:
                                for key in shard.keys - fields.keys():
                                    fields[key] = src[key].dtype
                    position = shard.cases[number][0]
                    start, size = int(shard.offsets[position]), int(shard.offsets[position + 1] - shard.offsets[position])
                    if runs and runs[-1][0] == name and runs[-1][1] + runs[-1][2] == start:
                        runs[-1][2] += size
                    elif size:
                        runs.append([name, start, size, n_samples])
                    used.add(name)
                    n_samples += size
                final = {**row, "file": name if size else ""}
                table.add({**final, "row_size": size})
                if sink is not None:
                    sink(final)
            table.close()
            out["row_size"].attrs["sample_dimension"] = "sample"
            out["id"].attrs["long_name"] = "the case's identity: the hash of its resolved protocol"
            sample = _netcdf_dimension(out, "sample", n_samples)
            for key, dtype in fields.items():
                layout = h5py.VirtualLayout(shape=(n_samples,), dtype=dtype)
                for name, start, count, at in runs:
                    if key not in keys[name]:
                        continue  # left at the fill value (a dataset only some cases have)
                    source = h5py.VirtualSource(name, key, shape=(lengths[name],))
                    # Slicing a source copies it whole: done only where a run is part of its shard.
                    layout[at : at + count] = source if count == lengths[name] else source[start : start + count]
                integer = np.issubdtype(dtype, np.integer)
                ds = out.create_virtual_dataset(key, layout, fillvalue=-1 if integer else np.nan)
                unit, long_name = sample_fields()[key]
                ds.attrs.update(units=unit, long_name=long_name)
                ds.dims[0].attach_scale(sample)
            out.attrs.update(attrs)
            out.attrs["complete"] = np.int8(1)
    return dest, used


def _floats(values: list) -> np.ndarray:
    """Numbers, with NaN for empty or non-numeric cells."""
    try:
        return np.array(values, dtype=float)  # every cell a number or its text: converted at once
    except (TypeError, ValueError):
        pass
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):
        try:
            out[i] = float(v) if v != "" else np.nan
        except (TypeError, ValueError):
            pass
    return out


def remove_shards(folder: Path, keep: set[str] = frozenset()) -> None:
    """Shards that no case needs any more (their cases ran again, or failed)."""
    for path in (folder / SHARDS).glob("*.h5") if (folder / SHARDS).is_dir() else []:
        if f"{SHARDS}/{path.name}" not in keep:
            path.unlink()


def open_study(folder: str | Path):
    """A study's results as one xarray dataset: the varied inputs and scalar outputs along `case`,
    every sample along `sample` (`row_size[case]` of them per case, end to end). Read lazily.

    Parameters
    ----------
    folder: the study's output folder (`triaxlab sweep -o DIR`); its `shards/` must be beside `study.h5`.
    """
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
