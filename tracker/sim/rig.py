"""One simulated rover's imaging with its error sources: the renderer on the TRUE mast, the FLIGHT mast
the tracker and the labels use, and the PMA's pointing state (see `tracker.sim.error_sources`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from tracker.frames import Pose
from tracker.mast import NavcamMast
from tracker.sim.error_sources import ErrorSources, PmaPointing, icer_like
from tracker.sim.render import Renderer
from tracker.sim.rover import RoverOptions
from tracker.sim.scene import scene_rover


# ----- the simulated rover's imaging with its errors ------------------------------------------------
@dataclass
class SimRig:
    """One simulated rover's cameras and head: the renderer (built on the TRUE mast), the FLIGHT mast
    the tracker and the labels use, and the PMA's pointing state.

    Build with `SimRig.build(scene, seed)`; `render_pair` then takes COMMANDED angles and returns
    images whose `camera`/`full_camera`/`az_rad`/`el_rad` are what the rover knows (flight models at
    the commanded angles), while their `truth` is what the true cameras saw.
    """

    renderer: Any
    flight_mast: NavcamMast
    true_mast: NavcamMast
    pointing: PmaPointing
    errors: ErrorSources
    seed: int = 0

    @staticmethod
    def build(scene: Any, seed: int, *, flight_mast: NavcamMast | None = None, renderer: Any = None) -> SimRig:
        """The rig of a scene for one seed (the calibration errors are drawn once per seed)."""
        errors: ErrorSources = getattr(scene, "errors", None) or ErrorSources.ideal()
        # the scene's rover flies its own flight geometry (Opportunity's measured mast for `rover: MER1`)
        flight = flight_mast if flight_mast is not None else scene_rover(scene)[1]
        rng = np.random.default_rng([int(seed), 12, 1])
        true = errors.true_mast(flight, rng)
        # a given renderer (its BVH costs seconds to build) is reused through the true cameras
        renderer = Renderer(scene, mast=true) if renderer is None else renderer.with_mast(true)
        pointing = PmaPointing(errors.pma, np.random.default_rng([int(seed), 12, 2]), ideal=errors.is_ideal)
        return SimRig(renderer=renderer, flight_mast=flight, true_mast=true, pointing=pointing, errors=errors,
                      seed=int(seed))

    def restart_pointing(self, run_seed: int) -> None:
        """Give the PMA head a fresh pointing state (backlash direction, random part) drawn from this
        rover's seed and `run_seed`: an experiment run on a shared rig then sees the same head errors
        whatever ran on the rig before it."""
        self.pointing = PmaPointing(self.errors.pma, np.random.default_rng([self.seed, 12, 2, int(run_seed)]),
                                    ideal=self.errors.is_ideal)

    def render_pair(self, T_site_rover_true: Pose, az_cmd_rad: float, el_cmd_rad: float, *,
                    subframe: Any = None, image_index: int = 0, progress: Any = None,
                    downlink: bool = False) -> tuple[Any, Any]:
        """Render at the true head angles for a commanded pointing; label with the flight models.

        downlink : True for images that go to Earth (compressed at `downlink_bits_per_pixel`)
        """
        az, el = self.pointing.move(az_cmd_rad, el_cmd_rad)
        left, right = self.renderer.render_pair(T_site_rover_true, az, el, subframe=subframe,
                                                image_index=image_index, progress=progress)
        flight = self.flight_mast.cameras(az_cmd_rad, el_cmd_rad)
        out = []
        for img, full in zip((left, right), flight, strict=True):
            x0, y0 = img.first_pixel_xy
            h, w = img.image.shape
            pixels = img.image
            if downlink and self.errors.downlink_bits_per_pixel is not None:
                pixels = icer_like(pixels, self.errors.downlink_bits_per_pixel)
            out.append(dataclasses.replace(img, image=pixels, camera=full.subframe(x0, y0, w, h), full_camera=full,
                                           az_rad=float(az_cmd_rad), el_rad=float(el_cmd_rad)))
        return out[0], out[1]


def rover_error_options(errors: ErrorSources, rig: SimRig | None = None) -> RoverOptions:
    """The `RoverOptions` that carry the attitude estimate's error (none when ideal or when the scene
    leaves the estimator's own default) and, given a rig, the estimators that work from its rendered
    images (`visual_odometry: images`, `autonav_map: stereo`); the rest are RoverOptions' defaults."""
    from tracker.sim.estimators import WheelOdometryImu

    options = RoverOptions()
    if errors.visual_odometry == "images" and rig is not None:
        from tracker.sim.visodom_images import ImageVisualOdometry

        options = dataclasses.replace(options, visual_odometry=ImageVisualOdometry(rig))
    if errors.autonav_map == "stereo" and rig is not None:
        from tracker.sim.autonav_stereo import StereoHeightMapper

        options = dataclasses.replace(options, height_mapper=StereoHeightMapper(rig))
    if errors.is_ideal or errors.attitude_tilt_sigma_mrad is None:
        return options
    return dataclasses.replace(options,
                               wheel_odometry=WheelOdometryImu(tilt_sigma_rad=1e-3 * errors.attitude_tilt_sigma_mrad))
