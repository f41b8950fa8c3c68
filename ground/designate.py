"""Target designation: a left-Navcam pick becomes a 3D target with its 3-sigma uncertainty.

Uses the tracker's own point stereo (`tracker.stereo.point_stereo`), so the planner sees the range the
rover will compute, less one correction the rover does not make: on ground that shears between the
views the match is moved back from its template's texture-weighted row and column to the pick
(`designate_stereo`; the move is reported). Also the paper's other two designation forms (a rover-frame
or site-frame point), the conversions between all three, and the left-only fallbacks (given range,
ground plane).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ground import m2020_products, msl_products
from ground.advisor import advise_designation, rays_to_level_frame, sensor_noise_dn
from ground.advisory import Advisory
from ground.designate_pair import MatchingPair, matched_as_taken, matching_pair, pair_spec
from ground.products import DETECTOR_FRAME_PX, NavcamProduct, site_and_drive
from tracker.camera import CameraModel
from tracker.errors import CameraModelError, FrameError, ProductError, TrackingError, VttError
from tracker.frames import UnknownPose, azimuth_elevation
from tracker.mast import NavcamMast
from tracker.params import VttParams
from tracker.stereo import DISPARITY_SIGMA3_PX, StereoMatch, StereoSearch, epipolar_curve, point_stereo

#: a pick this close to the horizon (site elevation, deg) whose centre patch shows only noise is sky
SKY_CHECK_ELEVATION_DEG = -10.0
CENTRE_PATCH_PX = 5
SKY_TEXTURE_NOISE_RATIO = 1.6
#: the disparity error at 3 sigma: the paper's 1 px of matching and 1 px of the pair's calibration
#: (tracker.stereo's budget, the one dense stereo states too)
DISPARITY_3SIGMA_PX = DISPARITY_SIGMA3_PX
#: a smaller disparity is the sky or the far horizon (about 120 m for the MER Navcam pair): no target
MIN_DESIGNATION_DISPARITY_PX = 2.0
#: the right match, matched back into the left image, must land this close to the pick (left-right check)
LEFT_RIGHT_TOLERANCE_PX = 1.5
#: the left-only ground-plane fallback: the local ground is this far below the rover origin (+Z down);
#: the simulated rover's origin stands 0.30-0.32 m above the ground, MER's about 0.3 m (camera centre
#: 1.23 m above the origin, mast head about 1.5 m above the ground)
GROUND_PLANE_Z_ROVER_M = 0.30
#: 1-sigma uncertainty of the local ground height under the rover for the ground-plane fallback
GROUND_HEIGHT_SIGMA_M = 0.05
#: 1-sigma unknown ground slope (rad, about 1.7 deg) between the rover and the target: the plane's height
#: error grows with distance (measured on the simulated scenes: 0.1 m rms at 3 m, 0.3 m at 10 m)
GROUND_SLOPE_SIGMA_RAD = 0.03
#: 1-sigma relative uncertainty of a range given by the planner with a left image only
GIVEN_RANGE_SIGMA_FRACTION = 0.05
#: stereo partner checks: same rover pose and PMA pointing within these, cameras parallel within 5 deg
#: (the camera centres' distance is the pair's own: `StereoPairSpec.baseline_range_m`)
PARTNER_POSE_TOL_M = 0.01
PARTNER_ANGLE_TOL_DEG = 0.1


class DesignationError(VttError):
    """A pick that cannot become a target (outside the image, the sky, no stereo match, ...)."""


@dataclass
class Designation:
    """A designated target with its uncertainty, in every frame the sequencer needs.

    pixel : (x, y) left full-frame pixel; right_pixel : the stereo match (None without stereo)
    stereo_score, stereo_second_score : NCC of the stereo match and of the best match elsewhere along
        the epipolar line (None without stereo); disparity_px : the match's disparity
    p_rover_m, p_site_m : (3,) target; cov_p_rover_m2, cov_p_site_m2 : (3, 3) covariances, m^2 (the
        site-frame ones NaN where the product gives no rover attitude: `site_frame_unavailable` says why)
    range_m : |p - C_left|; range_3sigma_m : 3 sigma along the line of sight
    method : "stereo", "given_range", "ground_plane", "rover_point" or "site_point"
    pma_az_deg, pma_el_deg : the pointing of the image the pick was made on (from its label)
    centering_pma_az_deg, centering_pma_el_deg : the pointing that would centre the target (None when
        the mast cannot point there)
    in_image : whether `pixel` lies inside the left image (a 3D designation may lie outside it)
    disparity_3sigma_px : the stated disparity error (3 sigma) behind the covariance: the paper's
        matching and calibration budget with the template's shear between the views (stereo only)
    disparity_gradient_px_per_row : the disparity's change per image row across the template, measured
        half a template above and below the pick (None where a probe found no match)
    disparity_shear_correction_px : what was added to the match's disparity to bring it back from its
        template's texture-weighted row and column to the pick's (0 where the shear is not a ramp);
        `disparity_px` includes it
    disparity_gradient_px_per_column : the same change per column, measured half a template left and
        right of the pick
    site_frame_unavailable : None, or why no site-frame answer is made (a Perseverance raw-image record
        gives no rover attitude): the rover-frame answer stands on its own
    image_form_unavailable : None, or why the pick cannot be sent as VTT_DESIGNATE_IMAGE
        (`image_form_unavailable`): a Curiosity or Perseverance image, a Hazcam, a subframe...
    """

    pixel: tuple[float, float]
    right_pixel: tuple[float, float] | None
    stereo_score: float | None
    disparity_px: float | None
    range_m: float
    range_3sigma_m: float
    p_rover_m: np.ndarray
    p_site_m: np.ndarray
    cov_p_rover_m2: np.ndarray
    cov_p_site_m2: np.ndarray
    method: str
    pma_az_deg: float | None
    pma_el_deg: float | None
    centering_pma_az_deg: float | None = None
    centering_pma_el_deg: float | None = None
    advisories: list[Advisory] = field(default_factory=list)
    product: str = ""
    stereo_second_score: float | None = None
    in_image: bool = True
    disparity_3sigma_px: float | None = None
    disparity_gradient_px_per_row: float | None = None
    disparity_shear_correction_px: float = 0.0
    disparity_gradient_px_per_column: float | None = None
    site_frame_unavailable: str | None = None
    image_form_unavailable: str | None = None

    @property
    def ellipsoid_3sigma_site(self) -> tuple[np.ndarray, np.ndarray]:
        """Semi-axes lengths (3,) in metres and axes (3, 3) columns, site frame, of the 3-sigma ellipsoid."""
        w, v = np.linalg.eigh(0.5 * (self.cov_p_site_m2 + self.cov_p_site_m2.T))
        return 3.0 * np.sqrt(np.clip(w, 0.0, None)), v

    def to_dict(self) -> dict[str, Any]:
        # the semi-axes' lengths are the same in every frame: taken from the rover frame's covariance
        axes = 3.0 * np.sqrt(np.clip(np.linalg.eigvalsh(0.5 * (self.cov_p_rover_m2 + self.cov_p_rover_m2.T)),
                                     0.0, None))
        site_known = self.site_frame_unavailable is None
        return {
            "product": self.product,
            "pixel": [float(v) for v in self.pixel],
            "in_image": self.in_image,
            "right_pixel": None if self.right_pixel is None else [float(v) for v in self.right_pixel],
            "stereo_score": self.stereo_score,
            "stereo_second_score": self.stereo_second_score,
            "disparity_px": self.disparity_px,
            "disparity_3sigma_px": self.disparity_3sigma_px,
            "disparity_gradient_px_per_row": self.disparity_gradient_px_per_row,
            "disparity_shear_correction_px": self.disparity_shear_correction_px,
            "disparity_gradient_px_per_column": self.disparity_gradient_px_per_column,
            "range_m": self.range_m,
            "range_3sigma_m": self.range_3sigma_m,
            "method": self.method,
            "p_rover_m": [float(v) for v in self.p_rover_m],
            "p_site_m": [float(v) for v in self.p_site_m] if site_known else None,
            "cov_p_rover_m2": self.cov_p_rover_m2.tolist(),
            "cov_p_site_m2": self.cov_p_site_m2.tolist() if site_known else None,
            "site_frame_unavailable": self.site_frame_unavailable,
            "ellipsoid_3sigma_axes_m": [float(a) for a in axes],
            "pma_az_deg": self.pma_az_deg,
            "pma_el_deg": self.pma_el_deg,
            "centering_pma_az_deg": self.centering_pma_az_deg,
            "centering_pma_el_deg": self.centering_pma_el_deg,
            "image_form_unavailable": self.image_form_unavailable,
            "advisories": [a.to_dict() for a in self.advisories],
        }


def mast_for(product: NavcamProduct) -> NavcamMast:
    """The PMA/Navcam geometry behind a product: for simulated products (their label carries a
    SIMULATION_TRUTH group) the simulator's mast of the label's rover (`tracker.sim.scene.SIM_ROVERS`: MER1
    Opportunity's measured one, else the generic one); for real ones the flight calibration of the label's
    rover (INSTRUMENT_HOST_ID MER1: Opportunity's, else Spirit's)."""
    label = getattr(product, "label", None)
    try:
        simulated = label is not None and "SIMULATION_TRUTH" in label
        host = str(label.get("INSTRUMENT_HOST_ID", "")) if label is not None else ""
    except (TypeError, AttributeError):
        simulated, host = False, ""
    if simulated:
        from tracker.sim.scene import simulated_mast

        return simulated_mast(host)
    return NavcamMast.for_rover(host)


def paper_range_3sigma_m(range_m: float, focal_px: float, baseline_m: float,
                         disparity_3sigma_px: float = DISPARITY_3SIGMA_PX) -> float:
    """The paper's stereo range error: dR = R^2 / (f B) * dd (about 0.4 m at 10 m for MER Navcam)."""
    return range_m * range_m / (focal_px * baseline_m) * disparity_3sigma_px


def _check_pixel(camera: CameraModel, pixel_xy: tuple[float, float], name: str) -> np.ndarray:
    try:
        px = np.asarray(pixel_xy, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise DesignationError(f"pixel must be two numbers (x, y), got {pixel_xy!r}") from err
    if px.shape != (2,) or not np.all(np.isfinite(px)):
        raise DesignationError(f"pixel must be two finite numbers (x, y), got {pixel_xy!r}")
    if not bool(camera.contains(px)[0]):
        raise DesignationError(
            f"pixel ({px[0]:g}, {px[1]:g}) is outside the {name} image: x must be in [-0.5, {camera.width_px - 0.5:g}] "
            f"and y in [-0.5, {camera.height_px - 0.5:g}] (pixel centres at integers)")
    return px


def _centering(p_rover: np.ndarray, mast: NavcamMast) -> tuple[float | None, float | None]:
    try:
        az, el = mast.pointing_for(p_rover)
    except TrackingError:
        return None, None
    return float(np.degrees(az)), float(np.degrees(el))


def _other_mission(product: NavcamProduct) -> str | None:
    """'Curiosity' or 'Perseverance' for those rovers' products, None for a MER one."""
    if msl_products.is_msl_label(product.label):
        return "Curiosity"
    if product.source_format == m2020_products.SOURCE_FORMAT:
        return "Perseverance"
    return None


def image_form_unavailable(product: NavcamProduct) -> str | None:
    """Why a pick on this image cannot be sent as VTT_DESIGNATE_IMAGE (None: it can). The command carries a
    pixel of the MER Navcam's raw 1024 x 1024 frame and the PMA angles the image was taken at; the rover
    (and the dry-run) reads them through its own Navcam and mast."""
    mission = _other_mission(product)
    if mission is not None:
        return f"a {mission} image: its pixel and mast angles are not a MER Navcam's"
    family = _camera_family(product)
    if family != "NAVCAM":
        return f"a {family or 'camera without an INSTRUMENT_ID'} image: the command takes a MER Navcam pixel"
    if product.pma_az_rad is None or product.pma_el_rad is None:
        return "the image's label has no PMA azimuth/elevation"
    if product.is_linearized:
        return "a linearised image: the command takes a pixel of the raw frame"
    frame = (product.samples, product.lines, product.first_line_sample, product.first_line, product.pixel_averaging)
    if frame != (DETECTOR_FRAME_PX, DETECTOR_FRAME_PX, 1, 1, (1, 1)):
        return (f"a {product.samples} x {product.lines} image from full-frame sample {product.first_line_sample}, "
                f"line {product.first_line}, averaged {product.pixel_averaging[0]} x {product.pixel_averaging[1]}: "
                f"the command takes a pixel of the whole {DETECTOR_FRAME_PX} x {DETECTOR_FRAME_PX} frame")
    return None


def _pointing_fields(left: NavcamProduct, p_rover: np.ndarray, mast: NavcamMast) -> dict[str, Any]:
    """A designation's pointing: the picked image's PMA angles, the PMA pointing that would centre the
    target (None for a Curiosity or Perseverance image: their masts are not the MER PMA the pointing is
    computed for), and whether the pick can go as VTT_DESIGNATE_IMAGE."""
    caz, cel = (None, None) if _other_mission(left) is not None else _centering(p_rover, mast)
    return {"pma_az_deg": _deg(left.pma_az_rad), "pma_el_deg": _deg(left.pma_el_rad), "centering_pma_az_deg": caz,
            "centering_pma_el_deg": cel, "image_form_unavailable": image_form_unavailable(left)}


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))))


