"""The web's one draft store: the shared draft, its undo history, its autosave, and the analysis of
each draft revision (validation, flight rules, timeline) shared by every tab.

Changes are announced on typed topics (`DraftStore.changes`, `DraftStore.save_failed`). An analysis
runs off `AppState.lock`, once per document: tabs showing the same revision get the same `Analysis`
object, and a tab asking while another computes it waits for that result instead of computing its own.

A committed edit is on disk before any tab shows it: `DraftStore.changed` writes the draft and its undo
history (atomically, each its own file; the lock held only to take the snapshot) and only then tells
the tabs to redraw. Edits of several tabs at once share a write. A kill -9 therefore loses no edit a
tab has shown; it can lose an edit whose write it interrupted (no tab shows it yet), each tab's open
command form and a name typed but not submitted (docs/ui.md#what-a-kill--9-loses). A change recorded
without `changed` is still written by the debounced writer within `AUTOSAVE_MAX_DELAY_S`.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from web import backend
from web.events import Topic
from web.shared_draft import SharedDraft
from web.undo import HISTORY_LIMIT, DraftHistory
from web.workspace import DRAFT_FILE, SEQUENCES_DIR, Workspace, WorkspaceError

log = logging.getLogger(__name__)

UNDO_FILE = "state/undo.json"
AUTOSAVE_DEBOUNCE_S = 0.25   # a change recorded without `changed` is written this long after the last one
AUTOSAVE_MAX_DELAY_S = 1.0   # ... and at most this long after the first unwritten one
ANALYSES_KEPT = 32           # the committed revisions and open forms of a few tabs
DEFERRED_DELAY_S = 0.03      # after the step lists of every tab went out
IDLE_EXIT_S = 30.0           # a writer or drawing thread with nothing to do goes (the next request starts one)


@dataclass(frozen=True)
class Analysis:
    """What the sequencer says of one sequence document: the parsed sequence (None: it does not parse),
    every issue (parse, validation, flight rules), the predicted timeline, or why none could be made."""

    doc: dict[str, Any]
    sequence: Any
    issues: list[Any]
    timeline: Any
    unavailable: str | None = None
    #: what panels derive from this analysis, made by the first tab that needs it and shared by the rest
    #: (the timeline figure's encoded text); a race only makes the same thing twice
    derived: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class TabView:
    """What one tab just drew: the analysis of its view (the shared steps and its own open form) and the
    shared draft revision it read (its undo, timeline, zones and versions panels follow it)."""

    analysis: Analysis
    revision: int

    @property
    def doc(self) -> dict[str, Any]:
        return self.analysis.doc

    @property
    def issues(self) -> list[Any]:
        return self.analysis.issues


@dataclass(frozen=True)
class SavedFile:
    """An explicit Save to the workspace: the file, its bytes, and the tab's client."""

    rel: str
    data: bytes
    client: Any = None


@dataclass(frozen=True)
class DraftChanged:
    """The shared draft changed: its revision now, and which tab's action did it (None: the server)."""

    revision: int
    client: Any = None


@dataclass
class _Pending:
    done: threading.Event = field(default_factory=threading.Event)
    result: Analysis | None = None


class Analyser:
    """Analyses by document, computed once and kept for the last `keep` documents."""

    def __init__(self, dictionary: Any = None, keep: int = ANALYSES_KEPT,
                 scope: Callable[[], Any] | None = None) -> None:
        self._dictionary = dictionary
        #: what a draft's scene may read (`backend.read_scope`: the workspace and the server's products)
        self._scope = scope
        self.keep = keep
        self._lock = threading.Lock()
        self._done: OrderedDict[str, Analysis] = OrderedDict()
        self._running: dict[str, _Pending] = {}
        #: analyses computed (not served from the cache): what the benchmark and tests count
        self.computed = 0

    @property
    def dictionary(self) -> Any:
        if self._dictionary is None:
            self._dictionary = backend.load_dictionary()
        return self._dictionary

    def analyse(self, doc: Mapping[str, Any], source: str) -> Analysis:
        """The analysis of `doc` read as the file `source` (its scene resolves beside it)."""
        scope = self._scope() if self._scope is not None else None
        key = json.dumps([source, doc, repr(scope)], sort_keys=True, default=str)
        with self._lock:
            found = self._done.get(key)
            if found is not None:
                self._done.move_to_end(key)
                return found
            pending = self._running.get(key)
            mine = pending is None
            if pending is None:
                pending = self._running[key] = _Pending()
        if not mine:
            pending.done.wait()
            assert pending.result is not None
            return pending.result
        try:
            result = self._compute(dict(doc), source, scope)
        except BaseException:
            with self._lock:
                self._running.pop(key, None)
            pending.result = Analysis(dict(doc), None, [], None, "the analysis failed (see the server log)")
            pending.done.set()
            raise
        with self._lock:
            self.computed += 1
            self._done[key] = result
            while len(self._done) > self.keep:
                self._done.popitem(last=False)
            self._running.pop(key, None)
        pending.result = result
        pending.done.set()
        return result

    def _compute(self, doc: dict[str, Any], source: str, scope: Any) -> Analysis:
        try:
            seq, issues, timeline = backend.analyse_sequence(doc, self.dictionary, source=source, scope=scope)
        except backend.BackendUnavailable as err:
            return Analysis(doc, None, [], None, str(err))
        return Analysis(doc, seq, issues, timeline)


