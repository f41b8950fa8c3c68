"""End to end in Debian's Chromium: `vtt serve` on a temporary workspace, a real click on the target rock
in the left image, the range compared with `vtt designate`, a sequence built and downloaded as `.seq`
(validated by the sequencer), a dry-run to its summary, and a reload that keeps the pick and draft.

Screenshots of each step go to test-output/web/.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.web.browser_harness import (
    DRYRUN_TIMEOUT_MS,
    REPO,
    SHOTS,
    UI_TIMEOUT_MS,
    fill_and_send,
    require_chromium,
    saved_draft,
    scene_canvas,
    serving,
    target_pixel,
    ui_page,
)

pytestmark = pytest.mark.browser
sync_api = require_chromium()


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """`vtt serve` as a subprocess; yields its URL (with the access token) and workspace once printed."""
    with serving(tmp_path_factory.mktemp("ws")) as srv:
        yield {"url": srv.url, "ws": srv.ws, "log": srv.log}


@pytest.fixture(scope="module")
def page(served: dict[str, Any]) -> Iterator[Any]:
    with ui_page(sync_api, served["url"], accept_downloads=True) as pg:
        yield pg


def test_the_page_without_the_token_is_refused(served: dict[str, Any]) -> None:
    import urllib.error
    import urllib.request

    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(served["url"].split("?")[0], timeout=10)
    assert err.value.code == 403


def _shot(pg: Any, name: str) -> None:
    pg.screenshot(path=str(SHOTS / f"{name}.png"))


def _picks(ws: Path) -> dict[str, Any]:
    return json.loads((ws / "state" / "picks.json").read_text())


def test_click_on_the_target_designates_it_like_the_cli(page: Any, served: dict[str, Any]) -> None:
    from web import layout
    from web.click import pixel_to_world

    ws = served["ws"]
    _shot(page, "01_loaded")
    page.get_by_role("button", name="Images", exact=True).click()  # fit the board to this canvas
    time.sleep(4.0)
    box = scene_canvas(page)
    target = target_pixel(ws)
    view = layout.image_view(box["width"] / box["height"])
    world = pixel_to_world(layout.image_placement("left", 1024, 1024), [target])
    u, v = layout.project_to_screen(view, world, int(box["width"]), int(box["height"]))[0]
    page.mouse.click(box["x"] + float(u), box["y"] + float(v))
    page.get_by_text("Target, site frame").wait_for()
    time.sleep(1.0)
    _shot(page, "02_picked")

    pick = _picks(ws)["current"]
    assert abs(pick["pixel"][0] - target[0]) < 1.5 and abs(pick["pixel"][1] - target[1]) < 1.5
    d = pick["designation"]
    assert d is not None and d["right_pixel"] is not None
    assert page.get_by_text(f"{d['range_m']:.3f} m +/- {d['range_3sigma_m']:.3f} m", exact=False).count() >= 1

    out = subprocess.run([sys.executable, "-m", "web.cli", "designate", "--scene", "default", "--pixel",
                          repr(pick["pixel"][0]), repr(pick["pixel"][1]), "--json",
                          "--workspace", str(ws / "scene-products" / "default")],
                         cwd=REPO, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)
    assert cli["range_m"] == pytest.approx(d["range_m"], abs=1e-6)
    assert cli["range_3sigma_m"] == pytest.approx(d["range_3sigma_m"], abs=1e-6)
    assert np.allclose(cli["p_site_m"], d["p_site_m"], atol=1e-6)
    scene_target = np.array([10.0, 0.4])  # default scene target, north of the rover
    assert np.linalg.norm(np.asarray(d["p_site_m"][:2]) - scene_target) < 0.5

    page.get_by_role("button", name="3D", exact=True).click()
    time.sleep(5.0)
    _shot(page, "03_pick_3d")
    # back to the board: software WebGL renders the terrain at a few frames per second and slows the page
    page.get_by_role("button", name="Images", exact=True).click()


def _wait_for_new_pick(ws: Path, old_time_s: float, timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        cur = _picks(ws)["current"]
        if cur["time_s"] > old_time_s and (cur["designation"] is not None or cur["error"] is not None):
            return cur
        time.sleep(0.25)
    raise AssertionError("no new pick arrived")


def test_click_on_the_zoomed_crop_maps_through_the_crop(page: Any, served: dict[str, Any]) -> None:
    from web import layout
    from web.click import Crop, pixel_to_world

    ws = served["ws"]
    first = _picks(ws)["current"]
    page.get_by_role("button", name="Images", exact=True).click()
    page.get_by_role("tab", name="Images", exact=True).click()
    page.get_by_label("Zoom").click()
    page.get_by_role("option", name="4x", exact=True).click()
    time.sleep(4.0)
    crop = Crop.around(first["pixel"], 4.0, 1024, 1024)
    wanted = (first["pixel"][0] + 30.0, first["pixel"][1] + 20.0)
    box = scene_canvas(page)
    view = layout.image_view(box["width"] / box["height"])
    world = pixel_to_world(layout.image_placement("left", 1024, 1024, crop), [wanted])
    u, v = layout.project_to_screen(view, world, int(box["width"]), int(box["height"]))[0]
    page.mouse.click(box["x"] + float(u), box["y"] + float(v))
    got = _wait_for_new_pick(ws, first["time_s"])
    _shot(page, "03b_zoomed_pick")
    # one screen pixel is about half an image pixel at 4x: the click lands within a pixel of the aim
    assert abs(got["pixel"][0] - wanted[0]) < 1.0 and abs(got["pixel"][1] - wanted[1]) < 1.0
    # back to the target pick through the exact-pixel fallback, at full view
    page.get_by_label("Zoom").click()
    page.get_by_role("option", name="1x", exact=True).click()
    page.get_by_role("tab", name="Pick", exact=True).click()
    page.get_by_text("Pick an exact pixel").click()
    exact = (round(first["pixel"][0], 2), round(first["pixel"][1], 2))
    fill_and_send(page.get_by_label("x (sample) [px]"), f"{exact[0]:.2f}", enter=False)
    fill_and_send(page.get_by_label("y (line) [px]"), f"{exact[1]:.2f}")
    before = _picks(ws)["current"]["time_s"]
    page.get_by_role("button", name="Designate pixel", exact=True).click()
    again = _wait_for_new_pick(ws, before)
    assert again["pixel"] == pytest.approx(list(exact), abs=1e-6)
    assert again["designation"]["range_m"] == pytest.approx(first["designation"]["range_m"], abs=0.02)


def test_the_sky_optical_depth_typed_goes_with_the_pick(page: Any, served: dict[str, Any]) -> None:
    """The sol's tau typed under Designation options reaches the server with the pick: one outside the
    skylight table is refused on the page with the allowed range; back at 0 (the product's own sky) the
    same pixel designates as before. (That an accepted tau moves the IN_SHADOW limit is tested on the
    panel in test_web_pick_options.py: the default scene's target is sunlit.)"""
    ws = served["ws"]
    first = _picks(ws)["current"]
    page.get_by_role("tab", name="Pick", exact=True).click()
    page.get_by_text("Designation options").click()
    tau = page.get_by_label("Sky optical depth (tau)")
    fill_and_send(tau, "0.05")
    time.sleep(0.5)
    page.get_by_role("button", name="Designate pixel", exact=True).click()
    refused = _wait_for_new_pick(ws, first["time_s"])
    assert refused["designation"] is None
    assert "sky optical depth = 0.05; allowed: an optical depth in [0.1, 6]" in refused["error"]
    page.get_by_text("allowed: an optical depth in [0.1, 6]", exact=False).first.wait_for()
    _shot(page, "03c_tau_refused")
    fill_and_send(tau, "0")
    time.sleep(0.5)
    page.get_by_role("button", name="Designate pixel", exact=True).click()
    again = _wait_for_new_pick(ws, refused["time_s"])
    assert again["error"] is None and again["pixel"] == pytest.approx(first["pixel"], abs=1e-6)
    assert again["designation"]["range_m"] == pytest.approx(first["designation"]["range_m"], abs=1e-9)
    page.get_by_text("Designation options").click()  # folded again, as the later steps expect the panel


def test_build_download_and_validate_a_seq(page: Any, served: dict[str, Any]) -> None:
    from sequencer.dictionary import load_dictionary
    from sequencer.fprime import load_fprime_seq
    from sequencer.validate import validate_sequence

    page.get_by_role("tab", name="Sequence", exact=True).click()
    page.get_by_role("button", name="IMAGE", exact=True).click()
    page.get_by_role("button", name="Save step", exact=True).wait_for()
    page.get_by_role("button", name="Save step", exact=True).click()
    page.get_by_text("VTT_DESIGNATE_IMAGE", exact=True).first.wait_for()
    page.get_by_role("button", name="Add command", exact=True).click()  # MOB_GOTO_VTT is preselected
    goal_x = page.get_by_label("goal_x_m [m] *")
    fill_and_send(goal_x, "-1")
    page.get_by_text("no issues", exact=False).wait_for()
    _shot(page, "04_goto_form")
    page.get_by_role("button", name="Save step", exact=True).click()
    time.sleep(1.0)
    with page.expect_download(timeout=UI_TIMEOUT_MS) as dl:
        page.get_by_role("button", name="Download .seq", exact=True).click()
    path = Path(tempfile.mkdtemp()) / "draft.seq"
    dl.value.save_as(path)
    _shot(page, "05_downloaded")

    dictionary = load_dictionary()
    loaded = load_fprime_seq(path, dictionary)
    assert loaded.sequence is not None, [str(i) for i in loaded.issues]
    issues = list(loaded.issues) + validate_sequence(loaded.sequence, dictionary)
    assert not [i for i in issues if i.is_error], [str(i) for i in issues]
    cmds = loaded.sequence.commands
    assert [c.mnemonic for c in cmds] == ["VTT_DESIGNATE_IMAGE", "MOB_GOTO_VTT"]
    pick = _picks(served["ws"])["current"]
    assert cmds[0].args["x_px"] == pytest.approx(pick["pixel"][0], abs=0.01)
    assert cmds[0].args["range_m"] == pytest.approx(pick["designation"]["range_m"], abs=1e-3)
    assert cmds[1].args["goal_x_m"] == pytest.approx(-1.0)


def test_dry_run_reaches_its_summary(page: Any) -> None:
    page.get_by_role("tab", name="Dry-run", exact=True).click()
    page.get_by_role("button", name="Run dry-run of the sequence", exact=True).click()
    page.get_by_text("Final target error", exact=True).wait_for(timeout=DRYRUN_TIMEOUT_MS)
    time.sleep(2.0)
    _shot(page, "06_dryrun_summary")
    summary = page.get_by_text(re.compile(r"^Dry-run: [A-Z_]+")).first.locator("xpath=..").inner_text()
    assert "Dry-run: SUCCESS" in summary, summary
    m = re.search(r"Final target error\s+([0-9.]+) m", summary)
    assert m is not None and float(m.group(1)) < 0.25, summary
    page.get_by_text("VTT subframes (template window)").scroll_into_view_if_needed()
    time.sleep(1.0)
    _shot(page, "06b_dryrun_strip")
    page.get_by_role("tab", name="Sol plan", exact=True).click()
    page.get_by_role("button", name="Run the sol plan", exact=True).wait_for()
    _shot(page, "06c_sol_plan_tab")
    page.get_by_role("button", name="3D", exact=True).click()
    time.sleep(6.0)
    _shot(page, "07_dryrun_3d")
    page.get_by_role("button", name="Images", exact=True).click()


def test_reload_keeps_the_pick_and_the_draft(page: Any, served: dict[str, Any]) -> None:
    page.reload()
    page.wait_for_selector("canvas", timeout=UI_TIMEOUT_MS)
    page.get_by_text("Target, site frame").wait_for()
    page.get_by_role("tab", name="Sequence", exact=True).click()
    page.get_by_text("MOB_GOTO_VTT", exact=True).first.wait_for()
    assert page.get_by_text("VTT_DESIGNATE_IMAGE", exact=True).count() >= 1
    _shot(page, "08_after_reload")
    assert _draft_commands(served["ws"]) == ["VTT_DESIGNATE_IMAGE", "MOB_GOTO_VTT"]


def test_a_second_tab_sees_the_same_plan_and_edits_reach_the_first(page: Any, served: dict[str, Any]) -> None:
    other = page.context.new_page()
    try:
        other.goto(served["url"])
        other.wait_for_selector("canvas", timeout=UI_TIMEOUT_MS)
        other.get_by_text("Target, site frame").wait_for()
        other.get_by_role("tab", name="Sequence", exact=True).click()
        other.get_by_text("MOB_GOTO_VTT", exact=True).first.wait_for()
        other.get_by_label("Command", exact=True).click()
        other.get_by_role("option", name="SEQ_WAIT", exact=True).click()
        other.get_by_role("button", name="Add command", exact=True).click()
        other.get_by_role("button", name="Save step", exact=True).click()
        # the first tab shows the third step without a reload
        page.get_by_role("tab", name="Sequence", exact=True).click()
        page.get_by_text("SEQ_WAIT", exact=True).first.wait_for()
        _shot(other, "09_second_tab")
    finally:
        other.close()
    assert _draft_commands(served["ws"], 3) == ["VTT_DESIGNATE_IMAGE", "MOB_GOTO_VTT", "SEQ_WAIT"]


HOSTILE_SEQUENCE = """format_version: 1
name: hostile
sol: 992
scene: default
description: '<img src=x onerror="window.__pwned=(window.__pwned||0)+1">'
commands:
  - cmd: VTT_DESIGNATE_SITE
    args: {x_m: 4.0, y_m: 0.0, z_m: 0.0,
           target_name: '<iframe srcdoc="<script>parent.__pwned=(parent.__pwned||0)+1</script>"></iframe>'}
    comment: '<img src=x onerror="window.__pwned=(window.__pwned||0)+1">'
  - cmd: VTT_UPDATE
    args: {'<img src=y onerror="window.__pwned=(window.__pwned||0)+1">': 1}
"""


def test_an_uploaded_sequence_full_of_html_runs_no_script_and_shows_the_text(page: Any, served: dict[str, Any]) -> None:
    path = Path(tempfile.mkdtemp()) / "hostile.yaml"
    path.write_text(HOSTILE_SEQUENCE)
    page.on("dialog", lambda d: d.dismiss())
    page.get_by_role("tab", name="Sequence", exact=True).click()
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Upload sequence (.yaml/.seq)").click()
    chooser.value.set_files(str(path))
    page.get_by_text("iframe srcdoc=", exact=False).first.wait_for()  # the target name, shown as text
    page.get_by_text("onerror=", exact=False).first.wait_for()  # the bad argument name, in the issues
    time.sleep(2.0)  # give an injected frame or image time to load and fire
    _shot(page, "10_hostile_sequence")
    assert page.evaluate("window.__pwned === undefined")
    assert page.locator("iframe[srcdoc]").count() == 0 and page.locator("img[src='x'], img[src='y']").count() == 0
    assert (served["ws"] / "sequences" / "hostile.yaml").exists()


def _open_tab(context: Any, url: str) -> Any:
    pg = context.new_page()
    pg.goto(url)
    pg.wait_for_selector("canvas", state="attached", timeout=UI_TIMEOUT_MS)
    pg.get_by_role("tab", name="Pick", exact=True).wait_for(timeout=120_000)
    return pg


def _draft_commands(ws: Path, n: int | None = None) -> list[str]:
    """The autosaved draft's commands (waiting for `n` of them: the autosave follows an edit shortly)."""
    def count(d: dict[str, Any]) -> int:
        return len(d.get("sequence", {}).get("commands", []))

    draft = saved_draft(ws, None if n is None else (lambda d: count(d) >= n))
    return [c["cmd"] for c in draft["sequence"]["commands"]]


def test_two_tabs_editing_at_once_lose_nothing(page: Any, served: dict[str, Any]) -> None:
    ws = served["ws"]
    before = _draft_commands(ws)
    other = _open_tab(page.context, served["url"])
    try:
        tabs = ((page, "SEQ_WAIT"), (other, "VTT_CLEAR"))
        for pg, mnemonic in tabs:  # both forms open at once, each tab its own
            pg.get_by_role("tab", name="Sequence", exact=True).click()
            pg.get_by_label("Command", exact=True).click()
            pg.get_by_role("option", name=mnemonic, exact=True).click()
            pg.get_by_role("button", name="Add command", exact=True).click()
            pg.get_by_role("button", name="Save step", exact=True).wait_for()
        for pg, mnemonic in tabs:  # opening a form in one tab left the other's alone
            assert pg.get_by_text(f"New {mnemonic}", exact=False).count() >= 1
        for pg, _ in tabs:  # both press Save step, back to back
            pg.get_by_role("button", name="Save step", exact=True).click()
        deadline = time.monotonic() + 30.0
        while len(_draft_commands(ws)) < len(before) + 2 and time.monotonic() < deadline:
            time.sleep(0.1)  # autosaved within a second of each change
        assert _draft_commands(ws) == before + ["SEQ_WAIT", "VTT_CLEAR"] or \
            _draft_commands(ws) == before + ["VTT_CLEAR", "SEQ_WAIT"]
        for pg, _ in tabs:  # each tab lists both new steps
            pg.get_by_text("VTT_CLEAR", exact=True).first.wait_for()
            pg.get_by_text("SEQ_WAIT", exact=True).first.wait_for()
        _shot(other, "11_two_tabs")
    finally:
        other.close()


@pytest.mark.slow
def test_six_tabs_designating_at_once_each_see_their_own_pick(page: Any, served: dict[str, Any]) -> None:
    target = target_pixel(served["ws"])
    pages = [page] + [_open_tab(page.context, served["url"]) for _ in range(5)]
    pixels = [(round(target[0] + 12.0 * (k - 2.5), 1), round(target[1] + 4.0 * (k % 2), 1)) for k in range(6)]
    try:
        for pg, (x, y) in zip(pages, pixels, strict=True):
            pg.get_by_role("tab", name="Pick", exact=True).click()
            fold = pg.get_by_text("Pick an exact pixel")
            if not pg.get_by_label("x (sample) [px]").is_visible():
                fold.click()
            fill_and_send(pg.get_by_label("x (sample) [px]"), f"{x:.2f}", enter=False)
            fill_and_send(pg.get_by_label("y (line) [px]"), f"{y:.2f}")
        for pg in pages:  # six clicks within a fraction of a second: the designations overlap
            pg.get_by_role("button", name="Designate pixel", exact=True).click()
        for k, (pg, (x, y)) in enumerate(zip(pages, pixels, strict=True)):
            pg.get_by_text(f"({x:.1f}, {y:.1f}) on", exact=False).first.wait_for(timeout=120_000)
            pg.get_by_text("Range", exact=True).first.wait_for(timeout=120_000)
            others = [p for j, p in enumerate(pixels) if j != k]
            assert all(pg.get_by_text(f"({ox:.1f}, {oy:.1f}) on", exact=False).count() == 0 for ox, oy in others)
        _shot(pages[-1], "12_six_tabs")
    finally:
        for pg in pages[1:]:
            pg.close()


def test_the_sequence_name_is_renamed_on_enter_not_while_typing(page: Any, served: dict[str, Any]) -> None:
    page.get_by_role("tab", name="Sequence", exact=True).click()
    # viser labels its text inputs without tying the label to the input: the input after the label
    field = page.get_by_text("Sequence name", exact=True).locator("xpath=following::input[1]")

    def saved_name() -> str:  # no autosave yet (this test alone): the draft's own default name
        return str(saved_draft(served["ws"], timeout_s=0.0).get("sequence", {}).get("name", "draft"))

    before = saved_name()
    field.fill("renamed_on_enter")
    time.sleep(2.0)  # longer than the autosave's longest delay: a keystroke rename would be on disk
    assert saved_name() == before != "renamed_on_enter"
    field.press("Enter")
    renamed = saved_draft(served["ws"], lambda d: d["sequence"]["name"] == "renamed_on_enter")
    assert renamed["sequence"]["name"] == "renamed_on_enter"
    assert [c["what"] for c in renamed["changes"]].count("renamed the sequence renamed_on_enter") == 1
