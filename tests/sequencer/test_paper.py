"""Tests of the claims table (`vtt paper`): the structure of a claim row, the holds tests on given
numbers, and the CLI on a cheap subset of claims."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sequencer.evaluation import paper as P
from sequencer.evaluation.experiments import UpdateTruth, analyze_losses
from tracker.params import VttParams

REPO = Path(__file__).resolve().parents[2]


def _table(nomag: tuple[float, float, float, float]) -> list[dict[str, float]]:
    return [{"step_fraction": f, "tracked_mag": 1.0, "tracked_nomag": t, "images_mag": 8, "images_nomag": 8,
             "drift_cm_mag": 0.5, "drift_cm_nomag": 3.0, "ncc_min_mag": 0.9, "ncc_min_nomag": 0.8,
             "losses_mag": 0, "losses_nomag": 0} for f, t in zip(P.STEP_FRACTIONS, nomag, strict=True)]


def test_no_magnification_claim_holds_only_when_tracking_drops_at_20_percent() -> None:
    assert P.claim_no_magnification(_table((0.8, 0.7, 0.6, 0.2))).holds
    c = P.claim_no_magnification(_table((1.0, 1.0, 1.0, 0.2)))
    assert not c.holds
    assert "only from 30 %" in c.ours


def test_final_error_claim_compares_with_and_without_vtt() -> None:
    def row(w: float, wo: float) -> dict:
        return {"final_error_m": w, "without_vtt": {"final_error_m": wo}, "traverse_m": 8.0,
                "designation_range_error_m": 0.1, "final_designated_error_m": wo}

    assert P.claim_final_error([row(0.01, 0.3), row(0.02, 0.5)]).holds
    assert not P.claim_final_error([row(0.08, 0.3)]).holds          # a run beyond 5 cm with VTT
    assert not P.claim_final_error([row(0.03, 0.05), row(0.03, 0.04)]).holds  # no real gain without VTT


def test_target_loss_claim_needs_failure_within_n_plus_one_and_no_false_loss() -> None:
    def t(i: int, lost: bool, status: str, obs: bool) -> UpdateTruth:
        return UpdateTruth(i, lost, status, 100, 1.0 if obs else 0.0, obs)

    quick = analyze_losses("f", [t(0, False, "TRACKING", True), t(1, True, "LOST", False), t(2, True, "LOST", False),
                                 t(3, True, "FAILURE", False)])
    slow = analyze_losses("f", [t(0, False, "TRACKING", False), t(1, False, "TRACKING", False),
                                t(2, True, "LOST", False), t(3, True, "LOST", False), t(4, True, "FAILURE", False)])
    clean = analyze_losses("n", [t(0, False, "TRACKING", True)])
    false = analyze_losses("n", [t(0, True, "LOST", True)])
    params = VttParams()
    assert P.claim_target_loss([quick], [clean], 0, params).holds
    assert not P.claim_target_loss([slow], [clean], 0, params).holds
    assert not P.claim_target_loss([quick], [false], 0, params).holds
    assert not P.claim_target_loss([quick], [clean], 2, params).holds
    assert not P.claim_target_loss([], [clean], 0, params).holds


def test_ncc_speed_claim_is_measured_with_the_bench_functions() -> None:
    c = P.claim_ncc_speed(repeats=2)
    d = c.to_dict()
    assert set(d) >= {"id", "claim", "paper", "ours", "holds"}
    assert d["details"]["ncc_full_res_ms"] > d["details"]["ncc_coarse_to_fine_ms"] > 0
    assert d["details"]["op_count_ratio"] > 10
    assert d["holds"] == (d["details"]["speedup_coarse_vs_full"] >= 10)


def test_unknown_claim_id_is_refused() -> None:
    from tracker.errors import SequenceError

    with pytest.raises(SequenceError, match="unknown claim"):
        P.run_paper(only={"no-such-claim"})


def test_claim_ids_are_unique_and_cover_the_nine_claims() -> None:
    assert len(set(P.CLAIM_IDS)) == len(P.CLAIM_IDS) >= 9


@pytest.mark.slow
def test_cli_paper_json_on_a_subset(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "web.cli", "paper", "--json", "--no-progress", "--only",
                          "stereo-range-10m,ncc-coarse-to-fine-10x,checkout-992", "--report", str(tmp_path)],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads(out.stdout)
    ids = [c["id"] for c in data["claims"]]
    assert ids == ["stereo-range-10m", "ncc-coarse-to-fine-10x", "checkout-992"]
    for c in data["claims"]:
        assert set(c) >= {"id", "claim", "paper", "ours", "holds"}
        assert isinstance(c["holds"], bool) and c["ours"]
    page = Path(data["report"]).read_text(encoding="utf-8")
    assert "stereo-range-10m" in page and "<svg" not in page.split("<table")[0]
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "")


def test_paper_report_charts_each_checkouts_ncc_beside_the_flight() -> None:
    from sequencer.evaluation.campaign_report import FLIGHT_NCC_SOL992, paper_html

    rows = [{"sequence": "sol992_driveby.yaml", "seed": s, "ncc_scores": [0.91, 0.95, 0.93]} for s in (0, 1)]
    rows.append({"sequence": "<b>odd</b>.yaml", "seed": 0, "ncc_scores": [0.8]})
    page = paper_html({"claims": [], "experiments": {"checkouts": rows}})
    assert "NCC of every VTT update, per checkout dry-run" in page
    assert "sol992_driveby.yaml (median 0.930)" in page  # both seeds pooled
    assert f"flight sol 992: {FLIGHT_NCC_SOL992[0]:.2f}" in page and "&lt;b&gt;odd&lt;/b&gt;" in page
    assert page.count("<circle") == 2 * 3 + 1  # every update is a point (the page has no other circles)


def test_paper_report_says_what_the_simulator_changed_with_the_values_in_the_code() -> None:
    from sequencer.evaluation.campaign_report import paper_html
    from sequencer.evaluation.simulator_sources import simulator_sources
    from tracker.daylight import SKYLIGHT_TO_BEAM
    from tracker.sim.render import SensorModel

    rows = simulator_sources()
    by = {r["source"]: r for r in rows}
    assert {"PMA pointing", "camera models", "auto exposure", "skylight in shadows", "clasts",
            "visual odometry", "Autonav map", "designations"} <= set(by)
    assert all(r["from"] and r["why"] for r in rows)  # every figure says where it comes from and why
    assert f"{SKYLIGHT_TO_BEAM:g}" in by["skylight in shadows"]["value"]
    assert f"{SensorModel().target_dn:g} DN" in by["auto exposure"]["value"]
    assert by["visual odometry"]["value"] == "images" and by["Autonav map"]["value"] == "stereo"
    page = paper_html({"claims": [], "experiments": {}, "simulator": rows + [{"source": "<i>x</i>"}]})
    assert "What the simulator puts between the tracker and a perfect world" in page
    assert "&lt;i&gt;x&lt;/i&gt;" in page and "<i>x</i>" not in page
