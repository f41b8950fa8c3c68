"""The issue's Perseverance Navcam stereo numbers: `vtt render --rover m2020` writes the downlinked Navcam
pair (scene's error sources on) and its truth, `vtt terrain` the XYZ RDR and mesh, in the ROVER frame (the
raw-image record gives no rover attitude); scored within 15 m of the left camera, pooled over rovers
(seeds) 0-3."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import vtt_json
from tests.ground.terrain_accuracy import PooledAccuracy

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2, 3)
NEAR_M = 15.0


@pytest.fixture(scope="module")
def m2020_runs(tmp_path_factory) -> list[tuple[dict, dict]]:
    runs = []
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"m2020_{seed}")
        rendered = vtt_json(["render", "default", "--rover", "m2020", "--seed", str(seed),
                              "--out", str(d / "render")])
        terrain = vtt_json(["terrain", "--left", rendered["left"], "--right", rendered["right"],
                             "--out", str(d / "terrain")])
        runs.append((rendered, terrain))
    return runs


def test_terrain_of_the_pair_is_in_the_rover_frame(m2020_runs: list[tuple[dict, dict]]):
    from ground.terrain_products import read_terrain_product
    from tracker.errors import FrameError

    rendered, terrain = m2020_runs[0]
    assert terrain["frame"] == "ROVER_FRAME" and terrain["rover"] == "M2020"
    assert Path(terrain["mesh"]).is_file() and terrain["faces"] > 10000
    xyz = read_terrain_product(terrain["xyz"])
    assert xyz.frame == "rover"
    with pytest.raises(FrameError, match="no rover attitude|ROVER_COORDINATE_SYSTEM"):
        xyz.xyz_m("site")


def test_navcam_stereo_within_15m_against_the_true_xyz(m2020_runs: list[tuple[dict, dict]]):
    """Relative XYZ error (|p - p_true| / range) and coverage of the true surface within 15 m of the true
    left camera, rover frame, each rover's and pooled (printed)."""
    from ground.terrain_products import read_terrain_product
    from tracker.camera import CameraModel

    acc = PooledAccuracy()
    for seed, (rendered, terrain) in zip(SEEDS, m2020_runs, strict=True):
        truth = json.loads(Path(rendered["truth"]).read_text())
        cam_true = CameraModel.from_dict(truth["true_camera"]["left"])
        assert truth["true_camera"]["left"] != truth["flight_camera"]["left"]
        t_rover = np.load(rendered["xyz_truth"]).astype(np.float64)
        truth_valid = np.any(t_rover != 0.0, axis=-1)
        stereo = read_terrain_product(terrain["xyz"])
        rng = np.linalg.norm(t_rover - cam_true.C, axis=-1)
        near = truth_valid & (rng < NEAR_M)
        acc.add(seed, stereo.xyz_m("rover"), stereo.valid, t_rover, near, cam_true.C, f"pixels within {NEAR_M:g} m")
    pool, coverage = acc.pooled(SEEDS)
    assert np.median(pool) <= 0.01
    assert np.percentile(pool, 90) <= 0.03
    assert coverage >= 0.80
