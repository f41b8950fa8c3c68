"""Assembles the planner's browser UI on a viser server: the panels, the shared state, the cameras.

`build_app(server, state, ...)` loads the images (the scene's stereo pair, or given products), draws
the 3D scene and the image board, and lays the panels out in tabs. The images, products and dry-run
panels are shared by every browser tab; each tab gets its own pick and sequence panels (its own
form, selection and pick result) over the shared draft, built when it connects.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import viser

from tracker.errors import VttError
from tracker.frames import UnknownPose
from web import backend, layout
from web.board_fit import keep_board_fitted
from web.dryrun_panel import DryRunPanel, populate_dryrun_panel
from web.images_panel import ImagesPanel, populate_images_panel
from web.notify import guarded, notify
from web.pick_panel import PickPanel, populate_pick_panel
from web.planner_panels import PlannerPanels, PlannerTools, populate_planner_panels
from web.scene_view import SceneView, populate_scene_view
from web.sequence_panel import SequencePanel, populate_sequence_panel
from web.state import AppState
from web.workspace import PRODUCT_UPLOAD_LIMIT_BYTES, PRODUCTS_DIR, SCENE_PRODUCTS_DIR, WorkspaceError

log = logging.getLogger(__name__)

PRODUCT_SUFFIXES = (".img", ".lbl", ".png", ".tif", ".tiff", ".yaml", ".yml")


@dataclass
class App:
    server: viser.ViserServer
    state: AppState
    scene_view: SceneView
    images: ImagesPanel
    dryrun: DryRunPanel
    problems: list[str]
    tabs: dict[int, TabPanels]  # by viser client id


@dataclass
class TabPanels:
    """The panels one browser tab owns."""

    pick: PickPanel
    sequence: SequencePanel
    planner: PlannerPanels | None = None  # timeline, undo, versions, keep-out zones

    def close(self) -> None:
        self.sequence.close()
        if self.planner is not None:
            self.planner.close()


def load_images(state: AppState, left: str | Path | None = None, right: str | Path | None = None) -> str:
    """Put products (or, with none given, the scene's initial stereo pair) on the board; returns a note."""
    if left is not None:
        lp = backend.read_product_file(left, "left")
        rp = backend.read_product_file(right, "right") if right is not None else None
        products_scene = None
        # a world is built in the site frame: not from a record without the rover's attitude (Perseverance)
        no_world = " (their records give no rover attitude)" if isinstance(lp.T_site_rover, UnknownPose) else ""
        if right is not None and rp is not None and not no_world:  # the dry-runs fly the pair's world
            products_scene = backend.write_products_scene(state.workspace, left, right)
            with state.lock:
                state.allowed_products = frozenset({Path(left).resolve(), Path(right).resolve()})
        note = ("products read by ground.products" + ("" if rp is not None else " (left only: no stereo)")
                + ("; the 3D view shows their stereo terrain" if rp is not None else "")
                + (f"; dry-runs run on their world ({products_scene}, lighting baked in)" if products_scene
                   else f"; dry-runs use the simulated scene {state.scene_name!r}{no_world}"))
    else:
        out = state.workspace.resolve(f"{SCENE_PRODUCTS_DIR}/{state.scene_name}")
        lp, rp, note = backend.scene_pair(state.scene_name, out)
        products_scene = None
    with state.lock:
        state.left, state.right, state.images_note = lp, rp, note
        state.products_scene = products_scene
        state.zoom_center_xy = None
    return note


def build_app(server: viser.ViserServer, state: AppState, *, left: str | Path | None = None,
              right: str | Path | None = None) -> App:
    """Everything on the page. Missing parts of the system show up as messages, not crashes."""
    problems = state.restore()
    _configure_page(server)
    problems += _load_start(state, left, right)
    tab_panels: dict[int, TabPanels] = {}
    tabs_lock = threading.Lock()

    def panels_of(client: Any) -> TabPanels | None:
        with tabs_lock:
            return tab_panels.get(getattr(client, "client_id", -1))

    def on_pick(pixel: tuple[float, float], client: Any) -> None:
        own = panels_of(client)
        try:
            (own.pick if own is not None else pick).designate(pixel, client)
        except VttError:
            pass

    def on_terrain_click(ray_origin: Any, ray_direction: Any, mesh: Any, client: Any) -> bool:
        own = panels_of(client)  # a tab placing a keep-out zone takes its click
        return own is not None and own.planner is not None and own.planner.keepout.take_click(
            ray_origin, ray_direction, mesh, client)

    # a click on the 3D terrain designates like a click on the image, unless the tab is placing a zone
    scene_view = populate_scene_view(server, state, on_pick=on_pick, on_terrain_click=on_terrain_click)

    gui = server.gui
    view_buttons = gui.add_button_group("View", ("Images", "3D"),
                                        hint="Move your camera to the image board or to the 3D scene")
    tabs = gui.add_tab_group()
    pick_tab = tabs.add_tab("Pick")
    with tabs.add_tab("Images"):
        images = populate_images_panel(server, state, on_pick, scene_view.view_anchor)
        _add_product_controls(server, state)
    sequence_tab = tabs.add_tab("Sequence")
    pick = PickPanel(server, state)  # a click from no known tab still designates (and autosaves)
    with tabs.add_tab("Dry-run"):
        dryrun = populate_dryrun_panel(server, state, scene_view)

    _switch_view_on_click(view_buttons, images)
    _redraw_on_new_images(state, scene_view, tab_panels, tabs_lock)
    images.refresh_images()
    planner_tools = PlannerTools.start(server, state)  # after the world: its zones draw on top of it

    _set_initial_camera(server, images)
    _serve_tabs(server, state, _PerTab(pick_tab=pick_tab, sequence_tab=sequence_tab, planner_tools=planner_tools,
                                       images=images, problems=problems, panels=tab_panels, lock=tabs_lock))
    for msg in problems:
        log.warning("%s", msg)
    return App(server, state, scene_view, images, dryrun, problems, tab_panels)


def _configure_page(server: viser.ViserServer) -> None:
    """The site frame's up direction, the theme and the docked panel."""
    server.scene.set_up_direction("-z")  # the world is the site frame: +Z down
    server.gui.configure_theme(control_width="large", show_share_button=False, dark_mode=False)
    server.gui.set_panel_label("VTT ground tool")
    server.gui.main_panel.dock_right()  # the canvas keeps the rest of the window: images are not covered


def _load_start(state: AppState, left: str | Path | None, right: str | Path | None) -> list[str]:
    """Load the scene and the images; the problems of parts of the system that are not installed.

    A scene or product the user named that cannot be read stops the start (VttError); a part of the
    system that is not installed only leaves its panel empty, with a notice."""
    problems: list[str] = []
    try:
        state.scene = backend.load_scene(state.scene_name)
    except backend.BackendUnavailable as err:
        problems.append(f"scene {state.scene_name!r} not loaded: {err}")
    try:
        load_images(state, left, right)
    except backend.BackendUnavailable as err:
        problems.append(f"images not loaded: {err}")
    return problems


def _switch_view_on_click(view_buttons: viser.GuiButtonGroupHandle, images: ImagesPanel) -> None:
    """The View buttons move the clicking tab's camera to the image board or the 3D scene."""
    @view_buttons.on_click
    @guarded("View")
    def _(event: viser.GuiEvent) -> None:
        if event.client is not None:
            images.set_view(event.client, str(event.target.value))


def _redraw_on_new_images(state: AppState, scene_view: SceneView, tab_panels: dict[int, TabPanels],
                          tabs_lock: threading.Lock) -> None:
    """New images redraw the world and every tab's pick panel."""
    def images_changed() -> None:
        scene_view.draw_world()
        with tabs_lock:
            owned = list(tab_panels.values())
        for t in owned:
            t.pick.refresh()

    state.images_changed.subscribe(lambda _: images_changed())


def _set_initial_camera(server: viser.ViserServer, images: ImagesPanel) -> None:
    """A new tab's camera looks at the image board."""
    v = layout.image_view(16.0 / 9.0, image_aspect_hw=images.board_aspect_hw())
    server.initial_camera.fov = v.fov_rad
    server.initial_camera.up = tuple(v.up)
    server.initial_camera.position = tuple(v.position_m)
    server.initial_camera.look_at = tuple(v.look_at_m)
    server.initial_camera.far = 5000.0


@dataclass(frozen=True)
class _PerTab:
    """What each browser tab's own panels are built in and from, and where they are kept."""

    pick_tab: viser.GuiTabHandle
    sequence_tab: viser.GuiTabHandle
    planner_tools: PlannerTools
    images: ImagesPanel
    problems: list[str]
    panels: dict[int, TabPanels]  # by viser client id
    lock: threading.Lock


def _serve_tabs(server: viser.ViserServer, state: AppState, t: _PerTab) -> None:
    """Build a tab's own pick, sequence and planner panels when it connects; close them when it leaves."""
    @server.on_client_connect
    def _(client: viser.ClientHandle) -> None:
        who = f"tab {client.client_id}"
        with t.pick_tab:
            own_pick = populate_pick_panel(server, state, gui=client.gui)
        with t.sequence_tab:
            own_seq = populate_sequence_panel(server, state, gui=client.gui, client=client, who=who,
                                              pick_source=lambda: own_pick.pick)
            own_planner = populate_planner_panels(client.gui, state, t.planner_tools, own_seq)
        with t.lock:
            t.panels[client.client_id] = TabPanels(own_pick, own_seq, own_planner)
        client.camera.far = 5000.0
        for msg in t.problems:
            notify(client, "Not everything is available", msg, "yellow", seconds=15.0)
        keep_board_fitted(client, t.images.board_aspect_hw)  # the docked panel narrows the canvas after connecting: refit then

    @server.on_client_disconnect
    def _(client: viser.ClientHandle) -> None:
        with t.lock:
            gone = t.panels.pop(client.client_id, None)
        if gone is not None:
            gone.close()


def _add_product_controls(server: viser.ViserServer, state: AppState) -> None:
    """Open a workspace product (or upload one) as the left or right image, or go back to the scene pair."""
    gui = server.gui
    with gui.add_folder("Products", expand_by_default=False):
        files = gui.add_dropdown("Workspace products", _product_options(state))
        as_left = gui.add_button("Open as left (right cleared)")
        as_right = gui.add_button("Open as right")
        upload = gui.add_upload_button("Upload a product", hint="PDS3 .img (attached label), at most 16 MiB")
        scene_pair = gui.add_button("Scene stereo pair", hint="Render the scene's initial full-frame pair")

    from web.upload_guard import guard_upload_size

    guard_upload_size(server, upload, PRODUCT_UPLOAD_LIMIT_BYTES)

    @as_left.on_click
    @guarded("Opening the product")
    def _(event: viser.GuiEvent) -> None:
        _open_product(state, str(files.value), "left", event.client)

    @as_right.on_click
    @guarded("Opening the product")
    def _(event: viser.GuiEvent) -> None:
        _open_product(state, str(files.value), "right", event.client)

    @upload.on_upload
    @guarded("Upload")
    def _(event: viser.GuiEvent) -> None:
        _save_product_upload(state, files, event)

    @scene_pair.on_click
    @guarded("Scene pair")
    def _(event: viser.GuiEvent) -> None:
        try:
            load_images(state)
        except (VttError, backend.BackendUnavailable) as err:
            notify(event.client, "Scene pair not loaded", str(err), "red", seconds=10.0)
            return
        state.images_changed.publish(None)


def _open_product(state: AppState, rel: str, eye: str, client: Any) -> None:
    """Read workspace product `rel` as the `eye` ("left": the right is cleared) image and show it."""
    if rel == "(none)":
        return
    try:
        product = backend.read_product_file(state.workspace.resolve(rel), eye)
    except (VttError, backend.BackendUnavailable) as err:
        notify(client, "Product not opened", str(err), "red", seconds=10.0)
        return
    with state.lock:
        state.products_scene = None  # other images on screen: dry-runs go back to the draft's scene
        if eye == "left":
            state.left, state.right = product, None
            state.images_note = "left only: designation uses the ground-plane range"
        else:
            state.right = product
            state.images_note = "products from the workspace"
        state.zoom_center_xy = None
    state.images_changed.publish(None)


def _save_product_upload(state: AppState, files: viser.GuiDropdownHandle[str], event: viser.GuiEvent) -> None:
    """Save an uploaded product into the workspace and select it in the `files` dropdown."""
    f = event.target.value
    try:
        rel = state.workspace.save_upload(PRODUCTS_DIR, f.name, f.content, limit_bytes=PRODUCT_UPLOAD_LIMIT_BYTES,
                                          what="product")
    except WorkspaceError as err:
        notify(event.client, "Upload refused", str(err), "red", seconds=10.0)
        return
    files.options = _product_options(state)
    files.value = rel  # type: ignore[misc]  # viser's value setter (mypy misses it)
    notify(event.client, "Uploaded", f"{rel}: open it as left or right", "green", seconds=6.0)


def _product_options(state: AppState) -> tuple[str, ...]:
    files = state.workspace.list(PRODUCTS_DIR, PRODUCT_SUFFIXES)
    return tuple(files) if files else ("(none)",)
