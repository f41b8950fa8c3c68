"""Autonav's map from the stereo of rendered wedge pairs against the simulator's truth: a rock is a hazard
where it truly is, flat ground is mapped to centimetres, and cells stereo never saw stay unknown."""

from __future__ import annotations

import numpy as np
import pytest

from tests.sim.rock_world import build_rock_world, flat_ground_errors
from tracker.sim.autonav import HAZARD_OBSTACLE, HAZARD_UNKNOWN
from tracker.sim.error_sources import ErrorSources
from tracker.sim.rig import rover_error_options
from tracker.sim.rover import RoverSim


@pytest.fixture(scope="module")
def rock_world(tmp_path_factory: pytest.TempPathFactory):
    """A 40 cm wide, 25 cm high rock 2.5 m ahead on otherwise rock-free ground, with the shipped
    default scene's realistic error sources (flight models differ from the true cameras)."""
    return build_rock_world(tmp_path_factory.mktemp("rock"))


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
    err, rng = flat_ground_errors(scene, rover, hmap)
    print(f"\nflat ground from the wedges' stereo: {len(err)} cells, median {100 * np.median(err):+.2f} cm "
          f"(site +Z down), RMS {100 * np.sqrt(np.mean(err ** 2)):.2f} cm")
    assert len(err) > 500
    assert np.percentile(np.abs(err), 95) < 0.05  # a few cm
    # no bias to speak of: measured -0.47 cm with the 5-path SGBM these wedges use, -1.79 cm with the
    # 8 paths full frames use (python tests/sim/bench_autonav_sgbm_modes.py)
    assert abs(np.median(err)) < 0.01
    assert np.sqrt(np.mean(err ** 2)) > 0.002  # from images: never the truth itself
    # stereo's error grows with range (R^2 / (f B)); a map of the truth + 1 cm noise has none of that
    assert np.std(err[rng > 4.0]) > np.std(err[rng < 2.5])


def test_cells_stereo_never_saw_are_unknown(rock_world) -> None:
    _, _, _, hmap = rock_world
    uu, _ = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    assert np.all(hmap.hazard[uu < -0.5] == HAZARD_UNKNOWN)  # behind the rover: never imaged
    assert np.all(np.isnan(hmap.z_m[hmap.hazard == HAZARD_UNKNOWN]))


def test_the_rover_steers_around_the_rock_on_its_stereo_map(rock_world) -> None:
    scene, rig, _, _ = rock_world
    options = rover_error_options(ErrorSources(autonav_map="stereo"), rig)
    rover = RoverSim.from_scene(scene, seed=0, options=options)
    goal = rover.T_site_rover_true.apply(np.array([5.0, 0.3, 0.0]))[:2]  # through the rock
    choice = rover.choose_arc(goal, 0.5)
    assert choice.safe
    assert choice.radius_m is not None and not np.isinf(choice.radius_m)  # not straight into it
    unsafe = [e for e in choice.evaluations if not e.safe]
    assert any(np.isinf(e.radius_m) and e.reason == "obstacle" for e in unsafe)