@dataclass(frozen=True)
class SiteAnswer:
    """A rover-frame point and covariance in the site frame through the product's rover pose, or NaN with
    the reason where the product gives no rover attitude."""

    p_site_m: np.ndarray
    cov_p_site_m2: np.ndarray
    unavailable: str | None

    @staticmethod
    def of(left: NavcamProduct, p_rover_m: np.ndarray, cov_p_rover_m2: np.ndarray) -> SiteAnswer:
        try:
            R = left.T_site_rover.rotation
            return SiteAnswer(left.T_site_rover.apply(p_rover_m), R @ cov_p_rover_m2 @ R.T, None)
        except FrameError as err:
            return SiteAnswer(np.full(3, np.nan), np.full((3, 3), np.nan), str(err))


def _camera_family(product: NavcamProduct) -> str:
    """The INSTRUMENT_ID without its eye: NAVCAM, FRONT_HAZCAM, REAR_HAZCAM, or Perseverance's FRONT_HAZCAM_A
    of FRONT_HAZCAM_LEFT_A (the eye before the string); '' when the product has none."""
    words = product.instrument_id.strip().upper().split("_")
    return "_".join(w for w in words if w not in ("LEFT", "RIGHT"))


def _right_eye_name(instrument_id: str) -> str:
    """The right eye's INSTRUMENT_ID of a left one (NAVCAM_LEFT -> NAVCAM_RIGHT, FRONT_HAZCAM_LEFT_A ->
    FRONT_HAZCAM_RIGHT_A)."""
    return "_".join("RIGHT" if w == "LEFT" else w for w in instrument_id.strip().upper().split("_"))


