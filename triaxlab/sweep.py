"""Running a study: its cases in tasks solved together, an index of scalar outputs, resumable.

Cases run serially, on a local process pool, or on a dask.distributed cluster
through its standard executor interface (`Client.get_executor()`). Each task
solves its cases as one batch and writes them as one shard; when the study ends,
one study file presents the shards as one (study_store). Whatever runs them, the
coordinator keeps only a bounded window of tasks in flight and streams each
finished row to disk, so its memory does not grow with the study.
"""

from __future__ import annotations

import csv
import errno
import io
import math
import os
import stat
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from .atomic import atomic_output
from .errors import OUTPUT_FULL, InputError, OutputError
from .stages import KINDS
from .study import Study

PARTIAL = "index.partial.csv"
BASE_COLUMNS = ("case", "id", "status", "message", "file")


@dataclass(frozen=True)
class CaseJob:
    number: int
    protocol: str
    assignments: tuple[str, ...]
    outdir: str  # the study folder (shards are written below it)
    quasi_static_rate: float
    n_stages: int


def is_output_column(name: str) -> bool:
    """True for the columns sweep computes (the one definition its pictures and readers use)."""
    import re

    from .result import STAGE_FIGURES

    if name in BASE_COLUMNS or name in ("axial_strain_end", "peak_viscous_share"):
        return True
    stems = ("label", "time_to_quasi_static", "q_jump") + STAGE_FIGURES
    return re.fullmatch(rf"(?:{'|'.join(stems)})_\d+", name) is not None


#: the study's per-stage figures in long form: one row per case and stage
STAGE_TABLE = "stages.csv"
#: the per-stage stems of the index's wide columns, as the long table names its columns
_PER_STAGE = ("label", "time_to_quasi_static", "q_jump")


