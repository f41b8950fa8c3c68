"""Target handoff between two products: find in product B the target picked at a pixel of product A.

The same steps as the onboard VTT update, on full-frame products: the target's 3D position from A (a
given range or the local ground plane), its predicted pixel in B through both poses and camera models,
template magnification and roll (paper eq. 1-6), and NCC in a search window around the prediction.
Between two cameras (a Navcam pick handed to the front Hazcam image of the same position) the paper's
warp is not enough: the Hazcam, 0.5 m above the ground, sees the ground under the target far more
obliquely than the mast's Navcam, and its pixels are 2.6 times larger. There the template is A's image
resampled into B's pixels around the prediction through the local ground plane at the target (horizontal
in A's rover frame), A's image blurred first by its pixels' size in B. A stereo partner of A (`right`)
gives the target's 3D point from point stereo instead of a range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ground.designate import Designation, designate_left_only, designate_stereo
from ground.products import NavcamProduct, site_and_drive
from tracker.camera import CameraModel
from tracker.errors import CameraModelError, FrameError, TrackingError
from tracker.frames import Pose
from tracker.ncc import NccMatch, ncc_coarse_to_fine
from tracker.params import VttParams
from tracker.template import extract_patch, predict_magnification_roll, warp_template

#: half-size of the search window in B around the predicted pixel (a VTT subframe is 161 px)
DEFAULT_SEARCH_HALF_PX = 80


@dataclass(frozen=True)
class Handoff:
    """The result of `track_between`: where the target of A is in B, and how sure the match is.

    pixel : (x, y) the NCC match in B's pixels (None when the target is out of view)
    predicted_pixel : where A's target projects in B through both poses and camera models
    ncc, second_ncc : the match's score and the best score away from it (coarse pass)
    magnification, roll_rad : the template warp from A to B (paper eq. 1-6)
    lost : out of view, or NCC below the loss threshold; message says which
    range_m, range_method : the target's range from A's camera and where it came from
    p_site_m : (3,) the target in A's site frame, NaN where A gives no rover attitude;
    p_rover_m : (3,) the target in A's rover frame
    """

    pixel: tuple[float, float] | None
    predicted_pixel: tuple[float, float]
    ncc: float
    second_ncc: float
    magnification: float
    roll_rad: float
    lost: bool
    range_m: float
    range_method: str
    p_site_m: np.ndarray
    message: str
    p_rover_m: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {
            "pixel": None if self.pixel is None else [float(v) for v in self.pixel],
            "predicted_pixel": [float(v) for v in self.predicted_pixel],
            "ncc": self.ncc, "ncc_second": self.second_ncc,
            "magnification": self.magnification, "roll_deg": float(np.degrees(self.roll_rad)),
            "lost": self.lost, "range_m": self.range_m, "range_method": self.range_method,
            "p_rover_m": [float(v) for v in self.p_rover_m],
            "p_site_m": [float(v) for v in self.p_site_m] if np.all(np.isfinite(self.p_site_m)) else None,
            "message": self.message,
        }


def _lost(pred_xy: tuple[float, float], d: Designation, mag: float, roll: float, message: str) -> Handoff:
    return Handoff(pixel=None, predicted_pixel=pred_xy, ncc=float("nan"), second_ncc=float("nan"),
                   magnification=float(mag), roll_rad=float(roll), lost=True, range_m=d.range_m,
                   range_method=d.method, p_site_m=d.p_site_m, message=message, p_rover_m=d.p_rover_m)


def pixel_size_rad(camera: CameraModel, xy: tuple[float, float]) -> float:
    """The angle (rad) one pixel spans at `xy`, mean of its width and height (a fish-eye's shrinks off-axis)."""
    p = np.asarray(xy, dtype=float)
    d = camera.unproject(np.stack([p - [0.5, 0.0], p + [0.5, 0.0], p - [0.0, 0.5], p + [0.0, 0.5]]))
    return float(0.5 * (np.arccos(np.clip(d[0] @ d[1], -1.0, 1.0)) + np.arccos(np.clip(d[2] @ d[3], -1.0, 1.0))))


def _camera_name(product: NavcamProduct) -> str:
    return product.instrument_id or "camera"


def _designate(a: NavcamProduct, pixel_xy: tuple[float, float], right: NavcamProduct | None,
               range_m: float | None, params: VttParams) -> Designation:
    if right is None:
        return designate_left_only(a, pixel_xy, range_m=range_m, params=params, advise=False)
    if range_m is not None:
        raise TrackingError("a range was given together with A's right image: stereo measures the range; drop one")
    return designate_stereo(a, right, pixel_xy, params=params, advise=False)


def rover_motion(a: NavcamProduct, b: NavcamProduct) -> Pose:
    """T_a_b: B's rover frame in A's (the rover's motion between the two images), through their poses in
    one site frame. Images of two sites (their site counters differ) are refused: each pose is in its own
    site's frame, and the tool does not chain one site frame to the next. Where a product gives no rover
    attitude (a Perseverance raw-image record) the motion is known only when both records name one rover
    position (the same site and drive counters: the identity); else `TrackingError` naming both."""
    ca, cb = site_and_drive(a), site_and_drive(b)
    if ca is not None and cb is not None and ca[0] != cb[0]:
        raise TrackingError(f"{a.path} was taken at site {ca[0]} and {b.path} at site {cb[0]}: their poses are in "
                            "two site frames, and a handoff is made within one site")
    try:
        return a.T_site_rover.inverse().compose(b.T_site_rover)
    except FrameError as err:
        if ca is not None and ca == cb:
            return Pose.identity()
        raise TrackingError(f"the rover's motion from {a.path} to {b.path} is not known ({err}); without an "
                            f"attitude a handoff is made between images of one rover position (the same site "
                            f"and drive; here {ca} and {cb})") from err


def plane_template(a: NavcamProduct, b: NavcamProduct, p_rover_a: np.ndarray, pred_xy: tuple[float, float],
                   size_px: int) -> np.ndarray:
    """(size, size) float32: A's image as B would see it in the size x size pixels around `pred_xy`, through
    the horizontal plane (A's rover frame) through the target `p_rover_a`; A is low-pass filtered by the
    size of B's pixels in A first (no aliasing). Raises `TrackingError` where a ray of B misses the plane
    or A's pixels leave A's image."""
    T_a_b = rover_motion(a, b)
    k = np.arange(size_px, dtype=float) - size_px // 2
    grid = np.stack(np.meshgrid(pred_xy[0] + k, pred_xy[1] + k), axis=-1).reshape(-1, 2)
    try:
        o_b, d_b = b.camera.unproject_rays(grid)
        o, d = T_a_b.apply(o_b), T_a_b.apply_vector(d_b)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (p_rover_a[2] - o[:, 2]) / d[:, 2]
        if not np.all(np.isfinite(s) & (s > 0)):
            raise TrackingError("some of B's template rays miss the ground plane through the target")
        xy_a, _ = a.camera.project(o + s[:, None] * d)
    except CameraModelError as err:
        raise TrackingError(f"the template does not map between the cameras: {err}") from err
    lo, hi = np.floor(xy_a.min(axis=0)) - 8, np.ceil(xy_a.max(axis=0)) + 8
    if lo[0] < 0 or lo[1] < 0 or hi[0] > a.image.shape[1] - 1 or hi[1] > a.image.shape[0] - 1:
        raise TrackingError(f"B's template needs A's pixels x {lo[0]:.0f}..{hi[0]:.0f}, y {lo[1]:.0f}..{hi[1]:.0f}, "
                            f"outside A's {a.image.shape[1]} x {a.image.shape[0]} image")
    crop = np.asarray(a.image[int(lo[1]):int(hi[1]) + 1, int(lo[0]):int(hi[0]) + 1], dtype=np.float32)
    step_px = float(np.median(np.linalg.norm(np.diff(xy_a.reshape(size_px, size_px, 2), axis=1), axis=-1)))
    if step_px > 1.0:
        crop = np.asarray(cv2.GaussianBlur(crop, (0, 0), 0.5 * step_px), dtype=np.float32)
    m = (xy_a - lo).astype(np.float32).reshape(size_px, size_px, 2)
    return cv2.remap(crop, np.ascontiguousarray(m[..., 0]), np.ascontiguousarray(m[..., 1]), cv2.INTER_LINEAR)


def _template_in_b(a: NavcamProduct, b: NavcamProduct, d: Designation, store: np.ndarray, pred_xy: tuple[float, float],
                   mag_roll: tuple[float, float], params: VttParams) -> np.ndarray:
    """The template to search B with: A's `store` warped by (magnification, roll) for one camera, A's
    image through the ground plane at the target (`plane_template`) for another."""
    if a.instrument_id == b.instrument_id:
        return warp_template(store, mag_roll[0], mag_roll[1], params.template_size_px)
    return plane_template(a, b, d.p_rover_m, pred_xy, params.template_size_px)


def track_between(a: NavcamProduct, pixel_xy: tuple[float, float], b: NavcamProduct, *,
                  range_m: float | None = None, params: VttParams | None = None,
                  search_half_px: int = DEFAULT_SEARCH_HALF_PX, right: NavcamProduct | None = None) -> Handoff:
    """Find in `b` the target designated at `pixel_xy` of `a` (see the module docstring).

    range_m : the target's range from A's left camera (e.g. from `vtt designate`); None intersects the
    pixel's ray with the local ground plane (`ground.designate.GROUND_PLANE_Z_ROVER_M`); right : A's stereo
    partner, for the point from point stereo (`ground.designate.designate_stereo`). A target whose
    predicted pixel is behind B's camera (a CAHVORE's entrance pupil), past its fish-eye's field or
    outside B's image (by half a template) comes back `lost` with the reason and B's INSTRUMENT_ID in
    `message`, as does an NCC peak below `params.ncc_min`.
    """
    params = params or VttParams()
    d = _designate(a, pixel_xy, right, range_m, params)
    where = f"the target of {a.path} at pixel ({d.pixel[0]:g}, {d.pixel[1]:g})"
    try:
        store = extract_patch(a.image, d.pixel, params.template_store_size_px)
    except TrackingError as err:
        raise TrackingError(f"cannot build the template store for {where}: {err}") from err
    T_b_a = rover_motion(a, b).inverse()
    p_b = T_b_a.apply(d.p_rover_m)
    h, w = b.image.shape
    half_t = params.template_size_px // 2
    try:
        pred, _ = b.camera.project(p_b)
    except CameraModelError as err:
        behind = "behind the entrance pupil of" if b.camera.E is not None else "behind the camera of"
        return _lost((float("nan"),) * 2, d, float("nan"), float("nan"), f"{where} is {behind} the "
                     f"{_camera_name(b)} of {b.path} (or past its field): out of view ({err})")
    pred_xy = (float(pred[0]), float(pred[1]))
    try:
        mag, roll = predict_magnification_roll(a.camera, d.p_rover_m, b.camera, T_b_a, params.roll_offset_m)
    except TrackingError as err:
        return _lost(pred_xy, d, float("nan"), float("nan"), f"{where}: {err}")
    mag = mag if params.magnification_enabled else 1.0
    roll = roll if params.roll_enabled else 0.0
    if not bool(b.camera.contains(np.array(pred_xy), margin_px=half_t + 0.5)[0]):
        return _lost(pred_xy, d, mag, roll,
                     f"{where} is predicted at ({pred_xy[0]:.1f}, {pred_xy[1]:.1f}), outside the {_camera_name(b)} "
                     f"image {b.path} ({w} x {h}, less {half_t} px for the template): out of view")
    if a.instrument_id != b.instrument_id:  # the target's size in B's pixels against A's
        mag *= pixel_size_rad(a.camera, d.pixel) / pixel_size_rad(b.camera, pred_xy)
    try:
        template = _template_in_b(a, b, d, store, pred_xy, (mag, roll), params)
    except TrackingError as err:
        return _lost(pred_xy, d, mag, roll, f"{where}: cannot warp the template for B: {err}")
    x0, y0 = int(round(pred_xy[0])) - search_half_px, int(round(pred_xy[1])) - search_half_px
    cx0, cy0, cx1, cy1 = max(0, x0), max(0, y0), min(w, x0 + 2 * search_half_px + 1), min(h, y0 + 2 * search_half_px + 1)
    window = np.asarray(b.image[cy0:cy1, cx0:cx1], dtype=np.float32)
    m: NccMatch = ncc_coarse_to_fine(window, template, coarse_factor=params.coarse_factor,
                                     fine_radius_px=params.fine_radius_px)
    px = (m.x_px + cx0, m.y_px + cy0)
    lost = m.score < params.ncc_min
    edge = not (half_t <= px[0] <= w - 1 - half_t and half_t <= px[1] <= h - 1 - half_t)
    offset = float(np.hypot(px[0] - pred_xy[0], px[1] - pred_xy[1]))
    msg = (f"target lost: NCC {m.score:.2f} below {params.ncc_min:.2f}" if lost
           else f"tracked {offset:.1f} px from the prediction" + (" (at the image edge)" if edge else ""))
    return Handoff(pixel=px, predicted_pixel=pred_xy, ncc=float(m.score), second_ncc=float(m.second_score),
                   magnification=float(mag), roll_rad=float(roll), lost=bool(lost), range_m=d.range_m,
                   range_method=d.method, p_site_m=d.p_site_m, message=msg, p_rover_m=d.p_rover_m)
