"""`vtt render --rover m2020`: render a simulated Perseverance Navcam or front Hazcam pair of a scene and
write it as a raw-image release (`tracker.sim.m2020_writer`); called from `tracker.sim.cli`."""

from __future__ import annotations

import argparse
from typing import Any

from tracker.errors import ProductError, TrackingError
from tracker.support.output_paths import check_output_folder

#: the options of `vtt render` that only the MER rig takes (its PMA, subframes and XYZ RDR)
MER_ONLY_OPTIONS = (("subframe", "--subframe"), ("pma_az_deg", "--pma-az-deg"), ("pma_el_deg", "--pma-el-deg"))
#: the record's site and drive of a simulated pair: the scene's start is the first position of a site
SIM_SITE, SIM_DRIVE = 1, 0


def check_m2020_args(args: argparse.Namespace) -> None:
    """Refuse what the M2020 pair does not take, naming the option and what is allowed."""
    from tracker.sim.m2020_render import M2020_CAMERA_FILES

    if args.camera not in M2020_CAMERA_FILES:
        raise TrackingError(f"--camera {args.camera} is not allowed with --rover m2020; allowed: "
                            f"{', '.join(M2020_CAMERA_FILES)}")
    for attr, flag in MER_ONLY_OPTIONS:
        if getattr(args, attr) is not None:
            raise TrackingError(f"{flag} is not allowed with --rover m2020: the pair is rendered full-frame at "
                                "its record's mast pointing")
    if args.xyz:
        raise TrackingError("--xyz is not allowed with --rover m2020: the true XYZ is always written, beside "
                            "the pair (-simulation_truth_xyz.npy)")
    if not 0 <= args.sol <= 9999:
        raise TrackingError(f"--sol {args.sol} is not allowed with --rover m2020; allowed 0..9999 (4 digits)")


def render_m2020(args: argparse.Namespace) -> dict[str, Any]:
    """Render and write the pair; what `vtt render --json` prints."""
    from tracker.sim.fixed_pair import render_with_progress
    from tracker.sim.m2020_render import M2020Pair, M2020Rig
    from tracker.sim.m2020_writer import M2020Observation, write_pair
    from tracker.sim.scene import load_scene

    check_m2020_args(args)
    out = check_output_folder(args.out, error=ProductError)  # before seconds of rendering
    scene = load_scene(args.scene)
    rig = M2020Rig.build(scene, args.seed, pair=M2020Pair.packaged(args.camera))
    T = scene.rover_start
    (left, right), render_ms = render_with_progress(
        lambda progress: rig.render_pair(T, image_index=args.image_index, progress=progress, downlink=True))
    t = T.translation_m
    obs = M2020Observation(sol=int(args.sol), site=SIM_SITE, drive=SIM_DRIVE,
                           rover_xyz_site_m=(float(t[0]), float(t[1]), float(t[2])))
    paths = write_pair(out, left, right, rig.flight, obs, scene_name=scene.name, seed=int(args.seed))
    return {
        "scene": scene.name, "rover": "m2020", "camera": args.camera, "seed": int(args.seed),
        "errors": scene.errors.mode if getattr(scene, "errors", None) is not None else "ideal",
        "left": paths["left"], "right": paths["right"], "truth": paths["truth"], "xyz_truth": paths["xyz_truth"],
        "mast_az_deg": rig.flight.mast_az_deg, "mast_el_deg": rig.flight.mast_el_deg,
        "size_px": [int(left.image.shape[1]), int(left.image.shape[0])], "scale_factor": rig.flight.scale_factor,
        "target_xy_px": {"left": left.truth.target_xy_px, "right": right.truth.target_xy_px},
        "render_ms": render_ms,
    }
