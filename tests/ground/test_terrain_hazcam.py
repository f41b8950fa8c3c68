"""The issue's Hazcam stereo numbers: `vtt render --camera front-hazcam --xyz` gives the downlinked front
Hazcam pair (scene's error sources on) and its true XYZ map, `vtt terrain` the XYZ RDR and mesh; scored
within 4 m of the rover, pooled over rovers (seeds) 0-3."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import vtt_json
from tests.ground.terrain_accuracy import PooledAccuracy

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2, 3)
NEAR_M = 4.0
#: the rover's own body in the rover frame (wheels, rocker-bogie): x below, |y| below, z above (up) the
#: given values; the ground is 0.30 m below the origin (`RoverBody.origin_height_m`), 5 cm of it spared
_BODY_X_M, _BODY_Y_M, _BODY_Z_M = 0.75, 0.70, 0.25


@pytest.fixture(scope="module")
def hazcam_runs(tmp_path_factory) -> list[tuple[dict, dict]]:
    runs = []
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"hazcam{seed}")
        rendered = vtt_json(["render", "default", "--camera", "front-hazcam", "--xyz", "--seed", str(seed),
                              "--out", str(d / "render")])
        terrain = vtt_json(["terrain", "--left", rendered["left"], "--right", rendered["right"],
                             "--out", str(d / "terrain")])
        runs.append((rendered, terrain))
    return runs


def test_render_writes_a_hazcam_pair_with_the_navcam_keys(hazcam_runs: list[tuple[dict, dict]]):
    from ground.products import read_product

    rendered, terrain = hazcam_runs[0]
    assert {"scene", "seed", "errors", "xyz", "left", "right", "pma_az_deg", "pma_el_deg", "size_px",
            "left_first_pixel_xy", "right_first_pixel_xy", "target_xy_px", "render_ms"} <= set(rendered)
    left, right = read_product(rendered["left"]), read_product(rendered["right"])
    assert (left.instrument_id, right.instrument_id) == ("FRONT_HAZCAM_LEFT", "FRONT_HAZCAM_RIGHT")
    assert left.camera.model_type == right.camera.model_type == "CAHVORE"
    assert Path(terrain["xyz"]).is_file() and Path(terrain["mesh"]).is_file() and terrain["faces"] > 10000


def test_hazcam_stereo_within_4m_against_the_true_xyz(hazcam_runs: list[tuple[dict, dict]]):
    """Relative XYZ error and coverage of the ground within 4 m, each rover's and pooled (printed)."""
    from ground.products import read_product
    from ground.scene_products import true_camera
    from ground.terrain_products import read_terrain_product

    acc = PooledAccuracy()
    for seed, (rendered, terrain) in zip(SEEDS, hazcam_runs, strict=True):
        left = read_product(rendered["left"])
        cam_true = true_camera(left)
        assert cam_true is not None and cam_true.model_type == "CAHVORE"
        assert not np.allclose(cam_true.A, left.camera.A)  # the flight model is not the true one
        truth = read_terrain_product(rendered["xyz"])
        stereo = read_terrain_product(terrain["xyz"])
        T = left.T_site_rover  # at the start the label pose is the true one
        t_site = truth.xyz_m("site").astype(np.float64)
        c_site = T.apply(cam_true.C)
        rng = np.linalg.norm(t_site - c_site, axis=-1)
        p_rover = T.inverse().apply(t_site.reshape(-1, 3)).reshape(t_site.shape)
        body = ((p_rover[..., 0] < _BODY_X_M) & (np.abs(p_rover[..., 1]) < _BODY_Y_M)
                & (p_rover[..., 2] < _BODY_Z_M))
        ground = truth.valid & (rng < NEAR_M) & ~body
        acc.add(seed, stereo.xyz_m("site"), stereo.valid, t_site, ground, c_site, "ground pixels")
    pool, coverage = acc.pooled(SEEDS)
    assert np.median(pool) <= 0.01
    assert np.percentile(pool, 90) <= 0.03
    assert coverage >= 0.80
