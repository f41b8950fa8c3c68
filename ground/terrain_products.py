"""Read MER terrain RDRs registered to a left image: XYZ maps (3 bands) and range maps (1 band), PDS3.

A planner who has JPL's own XYZ (`xyl`) or range (`rnl`) products uses them instead of our stereo; the
label parsing, size limits and geometry come from `ground/products.py`, so a terrain product is read
with the same checks as the image it is registered to. Other derived maps are refused by name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ground.label_values import int_keyword, label_group, number_list
from ground.msl_products import is_msl_label
from ground.msl_xyz import map_geometry, missing_constant_object
from ground.navcam_product import NavcamProduct
from ground.pds3_label import (
    LABEL_FIRST_READ_BYTES,
    check_regular_file,
    file_size,
    is_pds3,
    label_bytes,
    parse_label,
    read_bytes,
    read_label,
)
from ground.products import (
    MAX_DECODED_PIXELS,
    MAX_IMAGE_SIDE_PX,
    camera_in_rover_frame,
    check_stored_pixels,
    label_camera_model,
    label_clock_s,
    label_image_location,
    label_motion_counter,
    label_pixel_averaging,
    label_rover_pose,
    label_subframe_origin,
)
from tracker.camera import CameraModel
from tracker.errors import ProductError
from tracker.frames import Pose, UnknownPose

TERRAIN_TYPES = {"XYZ_MAP": 3, "RANGE_MAP": 1}
#: derived maps of the MER camera SIS that are not terrain geometry this tool uses, with what they are
OTHER_DERIVED = {
    "UVW_MAP": "a surface-normal map (UVW)",
    "DISPARITY_MAP": "a stereo disparity map",
    "DISPARITY_LINE_MAP": "a stereo disparity (line) map",
    "DISPARITY_SAMPLE_MAP": "a stereo disparity (sample) map",
    "SLOPE_MAP": "a slope map",
    "REACHABILITY_MAP": "an instrument-arm reachability map",
    "ROUGHNESS_MAP": "a surface-roughness map",
    "SOLAR_ENERGY_MAP": "a solar-energy map",
}
_FRAMES = {"ROVER_FRAME": "rover", "SITE_FRAME": "site"}
#: an XYZ map and its left image are one observation: the clock within a second (as a stereo pair's
#: eyes, ground.terrain), the camera centre within 5 cm and its axis within 1 deg (a linearised model
#: keeps both; a mast that moved between the two moves them by far more)
SAME_OBSERVATION_S = 1.0
SAME_CAMERA_M = 0.05
SAME_POINTING_DEG = 1.0
_FLOAT_TYPES = {"IEEE_REAL": ">", "MAC_REAL": ">", "SUN_REAL": ">", "REAL": ">", "FLOAT": ">",
                "PC_REAL": "<"}
#: the ranges (from the left camera centre) at which a Navcam XYZ point is a measurement: nearer than
#: 0.25 m the two 45-degree fields of view 0.20 m apart do not overlap; beyond 100 m the disparity is
#: 2.4 px (f = 1220 px) and one pixel of it is 40 m of range. Points outside are not used.
MIN_XYZ_RANGE_M, MAX_XYZ_RANGE_M = 0.25, 100.0
#: the least share of a map's pixels that must hold usable points: JPL's XYZ maps of a Navcam pair and
#: this tool's own stereo cover 30-90 % of the image; under 5 % is no terrain to drive on
MIN_USABLE_FRACTION = 0.05
#: a value beyond this (metres) is no coordinate on Mars: what a byte-swapped float typically reads as
_PLAUSIBLE_M = 1e7


@dataclass(frozen=True, eq=False)
class TerrainProduct:
    """One terrain RDR, registered pixel for pixel to a left image.

    path : the file read; derived_type : XYZ_MAP or RANGE_MAP; frame : "rover" or "site" (of the values)
    values : (h, w, 3) float32 XYZ metres, or (h, w) float32 range metres, read-only; 0 where missing
    valid : (h, w) bool, pixels with data (not the MISSING_CONSTANT, finite)
    camera : the registered image's camera model in the rover frame, fitted to these pixels
    T_site_rover : the label's ROVER_COORDINATE_SYSTEM pose
    range_origin_m : RANGE_MAP only: the point ranges are measured from, in `frame`
    instrument_host_id : MER1 (Opportunity) or MER2 (Spirit); rover_motion_counter : (SITE, DRIVE, ...)
    product_id, source_product_id : this product's id and the image it was made from (if labelled)
    labelled_frame : the frame the label gives the values in, as labelled (an MSL map's values are moved from
        it into `frame` on reading, `ground.msl_xyz`); "" when it is `frame` itself
    """

    path: Path
    derived_type: str
    frame: str
    values: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    camera: CameraModel
    T_site_rover: Pose
    range_origin_m: np.ndarray | None
    instrument_host_id: str
    rover_motion_counter: tuple[int, ...]
    product_id: str
    source_product_id: str
    label: Mapping[str, Any] = field(repr=False)
    labelled_frame: str = ""

    @property
    def lines(self) -> int:
        return int(self.valid.shape[0])

    @property
    def samples(self) -> int:
        return int(self.valid.shape[1])

    def xyz_m(self, frame: str) -> np.ndarray:
        """(h, w, 3) float32 points in `frame` ("rover" or "site"), (0, 0, 0) where missing.

        A RANGE_MAP becomes points along each pixel's ray at its range from RANGE_ORIGIN_VECTOR (the left
        camera centre): p = origin + range * ray for a ray that starts there."""
        if frame not in ("rover", "site"):
            raise ProductError(f"frame {frame!r} is not allowed; allowed: rover, site")
        pts = self.values[self.valid].astype(np.float64) if self.derived_type == "XYZ_MAP" else self._range_points()
        here = self.frame
        if here != frame:
            T = self.T_site_rover if frame == "site" else self.T_site_rover.inverse()
            pts = T.apply(pts)
        out = np.zeros((self.lines, self.samples, 3), np.float32)
        out[self.valid] = pts.astype(np.float32)
        return out

    def _range_points(self) -> np.ndarray:
        """(n, 3) points of the valid pixels of a RANGE_MAP, in `frame`: on each pixel's ray (from its own
        origin, a CAHVORE's entrance pupil, C otherwise) at the labelled range from RANGE_ORIGIN_VECTOR
        (the root of |o + s d - origin| = range ahead of o; s = range where the ray starts at the origin)."""
        assert self.range_origin_m is not None
        ys, xs = np.nonzero(self.valid)
        o, d = self.camera.unproject_rays(np.stack([xs, ys], axis=1).astype(np.float64))
        if self.frame == "site":
            o, d = self.T_site_rover.apply(o), self.T_site_rover.apply_vector(d)
        r = self.values[self.valid].astype(np.float64)
        w = o - self.range_origin_m
        b = np.einsum("ij,ij->i", d, w)
        s = -b + np.sqrt(np.maximum(b * b - (np.einsum("ij,ij->i", w, w) - r * r), 0.0))
        return o + s[:, None] * d


def derived_image_type(label: Mapping[str, Any]) -> str | None:
    """DERIVED_IMAGE_PARMS DERIVED_IMAGE_TYPE of a parsed label (upper case), None when absent."""
    g = label.get("DERIVED_IMAGE_PARMS")
    if not isinstance(g, Mapping) or "DERIVED_IMAGE_TYPE" not in g:
        return None
    return str(g["DERIVED_IMAGE_TYPE"]).upper()


def refuse_other_derived(kind: str, path: Path) -> ProductError:
    """The error for a derived product that is neither an image nor a terrain map this tool reads."""
    what = OTHER_DERIVED.get(kind, "a derived map")
    return ProductError(f"{path}: DERIVED_IMAGE_TYPE = {kind}: {what}, not a terrain product this tool reads; "
                        f"allowed: {', '.join(TERRAIN_TYPES)} (terrain) or IMAGE (Navcam images)")


def is_terrain_label(path: str | Path) -> bool:
    """True when the PDS3 file's label names an XYZ_MAP or RANGE_MAP (for dispatch before reading)."""
    p = Path(path)
    label = read_label(p, what="terrain product: terrain maps are read from PDS3 RDRs")
    return derived_image_type(label) in TERRAIN_TYPES


