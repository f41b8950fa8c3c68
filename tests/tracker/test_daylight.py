"""Daylight figures: the skylight from Appelbaum and Flood's table, and the light on tilted faces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tracker.daylight import (
    NET_FLUX_TAU05_ZENITH0,
    OPTICAL_DEPTH,
    SKYLIGHT_TO_BEAM,
    SURFACE_ALBEDO,
    diffuse_irradiance,
    level_shadow_brightness_ratio,
    skylight_to_beam,
)


def test_skylight_is_the_tables_global_flux_less_the_beam() -> None:
    beam = math.exp(-OPTICAL_DEPTH)
    assert SKYLIGHT_TO_BEAM == pytest.approx((NET_FLUX_TAU05_ZENITH0 / (1 - SURFACE_ALBEDO) - beam) / beam, abs=1e-3)
    # the published figure: (0.810 / 0.9 - exp(-0.5)) / exp(-0.5)
    assert SKYLIGHT_TO_BEAM == pytest.approx(0.484, abs=0.001)


def test_a_level_face_sees_the_sky_only_and_a_face_turned_down_the_ground_only() -> None:
    el = 60.0
    ground_albedo = 0.22
    level, vertical, down = diffuse_irradiance(np.array([1.0, 0.0, -1.0]), el, ground_albedo)
    global_level = math.sin(math.radians(el)) + SKYLIGHT_TO_BEAM
    assert level == pytest.approx(SKYLIGHT_TO_BEAM)
    assert down == pytest.approx(ground_albedo * global_level)
    assert vertical == pytest.approx(0.5 * (level + down))
    # a shadow on level ground is the skylight alone against beam plus skylight
    assert level_shadow_brightness_ratio(el) == pytest.approx(level / global_level)


def test_the_ground_lights_nothing_with_the_sun_down_but_its_own_skylight() -> None:
    assert float(diffuse_irradiance(np.array(-1.0), -5.0, 0.2)) == pytest.approx(0.2 * SKYLIGHT_TO_BEAM)


def test_a_dustier_sky_puts_more_of_the_light_in_the_shadows() -> None:
    """Table III's net flux at the zenith sun: 0.760 at tau 0.8 and 0.697 at 1.2 give the skylight over
    the beam as (f / 0.9 - exp(-tau)) / exp(-tau); between rows the table is read linearly."""
    assert skylight_to_beam(0.5) == SKYLIGHT_TO_BEAM
    for tau, f in ((0.8, 0.760), (1.2, 0.697)):
        beam = math.exp(-tau)
        assert skylight_to_beam(tau) == pytest.approx((f / (1 - SURFACE_ALBEDO) - beam) / beam, abs=1e-3)
    taus = (0.1, 0.3, 0.5, 0.821, 1.19, 2.0, 6.0)
    values = [skylight_to_beam(t) for t in taus]
    assert values == sorted(values)
    assert skylight_to_beam(0.8) < skylight_to_beam(0.821) < skylight_to_beam(0.9)
    # the shadow on level ground brightens with the dust, under the same sun
    assert level_shadow_brightness_ratio(60.0, skylight_to_beam(1.19)) > level_shadow_brightness_ratio(60.0) + 0.2
    for bad in (0.05, 6.5):
        with pytest.raises(ValueError, match="Table III"):
            skylight_to_beam(bad)
