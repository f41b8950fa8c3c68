"""The issue's Curiosity stereo numbers: `vtt render --rover msl` writes the downlinked Navcam or front
Hazcam pair (scene's error sources on) as MSL PDS3 EDRs with the true XYZ beside it, `vtt terrain` the XYZ
RDR and mesh; scored within 15 m (Navcams) or 4 m (Hazcams, the rover's own body left out) of the true left
camera, pooled over rovers (seeds) 0-3. And `vtt inspect`, `ray`, `project` and `designate` on the pair."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import vtt_json
from tests.ground.terrain_accuracy import PooledAccuracy

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2, 3)
NEAR_M = {"navcam": 15.0, "front-hazcam": 4.0}
#: the simulator's (MER) rover body in the rover frame (wheels, rocker-bogie), as tests/ground/
#: test_terrain_hazcam.py leaves it out of the Hazcams' ground: x below, |y| below, z above the values
_BODY_X_M, _BODY_Y_M, _BODY_Z_M = 0.75, 0.70, 0.25


def _runs(tmp_path_factory: pytest.TempPathFactory, camera: str) -> list[tuple[dict, dict]]:
    runs = []
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"msl_{camera}_{seed}")
        rendered = vtt_json(["render", "default", "--rover", "msl", "--camera", camera, "--seed", str(seed),
                              "--out", str(d / "render")])
        terrain = vtt_json(["terrain", "--left", rendered["left"], "--right", rendered["right"],
                             "--out", str(d / "terrain")])
        runs.append((rendered, terrain))
    return runs


@pytest.fixture(scope="module")
def navcam_runs(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[dict, dict]]:
    return _runs(tmp_path_factory, "navcam")


@pytest.fixture(scope="module")
def hazcam_runs(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[dict, dict]]:
    return _runs(tmp_path_factory, "front-hazcam")


def _pooled_errors(runs: list[tuple[dict, dict]], near_m: float, *, body: bool) -> tuple[np.ndarray, float]:
    """Relative XYZ errors (|p - p_true| / range, rover frame) of every run's pixels within `near_m` of the
    true left camera (`body`: the rover's own body left out), pooled, and the coverage; each run printed."""
    from ground.products import read_product
    from ground.scene_products import true_camera
    from ground.terrain_products import read_terrain_product

    acc = PooledAccuracy()
    for seed, (rendered, terrain) in zip(SEEDS, runs, strict=True):
        left = read_product(rendered["left"])
        cam_true = true_camera(left)
        assert cam_true is not None and not np.allclose(cam_true.A, left.camera.A)
        t_rover = np.load(rendered["xyz_truth"]).astype(np.float64)
        near = np.any(t_rover != 0.0, axis=-1) & (np.linalg.norm(t_rover - cam_true.C, axis=-1) < near_m)
        if body:
            near &= ~((t_rover[..., 0] < _BODY_X_M) & (np.abs(t_rover[..., 1]) < _BODY_Y_M)
                      & (t_rover[..., 2] < _BODY_Z_M))
        stereo = read_terrain_product(terrain["xyz"])
        acc.add(seed, stereo.xyz_m("rover"), stereo.valid, t_rover, near, cam_true.C, f"pixels within {near_m:g} m")
    return acc.pooled(SEEDS)


def test_navcam_stereo_within_15m_against_the_true_xyz(navcam_runs: list[tuple[dict, dict]]) -> None:
    rendered, terrain = navcam_runs[0]
    assert terrain["rover"] == "MSL" and terrain["frame"] == "SITE_FRAME" and terrain["faces"] > 10000
    assert Path(terrain["xyz"]).name.startswith("NLB_") and Path(terrain["range"]).is_file()  # MSL's XYZ, RNG
    pool, coverage = _pooled_errors(navcam_runs, NEAR_M["navcam"], body=False)
    assert np.median(pool) <= 0.01
    assert np.percentile(pool, 90) <= 0.03
    assert coverage >= 0.80


def test_hazcam_stereo_within_4m_against_the_true_xyz(hazcam_runs: list[tuple[dict, dict]]) -> None:
    from ground.products import read_product

    rendered, terrain = hazcam_runs[0]
    left, right = read_product(rendered["left"]), read_product(rendered["right"])
    assert (left.instrument_id, right.instrument_id) == ("FHAZ_LEFT_A", "FHAZ_RIGHT_A")
    assert left.camera.model_type == "CAHVORE" and Path(terrain["mesh"]).is_file()
    pool, coverage = _pooled_errors(hazcam_runs, NEAR_M["front-hazcam"], body=True)
    assert np.median(pool) <= 0.01
    assert np.percentile(pool, 90) <= 0.03
    assert coverage >= 0.80


def test_inspect_ray_project_and_designate_take_the_navcam_pair(navcam_runs: list[tuple[dict, dict]]) -> None:
    """A ray from a pixel, 6 m out, projects back to that pixel (rover and site frames); a stereo
    designation of that pixel lands on the true surface."""
    rendered, _ = navcam_runs[0]
    f = rendered["left"]
    info = vtt_json(["inspect", f])
    assert info["camera_model"]["type"] == "CAHVOR" and info["msl_label"]["string"] == "B"
    ray = vtt_json(["ray", f, "--pixel", "400", "600"])
    p = np.asarray(ray["origin_m"]) + 6.0 * np.asarray(ray["direction"])
    back = vtt_json(["project", f, "--point", *map(str, p)])
    np.testing.assert_allclose(back["pixel"], [400.0, 600.0], atol=1e-6)
    site = vtt_json(["ray", f, "--pixel", "400", "600", "--frame", "site"])
    assert site["frame"] == "site"
    out = vtt_json(["designate", "--left", f, "--right", rendered["right"], "--pixel", "400", "600"])
    truth = np.load(rendered["xyz_truth"])[600, 400].astype(np.float64)
    assert out["method"] == "stereo"
    assert np.linalg.norm(np.asarray(out["p_rover_m"]) - truth) < 0.02 * np.linalg.norm(truth - np.asarray(ray["origin_m"]))
