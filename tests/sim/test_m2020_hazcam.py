"""The simulated Perseverance front Hazcam pair: its model derived from Opportunity's real front Hazcam
CAHVORE (image plane scaled by the two cameras' pixel scales, principal point at the detector's centre),
the right eye from the baseline, and a written raw-image pair read back through `ground.m2020_products`."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from tracker.sim.m2020_render import M2020Pair, M2020Rig, detector_model
from tracker.sim.m2020_writer import M2020Observation, write_pair

#: the raw-image site's front Hazcam names: F, eye, F, sol, sclk s, ms, ECM, N site drive, FHAZ seq, tail
NAME_RE = re.compile(r"^F([LR])F_\d{4}_\d{10}_\d{3}ECM_N\d{7}FHAZ\d{5}_01_095J01\.png$")


@pytest.fixture(scope="module")
def pair() -> M2020Pair:
    return M2020Pair.packaged("front-hazcam")


def test_derived_model_keeps_the_mer_rays_at_the_new_pixel_scale(pair: M2020Pair) -> None:
    """A pixel at offset d from the MER model's principal point sees what the M2020 detector model's pixel
    at offset s d from the detector's centre sees (s = 2.1 / 0.46 mrad per pixel)."""
    from tracker.sim.fixed_pair import packaged_camera_file
    from tracker.sim.hazcam import HazcamPair

    mer = HazcamPair.front_mer1().left
    d, _ = packaged_camera_file("m2020_front_hazcam.yaml")
    full = detector_model(d, "m2020_front_hazcam.yaml")
    s = 2.1 / 0.46
    assert (full.width_px, full.height_px) == (5120, 3840)
    a = mer.A / np.linalg.norm(mer.A)
    c_mer = np.array([mer.H @ a, mer.V @ a])
    offsets = np.array([[0.0, 0.0], [300.0, -200.0], [-450.0, 400.0], [120.0, 480.0]])
    _, rays_mer = mer.unproject_rays(c_mer + offsets)
    _, rays_full = full.unproject_rays(np.array([2559.5, 1919.5]) + s * offsets)
    assert float(np.max(np.abs(rays_mer - rays_full))) < 1e-9
    for name in ("C", "A", "O", "R", "E"):
        assert np.array_equal(getattr(full, name), getattr(mer, name)), name
    assert (pair.left.width_px, pair.left.height_px, pair.scale_factor) == (1280, 960, 4)
    assert abs(np.linalg.norm(pair.right.C - pair.left.C) - 0.248) < 1e-9 and pair.instrument == "FRONT_HAZCAM"


def test_written_hazcam_pair_reads_back_as_a_front_hazcam_record(pair: M2020Pair, default_scene, default_renderer,
                                                                 tmp_path: Path) -> None:
    from ground.products import read_product
    from ground.terrain import check_pair

    small = dataclasses.replace(pair, left=pair.left.downsampled(4), right=pair.right.downsampled(4), scale_factor=16)
    rig = M2020Rig.build(default_scene, 2, renderer=default_renderer, pair=small)
    left, right = rig.render_pair(default_scene.rover_start, downlink=True)
    obs = M2020Observation(sol=40, site=2, drive=10, rover_xyz_site_m=(0.0, 0.0, 0.0))
    paths = write_pair(tmp_path, left, right, small, obs, scene_name=default_scene.name, seed=2)
    assert NAME_RE.match(Path(paths["left"]).name) and NAME_RE.match(Path(paths["right"]).name)
    lp, rp = read_product(paths["left"]), read_product(paths["right"])
    assert (lp.instrument_id, rp.instrument_id) == ("FRONT_HAZCAM_LEFT_A", "FRONT_HAZCAM_RIGHT_A")
    assert (lp.frame_id, rp.frame_id) == ("LEFT", "RIGHT") and lp.camera.model_type == "CAHVORE"
    assert np.allclose(lp.camera.H, small.left.H, rtol=0, atol=1e-9)
    check_pair(lp, rp)
