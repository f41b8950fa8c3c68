"""Write simulated Navcam and Hazcam images as PDS3 products with the groups and keywords of real MER EDR labels.

The label carries what the rover knows (its ESTIMATED pose, the flight CAHVOR or CAHVORE model of the
stored pixels, PMA angles); the simulator's truth (true pose, target pixel) goes into a separate
SIMULATION_TRUTH group. The label is built on `tracker.sim.pds3_label` (pvl's PDS3 encoder).
"""

from __future__ import annotations

import datetime
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tracker.errors import ProductError
from tracker.frames import Pose, azimuth_elevation
from tracker.mars import SOL_S
from tracker.sim.mer_label import (
    MISSION_NAME,
    MOTION_COUNTER_NAMES,
    Items,
    model_items,
    rover_coordinate_system,
    rover_frame_reference,
)
from tracker.sim.pds3_label import data_object, group, label_module, quantity, vector, write_attached_product
from tracker.sim.render import RenderedImage
from tracker.solar_time import format_local_solar_time as _hhmmss
from tracker.solar_time import local_solar_time_hours

with warnings.catch_warnings():  # pvl 1.3 warns about its own deprecated Units class when imported
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import pvl

FRAME_IDS = ("LEFT", "RIGHT")
#: per instrument: INSTRUMENT_NAME (the eye follows), the DATA_SET_ID's camera, the product id's camera letter
#: (MER product ids: 1F... front Hazcam, 1R... rear Hazcam, 2N... Navcam; the digit is the rover, 1 MER1, 2 MER2)
INSTRUMENTS = {"NAVCAM": ("NAVIGATION CAMERA", "NAVCAM", "N"),
               "FRONT_HAZCAM": ("FRONT HAZARD AVOIDANCE CAMERA", "HAZCAM", "F"),
               "REAR_HAZCAM": ("REAR HAZARD AVOIDANCE CAMERA", "HAZCAM", "R")}
HOSTS = {"MER1": "MARS EXPLORATION ROVER 1", "MER2": "MARS EXPLORATION ROVER 2"}
PMA_ANGLE_NAMES = ["AZIMUTH-MEASURED", "ELEVATION-MEASURED", "AZIMUTH-REQUESTED", "ELEVATION-REQUESTED",
                   "AZIMUTH-INITIAL", "ELEVATION-INITIAL"]
PIXEL_CONVENTION = "(X, Y) = (SAMPLE, LINE), 0-BASED, (0, 0) IS THE CENTRE OF THE FIRST PIXEL"


# ----- helpers -----------------------------------------------------------------------------------
def format_local_solar_time(value: str | float | None) -> str:
    """LOCAL_TRUE_SOLAR_TIME text from 'HH:MM:SS' or hours; 'UNK' when unknown."""
    if value is None:
        return "UNK"
    if isinstance(value, str):
        local_solar_time_hours(value, what="local_solar_time", error=ProductError)
        return value.strip()
    h = float(value)
    if not 0.0 <= h < 24.0:
        raise ProductError(f"local_solar_time {h} h is out of range; allowed [0, 24)")
    return _hhmmss(h)


def _solar_time_hours(value: str | float | None) -> float:
    if value is None:
        return 12.0
    if isinstance(value, str):
        return local_solar_time_hours(value, what="local_solar_time", error=ProductError)
    return float(value)


def default_product_id(rendered: RenderedImage, frame_id: str, sol: int, local_solar_time: str | float | None,
                       site: int, drive: int) -> str:
    """A MER-style product id: <rover><camera><sclk>E{FF|SF}<site><drive>P<seq><L|R>0M1 (2N... for a MER2
    Navcam, 1F... for a MER1 front Hazcam; EFF full frame, ESF subframe)."""
    sclk = int(sol * SOL_S + _solar_time_hours(local_solar_time) / 24.0 * SOL_S) % 10**9
    kind = "ESF" if rendered.is_subframe else "EFF"
    site_code = f"{site % 100:02d}"
    drive_code = f"{drive % 100:02d}"
    seq = f"{rendered.image_index % 10000:04d}"
    rover = rendered.instrument_host_id[-1]
    cam = INSTRUMENTS[rendered.instrument][2]
    return f"{rover}{cam}{sclk:09d}{kind}{site_code}{drive_code}P{seq}{frame_id[0]}0M1"


def _site_az_el(direction_rover: np.ndarray, T_site_rover: Pose) -> tuple[float, float]:
    az, el = azimuth_elevation(T_site_rover.apply_vector(direction_rover))
    return float(np.degrees(az)) % 360.0, float(np.degrees(el))



