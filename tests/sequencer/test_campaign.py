"""Tests of Monte Carlo campaigns: the campaign file, deterministic per-run parameters, the scene and
sequence variations, and identical per-run rows serially and on a process pool; the CLI with --json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from sequencer.evaluation import campaign as C
from tracker.errors import SequenceError

REPO = Path(__file__).resolve().parents[2]

TINY_SEQUENCE = {
    "format_version": 1, "name": "tiny_campaign_approach", "sol": 1100, "scene": "default",
    "local_solar_time": "12:00:00",
    "commands": [
        {"cmd": "VTT_DESIGNATE_SITE", "args": {"x_m": 10.0, "y_m": 0.4, "z_m": -0.44}},
        {"cmd": "VTT_UPDATE"},
        {"cmd": "MOB_GOTO_VTT", "args": {"goal_x_m": -1.9, "goal_y_m": 0.0, "goal_frame": "TARGET_RELATIVE",
                                         "step_fraction": 0.2, "max_steps": 2}},
    ],
}


def tiny_campaign(tmp: Path, **over: Any) -> Path:
    """A 2-step approach campaign: slip, VO error, gyro bias, sun and designation error varied."""
    (tmp / "tiny.yaml").write_text(yaml.safe_dump(TINY_SEQUENCE, sort_keys=False), encoding="utf-8")
    spec = {"name": "tiny", "sequence": "tiny.yaml", "seed": 7, "runs": 2, "compare_without_vtt": True,
            "variations": {"slip_scale": [0.5, 2.0], "vo_error_fraction": [0.01, 0.02],
                           "gyro_bias_rad_per_m": [-0.0005, 0.0005], "local_solar_time_h": [10.0, 14.0],
                           "designation_disparity_sigma_px": 0.333}}
    spec.update(over)
    path = tmp / "campaign.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return path


def _strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> C.CampaignSpec:
    return C.load_spec(tiny_campaign(tmp_path_factory.mktemp("campaign")))


@pytest.fixture(scope="module")
def serial_rows(tiny: C.CampaignSpec) -> list[dict[str, Any]]:
    return C.run_serial(tiny, 2)


def test_campaign_file_resolves_the_sequence_next_to_it(tiny: C.CampaignSpec) -> None:
    assert Path(tiny.sequence).is_absolute() and Path(tiny.sequence).name == "tiny.yaml"
    assert tiny.variations.slip_scale == (0.5, 2.0)
    assert C.CampaignSpec.from_dict(tiny.to_dict()) == tiny


@pytest.mark.parametrize(("change", "field"), [
    ({"runs": 0}, "runs"),
    ({"sequence": "missing.yaml"}, "sequence"),
    ({"variations": {"slip_scale": [2.0, 1.0]}}, "variations.slip_scale"),
    ({"variations": {"local_solar_time_h": [3.0, 12.0]}}, "variations.local_solar_time_h"),
    ({"variations": {"wind": 3}}, "variations.wind"),
    ({"colour": "red"}, "colour"),
    ({"variations": {"designation_disparity_sigma_px": "big"}}, "variations.designation_disparity_sigma_px"),
])
def test_bad_campaign_fields_are_named(tmp_path: Path, change: dict[str, Any], field: str) -> None:
    with pytest.raises(SequenceError, match=field.replace(".", r"\.")):
        C.load_spec(tiny_campaign(tmp_path, **change))


def test_shipped_campaign_files_load() -> None:
    from tracker.stereo import DISPARITY_SIGMA3_PX

    files = sorted((REPO / "sequences" / "campaigns").glob("*.yaml"))
    assert files
    for f in files:
        spec = C.load_spec(f)
        assert Path(spec.sequence).is_file()
        # the designation error is the one the ground tool states for its own picks
        assert spec.variations.designation_disparity_sigma_px == pytest.approx(DISPARITY_SIGMA3_PX / 3.0)


def test_run_parameters_come_from_campaign_seed_and_index_only(tiny: C.CampaignSpec) -> None:
    a, b = C.draw_parameters(tiny, 0), C.draw_parameters(tiny, 1)
    assert a == C.draw_parameters(tiny, 0)
    assert a != b
    for p in (a, b):
        assert p.slip_scale is not None and 0.5 <= p.slip_scale <= 2.0
        assert p.local_solar_time_h is not None and 10.0 <= p.local_solar_time_h <= 14.0
        assert p.scene_seed is None


def test_varied_scene_scales_slip_and_moves_the_sun() -> None:
    from tracker.sim.scene import read_scene_spec

    base = read_scene_spec("default")
    p = C.RunParameters(0, 1, 2.0, None, None, 15.5, 42, 0.0)
    varied = C.varied_scene_spec(base, p)
    assert varied.slip.along == pytest.approx(2.0 * base.slip.along)
    assert varied.slip.yaw_drift_deg_per_m == base.slip.yaw_drift_deg_per_m  # the heading drift is the scene's
    assert varied.sun.local_solar_time_h == 15.5 and varied.seed == 42
    assert varied.sun.latitude_deg == base.sun.latitude_deg and varied.sun.elevation_deg != base.sun.elevation_deg
    assert base.seed != 42 and base.sun.local_solar_time_h != 15.5  # the base spec is untouched
    assert varied.terrain == base.terrain and varied.rocks == base.rocks


def test_blind_variant_drives_without_vtt_guidance() -> None:
    from sequencer.sequence import sequence_from_dict

    seq = sequence_from_dict(TINY_SEQUENCE).sequence
    assert seq is not None
    blind = C.blind_variant(seq)
    gotos = [c.args for c in blind.commands if c.mnemonic == "MOB_GOTO_VTT"]
    assert [a["vtt_role"] for a in gotos] == ["TRACK_ONLY"]
    assert gotos[0]["continue_on_failure"] is True  # a VTT loss must not stop the blind drive
    assert gotos[0]["failure_goal_tolerance_m"] == 0.25  # nor loosen its goal
    assert all("vtt_role" not in c.args for c in seq.commands)


def test_serial_rows_report_errors_with_and_without_vtt(serial_rows: list[dict[str, Any]]) -> None:
    assert [r["run"] for r in serial_rows] == [0, 1]
    for r in serial_rows:
        assert r["vtt_updates"] >= 2
        assert r["final_error_m"] >= 0.0 and r["without_vtt"]["final_error_m"] >= 0.0
        assert abs(r["designation_range_error_m"]) < 1.0
        json.dumps(r)  # plain data


@pytest.mark.slow
def test_pool_gives_the_serial_rows(tiny: C.CampaignSpec, serial_rows: list[dict[str, Any]]) -> None:
    assert _strip(C.run_pool(tiny, 2, workers=2)) == _strip(serial_rows)


def test_summary_has_rates_percentiles_losses_and_rows(tiny: C.CampaignSpec,
                                                       serial_rows: list[dict[str, Any]]) -> None:
    s = C.summarize(tiny, serial_rows, mode="serial", wall_s=1.0)
    assert s["runs"] == 2 and 0.0 <= s["success_rate"] <= 1.0
    assert set(s["final_error_m"]) >= {"p50", "p95", "max"}
    assert s["final_error_without_vtt_m"]["max"] >= s["final_error_without_vtt_m"]["p50"]
    assert set(s["losses"]) == {"lost_updates", "runs_with_loss", "failures"}
    assert len(s["rows"]) == 2


def test_campaign_report_is_self_contained(tmp_path: Path, tiny: C.CampaignSpec,
                                           serial_rows: list[dict[str, Any]]) -> None:
    from sequencer.evaluation.campaign_report import write_campaign_report
    from tracker.support.cli_output import to_jsonable

    path = write_campaign_report(to_jsonable(C.summarize(tiny, serial_rows, mode="serial", wall_s=1.0)), tmp_path)
    page = path.read_text(encoding="utf-8")
    assert page.count("<svg") >= 3 and "without VTT" in page and "local solar time" in page
    assert "<script" not in page and "src=\"http" not in page


@pytest.mark.slow
def test_cli_campaign_json_serial(tmp_path: Path, serial_rows: list[dict[str, Any]]) -> None:
    path = tiny_campaign(tmp_path)
    out = subprocess.run([sys.executable, "-m", "web.cli", "campaign", str(path), "--runs", "2", "--workers", "1",
                          "--json", "--no-progress"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads(out.stdout)
    assert data["runs"] == 2 and data["mode"] == "serial"
    assert {"success_rate", "final_error_m", "losses", "rows"} <= set(data)
    assert [r["final_error_m"] for r in data["rows"]] == [r["final_error_m"] for r in serial_rows]


def test_cli_campaign_missing_file_is_a_clean_error(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "web.cli", "campaign", str(tmp_path / "none.yaml"), "--json"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "no such campaign file" in out.stderr
