"""The Dry-run tab's final front Hazcam pair on a real (browser-less) viser server: thumbnails and the IDD
answer after an approach, the pair opened on the image board, and a pick on it designated as an
instrument target (range, 3 sigma, rover frame, IDD), as a pick on a Navcam image is."""

from __future__ import annotations

import numpy as np
import viser

from tests.sequencer.test_end_of_approach import SHORT_APPROACH
from web.final_hazcam import THUMBNAIL_PX
from web.pick_panel import PickPanel


def test_a_run_without_an_approach_says_there_is_no_pair(panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, dry = panels
    seq.upload("no_approach.yaml", SHORT_APPROACH.split("  - cmd: MOB_GOTO_VTT")[0].encode())
    panels.run()
    assert dry.h["hazcam_open"].disabled
    assert "no approach ended" in dry.h["hazcam_info"].content
    assert not dry.open_final_hazcam()


def test_the_pair_is_shown_opened_on_the_board_and_a_pick_on_it_is_the_instrument_target(
        server: viser.ViserServer, panels) -> None:  # type: ignore[no-untyped-def]
    state, seq, dry = panels
    seq.upload("short_approach.yaml", SHORT_APPROACH.encode())
    panels.run()
    assert not dry.h["hazcam_open"].disabled
    shown = np.asarray(dry.h["hazcam_left"].image)
    assert shown.shape == (THUMBNAIL_PX, THUMBNAIL_PX, 3) and shown.std() > 5.0  # a picture, not the blank
    info = dry.h["hazcam_info"].content
    assert "Final front Hazcam pair" in info and "NOT reachable" in info and "beyond its reach" in info

    assert dry.open_final_hazcam()
    left, right = state.left, state.right
    assert left is not None and right is not None
    assert str(left.source.label["INSTRUMENT_ID"]) == "FRONT_HAZCAM_LEFT"
    assert left.source.camera.model_type == "CAHVORE" and right.source.camera.model_type == "CAHVORE"
    assert sorted(state.workspace.list("products")) == ["products/dryrun_short_approach_final_hazcam_left.img",
                                                         "products/dryrun_short_approach_final_hazcam_right.img"]
    assert left.name.startswith("1F")  # a MER1 front Hazcam product id

    # a pick on the ground about a metre in front of the wheels, as the planner would click it
    pick = PickPanel(server, state).designate((512.0, 820.0))
    d = pick.designation
    assert pick.error is None and d is not None, pick.error
    assert d["method"] == "stereo" and d["right_pixel"] is not None
    assert 0.5 < d["range_m"] < 2.5 and 0.0 < d["range_3sigma_m"] < 0.1
    p_rover = np.asarray(d["p_rover_m"])
    assert 0.5 < p_rover[0] < 2.0 and abs(p_rover[1]) < 0.5
    text = dry.h["hazcam_pick"].content
    assert "Instrument target" in text and f"{d['range_m']:.3f}" in text and "IDD (this pick)" in text
