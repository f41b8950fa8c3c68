"""Curiosity (MSL) XYZ and range RDRs: written by `ground.msl_xyz_writer` for a pair, read back by
`ground.terrain_products.read_terrain_product` (`ground.msl_xyz`), from the detached `.LBL` and from the
`.IMG` with its own label, and by pvl.

The pair is the real right Navcam RDR of sol 3423 (data/realworld) and the same product relabelled as its
LEFT partner (NAV_LEFT_B, its camera one MSL baseline to the left); the map is the left camera's rays met
with a level plane below the rover, computed here. Maps labelled in the other frames are made here from
that map by a quaternion-to-matrix of this file, not by the reader's frame table.
"""

from __future__ import annotations

import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from ground.msl_frames import RMECH_ORIGIN_IN_RNAV_M
from ground.msl_xyz_writer import MslTerrainFiles, write_msl_terrain
from ground.products import read_product
from ground.terrain_products import read_terrain_product
from tests.cli_run import run_error, run_json

with warnings.catch_warnings():
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import pvl

STEM = "NRB_701384494RAD_F0933408NCAM00200M1"
LEFT_STEM = "NLB_701384494RAD_F0933408NCAM00200M1"
XYZ_ID, RNG_ID = "NLB_701384494XYZ_F0933408NCAM00200M1", "NLB_701384494RNG_F0933408NCAM00200M1"
RMC = [93, 3408, 58, 356, 0, 0, 1450, 96, 12, 0]
#: MSL Navcam stereo baseline, m (Maki et al. 2012: 42.4 cm)
BASELINE_M = 0.424
#: the level ground of the map, ROVER_NAV_FRAME z (+Z down), m: any plane below the cameras will do
GROUND_Z_M = 0.25


def _rotation(q: np.ndarray) -> np.ndarray:
    """The rotation of a unit quaternion (s, x, y, z)."""
    s, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - s * z), 2 * (x * z + s * y)],
                     [2 * (x * y + s * z), 1 - 2 * (x * x + z * z), 2 * (y * z - s * x)],
                     [2 * (x * z - s * y), 2 * (y * z + s * x), 1 - 2 * (x * x + y * y)]])


