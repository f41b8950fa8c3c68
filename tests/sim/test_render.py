"""Tests of the Embree renderer: determinism, geometry of the images, texture, shadows, exposure, sky."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from tracker.daylight import level_shadow_brightness_ratio, skylight_to_beam
from tracker.errors import SceneError, TrackingError
from tracker.frames import Pose
from tracker.sim import embree_mesh
from tracker.sim.render import Renderer, benchmark_render, look_at_target
from tracker.sim.scene import OBJECT_ROVER, OBJECT_SKY, OBJECT_TARGET
from tracker.subframe import subframe_origin

SUB = 161


def _target_subframe(renderer: Renderer, T: Pose, size: int = SUB):
    """PMA angles at the target and a stereo subframe spec centred on its true projections."""
    scene = renderer.scene
    az, el = look_at_target(scene, T, renderer.mast)
    left, right = renderer.mast.cameras(az, el)
    p = T.inverse().apply(scene.target.p_site_m)
    return az, el, (left.project_one(p)[:2], right.project_one(p)[:2], size)


def _pose_facing_target(scene, distance_m: float, lateral_m: float = 0.0) -> Pose:
    t = scene.target.p_site_m[:2]
    d = t - scene.rover_start.translation_m[:2]
    d /= np.linalg.norm(d)
    side = np.array([-d[1], d[0]])
    xy = t - distance_m * d + lateral_m * side
    return scene.settle(float(xy[0]), float(xy[1]), float(np.arctan2(d[1], d[0])))


@pytest.fixture(scope="session")
def full_pair(default_renderer):
    """The one full-frame pair of the session: the default scene's start, looking at the target."""
    T = default_renderer.scene.rover_start
    az, el = look_at_target(default_renderer.scene, T, default_renderer.mast)
    calls: list[tuple[int, int]] = []
    pair = default_renderer.render_pair(T, az, el, image_index=3, progress=lambda d, t: calls.append((d, t)))
    return pair, calls, (az, el)


def test_renderer_refuses_to_run_without_embree(default_scene, monkeypatch) -> None:
    monkeypatch.setattr(embree_mesh, "embree_installed", lambda: False)
    with pytest.raises(SceneError, match="pip install embreex"):
        Renderer(default_scene)


def test_same_inputs_give_bit_identical_images(default_renderer, default_scene) -> None:
    T = default_scene.rover_start
    az, el, sub = _target_subframe(default_renderer, T)
    a = default_renderer.render_pair(T, az, el, subframe=sub, image_index=7)
    b = default_renderer.render_pair(T, az, el, subframe=sub, image_index=7)
    fresh = Renderer(default_scene).render_pair(T, az, el, subframe=sub, image_index=7)
    for x, y, z in zip(a, b, fresh, strict=True):
        np.testing.assert_array_equal(x.image, y.image)
        np.testing.assert_array_equal(x.image, z.image)
        assert x.exposure == z.exposure
    other = default_renderer.render_pair(T, az, el, subframe=sub, image_index=8)
    assert not np.array_equal(other[0].image, a[0].image)  # another noise draw
    np.testing.assert_array_equal(other[0].truth.object_id, a[0].truth.object_id)


def test_images_are_12_bit_uint16_with_subframe_cameras(default_renderer, default_scene) -> None:
    T = default_scene.rover_start
    az, el, sub = _target_subframe(default_renderer, T)
    left, right = default_renderer.render_pair(T, az, el, subframe=sub)
    for img, centre in ((left, sub[0]), (right, sub[1])):
        assert img.image.dtype == np.uint16 and img.image.shape == (SUB, SUB)
        assert int(img.image.max()) <= 4095
        x0, y0 = img.first_pixel_xy
        assert (x0, y0) == subframe_origin(centre, SUB)
        assert (img.camera.width_px, img.camera.height_px) == (SUB, SUB)
        np.testing.assert_allclose(img.camera.H, img.full_camera.H - x0 * img.full_camera.A)
        assert img.camera.frame == "rover" and img.is_subframe
        assert (img.az_rad, img.el_rad) == (az, el)
    assert (left.eye, right.eye) == ("LEFT", "RIGHT")


