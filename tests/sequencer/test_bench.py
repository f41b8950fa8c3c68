"""Tests of `vtt bench`: the command runs in-process, reports every timing and the paper's figures, and the VTT
update and simulator render timings. No timing thresholds.
"""

from __future__ import annotations

import json

import pytest

from sequencer.evaluation import bench
from web.cli import main

TIMING_KEYS = ("ncc_full_res_ms", "ncc_coarse_to_fine_ms", "opencv_full_res_ms", "point_stereo_ms",
               "speedup_coarse_vs_full", "ratio_coarse_vs_opencv", "opencv_bare_match_template_ms",
               "ratio_coarse_vs_bare_opencv")


def _run_json(capsys, *argv: str) -> dict:
    assert main(["bench", "--json", "--repeats", "3", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_bench_json_reports_positive_timings_and_the_paper_figures(capsys) -> None:
    r = _run_json(capsys, "--no-render", "--no-table")
    for key in TIMING_KEYS:
        assert r[key] > 0.0, key
    assert "vtt_update_ms" in r
    assert r["paper_ncc_full_res_s"] == 45.0 and r["paper_ncc_coarse_to_fine_s"] == 4.0
    assert r["paper_point_stereo_s"] == [1.0, 2.0]
    assert r["repeats"] == 3
    # what was timed also worked: both searches found the template, stereo the plane
    assert r["ncc_full_res_error_px"] < 0.2 and r["ncc_coarse_to_fine_error_px"] < 0.2
    assert r["point_stereo_range_m"] == pytest.approx(r["point_stereo_true_range_m"], abs=0.05)
    assert not any(k.startswith("render_") for k in r)


def test_bench_reports_the_vtt_update_and_render_timings_it_measures(capsys, monkeypatch) -> None:
    monkeypatch.setattr(bench, "benchmark_update", lambda: 12.5)
    monkeypatch.setattr(bench, "benchmark_render", lambda **_: {
        "render_subframe_pair_ms": 7.0, "render_full_frame_pair_ms": 300.0})
    r = _run_json(capsys, "--no-table")
    assert r["vtt_update_ms"] == 12.5
    assert r["render_subframe_pair_ms"] == 7.0 and r["render_full_frame_pair_ms"] == 300.0
    assert "render_subframe_pair_ms" not in _run_json(capsys, "--no-render", "--no-table")


def test_bench_table_has_a_row_per_timing_with_the_paper_figure(capsys) -> None:
    assert main(["bench", "--repeats", "2", "--no-render", "--no-table"]) == 0
    out = capsys.readouterr().out
    for row, paper in (("NCC full res.", "45 s"), ("coarse-to-fine", "4 s"), ("OpenCV", "-"), ("bare cv2.matchTemplate", "-"),
                       ("point stereo", "1-2 s"), ("VTT update", "30-60 s")):
        line = next(ln for ln in out.splitlines() if row in ln)
        assert paper in line


def test_bench_refuses_zero_repeats(capsys) -> None:
    assert main(["bench", "--repeats", "0", "--no-render"]) == 2
    assert "--repeats must be >= 1" in capsys.readouterr().err


def test_issue_table_rows_carry_their_anchor_and_ratio(capsys) -> None:
    """The rows that need no render (NCC, click to range, a sequence edit), each against its anchor."""
    r = _run_json(capsys, "--no-render")
    rows = {row["what"]: row for row in r["table"]}
    assert any("coarse-to-fine NCC" in w for w in rows)
    assert any("click to range" in w for w in rows) and any("sequence edit" in w for w in rows)
    for row in rows.values():
        assert row["ms"] > 0.0 and row["anchor_ms"] > 0.0 and row["anchor"]
        assert row["ratio"] == pytest.approx(row["ms"] / row["anchor_ms"])
    assert not any("dry-run" in w for w in rows)  # its anchor is the renderer's Embree rate


def test_render_rows_pair_each_render_with_its_embree_floor() -> None:
    from sequencer.evaluation.bench_table import render_rows

    rows = render_rows({"render_downlinked_subframe_pair_ms": 60.0, "embree_subframe_pair_ms": 10.0,
                        "render_full_frame_pair_ms": 1500.0, "embree_full_frame_pair_ms": 300.0})
    assert [round(r.ratio, 6) for r in rows] == [6.0, 5.0]


def test_the_campaign_row_times_the_vtt_campaign_command_and_checks_it_finished() -> None:
    """The campaign row's timing is the `vtt campaign` command as a process, its JSON summary read back
    (one run here, the row's six take about 17 s)."""
    from sequencer.evaluation import bench_table

    wall_s, summary = bench_table.campaign_command_s(1, 1)
    assert summary["runs"] == 1 and summary["mode"] == "serial" and not summary["failed_runs"]
    assert wall_s > summary["wall_s"] > 0.0  # the process's start and end around the campaign's own time


def test_a_benchmark_command_that_fails_raises_with_its_own_reason() -> None:
    import sys

    from sequencer.evaluation.bench_table import timed_command

    with pytest.raises(RuntimeError, match=r"exited 3: .*no such scene: mars"):
        timed_command([sys.executable, "-c", "import sys; print('out'); sys.stderr.write('no such scene: mars'); "
                       "sys.exit(3)"])
    wall_s, out = timed_command([sys.executable, "-c", "print('ok')"])
    assert out == "ok\n" and wall_s > 0.0
