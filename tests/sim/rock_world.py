"""The rock world of the Autonav stereo-map tests: a 40 cm wide, 25 cm high rock 2.5 m ahead on otherwise
rock-free ground, with the shipped default scene's realistic error sources, and its map's flat-ground
height errors against the truth. Shared by `test_autonav_stereo.py` and `bench_autonav_sgbm_modes.py`."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tracker.sim.autonav_stereo import StereoHeightMapper, StereoMapParams, stereo_autonav_params
from tracker.sim.rig import SimRig
from tracker.sim.rover import RoverSim
from tracker.sim.scene import load_scene
from tracker.sim.worldlike import ground_z_m

ROCK_UV_M = (2.5, 0.3)
SCENES = Path(__file__).resolve().parents[2] / "tracker" / "sim" / "scenes"


def build_rock_world(tmp_dir: Path, *, eight_paths: bool | None = None) -> tuple[Any, Any, Any, Any]:
    """(scene, rig, rover, height map) of the rock world; eight_paths overrides the map's SGBM mode."""
    errors = yaml.safe_load((SCENES / "default.yaml").read_text())["errors"]
    data = {"seed": 5, "target": {"position_m": list(ROCK_UV_M), "size_m": 0.4, "height_m": 0.25,
                                  "clearance_m": 1.5},
            "terrain": {"size_m": 14.0, "fine_margin_m": 1.0, "coarse_factor": 5},
            "rocks": {"count": 0, "far_count": 0}, "errors": errors}
    path = Path(tmp_dir) / "rock.yaml"
    path.write_text(yaml.safe_dump(data))
    scene = load_scene(path)
    rig = SimRig.build(scene, 0)
    rover = RoverSim.from_scene(scene, seed=0)
    params = stereo_autonav_params(None)
    mapper = StereoHeightMapper(rig)
    if eight_paths is not None:
        p = StereoMapParams()
        mapper = StereoHeightMapper(rig, params=dataclasses.replace(
            p, stereo=dataclasses.replace(p.stereo, eight_paths=eight_paths)))
    hmap = mapper.build(rover.T_site_rover_true, rover.T_site_rover_est, params, reach_m=2.0)
    return scene, rig, rover, hmap


def truth_z(scene: Any, rover: Any, hmap: Any) -> np.ndarray:
    """The true ground height (site z, +Z down) under each cell of the map."""
    uu, vv = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    T = rover.T_site_rover_true
    c, s = np.cos(T.yaw_rad), np.sin(T.yaw_rad)
    x = T.translation_m[0] + c * uu - s * vv
    y = T.translation_m[1] + s * uu + c * vv
    return ground_z_m(scene.terrain, rover.rock_field, x, y)


def flat_ground_errors(scene: Any, rover: Any, hmap: Any) -> tuple[np.ndarray, np.ndarray]:
    """(height errors map - truth (m, site +Z down), their cells' range from the rover (m)) over the
    mapped cells more than 0.5 m from the rock."""
    uu, vv = np.meshgrid(hmap.u_m, hmap.v_m, indexing="ij")
    known = np.isfinite(hmap.z_m)
    off_rock = known & (np.hypot(uu - ROCK_UV_M[0], vv - ROCK_UV_M[1]) > 0.5)
    return (hmap.z_m - truth_z(scene, rover, hmap))[off_rock], np.hypot(uu, vv)[off_rock]
