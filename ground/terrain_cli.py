"""`vtt terrain`: a Navcam stereo pair of products -> XYZ RDR (MER's; MSL's XYZ and range RDRs for a Curiosity
pair) + textured mesh, and its benchmark.

`vtt terrain --left L --right R --out DIR` builds the terrain; `--bench` also times OpenCV's StereoSGBM
alone on the same rectified pair in the same run and reports both side by side with the memory peak.
`vtt terrain --batch DIR --out OUT [--workers K | --scheduler ADDRESS] [--resume]` does every pair of a
folder (ground/terrain_batch.py); exit 1 when a pair failed or the cluster went away, 0 when all are done.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from tracker.errors import ProductError
from tracker.support.cli_output import emit, json_option
from tracker.support.output_paths import check_output_folder
from tracker.support.process_memory import peak_rss_mb

#: how many files not paired the table shows (the JSON and OUT/terrain_batch.json list them all)
UNPAIRED_SHOWN = 20


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "terrain", parents=[json_option()], help="dense stereo of a Navcam pair -> XYZ RDR (MSL: XYZ and range RDRs) and a textured mesh (site frame)",
        description="Dense stereo through the flight camera models of a left/right Navcam pair (EDRs with "
                    "CAHVOR or linearised RDRs with CAHV): an XYZ RDR registered to the left image (site "
                    "frame, (0, 0, 0) where missing; for a Curiosity pair MSL's XYZ and range RDRs, each an .IMG "
                    "and its .LBL) and a binary glTF mesh textured with the left image.")
    p.add_argument("--left", type=Path, help="left Navcam product (PDS3)")
    p.add_argument("--right", type=Path, help="right Navcam product of the same observation")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the XYZ RDR and the mesh")
    p.add_argument("--mesh-step-px", type=int, default=2, metavar="N", help="one mesh vertex every N pixels (2)")
    p.add_argument("--bench", action="store_true",
                   help="also time StereoSGBM alone on the same pair and report the ratio and memory peak")
    batch = p.add_argument_group("a whole downlink (instead of --left/--right)")
    batch.add_argument("--batch", type=Path, metavar="DIR",
                       help="every stereo pair found in DIR (MER PDS3, M2020 raw images; its subfolders too): "
                            "each pair's XYZ RDR and mesh in --out, a journal row per finished pair "
                            "(OUT/terrain_batch.jsonl), the files not paired listed with why")
    where = batch.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="K",
                       help="local worker processes (2; 1 runs in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="Dask scheduler (tcp://host:port or a scheduler file) instead of the local pool; "
                            "DIR and --out must be the same paths on its workers")
    batch.add_argument("--resume", action="store_true", help="skip the pairs the journal in --out has done")
    batch.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_run)


def run_terrain(left_path: Path, right_path: Path, out_dir: Path, *, mesh_step_px: int = 2,
                show_progress: bool = True) -> dict[str, Any]:
    """Read, rectify, match, triangulate, mesh and write; the JSON of `vtt terrain`."""
    from tqdm import tqdm

    from ground.products import read_product
    from ground.terrain import build_terrain

    if mesh_step_px < 1 or mesh_step_px > 64:
        raise ProductError(f"--mesh-step-px {mesh_step_px} is not allowed; allowed 1..64")
    check_output_folder(out_dir, error=ProductError)  # before the products are read and matched
    stages = ("read", "rectify", "match", "triangulate", "write")
    bar = tqdm(total=len(stages), desc="terrain", unit="stage", file=sys.stderr, disable=not show_progress or None,
               leave=False)

    def progress(stage: str, _done: int, _total: int) -> None:
        bar.set_postfix_str(stage)
        bar.update(1)

    t0 = time.perf_counter()
    try:
        left = read_product(left_path)
        right = read_product(right_path)
        progress("read", 1, 1)
        out = build_terrain(left, right, out_dir, mesh_step_px=mesh_step_px, progress=progress)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    return {"xyz": str(out.xyz_path), "range": None if out.range_path is None else str(out.range_path),
            "mesh": str(out.mesh_path), "frame": out.frame,
            "valid_fraction": out.valid_fraction, "vertices": out.vertices, "faces": out.faces, "wall_s": wall,
            "rover": out.rover}


def bench_sgbm_alone(left_path: Path, right_path: Path) -> float:
    """Seconds of OpenCV's StereoSGBM alone on the pair's rectified 8-bit images (same settings and
    padding as the pipeline; rectification done before the clock starts)."""
    import cv2

    from ground.products import read_product
    from tracker.dense_stereo import (
        DenseStereoParams,
        common_linear_pair,
        match_rectified,
        pixel_map,
        to_matching_scale,
    )

    left, right = read_product(left_path), read_product(right_path)
    rl, rr = common_linear_pair(left.camera, right.camera)
    rect = []
    for prod, dst in ((left, rl), (right, rr)):
        mx, my = pixel_map(prod.camera, dst)
        rect.append(cv2.remap(to_matching_scale(prod.image), mx, my, cv2.INTER_LINEAR))
    t0 = time.perf_counter()
    match_rectified(rect[0], rect[1], DenseStereoParams())
    return time.perf_counter() - t0


def _check_arguments(args: argparse.Namespace) -> None:
    if args.batch is not None:
        given = [f"--{k}" for k in ("left", "right", "bench") if getattr(args, k)]
        if given:
            raise ProductError(f"--batch makes every pair of its folder: {', '.join(given)} not allowed with it")
        return
    missing = [f"--{k}" for k in ("left", "right") if getattr(args, k) is None]
    if missing:
        raise ProductError(f"{' and '.join(missing)} missing; allowed: --left L --right R, or --batch DIR")
    extra = [f"--{k}" for k in ("workers", "scheduler", "resume") if getattr(args, k) not in (None, False)]
    if extra:
        raise ProductError(f"{', '.join(extra)} only with --batch DIR")


def _run_batch(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ground.terrain_batch import BatchOptions, run_batch

    opts = BatchOptions(folder=args.batch, out=args.out, workers=2 if args.workers is None else args.workers,
                        scheduler=args.scheduler,
                        resume=args.resume, mesh_step_px=args.mesh_step_px)
    bar = tqdm(total=0, desc="terrain --batch", unit="pair", file=sys.stderr, leave=False,
               disable=True if args.json or args.no_progress else None)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        result = run_batch(opts, progress=progress)
    finally:
        bar.close()
    data = result.to_dict()
    rows: list[tuple[str, Any]] = [(k, data[k]) for k in ("message", "mode", "files", "pairs_found", "done",
                                                           "resumed", "made", "wall_s", "pairs_per_minute",
                                                           "journal", "stopped")]
    rows += [(f"failed {f['pair']}", f["reason"]) for f in data["failed"]]
    rows += [(f"not paired {u['file']}", u["reason"]) for u in data["unpaired"][:UNPAIRED_SHOWN]]
    if len(data["unpaired"]) > UNPAIRED_SHOWN:
        rows.append(("not paired", f"... {len(data['unpaired']) - UNPAIRED_SHOWN} more in {data['summary']}"))
    emit(data, args.json, rows=rows, header=["field", "value"])
    return 1 if result.failed or result.stopped else 0


def _run(args: argparse.Namespace) -> int:
    _check_arguments(args)
    check_output_folder(args.out, error=ProductError)  # a bad folder must not waste the stereo run
    if args.batch is not None:
        return _run_batch(args)
    if args.bench:
        # SGBM alone first, then the whole run: both in this process, on the same pair, back to back.
        # The memory peak is the process's (VmHWM), not tracemalloc's: tracing every allocation
        # slowed the run several times over and would spoil the side-by-side timing.
        sgbm_s = bench_sgbm_alone(args.left, args.right)
        data = run_terrain(args.left, args.right, args.out, mesh_step_px=args.mesh_step_px,
                           show_progress=not args.json)
        data["bench"] = {"sgbm_alone_s": sgbm_s, "product_to_mesh_s": data["wall_s"],
                         "ratio": data["wall_s"] / max(sgbm_s, 1e-9), "process_peak_rss_mb": peak_rss_mb()}
    else:
        data = run_terrain(args.left, args.right, args.out, mesh_step_px=args.mesh_step_px,
                           show_progress=not args.json)
    rows = [(k, data[k]) for k in ("xyz", "range", "mesh", "frame", "valid_fraction", "vertices", "faces", "wall_s",
                                   "rover") if k != "range" or data[k] is not None]
    if "bench" in data:
        rows += [(f"bench {k}", v) for k, v in data["bench"].items()]
    emit(data, args.json, rows=rows, header=["field", "value"])
    return 0