def _check_same_camera(left: NavcamProduct, right: NavcamProduct, not_partner: str) -> None:
    """Refuse a right product of another camera pair: an MSL one by its camera and string
    (`msl_products.check_instrument_pair`: NAV_LEFT_B goes with NAV_RIGHT_B), else by the family."""
    if msl_products.is_msl_label(left.label) or msl_products.is_msl_label(right.label):
        try:
            msl_products.check_instrument_pair(left, right)
        except ProductError as err:
            raise DesignationError(f"{not_partner}: {err}") from err
        return
    lfam, rfam = _camera_family(left), _camera_family(right)
    if lfam and rfam and lfam != rfam:
        raise DesignationError(f"{not_partner}: INSTRUMENT_ID {right.instrument_id} is another camera than "
                               f"{left.instrument_id}; allowed: {_right_eye_name(left.instrument_id)}")


def check_stereo_partner(left: NavcamProduct, right: NavcamProduct) -> float:
    """Refuse a right product that is not the left one's stereo partner; returns the baseline (m).

    The partner is the RIGHT eye of the same camera pair (INSTRUMENT_ID without the eye), taken at the same
    rover pose and PMA pointing, with its camera about one baseline of that pair (`pair_spec`) to the right
    of the left camera and looking the same way.
    """
    spec = pair_spec(left)
    lf, rf = left.frame_id.strip().upper(), right.frame_id.strip().upper()
    if lf == "RIGHT" and rf == "LEFT":
        raise DesignationError(f"{left.path} is a RIGHT image and {right.path} a LEFT one: swap --left and --right")
    if lf == "RIGHT":
        raise DesignationError(f"{left.path} is a RIGHT {spec.camera} image (FRAME_ID = RIGHT): pick on the LEFT image")
    if rf == "LEFT":
        raise DesignationError(f"{right.path} is a LEFT {spec.camera} image (FRAME_ID = LEFT): give the RIGHT image "
                               f"of the pair as --right")
    not_partner = f"{right.path} is not the stereo partner of {left.path}"
    _check_same_camera(left, right, not_partner)
    _check_same_pose(left, right, not_partner)
    lc, rc = left.camera, right.camera
    b = rc.C - lc.C
    baseline = float(np.linalg.norm(b))
    lo, hi = spec.baseline_range_m
    if not lo <= baseline <= hi:
        raise DesignationError(f"{not_partner}: camera centres {baseline:.3f} m apart ({spec.camera} pair; "
                               f"allowed {lo}-{hi} m)")
    if float(b @ lc.Hx) < 0.8 * baseline:
        raise DesignationError(f"{not_partner}: its camera is not to the right of the left camera")
    axis_deg = float(np.degrees(np.arccos(np.clip(float(lc.A @ rc.A), -1.0, 1.0))))
    if axis_deg > 5.0:
        raise DesignationError(f"{not_partner}: the cameras look {axis_deg:.1f} deg apart (allowed 5 deg)")
    return baseline


