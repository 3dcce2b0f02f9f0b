"""Running a study: every case in its own HDF5 file, an index of scalar outputs, resumable.

Cases run serially, on a local process pool, or on a dask.distributed cluster
through its standard executor interface (`Client.get_executor()`). Whatever
runs them, the coordinator keeps only a bounded window of cases in flight and
streams each finished row to disk, so its memory does not grow with the study.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from .atomic import atomic_output
from .errors import InputError
from .study import Study

PARTIAL = "index.partial.csv"
BASE_COLUMNS = ("case", "id", "status", "message")


@dataclass(frozen=True)
class CaseJob:
    number: int
    protocol: str
    assignments: tuple[str, ...]
    outdir: str
    quasi_static_rate: float
    n_stages: int


def output_columns(n_stages: int) -> list[str]:
    cols = ["final_axial_strain", "peak_viscous_share"]
    cols += [f"q_end_{i}" for i in range(n_stages)]
    cols += [f"time_to_quasi_static_{i}" for i in range(n_stages)]
    cols += [f"q_jump_{i}" for i in range(1, n_stages)]
    return cols


def run_case(job: CaseJob) -> dict[str, Any]:
    """Run one case (in whichever process) and return its index row. Never raises."""
    from .api import run
    from .protocol import load_protocol

    row: dict[str, Any] = {"case": job.number, "id": "", "status": "failed", "message": ""}
    try:
        proto = load_protocol(job.protocol, list(job.assignments))
        row["id"] = case_id(proto)
        result = run(proto)
        result.write_hdf5(Path(job.outdir) / f"{row['id']}.h5", overwrite=True)
        row.update(scalar_outputs(result, job.n_stages, job.quasi_static_rate))
        row["status"] = "ok" if result.complete else result.status
        row["message"] = result.stopped_reason or ""
    except InputError as exc:
        row["message"] = str(exc)
    except Exception as exc:  # a failing case is recorded, the study goes on
        row["message"] = f"{type(exc).__name__}: {exc}"
    return row


def run_batch(jobs: list[CaseJob]) -> list[dict[str, Any]]:
    """Several cases in one task: a case takes milliseconds, a round trip to a worker about as much."""
    return [run_case(job) for job in jobs]


def _batches(jobs: Iterable[CaseJob], size: int) -> Iterator[list[CaseJob]]:
    batch: list[CaseJob] = []
    for job in jobs:
        batch.append(job)
        if len(batch) >= size:
            yield batch
            batch = []
    if batch:
        yield batch


def case_id(protocol) -> str:
    import hashlib

    return hashlib.sha256(protocol.resolved_json().encode()).hexdigest()[:16]


def scalar_outputs(result, n_stages: int, rate_threshold: float) -> dict[str, float]:
    d = result.data
    out: dict[str, float] = {"final_axial_strain": float(d["axial_strain"][-1])}
    q = np.abs(d["deviatoric_stress"])
    # The viscous share of the first increments from q = 0 is 1 by construction; it is not a regime.
    loaded = q >= 0.05 * q.max() if q.size and q.max() > 0 else np.zeros(q.size, bool)
    out["peak_viscous_share"] = float(np.max(np.abs(d["viscous_stress"][loaded]) / q[loaded])) if loaded.any() else 0.0
    for i in range(n_stages):
        out[f"q_end_{i}"] = math.nan
        out[f"time_to_quasi_static_{i}"] = math.nan
        if i:
            out[f"q_jump_{i}"] = math.nan
    for s in result.stages[:n_stages]:
        out[f"q_end_{s.index}"] = s.q_end
        sel = d["stage"] == s.index
        if s.index and sel.any():
            # Relative jump of q where the stage starts (a rate jump, a load step, a relaxation).
            k = int(np.argmax(sel))
            before = d["deviatoric_stress"][k - 1]
            out[f"q_jump_{s.index}"] = float((d["deviatoric_stress"][k] - before) / before) if before else math.nan
        rate = np.abs(d["shear_strain_rate"][sel])
        t = d["time"][sel]
        if s.kind in ("creep", "stress_rate") and rate.size:
            # From the stage's own start on (stage 0 also holds the isotropic state at rest).
            # An until-condition on this rate is located to 1e-6 relative: count that as reached.
            below = np.nonzero((rate <= rate_threshold * (1 + 1e-6)) & (t > s.start_time))[0]
            if below.size:
                out[f"time_to_quasi_static_{s.index}"] = float(t[below[0]] - s.start_time)
    return out


def _bounded(executor: Executor, fn: Callable, jobs: Iterable, window: int) -> Iterator[dict]:
    """Results as they complete, with at most `window` jobs in flight."""
    pending = set()
    for job in jobs:
        pending.add(executor.submit(fn, job))
        if len(pending) >= window:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for f in done:
            yield f.result()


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


def _read_partial(path: Path) -> dict[int, dict]:
    """Rows already finished, from an interrupted run (a torn last line is ignored)."""
    rows: dict[int, dict] = {}
    if not path.exists():
        return rows
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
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
    """Run every case of `study` into `outdir`; `checkpoint` is called after each case (to stop on a signal).

    With `resume`, a case counts as done only when its row and its result file are
    there; failed cases run again unless `keep_failed`.
    """
    from .protocol import load_protocol

    outdir = Path(outdir)
    partial = outdir / PARTIAL
    index_csv = outdir / "index.csv"
    if (index_csv.exists() or partial.exists()) and not resume:
        raise InputError("holds a study already; pass --resume to continue it, or choose another -o", file=str(outdir))
    outdir.mkdir(parents=True, exist_ok=True)
    cases_dir = outdir / "cases"
    cases_dir.mkdir(exist_ok=True)
    n_stages = len(load_protocol(study.protocol).stages)
    columns = list(BASE_COLUMNS) + list(study.parameters) + output_columns(n_stages)

    finished = _read_partial(partial if partial.exists() else index_csv) if resume else {}
    for stale in cases_dir.glob(".*.part"):
        stale.unlink()  # a half-written case of an interrupted run: it runs again
    # A row counts as done only if its result file is there too (ok and early-stopped runs write one);
    # a failed case is tried again (the disk may have been full), unless the user keeps failures.
    finished = {
        n: r for n, r in finished.items() if (keep_failed and r["status"] == "failed") or (r["status"] != "failed" and (cases_dir / f"{r['id']}.h5").exists())
    }
    if resume and index_csv.exists():
        index_csv.unlink()  # rebuilt below from the rows on disk
    bar = _Progress(study.size, progress)
    new_file = not partial.exists() or not finished
    with open(partial, "w" if new_file else "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        if new_file:
            writer.writeheader()
            for row in finished.values():
                writer.writerow(row)
        params = {}

        def jobs() -> Iterator[CaseJob]:
            for case in study.cases():
                if case.number in finished:
                    bar.update(finished[case.number], skipped=True)
                    continue
                params[case.number] = dict(case.values)
                yield CaseJob(case.number, str(study.protocol), tuple(case.assignments()), str(cases_dir), study.quasi_static_rate, n_stages)

        ran = failed = 0
        executor, closer = _executor(workers, scheduler)
        try:
            if executor is None:
                results: Iterable[dict] = map(run_case, jobs())
            else:
                size = max(1, min(32, study.size // (8 * max(workers, 1))))
                results = (row for batch in _bounded(executor, run_batch, _batches(jobs(), size), window=4 * max(workers, 1)) for row in batch)
            for row in results:
                row.update(params.pop(row["case"], {}))
                writer.writerow(row)
                fh.flush()
                ran += 1
                failed += row["status"] == "failed"
                bar.update(row)
                if checkpoint:
                    checkpoint()
        finally:
            closer()
            bar.close()
    index_h5 = _write_index(partial, index_csv, outdir / "index.h5", columns, study)
    return SweepSummary(study.size, ran, len(finished), failed + sum(r["status"] == "failed" for r in finished.values()), index_csv, index_h5)


@dataclass
class Plan:
    total: int
    invalid: list[tuple[int, str]]

    @property
    def valid(self) -> int:
        return self.total - len(self.invalid)


def plan(study: Study, checkpoint: Callable[[], None] | None = None) -> Plan:
    """Validate every case without running it or writing anything (for --dry-run)."""
    from .protocol import load_protocol

    invalid = []
    total = 0
    for case in study.cases():
        total += 1
        try:
            load_protocol(study.protocol, case.assignments())
        except InputError as exc:
            invalid.append((case.number, str(exc)))
        if checkpoint:
            checkpoint()
    return Plan(total, invalid)


def _executor(workers: int, scheduler: str | None):
    if scheduler:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("needs dask.distributed: pip install 'triaxlab[dask]'", file="--scheduler") from None
        if scheduler == "local":
            cluster = LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)

            def close():
                client.close()
                cluster.close()
        else:
            client = Client(scheduler)
            close = client.close
        return client.get_executor(), close
    if workers <= 1:
        return None, lambda: None
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=workers)
    return pool, pool.shutdown


def _write_index(partial: Path, index_csv: Path, index_h5: Path, columns: list[str], study: Study) -> Path:
    """Sorted by case number: the same study gives the same index however it ran."""
    with open(partial, newline="") as fh:
        rows = sorted((r for r in csv.DictReader(fh) if r.get("status")), key=lambda r: int(r["case"]))
    with atomic_output(index_csv, overwrite=True) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    import h5py

    with atomic_output(index_h5, overwrite=True) as tmp, h5py.File(tmp, "w") as f:
        case = f.create_dataset("case", data=np.array([int(r["case"]) for r in rows], dtype=np.int64))
        case.make_scale("case")
        text = h5py.string_dtype("utf-8")
        for col in columns[1:]:
            values = [r.get(col, "") for r in rows]
            numeric = _as_float(values)
            ds = f.create_dataset(col, data=numeric) if numeric is not None else f.create_dataset(col, data=np.array(values, dtype=object), dtype=text)
            ds.dims[0].attach_scale(case)
        f.attrs.update(study=study.name, protocol=str(study.protocol), parameters=list(study.parameters))
    os.unlink(partial)
    return index_h5


def _as_float(values: list) -> np.ndarray | None:
    try:
        return np.array([float(v) if v != "" else math.nan for v in values], dtype=float)
    except (TypeError, ValueError):
        return None
