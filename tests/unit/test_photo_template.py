"""``facewb photo-template``: a photo-points file the calibration reads, and its picture."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from workbench.cli.core import main
from workbench.datasets import resolve_model
from workbench.prepare.photos import fit_camera, read_photo_points
from workbench.view.render import read_png


@pytest.mark.parametrize("view", ["front", "side"])
def test_template_points_lie_where_an_orthographic_photo_shows_them(monkeypatch, capsys,
                                                                    tmp_path, view):
    out = tmp_path / f"{view}.json"
    monkeypatch.setattr(sys, "argv", ["facewb", "photo-template", "generic-a", "--view", view,
                                      "-o", str(out), "--size", "400x300"])
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code in (0, None), capsys.readouterr().err
    photo = read_photo_points(out)
    assert photo.view == view and photo.size == (400, 300) and photo.camera is None
    assert photo.image == f"{view}.png"
    assert read_png(tmp_path / f"{view}.png").shape == (300, 400, 3)
    # oracle: the points are one scaled orthographic projection of the model's points
    model = resolve_model("generic-a", None)
    ids = sorted(photo.points)
    X = np.array([model.position(i) for i in ids])
    cam = fit_camera(view, photo.uv(ids), X)
    np.testing.assert_allclose(cam.project(X), photo.uv(ids), atol=1e-6)
    assert ("2.1" in ids) and (("3.5" in ids) == (view == "front"))  # the chin; a pupil


def test_documented_example_reads():
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "docs" / "photo-points-example.json"
    photo = read_photo_points(example)
    assert photo.view == "front" and photo.size == (800, 800) and len(photo.points) == 9
    # its camera is the template picture's: the model's points project onto the listed pixels
    model = resolve_model("generic-a", None)
    ids = sorted(photo.points)
    uv = photo.camera.project(np.array([model.position(i) for i in ids]))
    np.testing.assert_allclose(uv, photo.uv(ids), atol=0.2)
