"""The keep-out check at the limits (a benchmark: it prints, it checks nothing): MAX_ZONES polygons of
MAX_ZONE_VERTICES vertices each, shaped as a C around the path so that no bounding box lets a zone be
skipped and no violation ends the search early (and as a zigzag hugging the whole path just beyond
the footprint, which no screen can drop), against the issue-29 probe's 20 straight drives of
50 m (1 km: five times Opportunity's longest sol). Prints the FR-KEEPOUT time (median of 7 runs) and,
for scale, the probe's own 5000-vertex polygon, which validation refuses by name.

    python tests/sequencer/bench_keepout.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from sequencer.budget import MAX_ZONE_VERTICES, MAX_ZONES, KeepOutZone  # noqa: E402
from sequencer.dictionary import load_dictionary  # noqa: E402
from sequencer.flight_rules import check_flight_rules  # noqa: E402
from sequencer.sequence import sequence_from_dict  # noqa: E402
from sequencer.timeline import plan_timeline  # noqa: E402


def c_shape(n: int, offset_m: float) -> KeepOutZone:
    """A C of n vertices around the x axis from -10 to 1010 m, its bars 5 m (+offset) from it."""
    y = 5.0 + offset_m
    corners = [(-10.0, -y - 0.5), (1010.0, -y - 0.5), (1010.0, -y), (-9.5, -y), (-9.5, y), (1010.0, y),
               (1010.0, y + 0.5), (-10.0, y + 0.5)]
    per = [n // len(corners) + (1 if k < n % len(corners) else 0) for k in range(len(corners))]
    pts: list[tuple[float, float]] = []
    for k, (a, b) in enumerate(zip(corners, corners[1:] + corners[:1], strict=True)):
        for t in np.arange(per[k]) / per[k]:
            pts.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return KeepOutZone(name=f"c{offset_m:g}", vertices_site_m=tuple(pts))


def hugging(n: int, k: int) -> KeepOutZone:
    """A zigzag of n vertices along the whole path, 1.2-1.6 m from it (just beyond the footprint): no
    screen can drop its edges, the worst case for the point-by-point stage."""
    x = np.linspace(0.0, 1000.0, n // 2)
    y = 1.2 + 0.4 * (np.arange(n // 2) % 2) + 0.01 * k
    upper = list(zip(x, y, strict=True))
    return KeepOutZone(name=f"h{k}", vertices_site_m=tuple(upper + [(1000.0, 30.0 + k), (0.0, 30.0 + k)]))


def main() -> int:
    dictionary = load_dictionary()
    doc = {"format_version": 1, "name": "long", "sol": 1, "scene": "default",
           "commands": [{"cmd": "MOB_DRIVE_STRAIGHT", "args": {"distance_m": 50.0}} for _ in range(20)]}
    seq = sequence_from_dict(doc, path="long.yaml").sequence
    assert seq is not None
    for label, zones in (
            (f"{MAX_ZONES} zones x {MAX_ZONE_VERTICES} vertices (the limits)",
             [c_shape(MAX_ZONE_VERTICES, 0.1 * k) for k in range(MAX_ZONES)]),
            (f"{MAX_ZONES} zones x {MAX_ZONE_VERTICES} vertices hugging the path",
             [hugging(MAX_ZONE_VERTICES - 2, k) for k in range(MAX_ZONES)]),
            ("1 zone x 5000 vertices (the probe's, refused)", [c_shape(5000, 0.0)])):
        tl = plan_timeline("long", [seq], dictionary, keep_out=zones)
        times = []
        for _ in range(7):
            t0 = time.perf_counter()
            found = [v for v in check_flight_rules(tl, [seq], check_scene=False) if v.rule == "FR-KEEPOUT"]
            times.append(time.perf_counter() - t0)
        path_points = sum(len(a.prediction.path_xy_m) for a in tl.activities if a.prediction is not None)
        print(f"{label}: FR-KEEPOUT over {path_points} predicted path points, {len(found)} findings: "
              f"median {1e3 * statistics.median(times):.0f} ms, max {1e3 * max(times):.0f} ms "
              "(all flight rules, scene checks off)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
