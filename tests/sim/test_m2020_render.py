"""The simulated Perseverance Navcam pair: its packaged model against the real sol-670 record, the right eye
from the baseline, and the written raw-image pair read back through `ground.m2020_products` (model, pixels,
names, no attitude), with a pixel -> ray round trip against the simulator's truth."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from tracker.sim.m2020_render import M2020Pair, M2020Rig
from tracker.sim.m2020_writer import DN8_MAX, DN12_MAX, M2020Observation, write_pair

REAL_NLF = "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01.png"
#: the raw-image site's file names: N, eye, F, sol, sclk s, ms, ECM, N site drive, NCAM seq, _01_095J01
NAME_RE = re.compile(r"^N([LR])F_\d{4}_\d{10}_\d{3}ECM_N\d{7}NCAM\d{5}_01_095J01\.png$")


@pytest.fixture(scope="module")
def pair() -> M2020Pair:
    return M2020Pair.packaged()


@pytest.fixture(scope="module")
def small_pair(pair: M2020Pair) -> M2020Pair:
    """The packaged pair binned 4 x 4 further (320 x 240 px, scale_factor 16): a stand-in the test renders
    in a second, written and read back through the same code as the 1280 x 960 pair."""
    return dataclasses.replace(pair, left=pair.left.downsampled(4), right=pair.right.downsampled(4), scale_factor=16)


@pytest.fixture(scope="module")
def written(default_scene, default_renderer, small_pair, tmp_path_factory):
    rig = M2020Rig.build(default_scene, 1, renderer=default_renderer, pair=small_pair)
    left, right = rig.render_pair(default_scene.rover_start, downlink=True)
    obs = M2020Observation(sol=12, site=3, drive=140, rover_xyz_site_m=(1.5, -2.0, 0.25))
    out = tmp_path_factory.mktemp("m2020")
    paths = write_pair(out, left, right, small_pair, obs, scene_name=default_scene.name, seed=1)
    return rig, left, right, paths


def test_packaged_left_model_is_the_real_sol_670_record(pair, realworld_data_dir: Path) -> None:
    from ground.products import read_product

    real = read_product(realworld_data_dir / REAL_NLF)
    assert real.instrument_id == "NAVCAM_LEFT" and real.pixel_averaging == (1, 1)
    assert (real.first_line_sample, real.first_line) == (1, 1)  # the detector's corner: the full-frame model
    binned = real.camera.downsampled(4)
    for name in ("C", "A", "O", "R", "E"):
        assert np.array_equal(getattr(pair.left, name), getattr(real.camera, name)), name
    for name in ("H", "V"):
        assert np.allclose(getattr(pair.left, name), getattr(binned, name), rtol=0, atol=1e-9), name
    assert (pair.left.mtype, pair.left.mparm) == (real.camera.mtype, real.camera.mparm) == (2, 0.0)
    assert (pair.left.width_px, pair.left.height_px, pair.scale_factor) == (1280, 960, 4)
    assert pair.mast_az_deg == real.label["mast_az"] and pair.mast_el_deg == real.label["mast_el"]


def test_right_eye_is_the_left_moved_by_the_published_baseline_to_the_right(pair) -> None:
    b = pair.right.C - pair.left.C
    assert np.linalg.norm(b) == pytest.approx(0.424, abs=1e-12)
    assert b[1] / np.linalg.norm(b) > 0.99  # the mast looks ahead: the right eye is toward rover +Y
    for name in ("A", "H", "V", "O", "R", "E"):
        assert np.array_equal(getattr(pair.right, name), getattr(pair.left, name))


def test_the_written_pair_reads_back_with_its_models(written) -> None:
    from ground.products import read_product
    from tracker.frames import UnknownPose

    _, left, right, paths = written
    for role, img in (("left", left), ("right", right)):
        prod = read_product(paths[role])
        assert NAME_RE.match(Path(paths[role]).name).group(1) == role[0].upper()
        assert prod.instrument_id == f"NAVCAM_{role.upper()}" and prod.frame_id == role.upper()
        for name in ("C", "A", "H", "V", "O", "R", "E"):
            assert np.array_equal(getattr(prod.camera, name), getattr(img.camera, name)), name
        assert (prod.camera.mtype, prod.camera.mparm) == (img.camera.mtype, img.camera.mparm)
        assert prod.pixel_averaging == (16, 16) and prod.image.shape == (240, 320)
        expect = np.clip(np.rint(img.image.astype(np.float64) * (DN8_MAX / DN12_MAX)), 0, DN8_MAX)
        assert np.array_equal(prod.image, expect.astype(np.uint8))
        assert isinstance(prod.T_site_rover, UnknownPose)
        assert np.array_equal(prod.T_site_rover.translation_m, [1.5, -2.0, 0.25])
    assert Path(paths["left"]).name[3:] == Path(paths["right"]).name[3:]  # one observation, left then right


def test_the_record_carries_no_attitude_and_the_truth_file_does(written) -> None:
    _, left, _, paths = written
    meta = json.loads(Path(paths["left"].replace(".png", "-metadata.json")).read_text())
    assert not {"quaternion", "attitude", "rover_attitude"} & set(meta)
    assert (meta["site"], meta["drive"], meta["sol"], meta["scale_factor"]) == (3, 140, 12, 16)
    truth = json.loads(Path(paths["truth"]).read_text())
    assert np.allclose(truth["T_site_rover_true"]["translation_m"], left.T_site_rover_true.translation_m)
    assert truth["true_camera"]["left"] != truth["flight_camera"]["left"]  # the scene's calibration error


def test_pixel_to_ray_round_trip_through_the_true_camera(written) -> None:
    """Each left pixel's true surface point (truth file, rover frame) projects back through the true camera
    onto that pixel; the flight model's ray of a pixel projects back onto it."""
    from tracker.camera import CameraModel
    from tracker.dense_stereo import pixel_grid

    _, left, _, paths = written
    truth = json.loads(Path(paths["truth"]).read_text())
    cam_true = CameraModel.from_dict(truth["true_camera"]["left"])
    xyz = np.load(paths["xyz_truth"]).reshape(-1, 3).astype(np.float64)
    px = pixel_grid(320, 240)
    hit = np.any(xyz != 0.0, axis=1)
    assert hit.mean() > 0.5
    back, _ = cam_true.project(xyz[hit])
    assert float(np.max(np.abs(back - px[hit]))) < 0.01  # float32 points 5-20 m away: ~1e-3 px
    origins, rays = left.camera.unproject_rays(px)
    again, _ = left.camera.project(origins + 7.0 * rays)
    assert float(np.max(np.abs(again - px))) < 1e-6


@pytest.mark.parametrize(("argv", "names"), [
    (["--camera", "rear-hazcam"], "--camera rear-hazcam"),
    (["--subframe", "10", "10"], "--subframe"),
    (["--xyz"], "--xyz"),
])
def test_options_the_m2020_pair_does_not_take_are_refused(argv, names, tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from web.cli import main

    assert main(["render", "default", "--rover", "m2020", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and names in err[0] and "--rover m2020" in err[0]
    assert not (tmp_path / "o").exists()
