"""Where a campaign's wall time goes on its workers: each worker's start-up and imports, each run's CPU,
the tail (one worker idle while the other ends) and the wait after the last run. A benchmark: it prints.

    python -m sequencer.evaluation.campaign_trace_cli sequences/campaigns/sol1100_approach_mc.yaml --runs 6 --workers 2

CPU seconds are each process's own (`time.process_time`), so they hold under another process's load;
wall seconds are the campaign's. With 1 worker the runs go serially in this process, as `vtt campaign`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class TracedRun:
    """A campaign task (`task`, default `run_one`) whose row gets a "trace": its worker's pid, the run's
    start and end (epoch s), and the worker's CPU seconds before the run (its start-up and earlier runs),
    in the task's imports (the first run of a spawned worker imports the simulator) and in the run."""

    task: Any = None

    def __call__(self, spec_dict: dict[str, Any], run_index: int) -> dict[str, Any]:
        start, cpu_before = time.time(), time.process_time()
        task = self.task
        if task is None:
            from sequencer.evaluation.campaign import run_one as task
        cpu_imported = time.process_time()
        row = dict(task(spec_dict, run_index))
        row["trace"] = {"pid": os.getpid(), "start": start, "end": time.time(), "cpu_before_s": cpu_before,
                        "cpu_import_s": cpu_imported - cpu_before, "cpu_run_s": time.process_time() - cpu_imported}
        return row


@dataclass(frozen=True)
class WorkerTrace:
    """One worker's share: its first run's start and last run's end (s from the campaign's start), the
    CPU it spent before its first run and in imports, and its runs' CPU."""

    pid: int
    first_start_s: float
    last_end_s: float
    cpu_start_up_s: float
    cpu_import_s: float
    cpu_runs_s: list[float]


def worker_traces(rows: Sequence[dict[str, Any]], t0: float) -> list[WorkerTrace]:
    """The rows' traces grouped by worker, in the order the workers started."""
    by_pid: dict[int, list[dict[str, Any]]] = {}
    for row in sorted(rows, key=lambda r: r["trace"]["start"]):
        by_pid.setdefault(int(row["trace"]["pid"]), []).append(row["trace"])
    return [WorkerTrace(pid=pid, first_start_s=ts[0]["start"] - t0, last_end_s=max(t["end"] for t in ts) - t0,
                        cpu_start_up_s=ts[0]["cpu_before_s"], cpu_import_s=sum(t["cpu_import_s"] for t in ts),
                        cpu_runs_s=[t["cpu_run_s"] for t in ts])
            for pid, ts in by_pid.items()]


def trace_campaign(path: str, runs: int, workers: int, *, task: Any = None) -> dict[str, Any]:
    """Run the campaign at `path` with traced runs; its wall time, each worker's trace, the tail between
    the workers' last ends and the wait from the last end to the campaign's return (seconds)."""
    from sequencer.evaluation.campaign import CampaignExecution, load_spec, run_campaign

    spec = load_spec(path)
    t0 = time.time()
    out = run_campaign(spec, runs, execution=CampaignExecution(workers=workers), task=TracedRun(task))
    wall = time.time() - t0
    rows = [r for r in out["rows"] if "trace" in r]
    traces = worker_traces(rows, t0)
    ends = [w.last_end_s for w in traces]
    return {"workers": workers, "runs": len(rows), "wall_s": wall, "load_average": list(os.getloadavg()),
            "tail_s": max(ends) - min(ends) if ends else 0.0, "after_last_end_s": wall - max(ends, default=wall),
            "cpu_runs_s": sum(sum(w.cpu_runs_s) for w in traces), "worker_traces": [vars(w) for w in traces]}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sequencer.evaluation.campaign_trace_cli", description=__doc__)
    parser.add_argument("campaign", help="a campaign file")
    parser.add_argument("--runs", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    from tracker.errors import VttError

    try:
        result = trace_campaign(args.campaign, args.runs, args.workers)
    except (VttError, OSError) as err:  # a missing or invalid campaign: say so, no traceback
        print(f"campaign_trace: {err}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
