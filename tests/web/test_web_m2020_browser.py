"""End to end in Debian's Chromium: `vtt serve --product` on the real Perseverance NLF release (1288 x 968):
a real click on the board lands on the pixel under it, and the pick names what a left image alone cannot give
instead of a guessed ground-plane range; on a simulated Perseverance pair (`vtt render --rover m2020`) a click
designates by stereo, in the rover frame, the site frame named as not made. Screenshots go to
test-output/web/."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import REALWORLD_DATA_DIR
from tests.web.browser_harness import SHOTS, require_chromium, scene_canvas, serving, ui_page

pytestmark = pytest.mark.browser
sync_api = require_chromium()

NLF = REALWORLD_DATA_DIR / "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01.png"


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    if not NLF.is_file():
        pytest.skip(f"the real M2020 release is not in {REALWORLD_DATA_DIR}")
    ws = tmp_path_factory.mktemp("ws")
    with serving(ws, ["--product", str(NLF)]) as srv:
        yield {"url": srv.url, "ws": ws, "log": srv.log}


def test_a_click_on_the_non_square_image_picks_its_pixel(served: dict[str, Any]) -> None:
    from web import layout
    from web.click import pixel_to_world

    with ui_page(sync_api, served["url"]) as page:
        page.get_by_role("button", name="Images", exact=True).click()  # fit the board to this canvas
        time.sleep(4.0)
        page.screenshot(path=str(SHOTS / "m2020_01_board.png"))
        box = scene_canvas(page)
        view = layout.image_view(box["width"] / box["height"], image_aspect_hw=968 / 1288)
        want = (900.0, 700.0)
        world = pixel_to_world(layout.image_placement("left", 1288, 968), [want])
        u, v = layout.project_to_screen(view, world, int(box["width"]), int(box["height"]))[0]
        page.mouse.click(box["x"] + float(u), box["y"] + float(v))
        picks = Path(served["ws"]) / "state" / "picks.json"
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not picks.is_file():
            time.sleep(0.5)
        time.sleep(1.0)
        page.screenshot(path=str(SHOTS / "m2020_02_picked.png"))
    assert picks.is_file(), "no pick was stored:\n" + "".join(served["log"][-20:])
    pick = json.loads(picks.read_text())["current"]
    assert abs(pick["pixel"][0] - want[0]) < 1.5 and abs(pick["pixel"][1] - want[1]) < 1.5
    assert pick["designation"] is None and "not for a Perseverance product" in pick["error"]


def _click_pixel(page: Any, want: tuple[float, float], size: tuple[int, int]) -> None:
    from web import layout
    from web.click import pixel_to_world

    page.get_by_role("button", name="Images", exact=True).click()  # fit the board to this canvas
    time.sleep(4.0)
    box = scene_canvas(page)
    view = layout.image_view(box["width"] / box["height"], image_aspect_hw=size[1] / size[0])
    world = pixel_to_world(layout.image_placement("left", size[0], size[1]), [want])
    u, v = layout.project_to_screen(view, world, int(box["width"]), int(box["height"]))[0]
    page.mouse.click(box["x"] + float(u), box["y"] + float(v))


def test_a_click_on_a_simulated_pair_designates_in_the_rover_frame(tmp_path_factory: pytest.TempPathFactory) -> None:
    import numpy as np

    from tests.cli_run import vtt_json

    r = vtt_json(["render", "default", "--rover", "m2020", "--seed", "0", "--out",
                  str(tmp_path_factory.mktemp("pair"))])
    ws = tmp_path_factory.mktemp("ws_pair")
    want = (640.0, 800.0)
    with serving(ws, ["--product", r["left"], "--right", r["right"]]) as srv, ui_page(sync_api, srv.url) as page:
        _click_pixel(page, want, (1280, 960))
        picks = Path(ws) / "state" / "picks.json"
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline and not (picks.is_file() and json.loads(picks.read_text())
                                                   .get("current", {}).get("designation")):
            time.sleep(0.5)
        page.get_by_text("not made:", exact=False).first.wait_for(timeout=60_000)
        page.screenshot(path=str(SHOTS / "m2020_03_pair_pick.png"))
        log = "".join(srv.log[-20:])
    d = json.loads(picks.read_text())["current"]["designation"]
    assert d is not None, log
    assert d["method"] == "stereo" and d["p_site_m"] is None and "no rover attitude" in d["site_frame_unavailable"]
    truth = np.load(r["xyz_truth"]).astype(float)
    p = np.asarray(d["p_rover_m"])
    t = truth[int(round(d["pixel"][1])), int(round(d["pixel"][0]))]
    assert np.linalg.norm(p - t) < 0.05, (p, t)
