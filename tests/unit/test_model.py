"""FaceModel / Part invariants that are not about reading files."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from workbench.model import Part


def _cap(centre, radius, keep_z):
    s = pv.Sphere(radius=radius, center=centre, theta_resolution=24,
                  phi_resolution=24).triangulate()
    V = np.asarray(s.points, np.float64)
    F = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    F = F[(V[F][:, :, 2] > centre[2] + keep_z).all(axis=1)]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[F]


@pytest.mark.parametrize("keep_z", [-20.0, 0.0, 6.0])  # whole sphere, half, a front cap
def test_an_eyeball_turns_about_its_sphere_centre(keep_z):
    centre = np.array([16.0, 10.0, 27.0])
    V, F = _cap(centre, 12.0, keep_z)
    eye = Part("eye", V, F, role="eyeball_l")
    np.testing.assert_allclose(eye.pivot, centre, atol=1e-6 * 12)
    if keep_z > 0:  # the cap's centroid is well in front: that would be the wrong pivot
        assert np.linalg.norm(V.mean(axis=0) - centre) > 5
    other = Part("cap", V, F, role="other")  # other roles keep the centroid
    np.testing.assert_allclose(other.pivot, V.mean(axis=0))
    given = Part("eye", V, F, role="eyeball_l", pivot=(1.0, 2.0, 3.0))
    np.testing.assert_array_equal(given.pivot, [1.0, 2.0, 3.0])


def test_a_non_spherical_eyeball_keeps_the_centroid():
    box = pv.Box(bounds=(0, 10, 0, 4, 0, 2)).triangulate().subdivide(2)
    V = np.asarray(box.points, np.float64)
    F = np.asarray(box.faces).reshape(-1, 4)[:, 1:]
    eye = Part("eye", V, F, role="eyeball_r")
    np.testing.assert_allclose(eye.pivot, V.mean(axis=0))
