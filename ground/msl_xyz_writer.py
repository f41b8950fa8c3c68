"""Write Curiosity (MSL) XYZ and range RDRs of a stereo pair, as MIPL lays them out: an `.IMG` with its own
label and the map, and the detached PDS3 `.LBL` that points into it.

The keywords are the ones `ground.msl_xyz` reads (MIPL's `PigLabelModel::setXYZ` / `setRange` and its MSL
PDS label translation): DERIVED_IMAGE_PARMS with DERIVED_IMAGE_TYPE, REFERENCE_COORD_SYSTEM_NAME / _INDEX
(SITE_FRAME of the image's site here) and RANGE_ORIGIN_VECTOR (`MSL:RANGE_ORIGIN_VECTOR` in the `.LBL`), the
IMAGE object's MISSING_CONSTANT and INVALID_CONSTANT (0.0 a band, as MIPL writes them), the left image's
camera model in ROVER_NAV_FRAME at its motion counter and ROVER_NAV_FRAME's place in SITE_FRAME. The `.IMG`
uses the ODL names (GEOMETRIC_CAMERA_MODEL, ROVER_COORDINATE_SYSTEM), the `.LBL` the archive's
(GEOMETRIC_CAMERA_MODEL_PARMS, ROVER_COORD_SYSTEM_PARMS), as in the real sol-3423 Navcam RDR. One
difference: the `.IMG`'s label starts PDS_VERSION_ID = PDS3 (the project's label layer,
`tracker.sim.pds3_label`), where MIPL's starts ODL_VERSION_ID = ODL3; both readers take either.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ground import msl_products
from ground.msl_xyz import product_id_of
from ground.navcam_product import NavcamProduct
from tracker.errors import ProductError
from tracker.frames import Pose
from tracker.sim.mer_label import Items, model_items
from tracker.sim.pds3_label import (
    attached_label,
    data_object,
    encode_label,
    group,
    label_module,
    vector,
    write_attached_product,
)
from tracker.support.atomic_file import atomic_write_bytes
from tracker.support.output_paths import output_file

MISSION_NAME = "MARS SCIENCE LABORATORY"
#: the data sets MSL's Navcam and Hazcam XYZ and range RDRs belong to (PDS Imaging Node, MSLNAV_1XXX and
#: MSLHAZ_1XXX volumes; the sol-3423 RDR's DATA_SET_ID is the Navcam one at V2.0, V1.0 the first release)
DATA_SET_IDS = {"NAV": "MSL-M-NAVCAM-5-RDR-V1.0", "FHAZ": "MSL-M-HAZCAM-5-RDR-V1.0", "RHAZ": "MSL-M-HAZCAM-5-RDR-V1.0"}
#: keywords and groups the detached `.LBL` names otherwise than the `.IMG`'s own label (MIPL's MSL PDS label
#: translation; the sol-3423 RDR's two labels)
DETACHED_NAMES = {"GEOMETRIC_CAMERA_MODEL": "GEOMETRIC_CAMERA_MODEL_PARMS",
                  "ROVER_COORDINATE_SYSTEM": "ROVER_COORD_SYSTEM_PARMS",
                  "RANGE_ORIGIN_VECTOR": "MSL:RANGE_ORIGIN_VECTOR",
                  "ACTIVE_FLIGHT_STRING_ID": "MSL:ACTIVE_FLIGHT_STRING_ID"}
MAP_FRAME = "SITE_FRAME"
_BANDS = {"XYZ_MAP": 3, "RANGE_MAP": 1}


@dataclass(frozen=True)
class MslTerrainFiles:
    """Where an MSL pair's terrain RDRs go: the XYZ and range maps, each an `.IMG` and its `.LBL`."""

    xyz_img: Path
    xyz_lbl: Path
    range_img: Path
    range_lbl: Path

    @classmethod
    def in_folder(cls, out: Path, left: NavcamProduct) -> MslTerrainFiles:
        """The files of `left`'s terrain in `out`, named by MSL's product ids (each proven inside `out`)."""
        names = [f"{product_id_of(left.product_id, kind)}{ext}" for kind in ("XYZ_MAP", "RANGE_MAP")
                 for ext in (".IMG", ".LBL")]
        return cls(*(output_file(out, n, error=ProductError) for n in names))


