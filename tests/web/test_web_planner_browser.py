"""The planner's tools end to end in Debian's Chromium: a shipped sequence loaded, its timeline figure
drawn and re-drawn on an edit, undo and redo, two saves listed as versions and compared, and a flight
rule's violation shown on its step.

Screenshots go to test-output/web/ (planner_*.png).
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from tests.web.browser_harness import (
    REPO,
    SHOTS,
    chromium_context,
    fill_and_send,
    open_ui,
    require_chromium,
    saved_draft,
    scene_canvas,
    serving,
)

pytestmark = pytest.mark.browser
sync_api = require_chromium()

VIEWPORT = {"width": 1440, "height": 900}  # taller than the harness's: the Sequence tab's planner folders need it
APPROACH = REPO / "sequences" / "sol1100_approach.yaml"


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """`vtt serve` as a subprocess (tests/web/browser_harness.py), on its own workspace."""
    with serving(tmp_path_factory.mktemp("ws")) as srv:
        yield {"url": srv.url, "ws": srv.ws, "log": srv.log}


@pytest.fixture(scope="module")
def page(served: dict[str, Any]) -> Iterator[Any]:
    SHOTS.mkdir(parents=True, exist_ok=True)
    with chromium_context(sync_api, viewport=VIEWPORT) as ctx:
        pg = open_ui(ctx, served["url"])
        pg.get_by_role("tab", name="Sequence", exact=True).click()
        yield pg


def _shot(pg: Any, name: str) -> None:
    pg.screenshot(path=str(SHOTS / f"planner_{name}.png"), full_page=True)


def _upload(pg: Any, path: Path) -> None:
    with pg.expect_file_chooser() as chooser:
        pg.get_by_role("button", name="Upload sequence (.yaml/.seq)").click()
    chooser.value.set_files(str(path))


def _timeline_rows(pg: Any) -> list[str]:
    """The y-axis labels (one per step) of the first Plotly figure on the page: the timeline."""
    return [t.strip() for t in pg.locator(".js-plotly-plot").first.locator(".yaxislayer-above .ytick text")
            .all_text_contents()]


def _wait_rows(pg: Any, want: list[str], timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    rows: list[str] = []
    while time.monotonic() < deadline:
        rows = sorted(_timeline_rows(pg))  # the DOM's tick order is the axis's, bottom-up or top-down
        if rows == sorted(want):
            return
        time.sleep(0.2)
    raise AssertionError(f"timeline rows {rows}, wanted {want}")


APPROACH_ROWS = ["1. VTT_DESIGNATE_SITE", "2. VTT_UPDATE", "3. MOB_GOTO_VTT", "4. IMG_PANCAM_ACQUIRE"]


def test_a_shipped_sequence_draws_its_timeline(page: Any) -> None:
    _upload(page, APPROACH)
    page.get_by_text("IMG_PANCAM_ACQUIRE", exact=True).first.wait_for()
    page.locator(".js-plotly-plot").first.wait_for()
    _wait_rows(page, APPROACH_ROWS)
    page.get_by_text("17 VTT updates", exact=False).first.wait_for()
    page.get_by_text("energy 18.5 of 60 Wh (31 %): ok", exact=False).wait_for()
    page.locator(".js-plotly-plot").first.scroll_into_view_if_needed()
    _shot(page, "01_timeline")


def test_adding_a_command_re_draws_the_timeline_and_undo_redo_walk_it(page: Any) -> None:
    page.get_by_label("Command", exact=True).click()
    page.get_by_role("option", name="SEQ_WAIT", exact=True).click()
    page.get_by_role("button", name="Add command", exact=True).click()
    page.get_by_role("button", name="Save step", exact=True).click()
    _wait_rows(page, APPROACH_ROWS + ["5. SEQ_WAIT"])
    _shot(page, "02_added")
    page.get_by_role("button", name="Undo", exact=True).click()
    _wait_rows(page, APPROACH_ROWS)
    assert page.get_by_text("SEQ_WAIT", exact=True).count() <= 1  # only the Command dropdown's own value
    page.get_by_role("button", name="Redo", exact=True).click()
    _wait_rows(page, APPROACH_ROWS + ["5. SEQ_WAIT"])
    _shot(page, "03_redone")


def test_two_saves_are_two_versions_with_a_diff_and_two_timelines(page: Any, served: dict[str, Any]) -> None:
    page.get_by_role("button", name="Save to workspace", exact=True).click()
    page.get_by_text("1 saved versions", exact=False).wait_for()
    page.get_by_role("button", name="Undo", exact=True).click()  # back to the shipped four steps
    _wait_rows(page, APPROACH_ROWS)
    page.get_by_role("button", name="Save to workspace", exact=True).click()
    page.get_by_text("2 saved versions", exact=False).wait_for()
    versions = served["ws"] / "versions" / "sol1100_approach"
    assert sorted(p.name for p in versions.iterdir()) == ["v0001.yaml", "v0002.yaml"]
    page.get_by_role("button", name="Compare versions", exact=True).click()
    diff = page.locator("pre").filter(has_text="+++ versions/sol1100_approach/v0002.yaml")
    diff.wait_for()
    text = diff.inner_text()
    assert "-- cmd: SEQ_WAIT" in text and "--- versions/sol1100_approach/v0001.yaml" in text
    page.get_by_text("v1 to v2:", exact=False).wait_for()
    both = page.locator(".js-plotly-plot").filter(has_text="v1: ").filter(has_text="v2: ")
    both.wait_for()
    both.scroll_into_view_if_needed()
    _shot(page, "04_versions_diff")


def test_a_broken_budget_shows_its_rule_on_the_step(page: Any, tmp_path: Path) -> None:
    doc = yaml.safe_load(APPROACH.read_text())
    doc["name"] = "tight_energy"
    doc["budget"]["energy_wh"] = 10  # the approach needs 18.5 Wh
    path = tmp_path / "tight_energy.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    _upload(page, path)
    rule = page.get_by_text(re.compile(r"FR-ENERGY"))
    rule.first.wait_for()
    steps = page.get_by_text("brings the predicted energy to", exact=False).first
    line = steps.locator("xpath=..").inner_text()
    assert "error" in line and "FR-ENERGY" in line
    # under step 3 (MOB_GOTO_VTT) and before step 4
    block = page.get_by_text("MOB_GOTO_VTT", exact=True).first.locator("xpath=ancestor::p[1]").inner_text()
    assert block.index("3.") < block.index("FR-ENERGY") < block.index("4.")
    page.get_by_text("over: FR-ENERGY error", exact=False).wait_for()
    _shot(page, "05_rule_on_step")


@pytest.mark.slow
def test_a_click_on_the_3d_terrain_places_a_keep_out_zone_that_fr_keepout_checks(page: Any,
                                                                                 served: dict[str, Any]) -> None:
    from tracker.sim.scene import load_scene
    from web import layout

    _upload(page, APPROACH)
    page.get_by_text("energy 18.5 of 60 Wh (31 %): ok", exact=False).wait_for()
    page.get_by_text("Keep-out zones", exact=True).click()  # the folder starts folded
    radius = page.get_by_label("Radius [m]")
    fill_and_send(radius, "0.5")
    page.get_by_role("button", name="Place a keep-out zone", exact=True).click()
    page.get_by_role("button", name=re.compile("Click the 3D terrain")).wait_for()
    page.get_by_role("button", name="3D", exact=True).click()
    time.sleep(6.0)  # software WebGL: let the camera move and the terrain draw
    scene = load_scene("default")
    aim = np.array([5.0, 0.2, float(scene.terrain.surface_z_m(np.array([5.0]), np.array([0.2]))[0])])
    view = layout.scene_view(np.asarray(scene.rover_start.translation_m, float), np.asarray(scene.target.p_site_m))
    box = scene_canvas(page)
    u, v = layout.project_to_screen(view, aim[None, :], int(box["width"]), int(box["height"]))[0]
    page.mouse.click(box["x"] + float(u), box["y"] + float(v))
    page.get_by_text("1 keep-out zone(s)", exact=False).wait_for()
    _shot(page, "06_keep_out_3d")
    zones = saved_draft(served["ws"], lambda d: d["sequence"].get("keep_out"))["sequence"]["keep_out"]
    assert len(zones) == 1 and zones[0]["radius_m"] == 0.5
    assert np.hypot(zones[0]["center_site_m"][0] - 5.0, zones[0]["center_site_m"][1] - 0.2) < 0.3, zones
    page.get_by_text(re.compile("FR-KEEPOUT")).first.wait_for()  # on the MOB_GOTO_VTT step and in the list
    page.get_by_role("button", name="Images", exact=True).click()