def _pose_change(left: NavcamProduct, right: NavcamProduct) -> tuple[float, float]:
    """How far (m) and by how much (deg) the rover moved between the two products. Where a product gives
    no attitude (a Perseverance raw image) only the site positions its record gives are compared: 0 deg."""
    try:
        dT = left.T_site_rover.inverse().compose(right.T_site_rover)
        return float(np.linalg.norm(dT.translation_m)), _angle_deg(dT.rotation)
    except FrameError:
        a, b = left.T_site_rover, right.T_site_rover
        ta = a.known_translation_m if isinstance(a, UnknownPose) else a.translation_m
        tb = b.known_translation_m if isinstance(b, UnknownPose) else b.translation_m
        return (0.0 if ta is None or tb is None else float(np.linalg.norm(np.asarray(tb) - np.asarray(ta)))), 0.0


def _check_same_pose(left: NavcamProduct, right: NavcamProduct, not_partner: str) -> None:
    cl, cr = site_and_drive(left), site_and_drive(right)
    if cl is not None and cr is not None and cl[0] != cr[0]:
        raise DesignationError(f"{not_partner}: taken at site {cr[0]}, the left at site {cl[0]}")
    attitude_unknown = isinstance(left.T_site_rover, UnknownPose) or isinstance(right.T_site_rover, UnknownPose)
    if attitude_unknown and (cl is None or cl != cr):
        # no attitude to compare: one rover position is what the records' counters say
        raise DesignationError(f"{not_partner}: without a rover attitude the two must name one rover position "
                               f"(site, drive); here {cl} and {cr}")
    moved_m, turned_deg = _pose_change(left, right)
    if moved_m > PARTNER_POSE_TOL_M or turned_deg > PARTNER_ANGLE_TOL_DEG:
        raise DesignationError(
            f"{not_partner}: taken at another rover pose ({moved_m:.3f} m and {turned_deg:.2f} deg apart; "
            f"allowed {PARTNER_POSE_TOL_M} m, {PARTNER_ANGLE_TOL_DEG} deg)")
    for name, a, b in (("azimuth", left.pma_az_rad, right.pma_az_rad), ("elevation", left.pma_el_rad, right.pma_el_rad)):
        if a is not None and b is not None and np.isfinite(a) and np.isfinite(b):
            diff = abs(float(np.degrees((a - b + np.pi) % (2 * np.pi) - np.pi)))
            if diff > PARTNER_ANGLE_TOL_DEG:
                raise DesignationError(f"{not_partner}: PMA {name} differs by {diff:.2f} deg "
                                       f"(allowed {PARTNER_ANGLE_TOL_DEG} deg)")


def _stereo_covariance(point_of: Callable[[np.ndarray], np.ndarray], rxy: np.ndarray, ray: np.ndarray,
                       sigma_disparity_px: float, across_m: float) -> np.ndarray:
    """Covariance (3, 3) of the triangulated point, m^2, in the cameras' frame.

    The pick fixes the left ray, so the stereo error is carried by the right pixel of the matched pair:
    sigma_disparity_px in each right-image coordinate, through the Jacobian of the triangulation
    `point_of(right_xy) -> p` with respect to (xr, yr); along the line of sight this is the paper's
    R^2 / (f B) * sigma. Across the unit left ray `ray`, `across_m` at 1 sigma, isotropic.
    """
    eps = 1e-3
    J = np.empty((3, 2))
    for k in range(2):
        dp = np.zeros(2)
        dp[k] = eps
        J[:, k] = (point_of(rxy + dp) - point_of(rxy - dp)) / (2 * eps)
    return (sigma_disparity_px**2) * (J @ J.T) + across_m**2 * (np.eye(3) - np.outer(ray, ray))


def _line_of_sight_3sigma(cov: np.ndarray, p: np.ndarray, C: np.ndarray) -> float:
    u = (p - C) / np.linalg.norm(p - C)
    return 3.0 * float(np.sqrt(max(0.0, u @ cov @ u)))


def _site_elevation_deg(left: NavcamProduct, px: np.ndarray) -> float:
    """The pick's ray's elevation above the site's horizon (deg); above the rover's own x-y plane where the
    product gives no rover attitude (`advisor.rays_to_level_frame`)."""
    _, el = azimuth_elevation(rays_to_level_frame(left, left.camera.unproject(px)))
    return float(np.degrees(el))


@dataclass(frozen=True)
class _Shear:
    """The template's shear between the views: what it moves the disparity by and adds to its error
    (pixels, both axes), and the disparity's gradient per row and per column (None without probes)."""

    correction_px: float
    sigma_px: float
    gradient_rows: float | None
    gradient_columns: float | None


