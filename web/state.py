"""The web application's shared state: products on screen, the pick, the sequence draft, the dry-run.

One `AppState` per server, shared by every browser tab; callbacks run in viser's thread pool, so every
read-modify-write holds `state.lock`. The draft's committed steps are shared (`SharedDraft`, with
revisions) and held with its undo history, autosave and analyses by `state.drafts` (web.draft_store);
each tab keeps its own form and pick in its panels. Picks autosave on every change, the draft and its
undo history on every committed change before any tab shows it; all load back on start, when stale temporary files of
interrupted writes go.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from web.backend import ImageProduct, read_scope
from web.builder import SequenceDraft
from web.draft_store import UNDO_FILE, DraftStore
from web.events import Topic
from web.imaging import Stretch
from web.shared_draft import SharedDraft
from web.workspace import DRAFT_FILE, PICKS_FILE, Workspace, WorkspaceError

log = logging.getLogger(__name__)

MAX_PICK_HISTORY = 50


@dataclass
class Pick:
    """One designation attempt: the pixel, and either the designation (its `to_dict()`) or why not."""

    pixel: tuple[float, float]
    product: str
    designation: dict[str, Any] | None = None
    error: str | None = None
    time_s: float = field(default_factory=time.time)

    def to_dict(self) -> dict[str, Any]:
        return {"pixel": list(self.pixel), "product": self.product, "designation": self.designation,
                "error": self.error, "time_s": self.time_s}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> Pick:
        px = d.get("pixel") or [0.0, 0.0]
        return Pick(pixel=(float(px[0]), float(px[1])), product=str(d.get("product", "")),
                    designation=d.get("designation"), error=d.get("error"),
                    time_s=float(d.get("time_s", 0.0)))


@dataclass
class DryRunView:
    """What the dry-run panel shows: status, progress, and the last result (the sequencer's object)."""

    status: str = "idle"          # idle | running | done | error
    progress: float = 0.0         # 0..1
    message: str = ""
    result: Any = None            # DryRunResult or PlanResult
    summary: dict[str, Any] | None = None
    error: str | None = None
    kind: str = "sequence"        # sequence | plan


class AppState:
    """Everything the panels share. Mutate under `lock`; announce changes on the topics below."""

    def __init__(self, workspace: Workspace, scene_name: str = "default") -> None:
        self.lock = threading.RLock()
        self.workspace = workspace
        self.scene_name = scene_name
        self.scene: Any = None
        self.left: ImageProduct | None = None
        self.right: ImageProduct | None = None
        self.images_note = ""
        #: the workspace products scene of the pair the server was started with (dry-runs run on its
        #: world), None when other images are open; and those products, the only ones outside the
        #: workspace a products scene may read (`backend.contained_scene`)
        self.products_scene: str | None = None
        self.allowed_products: frozenset[Path] = frozenset()
        self.stretch = Stretch()
        self.zoom = 1.0
        self.zoom_center_xy: tuple[float, float] | None = None
        self.pick: Pick | None = None
        self.pick_history: list[Pick] = []
        self.plan_sequences: list[str] = []
        self.drafts = DraftStore(self.lock, workspace, SharedDraft(SequenceDraft(scene=scene_name)),
                                 extra=lambda: {"plan_sequences": list(self.plan_sequences)},
                                 scope=lambda: read_scope(self.workspace, self.allowed_products))
        self.dryrun = DryRunView()
        # what changed besides the draft (whose own topic is `drafts.changes`), published once the lock
        # is released
        self.images_changed: Topic[None] = Topic("images changed")
        self.pick_changed: Topic[Pick] = Topic("pick changed")
        self.sequence_files_changed: Topic[str] = Topic("sequence files changed")  # the workspace file
        self.versions_changed: Topic[str] = Topic("versions changed")  # the version's workspace file

    @property
    def shared(self) -> SharedDraft:
        """The draft every tab shares (its store: `drafts`)."""
        return self.drafts.shared

    @property
    def draft(self) -> SequenceDraft:
        """The shared draft's committed steps and header (no form: forms belong to tabs)."""
        return self.shared.draft

    # ----- persistence ------------------------------------------------------------------------------
    def save_picks(self) -> None:
        with self.lock:
            doc = {"current": None if self.pick is None else self.pick.to_dict(),
                   "history": [p.to_dict() for p in self.pick_history[-MAX_PICK_HISTORY:]]}
        self.workspace.write_json(PICKS_FILE, doc)

    def autosave_draft(self) -> None:
        """Write the draft (with the plan's list) and its undo history now, off the lock (call it with
        the lock released, before the tabs show the change)."""
        self.drafts.autosave.request()
        self.drafts.autosave.flush()

    def save_draft(self) -> None:
        """Write the draft and its undo history now (shutdown; tests)."""
        self.drafts.autosave.request()
        self.drafts.autosave.flush()

    def restore(self) -> list[str]:
        """Load the autosaved picks and draft; returns messages about what could not be read."""
        problems: list[str] = []
        try:
            for rel in self.workspace.clean_stale_temporaries():
                log.info("removed %s, left by an interrupted write", rel)
        except WorkspaceError as err:
            problems.append(f"stale temporary files not cleaned: {err}")
        with self.lock:
            if self.workspace.exists(PICKS_FILE):
                try:
                    doc = self.workspace.read_json(PICKS_FILE)
                    cur = doc.get("current")
                    self.pick = Pick.from_dict(cur) if cur else None
                    self.pick_history = [Pick.from_dict(p) for p in doc.get("history", [])]
                except (WorkspaceError, AttributeError, TypeError, ValueError) as err:
                    problems.append(f"picks not restored from {PICKS_FILE}: {err}")
            if self.workspace.exists(DRAFT_FILE):
                try:
                    doc = self.workspace.read_json(DRAFT_FILE)
                    shared = SharedDraft.from_dict(doc)
                    orphan = shared.orphan_form
                    if orphan is not None:
                        problems.append(f"the command form left open last time ({orphan.mnemonic} "
                                        f"{orphan.args}) is not restored: forms belong to each tab and are not saved")
                    self.plan_sequences = [str(s) for s in doc.get("plan_sequences", [])]
                except (WorkspaceError, AttributeError, TypeError, ValueError) as err:
                    problems.append(f"draft not restored from {DRAFT_FILE}: {err}")
                else:
                    try:
                        saved = self.workspace.read_json(UNDO_FILE) if self.workspace.exists(UNDO_FILE) else None
                        self.drafts.load(shared, saved)
                    except (WorkspaceError, AttributeError, TypeError, ValueError) as err:
                        problems.append(f"undo history not restored from {UNDO_FILE}: {err}")
                        self.drafts.load(shared, None)
        return problems

    def set_pick(self, pick: Pick) -> None:
        with self.lock:
            self.pick = pick
            self.pick_history.append(pick)
            del self.pick_history[:-MAX_PICK_HISTORY]
        try:
            self.save_picks()
        except WorkspaceError as err:
            log.warning("pick autosave failed: %s", err)
        self.pick_changed.publish(pick)
