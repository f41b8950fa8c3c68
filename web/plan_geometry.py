"""Where the draft sequence puts the VTT target and the drive goal, for drawing them in the 3D view.

Pure functions of the draft's commands, the rover pose and the mast model; they mirror the command
dictionary's meaning of VTT_DESIGNATE_* and MOB_GOTO_VTT (goal_frame SITE or TARGET_RELATIVE).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tracker.errors import VttError
from tracker.frames import Pose
from web.builder import DraftCommand


def designated_target_site(cmd: DraftCommand, T_site_rover: Pose, mast: Any) -> np.ndarray | None:
    """Site-frame point (3,) a designation command names, or None if its arguments are incomplete."""
    a = cmd.args
    try:
        if cmd.mnemonic == "VTT_DESIGNATE_SITE":
            return np.array([float(a["x_m"]), float(a["y_m"]), float(a["z_m"])])
        if cmd.mnemonic == "VTT_DESIGNATE_ROVER":
            return T_site_rover.apply(np.array([float(a["x_m"]), float(a["y_m"]), float(a["z_m"])]))
        if cmd.mnemonic == "VTT_DESIGNATE_IMAGE":
            left, _ = mast.cameras(np.radians(float(a["pma_az_deg"])), np.radians(float(a["pma_el_deg"])))
            ray = left.unproject(np.array([[float(a["x_px"]), float(a["y_px"])]]))[0]
            return T_site_rover.apply(left.C + float(a["range_m"]) * ray)
    except (KeyError, TypeError, ValueError, VttError):
        return None
    return None


def target_and_goal(commands: Sequence[DraftCommand], T_site_rover: Pose, mast: Any,
                    ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The last designated target (site, (3,)) and the goal (site, (3,)) of the first MOB_GOTO_VTT after it.

    The goal's z is the target's (or 0 when there is none); TARGET_RELATIVE goals are offsets from the
    designated target in site north/east, as the dictionary says.
    """
    target: np.ndarray | None = None
    goal: np.ndarray | None = None
    for cmd in commands:
        if cmd.mnemonic.startswith("VTT_DESIGNATE_"):
            target = designated_target_site(cmd, T_site_rover, mast)
            goal = None
        elif cmd.mnemonic == "VTT_CLEAR":
            target, goal = None, None
        elif cmd.mnemonic == "MOB_GOTO_VTT" and goal is None:
            try:
                gx, gy = float(cmd.args["goal_x_m"]), float(cmd.args["goal_y_m"])
            except (KeyError, TypeError, ValueError):
                continue
            frame = str(cmd.args.get("goal_frame", "TARGET_RELATIVE")).upper()
            if frame == "SITE":
                goal = np.array([gx, gy, 0.0 if target is None else float(target[2])])
            elif target is not None:
                goal = np.array([target[0] + gx, target[1] + gy, target[2]])
    return target, goal


DESIGNATION_FORMS = ("IMAGE", "ROVER", "SITE")


def designation_args(designation: dict[str, Any], form: str) -> tuple[str, dict[str, Any]]:
    """The VTT_DESIGNATE_* command (mnemonic, args) for a pick, in one of the paper's three forms.

    IMAGE: the left pixel, the PMA az/el of the image it was picked on, and the stereo range (a MER
    Navcam's full raw frame only: `ground.designate.image_form_unavailable`); ROVER / SITE: the
    triangulated point in that frame. Raises ValueError naming why a form is not available and which are.
    """
    form = form.upper()
    if form not in DESIGNATION_FORMS:
        raise ValueError(f"designation form must be one of {', '.join(DESIGNATION_FORMS)}, got {form!r}")
    unavailable = {"IMAGE": _image_form_unavailable(designation),
                   "SITE": None if designation.get("p_site_m") is not None else
                   f"the pick has no site-frame target ({designation.get('site_frame_unavailable')})",
                   "ROVER": None if designation.get("p_rover_m") is not None else "the pick has no rover-frame target"}
    if unavailable[form] is not None:
        others = [f for f in DESIGNATION_FORMS if f != form and unavailable[f] is None]
        raise ValueError(f"{unavailable[form]}; use {' or '.join(others)}" if others else str(unavailable[form]))
    if form == "IMAGE":
        az, el, px = designation["pma_az_deg"], designation["pma_el_deg"], designation["pixel"]
        return "VTT_DESIGNATE_IMAGE", {"x_px": round(float(px[0]), 2), "y_px": round(float(px[1]), 2),
                                       "pma_az_deg": round(float(az), 4), "pma_el_deg": round(float(el), 4),
                                       "range_m": round(float(designation["range_m"]), 4), "target_name": "pick"}
    p = [round(float(v), 4) for v in designation["p_rover_m" if form == "ROVER" else "p_site_m"]]
    return f"VTT_DESIGNATE_{form}", {"x_m": p[0], "y_m": p[1], "z_m": p[2], "target_name": "pick"}


def _image_form_unavailable(designation: dict[str, Any]) -> str | None:
    if designation.get("image_form_unavailable"):
        return f"the pick cannot go as VTT_DESIGNATE_IMAGE ({designation['image_form_unavailable']})"
    if designation.get("pma_az_deg") is None or designation.get("pma_el_deg") is None:
        return "the picked image has no PMA azimuth/elevation in its label"
    return None
