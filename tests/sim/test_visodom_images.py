"""Visual odometry from rendered images against the simulator's truth: the published accuracy on a
textured scene, and its own failures (featureless ground, a step too large) with their reasons."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tracker.dense_stereo import to_matching_scale
from tracker.frames import Pose
from tracker.sim.error_sources import ErrorSources
from tracker.sim.rig import SimRig, rover_error_options
from tracker.sim.rover import RoverOptions, RoverSim, SlipModel
from tracker.sim.visodom_images import ImageVisualOdometry, rigid_fit, straight_drive_errors


@pytest.fixture(scope="module")
def textured_rig(default_scene, default_renderer):
    return SimRig.build(default_scene, 0, renderer=default_renderer)


def test_rigid_fit_recovers_a_known_motion() -> None:
    rng = np.random.default_rng(1)
    p = rng.normal(size=(20, 3))
    T = Pose.from_ypr(0.1, -0.05, 0.02, (0.4, -0.1, 0.03))
    fit = rigid_fit(p, T.apply(p))
    assert np.allclose(fit.rotation, T.rotation, atol=1e-9)
    assert np.allclose(fit.translation_m, T.translation_m, atol=1e-9)


def test_vo_on_textured_ground_has_the_published_error(default_scene, textured_rig) -> None:
    # Maimone et al. 2007: VO measured motions to a few mm and 1-2 % of the distance (the VTT paper
    # sec. 2.10 takes "1-2 %"); here 0.5 m steps, the rig's flight-vs-true models and PMA pointing error
    steps = straight_drive_errors(default_scene, textured_rig, steps=3, step_m=0.5, seed=0)
    for s in steps:
        assert s["status"] == "ok", s["reason"]
        assert s["inliers"] >= 12
    errors = np.array([s["error_m"] for s in steps])
    frac = errors / np.array([s["step_m"] for s in steps])
    assert np.all(errors > 2e-4), errors  # images, not the truth: never exactly right
    assert np.all(frac < 0.04), frac  # each step within 4 % ...
    assert float(np.mean(frac)) < 0.025, frac  # ... and on average of the published 1-2 % order


def test_vo_corrects_the_slip_that_wheel_odometry_misses(default_scene, textured_rig) -> None:
    options = rover_error_options(ErrorSources(visual_odometry="images"), textured_rig)
    assert isinstance(options.visual_odometry, ImageVisualOdometry)
    rover = RoverSim.from_scene(default_scene, seed=0, estimator="visual", options=options)
    blind = RoverSim.from_scene(default_scene, seed=0)
    for _ in range(3):
        rover.drive_straight(0.5)
        blind.drive_straight(0.5)
    vo_err = np.linalg.norm(rover.T_site_rover_est.translation_m - rover.T_site_rover_true.translation_m)
    blind_err = np.linalg.norm(blind.T_site_rover_est.translation_m - blind.T_site_rover_true.translation_m)
    assert vo_err < blind_err


def test_vo_refuses_a_step_larger_than_mer_allowed(default_scene, textured_rig) -> None:
    vo = ImageVisualOdometry(textured_rig)
    rover = RoverSim.from_scene(default_scene, seed=1, estimator="visual", options=RoverOptions(visual_odometry=vo))
    rec = rover.drive_straight(1.0)
    assert rec.visual_odometry == "failed"
    assert "motion too large to track" in rec.visual_odometry_reason
    assert "0.75 m" in rec.visual_odometry_reason
    assert rec.to_dict()["visual_odometry_reason"] == rec.visual_odometry_reason
    # the wheel odometry is kept: the estimate is the commanded 1 m, blind to the slip
    assert np.linalg.norm(rec.estimated_delta.translation_m) == pytest.approx(1.0, abs=0.01)


def test_vo_on_featureless_ground_fails_for_too_few_features(tmp_path: Path) -> None:
    from tracker.sim.render import Renderer
    from tracker.sim.scene import load_scene

    path = tmp_path / "flat.yaml"
    path.write_text(yaml.safe_dump({
        "seed": 5, "target": {"position_m": [4.0, 0.0], "size_m": 0.1},
        "terrain": {"size_m": 12.0, "fine_margin_m": 1.0, "coarse_factor": 5, "roughness_rms_m": 0.0,
                    "slope_deg": 0.0},
        "rocks": {"count": 0, "far_count": 0}}))
    scene = load_scene(path)
    rig = SimRig.build(scene, 0, renderer=Renderer(scene, textured=False))
    rover = RoverSim.from_scene(scene, seed=0, estimator="visual",
                                options=RoverOptions(visual_odometry=ImageVisualOdometry(rig), slip=SlipModel.none()))
    rec = rover.drive_straight(0.4)
    assert rec.visual_odometry == "failed"
    assert "too few features" in rec.visual_odometry_reason, rec.visual_odometry_reason


def test_every_shipped_scene_reports_the_image_estimators_under_errors(capsys) -> None:
    # `vtt scene NAME --json`, through the simulator's own CLI registration
    from tracker.sim import cli
    from tracker.sim.scene import list_scenes

    for name in list_scenes():
        parser = argparse.ArgumentParser(prog="vtt")
        cli.register(parser.add_subparsers(dest="command"))
        args = parser.parse_args(["scene", name, "--json"])
        assert args.func(args) == 0
        errors = json.loads(capsys.readouterr().out)["errors"]
        assert errors["visual_odometry"] == "images" and errors["autonav_map"] == "stereo", name


def _copied(renderer):
    import copy

    return copy.copy(renderer)


def test_a_pair_developed_after_the_sun_moved_is_the_pair_of_its_take(default_scene, default_renderer) -> None:
    T = default_scene.settle(0.0, 0.0, 0.0)
    at_once = ImageVisualOdometry(SimRig.build(default_scene, 3, renderer=_copied(default_renderer))).capture(T)
    rig = SimRig.build(default_scene, 3, renderer=_copied(default_renderer))
    vo = ImageVisualOdometry(rig)
    shot = vo.take(T)
    lst = default_scene.sun.local_solar_time_h
    rig.renderer.set_local_solar_time((12.0 if lst is None else lst) + 1.5)
    rays_before = rig.renderer.rays_cast
    later = vo.develop(shot)
    assert rig.renderer.scene.sun is not shot.sun  # the renderer keeps the new light
    assert np.array_equal(later.left_u8, at_once.left_u8) and np.array_equal(later.right_u8, at_once.right_u8)
    assert np.array_equal(later.points_rover_m, at_once.points_rover_m)
    assert rig.renderer.rays_cast - rays_before == 2 * later.left_u8.size  # counted on the renderer
    # and the light mattered: the same draw in the renderer's new light is another image
    p = vo.params
    cam = rig.true_mast.cameras(shot.az_true_rad, shot.el_true_rad)[0].downsampled(p.downsample)
    now = rig.renderer.render_camera(T, cam, shot.az_true_rad, shot.el_true_rad, image_index=shot.image_index,
                                     eye=0, ifov_rad=p.downsample / rig.true_mast.focal_px)
    assert not np.array_equal(to_matching_scale(now), later.left_u8)


def test_vo_renders_no_pair_for_a_step_it_refuses(default_scene, default_renderer) -> None:
    rig = SimRig.build(default_scene, 1, renderer=_copied(default_renderer))
    vo = ImageVisualOdometry(rig)
    rover = RoverSim.from_scene(default_scene, seed=1, estimator="visual", options=RoverOptions(visual_odometry=vo))
    before = rig.renderer.rays_cast
    rec = rover.drive_straight(1.0)
    assert "motion too large to track" in rec.visual_odometry_reason
    assert rig.renderer.rays_cast == before
