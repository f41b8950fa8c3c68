"""The issue's Perseverance front Hazcam stereo numbers: `vtt render --rover m2020 --camera front-hazcam`
writes the downlinked pair (scene's error sources on) and its truth, `vtt terrain` the XYZ RDR and mesh in
the ROVER frame (the record gives no rover attitude); scored within 4 m of the true left camera, the
rover's own body left out, pooled over rovers (seeds) 0-3."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import vtt_json
from tests.ground.terrain_accuracy import PooledAccuracy

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2, 3)
NEAR_M = 4.0
#: the simulator's (MER) rover body in the rover frame, left out as tests/ground/test_terrain_hazcam.py does
_BODY_X_M, _BODY_Y_M, _BODY_Z_M = 0.75, 0.70, 0.25


def _pooled(runs: list[tuple[dict, dict]]) -> tuple[np.ndarray, float]:
    """Relative XYZ errors of every run's ground pixels within NEAR_M, pooled, and the coverage; each printed."""
    from ground.terrain_products import read_terrain_product
    from tracker.camera import CameraModel

    acc = PooledAccuracy()
    for seed, (rendered, terrain) in zip(SEEDS, runs, strict=True):
        truth = json.loads(Path(rendered["truth"]).read_text())
        cam_true = CameraModel.from_dict(truth["true_camera"]["left"])
        assert cam_true.model_type == "CAHVORE" and truth["true_camera"]["left"] != truth["flight_camera"]["left"]
        t = np.load(rendered["xyz_truth"]).astype(np.float64)
        body = (t[..., 0] < _BODY_X_M) & (np.abs(t[..., 1]) < _BODY_Y_M) & (t[..., 2] < _BODY_Z_M)
        near = np.any(t != 0.0, axis=-1) & (np.linalg.norm(t - cam_true.C, axis=-1) < NEAR_M) & ~body
        stereo = read_terrain_product(terrain["xyz"])
        acc.add(seed, stereo.xyz_m("rover"), stereo.valid, t, near, cam_true.C, "ground pixels")
    return acc.pooled(SEEDS)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[dict, dict]]:
    out = []
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"m2020_fhaz_{seed}")
        rendered = vtt_json(["render", "default", "--rover", "m2020", "--camera", "front-hazcam", "--seed",
                              str(seed), "--out", str(d / "render")])
        terrain = vtt_json(["terrain", "--left", rendered["left"], "--right", rendered["right"],
                             "--out", str(d / "terrain")])
        out.append((rendered, terrain))
    return out


def test_hazcam_stereo_within_4m_against_the_true_xyz(runs: list[tuple[dict, dict]]) -> None:
    assert runs[0][1]["frame"] == "ROVER_FRAME" and Path(runs[0][1]["mesh"]).is_file()
    pool, _ = _pooled(runs)
    assert np.median(pool) <= 0.01
    assert np.percentile(pool, 90) <= 0.03


def test_hazcam_stereo_covers_80_percent_of_the_ground_within_4m(runs: list[tuple[dict, dict]]) -> None:
    """The coverage MER's front Hazcam test asks (tests/ground/test_terrain_hazcam.py)."""
    _, coverage = _pooled(runs)
    assert coverage >= 0.80
