"""Panel logic without a browser: stretch, the subframe strip, the pick and dry-run texts, autosave and
restore of picks and drafts, and the `vtt serve` argument checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tracker.errors import VttError
from web.builder import SequenceDraft
from web.dryrun_panel import events_markdown, summary_markdown
from web.imaging import Stretch, StripTile, compose_strip, enlarge_nearest, stretch_to_uint8, template_window
from web.pick_panel import format_pick_markdown
from web.sequence_panel import format_issues_markdown, format_steps_markdown
from web.state import AppState, Pick
from web.workspace import DRAFT_FILE, PICKS_FILE, Workspace


def test_stretch_maps_percentiles_to_black_and_white() -> None:
    img = np.arange(4096, dtype=np.uint16).reshape(64, 64)
    out = stretch_to_uint8(img, Stretch(0.0, 100.0))
    assert out.dtype == np.uint8 and out.min() == 0 and out.max() == 255
    tight = stretch_to_uint8(img, Stretch(25.0, 75.0))
    assert tight[0, 0] == 0 and tight[-1, -1] == 255 and 0 < tight[32, 0] < 255
    flat = stretch_to_uint8(np.full((8, 8), 700, np.uint16), Stretch())
    assert np.all(flat == flat[0, 0])
    with pytest.raises(ValueError):
        Stretch(60.0, 40.0)


def test_enlarge_keeps_pixels_square_and_sharp() -> None:
    img = np.array([[0, 255], [255, 0]], np.uint8)
    big = enlarge_nearest(img, 100)
    assert big.shape == (100, 100) and set(np.unique(big)) == {0, 255}
    assert big[49, 49] == 0 and big[49, 50] == 255


def test_strip_draws_the_template_window_where_it_was_found() -> None:
    sub = np.full((161, 161), 1000, np.uint16)
    sub[::2, ::2] = 1200  # some texture for the stretch
    tile = StripTile(sub, template_window((40.0, 100.0), 21), "1 NCC 0.90")
    lost = StripTile(sub, None, "2 LOST", lost=True)
    strip = compose_strip([tile, lost], tile_px=161, columns=2)
    assert strip.ndim == 3 and strip.shape[2] == 3
    green = (strip[:, :, 1] > 200) & (strip[:, :, 0] < 120)
    ys, xs = np.nonzero(green[:, :170])
    # the box spans pixel 30..50 in x and 90..110 in y of the first tile (drawn 4 px in from the edge)
    assert abs(xs.min() - 4 - 30) <= 1 and abs(xs.max() - 4 - 50) <= 1
    assert abs(ys.min() - 4 - 90) <= 1 and abs(ys.max() - 4 - 110) <= 1
    red = (strip[:, :, 0] > 200) & (strip[:, :, 1] < 100)
    assert red[:, 170:].any() and not red[:, :165].any()


def _designation() -> dict:
    return {"pixel": [600.0, 700.0], "right_pixel": [550.95, 699.99], "stereo_score": 0.951,
            "disparity_px": 49.02, "range_m": 5.0433, "range_3sigma_m": 0.1031, "method": "stereo",
            "p_rover_m": [5.224, 0.528, 0.393], "p_site_m": [5.238, 0.531, -0.238],
            "cov_p_site_m2": np.eye(3).tolist(), "pma_az_deg": 2.86, "pma_el_deg": -10.04,
            "advisories": [{"code": "ROCK_EDGE", "message": "within 10 px of a rock boundary", "value": 6.0}]}


def test_pick_text_shows_every_number_and_advisory() -> None:
    text = format_pick_markdown(Pick((600.0, 700.0), "L", _designation()))
    for part in ("(600.0, 700.0)", "(550.95, 699.99)", "0.951", "49.02", "5.043 m +/- 0.103 m",
                 "(5.224, 0.528, 0.393)", "(5.238, 0.531, -0.238)", "ROCK_EDGE", "rock boundary"):
        assert part in text
    assert "designation not available" in format_pick_markdown(Pick((1.0, 2.0), "L", error="designation not available"))
    assert "No pick" in format_pick_markdown(None)


def test_autosaved_pick_and_draft_come_back_after_restart(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    st = AppState(ws)
    st.set_pick(Pick((600.0, 700.0), "L", _designation()))
    st.draft.begin_add("MOB_GOTO_VTT", {"goal_x_m": -1.0})
    st.draft.commit()
    st.draft.begin_add("SEQ_WAIT", {"duration_s": 5.0})  # a form left open
    st.save_draft()
    assert ws.exists(PICKS_FILE) and ws.exists(DRAFT_FILE)

    again = AppState(Workspace(tmp_path / "ws"))
    problems = again.restore()
    assert again.pick is not None and again.pick.pixel == (600.0, 700.0)
    assert again.pick.designation is not None and again.pick.designation["range_m"] == 5.0433
    assert [c.mnemonic for c in again.draft.commands] == ["MOB_GOTO_VTT"]
    # a form left open in an older autosave is named, not silently dropped nor silently committed
    assert again.draft.pending is None and len(problems) == 1 and "SEQ_WAIT" in problems[0]


def test_corrupt_autosave_is_reported_not_fatal(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    ws.write_text(DRAFT_FILE, "{not json")
    st = AppState(ws)
    problems = st.restore()
    assert len(problems) == 1 and "draft not restored" in problems[0]
    assert st.draft.commands == []


def test_steps_text_marks_selection_pending_and_errors() -> None:
    class _Issue:
        index, severity = 1, "error"

    d = SequenceDraft()
    for m in ("VTT_UPDATE", "MOB_GOTO_VTT"):
        d.begin_add(m, {})
        d.commit()
    d.select(0)
    d.begin_add("SEQ_WAIT", {"duration_s": 3.0})
    text = format_steps_markdown(d, [_Issue()])
    lines = text.split("  \n")
    assert lines[0].startswith("\u25b6") and not any(line.startswith(">") for line in lines) and "**(error)**" in lines[1] and "being added" in lines[2]
    assert "no issues" in format_issues_markdown([])


def test_summary_text_has_status_and_final_error() -> None:
    s = summary_markdown({"status": "SUCCESS", "steps": 15, "vtt_updates": 16, "tracked": 16, "lost": 0,
                          "failures": 0, "final_target_error_m": 0.0101, "final_distance_to_target_m": 1.17,
                          "ncc_scores": [0.75, 0.97], "wall_s": 4.9})
    assert "SUCCESS" in s and "0.010 m" in s and "1.170 m" in s and "0.750 .. 0.970" in s
    plan = summary_markdown({"status": "FAILURE", "plan": True, "sequences": [{"name": "a", "status": "FAILURE"}],
                             "final_target_error_m": None}, title="Sol plan")
    assert "Sol plan: FAILURE" in plan and "`a`" in plan
    assert "**" in events_markdown(["t=10 s  VTT LOST: ncc 0.5"])


def test_serve_refuses_right_without_left(tmp_path: Path) -> None:
    from web.cli import build_parser

    args = build_parser().parse_args(["serve", "--right", str(tmp_path / "r.img"), "--workspace", str(tmp_path)])
    with pytest.raises(VttError, match="--right needs --product"):
        args.func(args)


def test_serve_takes_left_as_designate_and_terrain_name_it(tmp_path: Path) -> None:
    from web.cli import build_parser

    left, right = tmp_path / "l.img", tmp_path / "r.img"
    args = build_parser().parse_args(["serve", "--left", str(left), "--right", str(right)])
    assert (args.product, args.right) == (left, right)
    with pytest.raises(VttError, match=r"--product/--left .*l\.img' is not a file"):
        args.func(args)


def test_serve_defaults() -> None:
    from web.cli import build_parser

    args = build_parser().parse_args(["serve"])
    assert (args.port, args.host, args.scene, args.product, args.right) == (8080, "127.0.0.1", "default", None, None)


def test_non_loopback_host_gets_a_loud_warning() -> None:
    from web.serve_cli import host_warning

    assert host_warning("127.0.0.1") is None and host_warning("localhost") is None
    w = host_warning("0.0.0.0")
    assert w is not None and "only the access token" in w and "0.0.0.0" in w


def test_guarded_callbacks_turn_failures_into_notifications() -> None:
    from web.notify import guarded

    class _Client:
        def __init__(self) -> None:
            self.notes: list[tuple[str, str, str]] = []

        def add_notification(self, title: str, body: str, *, color: str, auto_close_seconds: float) -> None:
            self.notes.append((title, body, color))

    class _Event:
        def __init__(self, client: _Client) -> None:
            self.client = client

    @guarded("Saving")
    def expected(event: _Event) -> None:
        raise VttError("workspace path '../x' may not contain '..'")

    @guarded("Saving")
    def bug(event: _Event) -> None:
        raise KeyError("oops")

    c = _Client()
    assert expected(_Event(c)) is None and bug(_Event(c)) is None
    assert c.notes[0] == ("Saving failed", "workspace path '../x' may not contain '..'", "red")
    assert c.notes[1][0] == "Saving failed (internal error)" and "KeyError" in c.notes[1][1]


@pytest.mark.slow  # renders the scene's stereo pair (tens of seconds on a shared machine)
def test_range_first_then_advice_equals_the_one_step_designation(tmp_path: Path) -> None:
    from web import backend

    lp, rp, _ = backend.scene_pair("default", tmp_path / "pair")
    full = backend.designate(lp, rp, (560.0, 620.0))
    ranged = backend.designate_range(lp, rp, (560.0, 620.0))
    early = ranged.to_dict()
    assert early["advisories"] is None and early["range_m"] == full["range_m"]
    assert "checking" in format_pick_markdown(Pick((560.0, 620.0), "L", early))
    assert backend.advise(ranged) == full
