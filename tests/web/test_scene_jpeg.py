"""scene.encode_jpeg: the picture sent to the page, checked against VTK's own JPEG writer
(the encoder it replaced) on a synthetic image, rows in the right order. The picture is
given as ``render.window_pixels`` reads it (top row first); VTK's writer gets the same
picture as image data (rows bottom first)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from workbench.app.scene import encode_jpeg


def _image(rgb: np.ndarray):
    """A vtkImageData holding ``rgb`` (rows top first, as seen), VTK's rows bottom first."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkImageData

    h, w, c = rgb.shape
    image = vtkImageData()
    image.SetDimensions(w, h, 1)
    scalars = numpy_to_vtk(np.ascontiguousarray(rgb[::-1]).reshape(-1, c), deep=True)
    image.GetPointData().SetScalars(scalars)
    return image


def _decode(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


@pytest.mark.parametrize("channels", [3, 4])
def test_encode_jpeg_matches_vtks_writer_top_row_first(channels):
    from vtkmodules.vtkIOImage import vtkJPEGWriter

    h, w = 48, 64
    y, x = np.mgrid[0:h, 0:w]
    rgb = np.stack([4 * x, 5 * y, np.full_like(x, 128)], axis=-1).astype(np.uint8)
    rgb[:8, :8] = (255, 0, 0)  # a red block at the top left of the picture as seen
    if channels == 4:
        rgb = np.concatenate([rgb, np.full((h, w, 1), 255, np.uint8)], axis=-1)
    image = _image(rgb)
    ours = _decode(encode_jpeg(rgb, quality=90))

    writer = vtkJPEGWriter()
    writer.SetInputData(image)
    writer.WriteToMemoryOn()
    writer.SetQuality(90)
    writer.Write()
    theirs = _decode(memoryview(writer.GetResult()).tobytes())

    assert ours.shape == (h, w, 3)
    assert np.abs(ours - theirs).mean() < 2.0
    red = np.array((255, 0, 0))
    # the red block where it was drawn, not mirrored to the bottom (JPEG blurs its edges)
    assert np.abs(ours[1:6, 1:6] - red).max() < 40
    assert np.abs(ours[-6:-1, 1:6] - red).max(axis=-1).min() > 100
    assert np.abs(ours - rgb[..., :3].astype(int)).mean() < 4.0
