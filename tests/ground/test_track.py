"""Tests of ground.track (target handoff between two products) and `vtt track`: on the real Spirit EDR
and its linearised copy (one scene through two camera models), and on simulated products of one scene
from other rover poses and mast pointings, against the simulator's truth.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from scipy import ndimage

from ground.designate import designate_stereo
from ground.products import NavcamProduct
from ground.scene_products import target_pixel
from ground.track import track_between
from tracker.errors import TrackingError
from tracker.frames import Pose
from tracker.sim.render import look_at_target
from tracker.sim.scene import OBJECT_FIRST_ROCK
from web.cli import main


# ----- real products ---------------------------------------------------------------------------
def _grid_handoff(a: NavcamProduct, b: NavcamProduct) -> dict[str, Any]:
    """Handoff of a 10 x 12 grid of ground pixels (rows 60-600: below them the rover deck)."""
    offsets, nccs, lost, mags, rolls = [], [], [], [], []
    for y in np.linspace(60.0, 600.0, 10):
        for x in np.linspace(40.0, 980.0, 12):
            h = track_between(a, (float(x), float(y)), b)
            lost.append(h.lost)
            nccs.append(h.ncc)
            mags.append(h.magnification)
            rolls.append(np.degrees(h.roll_rad))
            assert h.pixel is not None
            offsets.append(float(np.hypot(h.pixel[0] - h.predicted_pixel[0], h.pixel[1] - h.predicted_pixel[1])))
    off = np.array(offsets)
    return {"n": len(off), "within_1px": float(np.mean((off <= 1.0) & ~np.array(lost))),
            "median_offset_px": float(np.median(off)), "median_ncc": float(np.median(nccs)),
            "ncc_above_07": float(np.mean(np.array(nccs) >= 0.7)), "mag": np.array(mags), "roll_deg": np.array(rolls)}


def test_a_handoff_between_two_sites_is_refused_by_name(mer_edr_rslb) -> None:
    """Each pose is in its own site's frame: images of two sites (ROVER_MOTION_COUNTER's first counter)
    are not composed into a motion, which would put the target metres from where it is."""
    from ground.track import rover_motion

    edr, rslb = mer_edr_rslb
    counter = list(edr.label["ROVER_MOTION_COUNTER"])
    moved = dataclasses.replace(rslb, label={**dict(rslb.label), "ROVER_MOTION_COUNTER": [counter[0] + 1, *counter[1:]]})
    np.testing.assert_allclose(rover_motion(edr, rslb).translation_m, 0.0, atol=1e-9)  # one site: composed
    with pytest.raises(TrackingError, match=rf"taken at site {counter[0]} and .* at site {counter[0] + 1}: .*two "
                                            "site frames"):
        rover_motion(edr, moved)
    with pytest.raises(TrackingError, match="two site frames"):
        track_between(edr, (500.0, 700.0), moved, range_m=5.0)


@pytest.mark.parametrize("direction", ["edr_to_rslb", "rslb_to_edr"])
def test_handoff_between_the_real_edr_and_its_linearised_copy(mer_edr_rslb, direction: str) -> None:
    """Same image, same pose, two camera models (CAHVOR raw, CAHV resampled): the prediction through
    both models is exact whatever the range (both share the camera centre), so the NCC match must land
    on it; magnification is 1 and the roll only the small rotation the linearisation introduces."""
    edr, rslb = mer_edr_rslb
    a, b = (edr, rslb) if direction == "edr_to_rslb" else (rslb, edr)
    r = _grid_handoff(a, b)
    print(f"\n{direction}: {100 * r['within_1px']:.0f} % of {r['n']} ground pixels tracked within 1 px of the "
          f"prediction, median offset {r['median_offset_px']:.2f} px, median NCC {r['median_ncc']:.3f}, "
          f"{100 * r['ncc_above_07']:.0f} % with NCC >= 0.7")
    assert r["within_1px"] >= 0.9
    assert r["median_offset_px"] < 0.3
    assert r["median_ncc"] >= 0.85 and r["ncc_above_07"] >= 0.9
    np.testing.assert_allclose(r["mag"], 1.0, atol=1e-4)
    assert np.all(np.abs(r["roll_deg"]) < 2.0)


def test_handoff_with_a_given_range_gives_the_same_pixel_for_the_same_pose(mer_edr_rslb) -> None:
    edr, rslb = mer_edr_rslb
    a = track_between(edr, (500.0, 400.0), rslb)
    b = track_between(edr, (500.0, 400.0), rslb, range_m=25.0)
    assert a.range_method == "ground_plane" and b.range_method == "given_range"
    assert np.allclose(a.predicted_pixel, b.predicted_pixel, atol=1e-6)


# ----- simulated products from other poses -----------------------------------------------------
@dataclass(frozen=True)
class Move:
    """A simulated second view: its product and what the truth says about it."""

    name: str
    product: NavcamProduct
    T_site_rover: Pose


def _render_view(sim, name: str, T: Pose, daz_rad: float = 0.0, del_rad: float = 0.0, size_px: int = 401,
                 centre_xy: tuple[float, float] | None = None) -> Move:
    """Render the left view at pose T, PMA pointed at the target (plus offsets), as a product: a
    subframe of size_px around the target (or centre_xy), enough for the +/- 80 px search."""
    r = sim.renderer
    az, el = look_at_target(sim.scene, T, r.mast)
    az, el = az + daz_rad, el + del_rad
    if centre_xy is None:
        xy, _ = r.mast.cameras(az, el)[0].project(T.inverse().apply(sim.scene.target.p_site_m))
        centre_xy = (float(xy[0]), float(xy[1]))
    left, _ = r.render_pair(T, az, el, subframe=(centre_xy, centre_xy, size_px))
    return Move(name=name, product=sim.write(left, name), T_site_rover=T)


ROLL_DEG = 6.0


@pytest.fixture(scope="module")
def moves(sim_default) -> dict[str, Move]:
    s, T0 = sim_default.scene, sim_default.T_site_rover_true
    return {
        "closer": _render_view(sim_default, "closer", s.settle(1.2, 0.05, 0.0)),
        "rolled": _render_view(sim_default, "rolled", T0.compose(Pose.from_ypr(0.0, 0.0, np.radians(ROLL_DEG)))),
        "repointed": _render_view(sim_default, "repointed", T0, np.radians(4.0), np.radians(-3.0)),
        "sideways": _render_view(sim_default, "sideways", s.settle(1.0, -0.8, np.radians(8.0))),
    }


def _rock_picks(sim, n: int = 3) -> list[tuple[float, float]]:
    """Innermost pixels of the n biggest rocks (at least 3 px in radius) within 130 px of the image
    centre of the initial left image that the advisor calls good targets."""
    ids = sim.truth.object_id
    found = []
    for i, sl in enumerate(ndimage.find_objects(np.where(ids >= OBJECT_FIRST_ROCK, ids + 1, 0))):
        if sl is None:
            continue
        depth = ndimage.distance_transform_edt(np.pad(ids[sl] == i, 1))[1:-1, 1:-1]
        cy, cx = np.unravel_index(int(np.argmax(depth)), depth.shape)
        x, y = float(cx + sl[1].start), float(cy + sl[0].start)
        if depth.max() >= 3.0 and abs(x - 511.5) < 130 and abs(y - 511.5) < 130:
            found.append((float(depth.max()), (x, y)))
    good = [xy for _, xy in sorted(found, reverse=True)
            if designate_stereo(sim.left, sim.right, xy).advisories == []]
    assert len(good) >= n
    return good[:n]


def _a_picks(sim, move_name: str) -> list[tuple[float, float]]:
    """What a planner would pick: the target rock and other rocks near the centre; for pure rotations
    (no change of perspective) also ground. From a moved rover, ground seen at a grazing angle
    foreshortens differently than the isotropic magnification predicts (the template shrinks 1.2 x
    more vertically than across for 1.2 m at 7 m): VTT targets are rocks."""
    picks = [target_pixel(sim.left), *_rock_picks(sim)]
    if move_name in ("rolled", "repointed"):
        ground = [(560.0, 560.0), (450.0, 600.0), (600.0, 600.0), (520.0, 620.0), (640.0, 560.0)]
        # the ground picks a planner would keep: those the advisor does not warn about (a clast or a
        # rock edge within 10 px raises ROCK_BOUNDARY)
        picks += [xy for xy in ground if designate_stereo(sim.left, sim.right, xy).advisories == []][:3]
    return picks


@pytest.mark.parametrize("move_name", ["closer", "rolled", "repointed", "sideways"])
def test_handoff_finds_the_true_pixel_from_another_pose(sim_default, moves, move_name: str) -> None:
    """Good targets of the initial left image, found in a view from another pose or pointing: within
    2 px of where the truth projects (the pick's true surface point through B's camera), with the
    range from stereo or from the ground plane (z = 0.30 m: the simulated rover's origin height)."""
    mv = moves[move_name]
    A, B = sim_default.left, mv.product
    errors = []
    for px in _a_picks(sim_default, move_name):
        p_site = sim_default.hit_site(px)
        assert p_site is not None
        true_b, _ = B.camera.project(mv.T_site_rover.inverse().apply(p_site))
        d_old = np.linalg.norm(p_site - sim_default.T_site_rover_true.apply(A.camera.C))
        d_new = np.linalg.norm(p_site - mv.T_site_rover.apply(B.camera.C))
        stereo = designate_stereo(A, sim_default.right, px)
        assert stereo.advisories == [], f"{px}: {[a.code for a in stereo.advisories]}"
        stereo_range = stereo.range_m
        for range_m in (stereo_range, None):
            h = track_between(A, px, B, range_m=range_m)
            assert not h.lost, h.message
            assert h.pixel is not None and h.ncc >= 0.75
            err = float(np.hypot(h.pixel[0] - true_b[0], h.pixel[1] - true_b[1]))
            errors.append(err)
            assert err < 2.0, f"{px}: found {h.pixel}, truth {tuple(true_b)}"
            # the ground plane's range is off by up to its (stated, large) 3-sigma: so is the magnification
            tol = 0.02 if range_m is not None else 0.05
            assert h.magnification == pytest.approx(d_old / d_new, abs=tol)
    print(f"\n{move_name}: max error {max(errors):.2f} px, median {np.median(errors):.2f} px over {len(errors)} handoffs")


def test_moving_closer_magnifies_by_the_distance_ratio(sim_default, moves) -> None:
    """1.2 m toward a target 9.7 m away (its stereo range): magnification d_old / d_new, about 1.14."""
    A, px = sim_default.left, target_pixel(sim_default.left)
    d = designate_stereo(A, sim_default.right, px, advise=False)
    h = track_between(A, px, moves["closer"].product, range_m=d.range_m)
    assert h.magnification == pytest.approx(1.14, abs=0.01)
    assert abs(np.degrees(h.roll_rad)) < 3.0


def test_rolling_the_rover_rolls_the_template(sim_default, moves) -> None:
    """A 6 deg rover roll about +X turns the scene 6 deg * cos(boresight tilt) counter-clockwise in the
    image (negative roll in the clockwise-positive convention); NCC finds the target with the warp."""
    A = sim_default.left
    h = track_between(A, target_pixel(A), moves["rolled"].product)
    expected = -ROLL_DEG * float(A.camera.A[0])
    assert np.degrees(h.roll_rad) == pytest.approx(expected, abs=0.3)
    assert h.magnification == pytest.approx(1.0, abs=0.01)
    assert not h.lost and h.ncc >= 0.85


def test_target_out_of_view_is_lost_with_a_message(sim_default, moves) -> None:
    """The target predicted outside B (a subframe in the far corner, or B looking the other way)."""
    corner = _render_view(sim_default, "corner", sim_default.T_site_rover_true, size_px=161,
                          centre_xy=(100.0, 900.0))
    h = track_between(sim_default.left, target_pixel(sim_default.left), corner.product)
    assert h.lost and h.pixel is None and "out of view" in h.message
    back = _render_view(sim_default, "back", sim_default.T_site_rover_true, np.pi, 0.0, size_px=41,
                        centre_xy=(511.5, 511.5))
    h = track_between(sim_default.left, target_pixel(sim_default.left), back.product)
    assert h.lost and "behind the camera" in h.message
    assert h.to_dict()["lost"] is True


def test_target_that_does_not_match_is_lost(sim_default, moves) -> None:
    B = moves["closer"].product
    noise = np.random.default_rng(4).integers(1000, 3000, size=B.image.shape).astype(np.uint16)
    h = track_between(sim_default.left, target_pixel(sim_default.left), dataclasses.replace(B, image=noise))
    assert h.lost and h.pixel is not None and h.ncc < 0.7 and "NCC" in h.message


def test_pick_at_the_edge_of_a_cannot_build_a_template(sim_default, moves) -> None:
    with pytest.raises(TrackingError, match="template"):
        track_between(sim_default.left, (8.0, 700.0), moves["closer"].product)


# ----- vtt track -------------------------------------------------------------------------------
def test_vtt_track_json_on_the_real_pair(mer_data_dir, capsys) -> None:
    edr, rslb = (str(mer_data_dir / n) for n in ("2n292280938effb100p0703l0m1.img", "2n292280938rslb100p0703l0m1.img"))
    assert main(["track", "--from", edr, "--pixel", "500", "400", "--to", rslb, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("pixel", "ncc", "predicted_pixel", "magnification", "roll_deg", "lost"):
        assert key in data
    assert data["lost"] is False and data["ncc"] > 0.8
    assert np.hypot(*np.subtract(data["pixel"], data["predicted_pixel"])) < 1.0
    assert data["magnification"] == pytest.approx(1.0, abs=1e-4)


def test_vtt_track_reports_an_out_of_view_target_as_lost(sim_default, moves, capsys) -> None:
    corner = _render_view(sim_default, "corner-cli", sim_default.T_site_rover_true, size_px=161,
                          centre_xy=(900.0, 100.0))
    x, y = target_pixel(sim_default.left)
    assert main(["track", "--from", str(sim_default.left.path), "--pixel", str(x), str(y), "--to",
                 str(corner.product.path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["lost"] is True and data["pixel"] is None and "out of view" in data["message"]


def test_vtt_track_errors_exit_2_with_one_line(mer_data_dir, tmp_path, capsys) -> None:
    edr = str(mer_data_dir / "2n292280938effb100p0703l0m1.img")
    assert main(["track", "--from", edr, "--pixel", "3", "400", "--to", edr]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vtt track: error:") and "template" in err and err.count("\n") == 1
    assert main(["track", "--from", str(tmp_path / "missing.img"), "--pixel", "500", "400", "--to", edr]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vtt track: error:") and err.count("\n") == 1
