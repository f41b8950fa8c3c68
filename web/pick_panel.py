"""The pick panel: designate a left-image pixel and show its stereo match, range +/- 3 sigma, the target
in the rover and site frames, and every advisory; a number-input fallback for exact pixels.

The designation runs through `web.backend.designate` (ground.designate); nothing is shown that it did
not compute.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, field
from typing import Any

import viser

from tracker.errors import VttError
from web import backend
from web.notify import guarded, notify
from web.state import AppState, Pick
from web.text import EMPTY, LINE_BREAK, Markdown, add_markdown, code, number, set_markdown

log = logging.getLogger(__name__)


def _fmt_vec(v: Any, digits: int = 3) -> Markdown:
    return Markdown("({})").format(Markdown(", ").join(Markdown("{:.{}f}").format(float(x), digits) for x in v))


def format_pick_markdown(pick: Pick | None) -> Markdown:
    """The panel text for a pick (pure, so it is tested without a browser)."""
    if pick is None:
        return Markdown("_No pick yet: click the left image, or enter a pixel below._")
    lines = [Markdown("**Pixel** (x, y) = ({:.1f}, {:.1f}) on {}").format(pick.pixel[0], pick.pixel[1],
                                                                          code(pick.product))]
    if pick.error:
        lines.append(Markdown("**{}**").format(pick.error))
        return LINE_BREAK.join(lines)
    d = pick.designation
    if not d:
        lines.append(Markdown("**designation not available**"))
        return LINE_BREAK.join(lines)
    rp = d.get("right_pixel")
    if rp:
        lines.append(Markdown("**Right match** ({}, {}), score {}, disparity {} px").format(
            number(rp[0], ".2f"), number(rp[1], ".2f"), number(d.get("stereo_score"), ".3f"),
            number(d.get("disparity_px"), ".2f")))
    else:
        lines.append(Markdown("**Right match** none (no right image used)"))
    method = Markdown(", method {}").format(str(d["method"])) if d.get("method") else EMPTY
    lines.append(Markdown("**Range** {} m +/- {} m (3 sigma){}").format(
        number(d["range_m"], ".3f"), number(d["range_3sigma_m"], ".3f"), method))
    lines.append(Markdown("**Target, rover frame** {} m").format(_fmt_vec(d["p_rover_m"])))
    if d.get("p_site_m") is not None:
        lines.append(Markdown("**Target, site frame** {} m").format(_fmt_vec(d["p_site_m"])))
    else:
        lines.append(Markdown("**Target, site frame** not made: {}").format(str(d.get("site_frame_unavailable"))))
    axes = d.get("ellipsoid_3sigma_axes_m")
    if axes:
        lines.append(Markdown("**3-sigma ellipsoid** semi-axes {} m").format(_fmt_vec(axes)))
    if d.get("pma_az_deg") is not None and d.get("pma_el_deg") is not None:
        lines.append(Markdown("**PMA** az {} deg, el {} deg").format(number(d["pma_az_deg"], ".2f"),
                                                                    number(d["pma_el_deg"], ".2f")))
    if d.get("advisories", []) is None:
        lines.append(Markdown("**Advisories** _checking..._"))
        return LINE_BREAK.join(lines)
    advisories = d.get("advisories") or []
    if advisories:
        lines.append(Markdown("**Advisories ({})**").format(len(advisories)))
        for a in advisories:
            val = a.get("value")
            value = EMPTY if val is None else Markdown(" (value {})").format(number(val, ".3g"))
            lines.append(Markdown("- {} {}{}").format(code(a.get("code", "?")), str(a.get("message", "")), value))
    else:
        lines.append(Markdown("**Advisories** none"))
    return LINE_BREAK.join(lines)


@dataclass
class PickPanel:
    """One tab's pick: its own result text, exact-pixel inputs and last pick (`gui`: that tab's GUI).
    Every pick also becomes the workspace's latest (`state.pick`, autosaved, drawn in the 3D view)."""

    server: viser.ViserServer
    state: AppState
    gui: Any = None
    pick: Pick | None = None
    result: Any = None
    x_px: Any = None
    y_px: Any = None
    range_m: Any = None
    lst_h: Any = None
    optical_depth: Any = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def refresh(self) -> None:
        pick = self.pick
        if self.result is not None:
            set_markdown(self.result, format_pick_markdown(pick))
        if pick is not None and self.x_px is not None:
            self.x_px.value = round(pick.pixel[0], 2)
            self.y_px.value = round(pick.pixel[1], 2)

    def designate(self, pixel: tuple[float, float], client: Any = None) -> Pick:
        """Designate `pixel` on the current left image (and right, if any); store and show the pick."""
        with self.state.lock:
            left, right = self.state.left, self.state.right
        if left is None:
            notify(client, "No left image", "Load a product or the scene pair first.", "red")
            raise VttError("no left image is loaded")
        pick = Pick(pixel=(float(pixel[0]), float(pixel[1])), product=left.name)
        if self.result is not None:
            set_markdown(self.result, Markdown("_designating ({:.1f}, {:.1f}) ..._").format(pixel[0], pixel[1]))
        with self._lock:  # one stereo search at a time per tab; a second click waits for the first
            range_m = float(self.range_m.value) if self.range_m is not None and right is None else 0.0
            lst_h = float(self.lst_h.value) if self.lst_h is not None else 0.0
            tau = float(self.optical_depth.value) if self.optical_depth is not None else 0.0
            ranged = None
            try:
                # The range first (what the planner waits for), the advisories a moment later: the
                # rock-boundary check alone runs sixteen more stereo searches.
                ranged = backend.designate_range(left, right, pick.pixel, range_m=range_m if range_m > 0 else None,
                                                 local_solar_time_h=lst_h if lst_h > 0 else None,
                                                 optical_depth=None if tau == 0 else tau)
                pick.designation = ranged.to_dict()
            except backend.BackendUnavailable as err:
                pick.error = "designation not available"
                notify(client, "Designation not available", str(err), "yellow")
            except VttError as err:
                pick.error = f"no designation: {err}"
                notify(client, "Designation refused", str(err), "red")
            self.pick = pick
            self.refresh()  # this tab sees its range before the advice and the shared bookkeeping
            if ranged is not None:
                try:
                    pick.designation = backend.advise(ranged)
                except VttError as err:
                    pick.designation = {**ranged.to_dict(), "advisories": [
                        {"code": "ADVICE_UNAVAILABLE", "message": f"target advice failed: {err}", "value": None}]}
                    notify(client, "Target advice not available", str(err), "yellow")
                self.refresh()
        self.state.set_pick(pick)
        return pick


