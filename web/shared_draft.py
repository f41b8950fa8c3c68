"""The sequence draft every browser tab shares, with revisions, and the form each tab edits on its own.

`SharedDraft` holds the committed steps (a `SequenceDraft` whose own form is never used), a stable id
and a revision per step, a draft revision and generation, and the last changes with who made them.
`TabForm` is one tab's form and selection: it names steps by id and remembers the revision it started
from, so a commit that would overwrite another tab's change, land on a deleted step or in a replaced
draft is refused with a `DraftConflict` naming that change, never applied to the wrong command.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from web.builder import BuilderError, BuilderMode, DraftCommand, SequenceDraft
from web.events import Topic

MAX_CHANGES = 50


class DraftConflict(BuilderError):
    """Another tab changed what this tab's action was based on; nothing was applied."""


@dataclass(frozen=True)
class Change:
    """One change to the shared draft: what, by whom (a tab's label), and when."""

    revision: int
    who: str
    what: str
    time_s: float = field(default_factory=time.time)

    def describe(self) -> str:
        return f"{self.who} {self.what} at {time.strftime('%H:%M:%S', time.localtime(self.time_s))}"

    def to_dict(self) -> dict[str, Any]:
        return {"revision": self.revision, "who": self.who, "what": self.what, "time_s": self.time_s}

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Change:
        return Change(int(d.get("revision", 0)), str(d.get("who", "?")), str(d.get("what", "?")),
                      float(d.get("time_s", 0.0)))


