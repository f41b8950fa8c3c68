"""The simulated Curiosity (MSL) Navcam and front Hazcam pairs: the Navcams' flight models of a real RDR
label (its right eye, string B) and the published stereo baseline (the left eye); the front Hazcams the
real Opportunity front Hazcam model (MSL's are build-to-print copies of MER's: an estimate, see
`tracker/sim/cameras/msl_front_hazcam.yaml`); the true ones off them by the scene's error sources;
rendered as a pair fixed at the label's pointing.

The Navcam pair is rendered where the label's model puts it: the model is in ROVER_NAV_FRAME at the
label's mast pointing (its RSM_HEAD_FRAME group, packaged with the model), and the RSM's joint axes are not
modelled, so every scene is seen at that pointing (345.3 deg azimuth, 50 deg down). ROVER_NAV_FRAME has
the simulator's rover-frame axes (+X forward, +Y right, +Z down), so the label's model is the rover-frame
model. The rover body and its ground plane (0.30 m below the origin, `RoverBody.origin_height_m`) are the
MER ones: an estimate, no Curiosity body is modelled; with the label's C the Navcams stand 2.14 m above that
ground (MSL's nav frame origin is on the middle wheels' axle, about a wheel radius, 0.25 m, up).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import SceneError
from tracker.frames import Pose, azimuth_elevation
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

#: the packaged camera file of each pair (`tracker/sim/cameras/`) by `vtt render --camera`
MSL_CAMERA_FILES = {"navcam": "msl_navcam_right.yaml", "front-hazcam": "msl_front_hazcam.yaml"}
#: per camera kind, the noise draws of the eyes (`Renderer._expose`: apart from MER's 0-6 and M2020's
#: 7-10) and the calibration-error stream ([seed, 12, k]: MER uses 1-4, M2020 5 and 6)
_DRAWS = {"NAV": PairDraws(noise_eyes=(11, 12), error_stream=7),
          "FHAZ": PairDraws(noise_eyes=(13, 14), error_stream=8)}
#: what the rendered image's `instrument` is for each kind (the writer names the MSL instrument itself)
SIM_INSTRUMENT = {"NAV": "NAVCAM", "FHAZ": "FRONT_HAZCAM"}
STRINGS = ("A", "B")


@dataclass(frozen=True)
class MslPair:
    """A pair's flight models (ROVER_NAV_FRAME, full 1024 x 1024 frames).

    left, right : the models; kind : NAV or FHAZ (INSTRUMENT_ID's first part); string : A or B, the rover
    computer the pair is wired to; baseline_m : |C_right - C_left|; source : where the real model comes
    from; T_rover_head : RSM_HEAD_FRAME in ROVER_NAV_FRAME at the model's pointing (None for a Hazcam)
    """

    left: CameraModel
    right: CameraModel
    kind: str
    string: str
    baseline_m: float
    source: str
    T_rover_head: Pose | None = None

    @property
    def mast_az_el_rad(self) -> tuple[float, float]:
        """Azimuth and elevation (rover frame) of the mast head's +X axis; (0, 0) without a head frame."""
        if self.T_rover_head is None:
            return 0.0, 0.0
        az, el = azimuth_elevation(self.T_rover_head.apply_vector(np.array([1.0, 0.0, 0.0])))
        return float(az), float(el)

    @staticmethod
    def from_mapping(d: Any, source: str) -> MslPair:
        """The pair of a packaged camera file: a real `right` model with the left one the right moved by
        `stereo_baseline_m` against its image x axis, or a `left` (given or `derived_from` another file)
        with the right one moved along it."""
        baseline = checked_baseline(d, source, (0.05, 1.0))
        try:
            kind, string = str(d["instrument"]), str(d["string"])
            if "right" in d:
                right = CameraModel.from_dict(d["right"])
                left = moved_along_hx(right, -baseline)
            else:
                base = packaged_camera_file(str(d["derived_from"]))[0] if "derived_from" in d else d
                left = CameraModel.from_dict(base["left"])
                right = moved_along_hx(left, baseline)
            head = d.get("rsm_head_frame")
            T_head = None if head is None else Pose.from_quaternion(
                np.asarray(head["rotation_quaternion_sxyz"], float), np.asarray(head["origin_offset_m"], float))
        except (KeyError, TypeError, ValueError) as err:
            raise SceneError(f"{source}: an MSL camera file needs instrument, string, stereo_baseline_m and "
                             f"right, left or derived_from: {err}") from err
        if kind not in _DRAWS or string not in STRINGS:
            raise SceneError(f"{source}: instrument {kind} string {string} is not allowed; allowed: "
                             f"{', '.join(_DRAWS)} on string {' or '.join(STRINGS)}")
        return MslPair(left=left, right=right, kind=kind, string=string, baseline_m=baseline,
                       source=str(d.get("source_product", d.get("derived_from", source))), T_rover_head=T_head)

    @staticmethod
    def packaged(camera: str = "navcam") -> MslPair:
        """Curiosity's pair of `vtt render --camera` (navcam: the real sol-3423 RDR's right eye;
        front-hazcam: Opportunity's front left Hazcam model)."""
        if camera not in MSL_CAMERA_FILES:
            raise SceneError(f"camera {camera!r} is not an MSL pair; allowed: {', '.join(MSL_CAMERA_FILES)}")
        return MslPair.from_mapping(*packaged_camera_file(MSL_CAMERA_FILES[camera]))


@dataclass
class MslRig:
    """One simulated Curiosity's pair: the renderer, the FLIGHT pair the labels carry and the TRUE pair
    the world is rendered through (drawn per seed from the scene's error sources). Build with
    `MslRig.build(scene, seed, pair=MslPair.packaged(camera))`."""

    renderer: Renderer
    flight: MslPair
    true_left: CameraModel
    true_right: CameraModel
    errors: ErrorSources
    seed: int = 0

    @staticmethod
    def build(scene: Any, seed: int, *, pair: MslPair | None = None, renderer: Renderer | None = None) -> MslRig:
        flight = pair if pair is not None else MslPair.packaged()
        errors, true_l, true_r = true_pair(scene, seed, (flight.left, flight.right), _DRAWS[flight.kind])
        return MslRig(renderer=renderer if renderer is not None else Renderer(scene), flight=flight,
                      true_left=true_l, true_right=true_r, errors=errors, seed=int(seed))

    def render_pair(self, T_site_rover_true: Pose, *, image_index: int = 0, downlink: bool = False,
                    progress: Any = None) -> tuple[RenderedImage, RenderedImage]:
        """Left and right images through the TRUE cameras, labelled with the flight models (12-bit DN).
        The MER mast of the simulator's rover body stands at the pair's mast pointing (its shadow)."""
        shot = FixedShot(flight=(self.flight.left, self.flight.right), true=(self.true_left, self.true_right),
                         instrument=SIM_INSTRUMENT[self.flight.kind], instrument_host_id="MSL",
                         draws=_DRAWS[self.flight.kind], az_el_rad=self.flight.mast_az_el_rad)
        return render_fixed_pair(self.renderer, T_site_rover_true, shot, errors=self.errors,
                                 image_index=image_index, downlink=downlink, progress=progress)