# ----- the label -------------------------------------------------------------------------------
@dataclass(frozen=True)
class EdrSpec:
    """What an EDR label says beyond the rendered image.

    T_site_rover_est : the rover's own pose estimate, written to ROVER_COORDINATE_SYSTEM (the truth goes
        to SIMULATION_TRUTH); sol : PLANET_DAY_NUMBER (0 or more); frame_id : 'LEFT' or 'RIGHT', the
        rendered image's eye; local_solar_time : 'HH:MM:SS' or hours, None for the rendered scene's time;
    product_id : PRODUCT_ID, None for a MER-style id (`default_product_id`); site, drive :
        ROVER_MOTION_COUNTER's first two; creation_time : PRODUCT_CREATION_TIME (UTC), None for now
    """

    T_site_rover_est: Pose
    sol: int
    local_solar_time: str | float | None
    frame_id: str
    product_id: str | None = None
    site: int = 1
    drive: int = 0
    creation_time: datetime.datetime | None = None

    @property
    def motion_counter(self) -> tuple[int, ...]:
        return (int(self.site), int(self.drive), 0, 0, 0)

    def resolved(self, rendered: RenderedImage) -> EdrSpec:
        """This spec checked against `rendered`, with its defaults filled in."""
        fid = str(self.frame_id).upper()
        if fid not in FRAME_IDS:
            raise ProductError(f"frame_id {self.frame_id!r} is not allowed; allowed: {', '.join(FRAME_IDS)}")
        if fid != rendered.eye:
            raise ProductError(f"frame_id {fid} does not match the rendered image's eye {rendered.eye}")
        if int(self.sol) < 0:
            raise ProductError(f"sol {self.sol} is not allowed; allowed: 0 or more")
        lst = self.local_solar_time if self.local_solar_time is not None else rendered.local_solar_time_h
        pid = self.product_id if self.product_id is not None else default_product_id(
            rendered, fid, int(self.sol), lst, self.site, self.drive)
        when = self.creation_time if self.creation_time is not None else datetime.datetime.now(datetime.UTC)
        return replace(self, sol=int(self.sol), local_solar_time=lst, frame_id=fid, product_id=pid,
                       site=int(self.site), drive=int(self.drive), creation_time=when)


def build_label(rendered: RenderedImage, spec: EdrSpec) -> pvl.PVLModule:
    """The label body of `rendered` (without the record keywords `pds3_label` adds), as MER EDRs order it."""
    spec = spec.resolved(rendered)
    rmc = spec.motion_counter
    x0, y0 = rendered.first_pixel_xy
    is_sub = rendered.is_subframe
    return label_module([
        *_identification(rendered, spec),
        # as MIPL writes it: the model of the stored pixels (the full-frame calibration shifted for the subframe)
        ("GEOMETRIC_CAMERA_MODEL", group([("CALIBRATION_SOURCE_ID", "SIM"), *model_items(rendered.camera),
                                          ("FILTER_NAME", "NONE"), *rover_frame_reference(rmc)])),
        ("ROVER_COORDINATE_SYSTEM", group(rover_coordinate_system(spec.T_site_rover_est, rmc,
                                                                  quaternion_method="FINE"))),
        ("PMA_ARTICULATION_STATE", group(_pma_state(rendered))),
        ("OBSERVATION_REQUEST_PARMS", group(_observation_request(rendered, spec.frame_id))),
        ("SUBFRAME_REQUEST_PARMS", group([
            ("SOURCE_ID", "GROUND COMMANDED"), ("GROUP_APPLICABILITY_FLAG", is_sub),
            ("SUBFRAME_TYPE", "GROUND COMMANDED" if is_sub else "NONE"),
            ("FIRST_LINE", y0 + 1), ("FIRST_LINE_SAMPLE", x0 + 1),
            ("LINES", rendered.image.shape[0]), ("LINE_SAMPLES", rendered.image.shape[1])])),
        ("INSTRUMENT_STATE_PARMS", group(instrument_state(rendered))),
        ("ROVER_DERIVED_GEOMETRY_PARMS", group(_rover_derived_geometry(rendered, rmc))),
        ("SITE_DERIVED_GEOMETRY_PARMS", group(_site_derived_geometry(rendered, spec))),
        ("SIMULATION_TRUTH", group(simulation_truth(rendered))),
        ("IMAGE", data_object(_image_object(rendered))),
    ])