class Autosaver:
    """Calls `write()`, which takes its own snapshot, so a later write always holds a later state.

    `flush()` writes on the caller's thread what was requested before it, unless a write that began
    after those requests already holds them (a tab's commit that waits for another's write is covered
    by it). A request no flush follows is written from one thread `debounce_s` after the last one (at
    most `max_delay_s` after the first)."""

    def __init__(self, write: Callable[[], None], *, debounce_s: float = AUTOSAVE_DEBOUNCE_S,
                 max_delay_s: float = AUTOSAVE_MAX_DELAY_S,
                 on_error: Callable[[WorkspaceError], None] | None = None) -> None:
        self._write = write
        self.debounce_s = debounce_s
        self.max_delay_s = max(max_delay_s, debounce_s)
        self._on_error = on_error
        self._cond = threading.Condition()
        self._write_lock = threading.Lock()
        self._first: float | None = None   # monotonic time of the first unwritten request
        self._last = 0.0
        self._requested = 0                # requests so far
        self._written = 0                  # requests the last good write began after
        self._closed = False
        self._thread: threading.Thread | None = None
        self.writes = 0

    def request(self) -> None:
        """Note a change (made before this call) to be written."""
        with self._cond:
            now = time.monotonic()
            if self._first is None:
                self._first = now
            self._last = now
            self._requested += 1
            if self._thread is None and not self._closed:
                self._thread = threading.Thread(target=self._run, name="draft-autosave", daemon=True)
                self._thread.start()
            self._cond.notify_all()

    @property
    def dirty(self) -> bool:
        with self._cond:
            return self._first is not None

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._first is None and not self._closed:
                    if not self._cond.wait(IDLE_EXIT_S) and self._first is None:
                        self._thread = None
                        return
                if self._first is None:
                    return
                while self._first is not None:
                    due = min(self._last + self.debounce_s, self._first + self.max_delay_s)
                    wait = due - time.monotonic()
                    if wait <= 0 or self._closed:
                        break
                    self._cond.wait(wait)
                if self._first is None:
                    continue  # a flush wrote it meanwhile
            self.flush()

    def flush(self) -> bool:
        """Write now what was requested so far, unless a write holds it already; False when the write
        failed (`on_error` was told)."""
        with self._write_lock:
            with self._cond:
                upto = self._requested
                self._first = None
            if upto <= self._written:
                return True
            try:
                self._write()  # its snapshot is taken now: it holds every change requested up to `upto`
            except WorkspaceError as err:
                log.warning("draft autosave failed: %s", err)
                if self._on_error is not None:
                    self._on_error(err)
                return False
            self._written = upto
            self.writes += 1
            return True

    def close(self) -> None:
        """Write what is left and stop the writer thread."""
        self.flush()
        with self._cond:
            self._closed = True
            self._cond.notify_all()
            thread = self._thread
        if thread is not None:
            thread.join(5.0)