def write_stage_table(index_csv: Path, dest: Path, parameters: tuple[str, ...] = ()) -> Path:
    """The index's per-stage columns (`<figure>_<i>`) as a long table: case, id, status, the varied inputs, stage,
    then one column per figure, one row per case and stage (a study of many stages stays a narrow table)."""
    import csv
    import re

    from .atomic import atomic_output
    from .result import STAGE_FIGURES

    stems = STAGE_FIGURES + _PER_STAGE
    pattern = re.compile(rf"({'|'.join(stems)})_(\d+)")
    with open(index_csv, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        per_stage = {c: pattern.fullmatch(c) for c in header}
        figures = [stem for stem in stems if any(m and m.group(1) == stem for m in per_stage.values())]
        n = 1 + max((int(m.group(2)) for m in per_stage.values() if m), default=-1)
        fixed = [c for c in ("case", "id", "status") + tuple(parameters) if c in header]
        with atomic_output(dest, overwrite=True) as tmp, open(tmp, "w", newline="", encoding="utf-8") as out:
            writer = csv.writer(out)
            writer.writerow(fixed + ["stage"] + figures)
            for row in reader:
                for i in range(n):
                    values = [row.get(f"{stem}_{i}", "") for stem in figures]
                    if any(v not in ("", "nan") for v in values):
                        writer.writerow([row[c] for c in fixed] + [i] + values)
    return dest


def output_columns(n_stages: int) -> list[str]:
    from .result import STAGE_FIGURES

    cols = ["axial_strain_end", "peak_viscous_share"]
    cols += [f"label_{i}" for i in range(n_stages)]
    cols += [f"{name}_{i}" for i in range(n_stages) for name in STAGE_FIGURES]
    cols += [f"time_to_quasi_static_{i}" for i in range(n_stages)]
    cols += [f"q_jump_{i}" for i in range(1, n_stages)]
    return cols


def run_task(jobs: list[CaseJob]) -> list[dict[str, Any]]:
    """Run several cases (in whichever process) as one batch, write them as one shard, return their rows.

    Never raises: a case that cannot run is a failed row, and a shard that cannot be
    written fails the task's rows (marked fatal when the disk is full).
    """
    from .batch import solve_protocols
    from .study_store import StoredCase, write_shard

    rows: list[dict[str, Any]] = []
    protocols: list = []
    documents: dict[str, Any] = {}
    for job in jobs:
        row: dict[str, Any] = {"case": job.number, "id": "", "status": "failed", "message": "", "file": ""}
        try:
            proto = case_protocol(job.protocol, job.assignments, documents)
            row["id"] = case_id(proto)
            protocols.append(proto)
        except InputError as exc:
            row["message"] = str(exc)
            protocols.append(exc)
        rows.append(row)
    stored = []
    try:
        batch = solve_protocols(protocols)
        for i, (job, row) in enumerate(zip(jobs, rows)):
            data = None
            if batch.status[i] == "failed":
                row["message"] = row["message"] or batch.message[i]
            else:
                result = batch.result(i, provenance=False)
                row.update(scalar_outputs(result, job.n_stages, job.quasi_static_rate))
                row["status"] = "ok" if result.complete else result.status
                row["message"] = result.stopped_reason or ""
                data = result.data
            stored.append(StoredCase(job.number, row["id"], row, data))
        name = write_shard(Path(jobs[0].outdir), stored)
        for row in rows:
            row["file"] = name
    except OSError as exc:
        for row in rows:
            row.update(status="failed", message=f"could not write the task's shard: {exc.strerror or exc}", file="", fatal=exc.errno in OUTPUT_FULL)
    except Exception as exc:  # a failing task is recorded, the study goes on
        for row in rows:
            if row["status"] != "failed" or not row["message"]:
                row.update(status="failed", message=f"{type(exc).__name__}: {exc}", file="")
    for row in rows:
        for key, value in row.items():
            # One line a row: the journal is read back by line.
            if isinstance(value, str) and ("\n" in value or "\r" in value):
                row[key] = value.replace("\r", " ").replace("\n", "; ")
    return rows


class _TaskSizes:
    """Tasks that take about TARGET seconds each: big enough for batching to pay, small enough for
    progress and for what an interrupt loses; never more than the study's size / MAX_SHARDS."""

    TARGET = 2.0
    MAX_SHARDS = 80

    def __init__(self, total: int, workers: int):
        self.cap = max(1, math.ceil(total / self.MAX_SHARDS))
        self.first = max(1, min(8, self.cap, math.ceil(total / (4 * max(workers, 1)))))
        self.per_case: float | None = None

    def next(self) -> int:
        if self.per_case is None:
            return self.first
        return int(min(self.cap, max(1, self.TARGET / max(self.per_case, 1e-6))))

    def measured(self, cases: int, seconds: float) -> None:
        each = seconds / max(cases, 1)
        self.per_case = each if self.per_case is None else 0.5 * (self.per_case + each)


def _tasks(jobs: Iterable[CaseJob], sizes: _TaskSizes) -> Iterator[list[CaseJob]]:
    task: list[CaseJob] = []
    want = sizes.next()
    for job in jobs:
        task.append(job)
        if len(task) >= want:
            yield task
            task = []
            want = sizes.next()
    if task:
        yield task


def _timed_task(jobs: list[CaseJob]) -> tuple[list[dict[str, Any]], float]:
    start = time.perf_counter()
    rows = run_task(jobs)
    return rows, time.perf_counter() - start


def case_protocol(path: str, assignments: tuple[str, ...] | list[str], documents: dict | None = None):
    """load_protocol(path, assignments), the base file read once for all the cases that share `documents`."""
    from .protocol import protocol_from_document
    from .yamlsource import load_file

    documents = {} if documents is None else documents
    if path not in documents:
        documents[path] = (load_file(path), Path(path).resolve().parent)
    doc, base_dir = documents[path]
    return protocol_from_document(doc, list(assignments), None, base_dir=base_dir)


def case_id(protocol) -> str:
    """The case's identity: a hash of what its results depend on (Protocol.identity), not of its text."""
    import hashlib
    import json

    return hashlib.sha256(json.dumps(protocol.identity(), sort_keys=True, default=str).encode()).hexdigest()[:16]


def scalar_outputs(result, n_stages: int, rate_threshold: float) -> dict[str, float]:
    d = result.data
    out: dict[str, Any] = {"axial_strain_end": float(d["axial_strain"][-1])}
    q = np.abs(d["deviatoric_stress"])
    # The viscous share of the first increments from q = 0 is 1 by construction; it is not a regime.
    loaded = q >= 0.05 * q.max() if q.size and q.max() > 0 else np.zeros(q.size, bool)
    out["peak_viscous_share"] = float(np.max(np.abs(d["viscous_stress"][loaded]) / q[loaded])) if loaded.any() else 0.0
    for i in range(n_stages):
        out[f"time_to_quasi_static_{i}"] = math.nan
        if i:
            out[f"q_jump_{i}"] = math.nan
    for s, figures in zip(result.stages[:n_stages], result.stage_figures()):
        out[f"label_{s.index}"] = s.label
        out.update({f"{name}_{s.index}": value for name, value in figures.items()})
        sel = result.stage_samples(s.index)
        if s.index and sel.size:
            # Relative jump of q where the stage starts (a rate jump, a load step, a relaxation).
            k = int(sel[0])
            before = d["deviatoric_stress"][k - 1]
            out[f"q_jump_{s.index}"] = float((d["deviatoric_stress"][k] - before) / before) if before else math.nan
        rate = np.abs(d["shear_strain_rate"][sel])
        t = d["time"][sel]
        if KINDS[s.kind].stress_controlled and rate.size:
            # From the stage's own start on (stage 0 also holds the isotropic state at rest).
            # An until-condition on this rate is located to 1e-6 relative: count that as reached.
            below = np.nonzero((rate <= rate_threshold * (1 + 1e-6)) & (t > s.start_time))[0]
            if below.size:
                out[f"time_to_quasi_static_{s.index}"] = float(t[below[0]] - s.start_time)
    return out


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.monotonic()
        self.done = self.failed = 0

    def update(self, row: dict, skipped: bool = False) -> None:
        self.done += 1
        self.failed += row["status"] == "failed"
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        eta = f"{left:.0f} s" if math.isfinite(left) else "?"
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} done, {self.failed} failed, {eta} left ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


