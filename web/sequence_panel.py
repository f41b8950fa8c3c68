"""The sequence builder panel: add any dictionary command through a generated form, edit, reorder,
delete, fill the designation from the pick, validate as you type, save/load/upload, download .yaml/.seq.

Every tab has its own panel (its own form, selection and texts) over the shared draft in
`state.shared` (web.shared_draft): a commit that another tab's change made stale is refused, naming
that change; replacing the whole draft keeps the old one in the workspace and tells every tab. The
draft store (`state.drafts`) autosaves the draft and analyses each view once for every tab that shows
it; validation messages are the sequencer's own `str(issue)`.
"""

from __future__ import annotations

import hashlib
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import viser

from tracker.errors import VttError
from web import backend
from web.builder import BuilderError, BuilderMode, SequenceDraft
from web.draft_store import DraftChanged, SavedFile, TabView, draft_source
from web.events import Topic
from web.forms import FieldSpec, clamp_to_input, coerce_value, command_fields, initial_args
from web.notify import guarded, notify
from web.plan_geometry import DESIGNATION_FORMS, designation_args
from web.shared_draft import Change, DraftConflict, TabForm
from web.state import AppState, Pick
from web.step_rules import step_rule_lines
from web.text import EMPTY, LINE_BREAK, Markdown, add_markdown, code, escape, set_markdown
from web.upload_guard import UploadGuard, guard_upload_size
from web.workspace import (
    EXPORTS_DIR,
    PREVIOUS_DRAFTS_DIR,
    SEQUENCE_UPLOAD_LIMIT_BYTES,
    SEQUENCES_DIR,
    WorkspaceError,
    check_upload_size,
    safe_filename,
)

log = logging.getLogger(__name__)

STEP_ACTIONS = ("Up", "Down", "Edit", "Delete")


def _fmt_arg(v: Any) -> Markdown:
    """An argument value for the step list: numbers plain, strings as code (so any text is inert)."""
    if isinstance(v, bool):
        return escape(str(v))
    if isinstance(v, float):
        return Markdown("{:.6g}").format(v)
    if isinstance(v, int):
        return Markdown("{}").format(v)
    return code(v)


def format_steps_markdown(draft: SequenceDraft, issues: list[Any]) -> Markdown:
    """The numbered step list, the selected step marked, steps with errors flagged (pure)."""
    if not draft.commands and draft.pending is None:
        return Markdown("_The sequence is empty: add a command below._")
    bad = {int(i.index) for i in issues if getattr(i, "index", None) is not None and backend.issue_is_error(i)}
    lines = []
    for k, cmd in enumerate(draft.effective_commands()):
        is_pending = k == draft.pending_index()
        # a triangle, not '>' (a quote)
        mark = Markdown("\u25b6") if (draft.selected == k and not is_pending) else Markdown("&nbsp;&nbsp;")
        args = Markdown(", ").join(Markdown("{}={}").format(n, _fmt_arg(v)) for n, v in cmd.args.items())
        flag = Markdown(" **(error)**") if k in bad else EMPTY
        state = Markdown(" _(being added)_") if is_pending and draft.mode is BuilderMode.ADDING else (
            Markdown(" _(being edited)_") if is_pending else EMPTY)
        lines.append(Markdown("{} **{}.** {} {}{}{}").format(mark, k + 1, code(cmd.mnemonic), args, state, flag))
        lines += step_rule_lines(issues, k)  # the flight rules this step breaks, under it
    return LINE_BREAK.join(lines)


def format_issues_markdown(issues: list[Any]) -> Markdown:
    if not issues:
        return Markdown("**Validation:** no issues")
    n_err = sum(1 for i in issues if backend.issue_is_error(i))
    head = Markdown("**Validation:** {} error(s), {} warning(s)").format(n_err, len(issues) - n_err)
    return head + LINE_BREAK + LINE_BREAK.join(Markdown("- {}").format(code(str(i))) for i in issues[:30])


