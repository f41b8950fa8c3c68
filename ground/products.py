"""Read Navcam products: PDS3 files (attached or detached label) and plain PNG/TIFF images with a sidecar YAML.

Gives the image as stored, its camera model in the rover frame, the rover pose in the site frame, the PMA
angles and the label's identification fields (`read_product`).

Conventions and assumptions (also what `tracker/sim/pds_writer.py` writes):
- The label's GEOMETRIC_CAMERA_MODEL (CAHV, CAHVOR or CAHVORE) describes the stored pixels, as MIPL
  writes it: the full-frame calibration already shifted for a subframe and scaled for pixel averaging
  (measured: a 2 x 2 averaged 512 x 512 Opportunity front Hazcam's principal point is (257.2, 254.0)).
  The reader uses it as it is. The subframe origin (IMAGE FIRST_LINE / FIRST_LINE_SAMPLE, 1-based, in
  full-resolution detector pixels; or SUBFRAME_REQUEST_PARMS when the IMAGE object does not say) and
  the averaging (INSTRUMENT_STATE_PARMS PIXEL_AVERAGING_WIDTH / HEIGHT) are read to check the label:
  the stored pixels must fit the 1024 x 1024 detector, and the model's principal point, taken back to
  detector pixels, must lie within `MAX_PRINCIPAL_POINT_OFFSET_PX` of the detector's centre (an
  averaging factor the model was not scaled for puts it hundreds of pixels away).
- ROVER_COORDINATE_SYSTEM ORIGIN_ROTATION_QUATERNION (s, x, y, z) rotates rover-frame vectors into the
  SITE_FRAME and ORIGIN_OFFSET_VECTOR is the rover origin in the site frame: together `T_site_rover`.
- A camera model given in the SITE_FRAME or LOCAL_LEVEL_FRAME is moved into the rover frame with that
  pose, so `NavcamProduct.camera` is always a rover-frame model; `label_camera` keeps it as labelled.
- Only the bytes of the label and of the image are read, and every size is checked against the file
  before any array is allocated. The label is read by `ground.pds3_label` (with its caps) and its values
  by `ground.label_values`; the label's geometry (`label_camera_model`, `label_rover_pose`, ...) is public
  here for the other PDS3 readers (terrain maps, the mission readers).
"""

from __future__ import annotations

import datetime
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ground import m2020_products, msl_products
from ground.image_header import check_decodable, read_image_header
from ground.label_values import (
    angle_deg,
    angle_rad,
    excerpt,
    int_keyword,
    is_int,
    is_pds_null,
    label_group,
    number,
    number_list,
    optional_float,
    optional_group,
    optional_int,
    require_group,
)
from ground.navcam_product import NavcamProduct
from ground.pds3_label import (
    LABEL_FIRST_READ_BYTES,
    check_regular_file,
    file_size,
    is_pds3,
    label_bytes,
    parse_label,
    read_bytes,
)
from ground.product_files import decode_with_opencv, file_beside
from tracker.camera import CAHVORE_MTYPES_ALLOWED, CameraModel, cahvore_mtype
from tracker.errors import CameraModelError, FrameError, ProductError
from tracker.frames import Pose, check_unit_quaternion
from tracker.mars import rover
from tracker.solar_time import local_solar_time_hours
from tracker.support.safe_yaml import YamlRefusedError, load_yaml_file

with warnings.catch_warnings():  # pvl 1.3 warns about its own deprecated Units class when imported
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import pvl

DETECTOR_FRAME_PX = 1024  # MER cameras: 1024 x 1024 CCDs; subframe origins count in this full frame
#: how far from the detector's centre a model's principal point (A.H, A.V in detector pixels) may be. The
#: lenses are centred on the CCDs within tens of pixels (measured: Opportunity Navcam 11 px, front Hazcam
#: 15 px, Spirit Navcam 40 px); a model left unscaled for 2 x 2 averaging, or scaled twice, lands 250 px off
MAX_PRINCIPAL_POINT_OFFSET_PX = 128.0
MAX_IMAGE_SIDE_PX = 65536
MAX_DECODED_PIXELS = 1 << 26  # 64 Mpx: a PNG/TIFF is decoded whole, so refuse what would not fit sensibly
_MAX_RECORD_BYTES = 1 << 24
_MAX_PREFIX_BYTES = 1 << 16
MAX_SIDECAR_BYTES = 1 << 16  # a sidecar holds a camera model and a pose: under 2 kB
_MAX_PIXEL_AVERAGING = 64
MAX_OFFSET_M = 2.2e7  # Mars' equatorial circumference is 21 344 km: no site offset or camera centre is farther
#: a spacecraft clock reading: the SCLK's coarse count is a 32-bit number of seconds (MER, MSL and M2020
#: labels read 1e8..8e8), given as "292280938.496" or a number, optionally after its partition ("1/...")
MAX_CLOCK_S = float(2**32)
_CLOCK_RE = re.compile(r"(?:[0-9]{1,3}/)?[0-9]{1,10}(?:\.[0-9]{1,6})?")
_CLOCK_KEYS = ("SPACECRAFT_CLOCK_START_COUNT", "SPACECRAFT_CLOCK_STOP_COUNT")
#: ROVER_MOTION_COUNTER: MER labels give 5 counters (SITE, DRIVE, IDD, PMA, HGA), MSL 10; each is a
#: non-negative integer below 2^31 (a counter of moves, never near that)
MAX_MOTION_COUNTERS = 16
MAX_MOTION_COUNT = 2**31 - 1
_IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"II*\x00", b"MM\x00*")
_MODEL_GROUPS = ("GEOMETRIC_CAMERA_MODEL", "GEOMETRIC_CAMERA_MODEL_PARMS")
_DEFAULT_COMPONENT_IDS = ("C", "A", "H", "V", "O", "R")
_SUPPORTED_MODEL_TYPES = ("CAHV", "CAHVOR", "CAHVORE")
#: the components each model type has, in label order; CAHVORE's pupil type and linearity are the scalars
#: MTYPE and MPARM (MER labels name them T and P: MODEL_COMPONENT_ID = (C,A,H,V,O,R,E,T,P))
_MODEL_COMPONENTS = {"CAHV": ("C", "A", "H", "V"), "CAHVOR": ("C", "A", "H", "V", "O", "R"),
                     "CAHVORE": ("C", "A", "H", "V", "O", "R", "E", "T", "P")}