@dataclass
class SweepSummary:
    total: int
    ran: int
    skipped: int
    failed: int
    index_csv: Path
    index_h5: Path | None
    changed: int = 0  # cases run again because their inputs or the base protocol changed
    sensitivity: Path | None = None  # a Saltelli study's sensitivity.csv
    notes: list[str] = field(default_factory=list)  # what the sensitivity analysis left out, and why


def _read_partial(path: Path) -> dict[int, dict]:
    """Rows already finished, from the journal of an interrupted run.

    The journal is appended a row at a time; a crash or a full disk can leave a
    torn last line, which is dropped (its case is verified or run again).
    """
    rows: dict[int, dict] = {}
    if path.is_symlink():
        raise InputError(f"{path.name} is a symbolic link, not the study's own file; remove it and run again", file=str(path.parent))
    if not path.exists():
        return rows
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("is damaged (not text); remove it and run the study again with --resume", file=str(path)) from None
    header = text.split("\n", 1)[0].split(",")
    if header[: len(BASE_COLUMNS)] != list(BASE_COLUMNS):
        raise InputError("is not a study index (its header is not case,id,status,...); remove it or choose another -o", file=str(path))
    for row in csv.DictReader(io.StringIO(text)):
        if None in row or any(v is None for v in row.values()):
            continue  # a row with a missing or extra field
        try:
            n = int(row["case"])
        except (TypeError, ValueError, KeyError):
            continue
        if row.get("status") in (None, ""):
            continue
        rows[n] = row
    return rows


