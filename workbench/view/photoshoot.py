"""Pictures of a model as a calibration photo would show it, with their 2D feature points.

:func:`render_photo` renders a front or side view with an orthographic camera (the camera
model of :mod:`workbench.prepare.photos`) and returns the exact pixel positions of the
feature points that face the camera. Tests calibrate from such photos (a known answer);
:func:`write_photo_template` gives a user the same thing as a starting point for their own
photo: a labelled picture to see which point is which, and a photo-points file listing the
points that view shows (``facewb photo-template``, see docs/calibration.md).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from workbench.errors import FeaturePointError
from workbench.model import FaceModel
from workbench.mpeg4 import feature_point
from workbench.prepare.photos import OrthoCamera, PhotoPoints, write_photo_points
from workbench.view import render

__all__ = ["render_photo", "write_photo_template"]


def render_photo(
    model: FaceModel,
    view: str,
    path: str | Path,
    size: tuple[int, int] = (800, 800),
    labels: bool = False,
) -> PhotoPoints:
    """Render a front or side "photo" with an orthographic camera, and its 2D feature points.

    Parameters
    ----------
    model
        The model to photograph.
    view
        ``"front"`` or ``"side"`` (camera on +x, the face's left).
    path
        Output PNG (written atomically).
    size
        (width, height) pixels.
    labels
        Mark and name the feature points in the picture.

    Returns
    -------
    PhotoPoints
        The feature points facing the camera, in pixels (u right, v down), with the
        picture's camera (pixels per model unit and the principal point).
    """
    if view not in ("front", "side"):
        raise ValueError(f"photos are front or side views, not {view!r}")
    w, h = size
    pl = render.make_plotter(size)
    try:
        render.add_model(pl, model)
        render.set_view(pl, model, view)
        lo, hi = model.bounds
        centre = (lo + hi) / 2
        half_height = float(np.linalg.norm(hi - lo)) / 2 * 1.05
        pl.camera.parallel_projection = True
        pl.camera.parallel_scale = half_height
        eye = np.array(pl.camera.position)
        # A profile shows the midline points on its outline (nose tip, chin): their normals
        # are at right angles to the view, so a side photo keeps the midline to about 10
        # degrees past.
        ids = [i for i, c in render.facing_cosines(model, eye).items()
               if c > 0 or (view == "side" and c > -0.17 and feature_point(i).side == "M")]
        if labels:
            render.add_feature_point_labels(pl, model, ids)
        render.screenshot(pl, path)
    finally:
        pl.close()
    s = (h / 2) / half_height  # pixels per model unit
    # The focal point (box centre) projects to the image centre.
    hc = centre[0] if view == "front" else -centre[2]
    cam = OrthoCamera(view, s, w / 2 - s * hc, h / 2 + s * centre[1])
    uv = cam.project(np.array([model.position(i) for i in ids]))
    points = {i: (float(u), float(v)) for i, (u, v) in zip(ids, uv, strict=True)}
    return PhotoPoints(view, (w, h), points, cam, Path(path).name)


def write_photo_template(
    model: FaceModel, view: str, path: str | Path, size: tuple[int, int] = (800, 800)
) -> tuple[Path, Path]:
    """Write a photo-points template and the labelled picture it was made from.

    The picture (``path`` with the suffix ``.png``) shows the model as the view's photo
    would, every feature point marked and named. The template lists those points at their
    positions in the picture and names the picture as its ``image``, without a ``camera``
    (so that, once its points are moved onto a real photo and ``image`` and ``size`` name
    that photo, ``facewb calibrate`` fits the photo's own camera).

    Parameters
    ----------
    model
        The model whose feature points the template lists (it needs feature points).
    view
        ``"front"`` or ``"side"``.
    path
        The JSON file to write.
    size
        (width, height) of the picture, pixels.

    Returns
    -------
    (json path, png path)
    """
    if not model.feature_points:
        raise FeaturePointError(f"{model.provenance.source or model.name}: model "
                                f"{model.name!r} has no feature points to place on a photo")
    path = Path(path)
    picture = path.with_suffix(".png")
    photo = render_photo(model, view, picture, size, labels=True)
    write_photo_points(replace(photo, camera=None), path)
    return path, picture