_COMPONENT_ALIASES = {"MTYPE": "T", "MPARM": "P"}
_CAMERA_FRAMES = {"ROVER_FRAME": "rover", "SITE_FRAME": "site", "LOCAL_LEVEL_FRAME": "local_level"}

# SAMPLE_TYPE -> (numpy byte order, kind); byte order matters only for 16-bit samples.
_SAMPLE_TYPES: dict[str, tuple[str, str]] = {
    "MSB_INTEGER": (">", "i"), "INTEGER": (">", "i"), "SUN_INTEGER": (">", "i"), "MAC_INTEGER": (">", "i"),
    "LSB_INTEGER": ("<", "i"), "PC_INTEGER": ("<", "i"), "VAX_INTEGER": ("<", "i"),
    "UNSIGNED_INTEGER": (">", "u"), "MSB_UNSIGNED_INTEGER": (">", "u"),
    "SUN_UNSIGNED_INTEGER": (">", "u"), "MAC_UNSIGNED_INTEGER": (">", "u"),
    "LSB_UNSIGNED_INTEGER": ("<", "u"), "PC_UNSIGNED_INTEGER": ("<", "u"),
    "VAX_UNSIGNED_INTEGER": ("<", "u"),
}
_SAMPLE_BITS = (8, 16)


class UnsupportedCameraModelError(ProductError, CameraModelError):
    """A product whose camera model type is not one this project implements (CAHV, CAHVOR, CAHVORE)."""


# ----- entry point --------------------------------------------------------------------------------

def read_product(path: str | Path) -> NavcamProduct:
    """Read a Navcam product, dispatching on its content (not its extension).

    PDS3 (the file starts with PDS_VERSION_ID or ODL_VERSION_ID), else a PNG/JPEG with a Perseverance
    raw-image record `<stem>-metadata.json` beside it (`ground.m2020_products`), else PNG/TIFF with a
    sidecar YAML (`<image>.yaml`, e.g. `frame.png.yaml`, or `<stem>.yaml`). Raises `ProductError` naming the file and
    what is wrong with it. A Curiosity label's frames, cameras and mast are read by `ground.msl_products`.
    """
    p = Path(path)
    check_regular_file(p)
    size = file_size(p)
    if size == 0:
        raise ProductError(f"{p}: empty file (0 bytes): not a PDS3 product nor an image")
    head = read_bytes(p, 0, min(size, LABEL_FIRST_READ_BYTES))
    start = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if is_pds3(head):
        return _read_pds3(p, label_bytes(p, head, size), size)
    if start.startswith((*_IMAGE_MAGIC, m2020_products.JPEG_MAGIC)) and (meta := m2020_products.metadata_path(p)):
        return m2020_products.read_raw_image(p, head, meta)  # a Perseverance raw-image release
    if start.startswith(_IMAGE_MAGIC):
        return _read_image_with_sidecar(p, head)
    if start.startswith(b"LBLSIZE="):
        raise ProductError(f"{p}: a bare VICAR file (starts with LBLSIZE=) without a PDS3 label; "
                           "allowed: PDS3 products (PDS_VERSION_ID) or PNG/TIFF with a sidecar YAML")
    raise ProductError(f"{p}: not a PDS3 product (does not start with PDS_VERSION_ID or ODL_VERSION_ID) "
                       "nor a PNG/TIFF image")


# ----- PDS3 ---------------------------------------------------------------------------------------

