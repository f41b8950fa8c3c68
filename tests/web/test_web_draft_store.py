"""The draft store (web/draft_store.py): one analysis per edit however many tabs show it, the autosave
written off the lock (debounced for changes no tab was told of), undo history back after a kill -9, and
the name committed on Enter. tests/web/test_web_restart_store.py holds what a kill -9 may lose."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import viser

from web import backend
from web.builder import DraftCommand
from web.draft_store import UNDO_FILE, Analyser, Deferred
from web.sequence_panel import SequencePanel, populate_sequence_panel
from web.state import AppState
from web.timeline_panel import populate_timeline_panel
from web.workspace import DRAFT_FILE, Workspace

REPO = Path(__file__).resolve().parents[2]


class CountingWorkspace(Workspace):
    """A workspace that counts the autosaves of the draft and can hold one write until told to go on."""

    def __init__(self, root: Path) -> None:
        super().__init__(root)
        self.draft_writes = 0
        self.hold: threading.Event | None = None
        self.writing = threading.Event()

    def write_json(self, rel: str | Path, data: Any) -> Path:
        if str(rel) == DRAFT_FILE:
            self.writing.set()
            if self.hold is not None:
                self.hold.wait(10.0)
            self.draft_writes += 1
        return super().write_json(rel, data)


def _record(state: AppState, mnemonic: str, **args: float) -> None:
    """A step added without `DraftStore.changed` (no tab told): only the debounced writer saves it."""
    with state.lock:
        state.shared.add(DraftCommand(mnemonic, dict(args)), "tab 1", state.shared.generation)


def _add(state: AppState, mnemonic: str, **args: float) -> None:
    _record(state, mnemonic, **args)
    state.drafts.changed()


def _wait(predicate: Any, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_one_edit_with_six_tabs_open_is_analysed_once_and_every_tab_shows_it(
        server: viser.ViserServer, tmp_path: Path) -> None:
    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    tabs: list[SequencePanel] = [populate_sequence_panel(server, state, who=f"tab {k}") for k in range(6)]
    timelines = []
    for panel in tabs:
        tl = populate_timeline_panel(server.gui, panel.dictionary)
        panel.redrawn.subscribe(tl.update)
        timelines.append(tl)
    try:
        for panel in tabs:
            panel.refresh()
        for n, mnemonic in enumerate(("SEQ_WAIT", "VTT_UPDATE", "VTT_CLEAR"), start=1):
            before = state.drafts.analyser.computed
            tabs[n].begin_add(mnemonic)  # tab n's form: its own view, analysed once
            tabs[n].commit()  # the new revision is that view: all six tabs redraw from that analysis
            assert state.drafts.analyser.computed == before + 1
            assert all(mnemonic in p.h.steps.content for p in tabs)
            shown = {id(tl.timeline) for tl in timelines}
            assert len(shown) == 1 and timelines[0].timeline is not None
            assert len(timelines[0].timeline.activities) == n
        before = state.drafts.analyser.computed
        tabs[0].h.step.value = 1
        tabs[0].step_action("Down")  # a revision no form showed first
        assert state.drafts.analyser.computed == before + 1
        assert all(p.issues is tabs[0].issues for p in tabs)
        assert [a.cmd for a in timelines[5].timeline.activities] == ["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"]
    finally:
        for panel in tabs:
            panel.close()


def test_tabs_asking_at_once_wait_for_one_analysis(monkeypatch: pytest.MonkeyPatch) -> None:
    real = backend.analyse_sequence
    calls: list[int] = []

    def slow(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        time.sleep(0.3)  # long enough that every tab asks while it runs
        return real(*args, **kwargs)

    monkeypatch.setattr(backend, "analyse_sequence", slow)
    analyser = Analyser()
    doc = {"format_version": 1, "name": "t", "sol": 1, "scene": "default",
           "commands": [{"cmd": "SEQ_WAIT", "args": {"duration_s": 5.0}}]}
    results: list[Any] = []
    threads = [threading.Thread(target=lambda: results.append(analyser.analyse(doc, "sequences/t.yaml")))
               for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert len(calls) == 1 and analyser.computed == 1
    assert len(results) == 6 and all(r is results[0] for r in results)
    assert analyser.analyse(dict(doc, sol=2), "sequences/t.yaml") is not results[0] and len(calls) == 2


def test_many_quick_changes_no_tab_was_told_of_are_written_once_after_the_debounce(tmp_path: Path) -> None:
    ws = CountingWorkspace(tmp_path / "ws")
    state = AppState(ws)
    state.drafts.autosave.debounce_s = 0.3
    state.drafts.autosave.max_delay_s = 30.0
    for k in range(40):
        _record(state, "SEQ_WAIT", duration_s=float(k + 1))
    assert ws.draft_writes == 0  # nothing written while the edits keep coming
    assert _wait(lambda: ws.draft_writes >= 1)
    time.sleep(1.0)  # three debounce periods more: no second write of the same state
    assert ws.draft_writes == 1 and not state.drafts.autosave.dirty
    saved = ws.read_json(DRAFT_FILE)
    assert [c["args"]["duration_s"] for c in saved["sequence"]["commands"]] == [float(k + 1) for k in range(40)]
    assert saved["revision"] == state.shared.revision == 40
    assert len(ws.read_json(UNDO_FILE)["past"]) == 41


def test_a_steady_stream_of_edits_is_still_written_within_the_longest_delay(tmp_path: Path) -> None:
    ws = CountingWorkspace(tmp_path / "ws")
    state = AppState(ws)
    state.drafts.autosave.debounce_s = 0.2
    state.drafts.autosave.max_delay_s = 0.5
    deadline = time.monotonic() + 1.6
    while time.monotonic() < deadline:  # a change every 50 ms: never a 200 ms pause
        _record(state, "VTT_UPDATE")
        time.sleep(0.05)
    assert ws.draft_writes >= 2


def test_the_lock_is_free_while_the_autosave_writes(tmp_path: Path) -> None:
    """The dry-run's progress takes the lock: it must not wait for a save's fsync."""
    ws = CountingWorkspace(tmp_path / "ws")
    state = AppState(ws)
    ws.hold = threading.Event()
    _record(state, "SEQ_WAIT", duration_s=1.0)
    writer = threading.Thread(target=state.drafts.autosave.flush)  # as a commit's write, on its own thread
    writer.start()
    try:
        assert ws.writing.wait(10.0)  # the write has begun and is held
        got = state.lock.acquire(timeout=2.0)
        assert got, "the autosave holds the state lock while it writes"
        state.lock.release()
    finally:
        ws.hold.set()
        writer.join(10.0)
    assert ws.draft_writes == 1


KILLED = r"""
import os, signal, sys
from web.builder import DraftCommand
from web.state import AppState
from web.workspace import Workspace

