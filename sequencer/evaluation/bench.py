"""`vtt bench`: time the tracker core (NCC searches, point stereo, the VTT update, the simulator's renders)
on the paper's sizes, next to the figures the paper reports for the 20 MHz RAD6000.

Medians over `--repeats` runs in one process, on a 21 x 21 template in a 161 x 161 textured subframe.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sequencer.evaluation.bench_table import interleaved_ms
from sequencer.evaluation.vtt_bench import benchmark_update
from tracker.support.cli_output import emit, json_option

SUBFRAME_PX = 161
TEMPLATE_PX = 21
SEED = 20070301
# Paper, Table 1 and sections 2.9 / 3.3 (seconds on the MER 20 MHz RAD6000).
PAPER_NCC_FULL_RES_S = 45.0
PAPER_NCC_COARSE_TO_FINE_S = 4.0
PAPER_POINT_STEREO_S = (1.0, 2.0)
PAPER_VTT_UPDATE_S = (30.0, 60.0)


@dataclass(frozen=True)
class BenchCase:
    """The synthetic inputs: uint16 12-bit subframes and the camera models of the stereo pair."""

    image: np.ndarray
    template: np.ndarray
    template_xy: tuple[float, float]
    left_image: np.ndarray
    right_image: np.ndarray
    left_cam: Any
    right_cam: Any
    left_xy: tuple[float, float]
    plane_distance_m: float


def make_case(seed: int = SEED) -> BenchCase:
    """A textured 161 x 161 subframe with a 21 x 21 template cut from a subpixel position, and a 161 x 161
    CAHVOR stereo pair of a textured plane 6 m away (disparity about 41 px)."""
    from tracker.sim.synthetic import (
        SmoothNoiseTexture,
        render_plane,
        stereo_cameras,
        textured_image,
        to_12bit,
    )

    tex = SmoothNoiseTexture(seed)
    image = to_12bit(textured_image((SUBFRAME_PX, SUBFRAME_PX), texture=tex))
    a, b = 57.3, 71.6  # template upper-left in the image
    template = textured_image((TEMPLATE_PX, TEMPLATE_PX), texture=tex, offset_xy=(a, b)).astype(np.float32)
    half = 0.5 * (TEMPLATE_PX - 1)
    left, right = stereo_cameras(kind="CAHVOR")
    x0 = y0 = 0.5 * (left.width_px - SUBFRAME_PX)
    left_s = left.subframe(x0, y0, SUBFRAME_PX, SUBFRAME_PX)
    right_s = right.subframe(x0 - 40, y0, SUBFRAME_PX, SUBFRAME_PX)
    distance_m = 6.0
    cell_m = 1.5 * distance_m / left.hs
    li = to_12bit(render_plane(left_s, distance_m=distance_m, texture=tex, cell_m=cell_m))
    ri = to_12bit(render_plane(right_s, distance_m=distance_m, texture=tex, cell_m=cell_m))
    c = 0.5 * (SUBFRAME_PX - 1)
    return BenchCase(image, template, (a + half, b + half), li, ri, left_s, right_s, (c, c), distance_m)


def median_ms(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time of `fn()` in milliseconds over `repeats` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def _search_timings(case: BenchCase, repeats: int) -> dict[str, Any]:
    """Median times of the direct, coarse-to-fine and OpenCV searches and of the point stereo, with ratios."""
    import cv2

    from tracker.ncc import ncc_coarse_to_fine, ncc_full_res, ncc_opencv
    from tracker.stereo import point_stereo

    full_repeats = max(1, min(repeats, 10))  # the direct search is ~100x slower: fewer runs suffice
    out: dict[str, Any] = {}
    out["ncc_full_res_ms"] = median_ms(lambda: ncc_full_res(case.image, case.template), full_repeats)
    # What a user gets from OpenCV in one line: the bare call on the float32 image, no checks, no subpixel.
    # The three are timed in turn, so that other load on the machine falls on each alike.
    image32 = case.image.astype(np.float32)
    ncc = interleaved_ms({
        "ncc_coarse_to_fine_ms": lambda: ncc_coarse_to_fine(case.image, case.template),
        "opencv_full_res_ms": lambda: ncc_opencv(case.image, case.template),
        "opencv_bare_match_template_ms": lambda: cv2.minMaxLoc(
            cv2.matchTemplate(image32, case.template, cv2.TM_CCOEFF_NORMED)),
    }, repeats)
    out.update(ncc)
    out["point_stereo_ms"] = median_ms(
        lambda: point_stereo(case.left_image, case.left_cam, case.right_image, case.right_cam, case.left_xy),
        repeats)
    out["speedup_coarse_vs_full"] = out["ncc_full_res_ms"] / out["ncc_coarse_to_fine_ms"]
    out["ratio_coarse_vs_opencv"] = out["ncc_coarse_to_fine_ms"] / out["opencv_full_res_ms"]
    out["ratio_coarse_vs_bare_opencv"] = out["ncc_coarse_to_fine_ms"] / out["opencv_bare_match_template_ms"]
    return out


def _search_accuracy(case: BenchCase) -> dict[str, float]:
    """Sanity of what was timed: where each search put the template centre (truth = template_xy), and
    the stereo range against the plane's true range."""
    from tracker.ncc import ncc_coarse_to_fine, ncc_full_res
    from tracker.stereo import point_stereo

    out: dict[str, float] = {}
    full = ncc_full_res(case.image, case.template)
    c2f = ncc_coarse_to_fine(case.image, case.template)
    stereo = point_stereo(case.left_image, case.left_cam, case.right_image, case.right_cam, case.left_xy)
    out["ncc_full_res_error_px"] = float(np.hypot(full.x_px - case.template_xy[0], full.y_px - case.template_xy[1]))
    out["ncc_coarse_to_fine_error_px"] = float(np.hypot(c2f.x_px - case.template_xy[0],
                                                        c2f.y_px - case.template_xy[1]))
    out["point_stereo_range_m"] = stereo.range_m
    ray = case.left_cam.unproject(np.asarray(case.left_xy))
    out["point_stereo_true_range_m"] = float((case.plane_distance_m - case.left_cam.C[0]) / ray[0])
    return out


