"""Two tabs on one draft: adds never lose a command, a stale edit or a step that moved is never applied
to the wrong command, a replaced draft is named in the refusal, saves refuse a file that changed, and
stale temporary files go at start (web/shared_draft.py, web/sequence_panel.py, web/state.py)."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest
import viser

from web.builder import BuilderMode, DraftCommand
from web.sequence_panel import populate_sequence_panel
from web.shared_draft import DraftConflict, SharedDraft, TabForm
from web.state import AppState
from web.workspace import Workspace


def _add(shared: SharedDraft, form: TabForm, mnemonic: str, who: str, **args: float) -> int:
    form.begin_add(shared, mnemonic, args)
    return form.commit(shared, who)


def test_two_tabs_adding_at_once_keep_both_commands() -> None:
    shared = SharedDraft()
    a, b = TabForm(), TabForm()
    a.begin_add(shared, "SEQ_WAIT", {"duration_s": 1.0})
    b.begin_add(shared, "VTT_UPDATE", {})
    a.commit(shared, "tab A")
    b.commit(shared, "tab B")
    assert [c.mnemonic for c in shared.draft.commands] == ["SEQ_WAIT", "VTT_UPDATE"]
    assert shared.revision == 2 and shared.last_change() is not None and shared.last_change().who == "tab B"


def test_save_step_in_one_tab_never_commits_the_other_tabs_command() -> None:
    shared = SharedDraft()
    a, b = TabForm(), TabForm()
    a.begin_add(shared, "SEQ_WAIT", {"duration_s": 1.0})
    b.begin_add(shared, "VTT_CLEAR", {})
    a.commit(shared, "tab A")
    assert [c.mnemonic for c in shared.draft.commands] == ["SEQ_WAIT"]
    assert b.pending is not None and b.pending.mnemonic == "VTT_CLEAR"  # still B's own, still open


def test_a_stale_edit_is_refused_naming_the_other_change_then_applied_on_purpose() -> None:
    shared = SharedDraft()
    _add(shared, TabForm(), "SEQ_WAIT", "tab A", duration_s=1.0)
    a, b = TabForm(), TabForm()
    a.begin_edit(shared, shared.uids[0])
    b.begin_edit(shared, shared.uids[0])
    assert a.pending is not None and b.pending is not None
    a.pending.args["duration_s"] = 5.0
    a.commit(shared, "tab A")
    b.pending.args["duration_s"] = 9.0
    with pytest.raises(DraftConflict, match=r"step 1 \(SEQ_WAIT\) was changed .*tab A edited step 1"):
        b.commit(shared, "tab B")
    assert shared.draft.commands[0].args["duration_s"] == 5.0
    b.commit(shared, "tab B")  # pressing Save again, having been told
    assert shared.draft.commands[0].args["duration_s"] == 9.0


def test_an_edit_follows_its_step_when_another_tab_reorders() -> None:
    shared = SharedDraft()
    for m in ("VTT_UPDATE", "VTT_CLEAR", "SEQ_WAIT"):
        _add(shared, TabForm(), m, "tab A")
    a, b = TabForm(), TabForm()
    b.view(shared)
    a.begin_edit(shared, shared.uids[2])  # SEQ_WAIT, step 3
    shared.move(shared.uids[2], -1, "tab B")  # now step 2
    assert a.pending is not None
    a.pending.args["duration_s"] = 7.0
    a.commit(shared, "tab A")
    assert [c.mnemonic for c in shared.draft.commands] == ["VTT_UPDATE", "SEQ_WAIT", "VTT_CLEAR"]
    assert shared.draft.commands[1].args == {"duration_s": 7.0} and shared.draft.commands[2].args == {}
    # tab B's "step 3" still means what B showed (SEQ_WAIT), not what moved there
    assert b.uid_at(shared, 3) == shared.uids[1]


def test_editing_a_deleted_step_is_refused_and_becomes_an_add() -> None:
    shared = SharedDraft()
    _add(shared, TabForm(), "SEQ_WAIT", "tab A", duration_s=1.0)
    a = TabForm()
    a.begin_edit(shared, shared.uids[0])
    shared.delete(shared.uids[0], "tab B")
    with pytest.raises(DraftConflict, match="tab B deleted step 1"):
        a.commit(shared, "tab A")
    assert shared.draft.commands == [] and a.mode is BuilderMode.ADDING
    a.commit(shared, "tab A")
    assert [c.mnemonic for c in shared.draft.commands] == ["SEQ_WAIT"]


def test_a_form_opened_before_the_draft_was_replaced_is_refused_naming_it() -> None:
    shared = SharedDraft()
    a = TabForm()
    a.begin_add(shared, "SEQ_WAIT", {"duration_s": 1.0})
    shared.replace_all(None, "tab B", "started a new sequence")
    with pytest.raises(DraftConflict, match="tab B started a new sequence"):
        a.commit(shared, "tab A")
    assert shared.draft.commands == []


def test_round_trip_keeps_revision_and_steps() -> None:
    shared = SharedDraft()
    _add(shared, TabForm(), "SEQ_WAIT", "tab A", duration_s=2.0)
    again = SharedDraft.from_dict(shared.to_dict())
    assert again.revision == shared.revision and [c.args for c in again.draft.commands] == [{"duration_s": 2.0}]
    assert again.orphan_form is None and len(again.uids) == 1


@pytest.fixture(scope="module")
def server():  # type: ignore[no-untyped-def]
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    srv = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    yield srv
    srv.stop()


def test_two_panels_share_the_list_keep_their_forms_and_replacing_keeps_the_old_draft(server, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    a = populate_sequence_panel(server, state, who="tab A")
    b = populate_sequence_panel(server, state, who="tab B")
    try:
        a.begin_add("SEQ_WAIT", {"duration_s": 3.0})
        b.begin_add("VTT_UPDATE")
        errors: list[BaseException] = []

        def press(panel) -> None:  # type: ignore[no-untyped-def]
            try:
                panel.commit()
            except BaseException as err:  # noqa: BLE001 - reported below
                errors.append(err)

        threads = [threading.Thread(target=press, args=(p,)) for p in (a, b)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        assert errors == []
        assert sorted(c.mnemonic for c in state.draft.commands) == ["SEQ_WAIT", "VTT_UPDATE"]
        assert "SEQ_WAIT" in b.h.steps.content and "VTT_UPDATE" in a.h.steps.content  # both redrawn
        assert not state.drafts.autosave.dirty  # both commits were written before the tabs redrew
        saved = state.workspace.read_json("state/draft.json")
        assert len(saved["sequence"]["commands"]) == 2
        b.new_sequence()
        assert state.draft.commands == []
        kept = state.workspace.list("state/previous-drafts")
        assert len(kept) == 1 and "SEQ_WAIT" in state.workspace.read_text(kept[0])
    finally:
        a.close()
        b.close()


def test_a_save_over_a_file_changed_since_it_was_loaded_is_refused(server, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    a = populate_sequence_panel(server, state, who="tab A")
    try:
        a.begin_add("SEQ_WAIT", {"duration_s": 3.0})
        a.commit()
        a.h.name.value = "shared"
        assert a.save() == "sequences/shared.yaml"
        assert a.save() == "sequences/shared.yaml"  # our own version: saving again is fine
        text = state.workspace.read_text("sequences/shared.yaml")
        state.workspace.write_text("sequences/shared.yaml", text.replace("3.0", "4.0"))  # someone else
        assert a.save() is None
        assert "4.0" in state.workspace.read_text("sequences/shared.yaml")
        a.load("sequences/shared.yaml")
        assert a.save() == "sequences/shared.yaml"
    finally:
        a.close()


def test_stale_temporary_files_are_removed_at_start(tmp_path: Path) -> None:
    ws = Workspace(tmp_path / "ws")
    ws.write_text("state/draft.json", "{}\n")
    old = ws.root / "state" / ".draft.json.abc123.tmp"
    fresh = ws.root / "state" / ".picks.json.def456.tmp"
    old.write_text("half")
    fresh.write_text("in progress")
    an_hour_ago = time.time() - 3600
    os.utime(old, (an_hour_ago, an_hour_ago))
    st = AppState(ws)
    st.restore()
    assert not old.exists() and fresh.exists()


def test_draft_command_copy_is_independent() -> None:
    c = DraftCommand("SEQ_WAIT", {"duration_s": 1.0})
    d = c.copy()
    d.args["duration_s"] = 2.0
    assert c.args["duration_s"] == 1.0
