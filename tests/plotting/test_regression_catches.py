"""The screenshot check (pytest-pyvista, IMAGE_TOLERANCE) catches small real regressions
and passes identical renders; a missing baseline fails unless added on purpose."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import IMAGE_TOLERANCE, Snapshot
from pytest_pyvista import VerifyImageCache
from pytest_pyvista.pytest_pyvista import RegressionError, RegressionFileNotFoundError
from synthetic import blob_model

from workbench.view import render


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


@pytest.fixture
def verifier(monkeypatch):
    """pytest-pyvista's checker on a cache folder of its own, at the project's tolerance
    (the class settings its ``verify_image_cache`` fixture would make)."""
    monkeypatch.setattr(VerifyImageCache, "image_format", "png", raising=False)
    monkeypatch.setattr(VerifyImageCache, "max_image_size", None, raising=False)

    def make(cache, failed=None, add=False):
        v = VerifyImageCache("field", cache, error_value=IMAGE_TOLERANCE,
                             warning_value=IMAGE_TOLERANCE, failed_image_dir=failed)
        v.add_missing_images = add
        return v

    return make


def test_identical_renders_are_identical(model, reference, tmp_path):
    import pyvista as pv

    a, b = Snapshot(reference, tmp_path / "a"), Snapshot(field_image(model), tmp_path / "b")
    assert pv.compare_images(str(a), str(b)) == 0.0


@pytest.mark.parametrize(
    "change",
    [dict(scale=1.02), dict(cmap="plasma"), dict(shift_px=1.0)],
    ids=["weights+2%", "colour-map", "camera-1px"],
)
def test_small_regressions_fail(model, reference, change, tmp_path, verifier):
    import pyvista as pv

    cache, failed = tmp_path / "cache", tmp_path / "failed"
    cache.mkdir()
    verifier(cache, add=True)(Snapshot(reference, tmp_path))  # the baseline
    changed = Snapshot(field_image(model, **change), tmp_path / "new")
    assert pv.compare_images(str(changed), str(cache / "field.png")) > 2 * IMAGE_TOLERANCE
    with pytest.raises(RegressionError, match="image regression error of 50"):
        verifier(cache, failed)(changed)
    # the failure leaves the new image beside the baseline for review
    assert (failed / "errors" / "from_test" / "field.png").exists()
    assert (failed / "errors" / "from_cache" / "field.png").exists()


def test_png_round_trip_is_exact(reference, tmp_path):
    render.write_png(reference, tmp_path / "x.png")
    np.testing.assert_array_equal(render.read_png(tmp_path / "x.png"), reference)


def test_missing_baseline_fails_unless_added(reference, tmp_path, verifier):
    cache = tmp_path / "cache"
    cache.mkdir()
    with pytest.raises(RegressionFileNotFoundError):
        verifier(cache)(Snapshot(reference, tmp_path))
    verifier(cache, add=True)(Snapshot(reference, tmp_path))
    verifier(cache)(Snapshot(reference, tmp_path))  # now it passes
    np.testing.assert_array_equal(render.read_png(cache / "field.png"), reference)
