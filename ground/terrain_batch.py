"""`vtt terrain --batch`: every stereo pair of a downlink folder -> its XYZ RDR and mesh, on a local process
pool or a Dask cluster, with a journal row per finished pair so that a kill loses no finished pair.

Two stages on the same runner as the campaigns (`tracker.support.task_runs`): the folder's files are
described in chunks (`ground.batch_pairs`: read each product, its mission family's pairing facts), paired
here, then each pair's terrain is made by the single-pair code (`ground.terrain.build_terrain`, which
checks the pair again and names its files inside --out). Each finished pair is appended to
`OUT/terrain_batch.jsonl` (one fsynced O_APPEND write); `resume` skips the pairs already there; a pair that
fails is recorded with its reason and the batch goes on.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ground.batch_pairs import (
    PairingFacts,
    StereoPair,
    Unpaired,
    candidate_files,
    describe_files,
    pair_products,
)
from ground.terrain import MESH_STEP_PX
from tracker.errors import ProductError
from tracker.support import task_runs
from tracker.support.atomic_file import atomic_write_text
from tracker.support.cli_output import to_jsonable
from tracker.support.output_paths import check_output_folder

JOURNAL_NAME = "terrain_batch.jsonl"
SUMMARY_NAME = "terrain_batch.json"
#: files a describe task reads: a MER label parses in 0.2-0.5 s, so a chunk is a few seconds of work, and a
#: folder of 1000 non-products is 125 tasks, not 1000 round trips
DESCRIBE_CHUNK_FILES = 8
ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class BatchOptions:
    """What `vtt terrain --batch` was asked: the folder, the output folder, where to run, resume or not.

    workers : local processes (1 runs in this process); scheduler : a Dask address or scheduler file
    (then `workers` is unused); mesh_step_px : one mesh vertex every N pixels, as `vtt terrain`
    """

    folder: Path
    out: Path
    workers: int = 2
    scheduler: str | None = None
    resume: bool = False
    mesh_step_px: int = MESH_STEP_PX


@dataclass
class BatchResult:
    """What a batch found and made: its pairs, the files not paired (with why), every pair's row (done
    or failed, the resumed ones included), and how it ran (wall_s: the whole batch, s; describe_s: its
    first stage, the folder walked and every file read and described, s)."""

    folder: Path
    out: Path
    mode: str
    files: int
    companions: int
    pairs: list[StereoPair]
    unpaired: list[Unpaired]
    rows: dict[str, dict[str, Any]] = field(default_factory=dict)
    resumed: int = 0
    wall_s: float = 0.0
    describe_s: float = 0.0
    stopped: str | None = None

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows.values() if task_runs.is_failed(r)]

    @property
    def done(self) -> list[dict[str, Any]]:
        return [r for r in self.rows.values() if not task_runs.is_failed(r)]

    def to_dict(self) -> dict[str, Any]:
        made = len(self.done) - self.resumed
        by_stem = {p.stem: p for p in self.pairs}
        failed = [{"pair": r["run"], "left": by_stem[r["run"]].left, "right": by_stem[r["run"]].right,
                   "reason": r["reason"]} for r in self.failed if r["run"] in by_stem]
        return {
            "folder": str(self.folder), "out": str(self.out), "journal": str(self.out / JOURNAL_NAME),
            "summary": str(self.out / SUMMARY_NAME), "mode": self.mode, "files": self.files,
            "companions": self.companions, "pairs_found": len(self.pairs), "done": len(self.done),
            "resumed": self.resumed, "made": made, "failed": failed, "stopped": self.stopped,
            "unpaired": [asdict(u) for u in self.unpaired], "wall_s": self.wall_s, "describe_s": self.describe_s,
            "pairs_per_minute": made / self.wall_s * 60.0 if self.wall_s > 0 and made else 0.0,
            "message": self.message(), "pairs": sorted(self.done, key=lambda r: str(r["run"])),
        }

    def message(self) -> str:
        if not self.pairs:
            return (f"no stereo pairs in {self.folder}: {self.files} files looked at, {len(self.unpaired)} not "
                    f"paired, {self.companions} metadata companions")
        text = f"{len(self.done)} of {len(self.pairs)} pairs done ({self.resumed} from the journal)"
        if self.failed:
            text += f", {len(self.failed)} failed"
        return text + (f"; stopped early: {self.stopped}" if self.stopped else "")


# ----- tasks (run in the workers) ------------------------------------------------------------------------
@contextlib.contextmanager
def _opencv_threads(n: int) -> Iterator[None]:
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def describe_task(spec: dict[str, Any], chunk: int) -> dict[str, Any]:
    """Describe one chunk of the folder's files: their pairing facts and the files refused, with why."""
    facts, refused = describe_files(Path(spec["folder"]), spec["chunks"][chunk])
    return {"run": chunk, "facts": [asdict(f) for f in facts], "refused": [asdict(u) for u in refused]}


