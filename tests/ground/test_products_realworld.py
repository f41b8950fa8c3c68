"""Tests of ground.products and `vtt inspect / ray / project` on real Opportunity (MER1) products.

The front Hazcam EDR carries a CAHVORE model (general pupil, MPARM 0.37), the Navcam RDR a CAHVOR one
(../shared/data/realworld/README.md). The refusals read label-edited copies of the Hazcam written to
tmp_path: the label is edited in place and padded, so the image stays at the byte its ^IMAGE names.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from ground.products import read_product
from tests.cli_run import run_error, run_json
from tracker.camera import CameraModel
from web.cli import main

HAZCAM_NAME = "1F483288473EFFCMUFP1214L0M1.IMG"
NAVCAM_NAME = "1N546228391RADCYELP0684L0M1.IMG"
_END_RE = re.compile(rb"(?m)^END\r?$")


@pytest.fixture(scope="module")
def hazcam_path(realworld_data_dir: Path) -> Path:
    return realworld_data_dir / HAZCAM_NAME


@pytest.fixture(scope="module")
def navcam_path(realworld_data_dir: Path) -> Path:
    return realworld_data_dir / NAVCAM_NAME


def _edited_copy(src: Path, tmp_path: Path, edits: list[tuple[bytes, bytes]], name: str,
                 image: bytes | None = None) -> Path:
    """A copy of `src` with regex edits to its label (each must change it), the label padded into the spaces
    after END so every byte offset stays; `image` replaces the pixels from the ^IMAGE record on."""
    data = src.read_bytes()
    m = _END_RE.search(data)
    assert m is not None
    label = data[:m.end()]
    for pattern, repl in edits:
        new = re.sub(pattern, repl, label)
        assert new != label, pattern
        label = new
    room = len(data[m.end():]) - len(data[m.end():].lstrip(b" \r\n"))
    assert len(label) <= m.end() + room, "the edited label no longer fits before the image"
    out = label + data[len(label):] if len(label) > m.end() else label + b" " * (m.end() - len(label)) + data[m.end():]
    if image is not None:
        ptr = re.search(rb"\^IMAGE\s*=\s*(\d+)", out)
        rec = re.search(rb"RECORD_BYTES\s*=\s*(\d+)", out)
        assert ptr is not None and rec is not None
        out = out[:(int(ptr.group(1)) - 1) * int(rec.group(1))] + image
    path = tmp_path / name
    path.write_bytes(out)
    return path


# ----- the products as read -----------------------------------------------------------------------

def test_opportunity_front_hazcam_edr_reads_its_cahvore_model(hazcam_path: Path) -> None:
    p = read_product(hazcam_path)
    cam = p.camera
    assert p.instrument_id == "FRONT_HAZCAM_LEFT" and p.sol == 4000 and p.image.shape == (1024, 1024)
    assert cam.model_type == "CAHVORE" and (cam.mtype, cam.mparm) == (3, 0.37) and cam.frame == "rover"
    np.testing.assert_allclose(cam.E, (0.001442, 0.001522, 0.000483))  # type: ignore[arg-type]
    assert (cam.width_px, cam.height_px) == (1024, 1024)
    assert (cam.hc, cam.vc) == pytest.approx((496.1, 510.4), abs=0.05)  # realworld/README.md
    assert p.instrument_az_el_deg == {}  # a Hazcam off the mast: the label gives "NULL"
    assert p.site_latitude_deg == pytest.approx(-1.95)  # MER1: Meridiani


def test_opportunity_navcam_rdr_reads_as_labelled(navcam_path: Path) -> None:
    p = read_product(navcam_path)
    assert p.instrument_id == "NAVCAM_LEFT" and p.sol == 4709 and p.camera.model_type == "CAHVOR"
    assert (p.camera.hc, p.camera.vc) == pytest.approx((500.8, 502.8), abs=0.05)  # realworld/README.md
    assert (p.camera.width_px, p.camera.height_px) == (1024, 1024)


def test_hazcam_model_round_trips_over_its_whole_frame(hazcam_path: Path) -> None:
    cam = read_product(hazcam_path).camera
    g = np.linspace(-0.5, 1023.5, 33)
    px = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    origins, rays = cam.unproject_rays(px)
    for r_m in (0.1, 1.0, 30.0):
        xy, _ = cam.project(origins + r_m * rays)
        assert np.max(np.abs(xy - px)) < 1e-6


# ----- vtt inspect / ray / project --------------------------------------------------------------

def test_inspect_shows_the_cahvore_terms(capsys: pytest.CaptureFixture[str], hazcam_path: Path) -> None:
    d = run_json(capsys, "inspect", str(hazcam_path))
    cam = d["camera_model"]
    assert cam["type"] == "CAHVORE" and cam["mtype"] == 3 and cam["mparm"] == 0.37
    assert cam["E"] == [0.001442, 0.001522, 0.000483]
    assert d["instrument"] == "FRONT_HAZCAM_LEFT" and d["pixel_averaging"] == [1, 1]
    assert 120.0 < d["internals"]["hfov_deg"] < 130.0
    assert main(["inspect", str(hazcam_path)]) == 0
    text = capsys.readouterr().out
    assert re.search(r"^\s+E\s+\(0.001442, 0.001522, 0.000483\)$", text, re.M)
    assert re.search(r"^\s+mparm\s+0.37$", text, re.M)


def test_ray_reports_the_entrance_pupil_as_its_origin(capsys: pytest.CaptureFixture[str], hazcam_path: Path) -> None:
    cam = read_product(hazcam_path).camera
    o = cam.O / np.linalg.norm(cam.O)  # type: ignore[operator]
    axis_px, _ = cam.project(cam.C + 2.0 * o)
    on_axis = run_json(capsys, "ray", str(hazcam_path), "--pixel", str(axis_px[0]), str(axis_px[1]))
    np.testing.assert_allclose(on_axis["origin_m"], cam.C, atol=1e-9)
    corner = run_json(capsys, "ray", str(hazcam_path), "--pixel", "0", "0")
    shift = np.asarray(corner["origin_m"]) - cam.C
    theta = math.acos(float(np.asarray(corner["direction"]) @ o))
    assert math.degrees(theta) > 85.0
    np.testing.assert_allclose(shift, float(cam.pupil_offset_m(theta)) * o, atol=1e-9)
    assert 0.004 < float(shift @ o) < 0.005  # 4.4 mm forward of C along O
    site = run_json(capsys, "ray", str(hazcam_path), "--pixel", "0", "0", "--frame", "site")
    T = read_product(hazcam_path).T_site_rover
    np.testing.assert_allclose(site["origin_m"], T.apply(np.asarray(corner["origin_m"])), atol=1e-9)


@pytest.mark.parametrize("name", [HAZCAM_NAME, NAVCAM_NAME])
def test_project_returns_the_pixel_a_ray_was_cast_through(capsys: pytest.CaptureFixture[str],
                                                          realworld_data_dir: Path, name: str) -> None:
    path = str(realworld_data_dir / name)
    for pixel in ((100.0, 900.0), (700.25, 300.5), (1000.0, 20.0)):
        ray = run_json(capsys, "ray", path, "--pixel", *map(str, pixel))
        point = np.asarray(ray["origin_m"]) + 1.5 * np.asarray(ray["direction"])
        d = run_json(capsys, "project", path, "--point", *map(str, point))
        assert d["pixel"] == pytest.approx(pixel, abs=1e-4) and d["in_image"]  # the point printed to 1e-6 m


def test_project_refuses_a_point_behind_the_hazcam_in_one_line(capsys: pytest.CaptureFixture[str],
                                                               hazcam_path: Path) -> None:
    line = run_error(capsys, "project", str(hazcam_path), "--point", "-1", "0", "-0.3")
    assert "past the field" in line and "deg from the optical axis" in line


# ----- averaged copies: the label's model describes the stored pixels ---------------------------------

def _averaged_copy(hazcam_path: Path, tmp_path: Path, model: CameraModel, averaging: int, name: str) -> Path:
    """The Hazcam averaged 2 x 2 into 512 x 512, labelled with `model` and PIXEL_AVERAGING = `averaging`."""
    full = read_product(hazcam_path).image.astype(np.float64)
    small = np.rint(full.reshape(512, 2, 512, 2).mean(axis=(1, 3))).astype(">i2")

    def vec(v: np.ndarray) -> bytes:
        return ("(" + ",".join(f"{x:.6f}" for x in v) + ")").encode()

    edits = [(rb"(OBJECT\s+= IMAGE\r\n(?:.*\r\n)*?\s+LINES\s+=) 1024", rb"\1 512"),
             (rb"(OBJECT\s+= IMAGE\r\n(?:.*\r\n)*?\s+LINE_SAMPLES\s+=) 1024", rb"\1 512"),
             (rb"(MODEL_COMPONENT_3\s+=) \([^)]*\)", rb"\1 " + vec(model.H)),
             (rb"(MODEL_COMPONENT_4\s+=) \([^)]*\)", rb"\1 " + vec(model.V))]
    if averaging != 1:  # the real label says 1
        edits.append((rb"(PIXEL_AVERAGING_(?:HEIGHT|WIDTH)\s+=) 1", rb"\1 " + str(averaging).encode()))
    return _edited_copy(hazcam_path, tmp_path, edits, name, image=small.tobytes())


def test_averaged_hazcam_copy_reads_with_its_labels_model(tmp_path: Path, hazcam_path: Path) -> None:
    full = read_product(hazcam_path).camera
    path = _averaged_copy(hazcam_path, tmp_path, full.downsampled(2), 2, "avg.img")
    p = read_product(path)
    assert p.image.shape == (512, 512) and p.pixel_averaging == (2, 2)
    assert (p.camera.hc, p.camera.vc) == pytest.approx((247.8, 255.0), abs=0.05)  # (496.1 + 0.5) / 2 - 0.5
    # stored pixel (x, y) is the mean of full pixels 2x, 2x + 1: its ray is the full frame's at 2x + 0.5
    px = np.array([[0.0, 0.0], [100.0, 400.0], [511.0, 255.0]])
    _, rays = p.camera.unproject_rays(px)
    _, full_rays = full.unproject_rays(2.0 * px + 0.5)
    assert np.max(np.arccos(np.clip(np.einsum("ij,ij->i", rays, full_rays), -1, 1))) < 1e-5


def test_averaged_copy_with_the_full_frame_model_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                            hazcam_path: Path) -> None:
    # the label's model describes the stored pixels: a full-frame model on an averaged image is a label error
    path = _averaged_copy(hazcam_path, tmp_path, read_product(hazcam_path).camera, 2, "unscaled.img")
    line = run_error(capsys, "inspect", str(path))
    assert str(path) in line and "PIXEL_AVERAGING 2 x 2" in line and "principal point" in line


def test_averaged_copy_labelled_unaveraged_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                      hazcam_path: Path) -> None:
    path = _averaged_copy(hazcam_path, tmp_path, read_product(hazcam_path).camera.downsampled(2), 1, "as_full.img")
    line = run_error(capsys, "inspect", str(path))
    assert str(path) in line and "PIXEL_AVERAGING 1 x 1" in line and "principal point" in line


# ----- label-edited refusals --------------------------------------------------------------------------

@pytest.mark.parametrize(("edits", "match"), [
    ([(rb"(MODEL_COMPONENT_8\s+=) 3.0", rb"\1 5.0")], r"MODEL_COMPONENT_8 \(MTYPE\) = 5; allowed: 1 \(perspective\)"),
    ([(rb"(MODEL_COMPONENT_8\s+=) 3.0", rb"\1 2.5")], r"MODEL_COMPONENT_8 \(MTYPE\) = 2.5; allowed"),
    ([(rb"(MODEL_COMPONENT_9\s+=) 0.37", rb"\1 1.7")], r"MODEL_COMPONENT_9 \(MPARM\).*MPARM = 1.7; allowed: \[-1, 1\]"),
    ([(rb"(MODEL_COMPONENT_7\s+=) \([^)]*\)", rb"\1 (-0.02,0.0,0.0)")],
     r"MODEL_COMPONENT_7 \(E\).*entrance pupil [\d.]+ mm behind the camera"),
    ([(rb"MODEL_TYPE(\s+)= CAHVORE", rb"MODEL_TYPE\1= CAHVOR")],
     r"MODEL_TYPE CAHVOR has 6 components \(C, A, H, V, O, R\); the label gives 9"),
    ([(rb"MODEL_COMPONENT_ID(\s+)= \(C,A,H,V,O,R,E,T,P\)", rb"MODEL_COMPONENT_ID\1= (C,A,H,V,O,R,E)"),
      (rb"\s+MODEL_COMPONENT_8\s+= 3.0\r\n\s+MODEL_COMPONENT_9\s+= 0.37\r\n", b"\r\n")],
     r"MODEL_TYPE CAHVORE needs components C, A, H, V, O, R, E, T, P; missing T, P"),
    ([(rb"(PIXEL_AVERAGING_(?:HEIGHT|WIDTH)\s+=) 1", rb"\1 2")],
     r"averaging 2 x 2.*extends beyond the 1024 x 1024 detector frame: PIXEL_AVERAGING"),
], ids=["mtype_5", "mtype_fraction", "mparm_out_of_range", "pupil_behind", "cahvor_with_9_components",
        "cahvore_with_7_components", "averaging_beyond_the_image"])
def test_bad_hazcam_label_exits_2_naming_file_and_field(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                       hazcam_path: Path, edits, match: str) -> None:
    path = _edited_copy(hazcam_path, tmp_path, edits, "bad.img")
    line = run_error(capsys, "inspect", str(path))
    assert str(path) in line
    assert "GEOMETRIC_CAMERA_MODEL" in line or "PIXEL_AVERAGING" in line
    assert re.search(match, line), line


def test_left_only_designation_on_the_hazcam_starts_at_the_pupil(capsys: pytest.CaptureFixture[str],
                                                                hazcam_path: Path) -> None:
    # the ground-plane designation in front of the wheels: along the pixel's ray from its own pupil
    d = run_json(capsys, "designate", "--left", str(hazcam_path), "--pixel", "512", "800")
    cam = read_product(hazcam_path).camera
    origin, ray = cam.unproject_rays(np.array([512.0, 800.0]))
    assert d["method"] == "ground_plane"
    np.testing.assert_allclose(d["p_rover_m"], origin + d["range_m"] * ray, atol=1e-9)
    assert np.linalg.norm(origin - cam.C) > 1e-4  # a pupil 0.2 mm and more off C at this pixel


@pytest.mark.parametrize(("where", "name", "why"), [
    ("mer", "2n292280938effb100p0703l0m1.img", None),
    ("realworld", "1N546228391RADCYELP0684L0M1.IMG", None),
    ("mer", "2n292280938rslb100p0703l0m1.img", "a linearised image"),
    ("realworld", "1F483288473EFFCMUFP1214L0M1.IMG", "a FRONT_HAZCAM image"),
    ("realworld", "NRB_701384494RAD_F0933408NCAM00200M1.LBL", "a Curiosity image"),
    ("realworld", "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01.png", "a Perseverance image"),
])
def test_a_pick_goes_as_vtt_designate_image_only_on_a_raw_full_frame_mer_navcam(
        where: str, name: str, why: str | None, mer_data_dir: Path, realworld_data_dir: Path) -> None:
    """VTT_DESIGNATE_IMAGE carries a pixel of the MER Navcam's raw 1024 x 1024 frame and the PMA angles:
    a pick on any other image says why it cannot go in that form."""
    from ground.designate import image_form_unavailable

    product = read_product((mer_data_dir if where == "mer" else realworld_data_dir) / name)
    reason = image_form_unavailable(product)
    assert reason is None if why is None else (reason is not None and reason.startswith(why))
