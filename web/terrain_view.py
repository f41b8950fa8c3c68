"""What the 3D view's terrain looks like: the simulator's albedo on a built-in scene, or the textured mesh
of the stereo products the planner has open. Pure functions (no viser): meshes and textures only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from web.geometry import view_pose

#: Mars soil tint of the grey albedo (the simulator renders one band; the view shows it the colour of
#: dust, about the Navcam-era true-colour ratio R:G:B of 1 : 0.72 : 0.52)
SOIL_TINT = (1.0, 0.72, 0.52)
ALBEDO_TEXTURE_PX = 1024
#: one mesh vertex every this many pixels of the products' left image (65 k vertices for a full frame)
PRODUCTS_MESH_STEP_PX = 4


def albedo_texture(scene: Any, size_px: int = ALBEDO_TEXTURE_PX) -> np.ndarray:
    """(size, size, 3) uint8 plan-view texture of the scene's soil albedo over its terrain square, row
    index along site +X (north), column along +Y (east): the renderer's soil albedo x exp(texture)."""
    from tracker.sim.texture import SurfaceTextures

    x0, x1, y0, y1 = scene.terrain.extent_m
    xs = np.linspace(x0, x1, size_px)
    ys = np.linspace(y0, y1, size_px)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    p = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    footprint = np.full(len(p), (x1 - x0) / size_px, dtype=np.float32)
    tex = SurfaceTextures.generate(scene.seed).soil(p, footprint) * scene.soil.texture_contrast
    albedo = scene.soil.albedo * np.exp(np.clip(tex, -3.0, 3.0))
    grey = np.clip(albedo / (2.0 * scene.soil.albedo), 0.0, 1.0)  # mean albedo at mid grey
    rgb = grey.reshape(size_px, size_px, 1) * np.asarray(SOIL_TINT) * 255.0
    return rgb.astype(np.uint8)


def textured_scene_terrain(scene: Any, verts: np.ndarray, faces: np.ndarray,
                           size_px: int = ALBEDO_TEXTURE_PX) -> Any:
    """trimesh.Trimesh of the view's terrain grid (site frame) with the scene's albedo as its texture."""
    import trimesh
    from PIL import Image

    x0, x1, y0, y1 = scene.terrain.extent_m
    img = albedo_texture(scene, size_px)
    # image row i = north index, column j = east; glTF u runs along columns, v up the rows
    u = (verts[:, 1] - y0) / (y1 - y0)
    v = 1.0 - (verts[:, 0] - x0) / (x1 - x0)
    material = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(img, mode="RGB"))
    visual = trimesh.visual.TextureVisuals(uv=np.column_stack([u, v]), material=material)
    return trimesh.Trimesh(verts, faces, visual=visual, process=False)


def products_terrain(left: Any, right: Any, *, step_px: int = PRODUCTS_MESH_STEP_PX) -> Any:
    """trimesh.Trimesh of the open stereo products' surface in the site frame (the left product's rover
    frame where it gives no attitude: `web.geometry.view_pose`), textured with the left image (dense stereo
    through their camera models; the pair checks apply)."""
    from ground.terrain import stereo_of_pair, textured_trimesh
    from tracker.sim.product_world import pixel_grid_mesh

    res = stereo_of_pair(left, right)
    T = view_pose(left.T_site_rover)
    mesh = pixel_grid_mesh(res.xyz_in(T), res.valid, T.apply(left.camera.C), step_px=step_px)
    return textured_trimesh(mesh, left.image)


def terrain_click_pixel(mesh: Any, ray_origin_site: Any, ray_direction_site: Any, left_camera: Any,
                        T_site_rover: Any) -> tuple[float, float] | None:
    """The left-image pixel of the terrain point a 3D-view click hits, or None (no hit, or the point is off
    the left image): a click on the mesh designates like a click on the image.

    ray_origin_site, ray_direction_site : (3,) the click's ray, site frame (the viser world)
    left_camera : the left product's model (rover frame); T_site_rover : its label pose
    """
    o = np.asarray(ray_origin_site, dtype=float).reshape(1, 3)
    d = np.asarray(ray_direction_site, dtype=float).reshape(1, 3)
    n = float(np.linalg.norm(d))
    if not np.all(np.isfinite(o)) or not np.isfinite(n) or n == 0.0:
        return None
    d = d / n
    tri, _ = _first_hit(mesh, o, d)
    if tri is None:
        return None
    p_rover = T_site_rover.inverse().apply(tri)
    xy, _ = left_camera.project(p_rover[None, :], allow_behind=True)
    if not np.all(np.isfinite(xy[0])) or not left_camera.contains(xy)[0]:
        return None
    return float(xy[0, 0]), float(xy[0, 1])


def _first_hit(mesh: Any, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray | None, float]:
    """(point (3,), distance) where the ray first meets the mesh, or (None, inf); Embree when present."""
    import trimesh

    if trimesh.ray.has_embree:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        engine: Any = RayMeshIntersector(mesh)
    else:
        engine = trimesh.ray.ray_triangle.RayMeshIntersector(mesh)
    locations, index_ray, _ = engine.intersects_location(o, d, multiple_hits=False)
    if len(locations) == 0:
        return None, float("inf")
    dist = np.linalg.norm(locations - o[0], axis=1)
    k = int(np.argmin(dist))
    return np.asarray(locations[k], dtype=float), float(dist[k])
