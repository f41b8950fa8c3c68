"""`vtt` subcommands of the ground package: `inspect`, `project` and `ray` on a Navcam product.

`register` adds one command per `_add_*` function; other ground commands (`designate`, `track`) live
in their own `*_cli` modules, which `web.cli` registers itself.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ground import m2020_products, msl_products
from ground.products import NavcamProduct, read_product
from ground.terrain_products import is_terrain_file, read_terrain_product, terrain_summary
from tracker.camera import CameraModel
from tracker.errors import CameraModelError
from tracker.frames import Pose, UnknownPose, azimuth_elevation
from tracker.support.cli_output import emit, json_option

_FRAMES = ("rover", "site")


def register(subparsers: argparse._SubParsersAction) -> None:
    for add in (_add_inspect, _add_project, _add_ray):
        add(subparsers)


def _command(subparsers: argparse._SubParsersAction, name: str, help_text: str,
             handler: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(name, parents=[json_option()], help=help_text, description=help_text)
    parser.add_argument("file", metavar="FILE", help="PDS3 Navcam product (.img), or PNG/TIFF with a sidecar YAML")
    parser.set_defaults(func=handler)
    return parser


def _add_frame_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--frame", choices=_FRAMES, default="rover",
                        help=f"frame of the {what} (default: rover; site uses the product's T_site_rover)")


# ----- inspect ------------------------------------------------------------------------------------

def _add_inspect(subparsers: argparse._SubParsersAction) -> None:
    _command(subparsers, "inspect", "show a product's instrument, sol, size, camera model and pose",
             _run_inspect)


def inspect_summary(product: NavcamProduct) -> dict[str, Any]:
    """What `vtt inspect --json` prints: identification, size, camera model and pointing of a product."""
    cam = product.camera
    pma_az, pma_el = product.pma_az_el_deg
    az_el = product.instrument_az_el_deg
    return {
        "path": str(product.path),
        "format": product.source_format,
        "product_id": product.product_id,
        "instrument": product.instrument_id,
        "frame_id": product.frame_id,
        "sol": product.sol,
        "local_true_solar_time": product.local_true_solar_time,
        "lines": product.lines,
        "samples": product.samples,
        "sample_dtype": str(product.image.dtype),
        "geometry_projection_type": product.geometry_projection_type,
        "is_linearized": product.is_linearized,
        "first_line_sample": product.first_line_sample,
        "first_line": product.first_line,
        "pixel_averaging": list(product.pixel_averaging),
        "camera_model": cam.to_dict(),
        "label_camera_frame": product.label_camera.frame,
        "internals": cam.internals().to_dict(),
        "T_site_rover": _pose_summary(product.T_site_rover),
        "pma_az_deg": pma_az,
        "pma_el_deg": pma_el,
        "instrument_azimuth_deg": {f: az_el[f][0] if f in az_el else None for f in _FRAMES},
        "instrument_elevation_deg": {f: az_el[f][1] if f in az_el else None for f in _FRAMES},
        "raw_image_record": (m2020_products.record_summary(product.label)
                             if product.source_format == m2020_products.SOURCE_FORMAT else None),
        "msl_label": msl_products.label_summary(product) if msl_products.is_msl_label(product.label) else None,
    }


def _pose_summary(T: Pose) -> dict[str, Any]:
    """A pose as `to_dict` gives it; one the product does not carry says why, with what part is known."""
    if isinstance(T, UnknownPose):
        t = T.known_translation_m
        return {"quaternion_sxyz": None, "translation_m": None if t is None else [float(x) for x in t],
                "unknown": T.reason}
    return T.to_dict()


def _run_inspect(args: argparse.Namespace) -> int:
    if is_terrain_file(args.file):  # an XYZ or range RDR (MER's or MSL's): its map, not an image
        terrain = terrain_summary(read_terrain_product(args.file))
        emit(terrain, args.json, rows=[(k, v) for k, v in terrain.items() if k != "camera_model"])
        return 0
    product = read_product(args.file)
    data = inspect_summary(product)
    cam = data["camera_model"]
    rows: list[tuple[str, Any]] = [
        ("file", data["path"]),
        ("product", data["product_id"]),
        ("instrument", f"{data['instrument']} ({data['frame_id']})"),
        ("sol", data["sol"]),
        ("local true solar time", data["local_true_solar_time"]),
        ("size (samples x lines)", f"{data['samples']} x {data['lines']} {data['sample_dtype']}"),
        ("geometry", data["geometry_projection_type"]),
        ("first pixel (sample, line)", (data["first_line_sample"], data["first_line"])),
        ("pixel averaging", tuple(data["pixel_averaging"])),
        ("camera model", f"{cam['type']}, {cam['frame']} frame (labelled in {data['label_camera_frame']})"),
    ]
    rows += [(f"  {k}", cam[k]) for k in ("C", "A", "H", "V", "O", "R", "E", "mtype", "mparm") if k in cam]
    rows += [(f"  {k}", v) for k, v in data["internals"].items()]
    rows += [
        ("T_site_rover quaternion (s,x,y,z)", data["T_site_rover"]["quaternion_sxyz"]),
        ("T_site_rover translation (m)", data["T_site_rover"]["translation_m"]),
        ("PMA az / el (deg)", (data["pma_az_deg"], data["pma_el_deg"])),
    ]
    if "unknown" in data["T_site_rover"]:
        rows.append(("T_site_rover", f"unknown: {data['T_site_rover']['unknown']}"))
    record = data["raw_image_record"]
    if record is not None:
        rows += [(f"record {k}", v) for k, v in record.items() if k != "not_in_record"]
        rows += [("not in the record", v) for v in record["not_in_record"]]
    msl = data["msl_label"]
    if msl is not None:
        rows += [(f"MSL {k}", v) for k, v in msl.items() if k != "frames_T_rover_frame"]
        rows += [(f"MSL T_rover_frame {name}", T.get("translation_m", T.get("unknown")))
                 for name, T in msl["frames_T_rover_frame"].items()]
    rows += [(f"instrument az / el, {f} (deg)",
              (data["instrument_azimuth_deg"][f], data["instrument_elevation_deg"][f])) for f in _FRAMES]
    emit(data, args.json, rows=rows)
    return 0


# ----- project ------------------------------------------------------------------------------------

def _add_project(subparsers: argparse._SubParsersAction) -> None:
    parser = _command(subparsers, "project", "project a 3D point (metres) into the product's image", _run_project)
    parser.add_argument("--point", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                        help="the point, metres")
    _add_frame_option(parser, "point")


def project_point(product: NavcamProduct, point_m: Any, frame: str = "rover") -> dict[str, Any]:
    """Pixel (x, y), range along A and image membership of a point (3,) in the rover or site frame."""
    p = np.asarray(point_m, dtype=float).reshape(3)
    p_rover = p if frame == "rover" else product.T_site_rover.inverse().apply(p)
    cam: CameraModel = product.camera
    xy, rng = cam.project(p_rover[None, :], allow_behind=True)
    if not np.all(np.isfinite(xy)) and cam.E is not None:  # CAHVORE sees behind A: say why this one has no pixel
        try:
            cam.project(p_rover[None, :])
        except CameraModelError as err:
            if frame == "rover":
                raise
            raise CameraModelError(f"{err} (the point asked: ({p[0]:g}, {p[1]:g}, {p[2]:g}) m in the site frame)") from err
    if not np.all(np.isfinite(xy)):
        along = float((p_rover - cam.C) @ cam.A)
        raise CameraModelError(
            f"point ({p[0]:g}, {p[1]:g}, {p[2]:g}) m in the {frame} frame is behind the camera "
            f"({along:.3f} m along its axis A; must be > 0): it has no pixel")
    pixel = [float(xy[0, 0]), float(xy[0, 1])]
    return {"frame": frame, "point_m": p.tolist(), "pixel": pixel, "range_m": float(rng[0]),
            "in_image": bool(cam.contains(np.array(pixel))[0]),
            "image_size": [cam.width_px, cam.height_px]}


def _run_project(args: argparse.Namespace) -> int:
    product = read_product(args.file)
    data = project_point(product, args.point, args.frame)
    rows = [(f"point (m, {data['frame']} frame)", data["point_m"]), ("pixel (x, y)", data["pixel"]),
            ("range along A (m)", data["range_m"]), ("in image", data["in_image"])]
    emit(data, args.json, rows=rows)
    return 0


# ----- ray ----------------------------------------------------------------------------------------

def _add_ray(subparsers: argparse._SubParsersAction) -> None:
    parser = _command(subparsers, "ray", "the 3D ray (origin, direction, az/el) through a pixel", _run_ray)
    parser.add_argument("--pixel", nargs=2, type=float, required=True, metavar=("X", "Y"),
                        help="pixel (sample, line); (0, 0) is the centre of the upper-left pixel")
    _add_frame_option(parser, "ray")


def pixel_ray(product: NavcamProduct, pixel_xy: Any, frame: str = "rover") -> dict[str, Any]:
    """Origin (m), unit direction and azimuth/elevation (deg) of the ray through a pixel. The origin is the
    camera centre C for CAHV and CAHVOR, the ray's own entrance pupil for CAHVORE (it moves along O with
    the angle off the axis)."""
    cam: CameraModel = product.camera
    px = np.asarray(pixel_xy, dtype=float).reshape(2)
    if not np.all(np.isfinite(px)) or not bool(cam.contains(px)[0]):
        raise CameraModelError(
            f"pixel ({px[0]:g}, {px[1]:g}) is outside the {cam.width_px} x {cam.height_px} image: allowed "
            f"x (sample) in [-0.5, {cam.width_px - 0.5:g}], y (line) in [-0.5, {cam.height_px - 0.5:g}]")
    origin, d = cam.unproject_rays(px)
    if frame == "site":
        origin = product.T_site_rover.apply(origin)
        d = product.T_site_rover.apply_vector(d)
    az, el = azimuth_elevation(d)
    return {"frame": frame, "pixel": px.tolist(), "origin_m": [float(v) for v in origin],
            "direction": [float(v) for v in d / np.linalg.norm(d)],
            "azimuth_deg": math.degrees(float(az)), "elevation_deg": math.degrees(float(el))}


def _run_ray(args: argparse.Namespace) -> int:
    product = read_product(args.file)
    data = pixel_ray(product, args.pixel, args.frame)
    rows = [("pixel (x, y)", data["pixel"]), (f"origin (m, {data['frame']} frame)", data["origin_m"]),
            ("direction (unit)", data["direction"]), ("azimuth (deg)", data["azimuth_deg"]),
            ("elevation (deg)", data["elevation_deg"])]
    emit(data, args.json, rows=rows)
    return 0
