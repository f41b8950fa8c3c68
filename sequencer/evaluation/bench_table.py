"""The speed table of issue 26 for `vtt bench`: each row timed in one run next to its anchor (the floor or
the bare library call it is compared with), and the ratio between them.

Rows: the shaded stereo pairs against bare Embree first hits on the same rays (in `tracker.sim.render`'s
`benchmark_render`); coarse-to-fine NCC against a bare `cv2.matchTemplate` + `minMaxLoc`, timed
interleaved so that other load on the machine hits both alike; the click-to-range path the web pick calls
against the point-stereo search inside it; one sequence edit through parsing, validation, the timeline and
the flight rules against reading the YAML; the sol-1100 visual-odometry dry-run as a whole process against
bare Embree first hits on every primary ray its images took; and (`campaign=True`) the `vtt campaign`
command on 1 and 2 local workers, with 6 runs and with the campaign file's own count.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

DRY_RUN_SEQUENCE = "sol1100_approach.yaml"
CAMPAIGN = Path("campaigns") / "sol1100_approach_mc.yaml"
CAMPAIGN_RUNS = 6


def shipped(name: str | Path) -> Path:
    """A file of the shipped sequences (`sequencer.shipped`)."""
    from sequencer.shipped import shipped_sequences_dir

    return shipped_sequences_dir() / name


@dataclass(frozen=True)
class TableRow:
    """One row: what was timed (ms), its anchor (ms) and ratio = ms / anchor_ms, against the issue's goal."""

    what: str
    ms: float
    anchor: str
    anchor_ms: float
    ratio: float
    goal: str

    @staticmethod
    def of(what: str, ms: float, anchor: str, anchor_ms: float, goal: str) -> TableRow:
        return TableRow(what, float(ms), anchor, float(anchor_ms), float(ms) / max(float(anchor_ms), 1e-12), goal)


def interleaved_ms(fns: dict[str, Callable[[], Any]], repeats: int) -> dict[str, float]:
    """Median milliseconds of each function, calls taken in turn (one of each per round) after a warm-up,
    so that load from other processes falls on all of them alike."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(max(1, repeats)):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    return {k: float(np.median(v) * 1e3) for k, v in times.items()}


def ncc_row(image: np.ndarray, template: np.ndarray, repeats: int) -> TableRow:
    """The rover's coarse-to-fine search (the whole call a VTT update makes: uint16 image in) against
    OpenCV's full-resolution search in one line, on a float32 copy of the same image."""
    import cv2

    from tracker.ncc import ncc_coarse_to_fine

    image32 = image.astype(np.float32)
    t = interleaved_ms({
        "c2f": lambda: ncc_coarse_to_fine(image, template),
        "bare": lambda: cv2.minMaxLoc(cv2.matchTemplate(image32, template, cv2.TM_CCOEFF_NORMED)),
    }, max(repeats, 200))
    return TableRow.of("coarse-to-fine NCC, 21 px template in a 161 px subframe", t["c2f"],
                       "bare cv2.matchTemplate(TM_CCOEFF_NORMED) + minMaxLoc, float32", t["bare"], "<= 0.5")


def render_rows(r: dict[str, Any]) -> list[TableRow]:
    """The render rows from `benchmark_render`'s figures (those it measured)."""
    rows = []
    if "render_downlinked_subframe_pair_ms" in r:
        rows.append(TableRow.of("161 x 161 stereo subframe pair, error sources and ICER",
                                r["render_downlinked_subframe_pair_ms"], "bare Embree first hits, same rays",
                                r["embree_subframe_pair_ms"], "<= 4x (stretch 3x)"))
    if "render_full_frame_pair_ms" in r:
        rows.append(TableRow.of("1024 x 1024 stereo pair", r["render_full_frame_pair_ms"],
                                "bare Embree first hits, same rays", r["embree_full_frame_pair_ms"],
                                "<= 4x (stretch 3x)"))
    return rows


def click_to_range_rows(repeats: int) -> list[TableRow]:
    """The web pick's server side on the default scene's first stereo pair at its target: the range
    (`designate_pixel(advise=False)`, what the planner waits for) and the whole pick with the advice,
    each against the point-stereo search of the same pixel."""
    from ground.designate import designate_pixel
    from ground.scene_products import scene_initial_pair, target_pixel
    from tracker.stereo import point_stereo

    with tempfile.TemporaryDirectory(prefix="vtt-bench-") as tmp:
        left, right = scene_initial_pair("default", Path(tmp))
    px = target_pixel(left)
    if px is None:
        raise RuntimeError("the default scene's first image does not show its target")
    n = max(3, min(repeats, 10))
    t = interleaved_ms({
        "range": lambda: designate_pixel(left, right, px, advise=False),
        "pick": lambda: designate_pixel(left, right, px),
        "stereo": lambda: point_stereo(left.image, left.camera, right.image, right.camera, px),
    }, n)
    anchor = "tracker.stereo.point_stereo at the same pixel"
    return [TableRow.of("click to range (designate_pixel, no advice)", t["range"], anchor, t["stereo"], "-"),
            TableRow.of("click to range and target advice", t["pick"], anchor, t["stereo"], "-")]


