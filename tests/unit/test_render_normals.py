"""The native normals filter that smooth shading draws from (``render.smooth_normals``).

Oracle: PyVista's own :meth:`pyvista.PolyData.compute_normals` with the settings its smooth
shading uses, run afresh on the moved mesh, including a mesh whose triangles are wound
inconsistently (the one-off consistency pass must give the same winding).
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.view import render


def _oracle(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    mesh = pv.PolyData(points, np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    return np.asarray(mesh.compute_normals(cell_normals=False, split_vertices=False)
                      .point_data["Normals"])


def _filter_normals(alg) -> np.ndarray:
    alg.Update()
    return np.asarray(pv.wrap(alg.GetOutput()).point_data["Normals"])


def _sphere_with_flipped_triangles(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    sphere = pv.Sphere(theta_resolution=24, phi_resolution=16).triangulate().clean()
    faces = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:].copy()
    flip = np.random.default_rng(seed).random(len(faces)) < 0.2
    faces[flip] = faces[flip][:, ::-1]
    return np.asarray(sphere.points, np.float64), faces


def test_normals_follow_moved_points_like_compute_normals():
    points, faces = _sphere_with_flipped_triangles()
    mesh = pv.PolyData(points.copy(), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    alg = render.smooth_normals(mesh)
    np.testing.assert_allclose(_filter_normals(alg), _oracle(points, faces), atol=1e-6)
    rng = np.random.default_rng(7)
    for _ in range(3):
        moved = points * (1 + 0.3 * rng.random((1, 3))) + 0.02 * rng.standard_normal(points.shape)
        mesh.points = moved
        np.testing.assert_allclose(_filter_normals(alg), _oracle(moved, faces), atol=1e-6)


def test_inconsistent_winding_is_made_consistent_once():
    points, faces = _sphere_with_flipped_triangles()
    mesh = pv.PolyData(points.copy(), np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    render.smooth_normals(mesh)
    wound = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    # the same triangles (as vertex sets), now wound one way: every edge is used once each way
    assert sorted(map(sorted, wound.tolist())) == sorted(map(sorted, faces.tolist()))
    edges = {e for a, b, c in wound for e in ((a, b), (b, c), (c, a))}
    assert all((b, a) in edges for a, b in edges)


def test_posed_render_unchanged_by_native_normals(tmp_path):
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
            mesh.points = posed[name]
        moved = render.snapshot(pl)
    finally:
        pl.close()
    fresh = render.model_image(model, (160, 120), vertices=posed)
    assert np.array_equal(moved, fresh)
