"""Daylight on Mars's surface: the direct sunbeam and the diffuse light of the dusty sky.

Shared by the simulator's renderer (how bright a shadow is) and the ground tool's advisor (how dark a
shadowed target should look), so both use one figure.
"""

from __future__ import annotations

import math

# Diffuse skylight on the ground, in units of the direct beam at normal incidence. Appelbaum and Flood
# (1990, NASA TM-102299, "Solar radiation on Mars"; eq. 16-17 and their net-flux table): at optical depth
# 0.5 and a high sun the beam is exp(-0.5) = 0.61 of the top of the atmosphere and the global flux on the
# ground 0.89 of it (f = 0.80 over 1 - albedo 0.1), so the diffuse part is 0.28 of it: 0.46 of the beam,
# nearly the same from a zenith angle of 0 to 40 deg. MER's Gusev and Meridiani skies stood at 0.3-1.0.
# (The net-flux value is as recalled from the table; the table itself was not at hand.) One figure for
# every sun: at a low sun the real beam weakens faster than the sky, so low-sun shadows are, if anything,
# fainter still. The simulator's previous 0.12 left shadows three to four times too dark.
SKYLIGHT_TO_BEAM = 0.46


def level_shadow_brightness_ratio(sun_elevation_deg: float) -> float:
    """Brightness of level ground in shadow over the same ground in sunlight: skylight alone against
    beam plus skylight, for the sun `sun_elevation_deg` above the horizon (1 with the sun down)."""
    beam = max(math.sin(math.radians(sun_elevation_deg)), 0.0)
    return SKYLIGHT_TO_BEAM / (beam + SKYLIGHT_TO_BEAM)
