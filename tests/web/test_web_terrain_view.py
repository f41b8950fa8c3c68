"""The 3D view's terrain (web/terrain_view.py): the simulator's albedo on built-in scenes, the open
stereo products' textured mesh."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from web.scene_view import terrain_grid
from web.terrain_view import SOIL_TINT, albedo_texture, products_terrain, textured_scene_terrain


@pytest.fixture(scope="module")
def scene():
    from tracker.sim.scene import load_scene

    return load_scene("default")


def test_albedo_texture_is_the_soil_pattern_in_soil_colours(scene):
    img = albedo_texture(scene, 256)
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    grey = img[..., 0].astype(float)
    assert grey.std() > 5.0  # a pattern, not a flat colour
    assert 90 < grey.mean() < 170  # the mean albedo sits at mid grey
    ratio = img[..., 1].mean() / img[..., 0].mean()
    assert abs(ratio - SOIL_TINT[1]) < 0.02
    np.testing.assert_array_equal(img, albedo_texture(scene, 256))  # deterministic (the scene's seed)


def test_terrain_uv_maps_site_north_east_onto_the_texture(scene):
    v, f = terrain_grid(scene, cell_m=2.0)
    mesh = textured_scene_terrain(scene, v, f, size_px=64)
    uv = np.asarray(mesh.visual.uv)
    assert uv.min() >= -1e-9 and uv.max() <= 1 + 1e-9
    x0, x1, y0, y1 = scene.terrain.extent_m
    south_west = int(np.argmin((v[:, 0] - x0) ** 2 + (v[:, 1] - y0) ** 2))
    np.testing.assert_allclose(uv[south_west], [0.0, 1.0], atol=1e-6)  # first row and column of the image
    assert len(mesh.faces) == len(f)


@pytest.mark.slow
def test_products_terrain_is_the_pair_surface_in_the_site_frame(tmp_path: Path, scene):
    from ground.scene_products import scene_initial_pair

    left, right = scene_initial_pair("default", tmp_path)
    mesh = products_terrain(left, right)
    v = np.asarray(mesh.vertices)
    assert len(v) > 20000 and np.asarray(mesh.visual.uv).shape == (len(v), 2)
    # the vertices lie on the scene's terrain (rocks stand above it: compare medians)
    ground = scene.terrain.surface_z_m(v[:, 0], v[:, 1])
    near = np.hypot(v[:, 0] - left.T_site_rover.translation_m[0], v[:, 1] - left.T_site_rover.translation_m[1]) < 12
    assert np.median(np.abs(v[near, 2] - ground[near])) < 0.03


def test_a_click_on_the_terrain_gives_the_left_pixel_of_the_point_hit(scene):
    from tracker.mast import NavcamMast
    from web.terrain_view import terrain_click_pixel

    v, f = terrain_grid(scene, cell_m=0.5)
    mesh = textured_scene_terrain(scene, v, f, size_px=32)
    T = scene.rover_start
    left, _ = NavcamMast().cameras(0.0, -0.35)
    x, y = 8.0, 0.5  # a terrain point ahead of the rover, as the view's grid has it
    k = int(np.argmin((v[:, 0] - x) ** 2 + (v[:, 1] - y) ** 2))
    p_site = v[k].astype(float)
    eye = np.array([-3.0, 6.0, -8.0])  # the 3D view's camera, up and to the side
    pixel = terrain_click_pixel(mesh, eye, p_site - eye, left, T)
    assert pixel is not None
    want, _ = left.project(T.inverse().apply(p_site)[None, :])
    np.testing.assert_allclose(pixel, want[0], atol=0.5)
    # the sky, and a point off the left image, give nothing
    assert terrain_click_pixel(mesh, eye, np.array([0.0, 0.0, -1.0]), left, T) is None
    behind = v[int(np.argmin((v[:, 0] + 8.0) ** 2 + v[:, 1] ** 2))].astype(float)
    assert terrain_click_pixel(mesh, eye, behind - eye, left, T) is None


@pytest.mark.slow
def test_a_perseverance_pairs_terrain_is_drawn_in_its_rover_frame(tmp_path: Path) -> None:
    """The record gives no attitude: the 3D view's world is the left product's rover frame
    (`web.geometry.view_pose`), the mesh lies on the simulated truth there, and the pick is drawn at its
    rover-frame point (`target_in_view`)."""
    from ground.cli import read_product
    from ground.designate import designate_pixel
    from tests.cli_run import vtt_json
    from web.geometry import target_in_view, view_pose

    r = vtt_json(["render", "default", "--rover", "m2020", "--seed", "0", "--out", str(tmp_path)])
    left, right = read_product(r["left"]), read_product(r["right"])
    T = view_pose(left.T_site_rover)
    np.testing.assert_allclose(T.rotation, np.eye(3))
    np.testing.assert_allclose(T.translation_m, np.zeros(3))
    mesh = products_terrain(left, right)
    v = np.asarray(mesh.vertices)
    truth = np.load(r["xyz_truth"]).astype(float)
    t = truth[np.any(truth != 0.0, axis=-1)]
    assert len(v) > 5000 and abs(np.median(v[:, 2]) - np.median(t[:, 2])) < 0.05  # the ground, rover frame
    d = designate_pixel(left, right, (640.0, 800.0), advise=False).to_dict()
    p, cov = target_in_view(d)
    np.testing.assert_allclose(p, d["p_rover_m"])
    assert cov.shape == (3, 3) and np.all(np.isfinite(cov))
    assert np.linalg.norm(p - truth[800, 640]) < 0.05
    # the command forms a Perseverance pick can take: ROVER only (no site frame, not a MER Navcam pixel)
    from web.plan_geometry import designation_args

    assert designation_args(d, "ROVER")[0] == "VTT_DESIGNATE_ROVER"
    with pytest.raises(ValueError, match=r"VTT_DESIGNATE_IMAGE \(a Perseverance image.*; use ROVER$"):
        designation_args(d, "IMAGE")
    with pytest.raises(ValueError, match=r"no site-frame target .*; use ROVER$"):
        designation_args(d, "SITE")


def test_a_site_frame_designation_command_is_refused_without_a_site_target() -> None:
    from web.plan_geometry import designation_args

    d = {"p_rover_m": [2.0, 0.3, 0.4], "p_site_m": None, "site_frame_unavailable": "x.json: no rover attitude",
         "pixel": [640.0, 800.0], "range_m": 2.7, "pma_az_deg": None, "pma_el_deg": None}
    with pytest.raises(ValueError, match="no site-frame target .*no rover attitude.*; use ROVER$"):
        designation_args(d, "SITE")
    with pytest.raises(ValueError, match="no PMA azimuth/elevation in its label; use ROVER$"):
        designation_args(d, "IMAGE")
    assert designation_args(d | {"pma_az_deg": 10.0, "pma_el_deg": -30.0}, "IMAGE")[0] == "VTT_DESIGNATE_IMAGE"
    assert designation_args(d, "ROVER")[0] == "VTT_DESIGNATE_ROVER"


@pytest.mark.slow
def test_the_3d_view_of_open_products_centres_on_their_rover_not_the_scenes(tmp_path: Path, server: Any) -> None:
    """With a Perseverance pair open (its terrain drawn in its rover frame) and the built-in scene loaded for
    dry-runs, the plan's target and the 3D camera are placed from the products' rover, not the scene's."""
    from tests.cli_run import vtt_json
    from web.backend import designate, load_scene, read_product_file
    from web.scene_view import SceneView
    from web.state import AppState, Pick
    from web.workspace import Workspace

    r = vtt_json(["render", "default", "--rover", "m2020", "--seed", "0", "--out", str(tmp_path / "pair")])
    state = AppState(Workspace(tmp_path / "ws"))
    state.scene = load_scene("default")
    state.left, state.right = read_product_file(r["left"], "left"), read_product_file(r["right"], "right")
    view = SceneView(server, state)
    view.draw_world()
    assert view._products_shown and view._rover_pose is not None
    np.testing.assert_allclose(view._rover_pose.translation_m, np.zeros(3))  # the products' rover frame
    d = designate(state.left, state.right, (640.0, 800.0))
    state.pick = Pick(pixel=(640.0, 800.0), product=state.left.name, designation=d)
    rover, target = view.view_anchor()
    np.testing.assert_allclose(rover, np.zeros(3))
    assert target is not None
    np.testing.assert_allclose(target, d["p_rover_m"])
