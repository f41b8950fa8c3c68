"""The 3D view: terrain and rocks, the rover with its mast and Navcam frusta, the target, the pick's
3-sigma ellipsoid, the drive goal, and after a dry-run the true and estimated paths.

Node names follow the frame tree: `/site/terrain`, `/site/rover/body`, `/site/rover/mast/navcam_left`...
The viser world is the site frame (+Z down), so site-frame numbers go in unchanged.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import viser

from tracker.errors import VttError
from tracker.frames import Pose
from web import backend
from web.geometry import (
    camera_pose,
    ellipsoid_mesh,
    pose_wxyz_position,
    rotation_wxyz,
    target_in_view,
    view_pose,
)
from web.plan_geometry import target_and_goal
from web.state import AppState
from web.terrain_view import products_terrain, terrain_click_pixel, textured_scene_terrain
from web.workspace import SCENE_PRODUCTS_DIR

log = logging.getLogger(__name__)

TERRAIN_COLOR = (196, 132, 92)
ROCK_COLOR = (150, 104, 80)
TARGET_COLOR = (250, 210, 40)
PICK_COLOR = (255, 40, 200)
TRUE_PATH_COLOR = (30, 200, 60)
EST_PATH_COLOR = (240, 70, 40)
GOAL_COLOR = (40, 120, 255)
TERRAIN_CELL_M = 0.25
ROCK_MIN_SIZE_M = 0.06


def terrain_grid(scene: Any, cell_m: float = TERRAIN_CELL_M) -> tuple[np.ndarray, np.ndarray]:
    """The terrain resampled on a regular grid (a decimated stand-in for the render mesh).

    Returns vertices (n, 3) float32, site frame, and faces (m, 3) uint32.
    """
    x0, x1, y0, y1 = scene.terrain.extent_m
    nx = max(2, int(round((x1 - x0) / cell_m)) + 1)
    ny = max(2, int(round((y1 - y0) / cell_m)) + 1)
    X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny), indexing="ij")
    Z = np.asarray(scene.terrain.surface_z_m(X, Y), dtype=float)
    ok = np.isfinite(Z)
    Z = np.where(ok, Z, np.nanmedian(Z[ok]) if ok.any() else 0.0)
    verts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]).astype(np.float32)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
    # wound so the face normals point up (-Z) in the site frame
    faces = np.concatenate([np.column_stack([a, d, b]), np.column_stack([a, c, d])]).astype(np.uint32)
    return verts, faces


def rock_blobs(rocks: Any, *, min_size_m: float = ROCK_MIN_SIZE_M, subdivisions: int = 1,
               ) -> tuple[np.ndarray, np.ndarray]:
    """Low-poly ellipsoids (one per rock of at least `min_size_m`) merged into one mesh, site frame."""
    from tracker.sim.triangle_mesh import icosphere

    unit = icosphere(subdivisions)
    uv, uf = unit.vertices, unit.faces
    verts, faces = [], []
    offset = 0
    for r in rocks:
        if float(r.size_m) < min_size_m:
            continue
        c, s = np.cos(float(r.yaw_rad)), np.sin(float(r.yaw_rad))
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        radii = np.array([0.5 * r.size_m, 0.35 * r.size_m, 0.5 * r.height_m])
        verts.append((uv * radii) @ R.T + np.asarray(r.center_site_m, float))
        faces.append(uf + offset)
        offset += len(uv)
    if not verts:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    return np.concatenate(verts).astype(np.float32), np.concatenate(faces).astype(np.uint32)


PickFn = Callable[[tuple[float, float], Any], None]
TerrainClickFn = Callable[[Any, Any, Any, Any], bool]


@dataclass
class SceneView:
    server: viser.ViserServer
    state: AppState
    mast: Any = None
    handles: dict[str, Any] = field(default_factory=dict)
    _products_cache: tuple[tuple[str, str], Any] | None = None
    #: called as on_pick(left_pixel, client) when a click on the 3D terrain lands on the left image
    on_pick: PickFn | None = None
    #: called first as on_terrain_click(ray_origin, ray_direction, terrain_mesh, client); True: the click
    #: was taken (a keep-out zone being placed) and designates nothing
    on_terrain_click: TerrainClickFn | None = None
    _terrain_mesh: Any = None
    #: where the drawn terrain puts the rover: the open products' pose (`view_pose`) over their stereo
    #: terrain, else the scene's start; the plan's target and goal are drawn from it
    _rover_pose: Pose | None = None
    _products_shown: bool = False
    _plan_shown: tuple[Any, ...] | None = None

    def draw_world(self) -> None:
        """Terrain, rocks and the scene's target rock (truth), once per scene."""
        with self.state.lock:
            scene = self.state.scene
        if scene is None:
            return
        try:
            self.mast = backend.navcam_mast(scene)  # the frusta and the rover of this scene's rover
        except backend.BackendUnavailable as err:
            log.warning("%s", err)
        sc = self.server.scene
        products = self._products_terrain()
        if products is not None:  # the planner's own terrain: the stereo mesh of the open pair
            mesh, T_label = products
            with self.server.atomic():
                sc.add_frame("/site", show_axes=True, axes_length=1.0, axes_radius=0.02)
                handle = sc.add_mesh_trimesh("/site/terrain", mesh, cast_shadow=False, receive_shadow=False)
                for name in ("/site/rocks", "/site/target"):
                    sc.remove_by_name(name)
            self._listen_for_clicks(handle, mesh)
            self._rover_pose, self._products_shown = T_label, True
            self.set_rover(T_label, *self.pointing_at_target(T_label))
            log.info("3D view: the open products' terrain mesh, %d vertices, textured with the left image",
                     len(mesh.vertices))
            return
        v, f = terrain_grid(scene)
        rv, rf = rock_blobs(scene.rocks)
        with self.server.atomic():
            sc.add_frame("/site", show_axes=True, axes_length=1.0, axes_radius=0.02)
            terrain: Any
            try:
                tm = textured_scene_terrain(scene, v, f)
                terrain = sc.add_mesh_trimesh("/site/terrain", tm, cast_shadow=False, receive_shadow=True)
            except (AttributeError, ImportError) as err:  # a world without a procedural soil: flat colour
                log.warning("terrain texture unavailable: %s", err)
                import trimesh

                tm = trimesh.Trimesh(v, f, process=False)
                terrain = sc.add_mesh_simple("/site/terrain", v, f, color=TERRAIN_COLOR, side="double",
                                             cast_shadow=False, receive_shadow=True)
            self._listen_for_clicks(terrain, tm)
            if len(rf):
                sc.add_mesh_simple("/site/rocks", rv, rf, color=ROCK_COLOR, flat_shading=True, cast_shadow=False)
            tm = scene.target_mesh
            sc.add_mesh_simple("/site/target/rock", np.asarray(tm.vertices, np.float32),
                               np.asarray(tm.faces, np.uint32), color=TARGET_COLOR)
            top = np.asarray(scene.target.rock.top_site_m, float) - np.array([0.0, 0.0, 0.25])
            sc.add_label("/site/target/label", f"target rock ({scene.target.size_m * 100:.0f} cm, truth)",
                         position=top, anchor="bottom-center")
        self._rover_pose, self._products_shown = scene.rover_start, False
        self.set_rover(scene.rover_start, *self.pointing_at_target(scene.rover_start))

    def _listen_for_clicks(self, handle: Any, mesh: Any) -> None:
        self._terrain_mesh = mesh

        @handle.on_click
        def _(event: Any) -> None:
            if self.on_terrain_click is not None and self.on_terrain_click(
                    event.ray_origin, event.ray_direction, self._terrain_mesh, event.client):
                return
            with self.state.lock:
                left = self.state.left
            if left is None or self.on_pick is None:
                return
            try:
                pixel = terrain_click_pixel(self._terrain_mesh, event.ray_origin, event.ray_direction, left.camera,
                                            view_pose(left.T_site_rover))
            except VttError as err:
                log.warning("3D click: %s", err)
                return
            if pixel is not None:
                self.on_pick(pixel, event.client)

    def _products_terrain(self) -> tuple[Any, Pose] | None:
        """(textured mesh, left label pose) of the open stereo products, or None for the scene's own pair,
        a left image alone, or a pair stereo refuses (logged). Built once per pair."""
        with self.state.lock:
            left, right = self.state.left, self.state.right
            scene_dir = self.state.workspace.resolve(SCENE_PRODUCTS_DIR)
        lp, rp = getattr(left, "source", None), getattr(right, "source", None)  # the NavcamProducts read
        if lp is None or rp is None or Path(lp.path).resolve().is_relative_to(scene_dir.resolve()):
            return None
        key = (str(lp.path), str(rp.path))
        if self._products_cache is None or self._products_cache[0] != key:
            try:
                mesh = products_terrain(lp, rp)
            except VttError as err:
                log.warning("no terrain from the products: %s", err)
                return None
            self._products_cache = (key, mesh)
        return self._products_cache[1], view_pose(lp.T_site_rover)

    def view_anchor(self) -> tuple[np.ndarray, np.ndarray | None]:
        """Where the 3D view's camera goes: the drawn rover's position (view world) and what it looks at:
        the scene's target rock over the scene's terrain, the current pick over the products' terrain."""
        with self.state.lock:
            scene = self.state.scene
            pick = self.state.pick
        T = self._rover_pose
        if T is not None and self._products_shown:
            d = pick.designation if pick is not None else None
            return np.asarray(T.translation_m, float), (target_in_view(d)[0] if d else None)
        if scene is None:
            return np.zeros(3), None
        return np.asarray(scene.rover_start.translation_m, float), np.asarray(scene.target.p_site_m, float)

    def pointing_at_target(self, T_site_rover: Pose) -> tuple[float, float]:
        with self.state.lock:
            scene = self.state.scene
            left = self.state.left
        if left is not None and left.pma_az_rad is not None and left.pma_el_rad is not None:
            return float(left.pma_az_rad), float(left.pma_el_rad)
        if scene is None or self.mast is None:
            return 0.0, -0.3
        try:
            az, el = self.mast.pointing_for(T_site_rover.inverse().apply(scene.target.p_site_m))
            return float(az), float(el)
        except VttError:  # the mast cannot point at it (behind, too close): show the mast level
            return 0.0, -0.3

    def set_rover(self, T_site_rover: Pose, az_rad: float, el_rad: float, *, name: str = "/site/rover",
                  color: tuple[int, int, int] = (230, 230, 235), opacity: float | None = None,
                  frusta: bool = True) -> None:
        """Place the rover (body, mast, both Navcam frusta) at a pose with the PMA at az/el."""
        sc = self.server.scene
        wxyz, pos = pose_wxyz_position(T_site_rover)
        with self.state.lock:
            scene = self.state.scene
        with self.server.atomic():
            sc.add_frame(name, show_axes=False, wxyz=wxyz, position=pos)
            body = None
            if scene is not None and self.mast is not None and hasattr(scene, "body"):
                try:
                    body = scene.body.mesh_rover(self.mast, az_rad, el_rad)
                except VttError as err:  # the mast cannot take that pose: draw the plain box instead
                    log.warning("rover mesh failed: %s", err)
            if body is not None:
                sc.add_mesh_simple(f"{name}/body", np.asarray(body.vertices, np.float32),
                                   np.asarray(body.faces, np.uint32), color=color, opacity=opacity,
                                   flat_shading=True)
            else:
                sc.add_box(f"{name}/body", color=color, dimensions=(1.4, 1.2, 0.3), position=(0.0, 0.0, -0.45),
                           opacity=opacity)
            if self.mast is None or not frusta:
                return
            left, right = self.mast.cameras(az_rad, el_rad)
            axis = np.array([self.mast.axis_xy_m[0], self.mast.axis_xy_m[1], 0.0])
            sc.add_frame(f"{name}/mast", show_axes=False, position=axis)
            fov = float(left.internals().vfov_rad)
            for eye, cam, col in (("left", left, (255, 40, 200)), ("right", right, (40, 220, 255))):
                R, C = camera_pose(cam)
                sc.add_camera_frustum(f"{name}/mast/navcam_{eye}", fov, cam.width_px / cam.height_px, scale=0.2,
                                      color=col, wxyz=rotation_wxyz(R), position=C - axis, thickness=0.01)

    def draw_pick(self) -> None:
        """The pick's estimated target and its 3-sigma ellipsoid (site frame), or nothing."""
        with self.state.lock:
            pick = self.state.pick
        sc = self.server.scene
        d = None if pick is None else pick.designation
        if not d:
            sc.remove_by_name("/site/pick")
            return
        p, cov = target_in_view(d)
        try:
            verts, faces = ellipsoid_mesh(p, cov, n_sigma=3.0)
        except ValueError as err:
            log.warning("no ellipsoid for the pick: %s", err)
            verts, faces = None, None
        with self.server.atomic():
            sc.add_frame("/site/pick", show_axes=False)
            sc.add_icosphere("/site/pick/point", radius=0.03, color=PICK_COLOR, position=p)
            if verts is not None and faces is not None:
                sc.add_mesh_simple("/site/pick/ellipsoid_3sigma", verts, faces, color=PICK_COLOR, opacity=0.35,
                                   side="double", cast_shadow=False, receive_shadow=False)
            # below the point: the target rock's own label sits above it
            sc.add_label("/site/pick/label", f"pick: {d['range_m']:.2f} +/- {d['range_3sigma_m']:.2f} m (3 sigma)",
                         position=p, anchor="top-center")

    def draw_plan(self, *, force: bool = False) -> None:
        """The draft's designated target and MOB_GOTO_VTT goal (sent again only when one of them moved, or
        with `force`: every change would otherwise make every tab re-render its 3D view)."""
        with self.state.lock:
            cmds = self.state.draft.effective_commands()
            scene = self.state.scene
            left = self.state.left
        T = self._rover_pose
        if T is None:  # the world is not drawn yet
            T = scene.rover_start if scene is not None else (view_pose(left.T_site_rover) if left is not None else None)
        sc = self.server.scene
        if T is None or self.mast is None:
            return
        target, goal = target_and_goal(cmds, T, self.mast)
        shown = tuple(None if p is None else tuple(float(x) for x in p) for p in (target, goal))
        if shown == self._plan_shown and not force:
            return
        self._plan_shown = shown
        with self.server.atomic():
            if target is None:
                sc.remove_by_name("/site/plan/target")
            else:
                sc.add_icosphere("/site/plan/target", radius=0.05, color=(255, 150, 0), position=target)
            if goal is None:
                sc.remove_by_name("/site/plan/goal")
            else:
                ring = _circle(goal, 0.25)
                sc.add_line_segments("/site/plan/goal", ring, GOAL_COLOR, thickness=3.0, thickness_units="screen")

    def draw_paths(self, true_path_m: np.ndarray | None, est_path_m: np.ndarray | None) -> None:
        sc = self.server.scene
        with self.server.atomic():
            for name, path, color in (("/site/dryrun/true_path", true_path_m, TRUE_PATH_COLOR),
                                      ("/site/dryrun/est_path", est_path_m, EST_PATH_COLOR)):
                if path is None or len(path) < 2:
                    sc.remove_by_name(name)
                    continue
                pts = np.asarray(path, dtype=np.float32) - np.array([0.0, 0.0, 0.05], np.float32)
                segs = np.stack([pts[:-1], pts[1:]], axis=1)
                sc.add_line_segments(name, segs, color, thickness=4.0, thickness_units="screen")

    def clear_dryrun(self) -> None:
        self.server.scene.remove_by_name("/site/dryrun")


def _circle(center: np.ndarray, radius_m: float, n: int = 32) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n + 1)
    pts = np.column_stack([center[0] + radius_m * np.cos(t), center[1] + radius_m * np.sin(t),
                           np.full(n + 1, float(center[2]) - 0.03)])
    return np.stack([pts[:-1], pts[1:]], axis=1).astype(np.float32)


def populate_scene_view(server: viser.ViserServer, state: AppState, *, on_pick: PickFn | None = None,
                        on_terrain_click: TerrainClickFn | None = None) -> SceneView:
    """Draw the world and keep the pick and the plan drawn as they change; clicks on the terrain go to
    `on_terrain_click` first, then (when it did not take them) to `on_pick` as a left-image pixel."""
    view = SceneView(server, state, on_pick=on_pick, on_terrain_click=on_terrain_click)
    try:
        view.mast = backend.navcam_mast()
    except backend.BackendUnavailable as err:
        log.warning("%s", err)
    view.draw_world()
    view.draw_pick()
    view.draw_plan()
    state.pick_changed.subscribe(lambda _: view.draw_pick())
    state.drafts.changes.subscribe(lambda _: view.draw_plan())
    return view