class SharedDraft:
    """The committed steps and header, shared by every tab. Callers hold `AppState.lock`."""

    def __init__(self, draft: SequenceDraft | None = None) -> None:
        self.draft = draft if draft is not None else SequenceDraft()
        self.draft.cancel()  # forms live in tabs, not here
        self._next_uid = 1
        self.uids: list[int] = [self._new_uid() for _ in self.draft.commands]
        self.step_revisions: list[int] = [0 for _ in self.draft.commands]
        self.revision = 0
        self.generation = 0   # bumped when the whole draft is replaced (New sequence, load, upload)
        self.changes: list[Change] = []
        self.step_changes: dict[int, Change] = {}
        self.deleted: dict[int, Change] = {}
        self.replaced: Change | None = None
        self.base_file: str | None = None   # the workspace file this draft was loaded from or saved to
        self.base_sha: str | None = None    # that file's content hash then (the saved file's revision)
        self.saved: dict[str, Change] = {}
        self.orphan_form: DraftCommand | None = None  # who last saved each workspace file, for refusals
        #: every recorded change, published under the caller's lock (web.undo keeps the history of draft
        #: states with it; the store's autosave follows it)
        self.recorded: Topic[Change] = Topic("draft change recorded")

    def _new_uid(self) -> int:
        uid = self._next_uid
        self._next_uid += 1
        return uid

    def _record(self, who: str, what: str, uid: int | None = None) -> Change:
        self.revision += 1
        change = Change(self.revision, who, what)
        self.changes.append(change)
        del self.changes[:-MAX_CHANGES]
        if uid is not None:
            self.step_changes[uid] = change
        self.recorded.publish(change)
        return change

    # ----- lookups -------------------------------------------------------------------------------
    def index_of(self, uid: int) -> int | None:
        try:
            return self.uids.index(uid)
        except ValueError:
            return None

    def step_label(self, uid: int) -> str:
        k = self.index_of(uid)
        if k is None:
            return "a deleted step"
        return f"step {k + 1} ({self.draft.commands[k].mnemonic})"

    def last_change(self) -> Change | None:
        return self.changes[-1] if self.changes else None

    # ----- changes -------------------------------------------------------------------------------
    def add(self, cmd: DraftCommand, who: str, generation: int) -> int:
        """Append a step; refused when the draft was replaced since the form opened."""
        if generation != self.generation and self.replaced is not None:
            raise DraftConflict(f"the draft was replaced since this form opened ({self.replaced.describe()}); "
                                f"your {cmd.mnemonic} was not added. Press Save step again to add it to the "
                                "new draft")
        self.draft.commands.append(cmd.copy())
        uid = self._new_uid()
        self.uids.append(uid)
        self.step_revisions.append(0)
        self._record(who, f"added step {len(self.uids)} ({cmd.mnemonic})", uid)
        return uid

    def replace_step(self, uid: int, cmd: DraftCommand, base_revision: int, who: str) -> int:
        """Put an edited copy back over step `uid`, if nobody changed or deleted it since `base_revision`."""
        k = self.index_of(uid)
        if k is None:
            other = self.deleted.get(uid) or self.replaced
            raise DraftConflict(f"the step you edited is gone ({other.describe() if other else 'deleted'}); "
                                "your edit was not applied. Press Save step again to add it as a new step")
        if self.step_revisions[k] != base_revision:
            other = self.step_changes.get(uid)
            raise DraftConflict(f"{self.step_label(uid)} was changed since you opened it "
                                f"({other.describe() if other else 'by another tab'}); your edit was not applied. "
                                "Press Save step again to replace it with yours")
        self.draft.commands[k] = cmd.copy()
        self.step_revisions[k] += 1
        self._record(who, f"edited step {k + 1} ({cmd.mnemonic})", uid)
        return k

    def move(self, uid: int, delta: int, who: str) -> int:
        k = self._require(uid, "move")
        new = self.draft.move(k, delta)
        if new != k:
            self.uids.insert(new, self.uids.pop(k))
            self.step_revisions.insert(new, self.step_revisions.pop(k))
            self._record(who, f"moved step {k + 1} to {new + 1}")
        self.draft.selected = None
        return new

    def delete(self, uid: int, who: str) -> DraftCommand:
        k = self._require(uid, "delete")
        removed = self.draft.delete(k)
        self.uids.pop(k)
        self.step_revisions.pop(k)
        self.draft.selected = None
        self.deleted[uid] = self._record(who, f"deleted step {k + 1} ({removed.mnemonic})")
        return removed

    def _require(self, uid: int, action: str) -> int:
        k = self.index_of(uid)
        if k is None:
            other = self.deleted.get(uid) or self.replaced
            raise DraftConflict(f"cannot {action}: that step is gone ({other.describe() if other else 'deleted'})")
        return k

    def rename(self, name: str, who: str) -> None:
        if name != self.draft.name:
            self.draft.name = name
            self._record(who, f"renamed the sequence {name}")

    def replace_all(self, doc: Mapping[str, Any] | None, who: str, why: str,
                    base_file: str | None = None, base_sha: str | None = None) -> None:
        """A new draft (None: empty, same header) for every tab: open forms then see `replaced`."""
        if doc is None:
            self.draft.clear()
        else:
            self.draft.load_sequence_dict(doc)
        self.uids = [self._new_uid() for _ in self.draft.commands]
        self.step_revisions = [0 for _ in self.draft.commands]
        self.generation += 1
        self.replaced = self._record(who, why)
        self.base_file, self.base_sha = base_file, base_sha

    def set_header(self, key: str, value: Any, who: str, what: str) -> Change:
        """Set (None: remove) a header key the builder does not edit itself, such as `keep_out`."""
        if value is None:
            self.draft.extra.pop(key, None)
        else:
            self.draft.extra[key] = value
        return self._record(who, what)

    def restore(self, doc: Mapping[str, Any], uids: list[int], who: str, what: str) -> Change:
        """Put back an earlier state of the steps and header (undo, redo), its steps under their old ids.

        A step whose command differs from what is there now gets the new revision number (larger than
        any it had), so a form opened on it before is refused like after an edit; a step that goes is
        recorded as deleted by this change."""
        before = {uid: (cmd, rev) for uid, cmd, rev in zip(self.uids, self.draft.commands, self.step_revisions,
                                                              strict=True)}
        self.draft.load_sequence_dict(doc)
        if len(uids) != len(self.draft.commands):
            raise BuilderError(f"restored state has {len(self.draft.commands)} steps but {len(uids)} step ids")
        self.uids = list(uids)
        self._next_uid = max([self._next_uid, *(u + 1 for u in uids)])
        change = self._record(who, what)
        revisions = []
        for uid, cmd in zip(self.uids, self.draft.commands, strict=True):
            old = before.get(uid)
            if old is not None and old[0] == cmd:
                revisions.append(old[1])
            else:
                revisions.append(change.revision)
                self.step_changes[uid] = change
        self.step_revisions = revisions
        for uid in before:
            if uid not in self.uids:
                self.deleted[uid] = change
        return change

    # ----- persistence -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d = self.draft.to_dict()
        d.update({"revision": self.revision, "generation": self.generation,
                  "changes": [c.to_dict() for c in self.changes[-10:]],
                  "base_file": self.base_file, "base_sha": self.base_sha,
                  # the undo history names steps by id: the ids must survive a restart with it
                  "uids": list(self.uids), "step_revisions": list(self.step_revisions), "next_uid": self._next_uid})
        return d

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> SharedDraft:
        draft = SequenceDraft.from_dict(d)
        # An open form found in an autosave was never committed (forms belong to tabs and are not
        # saved): it is not put in the list unasked, and `orphan_form` lets the caller say what it held.
        orphan = draft.pending.copy() if draft.pending is not None else None
        shared = SharedDraft(draft)
        shared.orphan_form = orphan
        shared.revision = int(d.get("revision", 0) or 0)
        shared.generation = int(d.get("generation", 0) or 0)
        shared.changes = [Change.from_dict(c) for c in d.get("changes") or [] if isinstance(c, Mapping)]
        base_file, base_sha = d.get("base_file"), d.get("base_sha")
        shared.base_file = base_file if isinstance(base_file, str) else None
        shared.base_sha = base_sha if isinstance(base_sha, str) else None
        uids, revisions = d.get("uids"), d.get("step_revisions")
        n = len(shared.draft.commands)
        if (isinstance(uids, list) and len(uids) == n and all(isinstance(u, int) for u in uids)
                and len(set(uids)) == n):
            shared.uids = list(uids)
            shared._next_uid = max([int(d.get("next_uid", 0) or 0), *(u + 1 for u in uids), 1])
            if isinstance(revisions, list) and len(revisions) == n and all(isinstance(r, int) for r in revisions):
                shared.step_revisions = list(revisions)
        return shared


