"""The simulated rover's body: wheel contact points, settling on the terrain, and a shadow-casting mesh.

Rover frame (+X forward, +Y right, +Z down). The mesh (deck, solar panels, wheels, mast post and the
camera bar behind the Navcams) is what casts the rover's own shadow; it stays below and behind the
camera centres so it never blocks their view forward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracker.frames import Pose
from tracker.mast import NavcamMast
from tracker.sim.terrain import Terrain
from tracker.sim.triangle_mesh import TriangleMesh, box, concatenate, cylinder

# A wheel is a cylinder about +Z turned a quarter turn about +X, so that its axle runs along the rover's
# Y; (4, 4) homogeneous, cos(pi/2) as numpy gives it
_AXLE_FROM_CYLINDER = np.array([[1.0, 0.0, 0.0, 0.0],
                                [0.0, np.cos(np.pi / 2), -np.sin(np.pi / 2), 0.0],
                                [0.0, np.sin(np.pi / 2), np.cos(np.pi / 2), 0.0],
                                [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class RoverBody:
    """MER-like body dimensions (metres, rover frame).

    wheel_xy_m : wheel contact points (x, y) of the six wheels
    origin_height_m : height of the rover-frame origin above the wheel contact plane (the Navcam
        centre, 1.23 m above the origin, is then about 1.5 m above the ground as on MER)
    wheel_radius_m, wheel_width_m : wheel size
    deck_m : (x_min, x_max, y_min, y_max, z_top, z_bottom) of the warm electronics box
    panels_m : (x_min, x_max, y_min, y_max, z_top, z_bottom) of the solar array
    mast_radius_m : radius of the mast post (from the deck to below the head)
    """

    wheel_xy_m: tuple[tuple[float, float], ...] = ((0.62, -0.6), (0.62, 0.6), (0.0, -0.6), (0.0, 0.6),
                                                   (-0.55, -0.6), (-0.55, 0.6))
    origin_height_m: float = 0.30
    wheel_radius_m: float = 0.125
    wheel_width_m: float = 0.16
    deck_m: tuple[float, float, float, float, float, float] = (-0.55, 0.50, -0.40, 0.40, -0.30, 0.02)
    panels_m: tuple[float, float, float, float, float, float] = (-0.85, 0.60, -1.10, 1.10, -0.33, -0.30)
    mast_radius_m: float = 0.035

    def settle(self, terrain: Terrain, x_m: float, y_m: float, yaw_rad: float) -> Pose:
        """`T_site_rover` of the rover standing on the terrain at site (x, y) with heading yaw.

        Fits a plane through the ground under the six wheels (two passes, since the wheels' site
        positions depend on the tilt) and puts the origin `origin_height_m` above it along the normal.
        """
        wheels = np.asarray(self.wheel_xy_m, dtype=float)
        c, s = np.cos(yaw_rad), np.sin(yaw_rad)
        heading = np.array([c, s, 0.0])
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        origin_xy = np.array([x_m, y_m])
        for _ in range(2):
            w_site = (np.column_stack([wheels, np.zeros(len(wheels))]) @ R.T)[:, :2] + origin_xy
            gz = terrain.surface_z_m(w_site[:, 0], w_site[:, 1])
            design = np.column_stack([np.ones(len(wheels)), w_site[:, 0] - x_m, w_site[:, 1] - y_m])
            a, b, cc = np.linalg.lstsq(design, gz, rcond=None)[0]
            n_down = np.array([-b, -cc, 1.0])
            n_down /= np.linalg.norm(n_down)
            x_axis = heading - (heading @ n_down) * n_down
            x_axis /= np.linalg.norm(x_axis)
            y_axis = np.cross(n_down, x_axis)
            R = np.column_stack([x_axis, y_axis, n_down])
        # the origin sits over (x, y): its foot on the fitted plane is offset along the plane's tilt
        foot_xy = np.array([x_m, y_m]) + self.origin_height_m * n_down[:2]
        foot_z = a + b * (foot_xy[0] - x_m) + cc * (foot_xy[1] - y_m)
        origin = np.array([foot_xy[0], foot_xy[1], foot_z]) - self.origin_height_m * n_down
        return Pose(R, origin)

    def mesh_static(self, mast: NavcamMast) -> TriangleMesh:
        """The parts that do not move with the PMA (rover frame): deck, solar panels, wheels, mast post."""
        parts: list[TriangleMesh] = []
        for extent in (self.deck_m, self.panels_m):
            x0, x1, y0, y1, z0, z1 = extent
            parts.append(box((x1 - x0, y1 - y0, z1 - z0)).translated(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)))
        wz = self.origin_height_m - self.wheel_radius_m
        wheel = cylinder(self.wheel_radius_m, self.wheel_width_m, 16).transformed(_AXLE_FROM_CYLINDER)
        for wx, wy in self.wheel_xy_m:
            parts.append(wheel.translated((wx, wy, wz)))
        # mast post from the panels up to just below the elevation pivot
        px, py = mast.axis_xy_m
        z_top = mast.pivot_z_m + 0.06
        z_bot = self.panels_m[4]
        post = cylinder(self.mast_radius_m, abs(z_bot - z_top), 12)
        parts.append(post.translated((px, py, 0.5 * (z_top + z_bot))))
        return concatenate(parts)

    @staticmethod
    def head_box_head_frame(mast: NavcamMast) -> TriangleMesh:
        """The camera bar in the head frame (origin at the elevation pivot), behind the camera centres."""
        return box((0.08, 0.30, 0.08)).translated((mast.camera_forward_m - 0.07, 0.0, mast.camera_down_m + 0.01))

    def mesh_rover(self, mast: NavcamMast, az_rad: float, el_rad: float,
                   static: TriangleMesh | None = None) -> TriangleMesh:
        """The body, wheels, mast post and camera bar (rover frame) for a PMA pointing.

        static : `mesh_static(mast)` when the caller keeps it (it does not depend on the pointing)
        """
        body = static if static is not None else self.mesh_static(mast)
        head = self.head_box_head_frame(mast)
        v_head = head.vertices @ mast.head_rotation(az_rad, el_rad).T + mast.pivot_rover_m()
        return TriangleMesh(np.concatenate([body.vertices, v_head]),
                            np.concatenate([body.faces, head.faces + len(body.vertices)]))