def populate_pick_panel(server: viser.ViserServer, state: AppState, *, gui: Any = None) -> PickPanel:
    """One tab's pick result and exact-pixel fallback, in the current GUI container (`gui`: the tab's
    `client.gui`; default the server's). It starts from the workspace's latest pick."""
    gui = server.gui if gui is None else gui
    with state.lock:
        latest = state.pick
    panel = PickPanel(server, state, gui=gui, pick=latest)
    panel.result = add_markdown(gui, format_pick_markdown(latest))
    with gui.add_folder("Pick an exact pixel", expand_by_default=False):
        px0 = latest.pixel if latest is not None else _image_centre_xy(state)
        panel.x_px = gui.add_number("x (sample) [px]", round(float(px0[0]), 2), min=-0.5, max=100000.0, step=0.01)
        panel.y_px = gui.add_number("y (line) [px]", round(float(px0[1]), 2), min=-0.5, max=100000.0, step=0.01)
        go = gui.add_button("Designate pixel", hint="Designate the pixel typed above on the left image")
    with gui.add_folder("Designation options", expand_by_default=False):
        panel.lst_h = gui.add_number("Planned local solar time [h]", 0.0, min=0.0, max=24.0, step=0.25,
                                     hint="When VTT will run, for the rover-shadow advice; 0 = the image's time")
        panel.optical_depth = gui.add_number(
            "Sky optical depth (tau)", 0.0, min=0.0, max=6.0, step=0.01,
            hint="The sol's dust optical depth (Pancam tau), for the shadow advice: a dustier sky lights "
                 "shadows more; 0 = the product's own, or 0.5 when it gives none (MER labels do not)")
        panel.range_m = gui.add_number("Range, left image only [m]", 0.0, min=0.0, max=50.0, step=0.01,
                                       hint="Given range when there is no right image; 0 = where the ray meets "
                                            "the local ground plane")

    @go.on_click
    @guarded("Designation")
    def _(event: viser.GuiEvent) -> None:
        try:
            panel.designate((float(panel.x_px.value), float(panel.y_px.value)), event.client)
        except VttError:
            pass

    return panel


def _image_centre_xy(state: AppState) -> tuple[float, float]:
    """The centre pixel of the open left image (a 512 x 512 averaged Hazcam product's is (255.5, 255.5)),
    of a full MER frame without one."""
    with state.lock:
        left = state.left
    w, h = (1024, 1024) if left is None else (left.width_px, left.height_px)
    return (w - 1) / 2.0, (h - 1) / 2.0
