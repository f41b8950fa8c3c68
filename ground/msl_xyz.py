"""Curiosity's (MSL) XYZ and range RDRs: where a map's values lie, as an MSL label says it.

`ground.terrain_products.read_terrain_product` reads the bands of any terrain RDR and, for a label whose
INSTRUMENT_HOST_ID is MSL, takes the map's geometry from here (`map_geometry`). The layout is the one JPL's
MIPL writes (NASA-AMMOS/VICAR `vos/mars/src/sub/pig/PigLabelModel.cc`, `setXYZ` and `setRange`, used for
every mission's marsxyz / marsrange products) and JPL's Landform reads back (NASA-AMMOS/Landform,
`PDSParser.DerivedImageRefFrame`, `RangeOrigin`):
- DERIVED_IMAGE_PARMS DERIVED_IMAGE_TYPE = XYZ_MAP (3 bands: X, Y, Z) or RANGE_MAP (1 band), each a REAL
  image, with REFERENCE_COORD_SYSTEM_NAME and _INDEX naming the frame of the values (ROVER_NAV_FRAME,
  SITE_FRAME, LOCAL_LEVEL_FRAME...). The values are moved through the label's frame table
  (`ground.msl_frames`) into ROVER_NAV_FRAME at the image's motion counter, the product's rover frame, or
  kept in SITE_FRAME when the label gives them in the site of that counter: a transform, never a renaming.
- a RANGE_MAP's RANGE_ORIGIN_VECTOR (the point its ranges are measured from, MIPL's default the camera's
  C) in the same frame. MIPL's detached PDS labels write it `MSL:RANGE_ORIGIN_VECTOR` (its MSL label
  translation, the `msl` XSL of the MIPL PDS label tools), the `.IMG`'s own ODL3 label without the prefix.
- MISSING_CONSTANT (and INVALID_CONSTANT; MIPL writes 0.0 for each band) in the IMAGE object. A detached
  `.LBL`'s IMAGE object may leave them out (the real sol-3423 Navcam RDR's does; its `.IMG`'s ODL3 label
  has them), so the data file's own label is read for them then (`missing_constant_object`).
- the image's GEOMETRIC_CAMERA_MODEL(_PARMS), INSTRUMENT_ID and ROVER_MOTION_COUNTER, read as an MSL image
  label's (`ground.msl_products.label_geometry`): the map's camera model in the rover frame.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ground import msl_frames, msl_products
from ground.label_values import optional_group
from ground.msl_frames import FrameRef, frame_index, key_of, label_numbers
from ground.pds3_label import LABEL_FIRST_READ_BYTES, file_size, is_pds3, label_bytes, parse_label, read_bytes
from ground.products import label_camera_model, label_image_location
from tracker.camera import CameraModel
from tracker.errors import FrameError, ProductError
from tracker.frames import Pose

#: the frames a map's values may be labelled in: those the label's frame table can place
MAP_FRAMES = tuple(msl_products.LABEL_CAMERA_FRAMES)
#: where a RANGE_MAP's origin is written: the `.IMG`'s ODL3 label, the detached PDS `.LBL`
RANGE_ORIGIN_KEYS = ("RANGE_ORIGIN_VECTOR", "MSL:RANGE_ORIGIN_VECTOR")
#: the product type letters of MSL's product ids (NLB_<sclk>XYZ_..., ...RNG_...), as Landform maps them
PRODUCT_TYPES = {"XYZ_MAP": "XYZ", "RANGE_MAP": "RNG"}


@dataclass(frozen=True)
class MslMapGeometry:
    """Where an MSL terrain map's values lie.

    frame : "rover" (ROVER_NAV_FRAME at the image's counter) or "site" (SITE_FRAME of its SITE), the frame
        the reader gives the values in; T_out_map : maps points of the labelled frame into `frame`
    labelled_frame : the frame the label names (DERIVED_IMAGE_PARMS REFERENCE_COORD_SYSTEM_NAME, _INDEX)
    camera : the registered image's model in the rover frame; T_site_rover : ROVER_NAV_FRAME in SITE_FRAME
    range_origin_m : a RANGE_MAP's RANGE_ORIGIN_VECTOR moved into `frame` (None for an XYZ_MAP)
    """

    frame: str
    T_out_map: Pose
    labelled_frame: FrameRef
    camera: CameraModel
    T_site_rover: Pose
    range_origin_m: np.ndarray | None


def map_geometry(label: Mapping[str, Any], path: Path, kind: str, samples: int, lines: int) -> MslMapGeometry:
    """The geometry of an MSL XYZ_MAP or RANGE_MAP label of a samples x lines map; `ProductError` naming the
    file and the field (a frame not allowed or not placed by the label's groups, a missing range origin)."""
    label_camera = label_camera_model(label, path, samples, lines, msl_products.LABEL_CAMERA_FRAMES)
    geo = msl_products.label_geometry(label, path, label_camera)
    rmc = msl_products.msl_motion_counter(label, path)
    where = f"{path}: DERIVED_IMAGE_PARMS"
    derived = label["DERIVED_IMAGE_PARMS"]
    name = str(derived.get("REFERENCE_COORD_SYSTEM_NAME", "")).strip().upper()
    if name not in MAP_FRAMES:
        raise ProductError(f"{where} REFERENCE_COORD_SYSTEM_NAME = {name or '(missing)'}; allowed: "
                           f"{', '.join(MAP_FRAMES)}")
    index = frame_index(derived.get("REFERENCE_COORD_SYSTEM_INDEX"), f"{where} REFERENCE_COORD_SYSTEM_INDEX") or rmc
    labelled = key_of(name, index)
    site = key_of(msl_frames.SITE, rmc)
    frame, out = ("site", site) if labelled == site else ("rover", geo.rover_frame)
    try:
        T_out_map = geo.frames.transform(out, labelled)
    except FrameError as err:
        raise ProductError(f"{where} REFERENCE_COORD_SYSTEM_NAME = {labelled}: {err}") from err
    origin = None
    if kind == "RANGE_MAP":
        key = next((k for k in RANGE_ORIGIN_KEYS if k in derived), None)
        if key is None:
            raise ProductError(f"{where}: a RANGE_MAP needs {' or '.join(RANGE_ORIGIN_KEYS)} (the point its "
                               "ranges are measured from)")
        origin = T_out_map.apply(label_numbers(derived[key], 3, f"{where} {key}"))
    return MslMapGeometry(frame, T_out_map, labelled, geo.camera, geo.T_site_rover, origin)


def missing_constant_object(label: Mapping[str, Any], image_obj: Mapping[str, Any], path: Path) -> Mapping[str, Any]:
    """The IMAGE object that says which values are missing: the label's own when it gives MISSING_CONSTANT,
    else that of the label at the head of the file ^IMAGE points to (a detached `.LBL` of MIPL's leaves it
    to the `.IMG`'s ODL3 label), else the label's (MIPL's 0.0 then applies)."""
    if "MISSING_CONSTANT" in image_obj:
        return image_obj
    data_path, _ = label_image_location(label, path)
    if data_path == path:
        return image_obj
    size = file_size(data_path)
    head = read_bytes(data_path, 0, min(size, LABEL_FIRST_READ_BYTES))
    if not is_pds3(head):
        return image_obj
    own = optional_group(parse_label(data_path, label_bytes(data_path, head, size)), "IMAGE", data_path)
    return own if own is not None and "MISSING_CONSTANT" in own else image_obj


def product_id_of(image_product_id: str, kind: str) -> str:
    """An MSL terrain RDR's id from its image's: the three product-type letters after the clock replaced
    (NLB_701384494RAD_F0933408NCAM00200M1 -> NLB_701384494XYZ_F...), else `<id>_XYZ` / `<id>_RNG`."""
    code = PRODUCT_TYPES[kind]
    pid = image_product_id.upper()
    if len(pid) >= 17 and pid[3] == "_" and pid[4:13].isdigit() and pid[13:16].isalpha() and pid[16] == "_":
        return pid[:13] + code + pid[16:]
    return f"{pid}_{code}"
