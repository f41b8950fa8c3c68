"""The Pancam Mast Assembly (PMA) and its Navcam stereo pair: MER-like geometry in the rover frame.

Gives the left/right CAHVOR models for PMA azimuth/elevation angles, and the angles that put a point at
a left-camera pixel (what the rover does to look at a VTT target).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import CameraModelError, TrackingError
from tracker.frames import rotation_y, rotation_z

_POINTING_TOL_PX = 0.01
_POINTING_MAX_ITER = 30
_FD_STEP_RAD = 1e-6


#: on the raw sol-1869 Spirit EDR label the left Navcam's A points 1.06 deg left of and 3.03 deg above
#: the measured PMA azimuth/elevation (tests/sim/test_mast.py checks it against the label)
SPIRIT_NAVCAM_BORESIGHT_OFFSET_RAD = (-0.0185, 0.0529)


#: on the sol-4709 Opportunity Navcam RDR label (1N546228391RADCYELP0684L0M1) the left Navcam's A points
#: 0.29 deg left of and 3.62 deg above the measured PMA azimuth/elevation
OPPORTUNITY_NAVCAM_BORESIGHT_OFFSET_RAD = (-0.00513, 0.06311)


#: MER Pancam: 1024 x 1024 px at 0.28 mrad/px (16 deg field), stereo baseline 0.30 m on the PMA head
PANCAM_SIZE_PX = 1024
PANCAM_FOCAL_PX = 1.0 / 0.00028
PANCAM_HALF_BASELINE_M = 0.15


def _wrap_pi(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


@dataclass(frozen=True)
class NavcamMast:
    """MER-like PMA with a Navcam stereo pair, all in the rover frame (+X forward, +Y right, +Z down).

    The head turns in azimuth about a vertical (rover +Z) axis through `axis_xy_m`, then in elevation
    about its own horizontal (image-x) axis through a pivot at height `pivot_z_m`. In the head frame
    (x along the boresight, y to the right, z down, origin at the pivot) the camera centres sit at
    `(camera_forward_m, -/+ baseline_m / 2, camera_down_m)`: left camera on the -Y side. At az = el = 0
    both look along rover +X. Azimuth is clockwise from above (+X toward +Y), elevation positive up.

    axis_xy_m : (x, y) metres, where the azimuth axis meets the rover XY plane
    pivot_z_m : metres (rover frame, negative = above the origin), height of the elevation axis
    camera_forward_m, camera_down_m : metres, camera centre offsets from the pivot in the head frame
    baseline_m : metres between the two camera centres
    focal_px : focal length in pixels (1 / IFOV), centre_px : optical centre (x, y) in pixels
    optical_tilt_rad : (x, y) small tilt of the CAHVOR optical axis O off A (toward image +x, +y)
    radial : (R0, R1, R2) CAHVOR radial distortion coefficients
    right_centre_offset_px : (dx, dy) of the right camera's optical centre relative to the left
    el_limits_rad : (min, max) reachable PMA elevation
    """

    axis_xy_m: tuple[float, float] = (0.458, 0.028)
    # PMA_COORDINATE_SYSTEM origin of real Spirit labels: (0.45781, 0.02779, -1.09668); the Navcams
    # ride about 0.14 m above the elevation axis, so C is at z = -1.233 at el = 0 as in the labels
    pivot_z_m: float = -1.097
    # the simulated rover's cameras: 0.136 m above the pivot, the pair centred on it; Spirit's flight
    # values (from the raw sol-1869 EDR label) are in `NavcamMast.spirit()`
    camera_forward_m: float = 0.0
    camera_down_m: float = -0.136
    camera_lateral_m: float = 0.0
    baseline_m: float = 0.20
    # (az, el) of the Navcam boresight from the PMA's zero (a rotation after the head's az, el). The
    # simulated rover's mast has none; the flight calibration measured on a real label is
    # SPIRIT_NAVCAM_BORESIGHT_OFFSET_RAD (use `NavcamMast.spirit()` for real products)
    boresight_offset_rad: tuple[float, float] = (0.0, 0.0)
    width_px: int = 1024
    height_px: int = 1024
    focal_px: float = 1.0 / 0.00082
    centre_px: tuple[float, float] = (511.5, 511.5)
    optical_tilt_rad: tuple[float, float] = (0.004, -0.003)
    radial: tuple[float, float, float] = (0.0, -0.01, 0.02)
    right_optical_tilt_rad: tuple[float, float] = (-0.003, 0.002)
    right_radial: tuple[float, float, float] = (0.0, -0.012, 0.021)
    right_centre_offset_px: tuple[float, float] = (0.0, 0.0)
    el_limits_rad: tuple[float, float] = (-np.pi / 2, np.pi / 2)

    @staticmethod
    def spirit() -> NavcamMast:
        """Spirit's flight Navcam geometry, measured on the raw sol-1869 EDR label: the left camera
        centre at (-0.002, -0.087, -0.154) m from the pivot in the head frame, and the boresight offset
        SPIRIT_NAVCAM_BORESIGHT_OFFSET_RAD, focal length |A x H| and optical centre (A.H, A.V) of that
        label's model. Use it for real products."""
        return NavcamMast(camera_forward_m=-0.002, camera_down_m=-0.154, camera_lateral_m=0.013,
                          boresight_offset_rad=SPIRIT_NAVCAM_BORESIGHT_OFFSET_RAD,
                          focal_px=1188.3, centre_px=(469.93, 516.90))

    @staticmethod
    def opportunity() -> NavcamMast:
        """Opportunity's flight Navcam geometry, measured on the sol-4709 left Navcam RDR label
        (1N546228391RADCYELP0684L0M1, geometry RAW) as `spirit()` was on Spirit's: the PMA pivot is the
        label's MAST_FRAME origin (0.45729, 0.02605, -1.0962) m; the left camera centre, taken into the head
        frame by the measured PMA az/el (140.543, -22.770 deg), sits at (-0.002, -0.087, -0.156) m from it;
        the boresight offset OPPORTUNITY_NAVCAM_BORESIGHT_OFFSET_RAD; focal length |A x H| 1223.3 px, optical
        centre (A.H, A.V) (500.75, 502.78), O 0.0234 / 0.0202 rad off A toward image +x / +y and R of that
        model. No MER1 right-eye label is at hand: the right camera is the 0.20 m baseline away with the
        default right-eye distortion. Use it for real MER1 products."""
        return NavcamMast(axis_xy_m=(0.45729, 0.02605), pivot_z_m=-1.0962,
                          camera_forward_m=-0.002, camera_down_m=-0.156, camera_lateral_m=0.013,
                          boresight_offset_rad=OPPORTUNITY_NAVCAM_BORESIGHT_OFFSET_RAD,
                          focal_px=1223.3, centre_px=(500.75, 502.78), optical_tilt_rad=(0.0234, 0.0202),
                          radial=(0.00096, -0.002183, 0.018547))

    @staticmethod
    def for_rover(instrument_host_id: str) -> NavcamMast:
        """The flight geometry of a real product's rover by its INSTRUMENT_HOST_ID: MER1 Opportunity,
        MER2 Spirit (also the geometry for a label that does not name its rover)."""
        return NavcamMast.opportunity() if instrument_host_id.strip().upper() == "MER1" else NavcamMast.spirit()

    # ----- head geometry ----------------------------------------------------------------------
    def head_rotation(self, az_rad: float, el_rad: float) -> np.ndarray:
        """Rotation (3, 3) head frame -> rover frame: azimuth about +Z, then elevation (up = positive)."""
        # rotation_y(+p) raises +X toward -Z, which is elevation up
        return rotation_z(az_rad) @ rotation_y(el_rad)

    def pivot_rover_m(self) -> np.ndarray:
        """The elevation pivot (3,), metres, rover frame (it does not move with azimuth)."""
        return np.array([self.axis_xy_m[0], self.axis_xy_m[1], self.pivot_z_m])

    def camera_centres(self, az_rad: float, el_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Left and right camera centres (3,) each, metres, rover frame."""
        R = self.head_rotation(az_rad, el_rad)
        half = 0.5 * self.baseline_m
        mid = self.camera_lateral_m
        left = self.pivot_rover_m() + R @ np.array([self.camera_forward_m, mid - half, self.camera_down_m])
        right = self.pivot_rover_m() + R @ np.array([self.camera_forward_m, mid + half, self.camera_down_m])
        return left, right

    def camera_rotation(self, az_rad: float, el_rad: float) -> np.ndarray:
        """Rotation (3, 3) camera frame (x boresight, y image right, z image down) -> rover frame."""
        daz, delv = self.boresight_offset_rad
        return self.head_rotation(az_rad, el_rad) @ rotation_z(daz) @ rotation_y(delv)

    # ----- camera models ----------------------------------------------------------------------
    def _model(self, C: np.ndarray, R_head: np.ndarray, centre: tuple[float, float],
               tilt: tuple[float, float], radial: tuple[float, float, float]) -> CameraModel:
        A = R_head[:, 0]
        hx = R_head[:, 1]   # image +x = head +y (right)
        vy = R_head[:, 2]   # image +y = head +z (down)
        H = self.focal_px * hx + centre[0] * A
        V = self.focal_px * vy + centre[1] * A
        optical = A + tilt[0] * hx + tilt[1] * vy
        optical = optical / np.linalg.norm(optical)
        return CameraModel(C=C, A=A, H=H, V=V, O=optical, R=np.asarray(radial, dtype=float),
                           width_px=self.width_px, height_px=self.height_px, frame="rover")

    def cameras(self, az_rad: float, el_rad: float) -> tuple[CameraModel, CameraModel]:
        """Full-frame left and right CAHVOR models (rover frame) for PMA angles in radians."""
        R = self.camera_rotation(az_rad, el_rad)
        c_left, c_right = self.camera_centres(az_rad, el_rad)
        left = self._model(c_left, R, self.centre_px, self.optical_tilt_rad, self.radial)
        rc = (self.centre_px[0] + self.right_centre_offset_px[0], self.centre_px[1] + self.right_centre_offset_px[1])
        right = self._model(c_right, R, rc, self.right_optical_tilt_rad, self.right_radial)
        return left, right

    def pancam(self, az_rad: float, el_rad: float) -> CameraModel:
        """The left Pancam (CAHV, rover frame) for PMA angles: 1024 x 1024 at 0.28 mrad/px (16 deg), on
        the same head, 0.15 m left of the pair's middle (Pancam's stereo baseline is 0.30 m)."""
        R = self.camera_rotation(az_rad, el_rad)
        C = self.pivot_rover_m() + self.head_rotation(az_rad, el_rad) @ np.array(
            [self.camera_forward_m, self.camera_lateral_m - PANCAM_HALF_BASELINE_M, self.camera_down_m])
        A, hx, vy = R[:, 0], R[:, 1], R[:, 2]
        c = 0.5 * (PANCAM_SIZE_PX - 1)
        return CameraModel(C=C, A=A, H=PANCAM_FOCAL_PX * hx + c * A, V=PANCAM_FOCAL_PX * vy + c * A,
                           width_px=PANCAM_SIZE_PX, height_px=PANCAM_SIZE_PX, frame="rover")

    # ----- pointing ---------------------------------------------------------------------------
    def _left_pixel(self, p: np.ndarray, az: float, el: float) -> np.ndarray:
        left, _ = self.cameras(az, el)
        xy, _ = left.project(p[None, :])
        return xy[0]

    def pointing_for(self, p_rover_m: np.ndarray, pixel_xy: tuple[float, float] | None = None,
                     ) -> tuple[float, float]:
        """PMA (az_rad, el_rad) that put the rover-frame point `p_rover_m` (3,) at a left-camera pixel.

        pixel_xy : (x, y) full-frame left pixel, default the image centre. Newton iteration on the
        projection until it lands within 0.01 px. Raises `TrackingError` for a point at the mast
        itself, a point that needs an elevation beyond `el_limits_rad`, or one that cannot be reached.
        """
        p = np.asarray(p_rover_m, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise TrackingError(f"pointing target must be 3 finite numbers (rover frame, m), got {p_rover_m!r}")
        target = np.asarray(self.centre_px if pixel_xy is None else pixel_xy, dtype=float).reshape(-1)
        if target.shape != (2,) or not np.all(np.isfinite(target)):
            raise TrackingError(f"pixel_xy must be (x, y), got {pixel_xy!r}")
        az, el = self._first_guess(p, target, centring=pixel_xy is None)
        az, el = self._newton_pointing(p, target, az, el)
        az = _wrap_pi(az)
        lo, hi = self.el_limits_rad
        if not lo - 1e-12 <= el <= hi + 1e-12:
            raise TrackingError(
                f"point {p.tolist()} (rover frame) needs PMA elevation {np.degrees(el):.2f} deg; "
                f"allowed {np.degrees(lo):.1f} .. {np.degrees(hi):.1f} deg")
        return az, float(el)

    def _first_guess(self, p: np.ndarray, target: np.ndarray, *, centring: bool) -> tuple[float, float]:
        """(az, el) that Newton starts from: the direction seen from the pivot, corrected for the target
        pixel's angular offset (and, when centring, a few fixed-point steps from the moving camera)."""
        d = p - self.pivot_rover_m()
        dist = float(np.linalg.norm(d))
        min_dist = 2.0 * float(np.linalg.norm([self.camera_forward_m, 0.5 * self.baseline_m,
                                                self.camera_down_m])) + 0.1
        if dist < min_dist:
            raise TrackingError(
                f"point {p.tolist()} (rover frame) is {dist:.3f} m from the PMA head: too close to point "
                f"the Navcams at (needs > {min_dist:.2f} m)")
        az = float(np.arctan2(d[1], d[0]))
        el = float(np.arctan2(-d[2], np.hypot(d[0], d[1])))
        az -= (target[0] - self.centre_px[0]) / self.focal_px
        el += (target[1] - self.centre_px[1]) / self.focal_px
        if centring:
            # centring (what every VTT update asks): the boresight A projects to the optical centre, so
            # make A point from the moving camera centre at the point; a few cheap fixed-point steps bring
            # Newton's first guess to within a small fraction of a pixel
            daz, delv = self.boresight_offset_rad
            for _ in range(4):
                c_left, _ = self.camera_centres(az, el)
                v = p - c_left
                az = float(np.arctan2(v[1], v[0])) - daz
                el = float(np.arctan2(-v[2], np.hypot(v[0], v[1]))) - delv
        return az, el

    def _newton_pointing(self, p: np.ndarray, target: np.ndarray, az: float, el: float) -> tuple[float, float]:
        """Newton iteration on the left projection (finite-difference Jacobian, damped steps) from (az, el)
        until `p` lands within _POINTING_TOL_PX of `target`."""
        err_px = np.inf
        for _ in range(_POINTING_MAX_ITER):
            try:
                xy = self._left_pixel(p, az, el)
                J = np.empty((2, 2))
                J[:, 0] = (self._left_pixel(p, az + _FD_STEP_RAD, el) - xy) / _FD_STEP_RAD
                J[:, 1] = (self._left_pixel(p, az, el + _FD_STEP_RAD) - xy) / _FD_STEP_RAD
            except CameraModelError as err:
                raise TrackingError(
                    f"point {p.tolist()} (rover frame) cannot be brought into the left Navcam: {err}") from err
            r = xy - target
            err_px = float(np.hypot(r[0], r[1]))
            if err_px < _POINTING_TOL_PX:
                return az, el
            try:
                step = np.linalg.solve(J, r)
            except np.linalg.LinAlgError as err:
                raise TrackingError(
                    f"pointing at {p.tolist()} (rover frame) is singular: the point is straight above or "
                    f"below the head (PMA elevation +/-90 deg, azimuth undefined)") from err
            # damp huge steps: the projection is only locally linear
            n = float(np.hypot(step[0], step[1]))
            if n > 0.3:
                step *= 0.3 / n
            az -= float(step[0])
            el -= float(step[1])
        raise TrackingError(f"pointing at {p.tolist()} (rover frame) did not converge (residual {err_px:.3f} px)")