def test_target_centre_projects_into_the_target_pixels(default_renderer, default_scene) -> None:
    for distance in (10.0, 1.6):
        T = _pose_facing_target(default_scene, distance)
        az, el, sub = _target_subframe(default_renderer, T)
        for img in default_renderer.render_pair(T, az, el, subframe=sub):
            truth = img.truth
            x, y = truth.target_xy_px
            mask = truth.target_mask
            assert mask.sum() > 40
            near = mask[int(round(y)) - 1:int(round(y)) + 2, int(round(x)) - 1:int(round(x)) + 2]
            assert near.any()
            ys, xs = np.nonzero(mask)
            extent = max(np.ptp(xs), np.ptp(ys)) + 1
            assert np.hypot(xs.mean() - x, ys.mean() - y) < 0.35 * extent


def test_target_texture_shows_at_10_m_and_at_1_5_m(default_renderer, default_scene) -> None:
    flat = Renderer(default_scene, textured=False)
    for distance in (10.0, 1.5):
        T = _pose_facing_target(default_scene, distance)
        az, el, sub = _target_subframe(default_renderer, T)
        tex, _ = default_renderer.render_pair(T, az, el, subframe=sub, image_index=1)
        plain, _ = flat.render_pair(T, az, el, subframe=sub, image_index=1)
        inner = cv2.erode(tex.truth.target_mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        assert inner.sum() > 20
        a = tex.image.astype(float) / tex.exposure
        b = plain.image.astype(float) / plain.exposure
        rel = (a[inner] - b[inner]) / b[inner]
        noise = np.sqrt(plain.image[inner].mean() / default_renderer.sensor.gain_e_per_dn) / plain.image[inner].mean()
        assert rel.std() > 0.08
        assert rel.std() > 10 * noise


def _parabola(v: np.ndarray) -> float:
    """Sub-pixel offset of the peak of three samples (-1, 0, +1)."""
    den = v[0] - 2 * v[1] + v[2]
    return 0.0 if den >= 0 else float(0.5 * (v[0] - v[2]) / den)


def test_image_content_moves_to_the_projection_of_its_surface_point(default_renderer, default_scene) -> None:
    """A template cut at the target is found where its 3-D surface point projects after a move, and in
    the right image: the rendered pixels agree with the CAHVOR models at any range."""
    for distance, lateral in ((10.0, 0.3), (5.0, 0.1), (2.0, 0.05)):
        T_a = _pose_facing_target(default_scene, distance)
        T_b = _pose_facing_target(default_scene, distance - 0.1, lateral)
        az, el, sub = _target_subframe(default_renderer, T_a)
        left_a, right_a = default_renderer.render_pair(T_a, az, el, subframe=sub)
        left_b, _ = default_renderer.render_pair(T_b, az, el, subframe=sub)  # same PMA angles: the view shifts
        xa, ya = (int(round(v)) for v in left_a.truth.target_xy_px)
        assert left_a.truth.object_id[ya, xa] == OBJECT_TARGET
        ray = left_a.camera.unproject(np.array([float(xa), float(ya)]))
        p_site = T_a.apply(left_a.camera.C + float(left_a.truth.range_m[ya, xa]) * ray)  # the surface seen there
        tpl = left_a.image[ya - 10:ya + 11, xa - 10:xa + 11].astype(np.float32)
        for image, T, cam in ((left_b, T_b, left_b.camera), (right_a, T_a, right_a.camera)):
            expect = cam.project_one(T.inverse().apply(p_site))[:2]
            score = cv2.matchTemplate(image.image.astype(np.float32), tpl, cv2.TM_CCOEFF_NORMED)
            _, best, _, (ix, iy) = cv2.minMaxLoc(score)
            assert best > 0.7
            bx, by = ix + _parabola(score[iy, ix - 1:ix + 2]), iy + _parabola(score[iy - 1:iy + 2, ix])
            assert abs(bx + 10 - expect[0]) <= 0.5 and abs(by + 10 - expect[1]) <= 0.5


def test_full_frame_truth_and_subframe_truth_agree(full_pair, default_renderer, default_scene) -> None:
    (left, _), _, (az, el) = full_pair
    sub = ((300.0, 700.0), (260.0, 700.0), 101)
    truth_left, _ = default_renderer.render_truth(default_scene.rover_start, az, el, subframe=sub)
    x0, y0 = subframe_origin(sub[0], 101)
    np.testing.assert_array_equal(truth_left.object_id, left.truth.object_id[y0:y0 + 101, x0:x0 + 101])
    np.testing.assert_array_equal(truth_left.in_shadow, left.truth.in_shadow[y0:y0 + 101, x0:x0 + 101])
    np.testing.assert_allclose(truth_left.target_xy_px, left.truth.target_xy_px - [x0, y0])


def test_auto_exposure_puts_the_95th_percentile_of_the_frame_at_the_data_cut(full_pair, default_renderer,
                                                                             default_scene) -> None:
    """MER's auto exposure (the real labels: AUTO_EXPOSURE_DATA_CUT 2000, PERCENT 5, PIXEL_FRACTION 1.0):
    the brightest 5 % of the whole frame, sky included, at 2000 DN; with the sky in view the ground
    sits below it, as on the real sol-1900 frame (ground median 729 DN)."""
    (left, right), _, _ = full_pair
    for img in (left, right):
        assert np.percentile(img.image.astype(float), 95.0) == pytest.approx(2000.0, abs=25.0)
        ground = img.image[img.truth.object_id != OBJECT_SKY].astype(float)
        assert np.median(ground) < 0.8 * 2000.0
    T = default_scene.rover_start
    az, el, sub = _target_subframe(default_renderer, T)
    small, _ = default_renderer.render_pair(T, az, el, subframe=sub)
    assert np.percentile(small.image.astype(float), 95.0) == pytest.approx(2000.0, abs=25.0)


def test_low_sun_needs_a_longer_exposure(full_pair, shadow_renderer, shadow_scene) -> None:
    (left_noon, _), _, _ = full_pair
    T = shadow_scene.rover_start
    az, el, sub = _target_subframe(shadow_renderer, T)
    left_morning, _ = shadow_renderer.render_pair(T, az, el, subframe=sub)
    assert left_morning.exposure_ms > 1.5 * left_noon.exposure_ms


def test_sky_is_bright_and_flat(full_pair) -> None:
    (left, _), _, _ = full_pair
    sky = left.truth.sky_mask
    assert sky.sum() > 10000
    values = left.image[sky].astype(float)
    assert values.std() < 20.0  # shot and read noise only
    assert values.mean() > np.median(left.image[~sky])


def test_progress_reports_every_chunk_of_a_full_frame(full_pair) -> None:
    _, calls, _ = full_pair
    assert len(calls) >= 2
    done = [d for d, _ in calls]
    assert done == sorted(done) and done[-1] == calls[-1][1]
    assert len({t for _, t in calls}) == 1


def test_rover_body_never_blocks_the_view_ahead(full_pair, default_renderer, default_scene) -> None:
    (left, right), _, _ = full_pair
    assert not np.any(left.truth.object_id == OBJECT_ROVER)
    assert not np.any(right.truth.object_id == OBJECT_ROVER)
    T = default_scene.rover_start
    for az_deg in (-150, -90, -30, 30, 90, 150, 180):
        az = np.radians(az_deg)
        tl, tr = default_renderer.render_truth(T, az, 0.0, subframe=((511.5, 511.5), (511.5, 511.5), 61))
        assert not np.any(tl.object_id == OBJECT_ROVER) and not np.any(tr.object_id == OBJECT_ROVER)


def _truth_at(renderer: Renderer, T: Pose, p_site: np.ndarray):
    az, el = renderer.mast.pointing_for(T.inverse().apply(p_site))
    truth, _ = renderer.render_truth(T, az, el, subframe=((511.5, 511.5), (511.5, 511.5), 5))
    return truth, az, el


def test_cast_shadows_fall_on_the_anti_sun_side_of_rocks(shadow_renderer, shadow_scene) -> None:
    scene = shadow_scene
    T = scene.rover_start
    sun = scene.sun.direction_site()
    away = -sun[:2] / np.linalg.norm(sun[:2])
    ray = scene.mesh.to_trimesh().ray  # trimesh's own Embree intersector, independent of the renderer's
    checked = 0
    for rock in sorted(scene.rocks, key=lambda r: -r.height_m):
        c = rock.center_site_m[:2]
        dist = np.linalg.norm(c - T.translation_m[:2])
        if not 2.5 < dist < 7.0 or rock.height_m < 0.1:
            continue
        for side, want_shadow in ((away, True), (-away, False)):
            xy = c + side * (0.5 * rock.size_m + 0.15)
            g = np.array([xy[0], xy[1], float(scene.terrain.surface_z_m(xy[0], xy[1]))])
            truth, _, _ = _truth_at(shadow_renderer, T, g)
            if truth.object_id[2, 2] != 0:
                break  # that ground point is hidden from the camera: try another rock
            independent = bool(ray.intersects_any(g[None, :] + [0, 0, -0.003], sun[None, :])[0])
            if want_shadow:
                assert truth.in_shadow[2, 2] and independent
            elif not independent:
                assert not truth.in_shadow[2, 2]
        else:
            checked += 1
        if checked >= 3:
            break
    assert checked >= 1


@pytest.mark.parametrize("optical_depth", [None, 1.2])
def test_rover_shadow_lands_on_the_ground_on_the_anti_sun_side(shadow_scene, optical_depth) -> None:
    """The rover's shadow at 06:45, lit by the sky alone: under the scene's sky and under a dusty one
    (tau 1.2, where the skylight is 1.57 of the beam against 0.48), each at its predicted share."""
    scene = shadow_scene
    if optical_depth is not None:
        scene = dataclasses.replace(scene, sun=dataclasses.replace(scene.sun, optical_depth=optical_depth))
    shadow_renderer = Renderer(scene)
    T = scene.rover_start
    sun = scene.sun.direction_site()
    away = -sun[:2] / np.linalg.norm(sun[:2])
    side = np.array([-away[1], away[0]])
    ray = scene.mesh.to_trimesh().ray
    o = T.translation_m[:2]

    def ground(xy: np.ndarray) -> np.ndarray:
        return np.array([xy[0], xy[1], float(scene.terrain.surface_z_m(xy[0], xy[1]))])

    def sunlit_without_rover(g: np.ndarray) -> bool:
        return not ray.intersects_any(g[None, :] + [0, 0, -0.003], sun[None, :])[0]

    shadowed = o + 2.0 * away  # under the solar panels' shadow (about 3.3 m long)
    # beside it (the panels are 2.2 m wide), at a spot no rock or bump shades
    lit = next(xy for xy in (o + 2.0 * away + k * side for k in (2.6, -2.6, 3.0, -3.0, 3.4))
               if sunlit_without_rover(ground(xy)))
    results = {}
    for name, xy in (("shadow", shadowed), ("lit", lit)):
        g = ground(xy)
        # the terrain and rocks alone leave these points in the sun: any shadow is the rover's
        assert sunlit_without_rover(g)
        truth, az, el = _truth_at(shadow_renderer, T, g)
        assert truth.object_id[2, 2] == 0
        img, _ = shadow_renderer.render_pair(T, az, el, subframe=((511.5, 511.5), (511.5, 511.5), 21))
        results[name] = (bool(truth.in_shadow[2, 2]), float(img.image.mean()) / img.exposure)
    assert results["shadow"][0] and not results["lit"][0]
    # radiance in the shadow is sky light only: about its share of level ground's light at this sun
    # (0.71 at 11 deg, tracker.daylight), within the ground's own slope and texture
    expected = level_shadow_brightness_ratio(scene.sun.elevation_deg, skylight_to_beam(scene.sun.optical_depth))
    assert results["shadow"][1] < (expected + 0.1) * results["lit"][1]
    assert results["shadow"][1] > (expected - 0.3) * results["lit"][1]


def test_bad_subframes_are_refused(default_renderer, default_scene) -> None:
    T = default_scene.rover_start
    with pytest.raises(TrackingError, match="subframe size"):
        default_renderer.render_pair(T, 0.0, -0.2, subframe=((511.5, 511.5), (511.5, 511.5), 0))
    with pytest.raises(TrackingError, match=r"\(\(xl, yl\), \(xr, yr\), size_px\)"):
        default_renderer.render_pair(T, 0.0, -0.2, subframe=(511.5, 511.5))  # type: ignore[arg-type]
    assert subframe_origin((2.0, 1020.0), 161) == (0, 1024 - 161)


def test_first_hit_site_lands_on_the_target(default_renderer, default_scene) -> None:
    T = default_scene.rover_start
    az, el = look_at_target(default_scene, T)
    left, _ = default_renderer.mast.cameras(az, el)
    # looking at the target puts it at the mast's optical centre (Opportunity's for the default scene)
    hit = default_renderer.first_hit_site(T, left.C, left.unproject(np.array(default_renderer.mast.centre_px)))
    assert hit is not None
    assert np.linalg.norm(hit - default_scene.target.p_site_m) < default_scene.target.size_m
    assert default_renderer.first_hit_site(T, left.C, np.array([0.0, 0.0, -1.0])) is None  # straight up: sky


def test_benchmark_reports_both_render_timings(default_renderer) -> None:
    r = benchmark_render(repeats=1, full_repeats=1, renderer=default_renderer)
    for key in ("render_subframe_pair_ms", "render_full_frame_pair_ms", "embree_subframe_pair_ms",
                "embree_full_frame_pair_ms"):
        assert r[key] > 0
    assert r["render_subframe_vs_embree"] == pytest.approx(r["render_subframe_pair_ms"] / r["embree_subframe_pair_ms"])
    assert r["triangles"] == len(default_renderer.scene.mesh.faces)