def _read_pds3(path: Path, head: bytes, size: int) -> NavcamProduct:
    label = parse_label(path, head)
    derived = label.get("DERIVED_IMAGE_PARMS")
    kind = str(derived.get("DERIVED_IMAGE_TYPE", "IMAGE")).upper() if isinstance(derived, Mapping) else "IMAGE"
    if kind != "IMAGE":  # an XYZ, range or other map registered to an image: not an image itself
        raise ProductError(f"{path}: DERIVED_IMAGE_TYPE = {kind}: a derived map, not a Navcam image (XYZ_MAP and "
                           "RANGE_MAP are read as terrain: `vtt terrain`, a scene's products:)")
    image_obj = label_group(label, "IMAGE", path)
    data_path, offset = label_image_location(label, path)
    data_size = size if data_path == path else file_size(data_path)
    image = _read_image_array(image_obj, data_path, offset, data_size)
    lines, samples = image.shape

    label_motion_counter(label, path)  # refused here, before any use compares two products by them
    for key in _CLOCK_KEYS:
        label_clock_s(label, key, path)
    if msl_products.is_msl_label(label):  # Curiosity's frames, cameras and mast: ground.msl_products
        label_camera = label_camera_model(label, path, samples, lines, msl_products.LABEL_CAMERA_FRAMES)
        msl = msl_products.label_geometry(label, path, label_camera)
        T_site_rover, camera, (pma_az, pma_el) = msl.T_site_rover, msl.camera, msl.mast_az_el_rad
    else:
        T_site_rover = label_rover_pose(label, path)
        label_camera = label_camera_model(label, path, samples, lines)
        camera = camera_in_rover_frame(label_camera, T_site_rover, path)
        pma_az, pma_el = _pma_angles(label, path)
    x0, y0 = label_subframe_origin(label, image_obj, path)
    avg = label_pixel_averaging(label, path)
    check_stored_pixels(label_camera, x0, y0, avg, path)
    return NavcamProduct(
        path=path, image=image, camera=camera, T_site_rover=T_site_rover,
        pma_az_rad=pma_az, pma_el_rad=pma_el,
        instrument_az_el_deg=_instrument_az_el(label, path),
        sol=optional_int(label.get("PLANET_DAY_NUMBER"), "PLANET_DAY_NUMBER", path),
        local_true_solar_time=_checked_time(label.get("LOCAL_TRUE_SOLAR_TIME"), f"{path}: LOCAL_TRUE_SOLAR_TIME"),
        instrument_id=str(label.get("INSTRUMENT_ID", "")),
        frame_id=str(label.get("FRAME_ID", "")),
        product_id=str(label.get("PRODUCT_ID", "")),
        label=label, label_camera=label_camera,
        geometry_projection_type=str(label.get("GEOMETRY_PROJECTION_TYPE", "RAW")),
        first_line_sample=x0 + 1, first_line=y0 + 1, pixel_averaging=avg, source_format="PDS3",
        sky_optical_depth=_sky_optical_depth(label, path),
        site_latitude_deg=_site_latitude(label, path),
    )


def _site_latitude(label: Any, path: Path) -> float | None:
    truth = label.get("SIMULATION_TRUTH")
    if isinstance(truth, Mapping) and truth.get("SITE_LATITUDE") is not None:
        lat = angle_deg(truth["SITE_LATITUDE"], f"{path}: SIMULATION_TRUTH.SITE_LATITUDE")
        if not -89.0 <= lat <= 89.0:  # the scene files' range (tracker.sim.scene)
            raise ProductError(f"{path}: SIMULATION_TRUTH.SITE_LATITUDE = {lat:g}; allowed: a latitude in [-89, 89] deg")
        return lat
    host = rover(label.get("INSTRUMENT_HOST_ID"))
    return host.landing_latitude_deg if host is not None else None


def _sky_optical_depth(label: Any, path: Path) -> float | None:
    truth = label.get("SIMULATION_TRUTH")
    if not isinstance(truth, Mapping) or truth.get("SKY_OPTICAL_DEPTH") is None:
        return None
    return checked_optical_depth(truth["SKY_OPTICAL_DEPTH"], f"{path}: SIMULATION_TRUTH.SKY_OPTICAL_DEPTH")


def checked_optical_depth(v: Any, where: str) -> float:
    """A sky optical depth within the range the skylight table covers (`tracker.daylight`), else a
    `ProductError` naming `where` and the allowed range."""
    from tracker.daylight import NET_FLUX_ZENITH0_TABLE

    lo, hi = NET_FLUX_ZENITH0_TABLE[0][0], NET_FLUX_ZENITH0_TABLE[-1][0]
    tau = number(v, where)
    if not lo <= tau <= hi:
        raise ProductError(f"{where} = {tau:g}; allowed: an optical depth in [{lo:g}, {hi:g}]")
    return tau


def with_sky_optical_depth(product: NavcamProduct, tau: Any, where: str) -> NavcamProduct:
    """The product as taken under a sky of optical depth `tau`: the planner's figure for the sol (MER
    labels carry none), checked as `checked_optical_depth` (`where` names the field in the error)."""
    return replace(product, sky_optical_depth=checked_optical_depth(tau, where))


def label_image_location(label: Any, path: Path) -> tuple[Path, int]:
    """(file holding the image, byte offset of its first pixel) from the ^IMAGE pointer."""
    if "^IMAGE" not in label:
        raise ProductError(f"{path}: label has no ^IMAGE pointer: no image to read")
    ptr = label["^IMAGE"]
    data_path = path
    where: Any = ptr
    if isinstance(ptr, str):
        data_path, where = _detached_file(path, ptr), None
    elif isinstance(ptr, Sequence) and not isinstance(ptr, pvl.collections.Quantity):
        if len(ptr) != 2 or not isinstance(ptr[0], str):
            raise ProductError(f"{path}: ^IMAGE = {ptr!r}: allowed forms are n, n <BYTES>, \"file\", "
                               "(\"file\", n) and (\"file\", n <BYTES>)")
        data_path, where = _detached_file(path, ptr[0]), ptr[1]
    if where is None:
        return data_path, 0
    if isinstance(where, pvl.collections.Quantity):
        if str(where.units).upper() != "BYTES" or not is_int(where.value) or int(where.value) < 1:
            raise ProductError(f"{path}: ^IMAGE = {ptr!r}: a byte pointer must be a positive integer "
                               "with unit <BYTES> (counting from 1)")
        return data_path, int(where.value) - 1
    if not is_int(where) or int(where) < 1:
        raise ProductError(f"{path}: ^IMAGE = {ptr!r}: the record pointer must be an integer >= 1 "
                           "(records count from 1)")
    record_bytes = int_keyword(label, "RECORD_BYTES", path, 1, _MAX_RECORD_BYTES)
    return data_path, (int(where) - 1) * record_bytes


