"""The simulated Perseverance (Mars 2020) Navcam and front Hazcam pairs: the Navcams' flight models of a
real raw-image record (left) and the published stereo baseline (right); the Hazcams' derived from a real
MER Hazcam model (an estimate, see `tracker/sim/cameras/m2020_front_hazcam.yaml`); binned as downlinked,
the true ones off them by the scene's error sources; rendered as a pair fixed at the record's pointing.

The Navcam pair is rendered where the record's model puts it: its model is in the rover frame at the
record's mast angles (`mast_az_deg`, `mast_el_deg` of the packaged file), and no Perseverance mast
geometry (the RSM's axes) is at hand to turn it elsewhere, so every scene is seen at that pointing, 34 deg
down and straight ahead. The simulator's rover body and its ground plane (0.30 m below the origin,
`RoverBody.origin_height_m`) are the MER ones: an estimate, no Perseverance body is modelled; with the
record's C the Navcams stand 2.19 m above that ground (Maki et al. 2020 give the mast head about 2 m up).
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

#: the packaged camera file of each pair (`tracker/sim/cameras/`) by `vtt render --camera`
M2020_CAMERA_FILES = {"navcam": "m2020_navcam_left.yaml", "front-hazcam": "m2020_front_hazcam.yaml"}
M2020_NAVCAM_MODEL_FILE = M2020_CAMERA_FILES["navcam"]
#: per instrument, the noise draws of the eyes (`Renderer._expose`: apart from MER's Navcams 0, 1, Pancam
#: 2, Hazcams 3-6) and the calibration-error stream ([seed, 12, k]: MER's Navcams use 1 and 2, Hazcams 3, 4)
_DRAWS = {"NAVCAM": PairDraws(noise_eyes=(7, 8), error_stream=5),
          "FRONT_HAZCAM": PairDraws(noise_eyes=(9, 10), error_stream=6)}
#: the on-board binning factors the raw-image records show (`ground.m2020_products.MAX_SCALE_FACTOR`)
_SCALES_ALLOWED = (1, 2, 4)


@dataclass(frozen=True)
class M2020Pair:
    """A pair's flight models (rover frame) of the stored pixels, binned `scale_factor` x `scale_factor`
    over the whole detector.

    left, right : CAHVORE models; baseline_m : |C_right - C_left|; scale_factor : the binning;
    mast_az_deg, mast_el_deg : the record's mast pointing; source : where the left model comes from;
    instrument : NAVCAM or FRONT_HAZCAM (the record's `instrument` is it with the eye)
    """

    left: CameraModel
    right: CameraModel
    baseline_m: float
    scale_factor: int
    mast_az_deg: float
    mast_el_deg: float
    source: str
    instrument: str = "NAVCAM"

    @staticmethod
    def from_mapping(d: Any, source: str) -> M2020Pair:
        """The pair of a packaged camera file: the left detector model (given, or derived from a MER model)
        binned, the right one the left moved by `stereo_baseline_m` along the left model's image x axis."""
        try:
            full = detector_model(d, source)
            scale = int(d["scale_factor"])
            az, el = float(d["mast_az_deg"]), float(d["mast_el_deg"])
            instrument = str(d.get("instrument", "NAVCAM"))
        except (KeyError, TypeError, ValueError) as err:
            raise SceneError(f"{source}: an M2020 camera file needs left (or derived_from), stereo_baseline_m, "
                             f"scale_factor, mast_az_deg and mast_el_deg: {err}") from err
        baseline = checked_baseline(d, source, (0.05, 1.0))
        if scale not in _SCALES_ALLOWED:
            raise SceneError(f"{source}: scale_factor {scale} is not allowed; allowed {_SCALES_ALLOWED}")
        if instrument not in _DRAWS:
            raise SceneError(f"{source}: instrument {instrument} is not allowed; allowed: {', '.join(_DRAWS)}")
        left = full.downsampled(scale)
        return M2020Pair(left=left, right=moved_along_hx(left, baseline), baseline_m=baseline, scale_factor=scale,
                         mast_az_deg=az, mast_el_deg=el, source=str(d.get("source_product", source)),
                         instrument=instrument)

    @staticmethod
    def packaged(camera: str = "navcam") -> M2020Pair:
        """Perseverance's pair of `vtt render --camera` (navcam: the real sol-670 record's model;
        front-hazcam: derived from Opportunity's)."""
        if camera not in M2020_CAMERA_FILES:
            raise SceneError(f"camera {camera!r} is not an M2020 pair; allowed: {', '.join(M2020_CAMERA_FILES)}")
        return M2020Pair.from_mapping(*packaged_camera_file(M2020_CAMERA_FILES[camera]))


def detector_model(d: Any, source: str) -> CameraModel:
    """The left eye's model of the whole detector in full-resolution pixels: the file's `left`, or the
    `derived_from` file's left model with its image plane scaled about its principal point by
    source_mrad_per_px / mrad_per_px and the principal point put at the detector's centre."""
    if "left" in d:
        return CameraModel.from_dict(d["left"])
    base_map, base_source = packaged_camera_file(str(d["derived_from"]))
    base = CameraModel.from_dict(base_map["left"])
    width, height = int(d["detector_width_px"]), int(d["detector_height_px"])
    s = float(d["source_mrad_per_px"]) / float(d["mrad_per_px"])
    if not (0.1 <= s <= 100.0 and 1 <= width <= 20000 and 1 <= height <= 20000):
        raise SceneError(f"{source}: source_mrad_per_px / mrad_per_px = {s:g} and detector {width} x {height} "
                         "are not allowed; allowed a ratio in 0.1..100 and sides of 1..20000 px")
    a = base.A / float(np.linalg.norm(base.A))
    cx, cy = float(base.H @ a), float(base.V @ a)
    # x' = s (x - cx) + cx' for x = (P - C).H / (P - C).A: H' = s H + (cx' - s cx) A (the model's own A,
    # a label's 6-digit one 1e-8 off unit, so the map is exact), and so for V
    tx, ty = (width - 1) / 2.0 - s * cx, (height - 1) / 2.0 - s * cy
    return dataclasses.replace(base, H=s * base.H + tx * base.A, V=s * base.V + ty * base.A, width_px=width,
                               height_px=height)


@dataclass
class M2020Rig:
    """One simulated Perseverance's pair: the renderer, the FLIGHT pair the records carry and the TRUE
    pair the world is rendered through (drawn per seed from the scene's error sources, in the binned
    pair's own pixels). Build with `M2020Rig.build(scene, seed)`."""

    renderer: Renderer
    flight: M2020Pair
    true_left: CameraModel
    true_right: CameraModel
    errors: ErrorSources
    seed: int = 0

    @staticmethod
    def build(scene: Any, seed: int, *, renderer: Renderer | None = None,
              pair: M2020Pair | None = None) -> M2020Rig:
        """pair : the flight pair (the packaged Navcam pair when None)."""
        flight = pair if pair is not None else M2020Pair.packaged()
        errors, true_l, true_r = true_pair(scene, seed, (flight.left, flight.right), _DRAWS[flight.instrument])
        return M2020Rig(renderer=renderer if renderer is not None else Renderer(scene), flight=flight,
                        true_left=true_l, true_right=true_r, errors=errors, seed=int(seed))

    def render_pair(self, T_site_rover_true: Pose, *, image_index: int = 0, downlink: bool = False,
                    progress: Any = None) -> tuple[RenderedImage, RenderedImage]:
        """Left and right images through the TRUE cameras, labelled with the flight models (12-bit DN;
        `tracker.sim.m2020_writer` stores them as the raw-image site's 8-bit PNGs). The MER mast of the
        simulator's rover body stands at the record's pointing (its shadow)."""
        az, el = float(np.radians(self.flight.mast_az_deg)), float(np.radians(self.flight.mast_el_deg))
        shot = FixedShot(flight=(self.flight.left, self.flight.right), true=(self.true_left, self.true_right),
                         instrument=self.flight.instrument, instrument_host_id="M2020",
                         draws=_DRAWS[self.flight.instrument], az_el_rad=(az, el))
        return render_fixed_pair(self.renderer, T_site_rover_true, shot, errors=self.errors,
                                 image_index=image_index, downlink=downlink, progress=progress)