def sweep(
    study: Study,
    outdir: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    keep_failed: bool = False,
    progress: bool = True,
    checkpoint: Callable[[], None] | None = None,
) -> SweepSummary:
    """Run every case of `study` into `outdir`; `checkpoint` is called after each task (to stop on a signal).

    The folder is locked for the life of the sweep. With `resume`, a case counts as
    done only when its row's id is the case's current id (the hash of its resolved
    protocol) and the file its row names holds it with that id; every other case runs
    again, failed ones too unless `keep_failed`.
    """
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise InputError("exists and is not a folder; a study writes a folder: choose another -o", file=str(outdir))
    index = outdir / "index.csv"
    if index.exists() and not index.is_file():
        raise InputError("is not a file (a study's index is one); remove it, or choose another -o", file=str(index))
    created = not outdir.exists()
    outdir.mkdir(parents=True, exist_ok=True)
    try:
        with StudyLock(outdir):
            return _sweep_locked(study, outdir, workers, scheduler, resume, keep_failed, progress, checkpoint)
    except InputError:
        # Refused before any case ran (an unreachable scheduler): a folder this sweep made is not left behind.
        if created:
            _remove_if_untouched(outdir)
        raise


def _remove_if_untouched(outdir: Path) -> None:
    """Remove a study folder that holds nothing but the lock and an empty shards folder."""
    from .study_store import SHARDS

    entries = {p.name for p in outdir.iterdir()}
    if not entries <= {StudyLock.NAME, SHARDS}:
        return
    shards = outdir / SHARDS
    if shards.is_dir() and not shards.is_symlink() and not any(shards.iterdir()):
        shards.rmdir()
    lock = outdir / StudyLock.NAME
    if lock.is_file() and not lock.is_symlink():
        lock.unlink()
    if not any(outdir.iterdir()):
        outdir.rmdir()