@dataclass(frozen=True)
class MslMap:
    """One map to write: `planes` (bands, lines, samples) metres in SITE_FRAME, of `kind` (XYZ_MAP or
    RANGE_MAP), ranges measured from `range_origin_m` (site frame; RANGE_MAP only)."""

    kind: str
    planes: np.ndarray
    range_origin_m: np.ndarray | None


def write_msl_terrain(files: MslTerrainFiles, left: NavcamProduct, right: NavcamProduct, xyz_site_m: np.ndarray,
                      valid: np.ndarray, *, creation_time: datetime.datetime | None = None) -> MslTerrainFiles:
    """Write the pair's XYZ RDR (X, Y, Z in SITE_FRAME, (0, 0, 0) where `valid` is False) and range RDR
    (distance from the left camera's C, MIPL's default range origin, 0 where missing), each atomically.

    xyz_site_m : (h, w, 3) metres, site frame, registered to the left image; valid : (h, w) bool
    """
    pts = np.where(valid[..., None], np.asarray(xyz_site_m, dtype=np.float64), 0.0)
    if pts.shape[:2] != left.image.shape or not np.all(np.isfinite(pts)):
        raise ProductError(f"the XYZ map of {left.path.name} must be finite and {left.samples} x {left.lines} px")
    origin = left.T_site_rover.apply(left.camera.C)
    rng = np.where(valid, np.linalg.norm(pts - origin, axis=-1), 0.0)
    when = creation_time if creation_time is not None else datetime.datetime.now(datetime.UTC)
    for m, img, lbl in ((MslMap("XYZ_MAP", pts.transpose(2, 0, 1), None), files.xyz_img, files.xyz_lbl),
                        (MslMap("RANGE_MAP", rng[None], origin), files.range_img, files.range_lbl)):
        _write_map(m, img, lbl, (left, right), when)
    return files


