"""The stereo pair a designation's point stereo runs on, and the way back from its match to a 3D point
through the products' real camera models (Navcam CAHVOR pairs as they are, CAHVORE Hazcam pairs re-posed).

A Navcam pair is matched in its own images. A fish-eye (CAHVORE) pair is re-posed to one common linear
CAHV pair and both images resampled through the real models (`tracker.dense_stereo.common_linear_pair`
and `pixel_map`, as dense stereo and MIPL's linearised Hazcam products do), so the tracker's point stereo
searches a straight epipolar line; the match is taken back through the right image's map to its real
pixel and triangulated along the real left and right rays, each from its own entrance pupil.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from ground import m2020_products, msl_products
from ground.navcam_product import NavcamProduct
from tracker.camera import CameraModel
from tracker.dense_stereo import CAHVORE_MAP_RANGE_M, common_linear_pair, pixel_map
from tracker.errors import CameraModelError, TrackingError
from tracker.stereo import triangulate

#: 1-sigma knowledge of where a Navcam pixel's ray points, per axis, pixels: the pick (0.5 px), the flight
#: models' absolute calibration after mast calibration, 1.1 px rms (2-D), and the PMA's pointing, 1.3 px rms
#: (2-D) (Kim, Ansar, Steele 2005, the paper's ref. [12]; the labels carry the commanded head angles)
PICK_SIGMA_PX = 0.5
CAMERA_MODEL_SIGMA_PX = 1.1 / np.sqrt(2.0)
PMA_POINTING_SIGMA_PX = 1.3 / np.sqrt(2.0)
NAVCAM_POINTING_SIGMA_PX = float(np.sqrt(PICK_SIGMA_PX**2 + CAMERA_MODEL_SIGMA_PX**2 + PMA_POINTING_SIGMA_PX**2))
#: the same for a body-mounted Hazcam, per axis, its own centre pixels: the pick and the camera model's
#: calibration, without the PMA (the Hazcams are fixed to the body). An estimate: no published figure of the
#: Hazcams' absolute pointing was found here, so the Navcam's 1.1 px rms calibration residual is taken
HAZCAM_POINTING_SIGMA_PX = float(np.hypot(PICK_SIGMA_PX, CAMERA_MODEL_SIGMA_PX))


@dataclass(frozen=True)
class StereoPairSpec:
    """What a camera pair's designation depends on.

    camera : its name in messages ("Navcam", "Hazcam"); baseline_range_m : (lo, hi) camera centres apart
    that a stereo partner may be; min_range_m : the nearest range the full-frame search covers (sets the
    largest disparity searched); pointing_sigma_px : 1-sigma knowledge of a left pixel's ray, per axis, in
    the left camera's pixels at the pick;
    terrain_nearest_depth_m : the nearest depth (m, along the optical axis) a full-frame `vtt terrain` search
    must reach (`terrain_disparities`), None where no rule was derived for the pair (the shipped
    `DenseStereoParams` default search is used)
    """

    camera: str
    baseline_range_m: tuple[float, float]
    min_range_m: float
    pointing_sigma_px: float
    terrain_nearest_depth_m: float | None = None


#: MER Navcam: 0.20 m baseline (the paper); targets from 1 m
NAVCAM_PAIR = StereoPairSpec("Navcam", (0.1, 0.4), 1.0, NAVCAM_POINTING_SIGMA_PX)
#: MER Hazcams: 0.10 m baseline (Maki et al. 2003, JGR 108(E12) 8071, as cited in
#: tracker/sim/cameras/mer1_front_hazcam.yaml); the nearest range an estimate: a front Hazcam 0.53 m above
#: the ground looking 45 deg down sees the ground in front of the wheels from about 0.4 m along its rays
HAZCAM_PAIR = StereoPairSpec("Hazcam", (0.05, 0.2), 0.3, HAZCAM_POINTING_SIGMA_PX)


#: MSL Navcam: 0.424 m baseline (Maki et al. 2012, "The Mars Science Laboratory Engineering Cameras", Space
#: Sci. Rev. 170: 42.4 cm; data/realworld/README.md measures 0.423 m on a sol-542 pair), the band around it
#: an estimate, as MER's; targets from 1 m, as MER's (an estimate). Pointing: MER's figures (an estimate:
#: MSL's Navcams are build-to-print MER Navcams, Maki et al. 2012, and no published RSM pointing figure was
#: found here). Terrain: the cameras "nearly two meters" above the ground (Lakdawalla 2018, The Design and
#: Engineering of Curiosity, ch. 6; 1.9 m taken, an estimate), the nearest ground depth at any pointing
#: that height times the cosine of the 45 deg square field's half diagonal (30.4 deg)
MSL_NAVCAM_HEIGHT_M = 1.9
MSL_NAVCAM_PAIR = StereoPairSpec("MSL Navcam", (0.3, 0.55), 1.0, NAVCAM_POINTING_SIGMA_PX,
                                 terrain_nearest_depth_m=MSL_NAVCAM_HEIGHT_M * float(np.cos(np.radians(30.4))))
#: MSL Hazcams: 0.10 m (the rear pair) and 0.167 m (the front pair) are recalled from Maki et al. 2012 and
#: not verified here (an estimate), so the band takes both; the nearest range and pointing as MER's Hazcams
MSL_HAZCAM_PAIR = StereoPairSpec("MSL Hazcam", (0.05, 0.25), 0.3, HAZCAM_POINTING_SIGMA_PX)


#: Perseverance Navcam: 0.424 m baseline (Maki et al. 2020, "The Mars 2020 Engineering Cameras and
#: Microphone on the Perseverance Rover", Space Sci. Rev. 216:137, as cited in
#: tracker/sim/cameras/m2020_navcam_left.yaml), the band and the rest as MSL's Navcam (estimates); no
#: nearest-depth rule derived (the default search)
M2020_NAVCAM_PAIR = StereoPairSpec("M2020 Navcam", (0.3, 0.55), 1.0, NAVCAM_POINTING_SIGMA_PX)
#: Perseverance front Hazcams: 0.248 m baseline (Maki et al. 2020, as cited in
#: tracker/sim/cameras/m2020_front_hazcam.yaml), the band an estimate around it; the nearest range and
#: pointing as MER's Hazcams (estimates), and the terrain search reaches that nearest range along the axis:
#: on simulated pairs the ground in front of the wheels lies at 160-400 px of disparity, past the 128 px
#: default (tests/ground/test_terrain_m2020_hazcam.py)
M2020_HAZCAM_PAIR = StereoPairSpec("M2020 Hazcam", (0.15, 0.35), 0.3, HAZCAM_POINTING_SIGMA_PX,
                                   terrain_nearest_depth_m=0.3)


def pair_spec(product: NavcamProduct) -> StereoPairSpec:
    """The spec of the product's camera pair: an MSL product's by its camera (`msl_products.msl_camera`),
    a Perseverance raw image's by its instrument, else by its INSTRUMENT_ID (FRONT_/REAR_HAZCAM_*, else
    Navcam)."""
    if msl_products.is_msl_label(product.label):
        cam = msl_products.msl_camera(product.label, product.path)
        return MSL_NAVCAM_PAIR if cam.on_mast else MSL_HAZCAM_PAIR
    if product.source_format == m2020_products.SOURCE_FORMAT:
        return M2020_HAZCAM_PAIR if "HAZCAM" in product.instrument_id.upper() else M2020_NAVCAM_PAIR
    return HAZCAM_PAIR if "HAZCAM" in product.instrument_id.upper() else NAVCAM_PAIR


def terrain_disparities(left: NavcamProduct, right: NavcamProduct, default: int) -> int:
    """The full-frame disparity search of `vtt terrain` (a multiple of 16 px): the left model's focal length
    hs (px) times the camera centres' distance (m) over the pair's `terrain_nearest_depth_m`, rounded up;
    `default` where the pair's spec has no nearest depth, and never less than `default`."""
    depth_m = pair_spec(left).terrain_nearest_depth_m
    if depth_m is None:
        return default
    baseline_m = float(np.linalg.norm(right.camera.C - left.camera.C))
    need_px = float(left.camera.hs) * baseline_m / depth_m
    return max(default, 16 * int(np.ceil(need_px / 16.0)))


