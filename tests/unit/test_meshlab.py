"""pymeshlab measures against analytic cases."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.geometry.meshlab import hausdorff_distance, self_intersecting_faces


def _arrays(mesh):
    mesh = mesh.triangulate()
    return np.asarray(mesh.points, dtype=np.float64), np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]


def test_self_intersections_of_crossing_triangles():
    V = np.array([[0, 0, 0], [2, 0, 0], [1, 2, 0],             # triangle in z = 0
                  [1, 1, -1], [1, 1, 1], [1.2, -1, 0.1],        # pierces the first one
                  [5, 5, 5], [6, 5, 5], [5, 6, 5]], float)     # far away
    F = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    assert self_intersecting_faces(V, F).tolist() == [0, 1]


def test_closed_sphere_has_no_self_intersection():
    V, F = _arrays(pv.Sphere(theta_resolution=30, phi_resolution=20))
    assert self_intersecting_faces(V, F).size == 0


def test_hausdorff_between_concentric_spheres():
    """Radius 1.1 against radius 1.0: every point is 0.1 away, up to the tessellation of the
    target (chord sag of a 60x40 sphere, below 0.004)."""
    V, F = _arrays(pv.Sphere(radius=1.0, theta_resolution=60, phi_resolution=40))
    V2, F2 = _arrays(pv.Sphere(radius=1.1, theta_resolution=60, phi_resolution=40))
    d = hausdorff_distance(V2, F2, V, F)
    assert abs(d["max"] - 0.1) < 0.005 and abs(d["mean"] - 0.1) < 0.005
    assert hausdorff_distance(V, F, V, F)["max"] < 1e-9
