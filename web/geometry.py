"""Geometry the 3D view draws: uncertainty ellipsoids from covariances and camera poses for frusta.

Pure numpy (the icosphere is the simulator's, `tracker.sim.triangle_mesh`), no viser: the panels turn these into scene nodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.frames import Pose, UnknownPose, matrix_to_quat


def ellipsoid_axes(cov_m2: Any, n_sigma: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes and orientation of the n-sigma ellipsoid of a 3D covariance.

    cov_m2 : (3, 3) symmetric, m^2, in some frame F
    Returns radii_m (3,) (n_sigma * sqrt of the eigenvalues, ascending) and R_F_ell (3, 3), a proper
    rotation whose columns are the matching axes in F, so that a unit sphere point u maps to
    R_F_ell @ (radii_m * u).
    """
    cov = np.asarray(cov_m2, dtype=float)
    if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
        raise ValueError(f"covariance must be a finite (3, 3) matrix, got shape {cov.shape}")
    sym = 0.5 * (cov + cov.T)
    evals, evecs = np.linalg.eigh(sym)
    if evals[0] < -1e-9 * max(1.0, abs(evals[-1])):
        raise ValueError(f"covariance is not positive semi-definite (eigenvalues {evals.tolist()})")
    evals = np.clip(evals, 0.0, None)
    if np.linalg.det(evecs) < 0:
        evecs[:, 0] = -evecs[:, 0]
    return n_sigma * np.sqrt(evals), evecs


def ellipsoid_mesh(center_m: Any, cov_m2: Any, *, n_sigma: float = 3.0, subdivisions: int = 3,
                   min_radius_m: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) float32 and faces (m, 3) uint32 of the n-sigma ellipsoid around `center_m`.

    An icosphere scaled by the radii and rotated by the eigenvectors; radii below `min_radius_m` are
    raised to it so a degenerate covariance still draws.
    """
    from tracker.sim.triangle_mesh import icosphere

    radii, R = ellipsoid_axes(cov_m2, n_sigma)
    radii = np.maximum(radii, min_radius_m)
    sphere = icosphere(subdivisions)
    verts = (sphere.vertices * radii) @ R.T + np.asarray(center_m, dtype=float).reshape(1, 3)
    return verts.astype(np.float32), np.asarray(sphere.faces, dtype=np.uint32)


def camera_pose(cam: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """R_frame_cam (3, 3) and the centre C (3,) of a CAHV(OR) camera, in the OpenCV camera convention.

    Camera axes: x along the image rows' direction of increasing sample (Hx), y toward increasing line
    (down the image), z along the pointing axis A; re-orthogonalised so the rotation is proper (viser's
    camera frustum uses the same convention).
    """
    z = cam.A / np.linalg.norm(cam.A)
    x = cam.Hx - (cam.Hx @ z) * z
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    if y @ cam.Vy < 0:  # a mirrored model; keep y pointing down the image
        y = -y
        x = -x
    return np.column_stack([x, y, z]), np.asarray(cam.C, dtype=float)


def pose_wxyz_position(T: Pose) -> tuple[np.ndarray, np.ndarray]:
    """viser node orientation (scalar-first quaternion) and position of a pose T_parent_child."""
    return matrix_to_quat(T.rotation), np.asarray(T.translation_m, dtype=float)


def rotation_wxyz(R: Any) -> np.ndarray:
    return matrix_to_quat(np.asarray(R, dtype=float))


def view_pose(T_site_rover: Pose) -> Pose:
    """The pose the 3D view draws a product's rover frame at: its `T_site_rover`, or the identity where the
    product gives no rover attitude (a Perseverance raw image): the view's world is then that product's
    rover frame, and what it draws there is said to be in it."""
    return Pose.identity() if isinstance(T_site_rover, UnknownPose) else T_site_rover


def target_in_view(designation: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(3,) point and (3, 3) covariance of a designation in the 3D view's world: the site frame, or the
    rover frame where the designation has none (`view_pose`)."""
    if designation.get("p_site_m") is None:
        return np.asarray(designation["p_rover_m"], float), np.asarray(designation["cov_p_rover_m2"], float)
    return np.asarray(designation["p_site_m"], float), np.asarray(designation["cov_p_site_m2"], float)