def designate_stereo(left: NavcamProduct, right: NavcamProduct, pixel_xy: tuple[float, float], *,
                     params: VttParams | None = None, mast: NavcamMast | None = None,
                     disparity_3sigma_px: float = DISPARITY_3SIGMA_PX, advise: bool = True,
                     local_solar_time_h: float | None = None) -> Designation:
    """Designate from a left pixel with the right product: point stereo, triangulation, uncertainty.

    A Navcam or a Hazcam pair (`ground.designate_pair`; a CAHVORE pair is matched re-posed to a common
    linear CAHV pair, triangulated along the real rays from their pupils). The paper's uncertainty:
    `disparity_3sigma_px` at 3 sigma (the paper's 1 px: matching and calibration) carried by the right pixel
    through the triangulation's Jacobian (the pick fixes the left ray), R^2 / (f B) along the line of
    sight; across it, the pair's pointing knowledge (`StereoPairSpec`); plus the template's shear
    between the views (`_template_shear`), which the rover's own point stereo does not correct.
    Refuses (DesignationError) a pick outside the image or within half a template of its edge, a right
    product that is not the stereo partner, a pick without a stereo match (score below
    `params.stereo_min`, or failing the left-right check), and the sky or far horizon (disparity < 2 px).
    """
    params, mast, spec, lc = params or VttParams(), mast or mast_for(left), pair_spec(left), left.camera
    px = _check_pixel(lc, pixel_xy, f"left ({left.path})")
    baseline = check_stereo_partner(left, right)
    half = params.template_size_px // 2
    if not bool(lc.contains(px, margin_px=half + 0.5)[0]):
        raise DesignationError(f"pixel ({px[0]:g}, {px[1]:g}) is within {half} px of the image edge: the "
                               f"{params.template_size_px} x {params.template_size_px} template does not fit")
    where = f"pixel ({px[0]:g}, {px[1]:g})"
    # the pick's own pixels first: sky just above the horizon can match by the terrain under the template
    # (or fail the left-right check on the horizon's edge); either way the planner is told it is sky
    el_deg = _site_elevation_deg(left, px)
    _check_not_sky(np.asarray(left.image, dtype=np.float32), px, el_deg, where)
    try:
        mp = matching_pair(left, right, px)
    except TrackingError as err:
        raise DesignationError(f"no stereo for {where}: {err}") from err
    d_max = mp.left.hs * baseline / spec.min_range_m
    st = _checked_match(mp, params, d_max, where, el_deg, baseline)
    shear = _template_shear(mp, st, params, d_max, disparity_3sigma_px)
    right_xy = np.asarray(st.right_xy, dtype=float)
    if shear.correction_px != 0.0:
        curve = epipolar_curve(mp.left, mp.left_xy, mp.right, disparity_max_px=d_max)
        right_xy = right_xy + curve.point_at(st.disparity_px + shear.correction_px) - curve.point_at(st.disparity_px)
    point_of = mp.point_of(px)
    try:
        p_rover = point_of(right_xy)
        origin, ray = lc.unproject_rays(px)
    except (TrackingError, CameraModelError) as err:
        raise DesignationError(f"stereo for {where} cannot be triangulated: {err}") from err
    if (p_rover - lc.C) @ lc.A <= 0:
        raise DesignationError(f"stereo for {where} triangulates behind the camera")
    rng = float(np.linalg.norm(p_rover - origin))
    sigma_d = float(np.hypot(disparity_3sigma_px / 3.0, shear.sigma_px))
    across_m = rng * mp.ifov_rad(px) * spec.pointing_sigma_px
    cov_rover = _stereo_covariance(point_of, right_xy, ray, sigma_d, across_m)
    d = _stereo_designation(left, px, mp.product_right_xy(right_xy), p_rover, cov_rover, origin, mast)
    d.stereo_score, d.stereo_second_score = float(st.score), float(st.second_score)
    d.disparity_px, d.disparity_3sigma_px = float(st.disparity_px) + shear.correction_px, 3.0 * sigma_d
    d.disparity_gradient_px_per_row, d.disparity_gradient_px_per_column = shear.gradient_rows, shear.gradient_columns
    d.disparity_shear_correction_px = shear.correction_px
    if advise:
        d.advisories = _advise_stereo(d, mp, left, right, right_xy, params, local_solar_time_h)
    return d


def _stereo_designation(left: NavcamProduct, px: np.ndarray, right_xy: np.ndarray, p_rover: np.ndarray,
                        cov_rover: np.ndarray, origin: np.ndarray, mast: NavcamMast) -> Designation:
    """The stereo designation's geometry: its point and covariance in both frames, range from the left
    ray's origin (C, or the pick's entrance pupil) and its 3 sigma along the line of sight."""
    site = SiteAnswer.of(left, p_rover, cov_rover)
    return Designation(
        pixel=(float(px[0]), float(px[1])), right_pixel=(float(right_xy[0]), float(right_xy[1])),
        stereo_score=None, disparity_px=None, range_m=float(np.linalg.norm(p_rover - origin)),
        range_3sigma_m=_line_of_sight_3sigma(cov_rover, p_rover, origin), p_rover_m=p_rover,
        p_site_m=site.p_site_m, cov_p_rover_m2=cov_rover, cov_p_site_m2=site.cov_p_site_m2,
        site_frame_unavailable=site.unavailable, method="stereo", product=str(left.path),
        **_pointing_fields(left, p_rover, mast))


def _advise_stereo(d: Designation, mp: MatchingPair, left: NavcamProduct, right: NavcamProduct,
                   right_xy: np.ndarray, params: VttParams, local_solar_time_h: float | None) -> list[Advisory]:
    """The advisories of a stereo designation, judged on the pair the matching ran on (a re-posed Hazcam
    pair's images, models and pixels: its disparities are the ones the rock-boundary probes compare)."""
    if not mp.rectified:
        return advise_designation(d, left, right, params=params, local_solar_time_h=local_solar_time_h)
    seen = dataclasses.replace(d, pixel=(float(mp.left_xy[0]), float(mp.left_xy[1])),
                               right_pixel=(float(right_xy[0]), float(right_xy[1])))
    lv = dataclasses.replace(left, image=mp.left_image, camera=mp.left)
    rv = dataclasses.replace(right, image=mp.right_image, camera=mp.right)
    return advise_designation(seen, lv, rv, params=params, local_solar_time_h=local_solar_time_h)


