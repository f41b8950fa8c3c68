"""The left and right camera images (Navcam, Hazcam, any size) as clickable planes on the board, with stretch
and zoom controls.

Clicks on the left image become picks through `web.click.ray_to_pixel`; the pick and its stereo match
are marked on both images. The 16-bit data stay on the server; the browser gets 8-bit PNG views.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import viser

from web import layout
from web.backend import ImageProduct
from web.click import Crop, ImagePlacement, pixel_to_world, ray_to_pixel
from web.imaging import Stretch, enlarge_nearest, gray_to_rgb, stretch_limits, stretch_to_uint8
from web.notify import guarded
from web.state import AppState
from web.text import EMPTY, LINE_BREAK, Markdown, add_markdown, code, number, set_markdown

log = logging.getLogger(__name__)

ZOOM_CHOICES = ("1x", "2x", "4x", "8x", "16x")
TEMPLATE_BOX_PX = 21
_MARKER_COLOR_LEFT = (255, 40, 200)
_MARKER_COLOR_RIGHT = (40, 220, 255)

PickFn = Callable[[tuple[float, float], Any], None]


@dataclass
class ImagesPanel:
    """Handles of the image planes and their controls."""

    server: viser.ViserServer
    state: AppState
    on_pick: PickFn
    #: the 3D view's camera anchor (`SceneView.view_anchor`: rover position, target or None)
    view_anchor: Callable[[], tuple[np.ndarray, np.ndarray | None]]
    low: Any = None
    high: Any = None
    zoom: Any = None
    info: Any = None
    nodes: dict[str, Any] = field(default_factory=dict)
    placements: dict[str, ImagePlacement] = field(default_factory=dict)
    _limits: dict[tuple[int, float, float], tuple[float, float]] = field(default_factory=dict)

    # ----- geometry ----------------------------------------------------------------------------
    def crop_for(self, product: ImageProduct, eye: str) -> Crop:
        st = self.state
        if st.zoom <= 1.0:
            return Crop.full(product.width_px, product.height_px)
        center = st.zoom_center_xy or ((product.width_px - 1) / 2.0, (product.height_px - 1) / 2.0)
        if eye == "right" and st.pick is not None and st.pick.designation:
            rp = st.pick.designation.get("right_pixel")
            if rp:
                center = (float(rp[0]), float(rp[1]))
        return Crop.around(center, st.zoom, product.width_px, product.height_px)

    def board_aspect_hw(self) -> float:
        """height / width of the tallest image plane on the board, 1.0 before any is drawn: the image view
        fits the board to it (a Perseverance tile is 1288 x 968, a MER frame 1024 x 1024)."""
        return max((p.render_height_m / p.render_width_m for p in list(self.placements.values())), default=1.0)

    def _stretched(self, product: ImageProduct, stretch: Stretch) -> np.ndarray:
        key = (id(product.image), stretch.low_pct, stretch.high_pct)
        lim = self._limits.get(key)
        if lim is None:
            lim = stretch_limits(product.image, stretch)
            self._limits = {key: lim, **{k: v for k, v in list(self._limits.items())[-8:]}}
        return stretch_to_uint8(product.image, stretch, lim)

    # ----- drawing -----------------------------------------------------------------------------
    def refresh_images(self) -> None:
        """Re-send both images with the current stretch and zoom (and move the markers with them)."""
        with self.state.lock:
            products = {"left": self.state.left, "right": self.state.right}
            stretch = self.state.stretch
        with self.server.atomic():
            for eye, product in products.items():
                if product is None:
                    if eye in self.nodes:
                        self.nodes.pop(eye).remove()
                    self.placements.pop(eye, None)
                    spot = layout.image_placement(eye, 1024, 1024)
                    self.server.scene.add_label(
                        f"/board/{eye}/title", f"{eye.upper()}: no image" + (
                            " (designation uses a ground-plane range)" if eye == "right" else ""),
                        position=spot.position_m, anchor="center-center", font_size_mode="scene",
                        font_scene_height=layout.TITLE_FONT_HEIGHT_M)
                    continue
                crop = self.crop_for(product, eye)
                placement = layout.image_placement(eye, product.width_px, product.height_px, crop)
                self.placements[eye] = placement
                view = gray_to_rgb(crop.apply(self._stretched(product, stretch)))
                if crop.width_px < product.width_px:
                    view = enlarge_nearest(view, 1024)
                node = self.nodes.get(eye)
                if node is not None and node.render_height == placement.render_height_m:
                    node.image = view  # same plane, new pixels: keeps the click binding
                else:
                    if node is not None:
                        node.remove()
                    node = self.server.scene.add_image(
                        f"/board/{eye}/image", view, placement.render_width_m, placement.render_height_m,
                        format="png", position=placement.position_m, wxyz=placement.wxyz, cast_shadow=False,
                        receive_shadow=False)
                    if eye == "left":
                        node.on_click(guarded("Pick")(self._clicked))
                    self.nodes[eye] = node
                top = pixel_to_world(placement, [(crop.x0_px + crop.width_px / 2.0 - 0.5, crop.y0_px - 0.5)],
                                     offset_m=0.05)[0] - np.array([0.0, 0.0, layout.TITLE_GAP_M])
                zoom_txt = "" if crop.width_px == product.width_px else \
                    f"  [{product.width_px / crop.width_px:.0f}x from {crop.x0_px}, {crop.y0_px}]"
                # sized in the scene, so the titles shrink away when the board is seen from the 3D view
                self.server.scene.add_label(f"/board/{eye}/title", f"{eye.upper()}: {product.name}{zoom_txt}",
                                            position=top, anchor="bottom-center", font_size_mode="scene",
                                            font_scene_height=layout.TITLE_FONT_HEIGHT_M)
        self.refresh_markers()
        self.refresh_info()

    def refresh_markers(self) -> None:
        with self.state.lock:
            pick = self.state.pick
        left_px = None if pick is None else pick.pixel
        right_px = None
        if pick is not None and pick.designation and pick.designation.get("right_pixel"):
            rp = pick.designation["right_pixel"]
            right_px = (float(rp[0]), float(rp[1]))
        with self.server.atomic():
            self._marker("left", left_px, _MARKER_COLOR_LEFT)
            self._marker("right", right_px, _MARKER_COLOR_RIGHT)

    def _marker(self, eye: str, pixel: tuple[float, float] | None, color: tuple[int, int, int]) -> None:
        name = f"/board/{eye}/pick"
        placement = self.placements.get(eye)
        if pixel is None or placement is None:
            self.server.scene.remove_by_name(name)
            return
        c = placement.crop
        # marker sizes in image pixels of the shown crop, so they look the same at every zoom
        scale = c.width_px / 1024.0
        arm, gap = max(40.0 * scale, TEMPLATE_BOX_PX), 6.0 * scale
        half = TEMPLATE_BOX_PX / 2.0
        x, y = pixel
        segs_px = [
            ((x - arm, y), (x - gap, y)), ((x + gap, y), (x + arm, y)),
            ((x, y - arm), (x, y - gap)), ((x, y + gap), (x, y + arm)),
            ((x - half, y - half), (x + half, y - half)), ((x + half, y - half), (x + half, y + half)),
            ((x + half, y + half), (x - half, y + half)), ((x - half, y + half), (x - half, y - half)),
        ]
        flat = np.array([p for s in segs_px for p in s], dtype=float)
        pts = pixel_to_world(placement, flat, offset_m=0.02).reshape(-1, 2, 3)
        self.server.scene.add_line_segments(name, pts.astype(np.float32), color, thickness=3.0,
                                            thickness_units="screen")

    def refresh_info(self) -> None:
        if self.info is None:
            return
        with self.state.lock:
            left, right, note = self.state.left, self.state.right, self.state.images_note
        lines = []
        for eye, p in (("Left", left), ("Right", right)):
            if p is None:
                lines.append(Markdown("**{}:** none").format(eye))
                continue
            s = p.summary()
            lines.append(Markdown("**{}:** {} {}x{} {}, PMA az {} / el {} deg").format(
                eye, code(p.name), number(s["size_px"][0], ".0f"), number(s["size_px"][1], ".0f"), str(s["camera"]),
                number(s["pma_az_deg"], ".2f", missing="?"), number(s["pma_el_deg"], ".2f", missing="?")))
        if note:
            lines.append(Markdown("_{}_").format(note))
        set_markdown(self.info, LINE_BREAK.join(lines))

    # ----- events ------------------------------------------------------------------------------
    def _clicked(self, event: Any) -> None:
        placement = self.placements.get("left")
        if placement is None:
            return
        px = ray_to_pixel(placement, event.ray_origin, event.ray_direction)
        if px is None:
            return
        self.on_pick(px, event.client)

    def set_view(self, client: Any, which: str) -> None:
        """Move one client's camera to the image board or to the 3D scene."""
        cam = client.camera
        if which == "Images":
            aspect = cam.aspect if cam.image_height else 16.0 / 9.0
            v = layout.image_view(aspect, image_aspect_hw=self.board_aspect_hw())
        else:
            v = layout.scene_view(*self.view_anchor())
        apply_view(client, v)


