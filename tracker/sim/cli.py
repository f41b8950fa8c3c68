"""`vtt scene` and `vtt render`: show a simulator scene, render a Navcam or front Hazcam stereo pair into
PDS3 products.

Registered by `web/cli.py`; heavy imports (Embree, OpenCV) happen only when a command runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tracker.errors import ProductError, SceneError, TrackingError
from tracker.support.cli_output import emit, json_option
from tracker.support.output_paths import check_output_folder


def register(subparsers: argparse._SubParsersAction) -> None:
    _add_scene(subparsers)
    _add_render(subparsers)


# ----- vtt scene ------------------------------------------------------------------------------------
def _add_scene(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("scene", parents=[json_option()], help="show a simulator scene (target, rover start, sun, slopes, rocks)",
                              description="Show a simulator scene: a shipped scene name or a scene YAML file.")
    p.add_argument("scene", metavar="NAME|FILE", help="scene name (see `vtt scene --list`) or a .yaml path",
                   nargs="?")
    p.add_argument("--list", action="store_true", help="list the shipped scenes")
    p.set_defaults(func=_run_scene)


def scene_summary(scene: Any) -> dict[str, Any]:
    """What `vtt scene --json` prints: the scene, and under `world` each magnitude of its world with its
    source (`tracker.sim.world_sources`)."""
    from tracker.sim.world_sources import world_sources

    d = scene.to_dict()
    d["world"] = world_sources(scene)
    rover_xyz = d["rover_start"]["T_site_rover"]["translation_m"]
    tgt = np.asarray(d["target"]["p_site_m"])
    d["target"]["distance_from_rover_m"] = float(np.linalg.norm(tgt[:2] - np.asarray(rover_xyz[:2])))
    return d


def _run_scene(args: argparse.Namespace) -> int:
    from tracker.sim.scene import list_scenes, load_scene

    if args.list or args.scene is None:
        names = list_scenes()
        if args.scene is None and not args.list:
            raise SceneError(f"give a scene name or file; known scenes: {', '.join(names)}")
        emit({"scenes": names}, args.json, rows=[(n,) for n in names], header=["scene"])
        return 0
    scene = load_scene(args.scene)
    d = scene_summary(scene)
    T = d["rover_start"]["T_site_rover"]
    rows = [
        ("name", d["name"]),
        ("description", d["description"]),
        ("source", d["source"]),
        ("seed", d["seed"]),
        ("target p_site_m", d["target"]["p_site_m"]),
        ("target size_m", d["target"]["size_m"]),
        ("target distance_m", d["target"]["distance_from_rover_m"]),
        ("rover start translation_m", T["translation_m"]),
        ("rover start quaternion_sxyz", T["quaternion_sxyz"]),
        ("rover start yaw_deg", d["rover_start"]["yaw_deg"]),
        ("sun azimuth/elevation deg", (d["sun"]["azimuth_deg"], d["sun"]["elevation_deg"])),
        ("local solar time h", d["local_solar_time_h"]),
        ("max / mean slope deg", (d["slopes"]["max_slope_deg"], d["slopes"]["mean_slope_deg"])),
        ("rocks", d["rock_count"]),
        ("terrain extent m", d["terrain"]["extent_m"]),
    ]
    emit(d, args.json, rows=rows, header=["field", "value"])
    return 0


# ----- vtt render -----------------------------------------------------------------------------------
RENDER_CAMERAS = ("navcam", "front-hazcam", "rear-hazcam")
RENDER_ROVERS = ("mer", "msl", "m2020")

def _add_render(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("render", parents=[json_option()], help="render a simulated Navcam or front Hazcam stereo pair and write left/right PDS3 products",
        description="Render a Navcam (or, with --camera front-hazcam, front Hazcam) stereo pair of a simulator "
                    "scene at the rover's start pose and write the left and right images as PDS3 products, as "
                    "downlinked: rendered through the scene's error sources (the labels carry the rover's pose "
                    "and the FLIGHT full-frame CAHVOR models at the commanded head angles, or the Hazcams' "
                    "CAHVORE models; a SIMULATION_TRUTH group carries the truth, the true camera models "
                    "included).")
    p.add_argument("scene", metavar="NAME|FILE", help="scene name or scene .yaml path")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the two products")
    p.add_argument("--rover", choices=RENDER_ROVERS, default="mer",
                   help="mer (the default): PDS3 products of a MER rover; m2020: a Perseverance Navcam pair as "
                        "the raw-image site publishes it (PNG + -metadata.json, NLF_/NRF_ names, CAHVORE models of "
                        "a real record, full frame binned 4 x 4 to 1280 x 960; --camera navcam or front-hazcam), the "
                        "truth in a -simulation_truth .json and .npy beside it; msl: a Curiosity pair as MSL PDS3 EDRs "
                        "(.IMG with its ODL3 label and a detached .LBL; NAV_LEFT_B/NAV_RIGHT_B from a real RDR's model, "
                        "or FHAZ_LEFT_A/FHAZ_RIGHT_A), the true XYZ in a -simulation_truth_xyz.npy beside it")
    p.add_argument("--camera", choices=RENDER_CAMERAS, default="navcam",
                   help="navcam (the default): the PMA's Navcam pair; front-hazcam: the body-mounted front "
                        "Hazcam pair through its CAHVORE models (Opportunity's, from a real label; the PMA "
                        "stands at the target's pointing, which only its shadow shows); rear-hazcam: the rear "
                        "pair, the front one turned 180 deg about the rover's z axis (an estimated mounting). With "
                        "--rover msl or m2020: navcam or front-hazcam (docs/simulator.md says where each model "
                        "comes from)")
    aim = p.add_mutually_exclusive_group()
    aim.add_argument("--look-at-target", action="store_true",
                     help="point the PMA so the target is at the left image centre (the default)")
    aim.add_argument("--pma-az-deg", type=float, metavar="A", help="PMA azimuth, deg (clockwise from rover +X)")
    p.add_argument("--pma-el-deg", type=float, metavar="E", help="PMA elevation, deg (positive up)")
    p.add_argument("--subframe", type=float, nargs=2, metavar=("X", "Y"),
                   help="render subframes centred on left full-frame pixel (X, Y); the right subframe is placed "
                        "by the expected disparity of the scene point seen there")
    p.add_argument("--subframe-size", type=int, default=161, metavar="N", help="subframe side in pixels (161)")
    p.add_argument("--sol", type=int, default=1, help="PLANET_DAY_NUMBER for the labels (1)")
    p.add_argument("--image-index", type=int, default=0, help="sensor-noise draw (0)")
    p.add_argument("--seed", type=int, default=0,
                   help="which simulated rover: its calibration and pointing errors are drawn per seed (0, the "
                        "rover the shipped sequences fly)")
    p.add_argument("--xyz", action="store_true",
                   help="also write the left image's true XYZ map (MER XYZ RDR, site frame) for scoring stereo")
    p.set_defaults(func=_run_render)


def _run_render(args: argparse.Namespace) -> int:
    from tracker.sim.render import look_at_target
    from tracker.sim.rig import SimRig
    from tracker.sim.scene import load_scene

    if args.rover in ("m2020", "msl"):
        return _run_fixed_pair_render(args)
    _check_render_args(args)
    out = check_output_folder(args.out, error=ProductError)  # before seconds of rendering
    scene = load_scene(args.scene)
    # the pair as the rover downlinks it: the scene's error sources (true cameras and head angles render
    # the world; the labels carry the flight models at the commanded angles; ICER on the pixels)
    rig = SimRig.build(scene, args.seed)
    T = scene.rover_start
    if args.pma_az_deg is not None:
        az, el = float(np.radians(args.pma_az_deg)), float(np.radians(args.pma_el_deg))
    else:
        az, el = look_at_target(scene, T, rig.flight_mast)
    t0 = time.perf_counter()
    left, right = _render_pair(args, scene, rig, T, (az, el))
    render_ms = 1e3 * (time.perf_counter() - t0)
    paths = _write_render_products(args, out, T, left, right)
    data = {
        "scene": scene.name,
        "camera": args.camera,
        "seed": int(args.seed),
        "errors": scene.errors.mode if getattr(scene, "errors", None) is not None else "ideal",
        **({"xyz": paths["xyz"]} if "xyz" in paths else {}),
        "left": paths["left"],
        "right": paths["right"],
        "pma_az_deg": float(np.degrees(az)),
        "pma_el_deg": float(np.degrees(el)),
        "size_px": [int(left.image.shape[1]), int(left.image.shape[0])],
        "left_first_pixel_xy": list(left.first_pixel_xy),
        "right_first_pixel_xy": list(right.first_pixel_xy),
        "target_xy_px": {"left": left.truth.target_xy_px, "right": right.truth.target_xy_px},
        "render_ms": render_ms,
    }
    rows = [("left", data["left"]), ("right", data["right"]), *([("xyz", paths["xyz"])] if "xyz" in paths else []),
            ("PMA az/el deg", (data["pma_az_deg"], data["pma_el_deg"])),
            ("size px", data["size_px"]), ("left first pixel", data["left_first_pixel_xy"]),
            ("right first pixel", data["right_first_pixel_xy"]),
            ("target pixel left", left.truth.target_xy_px), ("render ms", render_ms)]
    emit(data, args.json, rows=rows, header=["field", "value"])
    return 0


def _run_fixed_pair_render(args: argparse.Namespace) -> int:
    """`vtt render --rover m2020|msl`: a pair fixed at its packaged model's pointing, in that rover's format."""
    from tracker.sim.m2020_cli import render_m2020
    from tracker.sim.msl_cli import render_msl

    if not 0 <= args.seed < 2**31:
        raise TrackingError(f"--seed {args.seed} is not allowed; allowed 0..{2**31 - 1}")
    data = render_m2020(args) if args.rover == "m2020" else render_msl(args)
    rows = [(k, data[k]) for k in ("left", "right", "truth", "xyz_truth", "size_px", "mast_az_deg",
                                   "mast_el_deg", "render_ms") if k in data]
    emit(data, args.json, rows=rows, header=["field", "value"])
    return 0


def _check_render_args(args: argparse.Namespace) -> None:
    """`vtt-sim render`'s argument checks, each naming the option and its allowed values."""
    if (args.pma_az_deg is None) != (args.pma_el_deg is None):
        raise TrackingError("give both --pma-az-deg and --pma-el-deg, or neither (then --look-at-target)")
    if args.subframe_size < 1 or args.subframe_size > 1024:
        raise TrackingError(f"--subframe-size {args.subframe_size} is not allowed; allowed 1..1024")
    if args.subframe is not None and not all(-0.5 <= v <= 1023.5 for v in args.subframe):
        raise TrackingError(f"--subframe {args.subframe[0]} {args.subframe[1]} is off the 1024 x 1024 frame; "
                            "allowed -0.5..1023.5")
    if args.pma_el_deg is not None and not -90.0 <= args.pma_el_deg <= 90.0:
        raise TrackingError(f"--pma-el-deg {args.pma_el_deg} is out of range; allowed -90..90")
    if not 0 <= args.seed < 2**31:
        raise TrackingError(f"--seed {args.seed} is not allowed; allowed 0..{2**31 - 1}")
    if args.camera != "navcam" and (args.subframe is not None or args.pma_az_deg is not None):
        given = "--subframe" if args.subframe is not None else "--pma-az-deg/--pma-el-deg"
        raise TrackingError(f"{given} is not allowed with --camera {args.camera}: the Hazcams are fixed to the "
                            "body and render full frames")