def _checked_match(mp: MatchingPair, params: VttParams, d_max: float, where: str, el_deg: float,
                   baseline: float) -> StereoMatch:
    """The pick's point-stereo match on the matching pair, refused (DesignationError) without a match
    over `params.stereo_min`, below `MIN_DESIGNATION_DISPARITY_PX`, failing the left-right check, or
    triangulating behind the camera."""
    limg, lc, rimg, rc, px = mp.left_image, mp.left, mp.right_image, mp.right, mp.left_xy
    try:
        st = point_stereo(limg, lc, rimg, rc, (float(px[0]), float(px[1])),
                          StereoSearch(template_size_px=params.template_size_px,
                                       epipolar_tolerance_px=params.epipolar_tolerance_px,
                                       disparity_min_px=0.0, disparity_max_px=d_max))
    except TrackingError as err:
        raise DesignationError(f"no stereo match for {where}: {err}") from err
    if st.score < params.stereo_min:
        if el_deg > 0.0:
            what = f"looks at the sky (the ray points {el_deg:.1f} deg above the horizon)"
        else:
            what = "has no stereo match (sky beyond the terrain, a featureless patch, or a spot the right camera cannot see)"
        raise DesignationError(f"{where} {what}: stereo score {st.score:.2f} is below {params.stereo_min:.2f}; "
                               f"pick textured ground or rock")
    if st.disparity_px < MIN_DESIGNATION_DISPARITY_PX:
        what = "the sky" if el_deg > 0.0 else "the far horizon"
        raise DesignationError(f"{where} looks at {what}: disparity {st.disparity_px:.2f} px is below "
                               f"{MIN_DESIGNATION_DISPARITY_PX:g} px (range beyond "
                               f"{lc.hs * baseline / MIN_DESIGNATION_DISPARITY_PX:.0f} m): no target to approach")
    try:
        back = point_stereo(rimg, rc, limg, lc, st.right_xy,
                            StereoSearch(template_size_px=params.template_size_px,
                                         epipolar_tolerance_px=params.epipolar_tolerance_px, disparity_min_px=0.0,
                                         disparity_max_px=d_max))
        lr_px = float(np.hypot(back.right_xy[0] - px[0], back.right_xy[1] - px[1]))
    except TrackingError:
        lr_px = float("inf")
    if lr_px > LEFT_RIGHT_TOLERANCE_PX:
        raise DesignationError(
            f"{where} has no reliable stereo match: its right match ({st.right_xy[0]:.1f}, {st.right_xy[1]:.1f}) "
            f"matches back to a left pixel {lr_px:.1f} px away (allowed {LEFT_RIGHT_TOLERANCE_PX} px); the true "
            f"match is probably outside the right image or hidden from the right camera")
    if (np.asarray(st.p_m, dtype=float) - lc.C) @ lc.A <= 0:
        raise DesignationError(f"stereo for {where} triangulates behind the camera")
    return st


def _template_shear(mp: MatchingPair, st: StereoMatch, params: VttParams, d_max: float,
                    budget_px: float) -> _Shear:
    """The template's shear between the views, along its rows and along its columns, on the matching pair.

    Where the disparity changes across the template (ground seen
    obliquely: about B / H = 0.2 / 1.5 = 0.13 px per row on level ground, measured by point stereo half a
    template above and below the pick, and likewise left and right of it per column), the NCC match
    lands on the disparity of the row and column where the template's texture lies
    (`template_texture_moments`: rows and columns weighted by their squared gradient along x), not the
    pick's. Along each axis where both probes and the match agree with such a ramp (the match within
    `budget_px` of where it puts the texture's mean), the disparity is moved back to the pick
    (`disparity_shear_correction_px`, both axes summed) and the texture's spread times the gradient is
    added to the error; otherwise (a range step, one probe) nothing is moved and the whole offset is
    error. On the downlinked default pair the stated 3 sigma holds 97.9 % of the picks (95.5 % with the
    shear as error only, 89.5 % without it), and the correction takes the matching error of ground
    picks on the ideal pair from 0.42 to 0.18 px rms (tests/ground/test_designate_realistic.py and
    test_designate.py).
    """
    half = params.template_size_px // 2
    d_match = float(st.disparity_px)
    correction, sigmas, gradients = 0.0, [], {}
    for axis in ("rows", "columns"):
        probes = _disparity_probes(mp.left_image, mp.left, mp.right_image, mp.right, mp.left_xy, params, d_max, axis)
        g = _disparity_gradient(probes, d_match, half)
        gradients[axis] = g
        if g is None:
            continue
        mean, spread = template_texture_moments(mp.left_image, mp.left_xy, half, axis)
        c, sigma = _shear_term(probes, d_match, g, mean, spread, half, budget_px)
        correction += c
        sigmas.append(sigma)
    return _Shear(correction, float(np.sqrt(sum(v * v for v in sigmas))), gradients["rows"], gradients["columns"])


def _disparity_probes(limg: np.ndarray, lc: CameraModel, rimg: np.ndarray, rc: CameraModel, px: np.ndarray,
                      params: VttParams, d_max: float, axis: str = "rows") -> dict[int, float]:
    """Point stereo half a template before (-half) and after (+half) the pick, above and below it
    (`axis` "rows") or left and right of it ("columns"): {offset: disparity} for each probe that stays
    in the image and finds a match over `params.stereo_min`."""
    half = params.template_size_px // 2
    found: dict[int, float] = {}
    for k in (-half, half):
        q = (float(px[0]), float(px[1]) + k) if axis == "rows" else (float(px[0]) + k, float(px[1]))
        if not bool(lc.contains(np.array(q), margin_px=half + 0.5)[0]):
            continue
        try:
            m = point_stereo(limg, lc, rimg, rc, q,
                             StereoSearch(template_size_px=params.template_size_px,
                                          epipolar_tolerance_px=params.epipolar_tolerance_px, disparity_min_px=0.0,
                                          disparity_max_px=d_max))
        except TrackingError:
            continue
        if m.score >= params.stereo_min:
            found[k] = float(m.disparity_px)
    return found


def _disparity_gradient(probes: dict[int, float], disparity_px: float, half: int) -> float | None:
    """The disparity's change per pixel across the pick's template, along the probes' axis: between the
    two probes, or on one side against the pick's own disparity where the other probe left the image
    or found no match (None when neither did). A range step within half a template (a rock's edge)
    reads as a large gradient, and widens the stated error as it should."""
    if len(probes) == 2:
        return (probes[half] - probes[-half]) / (2.0 * half)
    if len(probes) == 1:
        k, d = next(iter(probes.items()))
        return (d - float(disparity_px)) / float(k)
    return None