@dataclass
class TabForm:
    """One tab's form (the command being added or edited) and its selected step, by step id."""

    mode: BuilderMode = BuilderMode.IDLE
    pending: DraftCommand | None = None
    editing_uid: int | None = None
    base_revision: int = 0      # the edited step's revision when the form opened
    generation: int = 0         # the draft's generation when the form opened
    selected_uid: int | None = None
    seen_uids: list[int] = field(default_factory=list)  # the step order this tab last showed

    def begin_add(self, shared: SharedDraft, mnemonic: str, args: Mapping[str, Any]) -> None:
        self.mode, self.pending, self.editing_uid = BuilderMode.ADDING, DraftCommand(mnemonic, dict(args)), None
        self.generation = shared.generation

    def begin_edit(self, shared: SharedDraft, uid: int) -> None:
        k = shared._require(uid, "edit")
        self.mode, self.pending, self.editing_uid = BuilderMode.EDITING, shared.draft.commands[k].copy(), uid
        self.base_revision = shared.step_revisions[k]
        self.generation = shared.generation
        self.selected_uid = uid

    def cancel(self) -> None:
        self.mode, self.pending, self.editing_uid = BuilderMode.IDLE, None, None

    def commit(self, shared: SharedDraft, who: str) -> int:
        """Apply the form to the shared draft; returns the step's index. On a conflict the form stays
        open, re-based on what is there now, so pressing Save again is a deliberate choice."""
        if self.pending is None or self.mode is BuilderMode.IDLE:
            raise BuilderError("no command is being added or edited")
        try:
            if self.mode is BuilderMode.ADDING:
                uid = shared.add(self.pending, who, self.generation)
            else:
                assert self.editing_uid is not None
                shared.replace_step(self.editing_uid, self.pending, self.base_revision, who)
                uid = self.editing_uid
        except DraftConflict:
            self.generation = shared.generation
            if self.editing_uid is not None:
                k = shared.index_of(self.editing_uid)
                if k is None:
                    self.mode, self.editing_uid = BuilderMode.ADDING, None
                else:
                    self.base_revision = shared.step_revisions[k]
            raise
        self.cancel()
        self.selected_uid = uid
        k = shared.index_of(uid)
        assert k is not None
        return k

    def uid_at(self, shared: SharedDraft, step_number: int) -> int:
        """The step this tab showed as number `step_number` (1-based), whatever moved since."""
        k = step_number - 1
        if not 0 <= k < len(self.seen_uids):
            raise BuilderError(f"step {step_number} does not exist (the draft has {len(shared.uids)} steps)")
        return self.seen_uids[k]

    def view(self, shared: SharedDraft) -> SequenceDraft:
        """This tab's picture of the draft: the shared steps with its own form and selection (a copy)."""
        d = shared.draft
        v = SequenceDraft(name=d.name, scene=d.scene, sol=d.sol, description=d.description,
                          commands=[c.copy() for c in d.commands], extra=dict(d.extra))
        v.selected = shared.index_of(self.selected_uid) if self.selected_uid is not None else None
        if self.pending is not None:
            edit_k = shared.index_of(self.editing_uid) if self.editing_uid is not None else None
            if self.mode is BuilderMode.EDITING and edit_k is not None:
                v.mode, v.pending, v.editing_index = BuilderMode.EDITING, self.pending.copy(), edit_k
            else:
                v.mode, v.pending = BuilderMode.ADDING, self.pending.copy()
        self.seen_uids = list(shared.uids)
        return v