def _detached_file(label_path: Path, name: str) -> Path:
    """The data file a detached label points to, next to the label (PDS names may differ in case)."""
    if Path(name).name != name:
        raise ProductError(f"{label_path}: ^IMAGE names {name!r}; allowed: a file name in the label's folder")
    folder = label_path.parent
    candidate = folder / name
    if candidate.is_file():
        return file_beside(candidate, label_path, "^IMAGE")
    for other in folder.iterdir():
        if other.name.lower() == name.lower() and other.is_file():
            return file_beside(other, label_path, "^IMAGE")
    raise ProductError(f"{label_path}: ^IMAGE points to {name!r}, which is not in {folder}")


def _read_image_array(image_obj: Mapping[str, Any], data_path: Path, offset: int, data_size: int) -> np.ndarray:
    where = f"{data_path}: IMAGE"
    lines = int_keyword(image_obj, "LINES", where, 1, MAX_IMAGE_SIDE_PX)
    samples = int_keyword(image_obj, "LINE_SAMPLES", where, 1, MAX_IMAGE_SIDE_PX)
    bands = int_keyword(image_obj, "BANDS", where, 1, MAX_IMAGE_SIDE_PX, default=1)
    if bands != 1:
        raise ProductError(f"{where} BANDS = {bands}: only single-band images are read (allowed: 1)")
    bits = int_keyword(image_obj, "SAMPLE_BITS", where, 1, 64)
    if bits not in _SAMPLE_BITS:
        raise ProductError(f"{where} SAMPLE_BITS = {bits}; allowed: {', '.join(map(str, _SAMPLE_BITS))}")
    sample_type = str(image_obj.get("SAMPLE_TYPE", "")).upper()
    if sample_type not in _SAMPLE_TYPES:
        raise ProductError(f"{where} SAMPLE_TYPE = {sample_type or '(missing)'}; allowed: "
                           f"{', '.join(sorted(_SAMPLE_TYPES))}")
    order, kind = _SAMPLE_TYPES[sample_type]
    dtype = np.dtype(f"{order if bits > 8 else '|'}{kind}{bits // 8}")
    prefix = int_keyword(image_obj, "LINE_PREFIX_BYTES", where, 0, _MAX_PREFIX_BYTES, default=0)
    suffix = int_keyword(image_obj, "LINE_SUFFIX_BYTES", where, 0, _MAX_PREFIX_BYTES, default=0)
    row_bytes = prefix + samples * dtype.itemsize + suffix
    need = lines * row_bytes
    if offset < 0 or offset + need > data_size:
        raise ProductError(
            f"{data_path}: truncated: the image ({lines} lines x {samples} samples x {bits} bits) needs "
            f"{need} bytes from byte {offset}, but the file has {data_size} bytes")
    if prefix == 0 and suffix == 0:
        flat = np.fromfile(data_path, dtype=dtype, count=lines * samples, offset=offset)
        arr = flat.reshape(lines, samples)
    else:
        raw = np.fromfile(data_path, dtype=np.uint8, count=need, offset=offset).reshape(lines, row_bytes)
        arr = np.ascontiguousarray(raw[:, prefix: prefix + samples * dtype.itemsize]).view(dtype)
    if arr.size != lines * samples:  # the file shrank between the size check and the read
        raise ProductError(f"{data_path}: truncated while reading the image")
    out = arr.astype(dtype.newbyteorder("="), copy=False)
    out.setflags(write=False)
    return out