def _shear_term(probes: dict[int, float], d_match: float, gradient: float, mean: float, spread: float,
                half: int, budget_px: float) -> tuple[float, float]:
    """(correction, sigma) of the disparity for one axis of the template's shear. On a ramp (both probes,
    and the match within `budget_px` of where the ramp puts the texture's mean): the match moves back to
    the pick by -gradient * mean, and gradient * spread stays as its error. Anything else (a range step,
    a probe on other ground, one probe) moves nothing and keeps the whole offset as error."""
    if len(probes) == 2:
        ramp_match = 0.5 * (probes[-half] + probes[half]) + gradient * mean
        if abs(ramp_match - d_match) <= budget_px:
            return -gradient * mean, abs(gradient) * spread
    return 0.0, abs(gradient) * float(np.hypot(mean, spread))


def template_texture_moments(image: np.ndarray, px: np.ndarray, half: int, axis: str = "rows") -> tuple[float, float]:
    """Where a template's matching weight lies across its rows (`axis` "rows") or its columns
    ("columns"): the weighted mean offset from the centre and the weighted spread about it (pixels),
    each row or column weighted by its squared gradient along x (the epipolar direction, nearly
    horizontal for the Navcam pair). An NCC match localizes by those gradients, so on a template whose
    disparity changes by `g` per row (or column) it lands on the disparity of that mean row (or
    column), off the centre's by g * mean, uncertain by about g * spread."""
    x, y = int(round(float(px[0]))), int(round(float(px[1])))
    patch = np.asarray(image[y - half:y + half + 1, x - half - 1:x + half + 2], dtype=float)
    if patch.shape != (2 * half + 1, 2 * half + 3):
        return 0.0, half / float(np.sqrt(3.0))
    gx2 = (0.5 * (patch[:, 2:] - patch[:, :-2])) ** 2
    w = gx2.sum(axis=1 if axis == "rows" else 0)
    if float(w.sum()) <= 0.0:
        return 0.0, half / float(np.sqrt(3.0))
    k = np.arange(-half, half + 1, dtype=float)
    mean = float(w @ k / w.sum())
    return mean, float(np.sqrt(w @ (k - mean) ** 2 / w.sum()))


def _check_not_sky(limg: np.ndarray, px: np.ndarray, el_deg: float, where: str) -> None:
    """A pick near or above the horizon whose own few pixels show nothing but sensor noise is sky.

    A 21 px template centred on sky just above the horizon still matches by the terrain in its lower
    part, with a high score: the range would belong to the ground below, not to the pick.
    """
    if el_deg < SKY_CHECK_ELEVATION_DEG:
        return
    h = CENTRE_PATCH_PX // 2
    x, y = int(round(px[0])), int(round(px[1]))
    patch = limg[max(0, y - h):y + h + 1, max(0, x - h):x + h + 1]
    std, noise = float(patch.std()), sensor_noise_dn(float(patch.mean()))
    if std < SKY_TEXTURE_NOISE_RATIO * noise:
        raise DesignationError(
            f"{where} looks at the sky just above the horizon (site elevation {el_deg:.1f} deg; the "
            f"{CENTRE_PATCH_PX} x {CENTRE_PATCH_PX} px around it vary by {std:.1f} DN, no more than sensor "
            f"noise of {noise:.1f} DN): its stereo range would come from the terrain below; pick ground or rock")


def ground_plane_range_sigma_m(ray_z: float, range_m: float) -> float:
    """1-sigma range error (m) of the ground-plane fallback: the plane's height error (flat part plus
    the unknown slope times the horizontal distance) divided by the ray's downward component."""
    horizontal_m = range_m * float(np.sqrt(max(0.0, 1.0 - ray_z * ray_z)))
    sigma_h = float(np.hypot(GROUND_HEIGHT_SIGMA_M, GROUND_SLOPE_SIGMA_RAD * horizontal_m))
    return sigma_h / ray_z


def _check_ground_plane_known(left: NavcamProduct) -> None:
    """The ground-plane fallback's height of the rover frame above the ground is MER's
    (`GROUND_PLANE_Z_ROVER_M`): refuse it, by name, for a Curiosity or Perseverance product, whose rover
    frame's height above the ground is not known here."""
    if msl_products.is_msl_label(left.label):
        rover = "a Curiosity"
    elif left.source_format == m2020_products.SOURCE_FORMAT:
        rover = "a Perseverance"
    else:
        return
    raise DesignationError(f"{left.path}: the left-image ground-plane range needs the rover frame's height above "
                           f"the ground, known here for MER ({GROUND_PLANE_Z_ROVER_M} m) and not for {rover} "
                           f"product; give a range (`vtt designate --range-m`, the browser's \"Range, left image only\") or the "
                           f"right image (`--right`, or the pair opened together)")


def designate_left_only(left: NavcamProduct, pixel_xy: tuple[float, float], *, range_m: float | None = None,
                        params: VttParams | None = None, mast: NavcamMast | None = None,
                        ground_z_rover_m: float = GROUND_PLANE_Z_ROVER_M, advise: bool = True,
                        local_solar_time_h: float | None = None) -> Designation:
    """Designate with a left product alone: along the pixel's ray at a given range (method
    "given_range", 5 % at 1 sigma), or where the ray meets the local ground plane z = ground_z_rover_m
    in the rover frame (method "ground_plane", with the plane's height and slope uncertainty). Both
    are far less certain than stereo; across the ray, the pair's pointing knowledge at 1 sigma
    (`StereoPairSpec.pointing_sigma_px`)."""
    params = params or VttParams()
    mast = mast or mast_for(left)
    lc = left.camera
    px = _check_pixel(lc, pixel_xy, f"left ({left.path})")
    origin, ray = lc.unproject_rays(px)  # C, or a CAHVORE ray's own entrance pupil
    across_sigma = lc.internals().ifov_rad * pair_spec(left).pointing_sigma_px
    if range_m is not None:
        if not np.isfinite(range_m) or range_m <= 0:
            raise DesignationError(f"the given range must be a positive number of metres, got {range_m!r}")
        rng = float(range_m)
        sigma_along = GIVEN_RANGE_SIGMA_FRACTION * rng
        method = "given_range"
    else:
        _check_ground_plane_known(left)
        dz = ground_z_rover_m - origin[2]
        if ray[2] <= 1e-6 or dz <= 0:
            el = _site_elevation_deg(left, px)
            raise DesignationError(
                f"pixel ({px[0]:g}, {px[1]:g}) looks {'above' if el > 0 else 'along'} the horizon "
                f"(site elevation {el:.1f} deg): the ray never meets the ground plane; "
                f"give a range (--range-m) or a right image")
        rng = float(dz / ray[2])
        sigma_along = ground_plane_range_sigma_m(float(ray[2]), rng)
        method = "ground_plane"
    p_rover = origin + rng * ray
    a = ray
    b = np.cross(a, [0.0, 0.0, 1.0])
    b = b / np.linalg.norm(b) if np.linalg.norm(b) > 1e-9 else np.array([0.0, 1.0, 0.0])
    c = np.cross(a, b)
    s_across = across_sigma * rng
    cov_rover = (sigma_along**2) * np.outer(a, a) + (s_across**2) * (np.outer(b, b) + np.outer(c, c))
    site = SiteAnswer.of(left, p_rover, cov_rover)
    d = Designation(
        pixel=(float(px[0]), float(px[1])), right_pixel=None, stereo_score=None, disparity_px=None,
        range_m=rng, range_3sigma_m=3.0 * sigma_along, p_rover_m=p_rover,
        p_site_m=site.p_site_m, cov_p_rover_m2=cov_rover, cov_p_site_m2=site.cov_p_site_m2,
        site_frame_unavailable=site.unavailable, method=method, product=str(left.path),
        **_pointing_fields(left, p_rover, mast))
    if advise:
        d.advisories = advise_designation(d, left, None, params=params, local_solar_time_h=local_solar_time_h)
    return d