@dataclass
class SequencePanel:
    """One tab's builder: its own form, selection and texts (`gui` is that tab's client GUI) over the
    shared draft in `state.shared`."""

    server: viser.ViserServer
    state: AppState
    gui: Any = None
    who: str = "this tab"
    pick_source: Callable[[], Pick | None] | None = None
    dictionary: Any = None
    form: TabForm = field(default_factory=TabForm)
    h: SequenceWidgets | None = None
    form_fields: dict[str, Any] = field(default_factory=dict)
    form_specs: dict[str, FieldSpec] = field(default_factory=dict)
    form_box: Any = None
    issues: list[Any] = field(default_factory=list)
    client: Any = None
    upload_guard: UploadGuard | None = None
    _gui_lock: threading.RLock = field(default_factory=threading.RLock)
    _seen_generation: int = 0
    #: after each redraw: this tab's view as analysed (form included) and the revision it read
    redrawn: Topic[TabView] = field(default_factory=lambda: Topic("tab redrawn"))
    #: after each explicit Save (the version history keeps a copy)
    saved: Topic[SavedFile] = field(default_factory=lambda: Topic("sequence saved"))
    _shown_name: str | None = None

    @property
    def w(self) -> SequenceWidgets:
        """The widgets (only callbacks of widgets that exist reach the methods that use them)."""
        if self.h is None:
            raise BuilderError("the sequence builder is not available")
        return self.h

    # ----- refresh -----------------------------------------------------------------------------
    def shared_changed(self, client: Any = None) -> None:
        """After a change to the shared draft: it is written to disk, then every tab redraws (this one too)."""
        self.state.drafts.changed(client)

    def _draft_changed(self, _: DraftChanged) -> None:
        self.refresh()

    def _files_changed(self, _: str) -> None:
        self.refresh_file_list()

    def _save_failed(self, why: str) -> None:
        notify(self.client, "Draft not saved", why, "red")

    def refresh(self) -> None:
        """Validate this tab's view (shared steps + its own form) and redraw its list; tell this tab when
        another one replaced the whole draft."""
        if self.h is None:  # the builder is not available (its panel says why)
            return
        with self._gui_lock:  # one redraw at a time, each of the state it read: the last one drawn is the latest
            self._redraw()

    def _redraw(self) -> None:
        with self.state.lock:
            shared = self.state.shared
            view = self.form.view(shared)
            replaced = shared.replaced if shared.generation != self._seen_generation else None
            self._seen_generation = shared.generation
            name = shared.draft.name
            revision = shared.revision
        if replaced is not None and replaced.who != self.who:
            notify(self.client, "The draft was replaced", replaced.describe(), "yellow", seconds=15.0)
        doc = view.to_sequence_dict(include_pending=True)
        analysis = self.state.drafts.analyse(doc, draft_source(view.name))
        if analysis.unavailable is not None:
            self.issues = []
            set_markdown(self.w.issues, Markdown("**Validation not available:** {}").format(analysis.unavailable))
            set_markdown(self.w.steps, format_steps_markdown(view, []))
            return
        issues = analysis.issues
        self.issues = issues
        set_markdown(self.w.steps, format_steps_markdown(view, issues))
        set_markdown(self.w.issues, format_issues_markdown(issues))
        self.w.step.max = max(len(view.commands), 1)
        want = 0 if view.selected is None else view.selected + 1
        if int(self.w.step.value) != want:
            self.w.step.value = want  # type: ignore[misc]  # viser's value setter (mypy misses it)
        # the field shows a new committed name, but keeps what this tab is typing until it submits
        if name != self._shown_name:
            self._shown_name = name
            if str(self.w.name.value) != name:
                self.w.name.value = name  # type: ignore[misc]  # viser's value setter (mypy misses it)
        self.redrawn.publish(TabView(analysis, revision))

    def rebuild_form(self) -> None:
        """Regenerate the argument form for the command this tab is adding or editing (or hide it)."""
        with self._gui_lock:
            with self.state.lock:
                form = self.form
                pending = None if form.pending is None else form.pending.copy()
                mode = form.mode
                edit_index = (self.state.shared.index_of(form.editing_uid)
                              if form.editing_uid is not None else None)
            if self.form_box is not None:
                self.form_box.remove()
                self.form_box = None
            self.form_fields.clear()
            self.form_specs.clear()
            visible = pending is not None
            self.w.commit.visible = visible
            self.w.cancel.visible = visible
            if pending is None:
                set_markdown(self.w.form_title,
                             Markdown("_No command open: pick one above and press Add, or Edit a step._"))
                return
            cdef = backend.command_def(self.dictionary, pending.mnemonic)
            what = (Markdown("New") if mode is BuilderMode.ADDING or edit_index is None
                    else Markdown("Editing step {}:").format(edit_index + 1))
            partial = Markdown(" (only the arguments you change are sent)") if getattr(cdef, "partial", False) else EMPTY
            set_markdown(self.w.form_title, Markdown("**{} {}**{}  \n{}").format(
                what, code(pending.mnemonic), partial, str(cdef.description)))
            gui = self.gui
            with self.w.form_parent:
                # between the title and the Save/Cancel buttons
                order = 0.5 * (float(self.w.form_title.order) + float(self.w.commit.order))
                self.form_box = gui.add_folder(None, order=order)
                with self.form_box:
                    for spec in command_fields(cdef):
                        value = pending.args.get(spec.name, spec.initial_value())
                        handle = _add_input(gui, spec, value)
                        self.form_fields[spec.name] = handle
                        self.form_specs[spec.name] = spec
                        handle.on_update(guarded("Editing the command")(self._field_changed(spec.name)))
                    self.form_fields["__comment__"] = gui.add_text("comment", pending.comment,
                                                                   hint="Free text kept with the command")
                    self.form_fields["__comment__"].on_update(guarded("Editing the comment")(self._comment_changed))

    def _field_changed(self, name: str) -> Any:
        def cb(event: viser.GuiEvent) -> None:
            spec = self.form_specs.get(name)
            if spec is None:
                return
            try:
                value = coerce_value(spec, event.target.value)
            except (TypeError, ValueError):
                return
            with self.state.lock:
                if self.form.pending is None:
                    return
                self.form.pending.args[name] = value
            self.refresh()  # this tab's form only: nothing shared changed
        return cb

    def _comment_changed(self, event: viser.GuiEvent) -> None:
        with self.state.lock:
            if self.form.pending is None:
                return
            self.form.pending.comment = str(event.target.value)
        self.refresh()

    # ----- actions -----------------------------------------------------------------------------
    def begin_add(self, mnemonic: str, args: dict[str, Any] | None = None, client: Any = None) -> None:
        cdef = backend.command_def(self.dictionary, mnemonic)
        start = initial_args(cdef, command_fields(cdef))
        if args:
            start.update(args)
        with self.state.lock:
            self.form.begin_add(self.state.shared, mnemonic, start)
        self.rebuild_form()
        self.refresh()

    def commit(self, client: Any = None) -> None:
        with self.state.lock:
            try:
                self.form.commit(self.state.shared, self.who)
            except DraftConflict as err:
                conflict: str | None = str(err)
            except BuilderError as err:
                notify(client, "Nothing to save", str(err), "yellow")
                return
            else:
                conflict = None
        if conflict is not None:
            notify(client, "Not applied: another tab changed the draft", conflict, "red", seconds=20.0)
            self.rebuild_form()
            self.refresh()
            return
        self.rebuild_form()
        self.shared_changed(client)

    def cancel(self, client: Any = None) -> None:
        with self.state.lock:
            self.form.cancel()
        self.rebuild_form()
        self.refresh()

    def step_action(self, action: str, client: Any = None) -> None:
        number = int(self.w.step.value)
        shared_change = False
        with self.state.lock:
            shared = self.state.shared
            try:
                uid = self.form.uid_at(shared, number)
                if action == "Up":
                    shared.move(uid, -1, self.who)
                    shared_change = True
                elif action == "Down":
                    shared.move(uid, +1, self.who)
                    shared_change = True
                elif action == "Edit":
                    self.form.begin_edit(shared, uid)
                elif action == "Delete":
                    shared.delete(uid, self.who)
                    shared_change = True
                self.form.selected_uid = uid if action != "Delete" else None
            except DraftConflict as err:
                notify(client, f"Cannot {action.lower()}", str(err), "red", seconds=15.0)
                return
            except BuilderError as err:
                notify(client, f"Cannot {action.lower()}", f"{err}. Choose a step number first.", "yellow")
                return
        if action == "Edit":
            self.rebuild_form()
        if shared_change:
            self.shared_changed(client)
        else:
            self.refresh()

    def select(self, number: int) -> None:
        with self.state.lock:
            try:
                uid = self.form.uid_at(self.state.shared, number)
            except BuilderError:
                return
            if self.form.selected_uid == uid:
                return
            self.form.selected_uid = uid
        self.refresh()

    def current_pick(self) -> Pick | None:
        if self.pick_source is not None:
            return self.pick_source()
        with self.state.lock:
            return self.state.pick

    def fill_from_pick(self, form: str, client: Any = None) -> None:
        pick = self.current_pick()
        if pick is None or not pick.designation:
            notify(client, "No designation", "Pick a target on the left image first.", "yellow")
            return
        try:
            mnemonic, args = designation_args(pick.designation, form)
        except (KeyError, ValueError) as err:
            notify(client, "Cannot use this pick", str(err), "red")
            return
        self.begin_add(mnemonic, args, client)

    def rename(self, text: str, client: Any = None) -> None:
        name = safe_filename(text, default="draft").removesuffix(".yaml")
        with self.state.lock:
            if name == self.state.shared.draft.name:
                return
            self.state.shared.rename(name, self.who)
        self.shared_changed(client)

    def save(self, client: Any = None) -> str | None:
        """Write the committed draft to sequences/<name>.yaml, unless that file changed since this draft
        was loaded from or saved to it (another tab's save, or an edit outside the UI)."""
        self.rename(str(self.w.name.value), client)
        with self.state.lock:
            shared = self.state.shared
            doc = shared.draft.to_sequence_dict()
            rel = f"{SEQUENCES_DIR}/{shared.draft.name}.yaml"
            try:
                on_disk = self.state.workspace.content_hash(rel)
            except WorkspaceError as err:
                notify(client, "Save failed", str(err), "red")
                return None
            ours = shared.base_file == rel and shared.base_sha == on_disk
            if on_disk is not None and not ours:
                other = shared.saved.get(rel)
                by = other.describe() if other is not None else "it was written outside this draft"
                notify(client, "Not saved: the file changed",
                       f"{rel} is not the version this draft came from ({by}). Load it first, or save under "
                       "another name.", "red", seconds=20.0)
                return None
            data = backend.yaml_text(doc).encode("utf-8")
            try:
                self.state.workspace.write_bytes(rel, data)
            except WorkspaceError as err:
                notify(client, "Save failed", str(err), "red")
                return None
            shared.base_file, shared.base_sha = rel, hashlib.sha256(data).hexdigest()
            shared.saved[rel] = Change(shared.revision, self.who, f"saved {rel}")
        self.shared_changed(client)
        self.refresh_file_list()
        self.saved.publish(SavedFile(rel, data, client))
        notify(client, "Saved", f"{rel} in the workspace", "green")
        return rel

    def load(self, rel: str, client: Any = None) -> None:
        try:
            content = self.state.workspace.read_bytes(rel, max_bytes=SEQUENCE_UPLOAD_LIMIT_BYTES)
        except WorkspaceError as err:
            notify(client, "Load failed", str(err), "red")
            return
        self._load_content(rel, content, client, why=f"loaded {rel}")

    def _load_content(self, name: str, content: bytes, client: Any, *, why: str) -> None:
        try:
            doc, issues = backend.load_sequence_bytes(name, content, self.dictionary)
        except (backend.BackendUnavailable, VttError) as err:
            notify(client, "Load failed", str(err), "red")
            return
        if doc is None:
            notify(client, "Not a sequence", "; ".join(str(i) for i in issues[:3]) or name, "red")
            return
        kept = self._replace_draft(doc, why, client, base_file=name, base_sha=hashlib.sha256(content).hexdigest())
        if kept is not False:
            notify(client, "Loaded", f"{name}: {len(doc.get('commands') or [])} commands"
                   + (f"; the previous draft is kept as {kept}" if kept else ""), "green")

    def _replace_draft(self, doc: dict[str, Any] | None, why: str, client: Any, *,
                       base_file: str | None = None, base_sha: str | None = None) -> str | None | bool:
        """Replace the shared draft for every tab, keeping the old one in the workspace when it had steps.
        Returns where the old one went (None: it was empty), or False when nothing was replaced."""
        with self.state.lock:
            shared = self.state.shared
            kept: str | None = None
            if shared.draft.commands:
                kept = f"{PREVIOUS_DRAFTS_DIR}/{safe_filename(shared.draft.name, default='draft')}-r{shared.revision}.yaml"
                try:
                    self.state.workspace.write_text(kept, backend.yaml_text(shared.draft.to_sequence_dict()))
                except WorkspaceError as err:
                    notify(client, "Not replaced", f"the current draft could not be kept first: {err}", "red")
                    return False
            try:
                shared.replace_all(doc, self.who, why + (f" (the previous draft is kept as {kept})" if kept else ""),
                                   base_file=base_file, base_sha=base_sha)
            except BuilderError as err:
                notify(client, "Not loaded", str(err), "red")
                return False
            self.form.cancel()
            self.form.selected_uid = None
            self._seen_generation = shared.generation
        self.rebuild_form()
        self.shared_changed(client)
        return kept

    def upload(self, name: str, content: bytes, client: Any = None) -> None:
        try:
            check_upload_size(name, content, SEQUENCE_UPLOAD_LIMIT_BYTES, "sequence")
            rel = self.state.workspace.save_upload(SEQUENCES_DIR, name, content,
                                                   limit_bytes=SEQUENCE_UPLOAD_LIMIT_BYTES, what="sequence")
        except WorkspaceError as err:
            notify(client, "Upload refused", str(err), "red")
            return
        self.state.sequence_files_changed.publish(rel)
        self._load_content(rel, content, client, why=f"uploaded {rel}")

    def download(self, fmt: str, client: Any = None) -> bytes | None:
        with self.state.lock:
            doc = self.state.draft.to_sequence_dict()
            name = safe_filename(self.state.draft.name, default="draft")
        try:
            data = backend.export_sequence(doc, fmt, self.dictionary)
        except (backend.BackendUnavailable, VttError) as err:
            notify(client, f"No .{fmt} export", str(err), "red")
            return None
        filename = f"{name}.{fmt}"
        try:
            self.state.workspace.write_bytes(f"{EXPORTS_DIR}/{filename}", data)
        except WorkspaceError as err:
            log.warning("export copy not kept: %s", err)
        if client is not None:
            client.send_file_download(filename, data, save_immediately=True)
        return data

    def new_sequence(self, client: Any = None) -> None:
        kept = self._replace_draft(None, "started a new sequence", client)
        if isinstance(kept, str):
            notify(client, "New sequence", f"the previous draft is kept as {kept}", "green")

    def refresh_file_list(self) -> None:
        if self.h is None:
            return
        files = self.state.workspace.list(SEQUENCES_DIR, (".yaml", ".yml", ".json", ".seq"))
        options = tuple(files) if files else ("(none)",)
        dd = self.w.files
        dd.options = options
        if dd.value not in options:
            dd.value = options[0]  # type: ignore[misc]  # viser's value setter (mypy misses it)

    def close(self) -> None:
        """The tab went away: stop redrawing it."""
        self.state.drafts.changes.unsubscribe(self._draft_changed)
        self.state.drafts.save_failed.unsubscribe(self._save_failed)
        self.state.sequence_files_changed.unsubscribe(self._files_changed)
        if self.upload_guard is not None:
            self.upload_guard.uninstall()


