"""`vtt render --rover msl`: render a simulated Curiosity Navcam or front Hazcam pair of a scene and write
it as MSL PDS3 EDRs (`tracker.sim.msl_writer`); called from `tracker.sim.cli`."""

from __future__ import annotations

import argparse
from typing import Any

from tracker.errors import TrackingError
from tracker.sim.fixed_pair_cli import check_fixed_pair_args

#: the motion counter of a simulated pair: the scene's start is the first position of site 1; the RSM
#: counter 1, the mast at its one pointing (SITE, DRIVE, POSE, ARM, CHIMRA, DRILL, RSM, HGA, DRT, IC)
SIM_MOTION_COUNTER = (1, 0, 0, 0, 0, 0, 1, 0, 0, 0)


def check_msl_args(args: argparse.Namespace) -> None:
    """Refuse what the MSL pairs do not take, naming the option and what is allowed."""
    from tracker.sim.msl_render import MSL_CAMERA_FILES
    from tracker.sim.msl_writer import MAX_SOL

    check_fixed_pair_args(args, "msl", MSL_CAMERA_FILES, "its label's pointing")
    if not 0 <= args.sol <= MAX_SOL:
        raise TrackingError(f"--sol {args.sol} is not allowed with --rover msl; allowed 0..{MAX_SOL} (the "
                            "product id's nine sclk digits)")


def render_msl(args: argparse.Namespace) -> dict[str, Any]:
    """Render and write the pair; what `vtt render --json` prints."""
    import numpy as np

    from tracker.sim.fixed_pair import run_pair
    from tracker.sim.msl_render import MslPair, MslRig
    from tracker.sim.msl_writer import MslObservation, write_pair

    check_msl_args(args)
    run = run_pair(args.out, args.scene, lambda scene: MslRig.build(scene, args.seed,
                                                                   pair=MslPair.packaged(args.camera)),
                   args.image_index)
    obs = MslObservation(sol=int(args.sol), motion_counter=SIM_MOTION_COUNTER, T_site_rover_est=run.T_site_rover,
                         sequence=int(args.image_index) + 1)
    paths = write_pair(run.out, run.left, run.right, run.rig.flight, obs)
    az, el = run.rig.flight.mast_az_el_rad
    return {**run.summary("msl", args.camera, args.seed),
            "left": paths["left"], "right": paths["right"], "xyz_truth": paths["xyz_truth"],
            "mast_az_deg": float(np.degrees(az)), "mast_el_deg": float(np.degrees(el))}
