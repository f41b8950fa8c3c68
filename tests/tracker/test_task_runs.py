"""The shared runner of independent runs (tracker/support/task_runs.py) with string keys, as a terrain batch
keys its pairs: journal rows by key, resume by key, and a kept pool whose workers serve two stages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sequencer.evaluation.campaign_faults import FaultyRun
from tracker.support import task_runs as R


def _keyed(spec: dict, key: str) -> dict:
    if key == "bad":
        raise ValueError("no such pair")
    return {"run": key, "twice": spec["factor"] * len(key)}


def test_string_keys_are_journalled_and_resumed_by_key(tmp_path: Path) -> None:
    journal = R.Journal(tmp_path / "j.jsonl", {"batch": 1}, owner="batch")
    out = R.run_keys(_keyed, {"factor": 2}, ["ab", "bad", "abc"], R.RunPlace("serial"), journal=journal)
    assert out.rows["ab"] == {"run": "ab", "twice": 4} and out.rows["bad"]["reason"] == "ValueError: no such pair"
    seen: list[tuple[int, int]] = []
    again = R.run_keys(_keyed, {"factor": 2}, ["ab", "bad", "abc", "abcd"], R.RunPlace("serial"), journal=journal,
                       resume=True, progress=lambda done, total: seen.append((done, total)))
    lines = [json.loads(line) for line in (tmp_path / "j.jsonl").read_text().splitlines()]
    assert [row["run"] for row in lines[1:]] == ["ab", "bad", "abc", "bad", "abcd"]  # the failed one again
    assert seen[0] == (2, 4) and seen[-1] == (4, 4) and set(again.rows) == {"ab", "bad", "abc", "abcd"}


def test_kept_pools_serve_two_calls_with_the_same_workers() -> None:
    """The second call runs on the first call's pool: the same executor, and no more than its 2 worker
    processes in both calls together. Each run sleeps 0.2 s so that both workers of a pool take runs: a
    pool made anew for the second call would show its own two."""
    task = FaultyRun(sleep_s=0.2)
    with R.ProcessPools() as pools:
        first = R.run_keys(task, {}, [0, 1, 2, 3], R.RunPlace("pool", workers=2, pools=pools))
        pool = pools.get(2)
        second = R.run_keys(task, {}, [4, 5, 6, 7], R.RunPlace("pool", workers=2, pools=pools))
        assert pools.get(2) is pool
    pids = {r["pid"] for r in first.rows.values()} | {r["pid"] for r in second.rows.values()}
    assert len(pids) <= 2 and len(first.rows) == len(second.rows) == 4


def test_a_kept_pool_broken_by_a_dead_worker_is_made_anew(tmp_path: Path) -> None:
    with R.ProcessPools() as pools:
        first = R.run_keys(FaultyRun(kill_once=(1,), marker_dir=str(tmp_path)), {}, [0, 1, 2],
                           R.RunPlace("pool", workers=2, pools=pools))
        second = R.run_keys(FaultyRun(), {}, [3, 4], R.RunPlace("pool", workers=2, pools=pools))
    assert sorted(first.rows) == [0, 1, 2] and not any(R.is_failed(r) for r in first.rows.values())
    assert sorted(second.rows) == [3, 4]


def test_a_journal_is_read_within_its_limits_and_a_foreign_header_is_refused(tmp_path: Path) -> None:
    from tracker.errors import VttError
    from tracker.support import task_runs as T

    path = tmp_path / "j.jsonl"
    journal = T.Journal(path, {"name": "x"})
    path.write_text('["not", "a", "header"]\n')
    with pytest.raises(VttError, match="belongs to another"):
        journal.finished()
    path.write_text('{"journal": {"name": "x"}}\n{"run": 0, "v": ' + "[" * 40 + "]" * 40 + "}\n")
    with pytest.raises(VttError, match=r"j\.jsonl:2: journal line nested deeper than 16"):
        journal.finished()
    path.write_text('{"journal": {"name": "x"}}\n{"run": 0, "v": "' + "a" * (T.MAX_JOURNAL_LINE_BYTES + 1) + '"}\n')
    with pytest.raises(VttError, match=r"j\.jsonl:2: journal line of \d+ bytes; allowed up to"):
        journal.finished()
    path.write_text('{"journal": {"name": "x"}}\n{"run": 0, "ok": 1}\n{"run": 1, "ok"')  # torn last line
    assert list(journal.finished()) == [0]
