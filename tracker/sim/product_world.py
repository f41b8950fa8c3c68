"""A simulator world built from downlinked products: the XYZ map's surface with the left image as albedo.

`pixel_grid_mesh` triangulates an XYZ map over its pixel grid (shared with the ground tool's mesh
writer). `product_scene` turns an XYZ map + left image into a `Scene` the renderer and rover use as any
other: a heightfield of the reconstructed surface, holes and the far field filled by a fitted ground
plane marked unknown, the image's DN as baked-in lighting (`BakedTexture`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import SceneError
from tracker.frames import Pose
from tracker.sim.rocks import Rock
from tracker.sim.rover_body import RoverBody
from tracker.sim.scene import (
    OBJECT_TARGET,
    OBJECT_TERRAIN,
    RockPopulation,
    Scene,
    SlipParams,
    Soil,
    Sun,
    Target,
)
from tracker.sim.terrain import Terrain, TerrainSpec
from tracker.sim.triangle_mesh import TriangleMesh


@dataclass(frozen=True, eq=False)
class PixelGridMesh:
    """A triangle mesh over the pixel grid of an XYZ map.

    vertices_m : (n, 3) float64 metres, in the map's frame
    faces : (m, 3) int64, wound so normals face the camera that took the map
    pixel_xy : (n, 2) float64, each vertex's (x, y) pixel in the registered (left) image
    """

    vertices_m: np.ndarray
    faces: np.ndarray
    pixel_xy: np.ndarray

    def uv(self, width_px: int, height_px: int) -> np.ndarray:
        """(n, 2) texture coordinates into the registered image (u right, v up, 0..1 over the pixel edges)."""
        return np.stack([(self.pixel_xy[:, 0] + 0.5) / width_px, 1.0 - (self.pixel_xy[:, 1] + 0.5) / height_px],
                        axis=1)


def pixel_grid_mesh(xyz_m: np.ndarray, valid: np.ndarray, origin_m: np.ndarray, *, step_px: int = 2,
                    max_jump_fraction: float = 0.1) -> PixelGridMesh:
    """Triangulate an XYZ map: every `step_px`-th pixel a vertex, two triangles per grid cell whose four
    corners are valid and whose ranges from `origin_m` (the camera centre, same frame) agree within
    `max_jump_fraction` of the nearest (no skin stretched across a depth edge).

    xyz_m : (h, w, 3) metres, any frame; valid : (h, w) bool; origin_m : (3,) the map's camera centre
    """
    if xyz_m.ndim != 3 or xyz_m.shape[2] != 3 or valid.shape != xyz_m.shape[:2]:
        raise ValueError(f"xyz_m must be (h, w, 3) with valid (h, w); got {xyz_m.shape} and {valid.shape}")
    if step_px < 1:
        raise ValueError(f"step_px must be >= 1, got {step_px}")
    sub = np.asarray(xyz_m[::step_px, ::step_px], dtype=np.float64)
    ok = np.asarray(valid[::step_px, ::step_px], dtype=bool)
    gh, gw = ok.shape
    rng = np.linalg.norm(sub - np.asarray(origin_m, dtype=np.float64), axis=-1)
    rng = np.where(ok, rng, np.nan)
    corners = np.stack([rng[:-1, :-1], rng[:-1, 1:], rng[1:, :-1], rng[1:, 1:]], axis=0)
    with np.errstate(invalid="ignore"):
        lo = np.min(corners, axis=0)
        hi = np.max(corners, axis=0)
        cell_ok = np.all(np.isfinite(corners), axis=0) & (hi - lo <= max_jump_fraction * lo)
    index = np.full((gh, gw), -1, dtype=np.int64)
    used = np.zeros((gh, gw), dtype=bool)
    ci, cj = np.nonzero(cell_ok)
    for di, dj in ((0, 0), (0, 1), (1, 0), (1, 1)):
        used[ci + di, cj + dj] = True
    index[used] = np.arange(int(np.count_nonzero(used)))
    v00, v01 = index[ci, cj], index[ci, cj + 1]
    v10, v11 = index[ci + 1, cj], index[ci + 1, cj + 1]
    # image rows go down, columns right: (00, 10, 11) and (00, 11, 01) face the camera
    faces = np.concatenate([np.stack([v00, v10, v11], axis=1), np.stack([v00, v11, v01], axis=1)])
    gy, gx = np.nonzero(used)
    pixel_xy = np.stack([gx * step_px, gy * step_px], axis=1).astype(np.float64)
    return PixelGridMesh(vertices_m=sub[used], faces=faces.astype(np.int64), pixel_xy=pixel_xy)


# ----- the world: a heightfield of the products, the left image as baked-in albedo -----------------
#: fine heightfield cell: about 4 Navcam pixels at 10 m (0.82 mrad), so a 12 cm rock keeps a few cells
FINE_CELL_M = 0.05
COARSE_FACTOR = 8
#: side of the square world around the rover (the far field beyond the products is the fitted plane)
WORLD_SIZE_M = 80.0
#: points farther than this (horizontally from the rover) are too sparse for a 5 cm heightfield
KNOWN_RANGE_M = 25.0
#: holes narrower than about twice this are filled from their neighbours (gaps between image rows on
#: far, grazing ground); wider ones take the fitted plane and stay unknown
FILL_RADIUS_CELLS = (1, 2, 4)
#: a surface point takes the left image's texture when the XYZ map's range at its pixel agrees within
#: this fraction (else the left camera did not see it: occluded)
SEEN_RANGE_FRACTION = 0.05
LIGHTING_NOTE = ("world built from products: the lighting of the left image is baked into the terrain's "
                 "texture (its shadows and sun are the image's); only the rover's own shadow is cast from the "
                 "sun at the planned time")


def fit_ground_plane(p_site_m: np.ndarray) -> np.ndarray:
    """(a, b, c) of z = a x + b y + c fitted to points (n, 3), site frame, trimming outliers (rocks) twice."""
    keep = np.ones(len(p_site_m), dtype=bool)
    coef = np.zeros(3)
    M = np.column_stack([p_site_m[:, 0], p_site_m[:, 1], np.ones(len(p_site_m))])
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(M[keep], p_site_m[keep, 2], rcond=None)
        r = p_site_m[:, 2] - M @ coef
        mad = float(np.median(np.abs(r[keep]))) + 1e-6
        keep = np.abs(r) < 3.0 * 1.4826 * mad
    return coef


@dataclass(frozen=True, eq=False)
class BakedTexture:
    """The left image as the world's radiance: a surface point seen by the left camera shows that image.

    image_radiance : (h, w) float32, the image scaled so its median ground pixel has the radiance of level
        soil under the image's own sun and sky (the renderer's direct and diffuse light), so exposure works
        as elsewhere
    camera_site : the left camera model in the site frame (its pixels = the image's)
    range_m : (h, w) float32 the XYZ map's range from the left camera (NaN where missing), for visibility
    """

    image_radiance: np.ndarray
    camera_site: CameraModel
    range_m: np.ndarray

    def sample(self, p_site_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(radiance (n,) float32, seen (n,) bool) at site points: bilinear in the image where seen."""
        import cv2

        cam = self.camera_site
        n = len(p_site_m)
        out = np.zeros(n, np.float32)
        xy, _ = cam.project(p_site_m, allow_behind=True)
        ok = np.all(np.isfinite(xy), axis=1) & cam.contains(np.nan_to_num(xy, nan=-10.0), margin_px=1.0)
        if not np.any(ok):
            return out, ok
        idx = np.flatnonzero(ok)
        rng_map = _remap_points(self.range_m, xy[idx], cv2.INTER_NEAREST)
        dist = np.linalg.norm(p_site_m[idx] - cam.C, axis=1)
        seen = np.isfinite(rng_map) & (np.abs(rng_map - dist) <= SEEN_RANGE_FRACTION * dist)
        vals = _remap_points(self.image_radiance, xy[idx], cv2.INTER_LINEAR)
        ok[idx[~seen]] = False
        out[idx[seen]] = vals[seen]
        return out, ok


def _remap_points(image: np.ndarray, xy: np.ndarray, interpolation: int) -> np.ndarray:
    """(n,) values of `image` at pixels (n, 2), through cv2.remap (its maps must stay under 32767 columns)."""
    import cv2

    n = len(xy)
    cols = 1024
    rows = -(-n // cols)
    mx = np.full(rows * cols, -1.0, np.float32)
    my = np.full(rows * cols, -1.0, np.float32)
    mx[:n], my[:n] = xy[:, 0], xy[:, 1]
    out = cv2.remap(image, mx.reshape(rows, cols), my.reshape(rows, cols), interpolation)
    return out.reshape(-1)[:n]


def heightfield_from_points(p_site_m: np.ndarray, origin_xy_m: tuple[float, float], n: int, cell_m: float,
                            plane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z (n, n) metres +Z down, known (n, n) bool) on the grid x = x0 + i cell, y = y0 + j cell: the mean
    point height at each node, small holes filled from neighbours, the rest from the plane (unknown)."""
    import cv2

    i = np.rint((p_site_m[:, 0] - origin_xy_m[0]) / cell_m).astype(np.int64)
    j = np.rint((p_site_m[:, 1] - origin_xy_m[1]) / cell_m).astype(np.int64)
    inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
    flat = i[inside] * n + j[inside]
    zsum = np.bincount(flat, weights=p_site_m[inside, 2], minlength=n * n).reshape(n, n).astype(np.float32)
    count = np.bincount(flat, minlength=n * n).reshape(n, n).astype(np.float32)
    known = count > 0
    z = np.where(known, zsum / np.maximum(count, 1.0), 0.0).astype(np.float32)
    for r in FILL_RADIUS_CELLS:
        k = 2 * r + 1
        s = cv2.boxFilter(np.where(known, z, 0.0).astype(np.float32), -1, (k, k), normalize=False)
        c = cv2.boxFilter(known.astype(np.float32), -1, (k, k), normalize=False)
        fill = ~known & (c > 0)
        z[fill] = s[fill] / c[fill]
        known = known | fill
    gi, gj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    z_plane = plane[0] * (origin_xy_m[0] + gi * cell_m) + plane[1] * (origin_xy_m[1] + gj * cell_m) + plane[2]
    return np.where(known, z, z_plane).astype(np.float64), known


@dataclass(frozen=True, eq=False)
class ProductScene(Scene):
    """A `Scene` whose terrain is the products' heightfield and whose texture is the left image.

    known : (n, n) bool on the terrain's fine grid: True where the products measured the surface (False:
        the fitted plane stands in, under the rover, in holes and in the far field)
    baked : the left image as the world's radiance (`BakedTexture`); lighting_note : what the dry-run
        report says about that baked-in lighting
    """

    known: np.ndarray = field(default_factory=lambda: np.zeros((1, 1), bool), repr=False)
    baked: BakedTexture | None = field(default=None, repr=False)
    lighting_note: str = LIGHTING_NOTE

    def known_at(self, x_m: Any, y_m: Any) -> np.ndarray:
        """Boolean array: the products measured the ground at site (x, y) (nearest fine node)."""
        x0, y0 = self.terrain.spec.origin_xy_m
        c = self.terrain.cell_m
        n = self.known.shape[0]
        i = np.rint((np.asarray(x_m, dtype=float) - x0) / c).astype(np.int64)
        j = np.rint((np.asarray(y_m, dtype=float) - y0) / c).astype(np.int64)
        inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
        return np.where(inside, self.known[np.clip(i, 0, n - 1), np.clip(j, 0, n - 1)], False)

    @functools.cached_property
    def _mesh_and_ids(self) -> tuple[TriangleMesh, np.ndarray]:
        # the terrain alone: rocks are in the heightfield; its faces around the target are the target
        v, f = self.terrain.mesh_arrays()
        centroid = v[f].mean(axis=1)
        r = np.hypot(centroid[:, 0] - self.target.p_site_m[0], centroid[:, 1] - self.target.p_site_m[1])
        ids = np.where(r <= 0.5 * self.target.size_m, OBJECT_TARGET, OBJECT_TERRAIN).astype(np.int32)
        ids.setflags(write=False)
        return TriangleMesh(v, f), ids


@dataclass(frozen=True)
class ProductWorldSpec:
    """What a world from products is built of.

    xyz_site_m : (h, w, 3) site-frame points, (0, 0, 0) where missing; valid : (h, w) bool
    left_image : (h, w) the image as stored; left_camera : its model in the rover frame
    T_site_rover : the label pose: where the rover starts (exactly, not re-settled)
    sun : the sun at the image's time (for the texture's scale) and, moved in time, for the rover's shadow
    target_xy_m : site (x, y) of the target; None: the surface at the left image's centre
    """

    xyz_site_m: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    left_image: np.ndarray = field(repr=False)
    left_camera: CameraModel
    T_site_rover: Pose
    name: str
    source: str
    sun: Sun
    target_xy_m: tuple[float, float] | None
    target_size_m: float = 0.2
    seed: int = 0
    soil: Soil | None = None


def product_scene(spec: ProductWorldSpec) -> ProductScene:
    """The world of an XYZ map registered to a left image (see `ProductWorldSpec`)."""
    pts, pts_all = _points_near_rover(spec)
    terrain, fine_known = _products_terrain(pts, pts_all, spec.T_site_rover.translation_m[:2])
    soil_ = spec.soil if spec.soil is not None else Soil()
    target = _target_patch(terrain, _target_xy_m(spec, terrain), spec.target_size_m, soil_.albedo)
    baked = _baked_texture(spec, soil_)
    max_slope, mean_slope = terrain.slope_stats_deg()
    fine_known.setflags(write=False)
    return ProductScene(name=spec.name, description=f"terrain from products ({LIGHTING_NOTE})", source=spec.source,
                        seed=int(spec.seed), terrain=terrain, rocks=(), target=target,
                        rover_start=spec.T_site_rover, sun=spec.sun, slip=SlipParams(), soil=soil_, body=RoverBody(),
                        max_slope_deg=max_slope, mean_slope_deg=mean_slope, known=fine_known, baked=baked,
                        rock_population=RockPopulation(count=0, far_count=0))


def _points_near_rover(spec: ProductWorldSpec) -> tuple[np.ndarray, np.ndarray]:
    """The map's points within KNOWN_RANGE_M of the rover, and all its points; refuses an unregistered map
    or one with too few points to make a world."""
    valid, left_image = spec.valid, spec.left_image
    if spec.xyz_site_m.shape[:2] != valid.shape or left_image.shape != valid.shape:
        raise SceneError(f"the XYZ map ({valid.shape[1]} x {valid.shape[0]} px) and the left image "
                         f"({left_image.shape[1]} x {left_image.shape[0]} px) must be registered pixel for pixel")
    rover_xy = spec.T_site_rover.translation_m[:2]
    pts_all = spec.xyz_site_m[valid].astype(np.float64)
    if len(pts_all) < 1000:
        raise SceneError(f"{spec.source}: the XYZ map has {len(pts_all)} points; at least 1000 make a world")
    horiz = np.hypot(pts_all[:, 0] - rover_xy[0], pts_all[:, 1] - rover_xy[1])
    pts = pts_all[horiz < KNOWN_RANGE_M]
    if len(pts) < 1000:  # the heightfield is made of these: a map of far points only has no ground to drive
        raise SceneError(f"{spec.source}: the XYZ map has {len(pts)} points within {KNOWN_RANGE_M:g} m of the "
                         "rover; at least 1000 make a world")
    return pts, pts_all


def _products_terrain(pts: np.ndarray, pts_all: np.ndarray, rover_xy: np.ndarray) -> tuple[Terrain, np.ndarray]:
    """The heightfield of the points on their fitted ground plane, and where its fine patch is known."""
    plane = fit_ground_plane(pts if len(pts) > 100 else pts_all)
    k = COARSE_FACTOR
    n_coarse = int(round(WORLD_SIZE_M / (FINE_CELL_M * k)))
    n = n_coarse * k + 1
    origin = (float(rover_xy[0]) - 0.5 * WORLD_SIZE_M, float(rover_xy[1]) - 0.5 * WORLD_SIZE_M)
    z, known = heightfield_from_points(pts, origin, n, FINE_CELL_M, plane)
    lo = np.minimum(pts[:, :2].min(axis=0), rover_xy - 2.0)
    hi = np.maximum(pts[:, :2].max(axis=0), rover_xy + 2.0)
    spec = TerrainSpec(origin_xy_m=origin, size_m=WORLD_SIZE_M, fine_cell_m=FINE_CELL_M, coarse_factor=k,
                       fine_region_m=(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])),
                       roughness_rms_m=0.0, spectral_exponent=3.0, min_wavelength_m=2 * FINE_CELL_M,
                       max_wavelength_m=WORLD_SIZE_M, slope_deg=float(np.degrees(np.arctan(np.hypot(*plane[:2])))),
                       slope_azimuth_deg=float(np.degrees(np.arctan2(-plane[1], -plane[0]))),
                       slope_origin_xy_m=(float(rover_xy[0]), float(rover_xy[1])))
    terrain = Terrain.from_heights(spec, z)
    fine_known = np.zeros_like(known)
    i0, i1, j0, j1 = terrain.fine_index
    fine_known[i0:i1 + 1, j0:j1 + 1] = known[i0:i1 + 1, j0:j1 + 1]  # outside the fine patch: the plane
    return terrain, fine_known


def _target_xy_m(spec: ProductWorldSpec, terrain: Terrain) -> tuple[float, float]:
    """The target's site (x, y): the spec's, or the reconstructed point nearest the left image's centre."""
    target_xy_m = spec.target_xy_m
    if target_xy_m is None:
        valid, xyz_site_m = spec.valid, spec.xyz_site_m
        h, w = valid.shape
        gy, gx = np.nonzero(valid)
        if len(gx) == 0:
            raise SceneError(f"{spec.source}: no reconstructed pixel to place the target on")
        c = int(np.argmin(np.hypot(gx - 0.5 * (w - 1), gy - 0.5 * (h - 1))))
        target_xy_m = (float(xyz_site_m[gy[c], gx[c], 0]), float(xyz_site_m[gy[c], gx[c], 1]))
    tx, ty = float(target_xy_m[0]), float(target_xy_m[1])
    if not terrain.contains(tx, ty):
        raise SceneError(f"{spec.source}: target ({tx:.2f}, {ty:.2f}) m is off the {WORLD_SIZE_M:.0f} m world "
                         "around the rover")
    return tx, ty