def _write_map(m: MslMap, img: Path, lbl: Path, pair: tuple[NavcamProduct, NavcamProduct],
               when: datetime.datetime) -> None:
    record_bytes = 4 * m.planes.shape[2]
    data = np.ascontiguousarray(m.planes.astype(">f4")).tobytes()
    write_attached_product(img, _body(m, pair, when, detached=False), record_bytes=record_bytes, data=data,
                           what=f"MSL {m.kind}")
    label_records = len(attached_label(_body(m, pair, when, detached=False), record_bytes=record_bytes,
                                       data_records=len(data) // record_bytes)) // record_bytes
    head: Items = [("PDS_VERSION_ID", "PDS3"), ("RECORD_TYPE", "FIXED_LENGTH"), ("RECORD_BYTES", record_bytes),
                   ("FILE_RECORDS", label_records + len(data) // record_bytes), ("LABEL_RECORDS", label_records),
                   ("^IMAGE", [img.name, label_records + 1])]
    text = encode_label(label_module([*head, *_body(m, pair, when, detached=True).items()]))
    try:
        atomic_write_bytes(lbl, text.encode("ascii"))
    except OSError as err:
        raise ProductError(f"{lbl}: cannot write the MSL {m.kind} label: {err}") from err


def _body(m: MslMap, pair: tuple[NavcamProduct, NavcamProduct], when: datetime.datetime, *, detached: bool) -> Any:
    """The label body (everything after the record keywords and the pointer) of one map."""
    left, right = pair
    label = left.label
    cam = msl_products.msl_camera(label, left.path)
    rmc = msl_products.msl_motion_counter(label, left.path)
    items: Items = [("ACTIVE_FLIGHT_STRING_ID", msl_products.flight_string(label) or cam.string),
                    ("DATA_SET_ID", DATA_SET_IDS[cam.kind]), ("FRAME_ID", cam.eye),
                    ("INSTRUMENT_HOST_ID", "MSL"), ("INSTRUMENT_ID", cam.instrument_id)]
    if left.local_true_solar_time is not None:
        items.append(("LOCAL_TRUE_SOLAR_TIME", left.local_true_solar_time))
    items.append(("MISSION_NAME", MISSION_NAME))
    if left.sol is not None:
        items.append(("PLANET_DAY_NUMBER", int(left.sol)))
    items += [("PRODUCER_INSTITUTION_NAME", "VTT-GROUND"), ("PRODUCT_CREATION_TIME", when.replace(microsecond=0)),
              ("PRODUCT_ID", product_id_of(left.product_id, m.kind)),
              ("SOURCE_PRODUCT_ID", [left.product_id, right.product_id]),
              ("ROVER_MOTION_COUNTER", list(rmc)), ("ROVER_MOTION_COUNTER_NAME", list(msl_products.RMC_NAMES))]
    clock = label.get("SPACECRAFT_CLOCK_START_COUNT")
    if clock is not None:
        items.append(("SPACECRAFT_CLOCK_START_COUNT", str(clock)))
    items += [("TARGET_NAME", "MARS"),
              ("GEOMETRIC_CAMERA_MODEL", group([*model_items(left.camera),
                                                ("REFERENCE_COORD_SYSTEM_INDEX", list(rmc)),
                                                ("REFERENCE_COORD_SYSTEM_NAME", "ROVER_NAV_FRAME")])),
              ("ROVER_COORDINATE_SYSTEM", group(_rover_nav_in_site(left.T_site_rover, rmc))),
              ("DERIVED_IMAGE_PARMS", group(_derived_image_parms(m, rmc, detached))),
              ("IMAGE", data_object(_image_object(m, left)))]
    return label_module([(DETACHED_NAMES.get(k, k) if detached else k, v) for k, v in items])


def _rover_nav_in_site(T_site_rover: Pose, rmc: tuple[int, ...]) -> Items:
    """ROVER_NAV_FRAME at `rmc` in SITE_FRAME of its SITE, as MSL labels write it (the quaternion (s, x, y, z)
    rotates ROVER_NAV_FRAME vectors into SITE_FRAME)."""
    return [("COORDINATE_SYSTEM_INDEX", list(rmc)), ("COORDINATE_SYSTEM_INDEX_NAME", list(msl_products.RMC_NAMES)),
            ("COORDINATE_SYSTEM_NAME", "ROVER_NAV_FRAME"),
            ("ORIGIN_OFFSET_VECTOR", vector(T_site_rover.translation_m)),
            ("ORIGIN_ROTATION_QUATERNION", vector(T_site_rover.quaternion_sxyz)),
            ("POSITIVE_AZIMUTH_DIRECTION", "CLOCKWISE"), ("POSITIVE_ELEVATION_DIRECTION", "UP"),
            ("REFERENCE_COORD_SYSTEM_INDEX", rmc[0]), ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME")]


def _derived_image_parms(m: MslMap, rmc: tuple[int, ...], detached: bool) -> Items:
    items: Items = [("DERIVED_IMAGE_TYPE", m.kind)]
    if m.range_origin_m is not None:
        items.append((DETACHED_NAMES["RANGE_ORIGIN_VECTOR"] if detached else "RANGE_ORIGIN_VECTOR",
                      vector(m.range_origin_m)))
    return items + [("REFERENCE_COORD_SYSTEM_INDEX", rmc[0]), ("REFERENCE_COORD_SYSTEM_NAME", MAP_FRAME)]


def _image_object(m: MslMap, left: NavcamProduct) -> Items:
    bands, lines, samples = m.planes.shape
    zero: float | list[float] = [0.0] * bands if bands > 1 else 0.0
    return [("INTERCHANGE_FORMAT", "BINARY"), ("LINES", lines), ("LINE_SAMPLES", samples),
            ("SAMPLE_TYPE", "IEEE_REAL"), ("SAMPLE_BITS", 32), ("BANDS", bands),
            ("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL"), ("FIRST_LINE", int(left.first_line)),
            ("FIRST_LINE_SAMPLE", int(left.first_line_sample)), ("INVALID_CONSTANT", zero),
            ("MISSING_CONSTANT", zero)]
