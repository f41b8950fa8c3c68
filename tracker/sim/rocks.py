"""Simulated rocks: irregular meshes (perturbed, facet-cut icospheres) and their seeded placement.

Each rock has a flat bottom sunk below the ground under its whole footprint, so none floats on a
slope; sizes follow a power law between the scene's limits (many pebbles, few boulders).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tracker.sim.terrain import Terrain
from tracker.sim.triangle_mesh import TriangleMesh, icosphere

_SINK_M = 0.01

# The rock's exposed height over its length: partly buried, platy rocks, as both real Spirit frames in
# data/mer/ show them (lit flat tops, thin dark edges). Set against those frames with `vtt texture-stats`
# (each frame's view, sun and sol's sky, tau 1.19 and 0.82): taller rocks, 0.35-0.7 of their length, put
# 1.1-1.2 % of the ground under half its surroundings (real 0.05-0.24 %) and the band contrast at
# 0.030-0.033 at 10 px and 0.025-0.030 at 30 px (band up to 0.025); 0.2-0.45 gives 0.75-0.78 %,
# 0.024-0.028 and 0.023-0.024 (`python tests/sim/bench_rock_heights.py` prints these and a flatter
# 0.15-0.35). No publication figure was at hand (Golombek and Rapp 1997 fit heights against diameters at
# the Viking sites).
EXPOSED_HEIGHT_FRACTION = (0.2, 0.45)
# The rocks' mean albedos, drawn uniformly (`tracker.sim.provenance`: an estimate; auto exposure makes
# only their ratio to the soil's matter).
ROCK_ALBEDO_RANGE = (0.16, 0.34)


@dataclass(frozen=True, eq=False)
class Rock:
    """One rock in the site frame (+Z down).

    center_site_m : (3,) metres, above the ground point under the rock, at half its exposed height
    size_m : longest horizontal extent; height_m : its top above the ground at the centre
    yaw_rad : heading of the long axis; albedo : mean albedo of its surface
    vertices_site_m : (n, 3) mesh vertices, faces : (m, 3), site frame
    """

    center_site_m: np.ndarray
    size_m: float
    height_m: float
    yaw_rad: float
    albedo: float
    vertices_site_m: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)

    @property
    def ground_site_m(self) -> np.ndarray:
        """(3,) the ground point under the rock's centre."""
        return self.center_site_m + np.array([0.0, 0.0, 0.5 * self.height_m])

    @property
    def top_site_m(self) -> np.ndarray:
        """(3,) the top of the rock above its centre point."""
        return self.center_site_m - np.array([0.0, 0.0, 0.5 * self.height_m])

    def mesh(self) -> TriangleMesh:
        return TriangleMesh(self.vertices_site_m, self.faces)


