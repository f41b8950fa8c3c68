"""The target advisor: the paper's operational guidelines and the tracker's own numbers, per pick.

Each check returns `Advisory(code, message, value, limit)` items; a good target gets none. Codes:
ROCK_BOUNDARY, IN_SHADOW, ROVER_SHADOW, LOW_TEXTURE, AMBIGUOUS_PEAK, TOO_FAR, RANGE_UNCERTAIN.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ground.advisory import Advisory
from tracker.daylight import OPTICAL_DEPTH, level_shadow_brightness_ratio, skylight_to_beam
from tracker.detector import navcam_noise_dn
from tracker.errors import FrameError, TrackingError, VttError
from tracker.frames import azimuth_elevation, direction_from_azimuth_elevation
from tracker.mars import DEFAULT_LATITUDE_DEG
from tracker.ncc import ncc_opencv
from tracker.params import VttParams
from tracker.solar_time import local_solar_time_hours
from tracker.stereo import StereoSearch, point_stereo
from tracker.subframe import subframe_origin
from tracker.template import extract_patch

if TYPE_CHECKING:  # type hints only: designate imports this module to advise its designations
    from ground.designate import Designation
    from ground.products import NavcamProduct

#: the paper (3.5): no target within 10 px of a rock boundary
BOUNDARY_RADIUS_PX = 10.0
#: directions probed on the 10 px circle (opposite pairs), for the disparity step
BOUNDARY_DIRECTIONS = 16
#: a disparity step larger than this within 10 px is a range discontinuity: twice the paper's 1 px
#: 3-sigma disparity error, so stereo noise alone does not raise it (measured on simulated ground: 95 %
#: of picks far from rocks stay under it; the 12 cm default target at 10 m gives about 0.1 px)
BOUNDARY_STEP_LIMIT_PX = 2.0
#: too far for a one-sol approach (paper section 2: targets up to 10-20 m)
MAX_RANGE_M = 20.0
#: the largest 3-sigma range error a 10 m approach can absorb before VTT converges
MAX_RANGE_3SIGMA_M = 1.0
#: a second NCC peak this close to the first makes the template ambiguous
AMBIGUOUS_SECOND_PEAK = 0.90
#: expected NCC of the template against a fresh image of the same spot (texture against sensor noise)
#: below which tracking will not hold: the paper's 0.7 loss threshold plus room for warping and light
LOW_TEXTURE_NCC = 0.85
#: a template darker than a quarter of the way from the brightness of shadowed level ground (skylight
#: only, `tracker.daylight`, at the image's sun) to the sunlit terrain of the image sits in a shadow: a
#: limit of 0.50 with a high sun, 0.79 with the sun 11 deg up. On shadow_fault's downlinked pair
#: (`python tests/sim/bench_light.py`) 98.6 % of shadowed ground lies under it but only 86 % of sunlit
#: ground over it: with the sun that low, ground turned away from it is lit at grazing incidence and
#: nearly as dark as a shadow. A brightness cannot tell the two apart, and the advisory says so: both
#: change their look quickly as the sun moves.
SHADOW_LIMIT_FRACTION = 0.25
#: the sun's elevation taken when the image gives none: a high sun, the lowest limit
NO_SUN_ELEVATION_DEG = 90.0
#: pixels whose rays point this far below the horizon count as terrain for the sunlit reference
TERRAIN_BELOW_HORIZON_DEG = 1.0
#: the sunlit reference: this percentile of the terrain's brightness over the whole image
SUNLIT_PERCENTILE = 75.0
#: the rover's mast-head height above the ground, for the length of its shadow
ROVER_SHADOW_HEIGHT_M = 1.5
#: the approach ends this close to the target, where the rover's shadow matters most
APPROACH_END_DISTANCE_M = 1.5
#: the rover's shadow spreads this much either side of the anti-sun azimuth (body and mast width)
ROVER_SHADOW_HALF_ANGLE_DEG = 35.0
#: Mars turns 15 deg per local solar hour
_DEG_PER_SOLAR_HOUR = 15.0


def _advisory(code: str, message: str, value: float | None, limit: float | None) -> Advisory:
    return Advisory(code=code, message=message, value=None if value is None else float(value),
                    limit=None if limit is None else float(limit))


# ----- the sun -----------------------------------------------------------------------------------
def _label_number(label: Any, group: str, key: str) -> float | None:
    try:
        v = label[group][key] if group else label[key]
        return float(getattr(v, "value", v))
    except (KeyError, TypeError, ValueError):
        return None


def _label_solar_hours(product: NavcamProduct) -> float | None:
    text = product.local_true_solar_time
    if not text:
        return None
    try:
        return local_solar_time_hours(str(text))
    except VttError:
        return None


def _rotate(v: np.ndarray, axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues: v (3,) turned by angle_rad about the unit axis (3,), right-handed."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return v * c + np.cross(axis, v) * s + axis * float(axis @ v) * (1.0 - c)


def sun_az_el_deg(product: NavcamProduct, local_solar_time_h: float | None = None, *,
                  latitude_deg: float | None = None) -> tuple[float, float] | None:
    """Sun azimuth/elevation (site frame, deg) at the planned local solar time (hours; None: the
    image's own time).

    From the label's SOLAR_AZIMUTH/ELEVATION at its LOCAL_TRUE_SOLAR_TIME, turned about the celestial
    pole by 15 deg per hour to the planned time (the season stays the label's); a label without the sun
    or its time falls back on the solar model at `latitude_deg` and the label's SOLAR_LONGITUDE (0 if
    absent). `latitude_deg` None: the product's own (`NavcamProduct.site_latitude_deg`: a simulated
    label's, else its rover's landing site), else DEFAULT_LATITUDE_DEG. None when neither the label's sun
    nor a planned time is known.
    """
    if latitude_deg is None:
        latitude_deg = product.site_latitude_deg if product.site_latitude_deg is not None else DEFAULT_LATITUDE_DEG
    label: Any = product.label or {}
    az = _label_number(label, "SITE_DERIVED_GEOMETRY_PARMS", "SOLAR_AZIMUTH")
    el = _label_number(label, "SITE_DERIVED_GEOMETRY_PARMS", "SOLAR_ELEVATION")
    t_label = _label_solar_hours(product)
    if az is not None and el is not None and (local_solar_time_h is None or t_label is not None):
        if local_solar_time_h is None or t_label is None:
            return az % 360.0, el
        lat = np.radians(latitude_deg)
        # the north celestial pole: toward site +X (north), |lat| above (north) or below the horizon
        pole = np.array([np.cos(lat), 0.0, -np.sin(lat)])
        s = direction_from_azimuth_elevation(np.radians(az), np.radians(el))
        # the sky turns clockwise about the north pole seen from inside (east to west): -15 deg/h
        s2 = _rotate(np.asarray(s, dtype=float), pole, -np.radians(_DEG_PER_SOLAR_HOUR * (local_solar_time_h - t_label)))
        a2, e2 = azimuth_elevation(s2)
        return float(np.degrees(a2)) % 360.0, float(np.degrees(e2))
    if local_solar_time_h is None:
        return None
    from tracker.sim.scene import Sun

    ls = _label_number(label, "", "SOLAR_LONGITUDE")
    sun = Sun.from_solar_time(float(local_solar_time_h), latitude_deg, 0.0 if ls is None else ls)
    return sun.azimuth_deg, sun.elevation_deg


# ----- the checks --------------------------------------------------------------------------------
def check_rock_boundary(d: Designation, left: NavcamProduct, right: NavcamProduct | None,
                        params: VttParams) -> list[Advisory]:
    """A range discontinuity within 10 px of the pick (the paper's rock-boundary rule).

    Point stereo (the same 21 x 21 template) at opposite points p +/- v on a 10 px circle: on a smooth
    surface disparity is locally affine, so d(p + v) + d(p - v) - 2 d(p) stays near 0; where a rock edge
    lies between p and the circle it is the disparity step. A boundary where the rock meets the ground
    in front of it has no step and no parallax, and does not fire. Needs the right image (stereo).
    """
    if right is None or d.right_pixel is None or d.disparity_px is None:
        return []
    lc, rc = left.camera, right.camera
    d_max = lc.hs * float(np.linalg.norm(rc.C - lc.C))
    margin = params.template_size_px / 2 + 1
    limg, rimg = np.asarray(left.image, dtype=np.float32), np.asarray(right.image, dtype=np.float32)

    def disparity(q: tuple[float, float]) -> float | None:
        if not bool(lc.contains(np.array(q), margin_px=margin)[0]):
            return None
        try:
            st = point_stereo(limg, lc, rimg, rc, q,
                              StereoSearch(template_size_px=params.template_size_px,
                                           epipolar_tolerance_px=params.epipolar_tolerance_px, disparity_min_px=0.0,
                                           disparity_max_px=d_max))
        except TrackingError:
            return None
        return float(st.disparity_px) if st.score >= params.stereo_min else None

    # the pick's own match as point stereo found it, like the probes' (before the designation moved it
    # back to the pick's row for its template's shear)
    d_match = d.disparity_px - d.disparity_shear_correction_px
    steps = []
    for ang in np.linspace(0.0, np.pi, BOUNDARY_DIRECTIONS // 2, endpoint=False):
        v = BOUNDARY_RADIUS_PX * np.array([np.cos(ang), np.sin(ang)])
        a = disparity((d.pixel[0] + v[0], d.pixel[1] + v[1]))
        b = disparity((d.pixel[0] - v[0], d.pixel[1] - v[1]))
        if a is not None and b is not None:
            steps.append(abs(a + b - 2.0 * d_match))
    if not steps:
        return []
    step = max(steps)
    if step <= BOUNDARY_STEP_LIMIT_PX:
        return []
    jump_m = d.range_m * step / max(d.disparity_px - step, 0.5)
    return [_advisory("ROCK_BOUNDARY",
                      f"the pick is within {BOUNDARY_RADIUS_PX:.0f} px of a rock boundary: the stereo disparity "
                      f"jumps by {step:.1f} px (about {jump_m:.2f} m in range) across it, so the background behind "
                      f"the edge will slide against the target as the rover moves; pick nearer the centre of the "
                      f"rock, or a rock on plain ground", step, BOUNDARY_STEP_LIMIT_PX)]


def sensor_noise_dn(mean_dn: float) -> float:
    """1-sigma sensor noise (DN) of a 12-bit Navcam pixel at `mean_dn` (tracker.detector's model)."""
    return navcam_noise_dn(mean_dn)


def expected_ncc(template: np.ndarray) -> tuple[float, float, float]:
    """(expected NCC, texture std DN, noise std DN) of a template against a fresh image of the same spot:
    the texture variance over texture plus noise, noise from `sensor_noise_dn` at the template mean."""
    noise = sensor_noise_dn(float(template.mean()))
    var_t = float(template.var())
    var_s = max(0.0, var_t - noise * noise)
    ncc = var_s / (var_s + noise * noise) if var_s + noise * noise > 0 else 0.0
    return ncc, float(np.sqrt(var_s)), noise


def check_texture_and_peak(d: Designation, left: NavcamProduct, params: VttParams) -> list[Advisory]:
    """Too little texture for the 21 x 21 template, or a second NCC peak close to the first (in the
    161 px subframe around the pick, or along the stereo epipolar line)."""
    out: list[Advisory] = []
    img = np.asarray(left.image, dtype=np.float32)
    try:
        tpl = extract_patch(img, d.pixel, params.template_size_px)
    except TrackingError:
        return out
    ncc, texture_dn, noise_dn = expected_ncc(tpl)
    n = params.template_size_px
    if ncc < LOW_TEXTURE_NCC:
        out.append(_advisory(
            "LOW_TEXTURE",
            f"the {n} x {n} template has too little texture: {texture_dn:.1f} DN of contrast against "
            f"{noise_dn:.1f} DN of sensor noise, so even a new image of the same spot would match it at only "
            f"NCC {ncc:.2f} (needs {LOW_TEXTURE_NCC:.2f}; tracking is lost below {params.ncc_min:.2f}); "
            f"pick a spot with visible detail", ncc, LOW_TEXTURE_NCC))
        return out
    h, w = img.shape
    size = min(params.subframe_size_px, h, w)
    x0, y0 = subframe_origin(d.pixel, size, w, h)
    window = img[y0:y0 + size, x0:x0 + size]
    second = -1.0
    where = ""
    try:
        m = ncc_opencv(window, tpl)
        second, where = float(m.second_score), f"in the {size}-px subframe around it"
    except TrackingError:
        pass
    if d.stereo_second_score is not None and d.stereo_second_score > second:
        second, where = float(d.stereo_second_score), "along the stereo epipolar line"
    if second > AMBIGUOUS_SECOND_PEAK:
        out.append(_advisory(
            "AMBIGUOUS_PEAK",
            f"another spot {where} matches the template almost as well (second NCC peak {second:.2f}, limit "
            f"{AMBIGUOUS_SECOND_PEAK:.2f}): repeated texture, tracking or stereo may jump to it", second,
            AMBIGUOUS_SECOND_PEAK))
    return out


def rays_to_level_frame(product: NavcamProduct, rays_rover: np.ndarray) -> np.ndarray:
    """Rover-frame directions turned into the site frame (z down, the horizon level) through the product's
    rover attitude; left in the rover frame, the rover taken as level, where the product gives none (a
    Perseverance raw image), for the checks that only ask whether a ray looks above the horizon."""
    try:
        return product.T_site_rover.apply_vector(rays_rover)
    except FrameError:
        return np.asarray(rays_rover, dtype=float)


def sunlit_reference_dn(left: NavcamProduct, *, step_px: int = 8) -> float | None:
    """The brightness of sunlit terrain in the image: the 75th percentile of the pixels whose rays
    point at least 1 deg below the horizon (a grid every `step_px`), or None without such pixels."""
    cam = left.camera
    h, w = left.image.shape
    ys, xs = np.mgrid[step_px // 2:h:step_px, step_px // 2:w:step_px]
    px = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(float)
    try:
        rays_site = rays_to_level_frame(left, cam.unproject(px))
    except (ValueError, TrackingError):
        return None
    _, el = azimuth_elevation(rays_site)
    below = np.degrees(el) < -TERRAIN_BELOW_HORIZON_DEG
    if not np.any(below):
        return None
    vals = np.asarray(left.image, dtype=np.float64)[ys.ravel()[below], xs.ravel()[below]]
    return float(np.percentile(vals, SUNLIT_PERCENTILE))


def sky_optical_depth(left: NavcamProduct) -> tuple[float, bool]:
    """(tau, given): the product's sky optical depth, or the default sky's (tracker.daylight.OPTICAL_DEPTH)
    with given False when the product says none (MER labels do not)."""
    tau = left.sky_optical_depth
    return (OPTICAL_DEPTH, False) if tau is None else (float(tau), True)


def level_shadow_ratio(left: NavcamProduct) -> float:
    """Level ground in shadow over level sunlit ground, at the image's own sun and sky."""
    sun = sun_az_el_deg(left)
    skylight = skylight_to_beam(sky_optical_depth(left)[0])
    return level_shadow_brightness_ratio(NO_SUN_ELEVATION_DEG if sun is None else sun[1], skylight)


def shadow_brightness_limit(left: NavcamProduct) -> float:
    """The brightness ratio (template over the sunlit terrain) below which a pick is in shadow, at the
    image's own sun and sky (see SHADOW_LIMIT_FRACTION): a dustier sky lights shadows more, so the
    limit rises with the optical depth (0.57 at tau 0.5, 0.78 at 1.19, the sun 40 deg up).

    Under a dusty sky and a high sun a shadow is hardly darker than dark soil: on the real sol-1869
    frame (tau 1.19, the sun 79 deg up) 17 % of the ground lies under the limit (0.1 % at tau 0.5),
    on sol 1900's (tau 0.82, 60 deg) 2.2 % (0.2 %) (`python tests/sim/bench_light.py`); the advisory
    gives the shadow's expected level."""
    shadow = level_shadow_ratio(left)
    return float(shadow + SHADOW_LIMIT_FRACTION * (1.0 - shadow))


def check_shadow(d: Designation, left: NavcamProduct, params: VttParams) -> list[Advisory]:
    """The target sits in a shadow now: much darker than the sunlit terrain of the image."""
    img = np.asarray(left.image, dtype=np.float32)
    try:
        tpl = extract_patch(img, d.pixel, params.template_size_px)
    except TrackingError:
        return []
    ref = sunlit_reference_dn(left)
    if ref is None or ref <= 0:
        return []
    ratio = float(tpl.mean()) / ref
    limit = shadow_brightness_limit(left)
    if ratio >= limit:
        return []
    tau, given = sky_optical_depth(left)
    sky = f"sky optical depth {tau:g}" + ("" if given else " assumed, the product gives none")
    return [_advisory("IN_SHADOW",
                      f"the target is {100 * (1 - ratio):.0f}% darker than the sunlit terrain of the image "
                      f"(brightness ratio {ratio:.2f}, limit {limit:.2f} at the image's sun, {sky}; level ground "
                      f"in shadow would be at {level_shadow_ratio(left):.2f}): it is in shadow or turned away "
                      f"from the sun, and its look changes as the sun moves, which breaks the template match; "
                      f"or it is dark soil, which a brightness cannot tell from a soft shadow", ratio, limit)]


def check_rover_shadow(d: Designation, left: NavcamProduct, local_solar_time_h: float | None) -> list[Advisory]:
    """The rover's own shadow on the target during the approach ("no west targets early, no east late").

    The shadow of the mast head (1.5 m) points away from the sun; it reaches the target when the target
    lies within 35 deg of the anti-sun azimuth and the shadow is longer than the last approach distance.
    """
    sun = sun_az_el_deg(left, local_solar_time_h)
    if sun is None:
        return []
    sun_az, sun_el = sun
    when_txt = "the image's time" if local_solar_time_h is None else f"{_hhmm(local_solar_time_h)} local solar time"
    if sun_el <= 0:
        return [_advisory("ROVER_SHADOW", f"the sun is below the horizon (elevation {sun_el:.1f} deg) at "
                          f"{when_txt}: no images to track with", sun_el, 0.0)]
    if d.site_frame_unavailable is not None:  # the shadow's bearing needs the target in the site frame
        return []
    shadow_len = ROVER_SHADOW_HEIGHT_M / np.tan(np.radians(sun_el))
    rover_xy = left.T_site_rover.translation_m[:2]
    bearing, _ = azimuth_elevation(np.append(d.p_site_m[:2] - rover_xy, 0.0))
    anti_sun = np.radians(sun_az + 180.0)
    diff = float(np.degrees(np.abs((float(bearing) - anti_sun + np.pi) % (2 * np.pi) - np.pi)))
    if diff > ROVER_SHADOW_HALF_ANGLE_DEG or shadow_len < APPROACH_END_DISTANCE_M:
        return []
    side = "west" if np.sin(np.radians(sun_az)) > 0 else "east"
    when = "morning" if side == "west" else "afternoon"
    return [_advisory("ROVER_SHADOW",
                      f"at {when_txt} the sun stands {sun_el:.0f} deg high at azimuth {sun_az:.0f} deg: the "
                      f"rover's shadow is {shadow_len:.1f} m long and points {diff:.0f} deg from the target "
                      f"(limit {ROVER_SHADOW_HALF_ANGLE_DEG:.0f} deg), so the rover will shade the target as it "
                      f"approaches. Avoid {side} targets in the {when}; around noon is best",
                      diff, ROVER_SHADOW_HALF_ANGLE_DEG)]


def _hhmm(hours: float) -> str:
    m = int(round(hours * 60.0)) % (24 * 60)
    return f"{m // 60:02d}:{m % 60:02d}"


def check_range(d: Designation) -> list[Advisory]:
    """Too far for the approach, or a range too uncertain for the first VTT updates."""
    out: list[Advisory] = []
    if d.range_m > MAX_RANGE_M:
        out.append(_advisory("TOO_FAR", f"the target is {d.range_m:.1f} m away: beyond the {MAX_RANGE_M:.0f} m a "
                             f"VTT approach can start from; drive closer first", d.range_m, MAX_RANGE_M))
    if d.range_3sigma_m > MAX_RANGE_3SIGMA_M:
        out.append(_advisory("RANGE_UNCERTAIN",
                             f"the range is known only to +/- {d.range_3sigma_m:.2f} m (3 sigma, {d.method}): "
                             f"more than the {MAX_RANGE_3SIGMA_M:.1f} m the first VTT updates can absorb",
                             d.range_3sigma_m, MAX_RANGE_3SIGMA_M))
    return out


def advise_designation(d: Designation, left: NavcamProduct, right: NavcamProduct | None, *,
                       params: VttParams | None = None, local_solar_time_h: float | None = None) -> list[Advisory]:
    """Every advisory for a designation; an empty list is a good target.

    local_solar_time_h : the planned time of the approach (hours), for the rover-shadow check; None
    takes the image's own time. Image checks are skipped for a designation outside the image.
    """
    params = params or VttParams()
    out: list[Advisory] = []
    if d.in_image:
        out += check_rock_boundary(d, left, right, params)
        out += check_shadow(d, left, params)
    out += check_rover_shadow(d, left, local_solar_time_h)
    if d.in_image:
        out += check_texture_and_peak(d, left, params)
    out += check_range(d)
    return out
