"""`vtt terrain --batch` finds the pairs of a folder and says why the rest are not paired: the pairing
checks on described products, the folder walk, a thousand files with no pair, real M2020 records made
into a pair, and the command line's refusals. Fast: nothing here runs stereo on a simulated pair."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from ground.batch_pairs import MISSION_FAMILIES, PairingFacts, camera_of, candidate_files, pair_products
from ground.terrain_batch import JOURNAL_NAME, SUMMARY_NAME, BatchOptions, run_batch
from tests.cli_run import run_error
from web.cli import main

NLF = "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01"


def _facts(file: str, eye: str = "LEFT", **kw) -> PairingFacts:
    base = dict(file=file, stem=Path(file).stem, family="MER", rover="MER2", camera="NAVCAM", eye=eye,
                motion_counter=(137, 0, 0, 13, 7), clock_s=292280938.5, sol=None, local_true_solar_time=None)
    return PairingFacts(**{**base, **kw})


def test_left_and_right_of_one_observation_pair_with_the_left_as_key() -> None:
    pairs, unpaired = pair_products([_facts("b_r.img", "RIGHT", clock_s=292280938.9), _facts("a_l.img")])
    assert [(p.stem, p.left, p.right) for p in pairs] == [("a_l", "a_l.img", "b_r.img")] and not unpaired


@pytest.mark.parametrize(("change", "why"), [
    ({"motion_counter": (137, 0, 0, 14, 7)}, "has motion counter (137, 0, 0, 14, 7) (the rover or its mast moved)"),
    ({"rover": "MER1"}, "is of another rover (MER1)"),
    ({"camera": "FRONT_HAZCAM"}, "is of another camera (FRONT_HAZCAM)"),
    ({"clock_s": 292280941.0}, "with no RIGHT image within 1 s"),
])
def test_a_right_that_fails_a_check_is_not_paired_and_the_check_is_named(change: dict, why: str) -> None:
    pairs, unpaired = pair_products([_facts("l.img"), _facts("r.img", "RIGHT", **change)])
    assert not pairs
    reasons = {u.file: u.reason for u in unpaired}
    assert why in reasons["l.img"], reasons
    assert reasons["l.img"].startswith("a LEFT NAVCAM of MER2 (clock 292280938.500 s")


def test_without_clocks_sol_and_solar_time_decide() -> None:
    left = _facts("l.img", clock_s=None, sol=5, local_true_solar_time="12:00:00")
    same = _facts("r.img", "RIGHT", clock_s=None, sol=5, local_true_solar_time="12:00:00")
    later = _facts("r2.img", "RIGHT", stem="r2", clock_s=None, sol=6, local_true_solar_time="12:00:00")
    pairs, unpaired = pair_products([left, later, same])
    assert [(p.left, p.right) for p in pairs] == [("l.img", "r.img")]
    assert [u.file for u in unpaired] == ["r2.img"] and "sol 6 12:00:00" in unpaired[0].reason


def test_the_nearest_right_in_time_pairs_and_a_second_right_is_left_over() -> None:
    pairs, unpaired = pair_products([_facts("l.img"), _facts("far.img", "RIGHT", clock_s=292280939.4),
                                     _facts("near.img", "RIGHT", clock_s=292280938.6)])
    assert [p.right for p in pairs] == ["near.img"] and [u.file for u in unpaired] == ["far.img"]


def test_one_product_id_in_two_files_pairs_once_and_the_copy_is_named() -> None:
    pairs, unpaired = pair_products([_facts("x.img", stem="x"), _facts("x.lbl", stem="x"),
                                     _facts("y.img", "RIGHT")])
    assert [(p.left, p.right) for p in pairs] == [("x.img", "y.img")]
    assert [(u.file, u.reason) for u in unpaired] == [("x.lbl", "the same PRODUCT_ID (X) as x.img")]


def test_an_image_of_neither_eye_is_refused_by_its_frame_id() -> None:
    _, unpaired = pair_products([_facts("m.img", "MONO")])
    assert unpaired[0].reason == "FRAME_ID MONO; allowed: LEFT, RIGHT"


def test_camera_names_drop_the_eye_for_every_family() -> None:
    assert [camera_of(n) for n in ("NAVCAM_LEFT", "FRONT_HAZCAM_RIGHT_A", "NAV_LEFT_B")] == [
        "NAVCAM", "FRONT_HAZCAM_A", "NAV_B"]
    assert [f.name for f in MISSION_FAMILIES] == ["MER", "MSL", "M2020"]


def test_the_walk_skips_companions_hidden_files_and_the_output_folder(tmp_path: Path) -> None:
    (tmp_path / "sol1").mkdir()
    for name in ("a.png", "a-metadata.json", "b.png", "b.png.yaml", "sol1/c.img", ".hidden.img",
                 "lonely-metadata.json", "sol1/NLB_1.LBL", "sol1/NLB_1.IMG", "sol1/NRB_1.IMG"):
        (tmp_path / name).write_bytes(b"x")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old_xyz.img").write_bytes(b"x")
    files, companions = candidate_files(tmp_path, exclude=tmp_path / "out")
    # the .IMG beside its detached .LBL is the label's data; an .IMG without one is a product of its own
    assert files == ["a.png", "b.png", "lonely-metadata.json", "sol1/NLB_1.LBL", "sol1/NRB_1.IMG",
                     "sol1/c.img"] and companions == 3


def test_a_thousand_files_with_no_pair_finish_and_say_so(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         mer_data_dir: Path) -> None:
    folder = tmp_path / "downlink"
    folder.mkdir()
    for k in range(997):
        (folder / f"f{k:04d}.{('txt', 'csv', 'img', 'png')[k % 4]}").write_bytes(b"not a product %d\n" % k)
    for src in sorted(mer_data_dir.glob("*.img")):  # three real left Navcams: products, but no right eye
        shutil.copy(src, folder / src.name)
    code = main(["terrain", "--batch", str(folder), "--out", str(tmp_path / "out"), "--workers", "1", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["pairs_found"] == 0 and data["done"] == 0 and not data["failed"]
    assert data["files"] == 1000 and len(data["unpaired"]) == 1000
    assert data["message"].startswith(f"no stereo pairs in {folder}: 1000 files looked at, 1000 not paired")
    reasons = {u["file"]: u["reason"] for u in data["unpaired"]}
    assert reasons["f0001.csv"].startswith("f0001.csv: not a PDS3 product")
    assert "with no RIGHT image within 1 s" in reasons["2n292280938effb100p0703l0m1.img"]
    lines = (tmp_path / "out" / JOURNAL_NAME).read_text().splitlines()
    assert len(lines) == 1 and "journal" in json.loads(lines[0])
    assert json.loads((tmp_path / "out" / SUMMARY_NAME).read_text())["message"] == data["message"]


def _m2020_pair(realworld: Path, folder: Path) -> None:
    """The real NLF record and image as the left eye, and a right eye made from them: the same image and
    observation (sclk 0.2 s later, same site and drive), its camera 0.42 m to the right."""
    folder.mkdir()
    shutil.copy(realworld / f"{NLF}.png", folder / f"{NLF}.png")
    shutil.copy(realworld / f"{NLF}-metadata.json", folder / f"{NLF}-metadata.json")
    meta = json.loads((realworld / f"{NLF}-metadata.json").read_text())
    parts = meta["camera_model_component_list"].split(";")
    c = [float(v) for v in parts[0].strip("()").split(",")]
    parts[0] = f"({c[0]},{c[1] + 0.424},{c[2]})"
    right = "NRF" + NLF[3:]
    meta.update(instrument="NAVCAM_RIGHT", imageid=right[:-2], sclk=meta["sclk"] + 0.2,
                camera_model_component_list=";".join(parts))
    shutil.copy(realworld / f"{NLF}.png", folder / f"{right}.png")
    (folder / f"{right}-metadata.json").write_text(json.dumps(meta))


def test_an_m2020_pair_is_found_and_made(tmp_path: Path, realworld_data_dir: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    _m2020_pair(realworld_data_dir, tmp_path / "dl")
    (tmp_path / "dl" / "notes.txt").write_text("sol 670\n")
    out = tmp_path / "out"
    code = main(["terrain", "--batch", str(tmp_path / "dl"), "--out", str(out), "--workers", "1", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["pairs_found"] == 1 and data["companions"] == 2
    assert [u["file"] for u in data["unpaired"]] == ["notes.txt"]
    assert code == 0 and data["done"] == 1 and not data["failed"], data["failed"]
    (row,) = data["pairs"]
    assert row["left"] == f"{NLF}.png" and row["right"].startswith("NRF_0670") and row["run"] == NLF.lower()
    assert (out / row["xyz"]).is_file() and (out / row["mesh"]).is_file()
    assert row["range"] is None  # a range RDR is written for Curiosity pairs only
    rows = [json.loads(line) for line in (out / JOURNAL_NAME).read_text().splitlines()[1:]]
    assert [r["run"] for r in rows] == [NLF.lower()]


def test_resume_refuses_the_journal_of_another_batch(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "x.txt").write_text("x")
    assert main(["terrain", "--batch", str(tmp_path / "a"), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    capsys.readouterr()
    line = run_error(capsys, "terrain", "--batch", str(tmp_path / "b"), "--out", str(tmp_path / "out"),
                     "--workers", "1", "--resume")
    assert "belongs to another terrain batch" in line and JOURNAL_NAME in line


@pytest.mark.parametrize(("argv", "message"), [
    (["--batch", "{tmp}", "--left", "{tmp}/l.img"], "--left not allowed with it"),
    (["--batch", "{tmp}/missing"], "missing: not a folder"),
    (["--batch", "{tmp}", "--workers", "0"], "--workers 0 is not allowed; allowed 1..256"),
    (["--left", "{tmp}/l.img"], "--right missing; allowed: --left L --right R, or --batch DIR"),
    (["--left", "{tmp}/l.img", "--right", "{tmp}/r.img", "--resume"], "--resume only with --batch DIR"),
])
def test_bad_batch_arguments_exit_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  argv: list[str], message: str) -> None:
    args = [a.format(tmp=tmp_path) for a in argv]
    line = run_error(capsys, "terrain", *args, "--out", str(tmp_path / "out"))
    assert message in line


def test_a_file_where_the_output_folder_should_be_is_refused_before_any_work(tmp_path: Path) -> None:
    (tmp_path / "out").write_text("a file")
    from tracker.errors import ProductError

    with pytest.raises(ProductError, match="is a file, not a folder"):
        run_batch(BatchOptions(folder=tmp_path, out=tmp_path / "out", workers=1))


def test_facts_survive_the_journey_through_json() -> None:
    f = _facts("a.img")
    assert PairingFacts.from_dict(json.loads(json.dumps(f.__dict__))) == f
    assert replace(f, eye="RIGHT").observation() == f.observation()
