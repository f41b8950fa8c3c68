"""Tests of `vtt designate` run in-process through `web.cli.main`: JSON keys and values for the stereo,
scene, left-only and 3D forms, the planned local solar time, the table output, and one-line errors.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ground.designate import designate_stereo
from ground.scene_products import target_pixel
from web.cli import main

KEYS = ("pixel", "right_pixel", "stereo_score", "disparity_px", "range_m", "range_3sigma_m", "p_rover_m", "p_site_m",
        "cov_p_site_m2", "advisories")


def _run_json(capsys: pytest.CaptureFixture[str], args: list[str]) -> dict[str, Any]:
    assert main(["designate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _run_error(capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    assert main(["designate", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("vtt designate: error: ") and captured.err.count("\n") == 1
    return captured.err


def _pair_args(sim) -> list[str]:
    return ["--left", str(sim.left.path), "--right", str(sim.right.path)]


def test_stereo_designation_json_has_the_keys_and_the_library_numbers(sim_default, capsys) -> None:
    x, y = target_pixel(sim_default.left)
    data = _run_json(capsys, [*_pair_args(sim_default), "--pixel", str(x), str(y)])
    for key in KEYS:
        assert key in data, key
    d = designate_stereo(sim_default.left, sim_default.right, (x, y))
    assert data["pixel"] == [x, y] and data["method"] == "stereo"
    assert data["right_pixel"] == pytest.approx(list(d.right_pixel))
    assert data["range_m"] == pytest.approx(d.range_m) and data["range_3sigma_m"] == pytest.approx(d.range_3sigma_m)
    assert data["disparity_px"] == pytest.approx(d.disparity_px) and data["stereo_score"] > 0.9
    np.testing.assert_allclose(data["p_site_m"], d.p_site_m)
    np.testing.assert_allclose(data["cov_p_site_m2"], d.cov_p_site_m2)
    assert data["advisories"] == []


def test_scene_designation_renders_once_and_matches_the_products(scene_products_dir, capsys) -> None:
    """`--scene default` renders the scene's pair into the workspace once (with the scene's MER error
    sources, unlike the ideal fixtures), then reads it again: the same products and the same numbers as
    `--left/--right` on them."""
    args = ["--pixel", "300", "700"]
    first = _run_json(capsys, ["--scene", "default", "--workspace", str(scene_products_dir), *args])
    left = Path(first["product"])
    stamp = left.stat().st_mtime_ns
    from_scene = _run_json(capsys, ["--scene", "default", "--workspace", str(scene_products_dir), *args])
    assert from_scene["product"] == str(left) and left.stat().st_mtime_ns == stamp  # not rendered again
    from_files = _run_json(capsys, ["--left", str(left), "--right", str(left.with_name("right.img")), *args])
    for key in KEYS:
        assert from_scene[key] == from_files[key], key


def test_left_only_designations_say_how_they_got_the_range(sim_default, capsys) -> None:
    left = ["--left", str(sim_default.left.path), "--pixel", "511.5", "600"]
    plane = _run_json(capsys, left)
    given = _run_json(capsys, [*left, "--range-m", "8.0"])
    assert plane["method"] == "ground_plane" and given["method"] == "given_range"
    assert given["range_m"] == pytest.approx(8.0) and given["range_3sigma_m"] == pytest.approx(3 * 0.05 * 8.0)
    assert plane["right_pixel"] is None and plane["stereo_score"] is None and plane["disparity_px"] is None


def test_rover_and_site_point_designations(sim_default, capsys) -> None:
    d = designate_stereo(sim_default.left, sim_default.right, target_pixel(sim_default.left), advise=False)
    left = ["--left", str(sim_default.left.path)]
    rover = _run_json(capsys, [*left, "--rover", *(str(v) for v in d.p_rover_m)])
    site = _run_json(capsys, [*left, "--site", *(str(v) for v in d.p_site_m)])
    assert rover["method"] == "rover_point" and site["method"] == "site_point"
    for data in (rover, site):
        assert data["pixel"] == pytest.approx(list(d.pixel), abs=0.1)
        assert data["p_rover_m"] == pytest.approx(list(d.p_rover_m), abs=1e-9)
        assert data["centering_pma_az_deg"] == pytest.approx(d.centering_pma_az_deg, abs=1e-6)


def test_planned_local_solar_time_drives_the_rover_shadow_advisory(sim_shadow, capsys) -> None:
    x, y = target_pixel(sim_shadow.left)
    args = [*_pair_args(sim_shadow), "--pixel", str(x), str(y)]
    morning = _run_json(capsys, [*args, "--local-solar-time", "06:45"])
    noon = _run_json(capsys, [*args, "--local-solar-time", "12:00"])
    codes = [a["code"] for a in morning["advisories"]]
    assert "ROVER_SHADOW" in codes
    adv = morning["advisories"][codes.index("ROVER_SHADOW")]
    assert set(adv) >= {"code", "message", "value", "limit"} and "west" in adv["message"]
    assert "ROVER_SHADOW" not in [a["code"] for a in noon["advisories"]]


def test_the_sols_optical_depth_sets_the_shadow_limit(sim_shadow, capsys) -> None:
    """A pick in the rover's cast shadow: its IN_SHADOW under the scene's own sky (its label's), then
    under the sky a planner gives: a dustier sky lights shadows more and raises the limit; the message
    names the sky."""
    from scipy import ndimage

    from tracker.sim.scene import OBJECT_TERRAIN

    truth = sim_shadow.truth
    deep = ndimage.binary_erosion(truth.in_shadow & (truth.object_id == OBJECT_TERRAIN), iterations=15)
    ys, xs = np.nonzero(deep)
    k = len(ys) // 2
    # shadowed soil has too little texture for stereo: a left-only pick at a given range
    args = ["--left", str(sim_shadow.left.path), "--pixel", str(xs[k]), str(ys[k]), "--range-m", "5"]

    def shadow(extra: list[str]) -> dict[str, Any]:
        return next(a for a in _run_json(capsys, [*args, *extra])["advisories"] if a["code"] == "IN_SHADOW")

    own, dusty = shadow([]), shadow(["--optical-depth", "1.19"])
    assert "sky optical depth 0.5;" in own["message"] and "assumed" not in own["message"]
    assert "sky optical depth 1.19;" in dusty["message"]
    assert dusty["limit"] > own["limit"] and dusty["value"] == pytest.approx(own["value"])
    assert "--optical-depth = 9; allowed: an optical depth in [0.1, 6]" in _run_error(
        capsys, [*args, "--optical-depth", "9"])


def test_table_output_shows_range_and_advisories(sim_default, sim_shadow, capsys) -> None:
    x, y = target_pixel(sim_default.left)
    assert main(["designate", *_pair_args(sim_default), "--pixel", str(x), str(y)]) == 0
    out = capsys.readouterr().out
    assert "range_m" in out and "(3 sigma)" in out and "none: a good target" in out
    x, y = target_pixel(sim_shadow.left)
    assert main(["designate", *_pair_args(sim_shadow), "--pixel", str(x), str(y), "--local-solar-time", "06:45"]) == 0
    assert "ADVISORY ROVER_SHADOW" in capsys.readouterr().out


def test_refusals_exit_2_with_one_line(sim_default, tmp_path, capsys) -> None:
    pair = _pair_args(sim_default)
    left = str(sim_default.left.path)
    assert "sky" in _run_error(capsys, [*pair, "--pixel", "511.5", "150"])
    assert "outside the left" in _run_error(capsys, [*pair, "--pixel", "1200", "500"])
    assert "template does not fit" in _run_error(capsys, [*pair, "--pixel", "4", "700"])
    assert "LEFT Navcam image" in _run_error(capsys, ["--left", left, "--right", left, "--pixel", "511.5", "600"])
    assert "stereo measures the range" in _run_error(capsys, [*pair, "--pixel", "511.5", "600", "--range-m", "9"])
    assert "behind the left camera" in _run_error(capsys, ["--left", left, "--rover", "-5", "0", "-1"])
    assert "exactly one of" in _run_error(capsys, ["--left", left])
    assert "exactly one of" in _run_error(capsys, ["--left", left, "--pixel", "1", "2", "--rover", "1", "2", "3"])
    assert "--right goes with --left" in _run_error(capsys, ["--scene", "default", "--right", left, "--pixel", "1", "2"])
    assert "--local-solar-time" in _run_error(capsys, [*pair, "--pixel", "511.5", "600", "--local-solar-time", "25:00"])
    assert "--local-solar-time" in _run_error(capsys, [*pair, "--pixel", "511.5", "600", "--local-solar-time", "noon"])
    _run_error(capsys, ["--left", str(tmp_path / "missing.img"), "--pixel", "511.5", "600"])
