"""The simulated Curiosity (MSL) pairs: the packaged Navcam model against the real sol-3423 RDR label, the
left eye from the baseline, the Hazcams from Opportunity's real model, and a written Navcam pair read back
through `ground.msl_products` (detached label and ODL3 label, instruments, ten-element motion counter,
frames, pairing checks, SIMULATION_TRUTH), with a pixel -> ray round trip against the simulator's truth."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import run_error
from tracker.sim.msl_render import MslPair, MslRig
from tracker.sim.msl_writer import MslObservation, product_id, write_pair

REAL_NRB = "NRB_701384494RAD_F0933408NCAM00200M1.LBL"
#: MSL EDR ids: camera, eye, string, _, 9-digit sclk, EDR_F, site (3), drive (4), sequence, M1
ID_RE = re.compile(r"^(N|F)(L|R)(A|B)_\d{9}EDR_F\d{7}(NCAM|FHAZ)\d{5}M1$")
COUNTER = (3, 140, 0, 0, 0, 0, 1, 0, 0, 0)


@pytest.fixture(scope="module")
def navcam() -> MslPair:
    return MslPair.packaged("navcam")


@pytest.fixture(scope="module")
def written(default_scene, default_renderer, navcam, tmp_path_factory):
    rig = MslRig.build(default_scene, 1, renderer=default_renderer, pair=navcam)
    left, right = rig.render_pair(default_scene.rover_start, downlink=True)
    obs = MslObservation(sol=12, motion_counter=COUNTER, T_site_rover_est=default_scene.rover_start)
    out = tmp_path_factory.mktemp("msl")
    return rig, left, right, write_pair(out, left, right, navcam, obs)


def test_packaged_right_navcam_is_the_real_rdr_model(navcam: MslPair, realworld_data_dir: Path) -> None:
    from ground.products import read_product

    real = read_product(realworld_data_dir / REAL_NRB)
    assert real.instrument_id == "NAV_RIGHT_B" and (navcam.kind, navcam.string) == ("NAV", "B")
    for name in ("C", "A", "H", "V", "O", "R"):
        assert np.array_equal(getattr(navcam.right, name), getattr(real.camera, name)), name
    # the label's mast pointing is the packaged RSM_HEAD_FRAME's
    az, el = navcam.mast_az_el_rad
    assert real.pma_az_rad is not None and real.pma_el_rad is not None
    assert abs(az - real.pma_az_rad) < 1e-6 and abs(el - real.pma_el_rad) < 1e-6


def test_left_navcam_is_the_baseline_to_the_left(navcam: MslPair) -> None:
    d = navcam.right.C - navcam.left.C
    assert abs(np.linalg.norm(d) - 0.424) < 1e-9 and navcam.baseline_m == 0.424
    hx = navcam.right.Hx / np.linalg.norm(navcam.right.Hx)
    assert np.allclose(d / np.linalg.norm(d), hx, atol=1e-12)  # along +image x: the right eye is to the right
    assert d @ np.array([0.0, 1.0, 0.0]) > 0.3  # and on the rover's +Y side at this pointing
    for name in ("A", "H", "V", "O", "R"):
        assert np.array_equal(getattr(navcam.left, name), getattr(navcam.right, name)), name


def test_front_hazcam_is_opportunitys_model_with_the_msl_baseline() -> None:
    from tracker.sim.hazcam import HazcamPair

    msl, mer = MslPair.packaged("front-hazcam"), HazcamPair.front_mer1()
    assert (msl.kind, msl.string, msl.T_rover_head) == ("FHAZ", "A", None)
    assert msl.left.to_dict() == mer.left.to_dict() and msl.left.model_type == "CAHVORE"
    assert abs(np.linalg.norm(msl.right.C - msl.left.C) - 0.167) < 1e-9


def test_bad_camera_file_is_refused_naming_the_field() -> None:
    from tracker.errors import SceneError

    with pytest.raises(SceneError, match="stereo_baseline_m 3.0 is not allowed; allowed 0.05..1.0"):
        MslPair.from_mapping({"instrument": "NAV", "string": "B", "stereo_baseline_m": 3.0}, "x.yaml")
    with pytest.raises(SceneError, match="x.yaml: instrument PANCAM string B is not allowed"):
        MslPair.from_mapping({"instrument": "PANCAM", "string": "B", "stereo_baseline_m": 0.4,
                              "left": MslPair.packaged().left.to_dict()}, "x.yaml")


def test_written_pair_has_msl_names_labels_and_reads_back(written) -> None:
    from ground.products import read_product

    rig, left, right, paths = written
    lp, rp = Path(paths["left"]), Path(paths["right"])
    assert ID_RE.match(lp.stem) and ID_RE.match(rp.stem) and lp.stem[1:3] == "LB" and rp.stem[1:3] == "RB"
    assert lp.stem == product_id(rig.flight, "LEFT", MslObservation(12, COUNTER, left.T_site_rover_true))
    text = lp.read_text(encoding="ascii")
    assert re.search(rf'\^IMAGE\s+= \("{lp.stem}\.IMG", \d+\)', text)
    for group in ("GEOMETRIC_CAMERA_MODEL_PARMS", "ROVER_COORD_SYSTEM_PARMS", "RSM_COORD_SYSTEM_PARMS",
                  "SIMULATION_TRUTH"):
        assert f"GROUP = {group}" in text, group
    img = lp.with_suffix(".IMG").read_bytes()
    assert img.startswith(b"ODL_VERSION_ID")
    assert b"GROUP = ROVER_COORDINATE_SYSTEM" in img and b"GROUP = GEOMETRIC_CAMERA_MODEL\r\n" in img
    for path in (lp, lp.with_suffix(".IMG")):  # both labels say the same
        prod = read_product(path)
        assert prod.instrument_id == "NAV_LEFT_B" and prod.frame_id == "LEFT"
        assert prod.label["ROVER_MOTION_COUNTER"] == list(COUNTER)
        assert np.array_equal(prod.image, left.image)
        assert np.allclose(prod.camera.C, rig.flight.left.C, atol=1e-9)
        assert np.allclose(prod.T_site_rover.translation_m, left.T_site_rover_true.translation_m, atol=1e-9)
    assert read_product(rp).instrument_id == "NAV_RIGHT_B"


def test_written_pair_passes_the_pairing_checks_and_refuses_swaps(written) -> None:
    from ground.products import read_product
    from ground.terrain import PairError, check_pair

    _, _, _, paths = written
    left, right = read_product(paths["left"]), read_product(paths["right"])
    check_pair(left, right)
    with pytest.raises(PairError, match="FRAME_ID"):
        check_pair(right, left)


def test_truth_rays_meet_the_true_surface(written) -> None:
    """The label's TRUE model (SIMULATION_TRUTH) is the one the pixels were rendered through: the true XYZ
    of a pixel projects back to that pixel through it, and the flight model misses by the calibration error."""
    from ground.products import read_product
    from ground.scene_products import true_camera

    _, left, _, paths = written
    prod = read_product(paths["left"])
    cam_true = true_camera(prod)
    assert cam_true is not None and not np.allclose(cam_true.A, prod.camera.A)
    xyz = np.load(paths["xyz_truth"])
    ys, xs = np.mgrid[100:1000:150, 100:1000:150]
    pts = xyz[ys.ravel(), xs.ravel()].astype(np.float64)
    ok = np.any(pts != 0.0, axis=1)
    xy, _ = cam_true.project(pts[ok])
    want = np.stack([xs.ravel(), ys.ravel()], axis=1)[ok]
    assert ok.sum() > 30 and float(np.max(np.abs(xy - want))) < 0.02  # float32 truth at ~5 m
    xy_flight, _ = prod.camera.project(pts[ok])
    assert float(np.median(np.linalg.norm(xy_flight - want, axis=1))) > 0.05


def test_cli_refuses_what_the_msl_pairs_do_not_take(capsys, tmp_path: Path) -> None:
    line = run_error(capsys, "render", "default", "--rover", "msl", "--camera", "rear-hazcam", "--out", str(tmp_path))
    assert "--camera rear-hazcam is not allowed with --rover msl; allowed: navcam, front-hazcam" in line
    line = run_error(capsys, "render", "default", "--rover", "msl", "--xyz", "--out", str(tmp_path))
    assert "--xyz is not allowed with --rover msl" in line
    line = run_error(capsys, "render", "default", "--rover", "msl", "--sol", "9000", "--out", str(tmp_path))
    assert "--sol 9000 is not allowed with --rover msl; allowed 0.." in line
