"""The screenshot comparison catches small real regressions and passes identical renders."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import blob_model

from workbench.view import render
from workbench.view.regression import DEFAULT_TOLERANCE, check_image, image_error


def field_image(model, scale: float = 1.0, cmap: str = "viridis", shift_px: float = 0.0):
    pl = render.make_plotter((400, 300))
    try:
        V = model.skin.vertices
        f = (V[:, 1] - V[:, 1].min()) / np.ptp(V[:, 1]) * scale
        render.add_model(pl, model, skin_scalars=f, cmap=cmap, clim=(0, 1),
                         show_scalar_bar=False)
        render.set_view(pl, model, "front")
        if shift_px:
            d = np.array([shift_px * model.size / 300, 0, 0])
            pl.camera.position = tuple(np.array(pl.camera.position) + d)
            pl.camera.focal_point = tuple(np.array(pl.camera.focal_point) + d)
        return render.snapshot(pl)
    finally:
        pl.close()


@pytest.fixture(scope="module")
def model():
    return blob_model()


@pytest.fixture(scope="module")
def reference(model):
    return field_image(model)


def test_identical_renders_are_identical(model, reference):
    assert image_error(field_image(model), reference) == 0.0


@pytest.mark.parametrize(
    "change",
    [dict(scale=1.02), dict(cmap="plasma"), dict(shift_px=1.0)],
    ids=["weights+2%", "colour-map", "camera-1px"],
)
def test_small_regressions_fail(model, reference, change, tmp_path):
    baseline = tmp_path / "baseline.png"
    check_image(reference, baseline, reset=True)
    result = check_image(field_image(model, **change), baseline, failed_dir=tmp_path / "failed")
    assert not result.passed and result.error > 2 * DEFAULT_TOLERANCE
    # the failure leaves the new image and a diff for review
    assert result.new_image.exists() and result.diff_image.exists()
    assert render.read_png(result.diff_image).max() > 0


def test_png_round_trip_is_exact(reference, tmp_path):
    render.write_png(reference, tmp_path / "x.png")
    np.testing.assert_array_equal(render.read_png(tmp_path / "x.png"), reference)


def test_missing_baseline_fails_unless_reset(reference, tmp_path):
    assert not check_image(reference, tmp_path / "none.png").passed
    assert check_image(reference, tmp_path / "none.png", reset=True).passed
    assert check_image(reference, tmp_path / "none.png").passed
