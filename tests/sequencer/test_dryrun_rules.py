"""The dry-run executor's rules, each on a small sequence of its own (sol-992 scene: fast)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sequencer.dryrun import load_and_run
from sequencer.export import export_text
from sequencer.sequence import load_sequence
from tracker.errors import VttError
from web.cli import main

HEAD = "format_version: 1\nname: {name}\nsol: 992\nscene: sol992_driveby\n{extra}commands:\n"
DESIGNATE = "  - cmd: VTT_DESIGNATE_SITE\n    args: {x_m: 4.0, y_m: 0.0, z_m: 0.0}\n"


def _write(tmp_path: Path, name: str, body: str, extra: str = "") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(HEAD.format(name=name, extra=extra) + body)
    return p


def test_an_uncleared_vtt_failure_ends_the_sequence_failed(tmp_path: Path, capsys) -> None:
    p = _write(tmp_path, "strict", "  - cmd: VTT_SET_PARAMS\n    args: {ncc_min: 0.995, stereo_min: 0.995}\n"
               + DESIGNATE + "  - cmd: VTT_UPDATE\n  - cmd: MOB_TURN_IN_PLACE\n    args: {angle_deg: 10.0}\n"
               + "  - cmd: VTT_UPDATE\n  - cmd: VTT_UPDATE\n")
    r = load_and_run(p)
    assert r.status.startswith("FAILURE")
    assert any(rec.kind == "vtt_skipped" for rec in r.records) or r.updates[-1].status.value == "FAILURE"
    assert main(["dry-run", str(p), "--no-progress"]) == 1
    capsys.readouterr()


def test_goto_entered_in_failure_obeys_continue_on_failure(tmp_path: Path) -> None:
    body = ("  - cmd: VTT_SET_PARAMS\n    args: {stereo_min: 0.999}\n" + DESIGNATE
            + "  - cmd: VTT_UPDATE\n  - cmd: VTT_UPDATE\n  - cmd: VTT_UPDATE\n"
            + "  - cmd: MOB_GOTO_VTT\n    args: {goal_x_m: -2.0, goal_y_m: 0.0, continue_on_failure: false}\n")
    r = load_and_run(_write(tmp_path, "entry", body))
    assert r.status.startswith("FAILURE")
    assert not [rec for rec in r.records if rec.kind == "drive"]


def test_step_fraction_set_by_vtt_set_params_sizes_the_steps(tmp_path: Path) -> None:
    goto = "  - cmd: MOB_GOTO_VTT\n    args: {goal_x_m: -1.5, goal_y_m: 0.0, max_steps: 2}\n"
    small = load_and_run(_write(tmp_path, "small", DESIGNATE + "  - cmd: VTT_UPDATE\n" + goto))
    big = load_and_run(_write(tmp_path, "big", "  - cmd: VTT_SET_PARAMS\n    args: {step_fraction: 0.2}\n"
                              + DESIGNATE + "  - cmd: VTT_UPDATE\n" + goto))

    def first_step(r) -> float:
        return next(rec.drive["true_distance_m"] for rec in r.records if rec.kind == "drive")

    assert first_step(big) == pytest.approx(2.0 * first_step(small), rel=0.15)


def test_a_last_step_that_reaches_the_goal_succeeds(tmp_path: Path) -> None:
    body = DESIGNATE + ("  - cmd: VTT_UPDATE\n  - cmd: MOB_GOTO_VTT\n    args: {goal_x_m: -3.2, goal_y_m: 0.0, "
                        "step_fraction: 0.3, goal_tolerance_m: 0.3, max_steps: 1}\n")
    r = load_and_run(_write(tmp_path, "one", body))
    assert r.status == "SUCCESS", r.events


def test_relative_and_absolute_time_tags_move_the_clock(tmp_path: Path) -> None:
    body = ("  - cmd: SEQ_WAIT\n    args: {duration_s: 10}\n    time: \"+01:00:00\"\n"
            "  - cmd: SEQ_WAIT\n    args: {duration_s: 10}\n    time: 2026-347T12:00:00\n")
    r = load_and_run(_write(tmp_path, "tags", body, extra="start_time: 2026-347T10:00:00\n"))
    waits = [rec.sim_time_s for rec in r.records if rec.kind == "wait"]
    assert waits[0] == pytest.approx(3610.0) and waits[1] == pytest.approx(7210.0)


def test_a_command_the_rover_cannot_do_names_file_line_and_command(tmp_path: Path) -> None:
    body = ("  - cmd: VTT_DESIGNATE_ROVER\n    args: {x_m: 0.5, y_m: 0.0, z_m: -10.0}\n"
            "  - cmd: IMG_NAVCAM_ACQUIRE\n    args: {look_at_target: true, subframe_size_px: 161}\n")
    p = _write(tmp_path, "up", body)
    with pytest.raises(VttError) as err:
        load_and_run(p)
    assert f"{p}:" in str(err.value) and "VTT_DESIGNATE_ROVER" in str(err.value)


def test_a_seq_export_dry_runs_like_its_yaml(tmp_path: Path) -> None:
    src = Path(__file__).resolve().parents[2] / "sequences" / "sol992_driveby.yaml"
    seq = load_sequence(src).sequence
    out = tmp_path / "sol992_driveby.seq"
    out.write_text(export_text(seq, "seq"))
    a = load_and_run(src).to_dict(with_records=False)
    b = load_and_run(out).to_dict(with_records=False)
    assert (a["status"], a["vtt_updates"], a["ncc_scores"]) == (b["status"], b["vtt_updates"], b["ncc_scores"])


def test_a_bad_report_folder_is_refused_before_the_run(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    src = Path(__file__).resolve().parents[2] / "sequences" / "sol992_driveby.yaml"
    assert main(["dry-run", str(src), "--no-progress", "--report", str(blocker)]) == 2
    err = capsys.readouterr().err
    assert "--report" in err and "Traceback" not in err


def test_the_sun_moves_with_the_dry_run_clock(tmp_path: Path) -> None:
    body = "  - cmd: SEQ_WAIT\n    args: {duration_s: 7200}\n"
    from sequencer.dryrun import DryRun

    seq = load_sequence(_write(tmp_path, "clock", body, extra='local_solar_time: "11:00:00"\n')).sequence
    run = DryRun(seq)
    before = run.state.renderer.scene.sun.local_solar_time_h
    run.run()
    after = run.state.renderer.scene.sun.local_solar_time_h
    assert before == pytest.approx(11.0) and after == pytest.approx(11.0 + 7200 / 3698.97, abs=0.26)


def test_pancam_acquisition_renders_the_target_through_the_pancam(tmp_path: Path) -> None:
    import numpy as np

    body = DESIGNATE + "  - cmd: IMG_PANCAM_ACQUIRE\n    args: {look_at_target: true, filter: L2}\n"
    from sequencer.dryrun import DryRun

    run = DryRun(load_sequence(_write(tmp_path, "pancam", body)).sequence)
    r = run.run()
    rec = next(x for x in r.records if x.kind == "image")
    img = rec.images[0]
    assert img.shape == (1024, 1024) and img.dtype == np.uint16 and img.std() > 50
    cam = run.state.mast.pancam(*run.state.mast.pointing_for(
        rec.T_site_rover_est.inverse().apply(rec.target_est_site_m)))
    x, y, _ = cam.project_one(rec.T_site_rover_true.inverse().apply(r.target_true_site_m))
    assert abs(x - 511.5) < 60 and abs(y - 511.5) < 60  # 16 deg field: the rock is near the middle


def test_dry_run_of_a_folder_says_what_it_is(tmp_path: Path, capsys) -> None:
    # (a sol plan exports as one uplink product: tests/sequencer/test_uplink.py)
    assert main(["dry-run", str(tmp_path), "--no-progress"]) == 2
    assert "is a folder" in capsys.readouterr().err