state = AppState(Workspace(sys.argv[1]))
state.restore()
for mnemonic in ("VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"):
    with state.lock:
        state.shared.add(DraftCommand(mnemonic, {}), "tab 1", state.shared.generation)
    state.drafts.changed()
with state.lock:
    state.shared.rename("killed", "tab 1")
state.drafts.changed()
with state.lock:
    state.drafts.history.undo(state.shared.revision, "tab 1")  # the rename taken back: a redo to restore
state.drafts.changed()
os.kill(os.getpid(), signal.SIGKILL)  # the moment the last commit returned: no clean shutdown, no flush
"""


def test_kill_9_then_restart_restores_the_draft_and_its_undo_history(tmp_path: Path) -> None:
    ws_dir = tmp_path / "ws"
    out = subprocess.run([sys.executable, "-c", KILLED, str(ws_dir)], cwd=REPO, capture_output=True, text=True,
                         timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert out.returncode == -9, out.stderr
    state = AppState(Workspace(ws_dir))
    assert state.restore() == []
    names = [c.mnemonic for c in state.draft.commands]
    assert names == ["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"] and state.draft.name == "draft"
    history = state.drafts.history
    assert history.next_redo() == "renamed the sequence killed"
    history.redo(state.shared.revision, "tab 2")
    assert state.draft.name == "killed"
    undone = []
    while history.can_undo:
        history.undo(state.shared.revision, "tab 2")
        undone.append([c.mnemonic for c in state.draft.commands])
    assert undone == [["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"], ["VTT_UPDATE", "SEQ_WAIT"], ["VTT_UPDATE"], []]


def test_a_draft_newer_than_its_undo_history_comes_back_with_itself_on_top(tmp_path: Path) -> None:
    """A kill between the two writes: the history is one change behind the draft."""
    ws = Workspace(tmp_path / "ws")
    state = AppState(ws)
    _add(state, "VTT_UPDATE")
    state.save_draft()
    old_history = ws.read_text(UNDO_FILE)
    _add(state, "SEQ_WAIT")
    state.save_draft()
    ws.write_text(UNDO_FILE, old_history)
    again = AppState(Workspace(tmp_path / "ws"))
    assert again.restore() == []
    assert [c.mnemonic for c in again.draft.commands] == ["VTT_UPDATE", "SEQ_WAIT"]
    again.drafts.history.undo(again.shared.revision, "tab 1")
    assert [c.mnemonic for c in again.draft.commands] == ["VTT_UPDATE"]


def test_an_unreadable_undo_history_is_reported_and_the_draft_still_comes_back(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    state = AppState(ws)
    _add(state, "VTT_UPDATE")
    state.save_draft()
    ws.write_text(UNDO_FILE, json.dumps({"past": [{"doc": {"commands": [1]}, "uids": []}]}))
    again = AppState(Workspace(tmp_path / "ws"))
    problems = again.restore()
    assert len(problems) == 1 and "undo history not restored" in problems[0]
    assert [c.mnemonic for c in again.draft.commands] == ["VTT_UPDATE"] and not again.drafts.history.can_undo


def test_the_undo_history_kept_on_disk_is_bounded(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    state = AppState(ws)
    for _ in range(state.drafts.history.limit + 30):
        _record(state, "VTT_UPDATE")
    state.save_draft()
    assert len(ws.read_json(UNDO_FILE)["past"]) == state.drafts.history.limit


def test_the_name_is_committed_on_enter_once_not_on_every_keystroke(server: viser.ViserServer, tmp_path: Path) -> None:
    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    a = populate_sequence_panel(server, state, who="tab A")
    b = populate_sequence_panel(server, state, who="tab B")
    try:
        revision = state.shared.revision
        for typed in ("s", "so", "sol", "sol_9"):  # what the browser sends as the planner types
            a.h.name.value = typed
        assert state.draft.name == "draft" and state.shared.revision == revision
        b.begin_add("SEQ_WAIT", {"duration_s": 2.0})
        b.commit()  # another tab's change redraws this one: what it is typing stays
        assert a.h.name.value == "sol_9"
        a.h.name_form.submit()  # Enter
        assert state.draft.name == "sol_9" and state.shared.revision == revision + 2
        assert state.drafts.history.next_undo() == "renamed the sequence sol_9"
        assert b.h.name.value == "sol_9"  # the committed name reaches the other tab
        state.drafts.history.undo(state.shared.revision, "tab A")
        assert state.draft.name == "draft"
    finally:
        a.close()
        b.close()


def test_deferred_drawing_runs_the_latest_of_a_burst_once_after_the_delay() -> None:
    deferred = Deferred(delay_s=0.2)
    ran: list[tuple[str, int]] = []
    try:
        for k in range(5):
            deferred.submit("tab 1", lambda k=k: ran.append(("tab 1", k)))  # type: ignore[misc]
        deferred.submit("tab 2", lambda: ran.append(("tab 2", 0)))
        assert ran == []  # the lists go out first
        assert deferred.drain()
        assert sorted(ran) == [("tab 1", 4), ("tab 2", 0)]
    finally:
        deferred.close()


def test_the_planner_timeline_is_drawn_after_the_edit_with_the_shared_analysis(
        server: viser.ViserServer, tmp_path: Path) -> None:
    from web.planner_panels import PlannerTools, populate_planner_panels

    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    tools = PlannerTools.start(server, state)
    tabs = [populate_sequence_panel(server, state, who=f"tab {k}") for k in range(3)]
    planners = [populate_planner_panels(server.gui, state, tools, p) for p in tabs]
    try:
        tabs[0].begin_add("SEQ_WAIT", {"duration_s": 30.0})
        tabs[0].commit()
        assert state.drafts.deferred.drain()
        drawn = [p.timeline.timeline for p in planners]
        assert drawn[0] is not None and all(t is drawn[0] for t in drawn)
        assert [a.cmd for a in drawn[0].activities] == ["SEQ_WAIT"]
        assert all("30 s" in str(p.timeline.totals.content) for p in planners)
    finally:
        for p in tabs:
            p.close()


def test_a_draft_on_a_workspace_scene_file_is_timed_from_that_scene_s_start(tmp_path: Path) -> None:
    """The as-you-type analysis reads the draft's scene inside the workspace (the server's read scope), so
    the timeline starts where that scene puts the rover, not at the default origin."""
    from tracker.sim.scene import scene_dir

    root = tmp_path / "ws"
    (root / "scenes").mkdir(parents=True)
    text = (scene_dir() / "default.yaml").read_text()
    assert "position_m: [0.0, 0.0]" in text
    (root / "scenes" / "moved.yaml").write_text(text.replace("position_m: [0.0, 0.0]", "position_m: [2.0, 1.0]", 1))
    state = AppState(Workspace(root))
    with state.lock:
        state.shared.draft.scene = "scenes/moved.yaml"
    _add(state, "VTT_UPDATE")
    analysis = state.drafts.committed()
    assert analysis.timeline is not None, analysis
    assert analysis.timeline.scene.rover_xy_m == (2.0, 1.0)
    assert not [i for i in analysis.issues if i.field == "scene"], analysis.issues
