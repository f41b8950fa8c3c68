"""A Perseverance raw-image release (1288 x 968, not square) on the image board of a real (browser-less)
viser server: its plane keeps the image's aspect, the image view fits that board, clicks map to its pixels,
and a pick that needs the site frame is refused with the record's missing attitude, not guessed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import viser

from tracker.errors import VttError
from web import backend, layout
from web.click import pixel_to_world, ray_to_pixel
from web.images_panel import populate_images_panel
from web.state import AppState
from web.workspace import Workspace

NLF = "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01"
#: a wide canvas (a maximised window on a wide screen), where the board's height limits its size
CANVAS_PX = (1920, 700)


@pytest.fixture()
def board(server: viser.ViserServer, tmp_path: Path, realworld_data_dir: Path):  # type: ignore[no-untyped-def]
    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    picks: list[tuple[float, float]] = []
    panel = populate_images_panel(server, state, lambda px, client: picks.append(px), lambda: (np.zeros(3), None))
    left = backend.read_product_file(realworld_data_dir / f"{NLF}.png", "left")
    with state.lock:
        state.left, state.right = left, None
    panel.refresh_images()
    return panel, left


def test_the_plane_keeps_the_images_aspect(board) -> None:  # type: ignore[no-untyped-def]
    panel, left = board
    placement = panel.placements["left"]
    assert (left.width_px, left.height_px) == (1288, 968)
    assert placement.render_height_m / placement.render_width_m == pytest.approx(968 / 1288)
    assert panel.board_aspect_hw() == pytest.approx(968 / 1288)


def test_the_image_view_fits_the_non_square_board(board) -> None:  # type: ignore[no-untyped-def]
    panel, _ = board
    placement = panel.placements["left"]
    w, h = CANVAS_PX
    fitted = layout.image_view(w / h, image_aspect_hw=panel.board_aspect_hw())
    square = layout.image_view(w / h)
    corners = pixel_to_world(placement, [(-0.5, -0.5), (1287.5, 967.5)])
    for view in (fitted, square):
        uv = layout.project_to_screen(view, corners, w, h)
        assert np.all((uv >= 0) & (uv <= (w, h)))
    # the board fitted to its real height fills more of the canvas than one sized for square images, which
    # left a quarter of the canvas height empty
    span = [float(np.ptp(layout.project_to_screen(v, corners, w, h)[:, 1])) for v in (fitted, square)]
    assert span[0] > 1.2 * span[1]


def test_a_click_on_the_plane_lands_on_its_pixel(board) -> None:  # type: ignore[no-untyped-def]
    panel, _ = board
    placement = panel.placements["left"]
    view = layout.image_view(16 / 9, image_aspect_hw=panel.board_aspect_hw())
    for px in [(0.0, 0.0), (1287.0, 967.0), (1000.25, 100.5), (10.0, 960.0)]:
        target = pixel_to_world(placement, [px])[0]
        got = ray_to_pixel(placement, view.position_m, target - view.position_m)
        assert got == pytest.approx(px, abs=1e-6)


def test_a_ground_plane_pick_is_refused_by_the_unknown_rover_height(board) -> None:  # type: ignore[no-untyped-def]
    _, left = board
    with pytest.raises(VttError, match=r"not for a Perseverance product; give a range \(.*Range, left image only.*\) or the right image"):
        backend.designate_range(left, None, (644.0, 700.0))


def test_a_perseverance_pair_leaves_the_dry_runs_on_the_simulated_scene(tmp_path: Path,
                                                                        realworld_data_dir: Path) -> None:
    """A products world is built in the site frame: the records give no rover attitude, so no products
    scene is written for them and the note says why the dry-runs fly the simulated scene."""
    from web.app import load_images

    state = AppState(Workspace(tmp_path / "ws"))
    nrf = "NRF_0731_0731848568_991ECM_N0361610NCAM12731_04_195J01"
    note = load_images(state, realworld_data_dir / f"{NLF}.png", realworld_data_dir / f"{nrf}.png")
    assert state.products_scene is None
    assert "dry-runs use the simulated scene 'default' (their records give no rover attitude)" in note