@dataclass(frozen=True)
class MatchingPair:
    """The images and models point stereo runs on, in the products' rover frame.

    left_image, right_image : (lines, samples) float32; left, right : their models (the products' own,
    or the common linear CAHV pair for a CAHVORE pair); left_xy : (2,) the pick in `left_image`;
    product_left, product_right : the products' real models
    """

    left_image: np.ndarray
    left: CameraModel
    right_image: np.ndarray
    right: CameraModel
    left_xy: np.ndarray
    product_left: CameraModel
    product_right: CameraModel

    @property
    def rectified(self) -> bool:
        return self.left is not self.product_left

    def product_right_xy(self, right_xy: np.ndarray) -> np.ndarray:
        """(2,) the real right image's pixel of a right pixel of the matching pair (the right image's map,
        through the rays' points `CAHVORE_MAP_RANGE_M` away, as the image was resampled)."""
        if not self.rectified:
            return np.asarray(right_xy, dtype=float)
        ray = self.right.unproject(np.asarray(right_xy, dtype=float).reshape(2))
        try:
            xy, _ = self.product_right.project(self.right.C + CAHVORE_MAP_RANGE_M * ray)
        except CameraModelError as err:
            raise TrackingError(f"the right match has no pixel in the right image: {err}") from err
        return np.asarray(xy, dtype=float).reshape(2)

    def point_of(self, product_left_xy: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """The triangulation of a right pixel of the matching pair with the pick's left ray: a function
        right_xy (2,) -> p (3,) metres, along the real models' rays."""
        lxy = tuple(np.asarray(product_left_xy, dtype=float))
        if not self.rectified:
            return lambda rxy: np.asarray(triangulate(self.left, lxy, self.right, tuple(rxy))[0])
        return lambda rxy: pupil_triangulate(self.product_left, np.asarray(lxy), self.product_right,
                                             self.product_right_xy(rxy))

    def ifov_rad(self, product_left_xy: np.ndarray) -> float:
        """The angle (rad) one pixel of the real left image spans at the pick (its centre's 1 / hs for a
        Navcam model, the local size across a fish-eye's field)."""
        if not self.rectified:
            return float(self.product_left.internals().ifov_rad)
        p = np.asarray(product_left_xy, dtype=float)
        d = self.product_left.unproject(np.stack([p - [0.5, 0.0], p + [0.5, 0.0], p - [0.0, 0.5], p + [0.0, 0.5]]))
        ax = np.arccos(np.clip(d[0] @ d[1], -1.0, 1.0))
        ay = np.arccos(np.clip(d[2] @ d[3], -1.0, 1.0))
        return float(0.5 * (ax + ay))


def matched_as_taken(left: NavcamProduct, right: NavcamProduct) -> bool:
    """The pair is matched on its own images and models (CAHV/CAHVOR); False: re-posed to a common linear
    CAHV pair first (either model is CAHVORE)."""
    return left.camera.E is None and right.camera.E is None


def matching_pair(left: NavcamProduct, right: NavcamProduct, left_xy: np.ndarray) -> MatchingPair:
    """The pair to match the pick `left_xy` (2,) on: the products' own for CAHV/CAHVOR models, a common
    linear CAHV pair with resampled images where either model is CAHVORE."""
    lc, rc = left.camera, right.camera
    limg, rimg = np.asarray(left.image, dtype=np.float32), np.asarray(right.image, dtype=np.float32)
    if matched_as_taken(left, right):
        return MatchingPair(limg, lc, rimg, rc, np.asarray(left_xy, dtype=float), lc, rc)
    try:
        rect_l, rect_r = common_linear_pair(lc, rc)
        origin, ray = lc.unproject_rays(np.asarray(left_xy, dtype=float))
        q, _ = rect_l.project(origin + CAHVORE_MAP_RANGE_M * ray)
    except CameraModelError as err:
        raise TrackingError(f"the pair cannot be re-posed to a linear pair: {err}") from err
    imgs = []
    for img, src, dst in ((limg, lc, rect_l), (rimg, rc, rect_r)):
        mx, my = pixel_map(src, dst)
        imgs.append(cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0.0))
    return MatchingPair(imgs[0], rect_l, imgs[1], rect_r, np.asarray(q, dtype=float).reshape(2), lc, rc)