def sequence_edit_row(repeats: int) -> TableRow:
    """One edit of the sol-1100 sequence (a drive's goal tolerance), then what the web's draft analysis
    does with it (`web.backend.analyse_sequence`): parse, validate as you type (the flight rules
    included, no scene load), and the predicted timeline."""
    import yaml

    from sequencer.dictionary import load_dictionary
    from sequencer.sequence import sequence_from_dict
    from sequencer.timeline import sequence_timeline
    from sequencer.validate import validate_sequence

    text = shipped(DRY_RUN_SEQUENCE).read_text(encoding="utf-8")
    dictionary = load_dictionary()
    doc = yaml.safe_load(text)
    drive = next(c for c in doc["commands"] if c.get("cmd", c.get("mnemonic")) == "MOB_GOTO_VTT")
    k = [0]

    def edit() -> None:
        k[0] += 1
        drive.setdefault("args", {})["goal_tolerance_m"] = 0.20 + 0.01 * (k[0] % 5)
        seq = sequence_from_dict(doc, path="<bench draft>").sequence
        assert seq is not None
        validate_sequence(seq, dictionary, check_scene=False)
        sequence_timeline(seq, dictionary)

    t = interleaved_ms({"edit": edit, "yaml": lambda: yaml.safe_load(text)}, max(5, min(repeats, 30)))
    return TableRow.of("one sequence edit: parse, validate, timeline, flight rules", t["edit"],
                       "yaml.safe_load of the same file", t["yaml"], "-")


def timed_command(cmd: list[str]) -> tuple[float, str]:
    """Run a command in this process's environment: its wall seconds and its standard output; a command
    that fails raises with the end of what it wrote on stderr (its own reason)."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True)
    wall_s = time.perf_counter() - t0
    if out.returncode != 0:
        reason = "\n".join(out.stderr.strip().splitlines()[-5:])
        raise RuntimeError(f"{' '.join(cmd[1:])} exited {out.returncode}: {reason}")
    return wall_s, out.stdout


def dry_run_row(embree_ms_per_ray: float) -> TableRow:
    """The sol-1100 approach with image visual odometry as a new process (imports included), against
    bare Embree first hits on every primary ray its images took (at the subframe pair's rate)."""
    cmd = [sys.executable, "-m", "sequencer.evaluation.stages_cli", str(shipped(DRY_RUN_SEQUENCE)), "--visodom",
           "--json"]
    wall_s, stdout = timed_command(cmd)
    wall_ms = 1e3 * wall_s
    fig = json.loads(stdout.strip().splitlines()[-1])
    if fig["status"] != "SUCCESS":
        raise RuntimeError(f"the benchmark dry-run ended {fig['status']}")
    return TableRow.of(f"sol1100_approach dry-run with image VO, whole process ({fig['vtt_updates']} VTT updates)",
                       wall_ms, f"bare Embree first hits on its {fig['rays_cast']} primary rays",
                       fig["rays_cast"] * embree_ms_per_ray, "<= 4 s")


def campaign_command_s(workers: int, runs: int | None) -> tuple[float, dict[str, Any]]:
    """`vtt campaign sol1100_approach_mc --workers W` (`--runs N` unless None: the file's own count) as a
    new process, as a planner runs it (imports, the pool's start and its end included): its wall seconds
    and its JSON summary, which must hold every run."""
    cmd = [sys.executable, "-m", "web.cli", "campaign", str(shipped(CAMPAIGN)), "--workers", str(workers),
           "--json", "--no-progress", *([] if runs is None else ["--runs", str(runs)])]
    wall_s, stdout = timed_command(cmd)
    summary = json.loads(stdout)
    if summary["runs"] != summary["requested_runs"] or summary["failed_runs"]:
        raise RuntimeError(f"the benchmark campaign ran {summary['runs']} of its {summary['requested_runs']} "
                           f"runs (failed: {summary['failed_runs']})")
    return wall_s, summary


def campaign_rows() -> list[TableRow]:
    """The `vtt campaign` command on 2 local workers against 1, each a new process (the 1-worker one runs
    serially in its own process): the issue's 6 runs, and the campaign file's own count, over which
    each process's start and warm-up spread. The ratio is the 2-worker time over the 1-worker time: 0.5
    is perfect scaling on 2 cores."""
    rows = []
    for runs in (CAMPAIGN_RUNS, None):
        (serial_s, _), (pool_s, summary) = (campaign_command_s(workers, runs) for workers in (1, 2))
        rows.append(TableRow.of(f"`vtt campaign` sol1100_approach_mc, {summary['runs']} runs, 2 workers",
                                1e3 * pool_s, "the same command on 1 worker", 1e3 * serial_s, "<= 0.56 (>= 1.8x)"))
    return rows


def table(case: Any, repeats: int, render: dict[str, Any] | None, *, dry_run: bool = True,
          campaign: bool = False) -> list[dict[str, Any]]:
    """Every row as plain dicts (`TableRow` fields)."""
    rows = render_rows(render or {})
    rows.append(ncc_row(case.image, case.template, repeats))
    rows.extend(click_to_range_rows(repeats))
    rows.append(sequence_edit_row(repeats))
    if dry_run and render and render.get("embree_subframe_pair_ms"):
        rays = 2 * render["subframe_px"] ** 2
        rows.append(dry_run_row(render["embree_subframe_pair_ms"] / rays))
    if campaign:
        rows.extend(campaign_rows())
    return [asdict(r) for r in rows]