def designate_point(p_m: Any, frame: str, left: NavcamProduct, *, mast: NavcamMast | None = None,
                    sigma_m: float = 0.0, advise: bool = False, params: VttParams | None = None,
                    local_solar_time_h: float | None = None) -> Designation:
    """The paper's 3D forms: a rover-frame or site-frame point, converted into the others (its pixel in
    the left product, the PMA az/el that centres it) through the product's camera and pose.

    sigma_m : the point's isotropic 1-sigma uncertainty (m), if the planner knows one. The pixel may lie
    outside the image (`in_image` False): a 3D target need not be in the picture. A point behind the
    left camera has no pixel: DesignationError.
    """
    mast = mast or mast_for(left)
    try:
        p = np.asarray(p_m, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise DesignationError(f"a 3D designation needs three finite coordinates, got {p_m!r}") from err
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise DesignationError(f"a 3D designation needs three finite coordinates, got {p_m!r}")
    if not np.isfinite(sigma_m) or sigma_m < 0:
        raise DesignationError(f"sigma_m must be a non-negative number of metres, got {sigma_m!r}")
    if frame == "rover":
        p_rover = p
    elif frame == "site":
        try:
            p_rover = left.T_site_rover.inverse().apply(p)
        except FrameError as err:
            raise DesignationError(f"a site-frame point needs the rover's pose: {err}") from err
    else:
        raise DesignationError(f"frame must be 'rover' or 'site', got {frame!r}")
    lc = left.camera
    try:
        xy, _ = lc.project(p_rover)
    except CameraModelError as err:
        raise DesignationError(f"the {frame}-frame point {p.tolist()} is behind the left camera of "
                               f"{left.path}: {err}") from err
    cov_rover = np.eye(3) * sigma_m * sigma_m
    site = SiteAnswer.of(left, p_rover, cov_rover)
    d = Designation(
        pixel=(float(xy[0]), float(xy[1])), right_pixel=None, stereo_score=None, disparity_px=None,
        range_m=float(np.linalg.norm(p_rover - lc.C)), range_3sigma_m=3.0 * sigma_m, p_rover_m=p_rover,
        p_site_m=site.p_site_m, cov_p_rover_m2=cov_rover, cov_p_site_m2=site.cov_p_site_m2,
        site_frame_unavailable=site.unavailable, method=f"{frame}_point", product=str(left.path),
        in_image=bool(lc.contains(np.asarray(xy))[0]), **_pointing_fields(left, p_rover, mast))
    if advise:
        d.advisories = advise_designation(d, left, None, params=params, local_solar_time_h=local_solar_time_h)
    return d


def designate_pixel(left: NavcamProduct, right: NavcamProduct | None, pixel_xy: tuple[float, float], *,
                    range_m: float | None = None, params: VttParams | None = None,
                    local_solar_time_h: float | None = None, advise: bool = True) -> Designation:
    """A pick with whatever the planner has: stereo with a right product, else a given range or the
    ground plane (a range given with a right product is refused: stereo measures it). `advise=False`
    leaves the advisories out (the UI shows the range first, then runs `advise_designation`)."""
    if right is not None:
        if range_m is not None:
            raise DesignationError("a range was given together with a right image: stereo measures the range; "
                                   "drop the range or the right image")
        return designate_stereo(left, right, pixel_xy, params=params, local_solar_time_h=local_solar_time_h,
                                advise=advise)
    return designate_left_only(left, pixel_xy, range_m=range_m, params=params,
                               local_solar_time_h=local_solar_time_h, advise=advise)


def advise_pick(d: Designation, left: NavcamProduct, right: NavcamProduct | None, *,
                params: VttParams | None = None, local_solar_time_h: float | None = None) -> Designation:
    """A copy of `d` (a `designate_pixel(..., advise=False)` answer) with the advisories
    `designate_pixel(..., advise=True)` gives. A stereo pick on a pair matched re-posed (a CAHVORE pair)
    is designated again: its advisories are judged on the re-posed images, whose disparities are not the
    raw images'. Any other pick is advised as it stands, on the products."""
    if right is not None and d.method == "stereo" and not matched_as_taken(left, right):
        return designate_stereo(left, right, d.pixel, params=params, local_solar_time_h=local_solar_time_h)
    out = dataclasses.replace(d)
    out.advisories = advise_designation(out, left, right, params=params, local_solar_time_h=local_solar_time_h)
    return out


def _deg(rad: float | None) -> float | None:
    return None if rad is None or not np.isfinite(rad) else float(np.degrees(rad))