def _identification(rendered: RenderedImage, spec: EdrSpec) -> Items:
    """The label's top-level identification keywords."""
    if rendered.instrument not in INSTRUMENTS or rendered.instrument_host_id not in HOSTS:
        raise ProductError(f"instrument {rendered.instrument!r} on {rendered.instrument_host_id!r} is not allowed; "
                           f"allowed: {', '.join(INSTRUMENTS)} on {', '.join(HOSTS)}")
    inst_name, inst_set, _ = INSTRUMENTS[rendered.instrument]
    host, eye = rendered.instrument_host_id, spec.frame_id
    when = spec.creation_time or datetime.datetime.now(datetime.UTC)  # set by `EdrSpec.resolved`
    items: Items = [
        ("DATA_SET_ID", f"{host}-M-{inst_set}-2-EDR-SIM-V1.0"),
        ("DATA_SET_NAME", f"MER {host[-1]} MARS {inst_name} EDR SIMULATED (VTT-GROUND)"),
        ("COMMAND_SEQUENCE_NUMBER", int(rendered.image_index)), ("FRAME_ID", eye), ("FRAME_TYPE", "STEREO"),
        ("GEOMETRY_PROJECTION_TYPE", "RAW"), ("IMAGE_ID", str(int(rendered.image_index))),
        ("IMAGE_TYPE", "REGULAR"), ("INSTRUMENT_HOST_ID", host), ("INSTRUMENT_HOST_NAME", HOSTS[host]),
        ("INSTRUMENT_ID", f"{rendered.instrument}_{eye}"), ("INSTRUMENT_NAME", f"{inst_name} {eye}"),
        ("INSTRUMENT_TYPE", "IMAGING CAMERA"),
        ("LOCAL_TRUE_SOLAR_TIME", format_local_solar_time(spec.local_solar_time)),
        ("MISSION_NAME", MISSION_NAME), ("PLANET_DAY_NUMBER", int(spec.sol)),
        ("PRODUCER_INSTITUTION_NAME", "VTT-GROUND SIMULATOR"),
        ("PRODUCT_CREATION_TIME", when.replace(microsecond=0)),
        ("PRODUCT_ID", spec.product_id),
    ]
    if rendered.solar_longitude_deg is not None:  # as the real MER labels give it
        items.append(("SOLAR_LONGITUDE", float(rendered.solar_longitude_deg)))
    return items + [("ROVER_MOTION_COUNTER", list(spec.motion_counter)),
                    ("ROVER_MOTION_COUNTER_NAME", MOTION_COUNTER_NAMES),
                    ("TARGET_NAME", "MARS"), ("TARGET_TYPE", "PLANET")]


def _pma_state(rendered: RenderedImage) -> Items:
    az, el = rendered.az_rad, rendered.el_rad
    return [("ARTICULATION_DEVICE_ID", "PMA"), ("ARTICULATION_DEVICE_NAME", "PANCAM MAST ASSEMBLY"),
            ("ARTICULATION_DEVICE_ANGLE", vector([az, el, az, el, az, el], "rad")),
            ("ARTICULATION_DEVICE_ANGLE_NAME", PMA_ANGLE_NAMES), ("ARTICULATION_DEVICE_MODE", "DEPLOYED")]


def _observation_request(rendered: RenderedImage, eye: str) -> Items:
    return [("SOURCE_ID", "GROUND COMMANDED"), ("COMMAND_INSTRUMENT_ID", f"{rendered.instrument}_{eye}"),
            ("AUTO_EXPOSURE_DATA_CUT", int(round(rendered.auto_exposure_dn))), ("AUTO_EXPOSURE_PERCENT", 5.0),
            ("AUTO_EXPOSURE_PIXEL_FRACTION", 1.0), ("EXPOSURE_TYPE", "AUTO"), ("EXPOSURE_SCALE_FACTOR", 1.0),
            ("INSTRUMENT_COORDINATE", vector([rendered.az_rad, rendered.el_rad], "rad")),
            ("INSTRUMENT_COORDINATE_ID", "PMA AZEL")]


def instrument_state(rendered: RenderedImage) -> Items:
    full = rendered.full_camera
    internals = full.internals()
    return [("AZIMUTH_FOV", quantity(np.degrees(internals.hfov_rad), "deg")),
            ("ELEVATION_FOV", quantity(np.degrees(internals.vfov_rad), "deg")),
            ("DETECTOR_FIRST_LINE", 1), ("DETECTOR_LINES", full.height_px),
            ("EXPOSURE_DURATION", quantity(rendered.exposure_ms, "ms")),
            ("INSTRUMENT_MODE_ID", "SUB_FRAME" if rendered.is_subframe else "FULL_FRAME"),
            ("PIXEL_AVERAGING_HEIGHT", 1), ("PIXEL_AVERAGING_WIDTH", 1),
            ("SAMPLE_BIT_METHOD", "NONE"), ("SAMPLE_BIT_MODE_ID", "NONE")]


def _rover_derived_geometry(rendered: RenderedImage, rmc: tuple[int, ...]) -> Items:
    rover_az, rover_el = azimuth_elevation(rendered.full_camera.A)
    return [("INSTRUMENT_AZIMUTH", quantity(float(np.degrees(rover_az)) % 360.0, "deg")),
            ("INSTRUMENT_ELEVATION", quantity(float(np.degrees(rover_el)), "deg")), *rover_frame_reference(rmc)]