def _rover_pose(text: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of ROVER_NAV_FRAME in SITE_FRAME, parsed from a label's text by a regex."""
    body = re.search(r"GROUP\s*=\s*ROVER_COORD_SYSTEM_PARMS(.*?)END_GROUP", text, re.S)
    assert body is not None

    def numbers(key: str) -> np.ndarray:
        m = re.search(rf"{key}\s*=\s*\(([^)]*)\)", body.group(1))
        assert m is not None, key
        return np.array([float(v) for v in m.group(1).replace("\n", " ").split(",")])

    return _rotation(numbers("ORIGIN_ROTATION_QUATERNION")), numbers("ORIGIN_OFFSET_VECTOR")


@pytest.fixture(scope="module")
def written(realworld_data_dir: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """The pair's XYZ and range RDRs in a folder, with the left product and the site-frame map written."""
    folder = tmp_path_factory.mktemp("msl_xyz")
    for suffix in (".LBL", ".IMG"):
        shutil.copyfile(realworld_data_dir / f"{STEM}{suffix}", folder / f"{STEM}{suffix}")
    right = read_product(folder / f"{STEM}.LBL")
    text = (folder / f"{STEM}.LBL").read_text(encoding="latin-1")
    C_left = right.camera.C - BASELINE_M * right.camera.Hx
    old_c = re.search(r"MODEL_COMPONENT_1\s*=\s*\([^)]*\)", text)
    assert old_c is not None
    text = text.replace(old_c.group(0), f"MODEL_COMPONENT_1 = ({','.join(repr(float(v)) for v in C_left)})")
    text = text.replace('"NAV_RIGHT_B"', '"NAV_LEFT_B"').replace('"RIGHT"', '"LEFT"').replace(
        f'PRODUCT_ID                        = "{STEM}"', f'PRODUCT_ID                        = "{LEFT_STEM}"')
    (folder / f"{LEFT_STEM}.LBL").write_text(text, encoding="latin-1")
    left = read_product(folder / f"{LEFT_STEM}.LBL")
    ys, xs = np.mgrid[0:1024, 0:1024].astype(float)
    o, d = left.camera.unproject_rays(np.stack([xs.ravel(), ys.ravel()], axis=1))
    s = (GROUND_Z_M - o[:, 2]) / d[:, 2]
    p_rover = (o + s[:, None] * d).reshape(1024, 1024, 3)
    valid = ((s > 0) & (s < 30.0)).reshape(1024, 1024)
    p_site = left.T_site_rover.apply(p_rover.reshape(-1, 3)).reshape(1024, 1024, 3)
    out = folder / "terrain"
    out.mkdir()
    files = write_msl_terrain(MslTerrainFiles.in_folder(out, left), left, right, p_site, valid)
    return files, left, np.where(valid[..., None], p_site, 0.0), valid, text


def test_the_files_are_named_by_msls_product_ids(written) -> None:  # type: ignore[no-untyped-def]
    files = written[0]
    assert [p.name for p in (files.xyz_img, files.xyz_lbl, files.range_img, files.range_lbl)] == [
        f"{XYZ_ID}.IMG", f"{XYZ_ID}.LBL", f"{RNG_ID}.IMG", f"{RNG_ID}.LBL"]


@pytest.mark.parametrize("which", ["xyz_img", "xyz_lbl", "range_img", "range_lbl"])
def test_the_points_read_back_within_float32(written, which: str) -> None:  # type: ignore[no-untyped-def]
    """Either map, from either label: the site-frame points written, within float32 (a range map's points
    are its ranges along the left camera's rays)."""
    files, left, p_site, valid, _ = written
    terrain = read_terrain_product(getattr(files, which))
    assert terrain.frame == "site" and terrain.labelled_frame == "SITE_FRAME(93)"
    assert np.array_equal(terrain.valid, valid)
    got = terrain.xyz_m("site")[valid].astype(np.float64)
    want = p_site[valid]
    scale = np.abs(want) + np.linalg.norm(want - left.T_site_rover.apply(left.camera.C), axis=1)[:, None]
    assert np.all(np.abs(got - want) <= 4 * np.finfo(np.float32).eps * scale)
    assert terrain.source_product_id == LEFT_STEM and terrain.rover_motion_counter == tuple(RMC)


def test_the_range_origin_is_the_left_camera_centre(written) -> None:  # type: ignore[no-untyped-def]
    files, left = written[0], written[1]
    for path in (files.range_img, files.range_lbl):
        terrain = read_terrain_product(path)
        assert np.allclose(terrain.range_origin_m, left.T_site_rover.apply(left.camera.C), atol=1e-6)


def test_pvl_reads_both_labels(written) -> None:  # type: ignore[no-untyped-def]
    """The detached label in the archive's names (GROUP ..._PARMS, MSL:RANGE_ORIGIN_VECTOR, ^IMAGE into the
    .IMG), the .IMG's own in the ODL names; both say XYZ_MAP / RANGE_MAP, the frame and the constants."""
    files = written[0]
    lbl, img = pvl.load(str(files.range_lbl)), pvl.load(str(files.range_img))
    assert lbl["^IMAGE"][0] == files.range_img.name
    assert lbl["^IMAGE"][1] == img["^IMAGE"] == img["LABEL_RECORDS"] + 1
    assert "MSL:RANGE_ORIGIN_VECTOR" in lbl["DERIVED_IMAGE_PARMS"]
    assert "RANGE_ORIGIN_VECTOR" in img["DERIVED_IMAGE_PARMS"]
    assert "GEOMETRIC_CAMERA_MODEL_PARMS" in lbl and "GEOMETRIC_CAMERA_MODEL" in img
    assert "ROVER_COORD_SYSTEM_PARMS" in lbl and "ROVER_COORDINATE_SYSTEM" in img
    for label, bands in ((pvl.load(str(files.xyz_lbl)), 3), (lbl, 1)):
        assert label["IMAGE"]["BANDS"] == bands and label["IMAGE"]["SAMPLE_TYPE"] == "IEEE_REAL"
        assert label["DERIVED_IMAGE_PARMS"]["REFERENCE_COORD_SYSTEM_NAME"] == "SITE_FRAME"
        assert label["IMAGE"]["MISSING_CONSTANT"] == ([0.0] * 3 if bands == 3 else 0.0)


def _relabelled(written, tmp_path: Path, frame: str, index: str,  # type: ignore[no-untyped-def]
                to_frame, *, extra: tuple[tuple[str, str], ...] = ()) -> Path:
    """A copy of the XYZ map with its values in `frame` (`to_frame` maps site points to it) and its
    detached label saying so; the .IMG keeps its own label, the .LBL is the one read."""
    files, _, p_site, valid, _ = written
    pts = np.where(valid[..., None], to_frame(p_site), 0.0).astype(">f4")
    raw = bytearray(files.xyz_img.read_bytes())
    start = len(raw) - pts.size * 4
    raw[start:] = np.ascontiguousarray(pts.transpose(2, 0, 1)).tobytes()
    (tmp_path / files.xyz_img.name).write_bytes(bytes(raw))
    text = files.xyz_lbl.read_bytes().decode("ascii")
    block = re.search(r"GROUP = DERIVED_IMAGE_PARMS.*?END_GROUP = DERIVED_IMAGE_PARMS", text, re.S)
    assert block is not None
    new_block = (block.group(0).replace("REFERENCE_COORD_SYSTEM_NAME  = SITE_FRAME", f"REFERENCE_COORD_SYSTEM_NAME  = {frame}")
                 .replace("REFERENCE_COORD_SYSTEM_INDEX = 93", f"REFERENCE_COORD_SYSTEM_INDEX = {index}"))
    text = text.replace(block.group(0), new_block)
    for old, new in extra:
        assert old in text, old
        text = text.replace(old, new, 1)
    out = tmp_path / files.xyz_lbl.name
    out.write_bytes(text.encode("ascii"))
    return out


def _frames(written):  # type: ignore[no-untyped-def]
    """{frame: (index, site -> frame)} from the label's ROVER group, by this file's own quaternion."""
    R, t = _rover_pose(written[4])
    rmc = "(" + ",".join(map(str, RMC)) + ")"
    return {
        "ROVER_NAV_FRAME": (rmc, lambda p: (p - t) @ R),
        "ROVER_MECH_FRAME": (rmc, lambda p: (p - t) @ R - np.array(RMECH_ORIGIN_IN_RNAV_M)),
        "LOCAL_LEVEL_FRAME": (rmc, lambda p: p - t),
    }


@pytest.mark.parametrize("frame", ["ROVER_NAV_FRAME", "ROVER_MECH_FRAME", "LOCAL_LEVEL_FRAME"])
def test_a_map_in_another_frame_is_transformed_not_renamed(written, tmp_path: Path, frame: str) -> None:  # type: ignore[no-untyped-def]
    """The same points written in ROVER_NAV, ROVER_MECH or LOCAL_LEVEL frame read back as the site points."""
    index, to_frame = _frames(written)[frame]
    terrain = read_terrain_product(_relabelled(written, tmp_path, frame, index, to_frame))
    assert terrain.frame == "rover" and terrain.labelled_frame.startswith(frame)
    valid, p_site = written[3], written[2]
    got = terrain.xyz_m("site")[valid].astype(np.float64)
    assert float(np.max(np.abs(got - p_site[valid]))) < 2e-4  # float32 of coordinates of ~200 m


def test_a_missing_constant_of_the_label_marks_missing_points(written, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """A label's own MISSING_CONSTANT: points equal to it are missing, (0, 0, 0) then being a point."""
    valid = written[3]
    lbl = _relabelled(written, tmp_path, "SITE_FRAME", "93", lambda p: np.where(valid[..., None], p, -1.0),
                      extra=(("MISSING_CONSTANT             = (0.0, 0.0, 0.0)",
                              "MISSING_CONSTANT             = (-1.0, -1.0, -1.0)"),))
    raw = bytearray((tmp_path / f"{XYZ_ID}.IMG").read_bytes())  # the missing pixels hold -1, not 0
    pts = np.where(valid[..., None], written[2], -1.0).astype(">f4")
    raw[len(raw) - pts.size * 4:] = np.ascontiguousarray(pts.transpose(2, 0, 1)).tobytes()
    (tmp_path / f"{XYZ_ID}.IMG").write_bytes(bytes(raw))
    assert np.array_equal(read_terrain_product(lbl).valid, valid)


def test_a_detached_label_without_constants_takes_the_images_own(written, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """As in MIPL's detached labels, the .LBL's IMAGE object without MISSING_CONSTANT: the .IMG's label says."""
    lbl = _relabelled(written, tmp_path, "SITE_FRAME", "93", lambda p: p,
                      extra=(("  INVALID_CONSTANT             = (0.0, 0.0, 0.0)\r\n", ""),
                             ("  MISSING_CONSTANT             = (0.0, 0.0, 0.0)\r\n", "")))
    assert "MISSING_CONSTANT" not in lbl.read_text(encoding="ascii")
    assert np.array_equal(read_terrain_product(lbl).valid, written[3])


def test_inspect_shows_the_map(written, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    data = run_json(capsys, "inspect", str(written[0].range_lbl))
    assert data["derived_image_type"] == "RANGE_MAP" and data["labelled_frame"] == "SITE_FRAME(93)"
    assert data["valid_fraction"] == pytest.approx(float(written[3].mean()))
    assert data["range_from_camera_m"]["min"] > 1.0 and data["rover_motion_counter"] == RMC


@pytest.mark.parametrize("edit, field", [
    (("BANDS                        = 3", "BANDS                        = 2"), "BANDS = 2"),
    (("REFERENCE_COORD_SYSTEM_NAME  = SITE_FRAME\r\nEND_GROUP = DERIVED_IMAGE_PARMS",
      "REFERENCE_COORD_SYSTEM_NAME  = ARM_TURRET_FRAME\r\nEND_GROUP = DERIVED_IMAGE_PARMS"),
     "REFERENCE_COORD_SYSTEM_NAME = ARM_TURRET_FRAME; allowed: ROVER_NAV_FRAME"),
    (("REFERENCE_COORD_SYSTEM_INDEX = 93\r\n  REFERENCE_COORD_SYSTEM_NAME  = SITE_FRAME\r\nEND_GROUP = DERIVED",
      "REFERENCE_COORD_SYSTEM_INDEX = 12\r\n  REFERENCE_COORD_SYSTEM_NAME  = SITE_FRAME\r\nEND_GROUP = DERIVED"),
     "REFERENCE_COORD_SYSTEM_NAME = SITE_FRAME(12): no transform"),
    ((f"'{XYZ_ID}.IMG'", f"'{RNG_ID}_X.IMG'"), "^IMAGE points to"),
])
def test_bad_maps_exit_2_naming_file_and_field(written, tmp_path: Path, capsys: pytest.CaptureFixture[str],  # type: ignore[no-untyped-def]
                                               edit: tuple[str, str], field: str) -> None:
    lbl = _relabelled(written, tmp_path, "SITE_FRAME", "93", lambda p: p, extra=(edit,))
    line = run_error(capsys, "inspect", str(lbl))
    assert str(lbl) in line and field in line, line


def test_a_truncated_map_exits_2(written, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    lbl = _relabelled(written, tmp_path, "SITE_FRAME", "93", lambda p: p)
    img = tmp_path / f"{XYZ_ID}.IMG"
    img.write_bytes(img.read_bytes()[:-4096])
    line = run_error(capsys, "inspect", str(lbl))
    assert str(img) in line and "truncated" in line, line


def test_a_range_map_without_its_origin_exits_2(written, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    files = written[0]
    shutil.copyfile(files.range_img, tmp_path / files.range_img.name)
    text = re.sub(r"  MSL:RANGE_ORIGIN_VECTOR[^\r]*\r\n", "", files.range_lbl.read_bytes().decode("ascii"))
    lbl = tmp_path / files.range_lbl.name
    lbl.write_bytes(text.encode("ascii"))
    line = run_error(capsys, "inspect", str(lbl))
    assert str(lbl) in line and "MSL:RANGE_ORIGIN_VECTOR" in line, line


def test_a_world_of_products_takes_the_map_for_its_left_image(written) -> None:  # type: ignore[no-untyped-def]
    """`checked_xyz_for` (a scene's `products: {left, xyz}`) pairs the map with the image it was made from and
    gives its usable site points: those written, in front of the camera within 0.25-100 m."""
    from ground.terrain_products import checked_xyz_for

    files, left, p_site, valid, _ = written
    site, usable = checked_xyz_for(left, read_terrain_product(files.xyz_lbl))
    assert usable.sum() > 0.3 * usable.size and not np.any(usable & ~valid)
    assert np.allclose(site[usable], p_site[usable], atol=1e-4)
