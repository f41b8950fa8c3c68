"""Why the MSL pair's designation at (550, 950) matches the wrong spot (docs/products.md), measured on the
pair of tests/ground/test_msl_pair.py: the pick lies on the rover's own checkerboard target (the synthetic
partner drapes the real image, rover deck included, on its plane), whose squares repeat along the
epipolar line, so the NCC finds other periods of it; the true match scores lower than a wrong period
because the two views see the board with different shear (0.424 m apart at 2.2 m). The disparity search
cannot exclude the wrong period: it lies at a range the pair must be able to see.
"""

from __future__ import annotations

import json

import numpy as np

from ground.designate import designate_stereo
from ground.designate_pair import MSL_NAVCAM_PAIR
from ground.products import read_product
from tests.ground.test_msl_pair import _plane_hits, pair  # noqa: F401  (the module's pair fixture)
from tracker.stereo import StereoSearch, epipolar_curve, point_stereo

PICK = (550.0, 950.0)
CONTROL = (450.0, 950.0)  # plain ground on the same row


def _match(left, right, xy, lo: float, hi: float):  # type: ignore[no-untyped-def]
    return point_stereo(np.asarray(left.image, np.float32), left.camera, np.asarray(right.image, np.float32),
                        right.camera, xy, StereoSearch(21, 2, lo, hi))


def _true_disparity(left, right, xy) -> float:  # type: ignore[no-untyped-def]
    truth, _ = _plane_hits(left.camera, np.asarray([xy]))
    xy_r, _ = right.camera.project(truth)
    return float(epipolar_curve(left.camera, np.asarray(xy), right.camera, disparity_max_px=400).disparity_of(xy_r[0]))


def test_the_wrong_match_is_another_period_of_a_repeated_texture(pair) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    left, right = (read_product(p) for p in pair)
    d_max = left.camera.hs * float(np.linalg.norm(right.camera.C - left.camera.C)) / MSL_NAVCAM_PAIR.min_range_m
    d_true = _true_disparity(left, right, PICK)
    best = _match(left, right, PICK, 0.0, d_max)
    at_truth = _match(left, right, PICK, d_true - 3.0, d_true + 3.0)
    # the periods of the board between the wrong match and the truth, each searched on its own
    periods = [_match(left, right, PICK, lo, lo + 20.0) for lo in np.arange(best.disparity_px + 14.0, d_true - 6.0, 20.0)]
    control = _match(left, right, CONTROL, 0.0, d_max)
    d = designate_stereo(left, right, PICK)
    report = {"true_disparity_px": d_true, "match_disparity_px": best.disparity_px, "match_score": best.score,
              "true_score": at_truth.score, "second_score": best.second_score,
              "peaks_between": [(round(m.disparity_px, 1), round(m.score, 3)) for m in periods],
              "match_range_m": best.range_m, "control_score": control.score,
              "control_disparity_error_px": control.disparity_px - _true_disparity(left, right, CONTROL),
              "advisories": [a.code for a in d.advisories]}
    print(json.dumps(report))
    assert abs(best.disparity_px - d_true) > 20.0  # a whole period or more off
    assert at_truth.score < best.score and best.second_score > 0.9  # the truth is beaten; a close second
    assert sum(m.score > 0.85 for m in periods) >= 1  # more periods of it in between
    assert MSL_NAVCAM_PAIR.min_range_m < best.range_m < 10.0  # a range the search must cover
    assert control.score > 0.95 and abs(report["control_disparity_error_px"]) < 1.0
    assert "AMBIGUOUS_PEAK" in report["advisories"]  # the planner is told
