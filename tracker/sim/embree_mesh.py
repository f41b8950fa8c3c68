"""Triangle meshes in Embree (through embreex) for the renderer: one mesh with its per-hit arrays, and
the rover's own body, whose PMA head turns without a rebuild.
"""

from __future__ import annotations

import numpy as np

from tracker.errors import SceneError
from tracker.sim.triangle_mesh import TriangleMesh


def embree_installed() -> bool:
    """embreex imports: installed, with its native Embree library."""
    try:
        import embreex.mesh_construction  # noqa: F401
        import embreex.rtcore_scene  # noqa: F401
    except ImportError:
        return False
    return True


def require_embree() -> None:
    """Refuse to go on without Embree, naming the package to install."""
    if not embree_installed():
        raise SceneError("the simulator needs Embree ray casting: `pip install embreex` (a pure-Python "
                         "ray engine would be thousands of times slower and is not used)")


class EmbreeMesh:
    """One mesh in an Embree scene (through embreex) plus its per-hit arrays.

    Vertices go to Embree in float32 relative to the mesh's lower corner, scaled to about 100 units,
    for precision; hit distances come back in metres.
    """

    def __init__(self, mesh: TriangleMesh) -> None:
        require_embree()
        from embreex import mesh_construction, rtcore_scene

        self.vertices = np.asarray(mesh.vertices, dtype=np.float64)
        self.faces = np.asarray(mesh.faces, dtype=np.int64)
        v0 = self.vertices[self.faces[:, 0]]
        cross = np.cross(self.vertices[self.faces[:, 1]] - v0, self.vertices[self.faces[:, 2]] - v0)
        norm = np.linalg.norm(cross, axis=1, keepdims=True)
        self.face_normals = np.where(norm > 0, cross / np.maximum(norm, 1e-300), 0.0)
        # area-weighted vertex normals (sum of the faces' cross products), then per face its three
        # corner normals (float32): one gather per hit for smooth shading
        vn = np.zeros_like(self.vertices)
        for corner in range(3):
            for axis in range(3):
                vn[:, axis] += np.bincount(self.faces[:, corner], weights=cross[:, axis], minlength=len(vn))
        vnorm = np.linalg.norm(vn, axis=1, keepdims=True)
        vn = np.where(vnorm > 0, vn / np.maximum(vnorm, 1e-300), 0.0)
        self.corner_normals = vn.astype(np.float32)[self.faces]
        self._origin = self.vertices.min(axis=0)
        self._scale = 100.0 / max(float(np.ptp(self.vertices, axis=0).max()), 1e-9)
        self._scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(
            scene=self._scene,
            vertices=((self.vertices - self._origin) * self._scale).astype(np.float32),
            indices=self.faces.astype(np.int32))

    def _scaled(self, origins: np.ndarray) -> np.ndarray:
        if origins.ndim == 2 and origins.strides[0] == 0:  # one origin for every ray (a camera centre)
            one = ((origins[:1] - self._origin) * self._scale).astype(np.float32)
            return np.ascontiguousarray(np.broadcast_to(one, origins.shape))
        return np.ascontiguousarray((origins - self._origin) * self._scale, dtype=np.float32)

    def first_hits(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For unit rays (n, 3): triangle (n,) int (-1 miss), distance (n,) m (inf miss), barycentric (n, 2)."""
        res = self._scene.run(self._scaled(origins), np.ascontiguousarray(dirs, dtype=np.float32), output=1)
        tri = np.asarray(res["primID"], dtype=np.int64)
        t = np.where(tri >= 0, res["tfar"].astype(np.float64) / self._scale, np.inf)
        uv = np.empty((len(tri), 2))
        uv[:, 0] = res["u"]
        uv[:, 1] = res["v"]
        return tri, t, uv

    def occluded(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) bool: anything in the mesh along the unit rays from origins (n, 3)."""
        if len(origins) == 0:
            return np.zeros(0, dtype=bool)
        d = np.ascontiguousarray(np.broadcast_to(dirs, origins.shape), dtype=np.float32)
        res = self._scene.run(self._scaled(origins), d, query="OCCLUDED")
        return np.asarray(res) != -1

    def smooth_normals(self, tri: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """Vertex normals (n, 3) blended with Embree's barycentric (u, v) on triangles tri (n,): a view of a
        (3, n) array, each component computed over contiguous columns (rows of three run slowly in numpy)."""
        cn = np.take(self.corner_normals, tri, axis=0)  # np.take: four times a fancy index's speed on rows
        u = uv[:, 0]
        v = uv[:, 1]
        w = 1.0 - u - v
        n = np.empty((3, len(tri)))
        for c in range(3):
            n[c] = w * cn[:, 0, c] + u * cn[:, 1, c] + v * cn[:, 2, c]
        nn = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        n /= np.maximum(nn, 1e-300)
        out = n.T
        flat = np.flatnonzero(~(nn > 1e-9))  # where the corner normals cancel, the face's own
        if len(flat):
            out[flat] = self.face_normals[tri[flat]]
        return out


class RoverBodyMeshes:
    """The rover's body for its cameras' rays: the static part (deck, wheels, mast post) and the PMA head
    (camera bar, head frame), each built into Embree once. A pointing of the head takes the rays into
    the head frame (`at`) instead of building a new mesh for each pointing.

    static : rover-frame mesh; head : head-frame mesh; pivot_rover_m : (3,) the head's pivot, rover frame
    """

    def __init__(self, static: TriangleMesh, head: TriangleMesh, pivot_rover_m: np.ndarray) -> None:
        self.static = EmbreeMesh(static)
        self.head = EmbreeMesh(head)
        self.pivot_rover_m = np.asarray(pivot_rover_m, dtype=np.float64).reshape(3)

    def at(self, R_rover_head: np.ndarray) -> PosedRoverBody:
        """The body with the head turned by R_rover_head (3, 3), head frame -> rover frame."""
        return PosedRoverBody(self, np.asarray(R_rover_head, dtype=np.float64))


class PosedRoverBody:
    """The rover body at one head pointing, with `EmbreeMesh`'s queries in the rover frame. Triangle ids
    number the static faces first, then the head's (as one mesh of both would)."""

    def __init__(self, meshes: RoverBodyMeshes, R_rover_head: np.ndarray) -> None:
        self._m = meshes
        self._R = R_rover_head
        n_head = meshes.head.face_normals @ R_rover_head.T
        self.face_normals = np.concatenate([meshes.static.face_normals, n_head])

    def _to_head(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # row vectors: v @ R is R^T v, rover frame -> head frame
        return (origins - self._m.pivot_rover_m) @ self._R, dirs @ self._R

    def first_hits(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As `EmbreeMesh.first_hits` (rover frame): the nearer of the static body's and the head's hits."""
        tri, t, uv = self._m.static.first_hits(origins, dirs)
        tri_h, t_h, uv_h = self._m.head.first_hits(*self._to_head(origins, dirs))
        head = (tri_h >= 0) & (t_h < t)
        if np.any(head):
            tri = np.where(head, tri_h + len(self._m.static.faces), tri)
            t = np.where(head, t_h, t)
            uv = np.where(head[:, None], uv_h, uv)
        return tri, t, uv

    def occluded(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """As `EmbreeMesh.occluded` (rover frame): the static body or the head along the rays."""
        blocked = self._m.static.occluded(origins, dirs)
        o_head, d_head = self._to_head(origins, np.asarray(dirs, dtype=np.float64))
        return blocked | self._m.head.occluded(o_head, d_head)