def pupil_triangulate(left: CameraModel, left_xy: np.ndarray, right: CameraModel, right_xy: np.ndarray) -> np.ndarray:
    """(3,) the midpoint of the closest approach of two pixels' rays, each from its own origin (a
    CAHVORE's entrance pupil, C otherwise). Raises `TrackingError` for parallel rays or a point behind."""
    try:
        o1, d1 = left.unproject_rays(np.asarray(left_xy, dtype=float).reshape(2))
        o2, d2 = right.unproject_rays(np.asarray(right_xy, dtype=float).reshape(2))
    except CameraModelError as err:
        raise TrackingError(f"cannot triangulate: {err}") from err
    w0 = o1 - o2
    b = float(d1 @ d2)
    d, e = float(d1 @ w0), float(d2 @ w0)
    denom = 1.0 - b * b
    if denom < 1e-14:
        raise TrackingError("cannot triangulate: the left and right rays are parallel (target at infinity)")
    s1, s2 = (b * e - d) / denom, (e - b * d) / denom
    if s1 <= 0.0 or s2 <= 0.0:
        raise TrackingError(f"cannot triangulate: the rays meet behind the cameras (left {s1:.3g} m, right {s2:.3g} m)")
    return 0.5 * ((o1 + s1 * d1) + (o2 + s2 * d2))
