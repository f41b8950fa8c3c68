"""Visual odometry from rendered images (the scene's `errors.visual_odometry: images`): MER Visodom's
pipeline on 256 x 256 Navcam pairs: features, stereo, tracking into the next pair, a 3D-3D rigid fit.

Sources. Maimone, Cheng, Matthies 2007, "Two years of Visual Odometry on the Mars Exploration Rovers"
(J. Field Robotics 24(3)), abstract: the motion comes from "tracking the motion of autonomously-selected
terrain features between two pairs of 256x256 stereo images"; it measured "changes as small as 2 mm" and
converged on 97 % (Spirit) / 95 % (Opportunity) of updates. Cheng, Maimone, Matthies 2006 (IEEE Robotics
& Automation Magazine 13(2)): features tracked in 2-D pixels and 3-D; "if any internal consistency check
fails, too few feature points are tracked, or the estimation fails to converge, then no motion estimate
update" is made (the rover keeps its wheel odometry: `try_update` returns None and says why in
`last_failure`). The step limits (75 cm, 18 deg between VO pairs) are Maimone et al. 2007's operating
rule for enough overlap, as recalled (its text was not at hand here to quote).

What is this simulator's own choice (no MER figure at hand): Shi-Tomasi corners (OpenCV) instead of the
Forstner operator, pyramidal Lucas-Kanade for stereo and tracking instead of correlation, RANSAC + a
weighted least-squares rigid fit instead of the maximum-likelihood estimator, and the counts and
tolerances of `VisodomParams` (each says why).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from tracker.camera import CameraModel
from tracker.dense_stereo import local_std, noise_sigma, to_matching_scale
from tracker.errors import SceneError
from tracker.frames import Pose


@dataclass(frozen=True)
class VisodomParams:
    """Tolerances of image visual odometry.

    downsample : 4, the 1024 x 1024 Navcam frame averaged to 256 x 256 (Maimone et al. 2007)
    el_deg, az_deg : -45, 0: the Navcams look down-forward at the ground the rover drives onto, which
        stays in view over a step (MER Visodom pointed at nearby terrain); the body stays out of view
    max_features : 150 corners at least `min_distance_px` 8 apart (1/32 of the image: spread over it)
    texture_to_noise : 3.0, a corner needs a local (7 x 7) contrast of 3 times the image noise: on a
        featureless surface noise alone makes no features
    min_features : 20 stereo-ranged features in the previous pair, else "too few features"
    min_inliers : 12 features agreeing with the rigid motion, and at least `min_inlier_fraction` 0.5
        of those tracked, else the fit "did not converge" (3 points fix a rigid motion; 12 leave 4 times
        that for the consistency check)
    max_translation_m, max_rotation_deg : 0.75 m, 18 deg: a larger commanded motion between pairs is
        "too large to track" (Maimone et al. 2007's rule, see the module docstring)
    lk_window_px, lk_levels : 15 px, 3 pyramid levels (reach about 15 * 2^3 px = 120 px at 256)
    fb_tolerance_px : 0.5 px, forward-backward tracking must return within this (a consistency check)
    epipolar_tolerance_px : 1.0 px at 256 (the paper's +/-2 px of point stereo at 1024 is 0.5 px here;
        1 px allows the pointing error between the flight and true models)
    disparity_sigma_px : 0.25 px, the 1-sigma matching error of subpixel tracking at 256 (the paper's
        1 px 3-sigma at 1024 is 0.08 px here; LK on 4x-averaged pixels is taken 3 times worse)
    inlier_sigmas, inlier_floor_m : 3 sigma of the two stereo range errors, plus 5 mm
    ransac_iterations : 200 draws of 3 points
    """

    downsample: int = 4
    el_deg: float = -45.0
    az_deg: float = 0.0
    max_features: int = 150
    min_distance_px: float = 8.0
    texture_to_noise: float = 3.0
    min_features: int = 20
    min_inliers: int = 12
    min_inlier_fraction: float = 0.5
    max_translation_m: float = 0.75
    max_rotation_deg: float = 18.0
    lk_window_px: int = 15
    lk_levels: int = 3
    fb_tolerance_px: float = 0.5
    epipolar_tolerance_px: float = 1.0
    disparity_sigma_px: float = 0.25
    inlier_sigmas: float = 3.0
    inlier_floor_m: float = 0.005
    ransac_iterations: int = 200

    def __post_init__(self) -> None:
        if self.downsample not in (1, 2, 4, 8):
            raise SceneError(f"VisodomParams.downsample {self.downsample} is not allowed; allowed: 1, 2, 4, 8")
        if self.min_features < 3 or self.min_inliers < 3:
            raise SceneError("VisodomParams.min_features and min_inliers must be >= 3 (a rigid fit needs 3 points)")


@dataclass(frozen=True, eq=False)
class VoPair:
    """One stereo pair as VO keeps it: the 8-bit images, the flight models, the rover pose it was taken
    at (true, for the simulator's bookkeeping only) and the features ranged in it."""

    left_u8: np.ndarray
    right_u8: np.ndarray
    left_cam: CameraModel
    right_cam: CameraModel
    T_site_rover_true: Pose
    features_xy: np.ndarray  # (n, 2) left pixels with a stereo point
    points_rover_m: np.ndarray  # (n, 3) rover frame, through the flight models
    sigma_m: np.ndarray  # (n,) 1-sigma range error


@dataclass(frozen=True, eq=False)
class VoShot:
    """A VO pair taken but not yet developed: everything that fixes its images at the moment it is taken
    (the true pose and head angles after the PMA's move, the noise draw, the sun), so that rendering it
    later, or never when no update needs it, leaves every result as rendering it at once would."""

    T_site_rover_true: Pose
    az_true_rad: float
    el_true_rad: float
    image_index: int
    sun: Any  # tracker.sim.scene.Sun at the moment it was taken


@dataclass(frozen=True)
class VoResult:
    """What one update did: the estimate (None when failed), the reason, and its counts."""

    delta: Pose | None
    reason: str
    n_features: int = 0
    n_tracked: int = 0
    n_inliers: int = 0


def _same_pose(a: Pose, b: Pose) -> bool:
    return bool(np.allclose(a.translation_m, b.translation_m, atol=1e-9)
                and np.allclose(a.rotation, b.rotation, atol=1e-9))


def triangulate_many(left: CameraModel, left_xy: np.ndarray, right: CameraModel, right_xy: np.ndarray,
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Midpoints of closest approach of many ray pairs (as `tracker.stereo.triangulate`, vectorised):
    (points (n, 3), ray gap (n,) m, left range (n,) m); NaN rows for parallel or behind-camera rays."""
    r1 = left.unproject(left_xy)
    r2 = right.unproject(right_xy)
    w0 = left.C - right.C
    b = np.einsum("ij,ij->i", r1, r2)
    d = r1 @ w0
    e = r2 @ w0
    denom = 1.0 - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = (b * e - d) / denom
        s2 = (e - b * d) / denom
    bad = (denom < 1e-14) | ~(s1 > 0) | ~(s2 > 0)
    q1 = left.C + s1[:, None] * r1
    q2 = right.C + s2[:, None] * r2
    p = 0.5 * (q1 + q2)
    gap = np.linalg.norm(q1 - q2, axis=1)
    p[bad] = np.nan
    gap[bad] = np.nan
    return p, gap, np.where(bad, np.nan, s1)


def rigid_fit(p_from: np.ndarray, p_to: np.ndarray, w: np.ndarray | None = None) -> Pose:
    """The rigid motion T minimising sum w |p_to - T p_from|^2 (weighted Kabsch/Horn, SVD)."""
    R, t = _rigid_fit_rt(p_from, p_to, w)
    return Pose(R, t)


def _rigid_fit_rt(p_from: np.ndarray, p_to: np.ndarray, w: np.ndarray | None = None,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """`rigid_fit`'s rotation (3, 3) and translation (3,), without a checked `Pose` (RANSAC draws
    hundreds of hypotheses; the SVD's sign fix makes each a proper rotation)."""
    ww = np.ones(len(p_from)) if w is None else np.asarray(w, dtype=float)
    ww = ww / ww.sum()
    ca = ww @ p_from
    cb = ww @ p_to
    H = ((p_from - ca) * ww[:, None]).T @ (p_to - cb)
    u, _, vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(vt.T @ u.T)) or 1.0)])
    R = vt.T @ D @ u.T
    return R, cb - R @ ca


