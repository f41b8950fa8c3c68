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
# MER's Gusev and Meridiani skies stood at tau 0.3-1.0; tau 0.5 is taken.
OPTICAL_DEPTH = 0.5
SURFACE_ALBEDO = 0.1  # the albedo of the table used
# Table III at tau 0.5, sun at the zenith (the same table gives 0.810, 0.802, 0.778 and 0.708 at zenith
# angles 0, 20, 40 and 60 deg, and 0.452 at 80 deg)
NET_FLUX_TAU05_ZENITH0 = 0.810
_BEAM = math.exp(-OPTICAL_DEPTH)
# (0.810 / 0.9 - 0.607) / 0.607 = 0.48. One figure for every sun. By the same table the whole sky's diffuse
# light grows against the beam as the sun sinks (0.51 at 40 deg from the zenith, 0.57 at 60, 1.4 at 80), but
# dust scatters forward: the extra light comes from the aureole around the sun, which the rock casting a
# shadow hides along with the sun itself. The simulator's first 0.12 left shadows three to four times too
# dark.
SKYLIGHT_TO_BEAM = round((NET_FLUX_TAU05_ZENITH0 / (1.0 - SURFACE_ALBEDO) - _BEAM) / _BEAM, 3)


def level_shadow_brightness_ratio(sun_elevation_deg: float) -> float:
    """Brightness of level ground in shadow over the same ground in sunlight: skylight alone against
    beam plus skylight, for the sun `sun_elevation_deg` above the horizon (1 with the sun down)."""
    beam = max(math.sin(math.radians(sun_elevation_deg)), 0.0)
    return SKYLIGHT_TO_BEAM / (beam + SKYLIGHT_TO_BEAM)


def diffuse_irradiance(cos_tilt: np.ndarray, sun_elevation_deg: float, ground_albedo: float) -> np.ndarray:
    """The light on a surface besides the direct beam, in units of the beam at normal incidence: the
    sky's and that reflected by the ground around it, for surfaces tilted from level by angles whose
    cosines are `cos_tilt` (1 facing up, 0 vertical, -1 facing down).

    Appelbaum, Flood and Norambuena ("Solar radiation on Mars: tracking photovoltaic array", NASA
    NTRS 19950004977, 1994; J. Propulsion and Power 12, 1996; eq. 3): an inclined surface receives the horizontal diffuse flux times
    cos^2(tilt / 2), the sky it sees, and the ground's albedo times the horizontal global flux times
    sin^2(tilt / 2), the ground it sees. A rock's flank facing away from the sun is lit by both halves.
    """
    c = np.clip(np.asarray(cos_tilt, dtype=np.float64), -1.0, 1.0)
    global_level = max(math.sin(math.radians(sun_elevation_deg)), 0.0) + SKYLIGHT_TO_BEAM
    return SKYLIGHT_TO_BEAM * 0.5 * (1.0 + c) + float(ground_albedo) * global_level * 0.5 * (1.0 - c)