def is_terrain_file(path: str | Path) -> bool:
    """True for a PDS3 file whose label names an XYZ_MAP or RANGE_MAP, False for anything else (an image, a
    PNG, a derived map of another kind): for commands that take an image or a terrain map."""
    p = Path(path)
    try:
        check_regular_file(p)
        head = read_bytes(p, 0, min(file_size(p), LABEL_FIRST_READ_BYTES))
        if not is_pds3(head):
            return False
        return derived_image_type(parse_label(p, label_bytes(p, head, file_size(p)))) in TERRAIN_TYPES
    except ProductError:
        return False


def terrain_summary(terrain: TerrainProduct) -> dict[str, Any]:
    """What `vtt inspect` shows of a terrain RDR: its kind, frames, size, coverage, range origin, the points'
    extent in the rover frame and the registered camera."""
    p_rover = terrain.xyz_m("rover")[terrain.valid].astype(np.float64)
    rng = np.linalg.norm(p_rover - terrain.camera.C, axis=1) if len(p_rover) else np.zeros(0)
    return {
        "path": str(terrain.path), "format": "terrain RDR", "product_id": terrain.product_id,
        "source_product_id": terrain.source_product_id, "instrument_host_id": terrain.instrument_host_id,
        "derived_image_type": terrain.derived_type, "frame": terrain.frame,
        "labelled_frame": terrain.labelled_frame or terrain.frame, "lines": terrain.lines, "samples": terrain.samples,
        "valid_fraction": float(terrain.valid.mean()),
        "range_origin_m": None if terrain.range_origin_m is None else [float(v) for v in terrain.range_origin_m],
        "range_from_camera_m": None if not len(rng) else {"min": float(rng.min()), "median": float(np.median(rng)),
                                                          "max": float(rng.max())},
        "rover_frame_extent_m": None if not len(p_rover) else {"min": p_rover.min(axis=0).tolist(),
                                                               "max": p_rover.max(axis=0).tolist()},
        "rover_motion_counter": list(terrain.rover_motion_counter), "camera_model": terrain.camera.to_dict(),
    }


