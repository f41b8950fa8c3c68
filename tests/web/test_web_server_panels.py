"""Panel logic on a real (browser-less) viser server: the builder's buttons and fields, files in the
workspace with the upload limit, and a two-sequence sol plan run by the dry-run panel."""

from __future__ import annotations

from pathlib import Path

import viser

from web.builder import BuilderMode
from web.sequence_panel import SequencePanel
from web.state import AppState
from web.workspace import SEQUENCE_UPLOAD_LIMIT_BYTES, Workspace


def _messages(panel: SequencePanel) -> list[str]:
    return [str(i) for i in panel.issues]


def test_form_fields_edit_the_draft_and_validate_as_you_type(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, _ = panels
    seq.begin_add("MOB_GOTO_VTT")
    assert seq.form.mode is BuilderMode.ADDING
    assert set(seq.form_fields) >= {"goal_x_m", "goal_y_m", "goal_frame", "max_steps", "__comment__"}
    assert seq.form_fields["goal_frame"].options == ("SITE", "TARGET_RELATIVE")
    assert seq.form_fields["goal_x_m"].min == -1000.0 and seq.form_fields["goal_x_m"].max == 1000.0
    # the goal on the target is refused, with the sequencer's own message
    assert any("MOB_GOTO_VTT.goal_x_m" in m and "[error]" in m for m in _messages(seq))
    seq.form_fields["goal_x_m"].value = -1.0  # what a browser edit does: the on_update callback runs
    assert seq.form.pending is not None and seq.form.pending.args["goal_x_m"] == -1.0
    assert not any("goal_x_m" in m for m in _messages(seq))
    seq.form_fields["max_steps"].value = 12.0
    assert seq.form.pending.args["max_steps"] == 12 and isinstance(seq.form.pending.args["max_steps"], int)
    seq.commit()
    assert [c.mnemonic for c in state.draft.commands] == ["MOB_GOTO_VTT"] and seq.form_box is None
    state.drafts.autosave.flush()
    assert state.workspace.read_json("state/draft.json")["sequence"]["commands"][0]["args"]["goal_x_m"] == -1.0


def test_step_buttons_reorder_edit_and_delete(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, _ = panels
    for m in ("VTT_UPDATE", "VTT_CLEAR", "SEQ_WAIT"):
        seq.begin_add(m)
        seq.commit()
    seq.h.step.value = 3
    seq.step_action("Up")
    assert [c.mnemonic for c in state.draft.commands] == ["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"]
    seq.h.step.value = 2
    seq.step_action("Edit")
    assert seq.form.mode is BuilderMode.EDITING and "duration_s" in seq.form_fields
    seq.form_fields["duration_s"].value = 30.0
    seq.commit()
    assert state.draft.commands[1].args["duration_s"] == 30.0
    seq.h.step.value = 1
    seq.step_action("Delete")
    assert [c.mnemonic for c in state.draft.commands] == ["SEQ_WAIT", "VTT_CLEAR"]


def test_save_load_and_upload_limit(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, _ = panels
    seq.begin_add("SEQ_WAIT", {"duration_s": 5.0})
    seq.commit()
    seq.h.name.value = "wait five"
    rel = seq.save()
    assert rel == "sequences/wait_five.yaml" and state.workspace.exists(rel)
    seq.new_sequence()
    assert state.draft.commands == []
    seq.load(rel)
    assert [c.args for c in state.draft.commands] == [{"duration_s": 5.0}]
    seq.upload("huge.yaml", b"#" * (SEQUENCE_UPLOAD_LIMIT_BYTES + 1))
    assert not state.workspace.exists("sequences/huge.yaml")
    seq_text = seq.download("seq")
    assert seq_text is not None and b"SEQ.SEQ_WAIT 5.0" in seq_text
    seq.new_sequence()
    seq.upload("back.seq", seq_text)
    assert [c.mnemonic for c in state.draft.commands] == ["SEQ_WAIT"]
    assert state.workspace.exists("sequences/back.seq")


def test_sol_plan_of_two_saved_sequences_runs_in_the_background(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, dry = panels
    steps = [("VTT_DESIGNATE_SITE", {"x_m": 10.0, "y_m": 0.4, "z_m": -0.44}), ("VTT_UPDATE", {})]
    for name, cmds in (("first", steps), ("second", [("SEQ_WAIT", {"duration_s": 10.0})])):
        seq.new_sequence()
        for m, a in cmds:
            seq.begin_add(m, a)
            seq.commit()
        seq.h.name.value = name
        assert seq.save() == f"sequences/{name}.yaml"
    state.plan_sequences = ["sequences/first.yaml", "sequences/second.yaml"]
    panels.run("plan")
    summary = state.dryrun.summary
    assert summary is not None and summary["plan"] and [s["name"] for s in summary["sequences"]] == ["first", "second"]
    assert summary["vtt_updates"] >= 1
    assert "Sol plan" in dry.h["summary"].content
    assert dry.h["progress"].value == 100.0
    # the plan file the panel writes is one the sequencer's plan reader accepts
    from sequencer.plan import check_plan

    rel = dry.save_plan("sol plan")
    assert rel == "plans/sol_plan.yaml"
    name, seqs, issues = check_plan(state.workspace.resolve(rel))
    assert name == "sol_plan" and [q.name for q in seqs] == ["first", "second"], [str(i) for i in issues]


def test_a_fault_run_shows_lost_and_failure_events_and_red_tiles(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, dry = panels
    src = Path(__file__).resolve().parents[2] / "sequences" / "sol1100_shadow_fault.yaml"
    seq.upload(src.name, src.read_bytes())
    assert state.draft.name == "sol1100_shadow_fault" and state.draft.scene == "shadow_fault"
    panels.run()
    summary = state.dryrun.summary
    assert summary is not None and str(summary["status"]).startswith("FAILURE") and summary["lost"] >= 1
    events = dry.h["events"].content
    assert "**" in events and "LOST" in events and "FAILURE" in events
    from web.dryrun_panel import strip_tiles

    tiles = strip_tiles(state.dryrun.result)
    assert any(t.lost for t in tiles) and any(not t.lost for t in tiles)
    assert getattr(state.scene, "name", None) == "shadow_fault"  # the 3D view moved to the run's world


def test_image_planes_follow_stretch_zoom_and_map_clicks(server: viser.ViserServer, tmp_path: Path) -> None:
    import numpy as np

    from tracker.frames import Pose
    from tracker.mast import NavcamMast
    from web import layout
    from web.backend import ImageProduct
    from web.click import pixel_to_world
    from web.images_panel import populate_images_panel

    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    rng = np.random.default_rng(1)
    left_cam, right_cam = NavcamMast().cameras(0.0, -0.3)
    img = rng.integers(100, 4000, size=(1024, 1024)).astype(np.uint16)
    state.left = ImageProduct("L", "left", img, left_cam, Pose.identity(), 0.0, -0.3)
    state.right = ImageProduct("R", "right", img[:, ::-1].copy(), right_cam, Pose.identity(), 0.0, -0.3)
    picks: list[tuple[float, float]] = []
    panel = populate_images_panel(server, state, lambda px, client: picks.append(px), lambda: (np.zeros(3), None))
    panel.refresh_images()
    first = panel.nodes["left"].image.copy()
    assert first.shape == (1024, 1024, 3) and set(panel.nodes) == {"left", "right"}

    panel.low.value = 20.0
    assert state.stretch.low_pct == 20.0
    assert not np.array_equal(panel.nodes["left"].image, first)
    assert (panel.nodes["left"].image == 0).mean() > 0.15  # a fifth of the pixels are now black

    state.zoom_center_xy = (300.0, 200.0)
    panel.zoom.value = "4x"
    crop = panel.placements["left"].crop
    assert (crop.width_px, crop.height_px) == (256, 256) and panel.nodes["left"].image.shape[0] >= 1024

    class _Event:
        client = None

        def __init__(self, origin: np.ndarray, direction: np.ndarray) -> None:
            self.ray_origin, self.ray_direction = tuple(origin), tuple(direction)

    view = layout.image_view(16 / 9)
    target = pixel_to_world(panel.placements["left"], [(310.25, 190.75)])[0]
    panel._clicked(_Event(view.position_m, target - view.position_m))
    assert len(picks) == 1 and np.allclose(picks[0], (310.25, 190.75), atol=1e-6)
    rc = panel.placements["right"].crop
    centre = (rc.x0_px + rc.width_px / 2.0, rc.y0_px + rc.height_px / 2.0)
    miss = pixel_to_world(panel.placements["right"], [centre])[0]  # the right image is not for picking
    panel._clicked(_Event(view.position_m, miss - view.position_m))
    assert len(picks) == 1
