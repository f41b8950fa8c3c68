"""The clasts on the soil: their slopes and albedo maps, and the bump-mapped shading that gives each a
sunlit face and a dark far side."""

from __future__ import annotations

import numpy as np
import pytest

from tracker.sim.render import _bumped_normals
from tracker.sim.texture import _PEBBLE_TEXEL_M, PEBBLE_RADIUS_M, MipTexture, PebbleField

UP = np.array([0.0, 0.0, -1.0])  # site frame, +Z down


def test_a_flat_ground_keeps_its_normal_and_a_slope_tilts_it_downhill() -> None:
    n = _bumped_normals(np.tile(UP, (3, 1)), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0]], dtype=np.float32))
    assert n[0] == pytest.approx(UP)
    # height rising toward +x: the face looks back toward -x, at 45 deg
    assert n[1] == pytest.approx(np.array([-1.0, 0.0, -1.0]) / np.sqrt(2.0))
    assert n[2] == pytest.approx(np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0))
    assert np.linalg.norm(n, axis=1) == pytest.approx(np.ones(3))


def test_a_sloping_ground_adds_the_clast_slope_to_its_own() -> None:
    tilted = np.array([[np.sin(0.2), 0.0, -np.cos(0.2)]])
    n = _bumped_normals(tilted, np.array([[0.3, 0.0]], dtype=np.float32))
    # ground slope dz/dx = tan(0.2) upward-normal x component; the clast adds -0.3
    expect = np.array([np.tan(0.2) - 0.3, 0.0, -1.0])
    assert n[0] == pytest.approx(expect / np.linalg.norm(expect))


def test_clasts_are_domes_whose_slopes_face_outward_and_whose_albedo_varies() -> None:
    field = PebbleField.generate(np.random.default_rng(5), per_m2=400.0)
    la, gx, gy = (field.channel(k) for k in range(3))
    covered = (gx != 0) | (gy != 0)
    # the cover is a few percent of the ground, not all of it
    assert 0.005 < covered.mean() < 0.3
    # bright and dark clasts both
    assert (la > 0.2).any() and (la < -0.2).any()
    # on a dome the slope points from the rim to the top: left of a clast's centre the height rises
    # toward +x. Find clasts by their local maxima of height proxy: slope changes sign across them
    ys, xs = np.nonzero((gx[:, :-1] > 0.3) & (gx[:, 1:] < -0.3))
    assert len(ys) > 100
    # the largest is within the stated radius range (in texels)
    assert np.abs(gx).max() <= 2.0 + 1e-6
    assert PEBBLE_RADIUS_M[1] / _PEBBLE_TEXEL_M < 20


def test_the_mip_levels_average_the_slopes_away_with_distance() -> None:
    field = PebbleField.generate(np.random.default_rng(6), per_m2=400.0)
    u = np.random.default_rng(7).uniform(0, 4, 2000)
    v = np.random.default_rng(8).uniform(0, 4, 2000)
    near = field.maps.sample(u, v, np.full(2000, 0.002, np.float32))
    far = field.maps.sample(u, v, np.full(2000, 0.05, np.float32))
    assert near.shape == (2000, 3)
    assert np.std(far[:, 1]) < 0.3 * np.std(near[:, 1])
    # the channels sampled together agree with each sampled alone
    one = MipTexture.build(np.ascontiguousarray(field.channel(1)), field.maps.texel_m)
    assert one.sample(u, v, np.full(2000, 0.01, np.float32)) == pytest.approx(
        field.maps.sample(u, v, np.full(2000, 0.01, np.float32))[:, 1], abs=1e-5)


def test_far_coordinates_wrap_into_the_period() -> None:
    tex = MipTexture.build(np.random.default_rng(3).standard_normal((64, 64)).astype(np.float32), 0.01)
    u = np.array([0.123, 0.123 + 0.64 * 5000])
    v = np.array([0.301, 0.301 - 0.64 * 3000])
    a, b = tex.sample(u, v, np.full(2, 0.01, np.float32))
    assert a == pytest.approx(b, abs=1e-3)
