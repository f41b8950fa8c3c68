"""Triangle meshes as bare arrays, and the primitives the simulator builds its rocks and rover from.

The renderer's Embree scenes need only a mesh's vertices and faces, so the simulator keeps its meshes
as `TriangleMesh` and builds its unit icosphere, boxes and cylinders here. trimesh, and the
scipy.spatial it pulls in, then never load in a dry-run, a render or a campaign worker (0.14 s of each
process's start, docs/measurements.md). `TriangleMesh.to_trimesh` gives a trimesh where a caller wants
its tools (the tests' independent ray queries). The primitives equal trimesh's own to the bit
(`tests/sim/test_triangle_mesh.py` compares them), so a scene built from them is the scene trimesh's
primitives give.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """vertices : (n, 3) float64 metres, in the frame its builder names; faces : (m, 3) int64 vertex
    indices, counter-clockwise seen from outside (outward normals)."""

    vertices: np.ndarray
    faces: np.ndarray

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=np.float64)
        f = np.asarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"a triangle mesh takes (n, 3) vertices and (m, 3) faces, not {v.shape} and {f.shape}")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3): the lower and upper corners of the axis-aligned box around the vertices."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def translated(self, offset_m: Sequence[float] | np.ndarray) -> TriangleMesh:
        """The mesh moved by offset_m (3,)."""
        return TriangleMesh(self.vertices + np.asarray(offset_m, dtype=np.float64).reshape(3), self.faces)

    def transformed(self, matrix: np.ndarray) -> TriangleMesh:
        """The mesh under a (4, 4) homogeneous rigid transform (points as homogeneous columns)."""
        m = np.asarray(matrix, dtype=np.float64)
        if m.shape != (4, 4):
            raise ValueError(f"a homogeneous transform is (4, 4), not {m.shape}")
        stacked = np.column_stack((self.vertices, np.ones(len(self.vertices))))
        return TriangleMesh(np.dot(m, stacked.T).T[:, :3], self.faces)

    def to_trimesh(self) -> Any:
        """The same mesh as a trimesh.Trimesh (unprocessed: vertices and faces as they are)."""
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)


def concatenate(parts: Sequence[TriangleMesh]) -> TriangleMesh:
    """One mesh of the parts, their vertices in order and each part's faces renumbered."""
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
    return TriangleMesh(np.concatenate([p.vertices for p in parts]),
                        np.concatenate([p.faces + int(o) for p, o in zip(parts, offsets[:-1], strict=True)]))


# The box's corners, vertex 4x + 2y + z at (x, y, z) in {0, 1}^3, and its twelve outward triangles.
_BOX_CORNERS = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
_BOX_FACES = np.array([[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
                       [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]], dtype=np.int64)


def box(extents_m: Sequence[float] | np.ndarray) -> TriangleMesh:
    """An axis-aligned box of extents_m (3,) centred on the origin."""
    v = _BOX_CORNERS - 0.5
    v *= np.asarray(extents_m, dtype=np.float64).reshape(3)
    return TriangleMesh(v, _BOX_FACES.copy())


def cylinder(radius_m: float, height_m: float, sections: int) -> TriangleMesh:
    """A closed cylinder about +Z centred on the origin, its side a prism of `sections` faces.

    Vertices: the bottom centre, the first edge's bottom and top, the top centre, then each further
    edge's bottom and top. Per section four triangles: the bottom cap's, the side's two, the top cap's.
    """
    if sections < 3:
        raise ValueError(f"a cylinder needs at least 3 sections, not {sections}")
    half = abs(float(height_m)) / 2.0
    theta = np.linspace(0.0, 2.0 * np.pi, sections + 1)[:-1]
    ring = np.column_stack((np.cos(theta), np.sin(theta))) * float(radius_m)
    v = np.empty((2 * sections + 2, 3))
    v[0] = (0.0, 0.0, -half)
    v[3] = (0.0, 0.0, half)
    bottom = np.r_[1, 4 + 2 * np.arange(sections - 1)]  # vertex index of each edge's bottom; its top is + 1
    v[bottom, :2] = ring
    v[bottom, 2] = -half
    v[bottom + 1, :2] = ring
    v[bottom + 1, 2] = half
    a, b = bottom, bottom + 1
    a2, b2 = np.roll(a, -1), np.roll(b, -1)
    zero, top = np.zeros(sections, np.int64), np.full(sections, 3)
    faces = np.stack([np.column_stack(c) for c in ((a, zero, a2), (a, a2, b), (b, a2, b2), (b, b2, top))],
                     axis=1).reshape(-1, 3)
    return TriangleMesh(v, faces)


# The regular icosahedron on the unit sphere: its vertices are (0, +-A, +-B) and its cyclic permutations
# (A, B the golden rectangle's sides, normalised), twelve, and its twenty faces.
_ICO_A, _ICO_B = 0.5257311121191336, 0.85065080835204
_ICOSAHEDRON_VERTICES = np.array([
    [-_ICO_A, _ICO_B, 0.0], [_ICO_A, _ICO_B, 0.0], [-_ICO_A, -_ICO_B, 0.0], [_ICO_A, -_ICO_B, 0.0],
    [0.0, -_ICO_A, _ICO_B], [0.0, _ICO_A, _ICO_B], [0.0, -_ICO_A, -_ICO_B], [0.0, _ICO_A, -_ICO_B],
    [_ICO_B, 0.0, -_ICO_A], [_ICO_B, 0.0, _ICO_A], [-_ICO_B, 0.0, -_ICO_A], [-_ICO_B, 0.0, _ICO_A]])
_ICOSAHEDRON_FACES = np.array([
    [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
    [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
    [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)


def _split_faces(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle into four at its edges' midpoints; the midpoints follow the vertices, one per edge,
    ordered by the edge's (higher, lower) vertex index."""
    edges = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, first, inverse = np.unique(edges[:, 1] * len(v) + edges[:, 0], return_index=True, return_inverse=True)
    mid = (v[edges[first, 0]] + v[edges[first, 1]]) / 2.0
    m = inverse.reshape(-1, 3) + len(v)  # the midpoints of edges (0, 1), (1, 2), (2, 0) of each face
    faces = np.column_stack([f[:, 0], m[:, 0], m[:, 2], m[:, 0], f[:, 1], m[:, 1],
                             m[:, 2], m[:, 1], f[:, 2], m[:, 0], m[:, 1], m[:, 2]]).reshape(-1, 3)
    return np.vstack([v, mid]), faces


def _onto_unit_sphere(v: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.dot(v * v, np.ones(3)))
    return v + (v / r[:, None]) * (1.0 - r)[:, None]


def icosphere(subdivisions: int) -> TriangleMesh:
    """The unit sphere as the icosahedron split `subdivisions` times, each split's midpoints pushed out to
    the sphere (20 * 4**subdivisions faces)."""
    if subdivisions < 0:
        raise ValueError(f"subdivisions must be 0 or more, not {subdivisions}")
    v, f = _ICOSAHEDRON_VERTICES.copy(), _ICOSAHEDRON_FACES.copy()
    for _ in range(int(subdivisions)):
        v, f = _split_faces(v, f)
        v = _onto_unit_sphere(v)
    if subdivisions == 0:
        v = _onto_unit_sphere(v)
    return TriangleMesh(v, f)