def label_camera_model(label: Any, path: Path, samples: int, lines: int,
                       frames: Mapping[str, str] = _CAMERA_FRAMES) -> CameraModel:
    """The label's GEOMETRIC_CAMERA_MODEL as a model of the stored samples x lines pixels, in the model
    frame `frames` names for the label's REFERENCE_COORD_SYSTEM_NAME."""
    group = next((optional_group(label, g, path) for g in _MODEL_GROUPS if g in label), None)
    if group is None:
        raise ProductError(f"{path}: label has no GEOMETRIC_CAMERA_MODEL group: the product carries no "
                           "camera model, so its pixels cannot be mapped to rays")
    where = f"{path}: GEOMETRIC_CAMERA_MODEL"
    kind = str(group.get("MODEL_TYPE", "")).upper()
    if kind not in _SUPPORTED_MODEL_TYPES:
        raise UnsupportedCameraModelError(f"{where} MODEL_TYPE = {kind or '(missing)'}; allowed: "
                                          f"{', '.join(_SUPPORTED_MODEL_TYPES)}")
    needed = _MODEL_COMPONENTS[kind]
    ids = group.get("MODEL_COMPONENT_ID", needed if kind == "CAHVORE" else _DEFAULT_COMPONENT_IDS)
    if isinstance(ids, str) or not isinstance(ids, Sequence):
        raise ProductError(f"{where} MODEL_COMPONENT_ID = {ids!r}: expected a list such as (\"C\",\"A\",...)")
    names = [_COMPONENT_ALIASES.get(str(cid).upper(), str(cid).upper()) for cid in ids]
    present = sum(1 for k in group if re.fullmatch(r"MODEL_COMPONENT_\d+", str(k)))
    if present > len(needed) or len(names) > len(needed):
        raise ProductError(f"{where}: MODEL_TYPE {kind} has {len(needed)} components ({', '.join(needed)}); the "
                           f"label gives {max(present, len(names))} (MODEL_COMPONENT_ID = {list(ids)!r})")
    keys: dict[str, str] = {}
    comps: dict[str, Any] = {}
    for i, cid in enumerate(names):
        key = f"MODEL_COMPONENT_{i + 1}"
        if key in group:
            keys[cid] = key
            comps[cid] = (number(group[key], f"{where} {key} ({cid})") if cid in ("T", "P")
                          else np.array(_offset(group[key], f"{where} {key}")))
    missing = [n for n in needed if n not in comps]
    if missing:
        raise ProductError(f"{where}: MODEL_TYPE {kind} needs components {', '.join(needed)}; missing "
                           f"{', '.join(missing)} (MODEL_COMPONENT_ID = {list(ids)!r})")
    mtype: int | None = None
    if kind == "CAHVORE":
        mtype = cahvore_mtype(comps["T"])
        if mtype is None:
            raise ProductError(f"{where} {keys['T']} (MTYPE) = {comps['T']:g}; allowed: {CAHVORE_MTYPES_ALLOWED}")
    frame_name = str(group.get("REFERENCE_COORD_SYSTEM_NAME", "")).upper()
    if frame_name not in frames:
        raise ProductError(f"{where} REFERENCE_COORD_SYSTEM_NAME = {frame_name or '(missing)'}; allowed: "
                           f"{', '.join(frames)}")
    frame = frames[frame_name]
    try:
        model = CameraModel(
            C=comps["C"], A=comps["A"], H=comps["H"], V=comps["V"], O=comps.get("O"), R=comps.get("R"),
            width_px=samples, height_px=lines, frame=frame,
            E=comps.get("E"), mtype=mtype, mparm=float(comps.get("P", 0.0)))
    except CameraModelError as err:
        field_key = keys["P"] + " (MPARM)" if "MPARM" in str(err) else f"MODEL_COMPONENT_1..{len(comps)}"
        raise ProductError(f"{where} {field_key}: invalid {kind} model: {err}") from err
    try:
        model.check_invertible()
    except CameraModelError as err:
        field_key = (keys["E"] + " (E)" if kind == "CAHVORE" and "entrance pupil" in str(err)
                     else keys.get("R", "MODEL_COMPONENT_6") + " (R)")
        raise ProductError(f"{where} {field_key}: invalid {kind} model for the {samples} x {lines} image: "
                           f"{err}") from err
    return model


def camera_in_rover_frame(model: CameraModel, T_site_rover: Pose, path: Path) -> CameraModel:
    """The model in the rover frame, using the label's own rover pose for site/local-level models."""
    if model.frame == "rover":
        return model
    T_rover_site = T_site_rover.inverse()
    if model.frame == "site":
        return model.transformed(T_rover_site, frame="rover")
    if model.frame == "local_level":  # site axes, origin at the rover origin
        T_site_ll = Pose(np.eye(3), T_site_rover.translation_m)
        return model.transformed(T_rover_site @ T_site_ll, frame="rover")
    raise ProductError(f"{path}: camera model frame {model.frame!r}; allowed: rover, site, local_level")


def label_rover_pose(label: Any, path: Path) -> Pose:
    groups = label.getall("ROVER_COORDINATE_SYSTEM") if "ROVER_COORDINATE_SYSTEM" in label else []
    for g in groups:
        require_group(g, "ROVER_COORDINATE_SYSTEM", path)
    if not groups:
        raise ProductError(f"{path}: label has no ROVER_COORDINATE_SYSTEM group: no rover pose "
                           "(ORIGIN_ROTATION_QUATERNION, ORIGIN_OFFSET_VECTOR) in the site frame")
    site = [g for g in groups if str(g.get("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME")).upper() == "SITE_FRAME"]
    if not site:
        names = [str(g.get("REFERENCE_COORD_SYSTEM_NAME")) for g in groups]
        raise ProductError(f"{path}: ROVER_COORDINATE_SYSTEM REFERENCE_COORD_SYSTEM_NAME = {', '.join(names)}; "
                           "allowed: SITE_FRAME")
    g = site[0]
    where = f"{path}: ROVER_COORDINATE_SYSTEM"
    if "ORIGIN_ROTATION_QUATERNION" not in g:
        raise ProductError(f"{where} has no ORIGIN_ROTATION_QUATERNION")
    q = number_list(g["ORIGIN_ROTATION_QUATERNION"], 4, f"{where} ORIGIN_ROTATION_QUATERNION")
    t = _offset(g.get("ORIGIN_OFFSET_VECTOR", [0.0, 0.0, 0.0]), f"{where} ORIGIN_OFFSET_VECTOR")
    try:
        return Pose.from_quaternion(check_unit_quaternion(q), t)
    except FrameError as err:
        raise ProductError(f"{where} ORIGIN_ROTATION_QUATERNION: {err}") from err


def _offset(v: Any, where: str) -> list[float]:
    """A position vector (metres) of planetary scale: finite, each component within MAX_OFFSET_M."""
    t = number_list(v, 3, where)
    if max(abs(x) for x in t) > MAX_OFFSET_M:
        raise ProductError(f"{where} has a component of {max(abs(x) for x in t):.3g} m; allowed: within "
                           f"+/- {MAX_OFFSET_M:.3g} m (Mars' circumference)")
    return t


