"""The label of a simulated Curiosity (MSL) Navcam or Hazcam EDR, as MIPL writes a real one (the sol-3423
NRB RDR in ../shared/data/realworld is the model): identification keywords, GEOMETRIC_CAMERA_MODEL in
ROVER_NAV_FRAME at the ten-element ROVER_MOTION_COUNTER, the ROVER (ROVER_NAV_FRAME in SITE_FRAME) and RSM
(RSM_HEAD_FRAME in ROVER_NAV_FRAME) coordinate systems, the derived geometry, the simulator's
SIMULATION_TRUTH group as MER products carry it, and the IMAGE object.

A real product carries the label twice, with other group names: the detached PDS3 `.LBL` writes
GEOMETRIC_CAMERA_MODEL_PARMS, ROVER_COORD_SYSTEM_PARMS, RSM_COORD_SYSTEM_PARMS, and `MSL:` before the
mission's own keywords; the ODL3 label inside the `.IMG` writes GEOMETRIC_CAMERA_MODEL,
ROVER_COORDINATE_SYSTEM, RSM_COORDINATE_SYSTEM and no namespace (`LabelStyle`). Built on
`tracker.sim.pds3_label` (pvl's PDS3 encoder).
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from typing import Any

import numpy as np

from tracker.frames import Pose, azimuth_elevation
from tracker.sim.mer_label import Items, model_items
from tracker.sim.pds3_label import Text, data_object, group, label_module, quantity, vector
from tracker.sim.pds_writer import format_local_solar_time, instrument_state, simulation_truth
from tracker.sim.render import RenderedImage

#: ROVER_MOTION_COUNTER_NAME of every MSL label (the sol-3423 RDR; `ground.msl_products.RMC_NAMES`)
RMC_NAMES = ["SITE", "DRIVE", "POSE", "ARM", "CHIMRA", "DRILL", "RSM", "HGA", "DRT", "IC"]
MISSION_NAME = "MARS SCIENCE LABORATORY"
#: per camera kind: INSTRUMENT_NAME's camera (the eye and string follow) and the DATA_SET_ID's camera
CAMERA_NAMES = {"NAV": ("NAVIGATION CAMERA", "NAVCAM"), "FHAZ": ("FRONT HAZARD AVOIDANCE CAMERA", "HAZCAM")}


@dataclass(frozen=True)
class LabelStyle:
    """The group names and keyword prefix of one of a product's two labels."""

    model: str
    rover: str
    rsm: str
    namespace: str


DETACHED = LabelStyle("GEOMETRIC_CAMERA_MODEL_PARMS", "ROVER_COORD_SYSTEM_PARMS", "RSM_COORD_SYSTEM_PARMS", "MSL:")
ATTACHED = LabelStyle("GEOMETRIC_CAMERA_MODEL", "ROVER_COORDINATE_SYSTEM", "RSM_COORDINATE_SYSTEM", "")


@dataclass(frozen=True)
class MslEdrSpec:
    """What an MSL EDR label says beyond the rendered image.

    product_id : PRODUCT_ID; instrument_id : NAV_LEFT_B, FHAZ_RIGHT_A...; kind, string : its parts;
    sol : PLANET_DAY_NUMBER; sclk_s : SPACECRAFT_CLOCK_START_COUNT; motion_counter : the ten counters;
    T_site_rover_est : the rover's own pose estimate (ROVER_NAV_FRAME in SITE_FRAME of the counter's
    SITE); T_rover_head : RSM_HEAD_FRAME in ROVER_NAV_FRAME (None: no RSM group); creation_time : UTC
    """

    product_id: str
    instrument_id: str
    kind: str
    string: str
    sol: int
    sclk_s: float
    motion_counter: tuple[int, ...]
    T_site_rover_est: Pose
    T_rover_head: Pose | None
    creation_time: datetime.datetime


def label_body(rendered: RenderedImage, spec: MslEdrSpec, style: LabelStyle) -> Any:
    """The label body of `rendered` in `style` (without the record keywords and pointer)."""
    rmc = list(spec.motion_counter)
    items: Items = [
        *_identification(rendered, spec, style),
        (style.model, group([("CALIBRATION_SOURCE_ID", "SIM"), *model_items(rendered.camera),
                             ("REFERENCE_COORD_SYSTEM_NAME", "ROVER_NAV_FRAME"),
                             ("REFERENCE_COORD_SYSTEM_INDEX", rmc)])),
        (style.rover, group([*_coordinate_system("ROVER_NAV_FRAME", rmc, spec.T_site_rover_est),
                             ("QUATERNION_MEASUREMENT_METHOD", "FINE"),
                             ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME"),
                             ("REFERENCE_COORD_SYSTEM_INDEX", rmc[0])])),
    ]
    if spec.T_rover_head is not None:
        items.append((style.rsm, group([*_coordinate_system("RSM_HEAD_FRAME", rmc, spec.T_rover_head),
                                        ("REFERENCE_COORD_SYSTEM_NAME", "ROVER_NAV_FRAME"),
                                        ("REFERENCE_COORD_SYSTEM_INDEX", rmc)])))
    items += [
        ("INSTRUMENT_STATE_PARMS", group(instrument_state(rendered))),
        ("SUBFRAME_REQUEST_PARMS", group([
            ("SOURCE_ID", "GND"), ("GROUP_APPLICABILITY_FLAG", False), ("SUBFRAME_TYPE", "NONE"),
            ("FIRST_LINE", 1), ("FIRST_LINE_SAMPLE", 1), ("LINES", rendered.image.shape[0]),
            ("LINE_SAMPLES", rendered.image.shape[1])])),
        ("ROVER_DERIVED_GEOMETRY_PARMS", group(_derived_geometry(rendered, Pose.identity(), "ROVER_NAV_FRAME", rmc))),
        ("SITE_DERIVED_GEOMETRY_PARMS", group(_derived_geometry(rendered, spec.T_site_rover_est, "SITE_FRAME",
                                                                rmc[0]))),
        ("SIMULATION_TRUTH", group(simulation_truth(rendered))),
        ("IMAGE", data_object(_image_object(rendered))),
    ]
    return label_module(items)