def _sweep_locked(study, outdir, workers, scheduler, resume, keep_failed, progress, checkpoint) -> SweepSummary:
    from .study_store import SHARDS, Shelf

    partial = outdir / PARTIAL
    index_csv = outdir / "index.csv"
    if (index_csv.exists() or partial.exists()) and not resume:
        raise InputError("holds a study already; pass --resume to continue it, or choose another -o", file=str(outdir))
    (outdir / SHARDS).mkdir(exist_ok=True)
    documents: dict = {}  # the base protocol, read once for every case the coordinator checks

    def current_id(assignments: tuple) -> str | None:
        """The id a case has now; None if its inputs are refused now."""
        try:
            return case_id(case_protocol(str(study.protocol), assignments, documents))
        except InputError:
            return None

    n_stages = len(case_protocol(str(study.protocol), (), documents).stages)
    columns = list(BASE_COLUMNS) + list(study.parameters) + output_columns(n_stages)

    journal = _read_partial(partial if partial.exists() else index_csv) if resume else {}
    for stale in (outdir / SHARDS).glob(".*.part"):
        stale.unlink()  # a half-written shard of an interrupted run: its cases run again
    shelf = Shelf(outdir)
    # Cases finished in shards whose rows never reached the journal (a crash, a signal between the two).
    unrecorded = shelf.scan() if resume else {}
    # The executor first: an unreachable scheduler must leave the folder as it was.
    executor, closer = _executor(workers, scheduler)
    bar = _Progress(study.size, progress)
    changed = 0
    finished: dict[int, dict] = {}
    # The journal is rewritten with the verified rows only: a torn or stale row never survives.
    with atomic_output(partial, overwrite=True) as tmp, open(tmp, "w", newline="") as fh:
        csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore").writeheader()
    with os.fdopen(open_own_file(partial, os.O_WRONLY | os.O_APPEND), "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        params = {}

        def jobs() -> Iterator[CaseJob]:
            nonlocal changed
            for case in study.cases():
                assignments = tuple(case.assignments())
                row = journal.pop(case.number, None)
                if row is not None:
                    status = _still_done(row, current_id(assignments) if row["status"] != "failed" else None, shelf, keep_failed)
                    if status == "done":
                        finished[case.number] = row
                        writer.writerow(row)
                        bar.update(row, skipped=True)
                        continue
                    changed += status == "changed"
                elif case.number in unrecorded:
                    rebuilt = _rebuilt_row(case.number, unrecorded.pop(case.number), current_id(assignments), shelf)
                    if rebuilt is not None:
                        rebuilt.update(dict(case.values))
                        finished[case.number] = rebuilt
                        writer.writerow(rebuilt)
                        bar.update(rebuilt, skipped=True)
                        continue
                params[case.number] = dict(case.values)
                yield CaseJob(case.number, str(study.protocol), assignments, str(outdir), study.quasi_static_rate, n_stages)

        ran = failed = 0
        window = None
        sizes = _TaskSizes(study.size, workers)
        try:
            if executor is None:
                results: Iterable = map(_timed_task, _tasks(jobs(), sizes))
            else:
                window = _Window(executor, _timed_task, _tasks(jobs(), sizes), 4 * max(workers, 1))
                results = window
            for rows, seconds in results:
                sizes.measured(len(rows), seconds)
                for row in rows:
                    row.update(params.pop(row["case"], {}))
                    writer.writerow(row)
                fh.flush()
                for row in rows:
                    if row.pop("fatal", False):
                        # A full disk fails every case the same way: stop instead of flooding the index.
                        raise OutputError(f"{row['message']}; free space and continue with --resume", file=str(outdir))
                    ran += 1
                    failed += row["status"] == "failed"
                    bar.update(row)
                if checkpoint:
                    checkpoint()
        except BaseException:
            # Interrupted: the tasks that finished meanwhile are recorded, so --resume need not redo them.
            if window is not None:
                for rows, _ in window.finished():
                    for row in rows:
                        row.pop("fatal", None)
                        row.update(params.pop(row["case"], {}))
                        writer.writerow(row)
                fh.flush()
            closer(aborted=True)
            raise
        else:
            closer(aborted=False)
        finally:
            bar.close()
    index_h5 = _finish(partial, index_csv, outdir, columns, study)
    try:
        # Made from the index alone: lost to a full disk, they are made again by --resume (every case is done).
        write_stage_table(index_csv, outdir / STAGE_TABLE, study.parameters)
        sensitivity, notes = _sensitivity(study, outdir, index_csv, columns) if study.sensitivity else (None, [])
    except OSError as exc:
        from .errors import output_error

        raise output_error(exc, outdir) from None
    return SweepSummary(
        study.size, ran, len(finished), failed + sum(r["status"] == "failed" for r in finished.values()), index_csv, index_h5, changed,
        sensitivity=sensitivity, notes=notes,
    )


def _sensitivity(study: Study, outdir: Path, index_csv: Path, columns: list[str]) -> tuple[Path, list[str]]:
    """Sobol' indices of every numeric output of a finished Saltelli study (sensitivity.py)."""
    import csv

    from .sensitivity import write_sensitivity

    with open(index_csv, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    outputs = [c for c in columns if is_output_column(c) and c not in BASE_COLUMNS and not c.startswith("label_")]
    return write_sensitivity(outdir, [path for path, *_ in study.ranges], rows, outputs, seed=int(study.sample.get("seed", 0)))


def _still_done(row: dict, current: str | None, shelf, keep_failed: bool) -> str:
    """'done', 'changed' (the case's inputs or the base protocol differ now: its current id is not the row's),
    or 'redo'."""
    from .laws import StageStatus

    if row["status"] == "failed":
        return "done" if keep_failed else "redo"
    if row["status"] not in set(StageStatus):
        return "redo"  # not a status a finished case has (a 'planned' edited in, a typo): run it
    if current is None:
        return "redo"
    if current != row["id"]:
        return "changed"
    return "done" if shelf.holds(row.get("file", ""), int(row["case"]), row["id"]) else "redo"


def _rebuilt_row(number: int, stored: list[tuple[str, str]], current: str | None, shelf) -> dict | None:
    """A case's row from the shard that holds it with its current inputs, where its row was lost."""
    for name, identity in stored:
        if current is not None and identity == current:
            row = shelf.row(name, number)
            row["file"] = name
            return row
    return None


def _finish(partial: Path, index_csv: Path, outdir: Path, columns: list[str], study: Study) -> Path:
    """Write study.h5 (a view of the shards), then the index sorted by case number, then drop unused shards.

    Each step's output appears whole before the next starts, and the journal goes
    last: a crash at any point leaves what --resume needs. Memory stays bounded:
    the rows are read back from the journal one at a time, in case order.
    """
    from .study_store import link, remove_shards, sorted_rows

    numeric = _numeric_columns(columns, study)
    attrs = dict(study=study.name, protocol=str(study.protocol), parameters=list(study.parameters))
    index_h5 = outdir / "index.h5"
    try:
        # One pass over the journal: each row goes to the study file and to the index as it is read.
        with _IndexWriter(index_csv, index_h5, columns, study) as index:
            _, used = link(outdir, sorted_rows(partial, columns), columns, numeric, attrs, sink=index.add, index=index.f, expected=study.size)
    except (OSError, RuntimeError) as exc:
        from .errors import OUTPUT_FULL, OutputError, output_error, storage_errno

        code = storage_errno(exc)
        if code is not None:
            # The journal and every finished case's shard are kept: --resume writes the index once space is back.
            raise OutputError(
                f"could not write the study's index: {os.strerror(code)}; every finished case is kept "
                "(its journal and shards): free space and continue with --resume",
                file=str(outdir),
            ) from None
        if isinstance(exc, OSError):
            raise output_error(exc, outdir) from None
        raise
    os.unlink(partial)
    remove_shards(outdir, keep=used)
    return index_h5


def _numeric_columns(columns: list[str], study: Study) -> set[str]:
    dims = dict(study.dimensions)
    text = {"id", "status", "message", "file"} | {c for c in columns if c.startswith("label_")}
    return {c for c in columns if c not in text and (c not in study.parameters or dims.get(c) is not None)}


def open_own_file(path: Path, flags: int) -> int:
    """Open a file of the study's own (its lock, its journal) without following a link in its place: whoever
    can write into a shared study folder must not make a sweep truncate or append to a file elsewhere."""
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP or Path(path).is_symlink():
            raise InputError(f"{Path(path).name} is a symbolic link, not the study's own file; remove it and run again", file=str(Path(path).parent)) from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise InputError(f"{Path(path).name} is not a regular file; remove it and run again", file=str(Path(path).parent))
    return fd


class StudyLock:
    """An exclusive lock on a study folder for the life of a sweep; a second sweep is told who holds it."""

    NAME = ".triaxlab-sweep.lock"

    def __init__(self, folder: Path):
        self.path = Path(folder) / self.NAME
        self.fd: int | None = None

    def __enter__(self) -> "StudyLock":
        import fcntl
        import socket

        fd = open_own_file(self.path, os.O_RDWR | os.O_CREAT)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise InputError(f"is in use by another sweep ({holder}); wait for it to finish, or choose another -o", file=str(self.path.parent)) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}".encode(), 0)
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            os.ftruncate(self.fd, 0)
            os.close(self.fd)  # closing releases the lock
            self.fd = None


class _Window:
    """Results as they complete, with at most `size` jobs in flight; what finished can be collected on the way out."""

    def __init__(self, executor: Executor, fn: Callable, jobs: Iterable, size: int):
        self.executor, self.fn, self.jobs, self.size = executor, fn, jobs, size
        self.pending: set = set()

    def __iter__(self):
        for job in self.jobs:
            self.pending.add(self.executor.submit(self.fn, job))
            if len(self.pending) >= self.size:
                yield from self._collect()
        while self.pending:
            yield from self._collect()

    def _collect(self):
        done, self.pending = wait(self.pending, return_when=FIRST_COMPLETED)
        for f in done:
            yield f.result()

    def finished(self) -> list:
        """The results already done among the jobs in flight; the rest are cancelled."""
        out = []
        for f in list(self.pending):
            if f.done() and not f.cancelled() and f.exception() is None:
                out.append(f.result())
            else:
                f.cancel()
        self.pending = set()
        return out


@dataclass
class Plan:
    total: int
    invalid: list[tuple[int, str]]

    @property
    def valid(self) -> int:
        return self.total - len(self.invalid)


def plan(study: Study, checkpoint: Callable[[], None] | None = None) -> Plan:
    """Validate every case without running it or writing anything (for --dry-run)."""
    invalid = []
    total = 0
    documents: dict = {}
    for case in study.cases():
        total += 1
        try:
            case_protocol(str(study.protocol), case.assignments(), documents)
        except InputError as exc:
            invalid.append((case.number, str(exc)))
        if checkpoint:
            checkpoint()
    return Plan(total, invalid)


#: the workers of a local Dask cluster: they keep up to 64 MiB of memory they free (Dask's default hands back
#: every block over 64 KiB, and the large temporaries of a batch are then paged in afresh each time: tasks
#: ran about 1.4x slower), and skip the statistical profiler that only the dashboard (off here) would show
LOCAL_CLUSTER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": 64 * 2**20,
    "distributed.worker.profile.enabled": False,
}