class Deferred:
    """Runs, on one thread, the latest function given for each key, `delay_s` after it was given: the
    drawing that can follow an edit (the timeline plots) goes out after every tab's step list and is
    drawn once for a burst of edits."""

    def __init__(self, delay_s: float = DEFERRED_DELAY_S) -> None:
        self.delay_s = delay_s
        self._cond = threading.Condition()
        self._due: dict[object, tuple[float, Callable[[], None]]] = {}
        self._running = False
        self._closed = False
        self._thread: threading.Thread | None = None

    def submit(self, key: object, fn: Callable[[], None]) -> None:
        with self._cond:
            self._due[key] = (time.monotonic() + self.delay_s, fn)
            if self._thread is None and not self._closed:
                self._thread = threading.Thread(target=self._run, name="draft-deferred", daemon=True)
                self._thread.start()
            self._cond.notify_all()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._closed:
                    now = time.monotonic()
                    ready = [k for k, (at, _) in self._due.items() if at <= now]
                    if ready:
                        break
                    if not self._due:
                        if not self._cond.wait(IDLE_EXIT_S) and not self._due:
                            self._thread = None
                            return
                        continue
                    self._cond.wait(min(at for at, _ in self._due.values()) - now)
                if self._closed:
                    return
                fns = [self._due.pop(k)[1] for k in ready]
                self._running = True
            for fn in fns:
                try:
                    fn()
                except Exception:  # noqa: BLE001 - a broken drawing must not stop the others
                    log.exception("deferred drawing failed")
            with self._cond:
                self._running = False
                self._cond.notify_all()

    def drain(self, timeout_s: float = 10.0) -> bool:
        """Wait until everything given so far has run; False on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._due or self._running:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.05))
        return True

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()


class DraftStore:
    """The shared draft, its undo history, its autosave and its analyses. Mutate `shared` under `lock`,
    then call `changed(client)` once the lock is released."""

    def __init__(self, lock: threading.RLock, workspace: Workspace, shared: SharedDraft, *,
                 extra: Callable[[], dict[str, Any]] | None = None, debounce_s: float = AUTOSAVE_DEBOUNCE_S,
                 max_delay_s: float = AUTOSAVE_MAX_DELAY_S, history_limit: int = HISTORY_LIMIT,
                 scope: Callable[[], Any] | None = None) -> None:
        self.lock = lock
        self.workspace = workspace
        self._extra = extra
        self.history_limit = history_limit
        self.analyser = Analyser(scope=scope)
        #: what is drawn after every tab's step list (the timeline plots)
        self.deferred = Deferred()
        #: after a change of the draft (every tab redraws; the 3D view draws the plan and zones)
        self.changes: Topic[DraftChanged] = Topic("draft changed")
        #: an autosave could not be written (the tabs say so)
        self.save_failed: Topic[str] = Topic("draft autosave failed")
        self.autosave = Autosaver(self._write, debounce_s=debounce_s, max_delay_s=max_delay_s,
                                  on_error=lambda err: self.save_failed.publish(str(err)))
        self.shared = shared
        self.history = DraftHistory.attach(shared, history_limit)
        shared.recorded.subscribe(self._recorded)

    def _recorded(self, _: Any) -> None:
        self.autosave.request()

    def load(self, shared: SharedDraft, saved_history: Mapping[str, Any] | None) -> None:
        """Put a draft read from disk in place, with its saved undo history when there is one."""
        with self.lock:
            self.history.detach()
            self.shared.recorded.unsubscribe(self._recorded)
            self.shared = shared
            self.history = (DraftHistory.restored(shared, saved_history, self.history_limit)
                            if saved_history is not None else DraftHistory.attach(shared, self.history_limit))
            shared.recorded.subscribe(self._recorded)

    def changed(self, client: Any = None) -> None:
        """After a change to the shared draft (the lock released): written to disk, then every tab redraws
        (a write that fails is announced on `save_failed`, and the tabs still show the change)."""
        self.autosave.request()
        self.autosave.flush()
        with self.lock:
            revision = self.shared.revision
        self.changes.publish(DraftChanged(revision, client))

    # ----- analyses ---------------------------------------------------------------------------------
    def analyse(self, doc: Mapping[str, Any], source: str) -> Analysis:
        """The analysis of a tab's view of the draft; call without the lock held."""
        return self.analyser.analyse(doc, source)

    def committed(self) -> Analysis:
        """The analysis of the committed draft (no tab's form), as a tab without an open form sees it."""
        with self.lock:
            doc = self.shared.draft.to_sequence_dict()
        return self.analyse(doc, draft_source(str(doc.get("name") or "draft")))

    # ----- persistence ------------------------------------------------------------------------------
    def snapshot(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """(draft document, undo history) as plain data, taken under the lock."""
        with self.lock:
            doc = self.shared.to_dict()
            if self._extra is not None:
                doc.update(self._extra())
            return doc, self.history.to_dict()

    def _write(self) -> None:
        doc, history = self.snapshot()
        # the draft first: a kill between the two leaves a draft newer than its history, which is
        # restored with its own state on top (Undo then goes to the history's last state)
        self.workspace.write_json(DRAFT_FILE, doc)
        # compact: json's C encoder (an indented file is encoded in Python, 10x slower for 100 states)
        self.workspace.write_text(UNDO_FILE, json.dumps(history, separators=(",", ":")) + "\n")

    def close(self) -> None:
        self.deferred.close()
        self.autosave.close()


def draft_source(name: str) -> str:
    """The file a draft is validated as: its scene resolves as it will once saved."""
    return f"{SEQUENCES_DIR}/{name}.yaml"
