"""Daylight on Mars's surface: the direct sunbeam and the diffuse light of the dusty sky.

Shared by the simulator's renderer (how bright a shadow is) and the ground tool's advisor (how dark a
shadowed target should look), so both use one figure.
"""

from __future__ import annotations

import math

import numpy as np

# Diffuse skylight on the ground, in units of the direct beam at normal incidence, from Appelbaum and Flood
# (NASA TM-102299, "Solar radiation on Mars", 1989; Solar Energy 1990; eq. 16-17 and Table III, Pollack's
# multiple-scattering net flux for a surface albedo of 0.1). At optical depth tau the beam reaching the ground is exp(-tau) of the
# top of the atmosphere and the global flux f / (1 - albedo) of it; the diffuse part is their difference.
SURFACE_ALBEDO = 0.1  # the albedo of the table used
# Table III's column for the sun at the zenith: the net flux f at each optical depth (the same table gives,
# at tau 0.5, 0.810, 0.802, 0.778 and 0.708 at zenith angles 0, 20, 40 and 60 deg, and 0.452 at 80 deg)
NET_FLUX_ZENITH0_TABLE = (
    (0.1, 0.885), (0.2, 0.866), (0.3, 0.847), (0.4, 0.828), (0.5, 0.810), (0.6, 0.793), (0.7, 0.776),
    (0.8, 0.760), (0.9, 0.745), (1.0, 0.732), (1.1, 0.713), (1.2, 0.697), (1.3, 0.682), (1.4, 0.666),
    (1.5, 0.651), (1.6, 0.637), (1.7, 0.622), (1.8, 0.609), (1.9, 0.596), (2.0, 0.582), (2.25, 0.552),
    (2.5, 0.518), (2.75, 0.486), (3.0, 0.460), (3.25, 0.434), (3.5, 0.411), (4.0, 0.370), (5.0, 0.294),
    (6.0, 0.228))
NET_FLUX_TAU05_ZENITH0 = 0.810
# A scene's sky when it names none: MER's Gusev and Meridiani skies stood at tau 0.3-1.0 outside the
# storms (Lemmon et al. 2004, Science 306: 0.9 at both sites early in the primary missions).
OPTICAL_DEPTH = 0.5


def skylight_to_beam(optical_depth: float) -> float:
    """The diffuse skylight on level ground over the direct beam at normal incidence, at optical depth
    `optical_depth` (Table III above, linear between its rows): 0.484 at tau 0.5, 0.88 at 0.8, 1.57 at
    1.2. One figure for every sun. By the same table the whole sky's diffuse light grows against the beam
    as the sun sinks (at tau 0.5: 0.51 at 40 deg from the zenith, 0.57 at 60, 1.4 at 80), but dust scatters
    forward: the extra light comes from the aureole around the sun, which the rock casting a shadow hides
    along with the sun itself. The simulator's first 0.12 left shadows three to four times too dark."""
    tau = float(optical_depth)
    taus = [t for t, _ in NET_FLUX_ZENITH0_TABLE]
    if not (taus[0] <= tau <= taus[-1]):
        raise ValueError(f"optical depth {tau:g} is outside Appelbaum and Flood's Table III "
                         f"({taus[0]:g}..{taus[-1]:g})")
    f = float(np.interp(tau, taus, [v for _, v in NET_FLUX_ZENITH0_TABLE]))
    beam = math.exp(-tau)
    return round((f / (1.0 - SURFACE_ALBEDO) - beam) / beam, 3)


# (0.810 / 0.9 - 0.607) / 0.607 = 0.48 at the default sky
SKYLIGHT_TO_BEAM = skylight_to_beam(OPTICAL_DEPTH)


def level_shadow_brightness_ratio(sun_elevation_deg: float, skylight: float = SKYLIGHT_TO_BEAM) -> float:
    """Brightness of level ground in shadow over the same ground in sunlight: skylight alone against
    beam plus skylight, for the sun `sun_elevation_deg` above the horizon (1 with the sun down);
    `skylight` is `skylight_to_beam` of the sky's optical depth."""
    beam = max(math.sin(math.radians(sun_elevation_deg)), 0.0)
    return skylight / (beam + skylight)


def diffuse_irradiance(cos_tilt: np.ndarray, sun_elevation_deg: float, ground_albedo: float,
                       skylight: float = SKYLIGHT_TO_BEAM) -> np.ndarray:
    """The light on a surface besides the direct beam, in units of the beam at normal incidence: the
    sky's and that reflected by the ground around it, for surfaces tilted from level by angles whose
    cosines are `cos_tilt` (1 facing up, 0 vertical, -1 facing down).

    Appelbaum, Flood and Norambuena ("Solar radiation on Mars: tracking photovoltaic array", NASA
    NTRS 19950004977, 1994; J. Propulsion and Power 12, 1996; eq. 3): an inclined surface receives the horizontal diffuse flux times
    cos^2(tilt / 2), the sky it sees, and the ground's albedo times the horizontal global flux times
    sin^2(tilt / 2), the ground it sees. A rock's flank facing away from the sun is lit by both halves.
    `skylight` is `skylight_to_beam` of the sky's optical depth.
    """
    c = np.clip(np.asarray(cos_tilt, dtype=np.float64), -1.0, 1.0)
    global_level = max(math.sin(math.radians(sun_elevation_deg)), 0.0) + skylight
    return skylight * 0.5 * (1.0 + c) + float(ground_albedo) * global_level * 0.5 * (1.0 - c)