def _executor(workers: int, scheduler: str | None):
    if scheduler:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("needs dask.distributed: pip install 'triaxlab[dask]'", file="--scheduler") from None
        if scheduler == "local":
            import dask

            with dask.config.set(LOCAL_CLUSTER_CONFIG):
                cluster = LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)

            def close(aborted: bool = False):
                client.close()
                cluster.close()
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                # A malformed address (ValueError) is the input's fault as much as an unreachable one.
                raise InputError(f"cannot reach a dask scheduler at {scheduler!r} ({exc}); start one (dask scheduler) or check the address", file="--scheduler") from None

            def close(aborted: bool = False):
                client.close()

        return client.get_executor(), close
    if workers <= 1:
        return None, lambda aborted=False: None
    from .pool import worker_pool

    pool = worker_pool(workers)

    def close(aborted: bool = False):
        if aborted:
            # On a signal, cases in flight are dropped at once (their temporary files never become
            # results): the coordinator exits in well under a second instead of draining the pool.
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
        pool.shutdown(wait=not aborted, cancel_futures=True)

    return pool, close


class _IndexWriter:
    """index.csv from rows in case order, and index.h5 open to receive the same columns (`f`);
    they appear when it closes."""

    def __init__(self, index_csv: Path, index_h5: Path, columns: list[str], study: Study):
        self.paths, self.columns, self.study = (index_csv, index_h5), columns, study
        # The varied inputs as a person reads them (25000, not 24999.999999999993); index.h5 keeps them as generated.
        self.shown = [c in study.parameters for c in columns]

    def __enter__(self) -> "_IndexWriter":
        import contextlib

        import h5py

        from .study_store import CHUNK_CACHE, LIBVER

        index_csv, index_h5 = self.paths
        self.stack = contextlib.ExitStack()
        # Entered in this order, renamed in the reverse: index.h5 first, then index.csv (which marks a finished study).
        tmp_csv = self.stack.enter_context(atomic_output(index_csv, overwrite=True))
        tmp_h5 = self.stack.enter_context(atomic_output(index_h5, overwrite=True))
        self.f = self.stack.enter_context(h5py.File(tmp_h5, "w", rdcc_nbytes=CHUNK_CACHE, libver=LIBVER))
        fh = self.stack.enter_context(open(tmp_csv, "w", newline=""))
        self.writer = csv.writer(fh)
        self.writer.writerow(self.columns)
        return self

    def add(self, row: dict) -> None:
        self.writer.writerow([_shown(row.get(c, "")) if shown else row.get(c, "") for c, shown in zip(self.columns, self.shown)])

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self.f.attrs.update(study=self.study.name, protocol=str(self.study.protocol), parameters=list(self.study.parameters))
            # Each column's one quantity and unit, read by every picture and export of the study.
            from .index_columns import QUANTITIES, input_quantity, output_quantity

            dims = dict(self.study.dimensions)
            for c in self.columns:
                if c in self.f:
                    name = input_quantity(c, dims.get(c)) if c in self.study.parameters else (output_quantity(c) or "number")
                    self.f[c].attrs["quantity"] = name
                    self.f[c].attrs["units"] = QUANTITIES[name].si
        self.stack.__exit__(*exc)


def _shown(value: str) -> str:
    try:
        return f"{float(value):.12g}"
    except ValueError:
        return value
