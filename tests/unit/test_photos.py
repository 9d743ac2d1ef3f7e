"""Two-photo calibration targets: camera geometry and recovery of a known model.

Oracles: the rendered image itself (the projected silhouette must match the
non-background pixels within 1.5 px) and the known 3D feature points of the
photographed model (recovered within 1e-9 of the face size when the sidecar
carries the camera, which render_photo writes exactly).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic import blob_model

from workbench.errors import ParseError, WorkbenchError
from workbench.prepare.photos import (
    OrthoCamera,
    PhotoPoints,
    fit_camera,
    read_photo_points,
    targets_from_photos,
    write_photo_points,
)
from workbench.view.photoshoot import render_photo


def _mask(png):
    import pyvista as pv

    img = pv.read(png)
    arr = np.asarray(img.point_data[img.point_data.keys()[0]])
    h, w = img.dimensions[1], img.dimensions[0]
    a = arr.reshape(h, w, -1)[::-1]  # VTK images start at the bottom row
    return (a[..., :3] < 250).any(-1)


@pytest.mark.parametrize("view", ["front", "side"])
def test_camera_matches_rendered_image(tmp_path, view):
    m = blob_model()
    ph = render_photo(m, view, tmp_path / f"{view}.png", size=(320, 240))
    ys, xs = np.nonzero(_mask(tmp_path / f"{view}.png"))
    uv = ph.camera.project(np.vstack([p.vertices for p in m.parts.values()]))
    assert abs(xs.min() - uv[:, 0].min()) < 1.5 and abs(xs.max() - uv[:, 0].max()) < 1.5
    assert abs(ys.min() - uv[:, 1].min()) < 1.5 and abs(ys.max() - uv[:, 1].max()) < 1.5


def test_camera_inverse_and_fit():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(20, 3)) * 50
    for view in ("front", "side"):
        cam = OrthoCamera(view, 2.5, 310.0, 402.0)
        uv = cam.project(X)
        got = fit_camera(view, uv, X)
        assert got.scale == pytest.approx(2.5) and got.u0 == pytest.approx(310.0)
        h = X[:, 0] if view == "front" else X[:, 2]
        np.testing.assert_allclose(cam.horizontal(uv), h, atol=1e-12)
        np.testing.assert_allclose(cam.vertical(uv), X[:, 1], atol=1e-12)


def test_recovers_photographed_model(tmp_path):
    m = blob_model(3)
    front = render_photo(m, "front", tmp_path / "front.png", size=(400, 400))
    side = render_photo(m, "side", tmp_path / "side.png", size=(400, 400))
    write_photo_points(front, tmp_path / "front.json")
    write_photo_points(side, tmp_path / "side.json")
    f2, s2 = read_photo_points(tmp_path / "front.json"), read_photo_points(tmp_path / "side.json")
    assert f2 == front and s2 == side
    targets, rep = targets_from_photos(f2, s2, prior=m)
    both = [i for i, src in rep.source.items() if src == "front+side"]
    assert len(both) >= 5
    for i in both:
        np.testing.assert_allclose(targets[i], m.position(i), atol=1e-9 * m.size)
    assert max(rep.y_disagreement.values()) < 1e-9 * m.size


def test_fitted_cameras_from_prior(tmp_path):
    """Without camera data the prior fixes scale and offsets: a prior that is the same face
    scaled and shifted gets back exactly its own feature points."""
    m = blob_model(4)
    front = render_photo(m, "front", tmp_path / "f.png", size=(400, 400))
    side = render_photo(m, "side", tmp_path / "s.png", size=(400, 400))
    strip = lambda p: PhotoPoints(p.view, p.size, p.points)  # noqa: E731
    prior = m.replace(parts=[p.with_vertices(p.vertices * 1.2 + [4.0, -3.0, 2.0],
                                             pivot=p.pivot * 1.2 + [4.0, -3.0, 2.0])
                             for p in m.parts.values()],
                      feature_points=[fp if fp.bound else
                                      type(fp)(fp.id, position=fp.position * 1.2 + [4, -3, 2])
                                      for fp in m.feature_points.values()])
    targets, rep = targets_from_photos(strip(front), strip(side), prior=prior)
    for i, src in rep.source.items():
        if src == "front+side":
            np.testing.assert_allclose(targets[i], prior.position(i), atol=1e-6 * m.size)


def test_bad_sidecars(tmp_path):
    p = tmp_path / "bad.json"
    cases = {
        "{": "valid JSON",
        json.dumps({"format": "other"}): "format",
        json.dumps({"format": "facewb-photo-points", "version": 1, "view": "top",
                    "size": [1, 1], "points": {"2.1": [0, 0]}}): "view",
        json.dumps({"format": "facewb-photo-points", "version": 1, "view": "front",
                    "size": [10, 10], "points": {"2.99": [0, 0]}}): "2.99",
        json.dumps({"format": "facewb-photo-points", "version": 1, "view": "front",
                    "size": [10, 10], "points": {"2.1": [0]}}): "2.1",
    }
    for text, fragment in cases.items():
        p.write_text(text)
        with pytest.raises(ParseError, match=fragment) as exc:
            read_photo_points(p)
        assert "bad.json" in str(exc.value)
    with pytest.raises(WorkbenchError, match="front and a side"):
        ph = PhotoPoints("front", (10, 10), {"2.1": (1.0, 2.0)})
        targets_from_photos(ph, ph, prior=blob_model())


def test_generic_b_from_its_own_photos_calibrates_generic_a(tmp_path):
    """The whole two-photo path on the generic faces: photos of generic-b -> targets ->
    generic-a calibrated onto them. Points both views see come back exactly (1e-9 of the
    face size); points only the front sees take their depth from the mirror partner, exact
    for a symmetric face (1e-6); the calibrated skin points land on the recovered targets."""
    from workbench.datasets import resolve_model
    from workbench.prepare.calibrate import calibrate

    a, b = resolve_model("generic-a"), resolve_model("generic-b")
    front = render_photo(b, "front", tmp_path / "front.png", size=(600, 600))
    side = render_photo(b, "side", tmp_path / "side.png", size=(600, 600))
    targets, rep = targets_from_photos(front, side, prior=a)
    for i, src in rep.source.items():
        tol = 1e-9 if src == "front+side" else 1e-6 if "mirror" in src else None
        if tol is not None:
            np.testing.assert_allclose(targets[i], b.position(i), atol=tol * b.size, err_msg=i)
    assert sum(src == "front+side" for src in rep.source.values()) >= 20
    # A profile shows the midline on its outline: nose tip, chin, lips, forehead come from
    # both views (not from the prior's depth).
    for i in ("9.3", "2.1", "2.10", "8.1", "8.2", "9.15", "11.1"):
        assert rep.source[i] == "front+side", i
    out, report = calibrate(a, targets)
    assert report.max_relative_residual < 1e-9