def label_subframe_origin(label: Any, image_obj: Mapping[str, Any], path: Path) -> tuple[int, int]:
    """0-based full-frame (x0, y0) of the first stored pixel."""
    source: Mapping[str, Any] | None = None
    where = ""
    if "FIRST_LINE" in image_obj or "FIRST_LINE_SAMPLE" in image_obj:
        source, where = image_obj, f"{path}: IMAGE"
    else:
        req = optional_group(label, "SUBFRAME_REQUEST_PARMS", path)
        if req is not None and req.get("GROUP_APPLICABILITY_FLAG", True) is not False:
            source, where = req, f"{path}: SUBFRAME_REQUEST_PARMS"
    if source is None:
        return 0, 0
    fls = int_keyword(source, "FIRST_LINE_SAMPLE", where, 1, DETECTOR_FRAME_PX, default=1)
    fl = int_keyword(source, "FIRST_LINE", where, 1, DETECTOR_FRAME_PX, default=1)
    return fls - 1, fl - 1


def label_pixel_averaging(label: Any, path: Path) -> tuple[int, int]:
    for name in ("INSTRUMENT_STATE_PARMS", "IMAGE_REQUEST_PARMS"):
        g = optional_group(label, name, path)
        if g is not None and ("PIXEL_AVERAGING_WIDTH" in g or "PIXEL_AVERAGING_HEIGHT" in g):
            where = f"{path}: {name}"
            w = int_keyword(g, "PIXEL_AVERAGING_WIDTH", where, 1, _MAX_PIXEL_AVERAGING, default=1)
            h = int_keyword(g, "PIXEL_AVERAGING_HEIGHT", where, 1, _MAX_PIXEL_AVERAGING, default=1)
            return w, h
    return 1, 1


def check_stored_pixels(model: CameraModel, x0: int, y0: int, avg: tuple[int, int], where: Any) -> None:
    """Refuse a label whose subframe origin or pixel averaging disagrees with its image size or with its
    camera model (a model of the stored `model.width_px` x `model.height_px` pixels whose first pixel
    averages detector pixels from (x0, y0), 0-based): the stored pixels must fit the detector, and the
    model's principal point, taken back to detector pixels, lie near the detector's centre."""
    aw, ah = avg
    samples, lines = int(model.width_px), int(model.height_px)
    if x0 + samples * aw > DETECTOR_FRAME_PX or y0 + lines * ah > DETECTOR_FRAME_PX:
        raise ProductError(
            f"{where}: the stored image ({samples} x {lines} px, averaging {aw} x {ah}, first pixel at "
            f"sample {x0 + 1}, line {y0 + 1}) extends beyond the {DETECTOR_FRAME_PX} x "
            f"{DETECTOR_FRAME_PX} detector frame: PIXEL_AVERAGING or the subframe disagrees with the image size")
    centre = 0.5 * (DETECTOR_FRAME_PX - 1)
    hc = (model.hc + 0.5) * aw - 0.5 + x0
    vc = (model.vc + 0.5) * ah - 0.5 + y0
    off = max(abs(hc - centre), abs(vc - centre))
    if off > MAX_PRINCIPAL_POINT_OFFSET_PX:
        raise ProductError(
            f"{where}: PIXEL_AVERAGING {aw} x {ah} (first pixel at sample {x0 + 1}, line {y0 + 1}) puts the camera "
            f"model's principal point ({model.hc:.1f}, {model.vc:.1f}) px at detector pixel ({hc:.1f}, {vc:.1f}), "
            f"{off:.0f} px from the detector's centre; allowed: within {MAX_PRINCIPAL_POINT_OFFSET_PX:g} px (the "
            f"label's model describes the stored pixels: the averaging disagrees with the model)")


def _pma_angles(label: Any, path: Path) -> tuple[float | None, float | None]:
    g = optional_group(label, "PMA_ARTICULATION_STATE", path)
    if g is None or "ARTICULATION_DEVICE_ANGLE" not in g:
        return None, None
    where = f"{path}: PMA_ARTICULATION_STATE"
    values = g["ARTICULATION_DEVICE_ANGLE"]
    names = g.get("ARTICULATION_DEVICE_ANGLE_NAME", [])
    if isinstance(values, str) or not isinstance(values, Sequence):
        values = [values]
    if isinstance(names, str):
        names = [names]
    if len(names) != len(values):
        raise ProductError(f"{where}: ARTICULATION_DEVICE_ANGLE has {len(values)} values but "
                           f"ARTICULATION_DEVICE_ANGLE_NAME {len(names)} names")
    by_name = {str(n).upper(): v for n, v in zip(names, values, strict=True)}

    def angle(*keys: str) -> float | None:
        for k in keys:
            if k in by_name:
                return angle_rad(by_name[k], f"{where} ARTICULATION_DEVICE_ANGLE {k}")
        return None

    return angle("AZIMUTH-MEASURED", "AZIMUTH"), angle("ELEVATION-MEASURED", "ELEVATION")


def _instrument_az_el(label: Any, path: Path) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for frame, group in (("rover", "ROVER_DERIVED_GEOMETRY_PARMS"), ("site", "SITE_DERIVED_GEOMETRY_PARMS")):
        g = optional_group(label, group, path)
        if g is None or "INSTRUMENT_AZIMUTH" not in g or "INSTRUMENT_ELEVATION" not in g:
            continue
        # a camera off the mast (a Hazcam) has no pointing of its own: MIPL writes "NULL" for it
        if any(is_pds_null(g[k]) for k in ("INSTRUMENT_AZIMUTH", "INSTRUMENT_ELEVATION")):
            continue
        where = f"{path}: {group}"
        out[frame] = (angle_deg(g["INSTRUMENT_AZIMUTH"], f"{where} INSTRUMENT_AZIMUTH"),
                      angle_deg(g["INSTRUMENT_ELEVATION"], f"{where} INSTRUMENT_ELEVATION"))
    return out