def _add_input(gui: Any, spec: FieldSpec, value: Any) -> Any:
    hint = spec.hint or None
    label = spec.label + (" *" if spec.required else "")
    if spec.kind in ("float", "int"):
        shown = clamp_to_input(spec, value if isinstance(value, int | float) and not isinstance(value, bool)
                               else spec.initial_value())
        return gui.add_number(label, shown, min=spec.minimum, max=spec.maximum, step=spec.step, hint=hint)
    if spec.kind == "bool":
        return gui.add_checkbox(label, bool(value), hint=hint)
    if spec.kind == "enum":
        options = spec.options or ("",)
        return gui.add_dropdown(label, options, initial_value=str(value) if str(value) in options else options[0],
                                hint=hint)
    return gui.add_text(label, "" if value is None else str(value), hint=hint)


@dataclass
class SequenceWidgets:
    """One tab's builder widgets, top to bottom. The panel writes the draft's state into them; what the
    planner types is read from the events, except the name and step number the actions act on."""

    name_form: viser.GuiFormHandle       # Enter in the name commits it
    name: viser.GuiTextHandle
    steps: viser.GuiMarkdownHandle
    step: viser.GuiNumberHandle
    actions: viser.GuiButtonGroupHandle
    command: viser.GuiDropdownHandle[str]
    add: viser.GuiButtonHandle
    from_pick: viser.GuiButtonGroupHandle
    form_parent: viser.GuiFolderHandle   # the generated argument form goes inside, between title and buttons
    form_title: viser.GuiMarkdownHandle
    commit: viser.GuiButtonHandle
    cancel: viser.GuiButtonHandle
    issues: viser.GuiMarkdownHandle
    save: viser.GuiButtonHandle
    files: viser.GuiDropdownHandle[str]
    load: viser.GuiButtonHandle
    upload: viser.GuiUploadButtonHandle
    dl_yaml: viser.GuiButtonHandle
    dl_seq: viser.GuiButtonHandle
    new: viser.GuiButtonHandle


