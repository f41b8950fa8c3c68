"""The simulated rover's front and rear Hazcam pairs: body-mounted CAHVORE cameras (they do not move with
the PMA), the front's flight models from a real label, the rear's derived from them (an estimate), the true
ones off the flight models by the scene's error sources.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import SceneError
from tracker.frames import Pose
from tracker.sim.error_sources import ErrorSources
from tracker.sim.fixed_pair import (
    FixedShot,
    PairDraws,
    checked_baseline,
    moved_along_hx,
    packaged_camera_file,
    render_fixed_pair,
    true_pair,
)
from tracker.sim.render import RenderedImage, Renderer

#: the packaged front Hazcam calibration (`tracker/sim/cameras/`), measured on the named real label
FRONT_HAZCAM_MODEL_FILE = "mer1_front_hazcam.yaml"
#: noise draws of the Hazcam eyes (`Renderer._expose`): apart from the Navcams' 0, 1 and the Pancam's 2
_NOISE_EYES = {"FRONT_HAZCAM": (3, 4), "REAR_HAZCAM": (5, 6)}
#: the calibration-error stream of each pair ([seed, 12, k]); the Navcam rig's are [seed, 12, 1] and 2
_ERROR_STREAMS = {"FRONT_HAZCAM": 3, "REAR_HAZCAM": 4}
#: The rear pair's mounting, an ESTIMATE: no rear Hazcam label is at hand and no published mounting figure
#: was found here (Maki et al. 2003 give the Hazcams as front- and rear-facing body-mounted pairs of the same
#: design). The rear pair is the front pair turned 180 deg about the rover's z axis: the same height, tilt
#: and 10 cm baseline, looking backward, 0.61 m behind the rover origin as the front is ahead of it.
REAR_YAW_FROM_FRONT_RAD = float(np.pi)


@dataclass(frozen=True)
class HazcamPair:
    """A body-mounted stereo pair's flight models (rover frame, full 1024 x 1024 frames).

    left, right : CAHVORE models; instrument : "FRONT_HAZCAM" or "REAR_HAZCAM"; instrument_host_id : the rover they were
    measured on; baseline_m : |C_right - C_left|; source : where the left model's values come from
    """

    left: CameraModel
    right: CameraModel
    instrument: str
    instrument_host_id: str
    baseline_m: float
    source: str

    @staticmethod
    def from_mapping(d: Any, source: str) -> HazcamPair:
        """The pair of a packaged camera file: the left model as given, the right one the left moved by
        `stereo_baseline_m` along the left model's image x axis (see the file for why)."""
        try:
            left = CameraModel.from_dict(d["left"])
            instrument, host = str(d["instrument"]), str(d["instrument_host_id"])
        except (KeyError, TypeError, ValueError) as err:
            raise SceneError(f"{source}: a Hazcam camera file needs left, stereo_baseline_m, instrument and "
                             f"instrument_host_id: {err}") from err
        baseline = checked_baseline(d, source, (0.01, 1.0))
        return HazcamPair(left=left, right=moved_along_hx(left, baseline), instrument=instrument,
                          instrument_host_id=host, baseline_m=baseline, source=str(d.get("source_product", source)))

    @staticmethod
    def rear_mer1() -> HazcamPair:
        """Opportunity's rear Hazcams: the front pair turned by `REAR_YAW_FROM_FRONT_RAD` about the rover's
        z axis (an estimate, see there); its left eye is the front left's image, on the rover's +Y side."""
        front = HazcamPair.front_mer1()
        turn = Pose.from_ypr(REAR_YAW_FROM_FRONT_RAD)
        return dataclasses.replace(front, left=front.left.transformed(turn), right=front.right.transformed(turn),
                                   instrument="REAR_HAZCAM",
                                   source=f"{front.source}, turned 180 deg about rover z (estimate)")

    @staticmethod
    def for_camera(name: str) -> HazcamPair:
        """The pair of `vtt render --camera`: "front-hazcam" or "rear-hazcam"."""
        pairs = {"front-hazcam": HazcamPair.front_mer1, "rear-hazcam": HazcamPair.rear_mer1}
        if name not in pairs:
            raise SceneError(f"camera {name!r} is not a Hazcam pair; allowed: {', '.join(pairs)}")
        return pairs[name]()

    @staticmethod
    def front_mer1() -> HazcamPair:
        """Opportunity's front Hazcams (left: the real sol-1214 EDR's model; right: the 10 cm baseline)."""
        return HazcamPair.from_mapping(*packaged_camera_file(FRONT_HAZCAM_MODEL_FILE))


@dataclass
class HazcamRig:
    """One simulated rover's front Hazcams: the renderer, the FLIGHT pair the labels carry and the TRUE
    pair the world is rendered through (drawn per seed from the scene's error sources, as `SimRig`'s
    masts are). Build with `HazcamRig.build(scene, seed)`."""

    renderer: Renderer
    flight: HazcamPair
    true_left: CameraModel
    true_right: CameraModel
    errors: ErrorSources
    seed: int = 0

    @staticmethod
    def build(scene: Any, seed: int, *, pair: HazcamPair | None = None, renderer: Renderer | None = None) -> HazcamRig:
        flight = pair if pair is not None else HazcamPair.front_mer1()
        # a stream of its own: the Navcam rig's draws ([seed, 12, 1], [seed, 12, 2]) are not disturbed by these
        errors, true_l, true_r = true_pair(scene, seed, (flight.left, flight.right), _draws(flight.instrument))
        return HazcamRig(renderer=renderer if renderer is not None else Renderer(scene), flight=flight,
                         true_left=true_l, true_right=true_r, errors=errors, seed=int(seed))

    def render_pair(self, T_site_rover_true: Pose, *, az_rad: float = 0.0, el_rad: float = 0.0,
                    image_index: int = 0, downlink: bool = False, progress: Any = None,
                    ) -> tuple[RenderedImage, RenderedImage]:
        """Left and right images through the TRUE Hazcams, labelled with the flight models; (az, el) is
        where the PMA stands (its shadow). downlink : compressed at `downlink_bits_per_pixel`."""
        shot = FixedShot(flight=(self.flight.left, self.flight.right), true=(self.true_left, self.true_right),
                         instrument=self.flight.instrument, instrument_host_id=self.flight.instrument_host_id,
                         draws=_draws(self.flight.instrument), az_el_rad=(az_rad, el_rad))
        return render_fixed_pair(self.renderer, T_site_rover_true, shot, errors=self.errors,
                                 image_index=image_index, downlink=downlink, progress=progress)


def _draws(instrument: str) -> PairDraws:
    """The noise eyes and calibration-error stream of a Hazcam pair (the front pair's for an unknown one)."""
    return PairDraws(noise_eyes=_NOISE_EYES.get(instrument, _NOISE_EYES["FRONT_HAZCAM"]),
                     error_stream=_ERROR_STREAMS.get(instrument, 3))