def read_terrain_product(path: str | Path) -> TerrainProduct:
    """Read a terrain RDR (PDS3, IEEE reals, band sequential): MER's, or Curiosity's (detached `.LBL` or the
    `.IMG` with its own label; its frames through `ground.msl_xyz`); refuse anything else by name."""
    p = Path(path)
    label = read_label(p, what="terrain product: terrain maps are read from PDS3 RDRs")
    kind = derived_image_type(label)
    if kind is None or kind == "IMAGE":
        raise ProductError(f"{p}: not a terrain product (DERIVED_IMAGE_PARMS DERIVED_IMAGE_TYPE = "
                           f"{kind or '(missing)'}); allowed: {', '.join(TERRAIN_TYPES)}")
    if kind not in TERRAIN_TYPES:
        raise refuse_other_derived(kind, p)
    image_obj = label_group(label, "IMAGE", p)
    if is_msl_label(label):
        return _read_msl_map(p, label, kind, image_obj)
    derived = label["DERIVED_IMAGE_PARMS"]
    frame_name = str(derived.get("REFERENCE_COORD_SYSTEM_NAME", "")).upper()
    if frame_name not in _FRAMES:
        raise ProductError(f"{p}: DERIVED_IMAGE_PARMS REFERENCE_COORD_SYSTEM_NAME = {frame_name or '(missing)'}; "
                           f"allowed: {', '.join(_FRAMES)}")
    values, valid = read_map_bands(image_obj, p, label, TERRAIN_TYPES[kind])
    lines, samples = valid.shape
    if "ROVER_COORDINATE_SYSTEM" not in label and frame_name == "ROVER_FRAME":
        # terrain of a product without a rover attitude (a Perseverance raw-image record): rover frame only
        T_site_rover: Pose = UnknownPose(f"{p}: no ROVER_COORDINATE_SYSTEM group (its source gave no rover "
                                         "attitude): the map is in ROVER_FRAME and has no site-frame answer", None)
    else:
        T_site_rover = label_rover_pose(label, p)
    x0, y0 = label_subframe_origin(label, image_obj, p)
    model = label_camera_model(label, p, samples, lines)
    if str(label.get("INSTRUMENT_HOST_ID", "")).upper() != "M2020":
        # the MER 1024 x 1024 detector's check; a Perseverance source's stored pixels were checked against
        # its 5120 x 3840 detector by `ground.m2020_products` when its terrain was made
        check_stored_pixels(model, x0, y0, label_pixel_averaging(label, p), p)
    camera = camera_in_rover_frame(model, T_site_rover, p)
    origin = None
    if kind == "RANGE_MAP":
        if "RANGE_ORIGIN_VECTOR" not in derived:
            raise ProductError(f"{p}: a RANGE_MAP needs DERIVED_IMAGE_PARMS RANGE_ORIGIN_VECTOR (the point ranges "
                               "are measured from)")
        origin = np.array(number_list(derived["RANGE_ORIGIN_VECTOR"], 3,
                                       f"{p}: DERIVED_IMAGE_PARMS RANGE_ORIGIN_VECTOR"))
    return _terrain_product(p, label, kind, (values, valid), MapPlacement(_FRAMES[frame_name], camera, T_site_rover, origin))