def pair_task(spec: dict[str, Any], stem: str) -> dict[str, Any]:
    """One pair's XYZ RDR and mesh in spec["out"], by the single-pair code; its journal row."""
    from ground.products import read_product
    from ground.terrain import build_terrain

    left_name, right_name = spec["pairs"][stem]
    folder, out = Path(spec["folder"]), Path(spec["out"])
    t0 = time.perf_counter()
    with _opencv_threads(1):
        made = build_terrain(read_product(folder / left_name), read_product(folder / right_name), out,
                             mesh_step_px=int(spec["mesh_step_px"]))
    return {"run": stem, "left": left_name, "right": right_name, "xyz": made.xyz_path.name,
            "range": made.range_path.name if made.range_path is not None else None,
            "mesh": made.mesh_path.name, "frame": made.frame, "valid_fraction": made.valid_fraction,
            "vertices": made.vertices, "faces": made.faces, "rover": made.rover,
            "wall_s": time.perf_counter() - t0, "worker": f"{socket.gethostname()}:{os.getpid()}"}


# ----- the batch -----------------------------------------------------------------------------------------
@contextlib.contextmanager
def _runner(opts: BatchOptions) -> Iterator[tuple[str, Callable[..., task_runs.Outcome]]]:
    """The mode's name and `run_keys` bound to it: a Dask client (closed after), a pool, or serial."""
    if opts.scheduler:
        client = task_runs.connect_dask(opts.scheduler, error=ProductError)
        try:
            yield "dask", functools.partial(task_runs.run_keys, place=task_runs.RunPlace("dask", client=client))
        finally:
            client.close(timeout=5)
    elif opts.workers <= 1:
        yield "serial", functools.partial(task_runs.run_keys, place=task_runs.RunPlace("serial"))
    else:
        with task_runs.ProcessPools() as pools:  # one start-up for both stages; one thread each (task_runs)
            place = task_runs.RunPlace("pool", workers=opts.workers, pools=pools)
            yield f"pool-{opts.workers}", functools.partial(task_runs.run_keys, place=place)


def _describe(folder: Path, files: list[str], run: Callable[..., task_runs.Outcome]
              ) -> tuple[list[PairingFacts], list[Unpaired]]:
    chunks = [files[i:i + DESCRIBE_CHUNK_FILES] for i in range(0, len(files), DESCRIBE_CHUNK_FILES)]
    outcome = run(describe_task, {"folder": str(folder), "chunks": chunks}, list(range(len(chunks))))
    facts: list[PairingFacts] = []
    refused: list[Unpaired] = []
    for k, chunk in enumerate(chunks):
        row = outcome.rows.get(k)
        if row is None or task_runs.is_failed(row):  # a describe that crashed its worker, or a lost cluster
            why = row["reason"] if row else (outcome.stopped or "not described")
            refused.extend(Unpaired(f, f"could not be described: {why}") for f in chunk)
            continue
        facts.extend(PairingFacts.from_dict(f) for f in row["facts"])
        refused.extend(Unpaired(**u) for u in row["refused"])
    return facts, refused


def check_batch_options(opts: BatchOptions) -> Path:
    """The output folder, made; ProductError naming the option at fault before any work."""
    if not opts.folder.is_dir():
        raise ProductError(f"--batch {opts.folder}: not a folder")
    if opts.workers < 1 or opts.workers > 256:
        raise ProductError(f"--workers {opts.workers} is not allowed; allowed 1..256")
    if opts.mesh_step_px < 1 or opts.mesh_step_px > 64:
        raise ProductError(f"--mesh-step-px {opts.mesh_step_px} is not allowed; allowed 1..64")
    return check_output_folder(opts.out, error=ProductError)


def run_batch(opts: BatchOptions, *, progress: ProgressFn | None = None) -> BatchResult:
    """Find the folder's pairs and make each one's terrain; the journal and a summary go in `opts.out`."""
    out = check_batch_options(opts)
    t0 = time.perf_counter()
    files, companions = candidate_files(opts.folder, exclude=out)
    with _runner(opts) as (mode, run):
        facts, refused = _describe(opts.folder, files, run)
        describe_s = time.perf_counter() - t0
        pairs, unpaired = pair_products(facts)
        result = BatchResult(opts.folder, out, mode, len(files), companions, pairs,
                             sorted(unpaired + refused, key=lambda u: u.file))
        journal = task_runs.Journal(out / JOURNAL_NAME, {"terrain_batch": str(opts.folder.resolve()),
                                                         "mesh_step_px": opts.mesh_step_px},
                                    owner="terrain batch (another folder or --mesh-step-px)", error=ProductError)
        before = set(journal.finished()) if opts.resume else set()
        spec = {"folder": str(opts.folder), "out": str(out), "mesh_step_px": opts.mesh_step_px,
                "pairs": {p.stem: (p.left, p.right) for p in pairs}}
        outcome = run(pair_task, spec, [p.stem for p in pairs], journal=journal, resume=opts.resume,
                      progress=progress)
    result.rows = {str(k): r for k, r in outcome.rows.items()}
    result.resumed = len(before & {p.stem for p in pairs})
    result.stopped, result.wall_s, result.describe_s = outcome.stopped, time.perf_counter() - t0, describe_s
    atomic_write_text(out / SUMMARY_NAME, json.dumps(to_jsonable(result.to_dict()), indent=1) + "\n")
    return result