@functools.lru_cache(maxsize=8)
def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit icosphere's (vertices, faces), read-only: built once per subdivision level, as every
    rock starts from it (building it for each rock would take about half of a scene's load time, 1000 rocks)."""
    sphere = icosphere(subdivisions)
    v = sphere.vertices.copy()
    f = sphere.faces.copy()
    v.setflags(write=False)
    f.setflags(write=False)
    return v, f


def _unit_blob(rng: np.random.Generator, subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """An irregular closed rock shape around the origin, radius about 1, faces wound outward."""
    v0, f0 = _icosphere(int(subdivisions))
    v = v0.copy()
    faces = f0.copy()
    # low-order lumps
    r = np.ones(len(v))
    for _ in range(6):
        w = rng.normal(size=3)
        w *= rng.uniform(1.0, 3.5) / np.linalg.norm(w)
        r += rng.uniform(0.03, 0.09) * np.cos(v @ w + rng.uniform(0, 2 * np.pi))
    v *= r[:, None]
    # flat facets: cut with a few random planes (real rocks break along planes)
    for _ in range(int(rng.integers(2, 6))):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = rng.uniform(0.6, 0.9)
        s = v @ n - d
        over = s > 0
        v[over] -= s[over, None] * n
    return v, faces


def make_rock(rng: np.random.Generator, terrain: Terrain, x_m: float, y_m: float, size_m: float,
              height_m: float, *, albedo: float, subdivisions: int | None = None) -> Rock:
    """Build a rock whose top stands `height_m` above the ground at (x, y), bottom sunk under it."""
    if subdivisions is None:
        subdivisions = 2 if size_m < 0.15 else 3
    v, faces = _unit_blob(rng, subdivisions)
    aspect = rng.uniform(0.6, 1.0)
    yaw = float(rng.uniform(-np.pi, np.pi))
    # horizontal size: longest extent = size_m
    ext_x = float(v[:, 0].max() - v[:, 0].min())
    ext_y = float(v[:, 1].max() - v[:, 1].min())
    v[:, 0] *= size_m / ext_x
    v[:, 1] *= aspect * size_m / ext_y
    # ground under the footprint: the bottom must lie below its deepest point (largest z)
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    rad = 0.5 * size_m
    fx = x_m + np.concatenate([[0.0], rad * np.cos(ang)])
    fy = y_m + np.concatenate([[0.0], rad * np.sin(ang)])
    gz = terrain.surface_z_m(fx, fy)
    z_ground = float(gz[0])
    depth_below = float(gz.max() - z_ground) + _SINK_M + 0.15 * height_m
    total = height_m + depth_below
    ext_z = float(v[:, 2].max() - v[:, 2].min())
    # scale z so the unflattened blob spans a little more than `total`, then cut the bottom flat
    v[:, 2] *= 1.15 * total / ext_z
    top = float(v[:, 2].min())
    v[:, 2] = np.minimum(v[:, 2], top + total)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = v @ rot.T
    v += np.array([x_m, y_m, z_ground - height_m - top])
    center = np.array([x_m, y_m, z_ground - 0.5 * height_m])
    v.setflags(write=False)
    faces.setflags(write=False)
    center.setflags(write=False)
    return Rock(center_site_m=center, size_m=float(size_m), height_m=float(height_m), yaw_rad=yaw,
                albedo=float(albedo), vertices_site_m=v, faces=faces)


@dataclass(frozen=True)
class KeepOut:
    """A disc (site x, y, radius in metres) that no rock may overlap."""

    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class Corridor:
    """A straight strip from a to b (site x, y) kept free of rocks larger than `max_size_m`."""

    a_xy_m: tuple[float, float]
    b_xy_m: tuple[float, float]
    half_width_m: float
    max_size_m: float

    def distance_m(self, x: float, y: float) -> float:
        a = np.asarray(self.a_xy_m)
        b = np.asarray(self.b_xy_m)
        d = b - a
        t = float(np.clip(np.dot([x, y] - a, d) / max(float(d @ d), 1e-12), 0.0, 1.0))
        return float(np.linalg.norm(a + t * d - [x, y]))


def sample_sizes(rng: np.random.Generator, n: int, lo_m: float, hi_m: float, exponent: float) -> np.ndarray:
    """n sizes from a truncated power law p(s) ~ s^-exponent on [lo_m, hi_m]."""
    u = rng.uniform(size=n)
    a = 1.0 - exponent
    if abs(a) < 1e-9:
        return lo_m * (hi_m / lo_m) ** u
    return (lo_m ** a + u * (hi_m ** a - lo_m ** a)) ** (1.0 / a)


@dataclass(frozen=True)
class RockScatter:
    """Where and how `place_rocks` scatters n rocks: over the rectangle region_m (x_min, x_max, y_min, y_max),
    sizes (m) drawn from `size_range_m` with `size_exponent` (sample_sizes), clear of the keep-out discs,
    the corridors (for rocks above the corridor's size limit) and the rocks already `placed`;
    `exclude_region_m` leaves a rectangle empty (used for the far field)."""

    n: int
    region_m: Sequence[float]
    size_range_m: tuple[float, float]
    size_exponent: float
    keep_out: Sequence[KeepOut] = ()
    corridors: Sequence[Corridor] = ()
    exclude_region_m: Sequence[float] | None = None
    placed: Sequence[Rock] = ()


def place_rocks(rng: np.random.Generator, terrain: Terrain, scatter: RockScatter) -> list[Rock]:
    """Scatter the rocks `scatter` says over the terrain, largest first; none overlaps another."""
    n, size_range_m, keep_out, corridors = scatter.n, scatter.size_range_m, scatter.keep_out, scatter.corridors
    exclude_region_m = scatter.exclude_region_m
    sizes = np.sort(sample_sizes(rng, n, size_range_m[0], size_range_m[1], scatter.size_exponent))[::-1]
    x0, x1, y0, y1 = scatter.region_m
    rocks: list[Rock] = []
    discs: list[tuple[float, float, float]] = [(r.center_site_m[0], r.center_site_m[1], 0.5 * r.size_m)
                                               for r in scatter.placed]
    for size in sizes:
        for _attempt in range(30):
            x = float(rng.uniform(x0, x1))
            y = float(rng.uniform(y0, y1))
            rad = 0.5 * float(size)
            if exclude_region_m is not None:
                ex0, ex1, ey0, ey1 = exclude_region_m
                if ex0 - rad < x < ex1 + rad and ey0 - rad < y < ey1 + rad:
                    continue
            if any(np.hypot(x - k.x_m, y - k.y_m) < k.radius_m + rad for k in keep_out):
                continue
            if any(size > c.max_size_m and c.distance_m(x, y) < c.half_width_m + rad for c in corridors):
                continue
            if any(np.hypot(x - dx, y - dy) < dr + rad + 0.02 for dx, dy, dr in discs):
                continue
            height = float(size) * float(rng.uniform(*EXPOSED_HEIGHT_FRACTION))
            albedo = float(rng.uniform(*ROCK_ALBEDO_RANGE))
            rocks.append(make_rock(rng, terrain, x, y, float(size), height, albedo=albedo))
            discs.append((x, y, rad))
            break
    return rocks