@dataclass(frozen=True)
class MapPlacement:
    """Where a terrain map's values lie: `frame` ("rover" or "site") as labelled (`labelled_frame`, "" when
    that is `frame`), the registered camera in the rover frame, `T_site_rover`, a RANGE_MAP's origin."""

    frame: str
    camera: CameraModel
    T_site_rover: Pose
    range_origin_m: np.ndarray | None
    labelled_frame: str = ""


def _terrain_product(p: Path, label: Any, kind: str, maps: tuple[np.ndarray, np.ndarray],
                     where: MapPlacement) -> TerrainProduct:
    values, valid = maps
    values.setflags(write=False)
    valid.setflags(write=False)
    source = label.get("SOURCE_PRODUCT_ID", "")
    if isinstance(source, list | tuple):  # MIPL names every input, the left image first
        source = source[0] if source else ""
    return TerrainProduct(
        path=p, derived_type=kind, frame=where.frame, values=values, valid=valid, camera=where.camera,
        T_site_rover=where.T_site_rover, range_origin_m=where.range_origin_m,
        instrument_host_id=str(label.get("INSTRUMENT_HOST_ID", "")).upper(),
        rover_motion_counter=label_motion_counter(label, p),
        product_id=str(label.get("PRODUCT_ID", "")), source_product_id=str(source), label=label,
        labelled_frame=where.labelled_frame)


def _read_msl_map(p: Path, label: Any, kind: str, image_obj: Mapping[str, Any]) -> TerrainProduct:
    """A Curiosity XYZ or range RDR: its values moved from the labelled frame into the rover or site frame
    (`ground.msl_xyz.map_geometry`), missing pixels by the label's MISSING_CONSTANT (the data file's own
    label's where the detached label gives none)."""
    samples = int_keyword(image_obj, "LINE_SAMPLES", f"{p}: IMAGE", 1, MAX_IMAGE_SIDE_PX)
    lines = int_keyword(image_obj, "LINES", f"{p}: IMAGE", 1, MAX_IMAGE_SIDE_PX)
    geo = map_geometry(label, p, kind, samples, lines)
    values, valid = read_map_bands(image_obj, p, label, TERRAIN_TYPES[kind],
                                   missing_source=missing_constant_object(label, image_obj, p))
    if kind == "XYZ_MAP":
        values[valid] = geo.T_out_map.apply(values[valid].astype(np.float64)).astype(np.float32)
    return _terrain_product(p, label, kind, (values, valid), MapPlacement(geo.frame, geo.camera, geo.T_site_rover,
                                                                          geo.range_origin_m, str(geo.labelled_frame)))


