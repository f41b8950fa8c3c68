"""An MSL Navcam pair made of the real right Navcam RDR of sol 3423 and a synthetic LEFT partner: the
real image draped on a level plane below the rover and seen again from where the left Navcam is, one
MSL Navcam baseline to the left. Only one real eye is at hand (data/realworld), so the pair's truth is
that plane: `vtt terrain`, `vtt designate`, the browser's start with `--product L --right R`, and the
pairing checks run on the MSL products' labels, models and frames.

The partner's label is the real one with the left eye's INSTRUMENT_ID, FRAME_ID, PRODUCT_ID and camera
centre; its model is the right one moved by the baseline along the right camera's horizontal axis
(parallel eyes: A, H, V, O, R kept), which is what a stereo pair's two models are up to calibration.
"""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from ground.designate import DesignationError, designate_stereo
from ground.designate_pair import terrain_disparities
from ground.products import read_product
from ground.terrain import build_terrain, check_pair, stereo_of_pair
from ground.terrain_products import read_terrain_product
from tracker.dense_stereo import DenseStereoParams
from web.cli import main

STEM = "NRB_701384494RAD_F0933408NCAM00200M1"
LEFT_STEM = "NLB_701384494RAD_F0933408NCAM00200M1"
#: MSL Navcam stereo baseline, m (Maki et al. 2012, "The Mars Science Laboratory Engineering Cameras",
#: Space Sci. Rev. 170: 42.4 cm; data/realworld/README.md measures 0.423 m on a sol-542 pair)
BASELINE_M = 0.424
#: the synthetic world's level ground, ROVER_NAV_FRAME z (+Z down), m: an estimate, the MSL wheels'
#: radius below the nav frame's origin on the middle wheels' axle; any level plane makes a consistent pair
GROUND_Z_M = 0.25
IMAGE_OFFSET_BYTES = 24 * 2048  # ^IMAGE = ("...IMG", 25) with RECORD_BYTES = 2048


