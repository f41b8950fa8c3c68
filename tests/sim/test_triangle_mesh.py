"""The simulator's bare-array meshes: its primitives equal trimesh's to the bit (so every scene, rock and
rover body is the one trimesh's primitives give), and a render never loads trimesh."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

from tracker.mast import NavcamMast
from tracker.sim.rover_body import _AXLE_FROM_CYLINDER, RoverBody
from tracker.sim.triangle_mesh import TriangleMesh, box, concatenate, cylinder, icosphere


def _same(ours: TriangleMesh, theirs: trimesh.Trimesh) -> None:
    assert ours.vertices.dtype == np.float64 and ours.faces.dtype == np.int64
    np.testing.assert_array_equal(ours.vertices, np.asarray(theirs.vertices))
    np.testing.assert_array_equal(ours.faces, np.asarray(theirs.faces))


@pytest.mark.parametrize("subdivisions", [0, 1, 2, 3, 4, 5])
def test_icosphere_equals_trimesh(subdivisions: int) -> None:
    ours = icosphere(subdivisions)
    _same(ours, trimesh.creation.icosphere(subdivisions=subdivisions))
    assert len(ours.faces) == 20 * 4**subdivisions
    np.testing.assert_allclose(np.linalg.norm(ours.vertices, axis=1), 1.0, atol=1e-15)


@pytest.mark.parametrize("extents", [(1.0, 2.0, 3.0), (0.08, 0.30, 0.08), (0.123, 0.456, 0.789)])
def test_box_equals_trimesh(extents: tuple[float, float, float]) -> None:
    _same(box(extents), trimesh.creation.box(extents=extents))


@pytest.mark.parametrize("radius, height, sections", [(0.125, 0.16, 16), (0.03, 0.9, 12), (1.0, 2.0, 4),
                                                      (0.1, 0.2, 5), (0.2, -0.4, 7)])
def test_cylinder_equals_trimesh(radius: float, height: float, sections: int) -> None:
    _same(cylinder(radius, height, sections), trimesh.creation.cylinder(radius=radius, height=height,
                                                                        sections=sections))


def test_a_turned_and_moved_wheel_equals_trimesh() -> None:
    theirs = trimesh.creation.cylinder(radius=0.125, height=0.16, sections=16)
    theirs.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
    theirs.apply_translation((0.5, -0.4, 0.3))
    _same(cylinder(0.125, 0.16, 16).transformed(_AXLE_FROM_CYLINDER).translated((0.5, -0.4, 0.3)), theirs)


def test_primitives_are_closed_and_wound_outward() -> None:
    for mesh in (box((0.3, 0.2, 0.1)), cylinder(0.1, 0.3, 9), icosphere(2)):
        t = mesh.to_trimesh()
        assert t.is_watertight and t.is_winding_consistent
        assert t.volume > 0  # outward normals: a positive signed volume


def test_concatenate_renumbers_each_part_and_bounds_cover_all() -> None:
    a, b = box((1.0, 1.0, 1.0)), box((2.0, 2.0, 2.0)).translated((5.0, 0.0, 0.0))
    both = concatenate([a, b])
    np.testing.assert_array_equal(both.faces[len(a.faces):], b.faces + len(a.vertices))
    np.testing.assert_array_equal(both.vertices[both.faces[len(a.faces):]], b.vertices[b.faces])
    np.testing.assert_array_equal(both.bounds, [[-0.5, -1.0, -1.0], [6.0, 1.0, 1.0]])


def test_transformed_is_the_rigid_motion_and_its_inverse_undoes_it() -> None:
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.linalg.det(q))
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, (1.0, -2.0, 0.5)
    mesh = icosphere(1)
    moved = mesh.transformed(M)
    np.testing.assert_allclose(moved.vertices, mesh.vertices @ R.T + M[:3, 3], atol=1e-15)
    np.testing.assert_allclose(moved.transformed(np.linalg.inv(M)).vertices, mesh.vertices, atol=1e-14)


def test_malformed_arrays_are_refused_by_shape() -> None:
    with pytest.raises(ValueError, match=r"\(n, 3\) vertices and \(m, 3\) faces"):
        TriangleMesh(np.zeros((4, 2)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="at least 3 sections"):
        cylinder(1.0, 1.0, 2)
    with pytest.raises(ValueError, match="subdivisions must be 0 or more"):
        icosphere(-1)
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        box((1, 1, 1)).transformed(np.eye(3))


def test_rover_body_is_the_static_parts_and_the_head_in_one_mesh() -> None:
    body, mast = RoverBody(), NavcamMast()
    static = body.mesh_static(mast)
    # deck and panels (12 faces each), six wheels (64 each), the mast post (48)
    assert len(static.faces) == 2 * 12 + 6 * 64 + 48
    whole = body.mesh_rover(mast, 0.3, -0.2, static=static)
    assert len(whole.faces) == len(static.faces) + 12
    np.testing.assert_array_equal(whole.vertices[: len(static.vertices)], static.vertices)


def test_a_render_never_loads_trimesh() -> None:
    """The simulator's meshes are bare arrays: a scene, its renderer and a subframe pair load neither
    trimesh nor the scipy.spatial it pulls in (0.14 s of every dry-run's and campaign worker's start)."""
    code = textwrap.dedent("""
        import sys
        from tracker.sim.render import Renderer, look_at_target
        from tracker.sim.scene import load_scene
        scene = load_scene("default")
        r = Renderer(scene)
        T = scene.rover_start
        az, el = look_at_target(scene, T, r.mast)
        r.render_pair(T, az, el, subframe=((512.0, 512.0), (480.0, 512.0), 64), image_index=1)
        print(sorted(m for m in ("trimesh", "scipy.spatial") if m in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr
