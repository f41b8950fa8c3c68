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
