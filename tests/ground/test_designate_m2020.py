"""Designation on simulated Perseverance pairs (`vtt render --rover m2020`, Navcam and front Hazcam): the
raw-image record gives no rover attitude, so the answer is made in the rover frame and the site frame is
refused by name; each stereo point lies within its stated 3 sigma of the rendered truth. `vtt track` hands a
Navcam pick to the front Hazcam of the same rover position (one site and drive: no attitude needed)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from tests.cli_run import run_error, vtt_json
from web.cli import main

#: picks on the ground of each pair (x, y in the 1280 x 960 stored pixels), a 3 x 3 grid: the Navcam's over
#: the lower half of its image (2.7-4.1 m); the fish-eye Hazcam's nearer its middle rows, 0.8-3 m ahead (its
#: lowest rows see the ground under half a metre away, where the views differ too much for a 21 px template)
PICKS = {camera: [(float(x), float(y)) for y in rows for x in (340, 640, 940)]
         for camera, rows in (("navcam", (520, 660, 800)), ("front-hazcam", (330, 420, 510)))}


#: measured on seed 0 (2026-12-24): the Navcam 9 of 9 designated, all within 3 sigma (0.5-1.4 cm at 2.7-4.1 m);
#: the Hazcam 4 of 9 (the rest score 0.62-0.68 < 0.70) and 2 of those 4 within 3 sigma (at 0.72-0.78 m the
#: errors are 1.2-1.3 cm against a stated 3 sigma of 0.8-1.2 cm). The cause is the 24.8 cm baseline at
#: these ranges: the two views of the ground differ by a baseline of 0.18-0.35 of the range, so a 21 px
#: template of the 4 x 4 binned image (84 detector pixels) decorrelates and its shear biases the match
#: beyond the stated covariance. The same pair rendered with MER's 10 cm baseline (a scratch run patching
#: `M2020Pair.baseline_m` and the pair spec's band) designates 9 of 9, all within 3 sigma (0.1-1.4 cm)
HAZCAM_SHORTFALL = pytest.mark.xfail(strict=True, reason="Perseverance front Hazcam designations: 4 of 9 "
                                     "made, 2 of them within 3 sigma: the 24.8 cm baseline at 0.7-1.4 m (see the comment above)")


@pytest.fixture(scope="module", params=["navcam", "front-hazcam"])
def pair(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict]:
    d = tmp_path_factory.mktemp(f"m2020_{request.param}")
    rendered = vtt_json(["render", "default", "--rover", "m2020", "--camera", request.param, "--seed", "0",
                         "--out", str(d)])
    return request.param, rendered


def _show(request: pytest.FixtureRequest, capsys: pytest.CaptureFixture[str], text: str) -> None:
    """Print the measured figures past capsys when pytest runs with -s."""
    if request.config.getoption("capture") == "no":
        with capsys.disabled():
            print("\n" + text)


def _products(rendered: dict) -> tuple[str, str]:
    return rendered["left"], rendered["right"]


def test_stereo_designations_lie_within_their_3_sigma_of_the_truth(pair: tuple[str, dict],
                                                                  capsys: pytest.CaptureFixture[str],
                                                                  request: pytest.FixtureRequest) -> None:
    camera, rendered = pair
    if camera == "front-hazcam":
        request.applymarker(HAZCAM_SHORTFALL)
    left, right = _products(rendered)
    truth = np.load(rendered["xyz_truth"]).astype(np.float64)
    made, inside, lines = 0, 0, []
    for x, y in PICKS[camera]:
        code = main(["designate", "--left", left, "--right", right, "--pixel", str(x), str(y), "--json"])
        out = capsys.readouterr()
        if code != 0:
            lines.append(f"{camera} ({x:g}, {y:g}): {out.err.strip()}")
            continue
        d = json.loads(out.out)
        made += 1
        assert d["p_site_m"] is None and "no rover attitude" in d["site_frame_unavailable"]
        t = truth[int(round(y)), int(round(x))]
        err = np.asarray(d["p_rover_m"]) - t
        cov = np.asarray(d["cov_p_rover_m2"])
        mahalanobis = float(np.sqrt(err @ np.linalg.solve(cov, err)))
        lines.append(f"{camera} ({x:g}, {y:g}): range {d['range_m']:.3f} +/- {d['range_3sigma_m']:.3f} m, "
              f"error {100 * np.linalg.norm(err):.1f} cm, {mahalanobis:.2f} sigma")
        inside += mahalanobis <= 3.0
    _show(request, capsys, "\n".join(lines))
    assert made >= 7, f"{made} of {len(PICKS[camera])} picks designated"
    assert inside >= made - 1, f"{inside} of {made} within 3 sigma"


def test_a_site_frame_point_is_refused_by_the_missing_attitude(pair: tuple[str, dict],
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    _, rendered = pair
    left, _ = _products(rendered)
    assert "no rover attitude" in run_error(capsys, "designate", "--left", left, "--site", "3", "0", "0")


def test_the_other_cameras_right_eye_is_refused_by_name(pair: tuple[str, dict], tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    camera, rendered = pair
    left, _ = _products(rendered)
    other = vtt_json(["render", "default", "--rover", "m2020", "--camera",
                      "navcam" if camera != "navcam" else "front-hazcam", "--seed", "0", "--out", str(tmp_path)])
    err = run_error(capsys, "designate", "--left", left, "--right", other["right"], "--pixel", "640", "660")
    assert "is not the stereo partner" in err


def test_a_navcam_pick_hands_off_to_the_front_hazcam_of_the_same_position(
        tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str],
        request: pytest.FixtureRequest) -> None:
    """Ground picks 2.7-3.1 m ahead on the Navcam pair: the stereo point projected through the Hazcam's
    flight model lands within 5 px of the true point's pixel (through its TRUE model; measured 2.3-3.4 px,
    the simulated mast's pointing and the two calibrations, well inside the 80 px search), and every target
    the NCC keeps is found within 3 px of it (2 of 4 kept, 0.2-0.4 px; the others are lost by name, the
    NCC under 0.70, as Opportunity's are 3 m ahead in tests/ground/test_track_hazcam.py)."""
    from tracker.camera import CameraModel

    nav = vtt_json(["render", "default", "--rover", "m2020", "--seed", "0", "--out", str(tmp_path_factory.mktemp("n"))])
    haz = vtt_json(["render", "default", "--rover", "m2020", "--camera", "front-hazcam", "--seed", "0",
                    "--out", str(tmp_path_factory.mktemp("h"))])
    truth = np.load(nav["xyz_truth"]).astype(np.float64)
    haz_true = CameraModel.from_dict(json.loads(Path(haz["truth"]).read_text())["true_camera"]["left"])
    errors, kept = [], []
    for x, y in ((340.0, 800.0), (640.0, 800.0), (940.0, 800.0), (640.0, 660.0)):
        code = main(["track", "--from", nav["left"], "--right", nav["right"], "--pixel", str(x), str(y),
                     "--to", haz["left"], "--json"])
        out = capsys.readouterr()
        assert code == 0, out.err
        h = json.loads(out.out)
        assert h["p_site_m"] is None
        true_xy, _ = haz_true.project(truth[int(y), int(x)])
        errors.append(float(np.linalg.norm(np.asarray(h["predicted_pixel"]) - true_xy)))
        if h["lost"]:
            assert "NCC" in h["message"], h["message"]
        else:
            kept.append(float(np.linalg.norm(np.asarray(h["pixel"]) - true_xy)))
    _show(request, capsys, f"Navcam -> Hazcam handoff, px from the true pixel: predicted "
          f"{[round(e, 2) for e in errors]}, tracked {[round(e, 2) for e in kept]}")
    assert max(errors) <= 5.0 and len(kept) >= 2 and max(kept) <= 3.0


def test_a_handoff_between_two_rover_positions_without_attitude_is_refused(
        pair: tuple[str, dict], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    camera, rendered = pair
    moved = tmp_path / Path(rendered["right"]).name
    moved.write_bytes(Path(rendered["right"]).read_bytes())
    record = json.loads(Path(rendered["right"].replace(".png", "-metadata.json")).read_text())
    record["drive"] = int(record["drive"]) + 2
    moved.with_name(moved.stem + "-metadata.json").write_text(json.dumps(record))
    err = run_error(capsys, "track", "--from", rendered["left"], "--pixel", "640", "660", "--range-m", "3",
                    "--to", str(moved))
    assert "the rover's motion" in err and "the same site and drive" in err


def test_the_browsers_two_step_pick_gives_the_command_lines_answer(pair: tuple[str, dict],
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """The pick panel shows the range first (`designate_range`), then its advisories (`advise`): these are
    judged on the pair the stereo ran on (a fish-eye pair's re-posed images), as `vtt designate` judges
    them, not on the raw images, whose disparities differ."""
    from web.backend import advise, designate_range, read_product_file

    camera, rendered = pair
    left, right = read_product_file(rendered["left"], "left"), read_product_file(rendered["right"], "right")
    compared = 0
    for x, y in PICKS[camera]:
        code = main(["designate", "--left", rendered["left"], "--right", rendered["right"], "--pixel", str(x), str(y),
                     "--json"])
        out = capsys.readouterr()
        if code != 0:
            continue
        cli = json.loads(out.out)
        web = advise(designate_range(left, right, (x, y)))
        assert [a["code"] for a in web["advisories"]] == [a["code"] for a in cli["advisories"]], (camera, x, y)
        assert np.allclose(web["p_rover_m"], cli["p_rover_m"])
        compared += 1
    assert compared >= 4


@pytest.mark.parametrize(("edit", "why"), [
    ({"drive": 250}, r"one rover position \(site, drive\); here \(1, 0\) and \(1, 250\)"),
    ({"site": 4, "drive": 250}, "taken at site 4, the left at site 1"),
    ({"drive": None}, r"here \(1, 0\) and None"),
])
def test_a_right_record_of_another_rover_position_is_not_the_partner(pair: tuple[str, dict], tmp_path: Path,
                                                                     edit: dict, why: str,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """Without a rover attitude, two records are one stereo pair only where they name one rover position:
    the same site and drive counters (a turn in place or a new site barely changes `xyz`)."""
    import shutil

    camera, rendered = pair
    if camera != "navcam":
        pytest.skip("one camera shows it")
    right = Path(rendered["right"])
    meta = right.with_name(right.stem + "-metadata.json")
    moved = tmp_path / right.name
    shutil.copy(right, moved)
    record = {k: v for k, v in {**json.loads(meta.read_text()), **edit}.items() if v is not None}
    (tmp_path / meta.name).write_text(json.dumps(record))
    code = main(["designate", "--left", rendered["left"], "--right", str(moved), "--pixel", "640", "800", "--json"])
    err = capsys.readouterr().err
    assert code != 0 and "is not the stereo partner" in err
    assert re.search(why, err), err