def _plane_hits(cam, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """(n, 3) rover-frame points where the pixels' rays meet the plane z = GROUND_Z_M, and (n,) whether
    they do (ahead of the camera)."""
    origin, d = cam.unproject_rays(xy)
    s = (GROUND_Z_M - origin[..., 2]) / d[..., 2]
    return origin + s[..., None] * d, (s > 0) & np.isfinite(s)


def _synthetic_left(tmp_path: Path, src: Path) -> Path:
    """The left partner in tmp_path (its .LBL and .IMG; the real right eye copied beside it)."""
    for suffix in (".LBL", ".IMG"):
        shutil.copyfile(src / f"{STEM}{suffix}", tmp_path / f"{STEM}{suffix}")
    right = read_product(src / f"{STEM}.LBL")
    cam_r = right.camera
    C_left = cam_r.C - BASELINE_M * cam_r.Hx
    cam_l = replace(cam_r, C=C_left)
    ys, xs = np.mgrid[0:1024, 0:1024].astype(float)
    p, hit = _plane_hits(cam_l, np.stack([xs.ravel(), ys.ravel()], axis=1))
    xy_r, _ = cam_r.project(np.where(hit[:, None], p, cam_r.C + cam_r.A), allow_behind=True)
    mx = np.where(hit, xy_r[:, 0], -10).reshape(1024, 1024).astype(np.float32)
    my = np.where(hit, xy_r[:, 1], -10).reshape(1024, 1024).astype(np.float32)
    img = cv2.remap(np.asarray(right.image, dtype=np.float32), mx, my, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
    data = bytearray((src / f"{STEM}.IMG").read_bytes())
    data[IMAGE_OFFSET_BYTES:IMAGE_OFFSET_BYTES + 1024 * 1024 * 2] = np.round(img).astype(">i2").tobytes()
    (tmp_path / f"{LEFT_STEM}.IMG").write_bytes(bytes(data))
    text = (src / f"{STEM}.LBL").read_text(encoding="latin-1")
    old_c = re.search(r"MODEL_COMPONENT_1\s*=\s*\([^)]*\)", text)
    assert old_c is not None
    for old, new in ((old_c.group(0), f"MODEL_COMPONENT_1               = ({','.join(repr(float(v)) for v in C_left)})"),
                     ('"NAV_RIGHT_B"', '"NAV_LEFT_B"'), ('FRAME_ID                          = "RIGHT"',
                                                         'FRAME_ID                          = "LEFT"'),
                     (STEM, LEFT_STEM)):
        text = text.replace(old, new)
    lbl = tmp_path / f"{LEFT_STEM}.LBL"
    lbl.write_text(text, encoding="latin-1")
    return lbl


@pytest.fixture(scope="module")
def pair(realworld_data_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("msl_pair")
    return _synthetic_left(folder, realworld_data_dir), folder / f"{STEM}.LBL"


def test_the_synthetic_partner_is_a_pair_with_the_real_eye(pair: tuple[Path, Path]) -> None:
    left, right = (read_product(p) for p in pair)
    check_pair(left, right)
    assert (left.instrument_id, left.frame_id) == ("NAV_LEFT_B", "LEFT")
    assert float(np.linalg.norm(right.camera.C - left.camera.C)) == pytest.approx(BASELINE_M, abs=1e-5)


def test_terrain_of_the_pair_lies_on_its_plane(pair: tuple[Path, Path], tmp_path: Path) -> None:
    """The pair's XYZ RDR, back in the rover frame, on the plane it was made from: median and p90 of the
    height error over the matched pixels within 15 m."""
    left, right = (read_product(p) for p in pair)
    # MSL's f B is 1220 px x 0.424 m = 517 px m: the 128 px default search would stop at 4 m depth, and
    # this image, 50 deg down, sees the plane from 2.0 m; the pair's own search (`terrain_disparities`)
    # is 320 px, down to 1.6 m
    assert terrain_disparities(left, right, DenseStereoParams().num_disparities) == 320
    out = build_terrain(left, right, tmp_path / "out")
    terrain = read_terrain_product(out.xyz_path)
    assert terrain.frame == "site"
    p_rover = left.T_site_rover.inverse().apply(terrain.values[terrain.valid])
    rng = np.linalg.norm(p_rover - left.camera.C, axis=1)
    near = rng < 15.0
    err = np.abs(p_rover[near, 2] - GROUND_Z_M) / rng[near]
    print(json.dumps({"valid_fraction": out.valid_fraction, "matched_within_15m": int(near.sum()),
                      "median_height_error_of_range": float(np.median(err)),
                      "p90_height_error_of_range": float(np.percentile(err, 90))}))
    assert out.valid_fraction > 0.5 and near.sum() > 100_000
    assert np.median(err) < 0.01 and np.percentile(err, 90) < 0.03


def _started(tmp_path: Path, left: Path, right: Path | None):  # type: ignore[no-untyped-def]
    """The app state `vtt serve --product left [--right right]` builds (a real, browser-less viser server)."""
    import viser

    from tests.web.browser_harness import free_port
    from web.app import build_app
    from web.state import AppState
    from web.workspace import Workspace

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        state = AppState(Workspace(tmp_path / "ws"))
        app = build_app(server, state, left=left, right=right)
        return app.problems, state
    finally:
        server.stop()


def test_the_browser_starts_on_the_pair(pair: tuple[Path, Path], tmp_path: Path) -> None:
    """Both MSL eyes on the board, nothing refused, and the dry-runs' world is the pair's."""
    problems, state = _started(tmp_path, pair[0], pair[1])
    assert problems == []
    assert state.left is not None and state.right is not None
    assert (state.left.source.instrument_id, state.right.source.instrument_id) == ("NAV_LEFT_B", "NAV_RIGHT_B")
    assert state.products_scene is not None and "their world" in state.images_note


def test_the_browser_starts_on_the_real_product_alone(realworld_data_dir: Path, tmp_path: Path) -> None:
    problems, state = _started(tmp_path, realworld_data_dir / f"{STEM}.LBL", None)
    assert problems == [] and state.right is None and "left only" in state.images_note
    assert (state.left.width_px, state.left.height_px) == (1024, 1024)
    assert state.left.source.camera.frame == "rover"


def test_a_batch_pairs_the_curiosity_pair_by_its_own_mission_family(pair: tuple[Path, Path]) -> None:
    from ground.batch_pairs import candidate_files, describe_files, pair_products

    folder = pair[1].parent
    files, _ = candidate_files(folder)
    assert not [f for f in files if f.endswith(".IMG")]  # each .IMG is its detached .LBL's data
    facts, unread = describe_files(folder, files)
    assert unread == []
    assert {(f.rover, f.camera, f.eye) for f in facts} == {("MSL", "NAV_B", "LEFT"), ("MSL", "NAV_B", "RIGHT")}
    pairs, _ = pair_products(facts)
    assert len(pairs) == 1
    assert (Path(pairs[0].left).stem, Path(pairs[0].right).stem) == (pair[0].stem, pair[1].stem)


#: ground pixels of the synthetic left image (sample, line), 2.3 to 3.1 m away on the plane (docs/products.md
#: gives the whole 9 x 9 grid's figures)
GROUND_PICKS = ((450.0, 350.0), (650.0, 650.0), (250.0, 750.0), (650.0, 850.0))


@pytest.mark.parametrize("pick", GROUND_PICKS)
def test_designate_on_the_pair_finds_the_plane(pair: tuple[Path, Path], pick: tuple[float, float]) -> None:
    """`vtt designate`'s stereo on the MSL pair: the range within its own 3 sigma of the true range to the
    plane along the pick's ray, and that 3 sigma no less than the paper's R^2 / (f B) for MSL's f B and at
    most 5 times it (the template's shear and the pointing add to it; 2.4 times at the grid's median)."""
    left, right = (read_product(p) for p in pair)
    d = designate_stereo(left, right, pick)
    truth, hit = _plane_hits(left.camera, np.asarray([pick]))
    assert bool(hit[0])
    true_range_m = float(np.linalg.norm(truth[0] - left.camera.C))
    print(json.dumps({"pick": pick, "range_m": d.range_m, "true_range_m": true_range_m,
                      "range_3sigma_m": d.range_3sigma_m, "disparity_px": d.disparity_px}))
    assert d.method == "stereo"
    assert abs(d.range_m - true_range_m) <= d.range_3sigma_m
    paper_3sigma_m = true_range_m**2 / (left.camera.hs * BASELINE_M)
    assert paper_3sigma_m <= d.range_3sigma_m <= 5.0 * paper_3sigma_m


def _relabelled_right(pair: tuple[Path, Path], tmp_path: Path, instrument_id: str) -> Path:
    """A copy of the right eye whose label names another camera (its image beside it)."""
    src = pair[1]
    shutil.copyfile(src.with_suffix(".IMG"), tmp_path / f"{STEM}.IMG")
    text = src.read_text(encoding="latin-1").replace('"NAV_RIGHT_B"', f'"{instrument_id}"')
    out = tmp_path / src.name
    out.write_text(text, encoding="latin-1")
    return out


@pytest.mark.parametrize("instrument_id", ["NAV_RIGHT_A", "FHAZ_RIGHT_B"])
def test_designate_refuses_another_camera_as_partner(pair: tuple[Path, Path], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str], instrument_id: str) -> None:
    """The other string's Navcam, or a Hazcam, as --right: exit 2, one line naming INSTRUMENT_ID and the
    partner allowed."""
    right = _relabelled_right(pair, tmp_path, instrument_id)
    assert main(["designate", "--left", str(pair[0]), "--right", str(right), "--pixel", "512", "512"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert captured.err.startswith("vtt designate: error: ")
    assert f"INSTRUMENT_ID NAV_LEFT_B and {instrument_id}" in captured.err
    assert "allowed: NAV_RIGHT_B" in captured.err


def test_designate_over_a_grid_of_picks(pair: tuple[Path, Path]) -> None:
    """Every 100 px over the left image (9 x 9 picks from (150, 150)): how many are designated, how many
    of those lie within their 3 sigma of the plane's range, the median error and 3 sigma against the
    paper's R^2 / (f B). The refusals are the left eye's band the right one does not see, the frame's
    dark bands and ambiguous matches."""
    left, right = (read_product(p) for p in pair)
    errs, sigmas, papers, ranges, refused = [], [], [], [], 0
    for y in range(150, 951, 100):
        for x in range(150, 951, 100):
            try:
                d = designate_stereo(left, right, (float(x), float(y)))
            except DesignationError:
                refused += 1
                continue
            truth, _ = _plane_hits(left.camera, np.asarray([[x, y]], dtype=float))
            ranges.append(float(np.linalg.norm(truth[0] - left.camera.C)))
            errs.append(abs(d.range_m - ranges[-1]))
            sigmas.append(d.range_3sigma_m)
            papers.append(ranges[-1] ** 2 / (left.camera.hs * BASELINE_M))
    e, s, pp, r = (np.asarray(v) for v in (errs, sigmas, papers, ranges))
    within = int((e <= s).sum())
    print(json.dumps({"designated": len(e), "refused": refused, "within_3sigma": within,
                      "median_error_of_range": float(np.median(e / r)), "median_3sigma_over_paper": float(np.median(s / pp)),
                      "worst_error_over_3sigma": float(np.max(e / s))}))
    assert len(e) >= 60 and within >= len(e) - 2 and np.median(e / r) < 0.005


def test_the_default_search_misses_the_near_ground(pair: tuple[Path, Path]) -> None:
    """The 128 px search the pair's own search replaces: far fewer pixels matched, most of them wrong."""
    left, right = (read_product(p) for p in pair)
    default = stereo_of_pair(left, right, params=DenseStereoParams(num_disparities=128))
    sized = stereo_of_pair(left, right)
    print(json.dumps({"valid_fraction_128px": default.valid_fraction, "valid_fraction_sized": sized.valid_fraction}))
    assert default.valid_fraction < 0.5 * sized.valid_fraction