def apply_view(client: Any, v: layout.ViewPose) -> None:
    cam = client.camera
    with client.atomic():
        cam.fov = v.fov_rad
        cam.up_direction = tuple(float(x) for x in v.up)
        cam.position = tuple(float(x) for x in v.position_m)
        cam.look_at = tuple(float(x) for x in v.look_at_m)


def populate_images_panel(server: viser.ViserServer, state: AppState, on_pick: PickFn,
                          view_anchor: Callable[[], tuple[np.ndarray, np.ndarray | None]]) -> ImagesPanel:
    """The image planes and, in the current GUI container, the stretch and zoom controls; `view_anchor`
    places the 3D view's camera (`SceneView.view_anchor`)."""
    panel = ImagesPanel(server, state, on_pick, view_anchor)
    gui = server.gui
    panel.info = add_markdown(gui, EMPTY)
    panel.low = gui.add_slider("Stretch low [%]", min=0.0, max=50.0, step=0.1, initial_value=state.stretch.low_pct,
                               hint="Percentile of the 16-bit data shown black")
    panel.high = gui.add_slider("Stretch high [%]", min=50.0, max=100.0, step=0.1,
                                initial_value=state.stretch.high_pct, hint="Percentile shown white")
    panel.zoom = gui.add_dropdown("Zoom", ZOOM_CHOICES, initial_value="1x",
                                  hint="Show a magnified crop around the pick; clicks map through the crop")
    recentre = gui.add_button("Zoom on pick", hint="Centre the zoomed crop on the current pick")

    def stretch_changed(_: Any) -> None:
        lo, hi = float(panel.low.value), float(panel.high.value)
        if hi <= lo:
            return
        with state.lock:
            state.stretch = Stretch(lo, hi)
        panel.refresh_images()

    panel.low.on_update(guarded("Stretch")(stretch_changed))
    panel.high.on_update(guarded("Stretch")(stretch_changed))

    @panel.zoom.on_update
    @guarded("Zoom")
    def _(_: Any) -> None:
        with state.lock:
            state.zoom = float(str(panel.zoom.value).rstrip("x"))
            if state.zoom_center_xy is None and state.pick is not None:
                state.zoom_center_xy = state.pick.pixel
        panel.refresh_images()

    @recentre.on_click
    @guarded("Zoom on pick")
    def _(_: Any) -> None:
        with state.lock:
            if state.pick is None:
                return
            state.zoom_center_xy = state.pick.pixel
        panel.refresh_images()

    state.pick_changed.subscribe(lambda _: panel.refresh_markers())
    state.images_changed.subscribe(lambda _: panel.refresh_images())
    return panel
