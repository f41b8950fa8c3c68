"""`vtt render --rover m2020`: render a simulated Perseverance Navcam or front Hazcam pair of a scene and
write it as a raw-image release (`tracker.sim.m2020_writer`); called from `tracker.sim.cli`."""

from __future__ import annotations

import argparse
from typing import Any

from tracker.errors import TrackingError
from tracker.sim.fixed_pair_cli import check_fixed_pair_args

#: the record's site and drive of a simulated pair: the scene's start is the first position of a site
SIM_SITE, SIM_DRIVE = 1, 0


def check_m2020_args(args: argparse.Namespace) -> None:
    """Refuse what the M2020 pair does not take, naming the option and what is allowed."""
    from tracker.sim.m2020_render import M2020_CAMERA_FILES

    check_fixed_pair_args(args, "m2020", M2020_CAMERA_FILES, "its record's mast pointing")
    if not 0 <= args.sol <= 9999:
        raise TrackingError(f"--sol {args.sol} is not allowed with --rover m2020; allowed 0..9999 (4 digits)")


def render_m2020(args: argparse.Namespace) -> dict[str, Any]:
    """Render and write the pair; what `vtt render --json` prints."""
    from tracker.sim.fixed_pair import run_pair
    from tracker.sim.m2020_render import M2020Pair, M2020Rig
    from tracker.sim.m2020_writer import M2020Observation, write_pair

    check_m2020_args(args)
    run = run_pair(args.out, args.scene, lambda scene: M2020Rig.build(scene, args.seed,
                                                                     pair=M2020Pair.packaged(args.camera)),
                   args.image_index)
    t = run.T_site_rover.translation_m
    obs = M2020Observation(sol=int(args.sol), site=SIM_SITE, drive=SIM_DRIVE,
                           rover_xyz_site_m=(float(t[0]), float(t[1]), float(t[2])))
    flight = run.rig.flight
    paths = write_pair(run.out, run.left, run.right, flight, obs, scene_name=run.scene.name, seed=int(args.seed))
    return {**run.summary("m2020", args.camera, args.seed),
            "left": paths["left"], "right": paths["right"], "truth": paths["truth"], "xyz_truth": paths["xyz_truth"],
            "mast_az_deg": flight.mast_az_deg, "mast_el_deg": flight.mast_el_deg, "scale_factor": flight.scale_factor}