def _target_patch(terrain: Terrain, target_xy_m: tuple[float, float], size_m: float, albedo: float) -> Target:
    """The target "rock": the heightfield patch around it, its mesh those faces, 1 cm thick for the wheels."""
    tx, ty = target_xy_m
    tz = float(terrain.surface_z_m(tx, ty))
    v, f = terrain.mesh_arrays()
    cen = v[f].mean(axis=1)
    patch = f[np.hypot(cen[:, 0] - tx, cen[:, 1] - ty) <= 0.5 * size_m]
    used = np.unique(patch)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    rock = Rock(center_site_m=np.array([tx, ty, tz]), size_m=size_m, height_m=0.01, yaw_rad=0.0,
                albedo=albedo, vertices_site_m=v[used], faces=remap[patch])
    return Target(p_site_m=np.array([tx, ty, tz]), size_m=size_m, height_m=0.01, rock=rock)


def _baked_texture(spec: ProductWorldSpec, soil: Soil) -> BakedTexture:
    """The left image as radiance, scaled so its median ground pixel shows what the renderer's level soil
    would under this sun and sky (direct and diffuse light, tracker.sim.render.level_ground_light)."""
    from tracker.sim.render import level_ground_light

    valid = spec.valid
    cam_site = spec.left_camera.transformed(spec.T_site_rover, frame="site")
    rng = np.linalg.norm(spec.xyz_site_m.astype(np.float64) - cam_site.C, axis=-1).astype(np.float32)
    rng[~valid] = np.nan
    img = np.asarray(spec.left_image, dtype=np.float32)
    dn_ref = float(np.median(img[valid]))
    scale = soil.albedo * level_ground_light(spec.sun, soil.albedo) / max(dn_ref, 1e-6)
    return BakedTexture(image_radiance=(img * scale).astype(np.float32), camera_site=cam_site, range_m=rng)