def _render_pair(args: argparse.Namespace, scene: Any, rig: Any, T: Any, az_el: tuple[float, float]) -> Any:
    """The downlinked pair `vtt-sim render` asks for: Navcam (a subframe placed through the flight models,
    as the rover places it) or a Hazcam pair; full frames show a progress bar."""
    from tqdm import tqdm

    az, el = az_el
    left_cam, right_cam = rig.flight_mast.cameras(az, el)
    subframe = None
    if args.subframe is not None:
        lxy = (float(args.subframe[0]), float(args.subframe[1]))
        ray = left_cam.unproject(np.asarray(lxy))
        hit = rig.renderer.first_hit_site(T, left_cam.C, ray)
        p_rover = left_cam.C + 100.0 * ray if hit is None else T.inverse().apply(hit)
        rx, ry, _ = right_cam.project_one(p_rover)
        subframe = (lxy, (rx, ry), int(args.subframe_size))
    bar = None if subframe is not None else tqdm(total=0, desc="render", unit="chunk", file=sys.stderr,
                                                  disable=None, leave=False)

    def progress(done: int, total: int) -> None:
        assert bar is not None
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        if args.camera != "navcam":
            from tracker.sim.hazcam import HazcamPair, HazcamRig

            # the Hazcams' own error draws, through the Navcam rig's renderer (its world and sun)
            hz = HazcamRig.build(scene, args.seed, pair=HazcamPair.for_camera(args.camera), renderer=rig.renderer)
            return hz.render_pair(T, az_rad=az, el_rad=el, image_index=args.image_index,
                                  progress=progress if bar is not None else None, downlink=True)
        return rig.render_pair(T, az, el, subframe=subframe, image_index=args.image_index,
                               progress=progress if bar is not None else None, downlink=True)
    finally:
        if bar is not None:
            bar.close()


