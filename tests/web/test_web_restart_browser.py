"""kill -9 of the real `vtt serve` right after an edit or while it is saved, then a restart on the same
workspace, in Debian's Chromium: the page shows every edit it showed before the kill, and Undo walks
back through the edits made before it (the undo history came back with the draft).

The first kill comes as soon as the page shows the last step, without waiting for any autosave: an edit
the page has shown must already be on disk (web/draft_store.py writes it before any tab redraws). The
second comes right after the click on Save step: the draft comes back before or after that step, and
Undo goes one state back from it.
Screenshots go to test-output/web/ (restart_*.png).
"""

from __future__ import annotations

import json
import re
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.web.browser_harness import (
    SHOTS,
    UI_TIMEOUT_MS,
    Served,
    chromium_context,
    fill_and_send,
    open_ui,
    require_chromium,
    serving,
    type_and_submit,
)

pytestmark = pytest.mark.browser
sync_api = require_chromium()

NAME = "after_restart"
NOT_RESTORED = re.compile(r"not restored")  # the server's warning when the draft or its undo history is unreadable


def _sequence_tab(pg: Any) -> None:
    pg.get_by_role("tab", name="Sequence", exact=True).click()
    pg.get_by_label("Command", exact=True).wait_for()


def _open_wait_form(pg: Any, duration_s: int) -> None:
    """Open the form of a SEQ_WAIT of `duration_s` (a value no other step has), filled in."""
    pg.get_by_label("Command", exact=True).click()
    pg.get_by_role("option", name="SEQ_WAIT", exact=True).click()
    pg.get_by_role("button", name="Add command", exact=True).click()
    field = pg.get_by_label("duration_s [s] *")
    fill_and_send(field, str(duration_s))
    pg.get_by_text(f"duration_s={duration_s}", exact=False).first.wait_for()  # the form's own view


def _add_wait(pg: Any, duration_s: int) -> None:
    """Add a SEQ_WAIT of `duration_s` and wait until the form has closed on the committed step."""
    _open_wait_form(pg, duration_s)
    pg.get_by_role("button", name="Save step", exact=True).click()
    pg.get_by_role("button", name="Save step", exact=True).wait_for(state="hidden")


def _name_field(pg: Any) -> Any:
    # viser labels its text inputs without tying the label to the input: the input after the label
    return pg.get_by_text("Sequence name", exact=True).locator("xpath=following::input[1]")


def _step_list(pg: Any) -> list[int]:
    """The SEQ_WAIT durations the page's step list shows, in order ([] while a form is open)."""
    texts = pg.get_by_text(re.compile(r"\d\. SEQ_WAIT duration_s=")).all_text_contents()
    if any("being added" in t for t in texts):
        return []
    return [int(d) for t in texts for d in re.findall(r"SEQ_WAIT duration_s=(\d+)", t)]


def _wait_steps(pg: Any, durations: list[int], timeout_s: float = UI_TIMEOUT_MS / 1000.0) -> None:
    """Until the step list shows exactly these SEQ_WAITs, in order."""
    deadline = time.monotonic() + timeout_s
    shown = _step_list(pg)
    while shown != durations:
        if time.monotonic() > deadline:
            raise AssertionError(f"the step list shows {shown}, wanted {durations}")
        time.sleep(0.05)
        shown = _step_list(pg)


def _wait_text(pg: Any, text: str) -> None:
    pg.get_by_text(text, exact=False).first.wait_for(state="attached")


def _kill(served: Served) -> None:
    assert served.proc is not None
    served.proc.send_signal(signal.SIGKILL)
    assert served.proc.wait(timeout=20) == -signal.SIGKILL


@pytest.fixture(scope="module")
def context() -> Iterator[Any]:
    SHOTS.mkdir(parents=True, exist_ok=True)
    with chromium_context(sync_api) as ctx:
        yield ctx


def test_edits_made_before_a_kill_9_come_back_after_the_restart(tmp_path: Path, context: Any) -> None:
    workspace = tmp_path / "ws"
    with serving(workspace) as first:
        pg = open_ui(context, first.url)
        _sequence_tab(pg)
        _add_wait(pg, 9001)
        _add_wait(pg, 9002)
        _wait_steps(pg, [9001, 9002])
        type_and_submit(_name_field(pg), NAME)
        _wait_text(pg, f"No saved versions of {NAME}")  # the Versions folder follows the committed name
        _add_wait(pg, 9003)
        _wait_steps(pg, [9001, 9002, 9003])
        _kill(first)  # at once: no autosave delay is waited for
        pg.screenshot(path=str(SHOTS / "restart_01_before_kill.png"), full_page=True)
        pg.close()
    on_disk = json.loads((workspace / "state" / "draft.json").read_text())
    assert [c["args"]["duration_s"] for c in on_disk["sequence"]["commands"]] == [9001.0, 9002.0, 9003.0]
    with serving(workspace) as second:
        assert not second.wait_for_line(NOT_RESTORED, 0.0), "".join(second.log)
        pg = open_ui(context, second.url)
        _sequence_tab(pg)
        _wait_steps(pg, [9001, 9002, 9003])
        assert _name_field(pg).input_value() == NAME
        pg.screenshot(path=str(SHOTS / "restart_02_restored.png"), full_page=True)
        undo = pg.get_by_role("button", name="Undo", exact=True)
        undo.click()  # the step added last before the kill
        _wait_steps(pg, [9001, 9002])
        undo.click()  # the rename, made in the killed server
        _wait_text(pg, "No saved versions of draft")
        assert _name_field(pg).input_value() == "draft"
        undo.click()
        _wait_steps(pg, [9001])
        pg.get_by_role("button", name="Redo", exact=True).click()
        _wait_steps(pg, [9001, 9002])
        pg.screenshot(path=str(SHOTS / "restart_03_undone.png"), full_page=True)
        pg.close()


def test_a_kill_9_while_a_step_is_saved_leaves_the_draft_before_or_after_it_with_its_undo(
        tmp_path: Path, context: Any) -> None:
    workspace = tmp_path / "ws"
    with serving(workspace) as first:
        pg = open_ui(context, first.url)
        _sequence_tab(pg)
        _add_wait(pg, 9101)
        _open_wait_form(pg, 9102)
        pg.get_by_role("button", name="Save step", exact=True).click()
        _kill(first)  # while the commit travels to the server or is being written
        pg.close()
    with serving(workspace) as second:
        assert not second.wait_for_line(NOT_RESTORED, 0.0), "".join(second.log)
        pg = open_ui(context, second.url)
        _sequence_tab(pg)
        deadline = time.monotonic() + UI_TIMEOUT_MS / 1000.0
        while (shown := _step_list(pg)) not in ([9101], [9101, 9102]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert shown in ([9101], [9101, 9102]), shown  # the draft before the step or after it, nothing else
        pg.get_by_role("button", name="Undo", exact=True).click()  # one state back from whichever it is
        if shown == [9101, 9102]:
            _wait_steps(pg, [9101])
        else:
            _wait_text(pg, "The sequence is empty")
        pg.screenshot(path=str(SHOTS / "restart_04_killed_mid_edit.png"), full_page=True)
        pg.close()
