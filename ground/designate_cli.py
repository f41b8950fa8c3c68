"""`vtt designate`: a pick on a left Navcam or Hazcam product (or a simulated scene) becomes a target with its
3-sigma uncertainty and the target advisor's warnings.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

from tracker.errors import VttError
from tracker.solar_time import local_solar_time_hours
from tracker.support.cli_output import emit, format_value, json_option


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("designate", parents=[json_option()], help="designate a target from a left Navcam or Hazcam pixel (stereo range, 3-sigma, advisories)",
        description="Designate a VTT target. With --left and --right: point stereo along the epipolar line, "
                    "triangulation and the 3-sigma uncertainty (1 px disparity at 3 sigma). With --left "
                    "only: --range-m or the local ground plane, with the larger uncertainty. With --scene: "
                    "renders the simulated scene's initial stereo pair first.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--left", type=Path, help="left Navcam or Hazcam product (PDS3, or PNG/TIFF with sidecar YAML)")
    src.add_argument("--scene", help="simulator scene name or YAML file: designate on its initial stereo pair")
    p.add_argument("--right", type=Path, help="right product of the same stereo pair (Navcam or Hazcam, as --left)")
    p.add_argument("--pixel", type=float, nargs=2, metavar=("X", "Y"), help="left pixel (sample, line)")
    p.add_argument("--rover", type=float, nargs=3, metavar=("X", "Y", "Z"), help="a rover-frame point, m")
    p.add_argument("--site", type=float, nargs=3, metavar=("X", "Y", "Z"), help="a site-frame point, m")
    p.add_argument("--range-m", type=float, help="range for a left-only designation, m")
    p.add_argument("--local-solar-time", help="planned local solar time HH:MM for the rover-shadow check")
    p.add_argument("--optical-depth", type=float, metavar="TAU",
                   help="the dust's optical depth of the image's sky (the sol's Pancam tau; MER labels carry "
                        "none) for the shadow check, 0.1-6; default the product's (a simulated scene's own), "
                        "else 0.5")
    p.add_argument("--workspace", type=Path, help="where --scene writes its rendered products")
    p.set_defaults(func=_run)


def _solar_hours(text: str | None) -> float | None:
    return None if text is None else local_solar_time_hours(text, what="--local-solar-time")


def _run(args: argparse.Namespace) -> int:
    from ground.designate import designate_pixel, designate_point
    from ground.products import NavcamProduct, read_product

    forms = sum(x is not None for x in (args.pixel, args.rover, args.site))
    if forms != 1:
        raise VttError("give exactly one of --pixel X Y, --rover X Y Z, --site X Y Z")
    right: NavcamProduct | None
    if args.scene is not None:
        from ground.scene_products import scene_initial_pair

        if args.right is not None:
            raise VttError("--right goes with --left; --scene renders its own stereo pair")
        out_dir = args.workspace or Path(tempfile.gettempdir()) / "vtt-scene-products"
        left, right = scene_initial_pair(args.scene, out_dir)
    else:
        left = read_product(args.left)
        right = read_product(args.right) if args.right is not None else None
    if args.optical_depth is not None:
        from ground.products import with_sky_optical_depth

        left = with_sky_optical_depth(left, args.optical_depth, "--optical-depth")
    lst = _solar_hours(args.local_solar_time)
    if args.pixel is not None:
        d = designate_pixel(left, right, (args.pixel[0], args.pixel[1]), range_m=args.range_m,
                            local_solar_time_h=lst)
    else:
        if args.range_m is not None:
            raise VttError("--range-m goes with --pixel on a left image alone; a 3D point has its own range")
        frame, point = ("rover", args.rover) if args.rover is not None else ("site", args.site)
        d = designate_point(point, frame, left, advise=True, local_solar_time_h=lst)
    data: dict[str, Any] = d.to_dict()
    rows = [
        ("pixel", data["pixel"]), ("right_pixel", data["right_pixel"]), ("stereo_score", data["stereo_score"]),
        ("disparity_px", data["disparity_px"]), ("method", data["method"]),
        ("range_m", f"{d.range_m:.3f} +/- {d.range_3sigma_m:.3f} (3 sigma)"),
        ("p_rover_m", data["p_rover_m"]),
        ("p_site_m", data["p_site_m"] if d.site_frame_unavailable is None else
         f"not made: {d.site_frame_unavailable}"),
        ("ellipsoid_3sigma_axes_m", data["ellipsoid_3sigma_axes_m"]),
        ("centering_pma_az_el_deg", (data["centering_pma_az_deg"], data["centering_pma_el_deg"])),
    ]
    for a in d.advisories:
        rows.append((f"ADVISORY {a.code}", f"{a.message} [{format_value(a.value)} vs {format_value(a.limit)}]"))
    if not d.advisories:
        rows.append(("advisories", "none: a good target"))
    emit(data, args.json, rows=rows)
    return 0