def _add_widgets(gui: Any, state: AppState, mnemonics: tuple[str, ...], version: str) -> SequenceWidgets:
    # a form: the name is committed on Enter (one rename, one undo entry), not on every keystroke
    with gui.add_form(None) as name_form:
        name = gui.add_text("Sequence name", state.draft.name,
                            hint="File name in the workspace (sequences/); press Enter to rename")
    steps = add_markdown(gui, EMPTY)
    step = gui.add_number("Step #", 0, min=0, max=max(1, len(state.draft.commands)), step=1,
                          hint="The step the buttons below act on (1 = first)")
    actions = gui.add_button_group("Step", STEP_ACTIONS)
    add_markdown(gui, Markdown("**Add a command** (dictionary {})").format(version))
    command = gui.add_dropdown("Command", mnemonics,
                               initial_value="MOB_GOTO_VTT" if "MOB_GOTO_VTT" in mnemonics else mnemonics[0])
    add = gui.add_button("Add command", hint="Open the form for a new command of the chosen type")
    from_pick = gui.add_button_group("Designate from pick", DESIGNATION_FORMS,
                                     hint="VTT_DESIGNATE_IMAGE / ROVER / SITE filled from the current pick")
    form_parent = gui.add_folder("Command form")
    with form_parent:
        form_title = add_markdown(gui, EMPTY)
        commit = gui.add_button("Save step", color="green", visible=False)
        cancel = gui.add_button("Cancel", visible=False)
    issues = add_markdown(gui, EMPTY)
    with gui.add_folder("Files", expand_by_default=True):
        save = gui.add_button("Save to workspace")
        files = gui.add_dropdown("Workspace sequences", ("(none)",))
        load = gui.add_button("Load selected")
        upload = gui.add_upload_button("Upload sequence (.yaml/.seq)", mime_type="*/*", hint="At most 8 MiB")
        dl_yaml = gui.add_button("Download .yaml")
        dl_seq = gui.add_button("Download .seq")
        new = gui.add_button("New sequence", color="red", hint="Clear the draft (the saved files stay)")
    return SequenceWidgets(name_form, name, steps, step, actions, command, add, from_pick, form_parent, form_title,
                           commit, cancel, issues, save, files, load, upload, dl_yaml, dl_seq, new)