# ----- PNG/TIFF + sidecar -------------------------------------------------------------------------

def sidecar_paths(image_path: Path) -> tuple[Path, Path]:
    """Where the sidecar YAML of an image may be: `<name>.yaml` first, then `<stem>.yaml`."""
    return image_path.with_name(image_path.name + ".yaml"), image_path.with_suffix(".yaml")


def _read_image_with_sidecar(path: Path, head: bytes) -> NavcamProduct:
    sidecar, meta = _load_sidecar(path)
    image = _decode_image(path, head)
    lines, samples = image.shape
    x0 = int_keyword(meta, "first_line_sample", str(sidecar), 1, MAX_IMAGE_SIDE_PX, default=1) - 1
    y0 = int_keyword(meta, "first_line", str(sidecar), 1, MAX_IMAGE_SIDE_PX, default=1) - 1
    avg = _sidecar_pixel_averaging(meta, sidecar)
    label_camera = _sidecar_camera(meta, sidecar, samples, lines)
    T_site_rover = _sidecar_pose(meta, sidecar)
    check_stored_pixels(label_camera, x0, y0, avg, sidecar)
    camera = camera_in_rover_frame(label_camera, T_site_rover, sidecar)
    pma = [optional_float(meta.get(k), k, sidecar) for k in ("pma_az_deg", "pma_el_deg")]
    return NavcamProduct(
        path=path, image=image, camera=camera, T_site_rover=T_site_rover,
        pma_az_rad=None if pma[0] is None else math.radians(pma[0]),
        pma_el_rad=None if pma[1] is None else math.radians(pma[1]),
        instrument_az_el_deg={},
        sol=optional_int(meta.get("sol"), "sol", sidecar),
        local_true_solar_time=_checked_time(meta.get("local_true_solar_time"), f"{sidecar}: local_true_solar_time"),
        instrument_id=str(meta.get("instrument_id", "")),
        frame_id=str(meta.get("frame_id", "")),
        product_id=str(meta.get("product_id", path.stem)),
        label=meta, label_camera=label_camera,
        geometry_projection_type=str(meta.get("geometry_projection_type", "RAW")),
        first_line_sample=x0 + 1, first_line=y0 + 1, pixel_averaging=avg, source_format="image+yaml",
    )


def _load_sidecar(path: Path) -> tuple[Path, Mapping[str, Any]]:
    """(the sidecar YAML beside the image at `path`, its mapping), read with the guarded YAML reader."""
    sidecar = next((s for s in sidecar_paths(path) if s.is_file()), None)
    if sidecar is None:
        a, b = sidecar_paths(path)
        raise ProductError(f"{path}: an image without its sidecar YAML ({a.name} or {b.name}) giving the "
                           "camera model and rover pose")
    sidecar = file_beside(sidecar, path, "sidecar")
    try:
        meta = load_yaml_file(sidecar, max_bytes=MAX_SIDECAR_BYTES, what="sidecar YAML")
    except YamlRefusedError as err:
        raise ProductError(f"unreadable sidecar YAML: {err}") from err
    if not isinstance(meta, Mapping):
        raise ProductError(f"{sidecar}: the sidecar must be a mapping with camera_model and T_site_rover")
    return sidecar, meta


def _sidecar_pixel_averaging(meta: Mapping[str, Any], sidecar: Path) -> tuple[int, int]:
    avg_raw = meta.get("pixel_averaging", [1, 1])
    avg_list = [avg_raw, avg_raw] if is_int(avg_raw) else avg_raw
    if (not isinstance(avg_list, Sequence) or len(avg_list) != 2
            or not all(is_int(a) and 1 <= int(a) <= _MAX_PIXEL_AVERAGING for a in avg_list)):
        raise ProductError(f"{sidecar}: pixel_averaging = {avg_raw!r}; allowed: an integer or [w, h] in "
                           f"1..{_MAX_PIXEL_AVERAGING}")
    return int(avg_list[0]), int(avg_list[1])


def _sidecar_camera(meta: Mapping[str, Any], sidecar: Path, samples: int, lines: int) -> CameraModel:
    """The sidecar's camera model: as a PDS label's, the model of the stored samples x lines pixels."""
    cam_dict = meta.get("camera_model", meta.get("camera"))
    if not isinstance(cam_dict, Mapping):
        raise ProductError(f"{sidecar}: no camera_model mapping (CameraModel.to_dict: type, C, A, H, V[, O, R"
                           "[, E, mtype, mparm]])")
    cam_stored = dict(cam_dict)
    for key, size in (("width_px", samples), ("height_px", lines)):
        if cam_stored.get(key, size) != size:
            raise ProductError(f"{sidecar}: camera_model {key} = {cam_stored[key]!r} but the image is {samples} x "
                               f"{lines} px: the model must describe the stored pixels (subframe and averaging "
                               "applied)")
        cam_stored[key] = size
    try:
        label_camera = CameraModel.from_dict(cam_stored)
    except (CameraModelError, TypeError, ValueError) as err:
        if isinstance(err, CameraModelError) and "not supported" in str(err):
            raise UnsupportedCameraModelError(f"{sidecar}: camera_model: {err}") from err
        raise ProductError(f"{sidecar}: camera_model: {err}") from err
    if label_camera.frame not in ("rover", "site", "local_level"):
        raise ProductError(f"{sidecar}: camera_model frame {label_camera.frame!r}; allowed: rover, site, "
                           "local_level")
    return label_camera