def _paper_figures() -> dict[str, Any]:
    """The paper's flight timings beside which the measured ones are read."""
    return {"paper_ncc_full_res_s": PAPER_NCC_FULL_RES_S,
            "paper_ncc_coarse_to_fine_s": PAPER_NCC_COARSE_TO_FINE_S,
            "paper_speedup_coarse_vs_full": PAPER_NCC_FULL_RES_S / PAPER_NCC_COARSE_TO_FINE_S,
            "paper_point_stereo_s": list(PAPER_POINT_STEREO_S),
            "paper_vtt_update_s": list(PAPER_VTT_UPDATE_S),
            "paper_processor": "20 MHz RAD6000 (MER)"}


def benchmark_render(**kwargs: Any) -> dict[str, Any]:
    """`tracker.sim.render.benchmark_render`, imported when the bench renders: the renderer pulls in
    trimesh and scipy, which every other `vtt` command's start-up then does without."""
    from tracker.sim.render import benchmark_render as timed_renders

    return dict(timed_renders(**kwargs))


def run_bench(repeats: int = 20, *, render: bool = True, dry_run: bool = True, campaign: bool = False,
              issue_table: bool = True) -> dict[str, Any]:
    """All timings and ratios as one JSON-ready dict (keys end in _ms for milliseconds); `table` holds
    issue 26's rows, each with its anchor and ratio (`sequencer.evaluation.bench_table`)."""
    import cv2

    case = make_case()
    out: dict[str, Any] = {
        "repeats": int(repeats),
        "subframe_px": SUBFRAME_PX,
        "template_px": TEMPLATE_PX,
        "opencv_version": cv2.__version__,
        "opencv_threads": int(cv2.getNumThreads()),
        "numpy_version": np.__version__,
    }
    out.update(_search_timings(case, repeats))
    out.update(_search_accuracy(case))
    out["vtt_update_ms"] = float(np.median([float(benchmark_update()) for _ in range(max(1, min(repeats, 5)))]))
    rendered: dict[str, Any] = {}
    if render:
        from tracker.sim.rig import SimRig

        rendered = dict(benchmark_render(downlink_rig=lambda r: SimRig.build(r.scene, 0, renderer=r)))
        for k, v in rendered.items():
            out[str(k)] = v
    if issue_table:
        from sequencer.evaluation.bench_table import table

        out["table"] = table(case, repeats, rendered, dry_run=dry_run, campaign=campaign)
    out.update(_paper_figures())
    return out


