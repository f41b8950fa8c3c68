"""What a kill -9 of the server may lose (web/draft_store.py): no committed edit. Each is on disk, with
its undo history, before any tab is told to redraw; edits several tabs commit at once share a write.
tests/web/test_web_draft_store.py kills a process the moment its last commit returned;
tests/web/test_web_restart_browser.py kills the real `vtt serve` in Chromium."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from web.builder import DraftCommand
from web.draft_store import UNDO_FILE
from web.state import AppState
from web.workspace import DRAFT_FILE, Workspace

REPO = Path(__file__).resolve().parents[2]


class HeldWorkspace(Workspace):
    """Counts the draft's writes; the first one waits for `go` once it has begun (`writing`)."""

    def __init__(self, root: Path) -> None:
        super().__init__(root)
        self.draft_writes = 0
        self.writing = threading.Event()
        self.go = threading.Event()

    def write_json(self, rel: str | Path, data: Any) -> Path:
        if str(rel) == DRAFT_FILE:
            self.draft_writes += 1
            if self.draft_writes == 1:
                self.writing.set()
                self.go.wait(10.0)
        return super().write_json(rel, data)


def _commit(state: AppState, mnemonic: str) -> None:
    """A step committed as a tab commits it: the shared draft changed under the lock, then the store told."""
    with state.lock:
        state.shared.add(DraftCommand(mnemonic, {}), "tab 1", state.shared.generation)
    state.drafts.changed()


def _on_disk(ws: Workspace) -> list[str]:
    return [c["cmd"] for c in ws.read_json(DRAFT_FILE)["sequence"]["commands"]]


def test_a_committed_edit_is_on_disk_before_any_tab_is_told(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    state = AppState(ws)
    state.drafts.autosave.debounce_s = state.drafts.autosave.max_delay_s = 3600.0  # no debounced write helps
    told: list[list[str]] = []
    state.drafts.changes.subscribe(lambda _: told.append(_on_disk(ws)))
    for mnemonic in ("VTT_UPDATE", "SEQ_WAIT"):
        _commit(state, mnemonic)
    assert told == [["VTT_UPDATE"], ["VTT_UPDATE", "SEQ_WAIT"]]
    history = ws.read_json(UNDO_FILE)
    assert [len(s["doc"]["commands"]) for s in history["past"]] == [0, 1, 2]
    assert not state.drafts.autosave.dirty


def test_tabs_committing_while_a_write_runs_share_the_next_write_and_lose_nothing(tmp_path: Path) -> None:
    ws = HeldWorkspace(tmp_path / "ws")
    state = AppState(ws)
    first = threading.Thread(target=_commit, args=(state, "VTT_UPDATE"))
    first.start()
    assert ws.writing.wait(10.0)  # the first commit's write has begun and is held
    others = [threading.Thread(target=_commit, args=(state, m)) for m in ("SEQ_WAIT", "VTT_CLEAR", "SEQ_WAIT")]
    for t in others:
        t.start()
    deadline = time.monotonic() + 10.0
    while state.shared.revision < 4 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert state.shared.revision == 4  # every tab's change is made; their writes wait for the first
    ws.go.set()
    for t in [first, *others]:
        t.join(10.0)
    assert sorted(_on_disk(ws)) == ["SEQ_WAIT", "SEQ_WAIT", "VTT_CLEAR", "VTT_UPDATE"]
    assert ws.draft_writes < 4  # one write per commit would be 4: the three waiting share one
    assert len(ws.read_json(UNDO_FILE)["past"]) == 5


def test_a_failed_write_is_announced_and_the_next_commit_writes_both(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    state = AppState(ws)
    failures: list[str] = []
    state.drafts.save_failed.subscribe(failures.append)
    _commit(state, "VTT_UPDATE")
    blocker = tmp_path / "ws" / DRAFT_FILE
    blocker.unlink()
    blocker.mkdir()  # a folder where the draft goes: the atomic rename over it fails
    _commit(state, "SEQ_WAIT")
    assert len(failures) == 1 and "draft.json" in failures[0]  # the tabs say "Draft not saved"
    blocker.rmdir()
    _commit(state, "VTT_CLEAR")
    assert _on_disk(ws) == ["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"]
