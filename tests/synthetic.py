"""Synthetic models shared by several test modules (importable as ``synthetic``:
tests/conftest.py puts this folder on ``sys.path``)."""

from __future__ import annotations

import numpy as np

from workbench.model import FaceModel, FeaturePoint, Part
from workbench.mpeg4 import FEATURE_POINT_IDS


def blob_model(seed: int = 0, n_points: int = 40) -> FaceModel:
    """An ellipsoidal 'head' (skin), a small eyeball, feature points on random vertices."""
    import pyvista as pv

    rng = np.random.default_rng(seed)
    s = pv.Sphere(radius=1.0, theta_resolution=40, phi_resolution=30).triangulate()
    V = np.asarray(s.points) * np.array([70.0, 100.0, 60.0])
    F = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    eye = pv.Sphere(radius=12.0, center=(32.0, 25.0, 40.0), theta_resolution=12,
                    phi_resolution=12).triangulate()
    parts = [
        Part("skin", V, F, role="skin"),
        Part("eye_l", np.asarray(eye.points), np.asarray(eye.faces).reshape(-1, 4)[:, 1:],
             role="eyeball_l", pivot=(32.0, 25.0, 40.0)),
    ]
    ids = [i for i in FEATURE_POINT_IDS if i not in ("3.5", "7.1")]
    chosen = rng.choice(len(ids), n_points, replace=False)
    verts = rng.choice(len(V), n_points, replace=False)
    fps = [FeaturePoint(ids[c], "skin", int(v)) for c, v in zip(chosen, verts, strict=True)]
    fps.append(FeaturePoint("3.5", "eye_l", int(np.argmax(np.asarray(eye.points)[:, 2]))))
    fps.append(FeaturePoint("7.1", position=(0.0, -60.0, -10.0)))
    return FaceModel(parts, fps, name="blob", units="mm")


def grid_strip(nx: int, ny: int, h: float = 1.0, x0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat ``nx`` x ``ny`` grid of vertices ``h`` apart in the z = 0 plane, x from
    ``x0``, two triangles a cell wound counter-clockwise seen from +z: ``(V, F)``."""
    x, y = np.meshgrid(x0 + np.arange(nx) * h, np.arange(ny) * h)
    V = np.stack([x.ravel(), y.ravel().astype(float), np.zeros(x.size)], axis=1)
    F = []
    for j in range(ny - 1):
        for i in range(nx - 1):
            a = j * nx + i
            F += [(a, a + 1, a + nx + 1), (a, a + nx + 1, a + nx)]
    return V, np.array(F)