class ImageVisualOdometry:
    """Visodom from rendered Navcam pairs through a `tracker.sim.rig.SimRig`: the images of the TRUE
    cameras at the TRUE head angles (PMA pointing error included), the geometry of the FLIGHT models at
    the commanded angles. Same interface as `tracker.sim.estimators.VisualOdometry`.

    Each update ranges the previous pair's features, tracks them into the new pair (the search starts
    where the wheel-odometry motion predicts them), ranges them again and fits the rigid motion of the
    rover with RANSAC. The new pair is kept for the next update; a pair is rendered only when an update
    uses it (a step too large for VO renders none).
    """

    name = "visual"

    def __init__(self, rig: Any, params: VisodomParams | None = None) -> None:
        self.rig = rig
        self.params = params if params is not None else VisodomParams()
        self._prev: VoPair | VoShot | None = None
        self._captures = 0
        self.last_failure = ""
        self.last_result: VoResult | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """A new VO session: the previous pair is forgotten (the first update renders its own)."""
        self._prev = None

    # ----- imaging --------------------------------------------------------------------------
    def capture(self, T_site_rover_true: Pose) -> VoPair:
        """Render the VO pair at the true pose and range its features (flight models)."""
        return self.develop(self.take(T_site_rover_true))

    def take(self, T_site_rover_true: Pose) -> VoShot:
        """Point the head for a VO pair at the true pose and fix its noise draw and light, rendering
        nothing yet (`develop` renders it)."""
        p = self.params
        az, el = self.rig.pointing.move(np.radians(p.az_deg), np.radians(p.el_deg))
        shot = VoShot(T_site_rover_true, float(az), float(el), 900000 + self._captures, self.rig.renderer.scene.sun)
        self._captures += 1
        return shot

    def develop(self, shot: VoShot) -> VoPair:
        """Render a taken pair (in the light it was taken in) and range its features (flight models)."""
        p = self.params
        az_cmd, el_cmd = np.radians(p.az_deg), np.radians(p.el_deg)
        true_cams = self.rig.true_mast.cameras(shot.az_true_rad, shot.el_true_rad)
        flight = [c.downsampled(p.downsample) for c in self.rig.flight_mast.cameras(az_cmd, el_cmd)]
        ifov = float(p.downsample) / float(self.rig.true_mast.focal_px)
        imgs = [to_matching_scale(_render_lit(self.rig.renderer, shot, true_cams[eye].downsampled(p.downsample),
                                              eye, ifov)) for eye in (0, 1)]
        xy = self._detect(imgs[0])
        pts, sig, keep = self._range(imgs[0], imgs[1], flight[0], flight[1], xy)
        return VoPair(imgs[0], imgs[1], flight[0], flight[1], shot.T_site_rover_true, xy[keep], pts[keep], sig[keep])

    def _detect(self, left_u8: np.ndarray) -> np.ndarray:
        p = self.params
        sigma_n = noise_sigma(left_u8)
        mask = (local_std(left_u8, 7) >= p.texture_to_noise * max(sigma_n, 0.5)).astype(np.uint8) * 255
        border = p.lk_window_px // 2 + 1
        mask[:border], mask[-border:], mask[:, :border], mask[:, -border:] = 0, 0, 0, 0
        corners = cv2.goodFeaturesToTrack(left_u8, maxCorners=p.max_features, qualityLevel=0.01,
                                          minDistance=p.min_distance_px, mask=mask, blockSize=5)
        if corners is None:
            return np.zeros((0, 2))
        return corners.reshape(-1, 2).astype(np.float64)

    def _lk(self, a: np.ndarray, b: np.ndarray, xy: np.ndarray, guess: np.ndarray | None = None,
            ) -> tuple[np.ndarray, np.ndarray]:
        """Track pixels xy of image a into image b (forward-backward checked): (xy_b (n, 2), ok (n,))."""
        p = self.params
        if len(xy) == 0:
            return np.zeros((0, 2)), np.zeros(0, dtype=bool)
        crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
        win = (p.lk_window_px, p.lk_window_px)
        p0 = xy.astype(np.float32).reshape(-1, 1, 2)
        flags = 0
        p1_init = None
        if guess is not None:
            p1_init = guess.astype(np.float32).reshape(-1, 1, 2).copy()
            flags = cv2.OPTFLOW_USE_INITIAL_FLOW
        p1, st, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, p1_init, winSize=win, maxLevel=p.lk_levels,
                                             criteria=crit, flags=flags)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, p0.copy(), winSize=win, maxLevel=p.lk_levels,
                                                criteria=crit, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        out = p1.reshape(-1, 2).astype(np.float64)
        fb = np.linalg.norm(back.reshape(-1, 2) - xy, axis=1)
        h, w = b.shape
        inside = (out[:, 0] >= 0) & (out[:, 0] <= w - 1) & (out[:, 1] >= 0) & (out[:, 1] <= h - 1)
        ok = (st.ravel() == 1) & (st2.ravel() == 1) & (fb <= p.fb_tolerance_px) & inside
        return out, ok

    def _range(self, left_u8: np.ndarray, right_u8: np.ndarray, left: CameraModel, right: CameraModel,
               xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stereo points (n, 3) of left pixels, their 1-sigma range errors (n,), and which are good."""
        p = self.params
        n = len(xy)
        if n == 0:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool)
        # the disparity of ground 2.5 m away starts the search (the pair's f B / 2.5 m)
        f = float(left.hs)
        baseline = float(np.linalg.norm(right.C - left.C))
        guess = xy - np.array([f * baseline / 2.5, 0.0])
        rxy, ok = self._lk(left_u8, right_u8, xy, guess)
        pts, gap, rng_m = triangulate_many(left, xy, right, rxy)
        with np.errstate(invalid="ignore"):
            gap_px = gap / rng_m * f
            ok &= np.isfinite(gap_px) & (gap_px <= p.epipolar_tolerance_px) & (rng_m < 30.0)
            sigma = rng_m * rng_m / (f * baseline) * p.disparity_sigma_px
        return pts, np.nan_to_num(sigma, nan=1.0), ok

    # ----- the update -----------------------------------------------------------------------
    def try_update(self, true_delta: Pose, commanded_delta: Pose, rng: np.random.Generator, *,
                   T_site_rover_true_start: Pose | None = None, T_site_rover_true_end: Pose | None = None,
                   prior_delta: Pose | None = None) -> Pose | None:
        """Estimated `T_prev_new` from the pairs at the start and end poses, or None (reason in
        `last_failure`); the end pair is kept for the next update. `prior_delta` (the wheel odometry +
        IMU estimate of the motion; default the commanded motion) predicts where the features go;
        `true_delta` is not used (the images carry the truth)."""
        if T_site_rover_true_start is None or T_site_rover_true_end is None:
            raise SceneError("image visual odometry needs the true start and end poses (to render its pairs)")
        prior = prior_delta if prior_delta is not None else commanded_delta
        result = self.update_from_images(T_site_rover_true_start, T_site_rover_true_end, prior, rng)
        self.last_result = result
        self.last_failure = "" if result.delta is not None else result.reason
        return result.delta

    def update(self, true_delta: Pose, commanded_delta: Pose, rng: np.random.Generator, *,
               T_site_rover_est: Pose | None = None, gravity_rover: np.ndarray | None = None,
               T_site_rover_true_start: Pose | None = None, T_site_rover_true_end: Pose | None = None) -> Pose:
        """Estimated `T_prev_new`; when VO fails, the commanded motion (a blind fallback)."""
        delta = self.try_update(true_delta, commanded_delta, rng, T_site_rover_true_start=T_site_rover_true_start,
                                T_site_rover_true_end=T_site_rover_true_end, prior_delta=commanded_delta)
        return commanded_delta if delta is None else delta

    def update_from_images(self, T_start: Pose, T_end: Pose, prior_delta: Pose,
                           rng: np.random.Generator) -> VoResult:
        """One Visodom update between the pair at `T_start` (reused if it was the last one) and a new
        pair at `T_end`; `prior_delta` (wheel odometry, `T_prev_new`) predicts where features go."""
        p = self.params
        prev = self._prev if self._prev is not None and _same_pose(self._prev.T_site_rover_true, T_start) else None
        if prev is None:
            prev = self.take(T_start)
        shot = self.take(T_end)
        self._prev = shot
        # the motion limits need no image: a pair is developed only when an update uses it
        step_m = float(np.linalg.norm(prior_delta.translation_m))
        turn_deg = float(np.degrees(np.arccos(np.clip(0.5 * (np.trace(prior_delta.rotation) - 1.0), -1.0, 1.0))))
        if step_m > p.max_translation_m or turn_deg > p.max_rotation_deg:
            return VoResult(None, f"motion too large to track: {step_m:.2f} m / {turn_deg:.1f} deg between pairs "
                                  f"(limits {p.max_translation_m:.2f} m / {p.max_rotation_deg:.0f} deg)")
        if isinstance(prev, VoShot):
            prev = self.develop(prev)
        n_feat = len(prev.features_xy)
        if n_feat < p.min_features:
            return VoResult(None, f"too few features: {n_feat} ranged in the previous pair (minimum {p.min_features})",
                            n_features=n_feat)
        new = self._prev = self.develop(shot)
        # predicted pixels: the prior motion moves the points into the new rover frame
        pred_rover = prior_delta.inverse().apply(prev.points_rover_m)
        guess, _ = new.left_cam.project(pred_rover, allow_behind=True)
        good = np.all(np.isfinite(guess), axis=1)
        if good.sum() < 4:
            return VoResult(None, f"too few features predicted in view: {int(good.sum())} of {n_feat}",
                            n_features=n_feat)
        guess = np.where(good[:, None], guess, prev.features_xy)
        # the ground seen down-forward stretches by tens of % over a step: warp the previous image by the
        # homography the predicted motion gives its features, so LK only corrects the small remainder
        Hm, _ = cv2.findHomography(prev.features_xy[good], guess[good], 0)
        if Hm is None:
            return VoResult(None, "motion prediction degenerate (no homography)", n_features=n_feat)
        h, w = prev.left_u8.shape
        warped = cv2.warpPerspective(prev.left_u8, Hm, (w, h), flags=cv2.INTER_LINEAR)
        xy_warp = cv2.perspectiveTransform(prev.features_xy.reshape(-1, 1, 2), Hm).reshape(-1, 2)
        xy_new, ok = self._lk(warped, new.left_u8, xy_warp, guess)
        ok &= good
        pts_new, sig_new, ok_st = self._range(new.left_u8, new.right_u8, new.left_cam, new.right_cam, xy_new)
        ok &= ok_st
        n_trk = int(ok.sum())
        if n_trk < p.min_inliers:
            return VoResult(None, f"too few features tracked: {n_trk} of {n_feat} (minimum {p.min_inliers})",
                            n_features=n_feat, n_tracked=n_trk)
        a = pts_new[ok]  # new rover frame
        b = prev.points_rover_m[ok]  # previous rover frame
        tol = p.inlier_sigmas * np.hypot(sig_new[ok], prev.sigma_m[ok]) + p.inlier_floor_m
        T, best = _ransac_rigid_fit(a, b, tol, sig_new[ok] ** 2 + prev.sigma_m[ok] ** 2, p.ransac_iterations, rng)
        n_in = int(best.sum())
        if n_in < p.min_inliers or n_in < p.min_inlier_fraction * n_trk:
            return VoResult(None, f"motion fit did not converge: {n_in} of {n_trk} tracked features agree "
                                  f"(minimum {p.min_inliers} and {p.min_inlier_fraction:.0%})",
                            n_features=n_feat, n_tracked=n_trk, n_inliers=n_in)
        return VoResult(T, "ok", n_features=n_feat, n_tracked=n_trk, n_inliers=n_in)


def _render_lit(renderer: Any, shot: VoShot, camera: CameraModel, eye: int, ifov_rad: float) -> np.ndarray:
    """One eye of a taken pair, through a copy of the renderer lit as at the take when the sun has moved
    since (the copy shares the BVH and textures; its rays are counted on the renderer)."""
    lit = renderer
    if renderer.scene.sun is not shot.sun:
        lit = copy.copy(renderer)
        lit.set_sun(shot.sun)
    before = lit.rays_cast
    image: np.ndarray = lit.render_camera(shot.T_site_rover_true, camera, shot.az_true_rad, shot.el_true_rad,
                                          image_index=shot.image_index, eye=eye, ifov_rad=ifov_rad)
    if lit is not renderer:
        renderer.rays_cast += lit.rays_cast - before
    return image


def _ransac_rigid_fit(a: np.ndarray, b: np.ndarray, tol: np.ndarray, var_m2: np.ndarray, iterations: int,
                      rng: np.random.Generator) -> tuple[Pose, np.ndarray]:
    """(T mapping points `a` (n, 3) onto `b`, inliers (n,) bool): RANSAC over 3-point fits, each point an
    inlier within its `tol` (m), then three refits on the inliers weighted by 1 / `var_m2` (their stereo
    variances). The last fit is returned with its inliers (too few inliers: the caller refuses it)."""
    best = _ransac_inliers(a, b, tol, iterations, rng)
    T = Pose.identity()
    for _ in range(3):  # refine on the inliers, weighted by the stereo errors
        if best.sum() < 3:
            break
        T = rigid_fit(a[best], b[best], 1.0 / var_m2[best])
        best = np.linalg.norm(T.apply(a) - b, axis=1) <= tol
    return T, best


def _ransac_inliers(a: np.ndarray, b: np.ndarray, tol: np.ndarray, iterations: int,
                    rng: np.random.Generator) -> np.ndarray:
    """RANSAC's best inliers (n,) bool: the first of `iterations` 3-point fits with the most points of
    `a` within `tol` of `b` (none: all False). The fits are stacked, not looped: numpy's stacked matmul,
    SVD and det run the same BLAS and LAPACK calls on each 3 x 3, so each fit is the one-at-a-time fit."""
    n = len(a)
    draws = np.array([rng.choice(n, size=3, replace=False) for _ in range(iterations)]).reshape(-1, 3)
    R, t = _rigid_fits_3pt(a[draws], b[draws])
    # as Pose(R, t).apply(a) - b for each fit: (iterations, n) distances
    inl = np.linalg.norm(np.matmul(a, np.swapaxes(R, 1, 2)) + t[:, None, :] - b, axis=2) <= tol
    counts = inl.sum(axis=1)
    if len(counts) == 0 or counts.max() == 0:
        return np.zeros(n, dtype=bool)
    return inl[int(np.argmax(counts))]


def _rigid_fits_3pt(p_from: np.ndarray, p_to: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_rigid_fit_rt` (equal weights) of k stacked 3-point sets (k, 3, 3): rotations (k, 3, 3) and
    translations (k, 3), each operation the one the single fit makes, in its order."""
    ww = np.ones(3) / 3.0
    ca = np.matmul(ww, p_from)  # (k, 3)
    cb = np.matmul(ww, p_to)
    H = np.matmul(np.swapaxes((p_from - ca[:, None, :]) * ww[:, None], 1, 2), p_to - cb[:, None, :])
    u, _, vt = np.linalg.svd(H)
    vt_t, u_t = np.swapaxes(vt, 1, 2), np.swapaxes(u, 1, 2)
    sign = np.sign(np.linalg.det(np.matmul(vt_t, u_t)))
    D = np.zeros_like(H)
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = np.where(sign == 0.0, 1.0, sign)
    R = np.matmul(np.matmul(vt_t, D), u_t)
    return R, cb - np.matmul(R, ca[:, :, None])[:, :, 0]


def straight_drive_errors(scene: Any, rig: Any, *, steps: int = 3, step_m: float = 0.5,
                          seed: int = 0) -> list[dict[str, Any]]:
    """Image VO against the truth over a straight drive of `steps` commands of `step_m` on a scene:
    per step the VO status (and reason), the true step length, the VO motion error (m) and the counts.
    For tests and the report (`python -c` on it prints the figures)."""
    from tracker.sim.rover import RoverOptions, RoverSim

    vo = ImageVisualOdometry(rig)
    rover = RoverSim.from_scene(scene, seed=seed, estimator="visual", options=RoverOptions(visual_odometry=vo))
    out: list[dict[str, Any]] = []
    for _ in range(int(steps)):
        rec = rover.drive_straight(float(step_m))
        r = vo.last_result
        err = float(np.linalg.norm(rec.estimated_delta.translation_m - rec.true_delta.translation_m))
        out.append({"status": rec.visual_odometry, "reason": rec.visual_odometry_reason,
                    "step_m": float(np.linalg.norm(rec.true_delta.translation_m)), "error_m": err,
                    "features": 0 if r is None else r.n_features, "tracked": 0 if r is None else r.n_tracked,
                    "inliers": 0 if r is None else r.n_inliers})
    return out