def _identification(rendered: RenderedImage, spec: MslEdrSpec, style: LabelStyle) -> Items:
    camera, data_set_camera = CAMERA_NAMES[spec.kind]
    items: Items = [
        (f"{style.namespace}ACTIVE_FLIGHT_STRING_ID", spec.string),
        ("COMMAND_SEQUENCE_NUMBER", int(rendered.image_index)), ("FRAME_ID", Text(rendered.eye)),
        ("FRAME_TYPE", "STEREO"), ("GEOMETRY_PROJECTION_TYPE", "RAW"), ("IMAGE_ID", Text(str(int(rendered.image_index)))),
        ("IMAGE_TYPE", "REGULAR"), ("INSTRUMENT_HOST_ID", Text("MSL")), ("INSTRUMENT_HOST_NAME", Text(MISSION_NAME)),
        ("INSTRUMENT_ID", Text(spec.instrument_id)),
        ("INSTRUMENT_NAME", Text(f"{camera} {rendered.eye} STRING {spec.string}")),
        ("INSTRUMENT_TYPE", Text("IMAGING CAMERA")),
        ("LOCAL_TRUE_SOLAR_TIME", Text(format_local_solar_time(rendered.local_solar_time_h))),
        ("MISSION_NAME", Text(MISSION_NAME)), ("PLANET_DAY_NUMBER", int(spec.sol)),
        ("PRODUCER_INSTITUTION_NAME", Text("VTT-GROUND SIMULATOR")),
        ("PRODUCT_CREATION_TIME", spec.creation_time.replace(microsecond=0, tzinfo=None)),
        ("ROVER_MOTION_COUNTER", list(spec.motion_counter)), ("ROVER_MOTION_COUNTER_NAME", RMC_NAMES),
    ]
    if rendered.solar_longitude_deg is not None:
        items.append(("SOLAR_LONGITUDE", float(rendered.solar_longitude_deg)))
    return items + [
        ("SPACECRAFT_CLOCK_START_COUNT", Text(f"{spec.sclk_s:.3f}")),
        ("SPACECRAFT_CLOCK_STOP_COUNT", Text(f"{spec.sclk_s + rendered.exposure_ms / 1e3:.3f}")),
        ("TARGET_NAME", Text("MARS")), ("TARGET_TYPE", "PLANET"),
        ("DATA_SET_ID", Text(f"MSL-M-{data_set_camera}-2-EDR-SIM-V1.0")),
        ("DATA_SET_NAME", Text(f"MSL MARS {camera} 2 EDR SIMULATED (VTT-GROUND)")),
        ("PRODUCT_ID", Text(spec.product_id)),
    ]


def _coordinate_system(name: str, rmc: list[int], T_parent_frame: Pose) -> Items:
    """A *_COORDINATE_SYSTEM group's head: the frame at `rmc` and where it lies in its reference frame
    (ORIGIN_ROTATION_QUATERNION (s, x, y, z) turns the frame's vectors into the reference frame's)."""
    return [("COORDINATE_SYSTEM_NAME", Text(name)), ("COORDINATE_SYSTEM_INDEX", rmc),
            ("COORDINATE_SYSTEM_INDEX_NAME", RMC_NAMES),
            ("ORIGIN_OFFSET_VECTOR", vector(T_parent_frame.translation_m)),
            ("ORIGIN_ROTATION_QUATERNION", vector(T_parent_frame.quaternion_sxyz)),
            ("POSITIVE_AZIMUTH_DIRECTION", "CLOCKWISE"), ("POSITIVE_ELEVATION_DIRECTION", "UP")]


def _derived_geometry(rendered: RenderedImage, T_frame_rover: Pose, frame: str, index: Any) -> Items:
    """INSTRUMENT_AZIMUTH/ELEVATION of the camera's axis and (site frame) the sun's, in `frame`."""
    az, el = azimuth_elevation(T_frame_rover.apply_vector(rendered.full_camera.A))
    items: Items = [("INSTRUMENT_AZIMUTH", quantity(float(np.degrees(az)) % 360.0, "deg")),
                    ("INSTRUMENT_ELEVATION", quantity(float(np.degrees(el)), "deg")),
                    ("REFERENCE_COORD_SYSTEM_INDEX", index), ("REFERENCE_COORD_SYSTEM_NAME", Text(frame))]
    if frame == "SITE_FRAME":
        sun_az, sun_el = rendered.sun_az_el_deg
        items += [("SOLAR_AZIMUTH", quantity(sun_az, "deg")), ("SOLAR_ELEVATION", quantity(sun_el, "deg"))]
    return items


def _image_object(rendered: RenderedImage) -> Items:
    lines, samples = rendered.image.shape
    return [("INTERCHANGE_FORMAT", "BINARY"), ("LINES", lines), ("LINE_SAMPLES", samples),
            ("SAMPLE_TYPE", "MSB_INTEGER"), ("SAMPLE_BITS", 16), ("BANDS", 1), ("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL")]
