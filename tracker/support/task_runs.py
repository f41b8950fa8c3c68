"""Running many independent runs so that nothing finished is lost: a JSON-lines journal, bounded retries
of runs whose worker died, and clean ends (with the partial results) when a Dask cluster goes away.

Each task is `task(spec_dict, key) -> row`, the key an int (a campaign's run index) or a str (a terrain
batch's pair id), the row carrying it as "run"; a run that raises is recorded failed with its reason, a
run whose worker dies is retried alone (so a co-scheduled run is not blamed), a bounded number of times.
Shared by the campaigns (sequencer/evaluation/campaign.py) and `vtt terrain --batch` (ground/terrain_batch.py).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tracker.errors import VttError
from tracker.support.safe_json import json_nesting

RunKey = int | str
Task = Callable[[dict[str, Any], Any], dict[str, Any]]
ProgressFn = Callable[[int, int], None]

MAX_WORKER_DEATHS = 3  # a run that kills its worker this many times is recorded failed, the others go on
NO_WORKER_TIMEOUT_S = 60.0  # a Dask cluster without a worker this long ends the campaign
POLL_S = 1.0
#: a journal is read only within these: a row is one run's summary (a few kB), a journal thousands of them
MAX_JOURNAL_BYTES = 256 * 1024 * 1024
MAX_JOURNAL_LINE_BYTES = 1024 * 1024
MAX_JOURNAL_DEPTH = 16


def failed_row(key: RunKey, reason: str) -> dict[str, Any]:
    """The row of a run that produced no result."""
    return {"run": key, "failed": True, "reason": reason}


def is_failed(row: dict[str, Any]) -> bool:
    return bool(row.get("failed"))


# ----- journal -------------------------------------------------------------------------------------------
class Journal:
    """Rows appended one JSON line each as runs finish; the first line names what it belongs to
    (`identity`: a campaign's spec, a batch's settings); `owner` names that in errors ("campaign").

    Each line goes out in one `os.write` on an O_APPEND descriptor and is fsynced, so a kill leaves at
    most one torn last line, which reading skips. A resumed journal refuses another owner's journal
    with `error` (the caller's VttError subclass, so its CLI exits 2).
    """

    def __init__(self, path: Path, identity: dict[str, Any], *, owner: str = "campaign",
                 error: type[VttError] = VttError) -> None:
        self.path = Path(path)
        self.identity = identity
        self.owner, self.error = owner, error

    def finished(self) -> dict[RunKey, dict[str, Any]]:
        """Rows already recorded (failed ones excluded: a resumed campaign tries them again)."""
        if not self.path.is_file():
            return {}
        size = self.path.stat().st_size
        if size > MAX_JOURNAL_BYTES:
            raise self.error(f"{self.path}: journal of {size} bytes; allowed up to {MAX_JOURNAL_BYTES}")
        rows: dict[RunKey, dict[str, Any]] = {}
        with self.path.open("rb") as fh:
            for k, raw in enumerate(fh):
                item = self._row(raw, k + 1)
                if k == 0:
                    if not isinstance(item, dict) or item.get("journal") != self.identity:
                        raise self.error(f"{self.path}: the journal belongs to another {self.owner} (other "
                                         "settings); remove it or drop --resume")
                    continue
                if isinstance(item, dict) and isinstance(item.get("run"), int | str) and not is_failed(item):
                    rows[item["run"]] = item
        return rows

    def _row(self, raw: bytes, line_no: int) -> Any:
        """One journal line parsed within its limits; None for a line torn by a kill mid-write."""
        if len(raw) > MAX_JOURNAL_LINE_BYTES:
            raise self.error(f"{self.path}:{line_no}: journal line of {len(raw)} bytes; allowed up to "
                             f"{MAX_JOURNAL_LINE_BYTES}")
        text = raw.decode("utf-8", errors="replace")
        if json_nesting(text) > MAX_JOURNAL_DEPTH:
            raise self.error(f"{self.path}:{line_no}: journal line nested deeper than {MAX_JOURNAL_DEPTH}")
        try:
            return json.loads(text)
        except json.JSONDecodeError:
            return None

    def start(self, *, resume: bool) -> None:
        if resume and self.path.is_file() and self.path.stat().st_size > 0:
            with self.path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                torn = fh.read(1) != b"\n"
            if torn:  # end the line a kill cut short, so the next row starts on its own line
                self.append_raw(b"\n")
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps({"journal": self.identity}) + "\n", encoding="utf-8")
        os.replace(tmp, self.path)

    def append(self, row: dict[str, Any]) -> None:
        self.append_raw((json.dumps(row, allow_nan=True) + "\n").encode("utf-8"))

    def append_raw(self, data: bytes) -> None:
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)


@dataclass
class Outcome:
    """Rows by run index (finished or failed) and why the campaign stopped early (None: it did not)."""

    rows: dict[RunKey, dict[str, Any]] = field(default_factory=dict)
    stopped: str | None = None


class _Recorder:
    def __init__(self, total: int, journal: Journal | None, progress: ProgressFn | None,
                 done: dict[RunKey, dict[str, Any]]) -> None:
        self.outcome = Outcome(dict(done))
        self.total, self.journal, self.progress = total, journal, progress

    def record(self, row: dict[str, Any]) -> None:
        self.outcome.rows[row["run"]] = row
        if self.journal is not None:
            self.journal.append(row)
        if self.progress is not None:
            self.progress(len(self.outcome.rows), self.total)


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else ""
    return f"{type(err).__name__}: {text}"[:300] if text else type(err).__name__


# ----- serial --------------------------------------------------------------------------------------------
def run_serial(task: Task, spec_dict: dict[str, Any], todo: Iterable[RunKey], rec: _Recorder) -> Outcome:
    for i in todo:
        try:
            rec.record(task(spec_dict, i))
        except Exception as err:  # one run's failure is that run's row, the campaign goes on
            rec.record(failed_row(i, _reason(err)))
    return rec.outcome


# ----- local process pool --------------------------------------------------------------------------------
#: Thread pools of the native libraries, one thread each in a pool's workers: the pool already gives a
#: process per core, and OpenBLAS's and OpenCV's workers spin while they wait, so two per core make every
#: run slower and the campaign no faster (the pool's own scaling, from 1 to 2 workers on 2 cores).
WORKER_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def single_threaded_worker() -> None:
    """A pool worker's initializer: OpenCV's own thread pool off (the BLAS ones read the environment)."""
    import cv2

    cv2.setNumThreads(1)


class _WorkerEnvironment:
    """The worker thread settings in the environment while workers are spawned, restored after."""

    def __enter__(self) -> None:
        self._saved = {k: os.environ.get(k) for k in WORKER_THREAD_ENV}
        os.environ.update(WORKER_THREAD_ENV)

    def __exit__(self, *exc: object) -> None:
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class ProcessPools:
    """Spawned process pools of `workers` processes kept between `run_pool` calls, so a caller with several
    stages (a terrain batch: describe, then pairs) starts its workers once; a pool that broke is dropped and
    made anew on the next use. Use it as a context manager: the pools shut down at its end."""

    def __init__(self) -> None:
        self._pools: dict[int, Any] = {}

    def get(self, workers: int) -> Any:
        """A live ProcessPoolExecutor of `workers` spawned processes."""
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if workers not in self._pools:
            self._pools[workers] = ProcessPoolExecutor(max_workers=workers, initializer=single_threaded_worker,
                                                       mp_context=multiprocessing.get_context("spawn"))
        return self._pools[workers]

    def drop(self, workers: int, *, broken: bool) -> None:
        pool = self._pools.pop(workers, None)
        if pool is not None:
            pool.shutdown(wait=not broken, cancel_futures=True)

    def close(self) -> None:
        """Shut every pool down without waiting for its workers to end: a worker's interpreter teardown
        (0.3-0.45 s after a campaign's last run, measured on this machine under load) then overlaps
        what the caller does next instead of delaying its results. The pool's own thread still ends
        the workers, and the interpreter joins that thread at exit: no worker outlives the caller."""
        for workers in list(self._pools):
            self._pools.pop(workers).shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> ProcessPools:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_pool(task: Task, spec_dict: dict[str, Any], todo: Iterable[RunKey], rec: _Recorder, *, workers: int,
             pools: ProcessPools | None = None) -> Outcome:
    """A spawned process pool (`pools`' if given, else one of its own), recreated when a worker dies; the
    runs that were in flight then are retried one at a time, so the run that kills its worker is the one
    charged. Workers run their native libraries single-threaded (`WORKER_THREAD_ENV`: the environment
    is set while they are spawned, on demand as runs are submitted)."""
    with _WorkerEnvironment(), ProcessPools() as own:
        return _pool_loop(task, spec_dict, list(todo), rec, workers=workers, kept=own if pools is None else pools)


def _pool_loop(task: Task, spec_dict: dict[str, Any], queue: list[RunKey], rec: _Recorder, *, workers: int,
               kept: ProcessPools) -> Outcome:
    from concurrent.futures import FIRST_COMPLETED, Future, wait
    from concurrent.futures.process import BrokenProcessPool

    suspects: list[RunKey] = []  # in flight when a worker died: rerun alone
    deaths: dict[RunKey, int] = {}
    alone_pools = ProcessPools()  # the one-process pools of the suspects are never kept
    while queue or suspects:
        alone = bool(suspects)
        size = 1 if alone else workers
        pool = (alone_pools if alone else kept).get(size)
        in_flight: dict[Future[dict[str, Any]], RunKey] = {}
        broken = False
        try:
            while (queue or suspects or in_flight) and not broken:
                source = suspects if alone else queue
                while source and len(in_flight) < (1 if alone else workers):
                    i = source.pop(0)
                    try:
                        in_flight[pool.submit(task, spec_dict, i)] = i
                    except BrokenProcessPool:  # a worker died since the last wait: not this run's doing
                        source.insert(0, i)
                        broken = True
                        break
                if broken or not in_flight:
                    break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = in_flight.pop(fut)
                    try:
                        rec.record(fut.result())
                    except BrokenProcessPool:
                        broken = True
                        if alone:
                            deaths[i] = deaths.get(i, 0) + 1
                            if deaths[i] >= MAX_WORKER_DEATHS:
                                rec.record(failed_row(i, f"its worker process died {deaths[i]} times "
                                                         "(killed or crashed)"))
                            else:
                                suspects.insert(0, i)
                        else:
                            suspects.append(i)
                    except Exception as err:  # the run raised: recorded failed with its reason
                        rec.record(failed_row(i, _reason(err)))
                if alone and not suspects and not in_flight:
                    break  # back to the full pool for the rest of the queue
            if broken:
                suspects.extend(i for i in in_flight.values() if i not in suspects)
        finally:
            if broken or alone:
                (alone_pools if alone else kept).drop(size, broken=broken)
    return rec.outcome


# ----- Dask ----------------------------------------------------------------------------------------------
def run_dask(task: Task, spec_dict: dict[str, Any], todo: Iterable[RunKey], rec: _Recorder, *, client: Any,
             no_worker_timeout_s: float = NO_WORKER_TIMEOUT_S) -> Outcome:
    """Runs on a connected Dask client. A run that ends in KilledWorker is tried once more alone (the
    scheduler also blames the runs queued on a dying worker) and recorded failed if it kills it again;
    a lost scheduler, or no worker for `no_worker_timeout_s`, stops with the rows finished so far."""
    todo = list(todo)
    futures = client.map(task, [spec_dict] * len(todo), todo, pure=False)
    suspects = _drain(client, dict(zip(futures, todo, strict=True)), rec, no_worker_timeout_s, alone=False)
    for i in suspects:
        if rec.outcome.stopped:
            break
        _drain(client, {client.submit(task, spec_dict, i, pure=False): i}, rec, no_worker_timeout_s, alone=True)
    return rec.outcome


def _drain(client: Any, pending: dict[Any, RunKey], rec: _Recorder, no_worker_timeout_s: float, *,
           alone: bool) -> list[RunKey]:
    """Wait for `pending` futures, recording each; returns the runs that ended in KilledWorker (not alone)."""
    from concurrent.futures import CancelledError

    from dask.distributed import KilledWorker, wait

    suspects: list[RunKey] = []
    no_worker_since: float | None = None
    while pending and not rec.outcome.stopped:
        try:
            done, _ = wait(list(pending), timeout=POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        except (OSError, CancelledError) as err:  # Dask cancels every future when the scheduler is lost
            rec.outcome.stopped = f"lost the Dask scheduler ({_reason(err).splitlines()[0][:120]})"
            break
        for fut in done:
            i = pending.pop(fut)
            try:
                rec.record(fut.result())
            except KilledWorker as err:
                if alone:
                    rec.record(failed_row(i, f"killed its Dask worker on every try, alone too ({_reason(err)})"))
                else:
                    suspects.append(i)
            except Exception as err:  # the run raised, or its result was lost with the scheduler
                if client.status not in ("running", "connecting"):
                    rec.outcome.stopped = f"lost the Dask scheduler ({_reason(err)})"
                    break
                rec.record(failed_row(i, _reason(err)))
        if rec.outcome.stopped or not pending:
            break
        if client.status not in ("running", "connecting"):
            rec.outcome.stopped = f"lost the Dask scheduler (client {client.status})"
            break
        try:
            n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        except Exception as err:  # any failure to ask the scheduler means it is gone
            rec.outcome.stopped = f"lost the Dask scheduler ({_reason(err)})"
            break
        if n_workers:
            no_worker_since = None
        elif no_worker_since is None:
            no_worker_since = time.monotonic()
        elif time.monotonic() - no_worker_since > no_worker_timeout_s:
            rec.outcome.stopped = f"no Dask worker for {no_worker_timeout_s:g} s"
            break
    if rec.outcome.stopped:
        for fut in pending:
            fut.cancel()
    return suspects


def connect_dask(scheduler: str, *, timeout_s: float = 30.0, error: type[VttError] = VttError) -> Any:
    """A Dask client for `tcp://host:port` or a scheduler file; `error` when it cannot be reached."""
    try:
        from dask.distributed import Client
    except ImportError as err:  # pragma: no cover - dask[distributed] is a project dependency
        raise error("--scheduler needs dask.distributed (pip install 'dask[distributed]')") from err
    kwargs: dict[str, Any] = {"timeout": timeout_s}
    if Path(scheduler).is_file():
        kwargs["scheduler_file"] = scheduler
    else:
        kwargs["address"] = scheduler
    try:
        return Client(**kwargs)
    except OSError as err:
        raise error(f"cannot reach the Dask scheduler {scheduler!r}: {err}") from err


@dataclass(frozen=True)
class RunPlace:
    """Where runs go: mode "serial" (this process), "pool" (`workers` spawned processes; `pools` keeps them
    for the caller's next call, else the pool ends with the call) or "dask" (`client`, connected; a cluster
    without a worker for `no_worker_timeout_s` ends the call)."""

    mode: str
    workers: int = 2
    client: Any = None
    pools: ProcessPools | None = None
    no_worker_timeout_s: float = NO_WORKER_TIMEOUT_S


def run_keys(task: Task, spec_dict: dict[str, Any], keys: Sequence[RunKey], place: RunPlace, *,
             journal: Journal | None = None, resume: bool = False, progress: ProgressFn | None = None) -> Outcome:
    """Run `task` on the keys not yet in the journal (`resume`) where `place` says; rows of the journal
    under other keys are left out of the outcome."""
    wanted = set(keys)
    done = journal.finished() if (journal is not None and resume) else {}
    done = {k: r for k, r in done.items() if k in wanted}
    if journal is not None:
        journal.start(resume=resume)
    rec = _Recorder(len(wanted), journal, progress, done)
    todo = [k for k in keys if k not in done]
    if progress is not None and done:
        progress(len(done), len(wanted))
    if place.mode == "dask":
        return run_dask(task, spec_dict, todo, rec, client=place.client, no_worker_timeout_s=place.no_worker_timeout_s)
    if place.mode == "pool":
        if place.workers < 1:
            raise VttError(f"--workers must be >= 1, got {place.workers}")
        return run_pool(task, spec_dict, todo, rec, workers=place.workers, pools=place.pools)
    return run_serial(task, spec_dict, todo, rec)


_PLACE_FIELDS = ("mode", "workers", "client", "pools", "no_worker_timeout_s")


def run_all(task: Task, spec_dict: dict[str, Any], runs: int, **options: Any) -> Outcome:
    """`run_keys` over the run indices 0 .. runs - 1 (a campaign's runs); `options` are RunPlace's fields
    and run_keys' journal, resume and progress."""
    place = RunPlace(**{k: options.pop(k) for k in _PLACE_FIELDS if k in options})
    return run_keys(task, spec_dict, list(range(runs)), place, **options)
