"""Autonav's map from the stereo of rendered wedge pairs against the simulator's truth: a rock is a hazard
where it truly is, flat ground is mapped to centimetres, and cells stereo never saw stay unknown."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tracker.sim.autonav import HAZARD_OBSTACLE, HAZARD_UNKNOWN
from tracker.sim.autonav_stereo import StereoHeightMapper, stereo_autonav_params
from tracker.sim.error_sources import ErrorSources
from tracker.sim.rig import SimRig, rover_error_kwargs
from tracker.sim.rover import RoverSim
from tracker.sim.scene import load_scene
from tracker.sim.worldlike import ground_z_m

ROCK_UV_M = (2.5, 0.3)
SCENES = Path(__file__).resolve().parents[2] / "tracker" / "sim" / "scenes"


@pytest.fixture(scope="module")
def rock_world(tmp_path_factory: pytest.TempPathFactory):
    """A 40 cm wide, 25 cm high rock 2.5 m ahead on otherwise rock-free ground, with the shipped
    default scene's realistic error sources (flight models differ from the true cameras)."""
    errors = yaml.safe_load((SCENES / "default.yaml").read_text())["errors"]
    data = {"seed": 5, "target": {"position_m": list(ROCK_UV_M), "size_m": 0.4, "height_m": 0.25,
                                  "clearance_m": 1.5},
            "terrain": {"size_m": 14.0, "fine_margin_m": 1.0, "coarse_factor": 5},
            "rocks": {"count": 0, "far_count": 0}, "errors": errors}
    path: Path = tmp_path_factory.mktemp("rock") / "rock.yaml"
    path.write_text(yaml.safe_dump(data))
    scene = load_scene(path)
    rig = SimRig.build(scene, 0)
    rover = RoverSim.from_scene(scene, seed=0)
    params = stereo_autonav_params(None)
    hmap = StereoHeightMapper(rig).build(rover.T_site_rover_true, rover.T_site_rover_est, params, reach_m=2.0)
    return scene, rig, rover, hmap


def _truth_z(scene, rover, hmap) -> np.ndarray:
    uu, vv = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    T = rover.T_site_rover_true
    c, s = np.cos(T.yaw_rad), np.sin(T.yaw_rad)
    x = T.translation_m[0] + c * uu - s * vv
    y = T.translation_m[1] + s * uu + c * vv
    return ground_z_m(scene.terrain, rover.rock_field, x, y)


def test_the_rock_is_a_hazard_where_it_truly_is(rock_world) -> None:
    scene, _, rover, hmap = rock_world
    uu, vv = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    obstacle = hmap.hazard == HAZARD_OBSTACLE
    assert obstacle.sum() >= 3
    true_uv = rover.T_site_rover_true.inverse().apply(scene.target.p_site_m)[:2]
    centre = np.array([uu[obstacle].mean(), vv[obstacle].mean()])
    assert np.linalg.norm(centre - true_uv) < 0.08  # within a few cm (the cells are 10 cm)
    # every obstacle cell lies on the rock (no spurious hazards elsewhere on the flat ground)
    assert np.all(np.hypot(uu[obstacle] - true_uv[0], vv[obstacle] - true_uv[1]) < 0.3)


def test_flat_ground_is_mapped_to_centimetres_from_stereo(rock_world) -> None:
    scene, _, rover, hmap = rock_world
    truth = _truth_z(scene, rover, hmap)
    uu, vv = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    known = np.isfinite(hmap.z_m)
    off_rock = known & (np.hypot(uu - ROCK_UV_M[0], vv - ROCK_UV_M[1]) > 0.5)
    err = (hmap.z_m - truth)[off_rock]
    print(f"\nflat ground from the wedges' stereo: {off_rock.sum()} cells, median {100 * np.median(err):+.2f} cm "
          f"(site +Z down), RMS {100 * np.sqrt(np.mean(err ** 2)):.2f} cm")
    assert off_rock.sum() > 500
    assert np.percentile(np.abs(err), 95) < 0.05  # a few cm
    # no bias to speak of: measured -0.47 cm with the 5-path SGBM these wedges use, -1.79 cm with the
    # 8 paths full frames use (DenseStereoParams.eight_paths)
    assert abs(np.median(err)) < 0.01
    assert np.sqrt(np.mean(err ** 2)) > 0.002  # from images: never the truth itself
    # stereo's error grows with range (R^2 / (f B)); the old truth + 1 cm noise had none of that
    rng = np.hypot(uu, vv)[off_rock]
    assert np.std(err[rng > 4.0]) > np.std(err[rng < 2.5])


def test_cells_stereo_never_saw_are_unknown(rock_world) -> None:
    _, _, _, hmap = rock_world
    uu, _ = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    assert np.all(hmap.hazard[uu < -0.5] == HAZARD_UNKNOWN)  # behind the rover: never imaged
    assert np.all(np.isnan(hmap.z_m[hmap.hazard == HAZARD_UNKNOWN]))


def test_the_rover_steers_around_the_rock_on_its_stereo_map(rock_world) -> None:
    scene, rig, _, _ = rock_world
    kwargs = rover_error_kwargs(ErrorSources(autonav_map="stereo"), rig)
    rover = RoverSim.from_scene(scene, seed=0, **kwargs)
    goal = rover.T_site_rover_true.apply(np.array([5.0, 0.3, 0.0]))[:2]  # through the rock
    choice = rover.choose_arc(goal, 0.5)
    assert choice.safe
    assert choice.radius_m is not None and not np.isinf(choice.radius_m)  # not straight into it
    unsafe = [e for e in choice.evaluations if not e.safe]
    assert any(np.isinf(e.radius_m) and e.reason == "obstacle" for e in unsafe)