def _sidecar_pose(meta: Mapping[str, Any], sidecar: Path) -> Pose:
    if "T_site_rover" not in meta:
        raise ProductError(f"{sidecar}: no T_site_rover {{quaternion_sxyz, translation_m}}")
    pose_dict = meta["T_site_rover"]
    if not isinstance(pose_dict, Mapping):
        raise ProductError(f"{sidecar}: T_site_rover must be a mapping {{quaternion_sxyz, translation_m}}")
    try:
        T_site_rover = Pose.from_dict(pose_dict)
    except (FrameError, TypeError, ValueError) as err:
        raise ProductError(f"{sidecar}: T_site_rover: {err}") from err
    _offset(list(T_site_rover.translation_m), f"{sidecar}: T_site_rover translation_m")
    return T_site_rover


def _decode_image(path: Path, head: bytes) -> np.ndarray:

    header = read_image_header(path, head)
    check_decodable(path, header, max_side_px=MAX_IMAGE_SIDE_PX, max_pixels=MAX_DECODED_PIXELS)
    image = decode_with_opencv(path)
    if image.ndim != 2:
        raise ProductError(f"{path}: image has {image.shape[2]} channels; allowed: 1 (greyscale)")
    if image.shape != (header.height_px, header.width_px):
        raise ProductError(f"{path}: decoded {image.shape[1]} x {image.shape[0]} px but the header gives "
                           f"{header.width_px} x {header.height_px}: refused as inconsistent")
    if image.dtype not in (np.uint8, np.uint16):
        raise ProductError(f"{path}: image samples are {image.dtype}; allowed: uint8, uint16")
    image.setflags(write=False)
    return image


# ----- small helpers ------------------------------------------------------------------------------



def label_clock_s(label: Any, key: str, where: Any) -> float | None:
    """A SPACECRAFT_CLOCK_* count of a label (or sidecar mapping) in seconds, None when absent; refused
    (naming `where` and `key`) unless a finite, positive reading below MAX_CLOCK_S: `nan` or `inf` would
    make any two products one observation, as `abs(nan - x) > 1` is never true."""
    raw = label.get(key) if isinstance(label, Mapping) else None
    if raw is None:
        return None
    v = raw.value if isinstance(raw, pvl.collections.Quantity) else raw
    if isinstance(v, str):
        text = v.strip()
        value = float(text.rsplit("/", 1)[-1]) if _CLOCK_RE.fullmatch(text) else math.nan
    elif isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool):
        value = float(v) if not is_int(v) or abs(int(v)) <= MAX_CLOCK_S else math.inf
    else:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value < MAX_CLOCK_S):
        raise ProductError(f"{where}: {key} = {excerpt(raw)}; allowed: seconds of the spacecraft clock, a "
                           f"positive decimal number below {MAX_CLOCK_S:.0f} (such as \"292280938.496\")")
    return value


def label_motion_counter(label: Any, where: Any) -> tuple[int, ...]:
    """ROVER_MOTION_COUNTER of a label (or sidecar mapping), () when absent; refused (naming `where`) unless
    1..MAX_MOTION_COUNTERS integers in 0..MAX_MOTION_COUNT: 1.5 is refused, not truncated to 1."""
    raw = label.get("ROVER_MOTION_COUNTER") if isinstance(label, Mapping) else None
    if raw is None:
        return ()
    ok = (isinstance(raw, list | tuple) and 1 <= len(raw) <= MAX_MOTION_COUNTERS
          and all(is_int(v) and 0 <= int(v) <= MAX_MOTION_COUNT for v in raw))
    if not ok:
        raise ProductError(f"{where}: ROVER_MOTION_COUNTER = {excerpt(raw)}; allowed: a list of 1.."
                           f"{MAX_MOTION_COUNTERS} integers in 0..{MAX_MOTION_COUNT}, such as (137, 0, 0, 13, 7)")
    return tuple(int(v) for v in raw)


def site_and_drive(product: NavcamProduct) -> tuple[int, int] | None:
    """The rover position an image was taken at, as its counters: (site, drive), the first two of MER's
    and MSL's ROVER_MOTION_COUNTER or a Perseverance record's `site` and `drive`. A new site starts a new
    SITE_FRAME; None where the product gives neither."""
    if product.source_format == m2020_products.SOURCE_FORMAT:
        site, drive = product.label.get("site"), product.label.get("drive")
        return None if site is None or drive is None else (int(site), int(drive))
    counter = label_motion_counter(product.label, product.path)
    return (counter[0], counter[1]) if len(counter) >= 2 else None


def _checked_time(v: Any, where: str) -> str | None:
    """The local true solar time as text, refused unless a valid clock time (25:61:61 is not)."""
    text = _time_text(v)
    if text is not None:
        local_solar_time_hours(text, what=where, error=ProductError)
    return text


def _time_text(v: Any) -> str | None:
    """LOCAL_TRUE_SOLAR_TIME as "HH:MM:SS[.fff]" whether the label quotes it or pvl parsed a time."""
    if v is None:
        return None
    if isinstance(v, datetime.time):
        text = v.strftime("%H:%M:%S")
        return text + (f".{v.microsecond:06d}".rstrip("0") if v.microsecond else "")
    if is_int(v) and 0 <= int(v) < 86400:  # YAML 1.1 reads an unquoted 11:23:54 as base-60 seconds
        s = int(v)
        return f"{s // 3600:02d}:{s // 60 % 60:02d}:{s % 60:02d}"
    return str(v)
