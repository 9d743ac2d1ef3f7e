"""The skin's inside, seen through an opening (mouth, neck), is drawn as a dark cavity.

Oracle: an open bowl seen from its open side shows only its inside. With the
winding outward, the pixels there are the cavity colour (dark red: red well
above green and blue, dim); wound the other way (``faces_outward`` False) the
inside is drawn like the outside, in the skin colour.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.model import FaceModel, FeaturePoint, Part
from workbench.view import render


def _bowl(flip: bool = False) -> FaceModel:
    s = pv.Sphere(radius=50.0, theta_resolution=48, phi_resolution=48).triangulate()
    V = np.asarray(s.points)
    F = np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    F = F[V[F].mean(axis=1)[:, 2] < 20.0]  # cut the cap facing +z: an opening to look into
    if flip:
        F = F[:, ::-1]
    skin = Part("skin", V, F, role="skin", color=(0.85, 0.7, 0.6))
    return FaceModel([skin], [FeaturePoint("7.1", position=(0.0, 0.0, 0.0))], name="bowl")


def _centre(model: FaceModel) -> np.ndarray:
    pl = render.make_plotter((200, 200))
    try:
        render.add_model(pl, model)
        pl.camera_position = [(0, 0, 300), (0, 0, 0), (0, 1, 0)]
        img = render.snapshot(pl)
    finally:
        pl.close()
    return img[90:110, 90:110].reshape(-1, 3).mean(axis=0) / 255.0


def test_faces_outward():
    assert render.faces_outward(_bowl().skin)
    assert not render.faces_outward(_bowl(flip=True).skin)


def test_the_inside_is_a_dark_cavity():
    r, g, b = _centre(_bowl())
    assert r > 1.5 * g and r > 1.5 * b and r < 0.45
    # Wound inward, nothing marks the inside: the skin colour shows (brighter, not red-dominant).
    r2, g2, b2 = _centre(_bowl(flip=True))
    assert g2 > 0.6 * r2 and r2 + g2 + b2 > 2 * (r + g + b)


def test_facing_points_do_not_depend_on_the_winding():
    """A skin wound inward (Greta's) labels the same points as the same skin wound outward."""
    from synthetic import blob_model

    m = blob_model(4)
    skin = m.skin
    inward = m.with_part(Part(skin.name, skin.vertices, skin.faces[:, ::-1], role="skin"))
    eye = np.array([0.0, 0.0, 500.0])
    ids = render.facing_feature_points(m, eye)
    assert ids and render.facing_feature_points(inward, eye) == ids
    # and only points on the camera's side of the head
    assert all(m.position(i)[2] > -1e-9 for i in ids if m.feature_point(i).part == "skin")
