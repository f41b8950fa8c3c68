"""The image board beside the docked control panel in Debian's Chromium, at 1280x800 and 1920x1080: the
panel does not cover the board, both images show their pixels, and both titles are inside the canvas.

The board's place on screen comes from web.layout (image_view, project_to_screen) for the canvas the DOM
reports; the screenshot (kept under the test's tmp_path) must show the images and titles right there.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.web.browser_harness import chromium_context, require_chromium, serving

pytestmark = pytest.mark.browser
sync_api = require_chromium()

#: how long the page may take to settle (the dock insets the canvas, the server refits the board)
SETTLE_TIMEOUT_S = 60.0
#: gray levels: the page background is white; the Navcam images are darker (sky ~200, terrain lower);
#: title letters are black
BACKGROUND_MIN = 245.0
IMAGE_MEAN_MAX = 235.0
IMAGE_STD_MIN = 10.0
TEXT_DARK_MAX = 110
TEXT_MIN_DARK_PX = 40


@pytest.fixture(scope="module")
def url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """`vtt serve` as a subprocess on a fresh workspace (it shows the default scene's stereo pair)."""
    with serving(tmp_path_factory.mktemp("ws")) as srv:
        yield srv.url


def _box(b: dict[str, float] | None) -> tuple[float, float, float, float]:
    assert b is not None
    return b["x"], b["y"], b["x"] + b["width"], b["y"] + b["height"]


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _expected_boxes(canvas: tuple[float, float, float, float]) -> dict[str, tuple[float, float, float, float]]:
    """Page-pixel boxes of each image and its title band, from the layout the server uses for this canvas."""
    from web import layout
    from web.click import pixel_to_world

    x0, y0, x1, y1 = canvas
    w, h = int(round(x1 - x0)), int(round(y1 - y0))
    view = layout.image_view(w / h)
    out = {}
    for eye in ("left", "right"):
        p = layout.image_placement(eye, 1024, 1024)
        uv = layout.project_to_screen(view, pixel_to_world(p, [(-0.5, -0.5), (1023.5, 1023.5)]), w, h)
        u0, v0, u1, v1 = x0 + uv[0, 0], y0 + uv[0, 1], x0 + uv[1, 0], y0 + uv[1, 1]
        out[eye] = (u0, v0, u1, v1)
        px_per_m = (u1 - u0) / p.render_width_m
        title_bottom = v0 - px_per_m * layout.TITLE_GAP_M
        title_top = title_bottom - px_per_m * layout.TITLE_LINE_FACTOR * layout.TITLE_FONT_HEIGHT_M
        out[f"{eye}_title"] = (u0, title_top, u1, title_bottom)
    return out


def _problems(gray: np.ndarray, canvas: tuple[float, float, float, float], panel: tuple[float, float, float, float],
              boxes: dict[str, tuple[float, float, float, float]]) -> list[str]:
    """What is wrong with the board in this screenshot (empty when it is right)."""
    bad = []
    cx0, cy0, cx1, cy1 = canvas
    for name, b in boxes.items():
        if _overlap(b, panel):
            bad.append(f"{name} {np.round(b)} is under the panel {np.round(panel)}")
        if not (cx0 <= b[0] and b[2] <= cx1 and cy0 <= b[1] and b[3] <= cy1):
            bad.append(f"{name} {np.round(b)} is not inside the canvas {np.round(canvas)}")
    if bad:
        return bad

    def crop(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        return gray[int(round(y0)):int(round(y1)), int(round(x0)):int(round(x1))]

    for eye in ("left", "right"):
        u0, v0, u1, v1 = boxes[eye]
        inset = 0.03 * (u1 - u0)
        inner = crop(u0 + inset, v0 + inset, u1 - inset, v1 - inset)
        if not (inner.size and inner.mean() < IMAGE_MEAN_MAX and inner.std() > IMAGE_STD_MIN):
            bad.append(f"{eye} image area {np.round(boxes[eye])} shows no image (mean {inner.mean():.0f}, "
                       f"std {inner.std():.1f})")
        # just outside the image's outer edge the page is plain background: the image is where expected
        outside = crop(u0 - 12, v0, u0 - 3, v1) if eye == "left" else crop(u1 + 3, v0, u1 + 12, v1)
        if not (outside.size and outside.mean() > BACKGROUND_MIN):
            bad.append(f"beside the {eye} image's outer edge is not background (mean {outside.mean():.0f})")
        t0, t1, t2, t3 = boxes[f"{eye}_title"]
        pad = 0.5 * (t3 - t1)
        band = crop(t0, t1 - pad, t2, t3 + 2)
        dark = int((band < TEXT_DARK_MAX).sum())
        if dark < TEXT_MIN_DARK_PX:
            bad.append(f"{eye} title row y {t1:.0f}..{t3:.0f} shows no text ({dark} dark px)")
    return bad


@pytest.mark.parametrize(("width", "height"), [(1280, 800), pytest.param(1920, 1080, marks=pytest.mark.slow)])
def test_board_fits_beside_the_docked_panel(url: str, tmp_path: Path, width: int, height: int) -> None:
    shot = tmp_path / f"board_{width}x{height}.png"
    with chromium_context(sync_api, viewport={"width": width, "height": height}) as ctx:
        pg = ctx.new_page()
        pg.goto(url)
        pg.wait_for_selector("canvas")
        panel_loc = pg.locator("[data-dock-region]", has_text="VTT ground tool").first
        panel_loc.wait_for()
        problems = ["not looked at yet"]
        deadline = time.monotonic() + SETTLE_TIMEOUT_S
        while problems and time.monotonic() < deadline:
            time.sleep(2.0)
            # the software-WebGL warning sits over the top-left corner of the canvas: not ours
            for close in pg.locator(".mantine-Notification-closeButton").all():
                close.click(no_wait_after=True)
            boxes = [c.bounding_box() for c in pg.query_selector_all("canvas")]
            canvas = _box(max((b for b in boxes if b), key=lambda b: b["width"] * b["height"]))
            panel = _box(panel_loc.bounding_box())
            expected = _expected_boxes(canvas)
            pg.screenshot(path=str(shot))
            gray = cv2.imread(str(shot), cv2.IMREAD_GRAYSCALE).astype(float)
            problems = _problems(gray, canvas, panel, expected)
    assert not problems, f"{width}x{height}: " + "; ".join(problems) + f" (screenshot {shot})"
    assert panel[0] >= canvas[2] - 1.0, f"the docked panel {panel} does not inset the canvas {canvas} ({shot})"