def _site_derived_geometry(rendered: RenderedImage, spec: EdrSpec) -> Items:
    site_az, site_el = _site_az_el(rendered.full_camera.A, spec.T_site_rover_est)
    sun_az, sun_el = rendered.sun_az_el_deg
    return [("INSTRUMENT_AZIMUTH", quantity(site_az, "deg")), ("INSTRUMENT_ELEVATION", quantity(site_el, "deg")),
            ("REFERENCE_COORD_SYSTEM_INDEX", int(spec.site)), ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME"),
            ("SOLAR_AZIMUTH", quantity(sun_az, "deg")), ("SOLAR_ELEVATION", quantity(sun_el, "deg"))]


def simulation_truth(rendered: RenderedImage) -> Items:
    """The simulator's truth: the true pose, the scene and sky, the target and the camera that really took
    the pixels (true calibration and head angles; rover frame, this product's pixels)."""
    truth, T_true = rendered.truth, rendered.T_site_rover_true
    items: Items = [
        ("SCENE_NAME", rendered.scene_name or "UNK"), ("SCENE_SEED", int(rendered.scene_seed)),
        ("IMAGE_INDEX", int(rendered.image_index)),
        ("ROVER_TRUE_OFFSET_VECTOR", vector(T_true.translation_m)),
        ("ROVER_TRUE_ROTATION_QUATERNION", vector(T_true.quaternion_sxyz)),
        ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME"), ("EXPOSURE_SCALE_DN", float(rendered.exposure)),
        # the sky the scene lit it by (real labels carry no optical depth: a planner gives the sol's)
        ("SKY_OPTICAL_DEPTH", float(rendered.sky_optical_depth)),
    ]
    if rendered.site_latitude_deg is not None:  # real labels carry none: readers take the rover's landing site
        items.append(("SITE_LATITUDE", quantity(rendered.site_latitude_deg, "deg")))
    if truth.target_xy_px is not None:
        x0, y0 = rendered.first_pixel_xy
        txy = truth.target_xy_px
        items += [("TARGET_PIXEL_XY", vector(txy)), ("TARGET_FULL_FRAME_PIXEL_XY", vector([txy[0] + x0, txy[1] + y0])),
                  ("TARGET_RANGE", quantity(float(truth.target_range_m or 0.0), "m"))]
    else:
        items.append(("TARGET_PIXEL_XY", "N/A"))
    items.append(("TARGET_PIXEL_COUNT", int(np.count_nonzero(truth.target_mask))))
    if truth.camera is not None:
        items += model_items(truth.camera, prefix="TRUE_")
    return items + [("PIXEL_CONVENTION", PIXEL_CONVENTION)]


def _image_object(rendered: RenderedImage) -> Items:
    vals = np.asarray(rendered.image).astype(np.float64)
    lines, samples = vals.shape
    x0, y0 = rendered.first_pixel_xy
    return [("INTERCHANGE_FORMAT", "BINARY"), ("LINES", lines), ("LINE_SAMPLES", samples),
            ("SAMPLE_TYPE", "MSB_INTEGER"), ("SAMPLE_BITS", 16), ("BANDS", 1),
            ("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL"), ("CHECKSUM", float(vals.sum())),
            ("FIRST_LINE", y0 + 1), ("FIRST_LINE_SAMPLE", x0 + 1), ("INVALID_CONSTANT", 0.0),
            ("MAXIMUM", float(vals.max())), ("MEAN", round(float(vals.mean()), 4)),
            ("MEDIAN", float(np.median(vals))), ("MINIMUM", float(vals.min())), ("MISSING_CONSTANT", 0.0),
            ("SAMPLE_BIT_MASK", 0b0000111111111111),  # 12-bit samples (MER labels write it 2#0000111111111111#)
            ("STANDARD_DEVIATION", round(float(vals.std()), 4))]


# ----- the writer -------------------------------------------------------------------------------
def write_product(path: str | Path, rendered: RenderedImage, spec: EdrSpec) -> Path:
    """Write `rendered` as an attached-label PDS3 product (16-bit MSB) at `path`, atomically, its label
    saying what `spec` gives (see `EdrSpec`). Returns the path written."""
    img = np.asarray(rendered.image)
    if img.ndim != 2 or img.dtype != np.uint16:
        raise ProductError(f"rendered image must be (lines, samples) uint16, got {img.dtype} {img.shape}")
    return write_attached_product(path, build_label(rendered, spec), record_bytes=2 * img.shape[1],
                                  data=np.ascontiguousarray(img.astype(">i2")).tobytes(), what="product")