def table_rows(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """Rows (name, ms, ratio vs the direct full-resolution NCC, paper figure) for people."""
    base = r["ncc_full_res_ms"]

    def ms(v: Any) -> str:
        return "-" if v is None else f"{float(v):.3f}"

    def ratio(v: Any) -> str:
        return "-" if v is None else f"{base / float(v):.1f}x faster"

    rows = [
        ("NCC full res. (direct eq. 7)", ms(base), "baseline", "45 s"),
        ("NCC 2x2 coarse-to-fine", ms(r["ncc_coarse_to_fine_ms"]), ratio(r["ncc_coarse_to_fine_ms"]), "4 s (10x)"),
        ("OpenCV matchTemplate full res.", ms(r["opencv_full_res_ms"]), ratio(r["opencv_full_res_ms"]), "-"),
        ("bare cv2.matchTemplate + minMaxLoc", ms(r["opencv_bare_match_template_ms"]),
         ratio(r["opencv_bare_match_template_ms"]), "-"),
        ("point stereo (80 px, +/-2 px)", ms(r["point_stereo_ms"]), "-", "1-2 s"),
        ("VTT update (no image capture)", ms(r.get("vtt_update_ms")), "-", "30-60 s incl. capture"),
    ]
    for key, floor in (("render_subframe_pair_ms", "embree_subframe_pair_ms"),
                       ("render_downlinked_subframe_pair_ms", "embree_subframe_pair_ms"),
                       ("render_full_frame_pair_ms", "embree_full_frame_pair_ms")):
        if key in r:
            name = key[len('render_'):-len('_ms')].replace('_', ' ')
            over = f"{r[key] / r[floor]:.1f}x bare Embree" if r.get(floor) else "-"
            rows.append((f"sim {name} render", ms(r[key]), over, "-"))
    for key in ("embree_subframe_pair_ms", "embree_full_frame_pair_ms"):
        if key in r:
            rows.append((f"bare Embree first hits, {key[len('embree_'):-len('_ms')].replace('_', ' ')}",
                         ms(r[key]), "-", "-"))
    rows.append(("coarse-to-fine / OpenCV full res.", f"{r['ratio_coarse_vs_opencv']:.2f}", "-", "-"))
    rows.append(("coarse-to-fine / bare matchTemplate", f"{r['ratio_coarse_vs_bare_opencv']:.2f}", "-", "-"))
    return rows


def _handler(args: argparse.Namespace) -> int:
    from tracker.errors import TrackingError

    if args.repeats < 1:
        raise TrackingError(f"--repeats must be >= 1, got {args.repeats}")
    result = run_bench(args.repeats, render=not args.no_render, dry_run=not args.no_dry_run,
                       campaign=args.campaign, issue_table=not args.no_table)
    if args.json:
        emit(result, True)
    else:
        rows = table_rows(result)
        header = ("what", "ms (median)", "vs direct full res.", "paper (20 MHz RAD6000)")
        emit(result, False, rows=rows, header=header)
        issue = [(r["what"], f"{r['ms']:.3f}", r["anchor"], f"{r['anchor_ms']:.3f}", f"{r['ratio']:.2f}", r["goal"])
                 for r in result.get("table", [])]
        emit(result, False, rows=issue, header=("what", "ms", "anchor", "anchor ms", "ratio", "goal"))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", parents=[json_option()], help="time NCC, point stereo and the VTT update against the paper's figures",
        description="Median timings over many runs in one process: a 21 x 21 template in a 161 x 161 "
                    "textured subframe (fixed seed), point stereo on a synthetic CAHVOR pair.")
    p.add_argument("--repeats", type=int, default=50, help="runs per timing (the direct search uses at most 10)")
    p.add_argument("--no-render", action="store_true", help="skip the simulator's render timings")
    p.add_argument("--no-dry-run", action="store_true", help="skip the whole-process dry-run row (about 10 s)")
    p.add_argument("--no-table", action="store_true", help="skip issue 26's table of rows against their anchors")
    p.add_argument("--campaign", action="store_true",
                   help="add the campaign rows: `vtt campaign` on 1 and then 2 local workers, 6 runs and the "
                        "campaign file's 20 (about 2 minutes)")
    p.set_defaults(func=_handler)
