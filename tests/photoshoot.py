"""Test photos for the two-photo calibration (importable as ``photoshoot``: tests/conftest.py's
folder is on ``sys.path``).

:func:`render_photo` renders a model with an orthographic camera and returns the
exact pixel positions of its feature points, so that calibrating from the
photos has a known answer. It lives with the tests: the workbench never makes
its own photos, and rendering must not depend on calibration.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.model import FaceModel
from workbench.mpeg4 import feature_point
from workbench.prepare.photos import OrthoCamera, PhotoPoints
from workbench.view import render


def render_photo(
    model: FaceModel,
    view: str,
    path: str | Path,
    size: tuple[int, int] = (800, 800),
) -> PhotoPoints:
    """Render a front or side "photo" with an orthographic camera, and its 2D feature points.

    The picture is written to ``path`` and the returned
    :class:`workbench.prepare.photos.PhotoPoints` holds the exact pixel positions of the
    feature points that face the camera and the camera itself (write it with
    :func:`workbench.prepare.photos.write_photo_points`).

    Parameters
    ----------
    model
        The model to photograph.
    view
        ``"front"`` or ``"side"`` (camera on +x, the face's left).
    path
        Output PNG.
    size
        (width, height) pixels.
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
        render.screenshot(pl, path)
        eye = np.array(pl.camera.position)
    finally:
        pl.close()
    s = (h / 2) / half_height  # pixels per model unit
    # The focal point (box centre) projects to the image centre.
    hc = centre[0] if view == "front" else -centre[2]
    cam = OrthoCamera(view, s, w / 2 - s * hc, h / 2 + s * centre[1])
    # A profile shows the midline points on its outline (nose tip, chin): their normals are
    # at right angles to the view, so a side photo keeps the midline to about 10 degrees past.
    ids = [i for i, c in render.facing_cosines(model, eye).items()
           if c > 0 or (view == "side" and c > -0.17 and feature_point(i).side == "M")]
    uv = cam.project(np.array([model.position(i) for i in ids]))
    points = {i: (float(u), float(v)) for i, (u, v) in zip(ids, uv, strict=True)}
    return PhotoPoints(view, (w, h), points, cam, Path(path).name)