def _write_render_products(args: argparse.Namespace, out: Path, T: Any, left: Any, right: Any) -> dict[str, str]:
    """The pair written as PDS3 products (and, with --xyz, the true XYZ map of the left image)."""
    from tracker.sim.pds_writer import EdrSpec, default_product_id, write_product

    paths = {}
    for r in (left, right):
        pid = default_product_id(r, r.eye, args.sol, r.local_solar_time_h, 1, 0)
        paths[r.eye.lower()] = str(write_product(out / f"{pid.lower()}.img", r, EdrSpec(T_site_rover_est=T, sol=args.sol,
                                                 local_solar_time=r.local_solar_time_h, frame_id=r.eye,
                                                 product_id=pid)))
    if args.xyz:
        from tracker.sim.xyz_writer import registered_to_rendered, true_xyz_m, write_terrain_product

        lpid = default_product_id(left, "LEFT", args.sol, left.local_solar_time_h, 1, 0)
        reg = registered_to_rendered(left, product_id=lpid, sol=args.sol, T_site_rover=T)
        paths["xyz"] = str(write_terrain_product(out / f"{lpid.lower()}_xyz_truth.img", true_xyz_m(left),
                                                 derived_type="XYZ_MAP", frame="SITE_FRAME", registered_to=reg))
    return paths
