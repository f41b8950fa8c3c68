"""The `vtt render` options a fixed pair (`tracker.sim.fixed_pair`: Curiosity's and Perseverance's) does not
take, refused by name for `--rover msl` and `--rover m2020` alike."""

from __future__ import annotations

import argparse
from collections.abc import Collection

from tracker.errors import TrackingError

#: the options of `vtt render` that only the MER rig takes (its PMA, subframes and XYZ RDR)
MER_ONLY_OPTIONS = (("subframe", "--subframe"), ("pma_az_deg", "--pma-az-deg"), ("pma_el_deg", "--pma-el-deg"))


def check_fixed_pair_args(args: argparse.Namespace, rover: str, cameras: Collection[str], pointing: str) -> None:
    """Refuse a camera the rover's pairs lack and the MER rig's options, naming the option and what is
    allowed; `pointing` says where the pair looks (e.g. "its label's pointing")."""
    if args.camera not in cameras:
        raise TrackingError(f"--camera {args.camera} is not allowed with --rover {rover}; allowed: "
                            f"{', '.join(cameras)}")
    for attr, flag in MER_ONLY_OPTIONS:
        if getattr(args, attr) is not None:
            raise TrackingError(f"{flag} is not allowed with --rover {rover}: the pair is rendered full-frame at "
                                f"{pointing}")
    if args.xyz:
        raise TrackingError(f"--xyz is not allowed with --rover {rover}: the true XYZ is always written, beside "
                            "the pair (-simulation_truth_xyz.npy)")