def read_map_bands(image_obj: Mapping[str, Any], path: Path, label: Any, want_bands: int, *,
                   missing_source: Mapping[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """((h, w, 3) or (h, w) float32 values, (h, w) bool valid) of a terrain map's IMAGE object, writable;
    missing where every band equals MISSING_CONSTANT (or INVALID_CONSTANT) of `missing_source` (default:
    the IMAGE object itself; 0 where it gives none), or is not finite. `ProductError` naming the field."""
    where = f"{path}: IMAGE"
    lines = int_keyword(image_obj, "LINES", where, 1, MAX_IMAGE_SIDE_PX)
    samples = int_keyword(image_obj, "LINE_SAMPLES", where, 1, MAX_IMAGE_SIDE_PX)
    bands = int_keyword(image_obj, "BANDS", where, 1, 16, default=1)
    if bands != want_bands:
        raise ProductError(f"{where} BANDS = {bands}; a {derived_image_type(label)} has {want_bands} "
                           f"(allowed: {want_bands})")
    if lines * samples * bands > MAX_DECODED_PIXELS:
        raise ProductError(f"{where}: {lines} x {samples} x {bands} values; allowed at most {MAX_DECODED_PIXELS}")
    storage = str(image_obj.get("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL")).upper()
    if bands > 1 and storage != "BAND_SEQUENTIAL":
        raise ProductError(f"{where} BAND_STORAGE_TYPE = {storage}; allowed: BAND_SEQUENTIAL")
    dtype = _map_dtype(image_obj, where)
    data_path, offset = label_image_location(label, path)
    data_size = file_size(data_path)
    need = lines * samples * bands * dtype.itemsize
    if offset + need > data_size:
        raise ProductError(f"{data_path}: truncated: the map ({bands} bands x {lines} lines x {samples} samples x "
                           f"{8 * dtype.itemsize} bits) needs {need} bytes from byte {offset}, but the file has "
                           f"{data_size} bytes")
    flat = np.fromfile(data_path, dtype=dtype, count=lines * samples * bands, offset=offset)
    if flat.size != lines * samples * bands:
        raise ProductError(f"{data_path}: truncated while reading the map")
    _check_byte_order(flat, str(image_obj.get("SAMPLE_TYPE", "")).upper(), where)
    with np.errstate(over="ignore", invalid="ignore"):  # huge doubles become inf here, then invalid
        cube = flat.reshape(bands, lines, samples).astype(np.float32)
    src = image_obj if missing_source is None else missing_source
    is_missing = np.zeros((lines, samples), bool)
    for key in ("MISSING_CONSTANT", "INVALID_CONSTANT"):
        if key in src or key == "MISSING_CONSTANT":
            is_missing |= np.all(cube == _constant(src, key, bands, where)[:, None, None], axis=0)
    valid = np.all(np.isfinite(cube), axis=0) & ~is_missing
    values = np.where(valid[None], cube, 0.0).astype(np.float32)
    return (values.transpose(1, 2, 0).copy() if bands == 3 else values[0].copy()), valid


def _map_dtype(image_obj: Mapping[str, Any], where: str) -> np.dtype:
    bits = int_keyword(image_obj, "SAMPLE_BITS", where, 1, 64)
    sample_type = str(image_obj.get("SAMPLE_TYPE", "")).upper()
    if sample_type not in _FLOAT_TYPES or bits not in (32, 64):
        raise ProductError(f"{where} SAMPLE_TYPE = {sample_type or '(missing)'}, SAMPLE_BITS = {bits}; allowed: "
                           f"{', '.join(sorted(_FLOAT_TYPES))} with 32 or 64 bits")
    for key in ("LINE_PREFIX_BYTES", "LINE_SUFFIX_BYTES"):  # JPL's terrain maps have none
        int_keyword(image_obj, key, where, 0, 0, default=0)
    return np.dtype(f"{_FLOAT_TYPES[sample_type]}f{bits // 8}")


def _plausible_share(values: np.ndarray) -> float:
    """The share of nonzero values that could be coordinates on Mars (finite, 1e-6 .. 1e7 m in size)."""
    with np.errstate(over="ignore", invalid="ignore"):
        mag = np.abs(values.astype(np.float64))
    nonzero = mag[mag != 0]
    if nonzero.size == 0:
        return 1.0
    return float(np.mean(np.isfinite(nonzero) & (nonzero < _PLAUSIBLE_M) & (nonzero > 1e-6)))


def _check_byte_order(flat: np.ndarray, sample_type: str, where: str) -> None:
    """Refuse a map whose floats read sensibly only in the other byte order than SAMPLE_TYPE says: read
    as labelled they would be 1e30 m or 1e-40 m points that pass for terrain (or warn on stderr)."""
    sample = flat[:: max(1, flat.size // 100000)]  # a spread sample of at most ~100k values is enough
    as_labelled = _plausible_share(sample)
    if as_labelled >= 0.5:
        return
    swapped = _plausible_share(sample.view(sample.dtype.newbyteorder()))  # the same bytes, read the other way
    if swapped > 0.9:
        other = "PC_REAL (little-endian)" if _FLOAT_TYPES[sample_type] == ">" else "IEEE_REAL (big-endian)"
        raise ProductError(f"{where} SAMPLE_TYPE = {sample_type}, but the values read as coordinates only in "
                           f"the other byte order ({other}): the label does not match the data")


def checked_xyz_for(left: NavcamProduct, xyz: TerrainProduct) -> tuple[np.ndarray, np.ndarray]:
    """(site-frame points (h, w, 3) float32, usable (h, w) bool) of an XYZ map checked against the left
    image it is to be registered to, as a stereo pair is checked: the same rover (INSTRUMENT_HOST_ID),
    the same ROVER_MOTION_COUNTER and spacecraft clock where both labels give them, the image it was made
    from (SOURCE_PRODUCT_ID), the same size and camera. A point is usable when finite, in front of the
    camera and MIN_XYZ_RANGE_M..MAX_XYZ_RANGE_M from it; a map with under MIN_USABLE_FRACTION of its
    pixels usable is refused. Raises `ProductError` naming the field."""
    names = f"{xyz.path.name} and {left.path.name}"

    def differ(field: str, a: object, b: object) -> ProductError:
        return ProductError(f"{xyz.path}: {field} {a} vs {b} of the left image {left.path.name}: {names} are "
                            "not one observation")

    lh = str(left.label.get("INSTRUMENT_HOST_ID", "") if isinstance(left.label, Mapping) else "").upper()
    if lh and xyz.instrument_host_id and lh != xyz.instrument_host_id:
        raise differ("INSTRUMENT_HOST_ID", xyz.instrument_host_id, lh)
    lr = label_motion_counter(left.label, left.path)
    if lr and xyz.rover_motion_counter and lr != xyz.rover_motion_counter:
        raise differ("ROVER_MOTION_COUNTER", xyz.rover_motion_counter, lr)
    lc = label_clock_s(left.label, "SPACECRAFT_CLOCK_START_COUNT", left.path)
    xc = label_clock_s(xyz.label, "SPACECRAFT_CLOCK_START_COUNT", xyz.path)
    if lc is not None and xc is not None and abs(lc - xc) > SAME_OBSERVATION_S:
        raise differ("SPACECRAFT_CLOCK_START_COUNT", xc, lc)
    if xyz.source_product_id and left.product_id and xyz.source_product_id.upper() != left.product_id.upper():
        raise differ("SOURCE_PRODUCT_ID", _shown(xyz.source_product_id), _shown(left.product_id))
    if xyz.valid.shape != left.image.shape:
        raise differ("IMAGE LINE_SAMPLES x LINES", f"{xyz.samples} x {xyz.lines}", f"{left.samples} x {left.lines}")
    dc = float(np.linalg.norm(xyz.camera.C - left.camera.C))
    da = math.degrees(math.acos(float(np.clip(np.dot(xyz.camera.A, left.camera.A), -1.0, 1.0))))
    if dc > SAME_CAMERA_M or da > SAME_POINTING_DEG:
        raise differ("GEOMETRIC_CAMERA_MODEL", f"(centre {dc:.3f} m and axis {da:.2f} deg apart)",
                     f"(allowed {SAME_CAMERA_M} m, {SAME_POINTING_DEG} deg)")
    p_rover = xyz.xyz_m("rover").astype(np.float64)
    d = p_rover - left.camera.C
    rng = np.linalg.norm(d, axis=-1)
    usable = xyz.valid & (d @ left.camera.A > 0.0) & (rng >= MIN_XYZ_RANGE_M) & (rng <= MAX_XYZ_RANGE_M)
    share = float(usable.mean()) if usable.size else 0.0
    if share < MIN_USABLE_FRACTION:
        raise ProductError(f"{xyz.path}: IMAGE: {int(usable.sum())} of {usable.size} pixels ({100 * share:.1f} %) "
                           f"hold points in front of the camera within {MIN_XYZ_RANGE_M}-{MAX_XYZ_RANGE_M:g} m; "
                           f"allowed: at least {100 * MIN_USABLE_FRACTION:.0f} % (nothing usable to build terrain on)")
    site = xyz.xyz_m("site")
    site[~usable] = 0.0
    return site, usable


def _shown(text: str) -> str:
    return repr(text[:60]).encode("unicode_escape").decode("ascii")


def _constant(image_obj: Mapping[str, Any], key: str, bands: int, where: str) -> np.ndarray:
    """MISSING_CONSTANT or INVALID_CONSTANT: one value per band (a single value for all), 0 when absent."""
    raw = image_obj.get(key, [0.0] * bands)
    if not isinstance(raw, list | tuple):
        raw = [raw] * bands
    return np.array(number_list(list(raw), bands, f"{where} {key}"), dtype=np.float32)
