"""The point normals smooth shading draws from (``render.smooth_normals``,
``workbench.view.normals``, kept up to date by ``textures.set_part_points``).

Oracle: PyVista's own :meth:`pyvista.PolyData.compute_normals` (VTK's ``vtkPolyDataNormals``)
with the settings its smooth shading uses, run afresh on the moved mesh, including a mesh
whose triangles are wound inconsistently (the one-off consistency pass must give the same
winding), and a brute-force sum over each vertex's triangles for degenerate cases.
"""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from workbench.view import render
from workbench.view.normals import vertex_normals
from workbench.view.textures import set_part_points


def _oracle(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    mesh = pv.PolyData(points, np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    return np.asarray(mesh.compute_normals(cell_normals=False, split_vertices=False)
                      .point_data["Normals"])


def _normals(mesh: pv.PolyData) -> np.ndarray:
    return np.asarray(mesh.point_data["Normals"])


def _sphere_with_flipped_triangles(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    sphere = pv.Sphere(theta_resolution=24, phi_resolution=16).triangulate().clean()
    faces = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:].copy()
    flip = np.random.default_rng(seed).random(len(faces)) < 0.2
    faces[flip] = faces[flip][:, ::-1]
    return np.asarray(sphere.points, np.float64), faces


def test_normals_follow_moved_points_like_compute_normals():
    points, faces = _sphere_with_flipped_triangles()
    mesh = pv.PolyData(points.copy(), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    assert render.smooth_normals(mesh) is mesh
    np.testing.assert_allclose(_normals(mesh), _oracle(points, faces), atol=1e-6)
    rng = np.random.default_rng(7)
    for _ in range(3):
        moved = points * (1 + 0.3 * rng.random((1, 3))) + 0.02 * rng.standard_normal(points.shape)
        set_part_points(mesh, moved)
        np.testing.assert_allclose(_normals(mesh), _oracle(moved, faces), atol=1e-6)


def test_inconsistent_winding_is_made_consistent_once():
    points, faces = _sphere_with_flipped_triangles()
    mesh = pv.PolyData(points.copy(), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    render.smooth_normals(mesh)
    wound = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    # the same triangles (as vertex sets), now wound one way: every edge is used once each way
    assert sorted(map(sorted, wound.tolist())) == sorted(map(sorted, faces.tolist()))
    edges = {e for a, b, c in wound for e in ((a, b), (b, c), (c, a))}
    assert all((b, a) in edges for a, b in edges)


def test_posed_render_unchanged_by_kept_normals(tmp_path):
    # A pose drawn through the filter equals the pose drawn on a fresh mesh (no stale normals).
    from workbench.animation.fap import frame_from_values
    from workbench.animation.rig import build_rig
    from workbench.datasets import resolve_model

    model = resolve_model("generic-a")
    posed = build_rig(model).pose(frame_from_values({"open_jaw": 500}))
    pl = render.make_plotter((160, 120))
    try:
        meshes = render.add_model(pl, model)
        render.set_view(pl, model)
        pl.render()
        for name, mesh in meshes.items():
            set_part_points(mesh, posed[name])
        moved = render.snapshot(pl)
    finally:
        pl.close()
    fresh = render.model_image(model, (160, 120), vertices=posed)
    assert np.array_equal(moved, fresh)


def test_vertex_normals_by_brute_force_with_degenerate_triangles():
    # each vertex: the normalised sum of its triangles' unit normals; a degenerate triangle
    # (two corners at one place, or all three on a line) adds nothing; a lone vertex gets 0
    rng = np.random.default_rng(11)
    points = rng.standard_normal((9, 3))
    points[7] = points[6]  # triangle (5, 6, 7) has two corners at one place
    points[8] = 0.5 * (points[0] + points[1])  # (0, 1, 8) on a line
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 3, 4], [5, 6, 7], [0, 1, 8], [2, 4, 5]])
    expected = np.zeros((10, 3))
    for tri in faces:
        a, b, c = points[tri]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) > 1e-12:
            expected[tri] += n / np.linalg.norm(n)
    length = np.linalg.norm(expected, axis=1, keepdims=True)
    expected = np.divide(expected, length, out=np.zeros_like(expected), where=length > 0)
    got = vertex_normals(np.vstack([points, [[9.0, 9.0, 9.0]]]), faces)
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected, atol=1e-6)
    assert not got[9].any()  # in no triangle


def test_vertex_normals_name_a_bad_corner():
    with pytest.raises(ValueError, match="outside the 3 points"):
        vertex_normals(np.zeros((3, 3)), np.array([[0, 1, 3]]))


def test_non_triangle_mesh_is_refused_clearly():
    quad = pv.PolyData(np.eye(4, 3), np.array([4, 0, 1, 2, 3]))
    with pytest.raises(ValueError, match="triangle meshes only"):
        render.smooth_normals(quad)