def populate_sequence_panel(server: viser.ViserServer, state: AppState, *, gui: Any = None, client: Any = None,
                            who: str = "this tab", pick_source: Callable[[], Pick | None] | None = None
                            ) -> SequencePanel:
    """One tab's builder, in the current GUI container (`gui`: that tab's `client.gui`; default the
    server's, for a single shared panel)."""
    gui = server.gui if gui is None else gui
    panel = SequencePanel(server, state, gui=gui, who=who, pick_source=pick_source, client=client)
    panel._seen_generation = state.shared.generation
    try:
        panel.dictionary = backend.load_dictionary()
        mnemonics = tuple(backend.command_mnemonic(c) for c in backend.dictionary_commands(panel.dictionary))
    except (backend.BackendUnavailable, VttError) as err:
        add_markdown(gui, Markdown("**Sequence builder not available:** {}").format(str(err)))
        return panel
    panel.h = w = _add_widgets(gui, state, mnemonics, str(getattr(panel.dictionary, "version", "?")))
    _connect_steps(panel, w)
    _connect_files(panel, w)
    panel.upload_guard = guard_upload_size(server, w.upload, SEQUENCE_UPLOAD_LIMIT_BYTES, gui=gui)
    state.drafts.changes.subscribe(panel._draft_changed)
    state.drafts.save_failed.subscribe(panel._save_failed)
    state.sequence_files_changed.subscribe(panel._files_changed)
    panel.refresh_file_list()
    panel.rebuild_form()
    panel.refresh()
    return panel


def _connect_steps(panel: SequencePanel, w: SequenceWidgets) -> None:
    """The name's, the step list's and the command form's events to the panel's actions."""

    @w.actions.on_click
    @guarded("Step action")
    def _(event: viser.GuiEvent) -> None:
        panel.step_action(str(event.target.value), event.client)

    @w.step.on_update
    @guarded("Step selection")
    def _(event: viser.GuiEvent) -> None:
        panel.select(int(event.target.value))

    @w.add.on_click
    @guarded("Add command")
    def _(event: viser.GuiEvent) -> None:
        panel.begin_add(str(w.command.value), client=event.client)

    @w.from_pick.on_click
    @guarded("Designation from the pick")
    def _(event: viser.GuiEvent) -> None:
        panel.fill_from_pick(str(event.target.value), event.client)

    @w.commit.on_click
    @guarded("Save step")
    def _(event: viser.GuiEvent) -> None:
        panel.commit(event.client)

    @w.cancel.on_click
    @guarded("Cancel")
    def _(event: viser.GuiEvent) -> None:
        panel.cancel(event.client)

    @w.name_form.on_submit
    @guarded("Renaming")
    def _(event: viser.GuiEvent) -> None:
        panel.rename(str(w.name.value), event.client)


def _connect_files(panel: SequencePanel, w: SequenceWidgets) -> None:
    """The Files folder's events to the panel's actions."""

    @w.save.on_click
    @guarded("Saving")
    def _(event: viser.GuiEvent) -> None:
        panel.save(event.client)

    @w.load.on_click
    @guarded("Loading")
    def _(event: viser.GuiEvent) -> None:
        rel = str(w.files.value)
        if rel != "(none)":
            panel.load(rel, event.client)

    @w.upload.on_upload
    @guarded("Upload")
    def _(event: viser.GuiEvent) -> None:
        f = event.target.value
        panel.upload(f.name, f.content, event.client)

    @w.dl_yaml.on_click
    @guarded(".yaml download")
    def _(event: viser.GuiEvent) -> None:
        panel.download("yaml", event.client)

    @w.dl_seq.on_click
    @guarded(".seq download")
    def _(event: viser.GuiEvent) -> None:
        panel.download("seq", event.client)

    @w.new.on_click
    @guarded("New sequence")
    def _(event: viser.GuiEvent) -> None:
        panel.new_sequence(event.client)
