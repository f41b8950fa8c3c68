"""Where a rendered stereo pair's CPU time goes, stage by stage (a benchmark: it prints, it checks nothing;
docs/measurements.md quotes it).

Each stage's functions are wrapped with a CPU clock (`time.process_time`, which the other processes on a
shared machine disturb less than the wall clock); a stage's time excludes the stages nested in it, and
"glue" is the rest of the call. Every figure is the minimum over the repeats, next to the floor: bare
Embree first hits on the same rays, timed the same way.

    python tests/sim/bench_render_stages.py                      # the dry-run's downlinked subframe pair
    python tests/sim/bench_render_stages.py --full --repeats 5   # `vtt render`'s full frames, labels written
    python tests/sim/bench_render_stages.py --cprofile 25        # and cProfile's 25 costliest functions
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import tracker.sim.render as render  # noqa: E402
import tracker.sim.rig as rig_module  # noqa: E402
from tracker.sim.pds_writer import EdrSpec, default_product_id, write_product  # noqa: E402
from tracker.sim.rig import SimRig  # noqa: E402
from tracker.sim.scene import load_scene  # noqa: E402

# (stage, owner, function name): the owner is a class (patched for every instance) or a module
STAGES: tuple[tuple[str, Any, str], ...] = (
    ("ray generation (head-frame rays, cached)", render.Renderer, "_rays_window"),
    ("ray rotation (head, rover, site frames)", render, "_rotate"),
    ("Embree first hits, world", "world", "first_hits"),
    ("hit geometry (points, face normals)", render.Renderer, "_world_hits"),
    ("rover body: box test, Embree, shading", render.Renderer, "_rover_first_hits"),
    ("rover body: box test, Embree, shading", render.Renderer, "_shade_rover_body"),
    ("rover body: box test, Embree, shading", render.Renderer, "_rover_blocks_sun"),
    ("shadow rays: set-up", render.Renderer, "_sun_lit"),
    ("shadow rays: Embree occluded, world", "world", "occluded"),
    ("shading: smooth normals", "world", "smooth_normals"),
    ("shading: sun, sky light, albedo", render.Renderer, "_shade_world"),
    ("shading: sun, sky light, albedo", render.Renderer, "_diffuse"),
    ("texture lookups and pebble bumps", render.Renderer, "_log_albedo_texture"),
    ("exposure, noise, 12-bit", render.Renderer, "_expose"),
    ("truth and image record", render.Renderer, "_truth"),
    ("truth and image record", render.Renderer, "_rendered_image"),
    ("ICER-like compression", rig_module, "icer_like"),
)
LABELS = "PDS3 labels and image written"


class StageClock:
    """CPU time per stage, each exclusive of the stages called inside it."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._nested: list[float] = []

    def wrap(self, stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.process_time()
            self._nested.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.process_time() - t0
                inner = self._nested.pop()
                self.seconds[stage] += dt - inner
                if self._nested:
                    self._nested[-1] += dt
        return timed

    def install(self, world: Any) -> None:
        """Wrap every stage's function (the world's Embree mesh on its instance, so that the rover body's
        own Embree calls stay with the rover stage)."""
        for stage, owner, name in STAGES:
            target = world if owner == "world" else owner
            setattr(target, name, self.wrap(stage, getattr(target, name)))


def _write_labels(left: Any, right: Any, T: Any, out: Path) -> None:
    for r in (left, right):
        pid = default_product_id(r, r.eye, 1100, r.local_solar_time_h, 1, 0)
        write_product(out / f"{pid.lower()}.img", r, EdrSpec(T_site_rover_est=T, sol=1100,
                      local_solar_time=r.local_solar_time_h, frame_id=r.eye, product_id=pid))


def measure(scene_name: str, full: bool, repeats: int, cprofile_top: int) -> None:
    scene = load_scene(scene_name)
    renderer = render.Renderer(scene)
    shot = render.BenchShot.of(renderer)
    rig = SimRig.build(scene, 0, renderer=renderer)
    subframe = None if full else shot.subframe
    rays = shot.site_rays(full=full)
    out = Path(tempfile.mkdtemp(prefix="vtt-stages-"))

    def one(i: int) -> None:
        left, right = rig.render_pair(shot.T, shot.az_rad, shot.el_rad, subframe=subframe, image_index=i,
                                      downlink=True)
        if full:
            t0 = time.process_time()
            _write_labels(left, right, shot.T, out)
            clock.seconds[LABELS] += time.process_time() - t0

    clock = StageClock()
    one(0)  # warm-up: the head rays' cache, Embree's first calls
    floor = min(_cpu_s(lambda: shot.bare_first_hits(rays)) for _ in range(repeats))
    clock.install(renderer._world)  # noqa: SLF001  (the benchmark wraps the renderer's own mesh)
    rows: dict[str, list[float]] = defaultdict(list)
    totals = []
    for i in range(repeats):
        clock.seconds.clear()
        total = _cpu_s(lambda i=i: one(i))
        totals.append(total)
        for stage, s in clock.seconds.items():
            rows[stage].append(s)
        rows["glue (camera models, pointing, array set-up)"].append(total - sum(clock.seconds.values()))
    _print_table(scene_name, full, repeats, rows, min(totals), floor)
    if cprofile_top:
        prof = cProfile.Profile()
        prof.runcall(lambda: [one(i) for i in range(repeats)])
        pstats.Stats(prof).sort_stats("tottime").print_stats(cprofile_top)


def _cpu_s(fn: Callable[[], Any]) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def _print_table(scene_name: str, full: bool, repeats: int, rows: dict[str, list[float]], total_s: float,
                 floor_s: float) -> None:
    what = "1024 x 1024 pair with labels" if full else "161 x 161 subframe pair"
    print(f"# {scene_name}: downlinked {what}, CPU ms, minimum of {repeats} "
          f"(load average {' '.join(f'{v:.2f}' for v in _loadavg())})")
    print("| stage | ms | share |")
    print("|---|---|---|")
    for stage, values in sorted(rows.items(), key=lambda kv: -min(kv[1])):
        print(f"| {stage} | {1e3 * min(values):.2f} | {min(values) / total_s:.0%} |")
    print(f"| **whole call** | **{1e3 * total_s:.2f}** | {total_s / floor_s:.2f}x the floor |")
    print(f"| floor: bare Embree first hits, same rays | {1e3 * floor_s:.2f} | |")


def _loadavg() -> tuple[float, float, float]:
    import os

    return os.getloadavg()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="default")
    ap.add_argument("--full", action="store_true", help="full 1024 x 1024 frames and their labels")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--cprofile", type=int, default=0, metavar="N", help="print cProfile's N costliest functions")
    args = ap.parse_args()
    measure(args.scene, args.full, max(1, args.repeats), args.cprofile)


if __name__ == "__main__":
    main()
