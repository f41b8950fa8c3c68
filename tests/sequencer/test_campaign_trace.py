"""The campaign trace accounts for every run: each row's worker, start and end, and the workers' shares
(stand-in runs, so the pool and the serial path take seconds)."""

from __future__ import annotations

import os
from pathlib import Path

from sequencer.evaluation.campaign_faults import FaultyRun
from sequencer.evaluation.campaign_trace_cli import main, trace_campaign

CAMPAIGN = Path(__file__).resolve().parents[2] / "sequences" / "campaigns" / "sol1100_approach_mc.yaml"


def test_a_pool_trace_has_every_run_on_its_two_workers() -> None:
    out = trace_campaign(str(CAMPAIGN), 4, 2, task=FaultyRun(sleep_s=0.3))
    assert out["runs"] == 4 and out["workers"] == 2
    workers = out["worker_traces"]
    assert len(workers) == 2 and os.getpid() not in {w["pid"] for w in workers}  # spawned, not this process
    assert sum(len(w["cpu_runs_s"]) for w in workers) == 4
    for w in workers:
        assert 0.0 <= w["first_start_s"] < w["last_end_s"] <= out["wall_s"]
    assert out["tail_s"] == max(w["last_end_s"] for w in workers) - min(w["last_end_s"] for w in workers)
    assert 0.0 <= out["after_last_end_s"] < out["wall_s"]


def test_one_worker_runs_serially_in_this_process() -> None:
    out = trace_campaign(str(CAMPAIGN), 3, 1, task=FaultyRun())
    assert [w["pid"] for w in out["worker_traces"]] == [os.getpid()]
    assert len(out["worker_traces"][0]["cpu_runs_s"]) == 3 and out["tail_s"] == 0.0


def test_a_missing_campaign_exits_2_in_one_line(tmp_path: Path, capsys) -> None:
    assert main([str(tmp_path / "none.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("campaign_trace: ") and "none.yaml" in err and "\n" not in err
