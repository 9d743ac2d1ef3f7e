"""Screenshot regression on pytest-pyvista, against ``tests/plotting/baselines/``.

``image_regression(name, picture)`` checks a picture against
``tests/plotting/baselines/<name>.png`` through pytest-pyvista's
``verify_image_cache`` (its image cache is set here to the baselines folder,
its failed-image folder to ``tests/plotting/_failed/``: on a failure the new
picture is in ``_failed/errors/from_test/`` beside the baseline in
``from_cache/``). ``picture`` is the offscreen plotter showing the scene
(``workbench.view.render.layer_plotter``), which is closed after the check, or
an (h, w, 3) uint8 image already taken from one (``layer_image``).

Regenerate on purpose with pytest-pyvista's options: ``--reset_image_cache``
(``make baselines``: every picture the tests take) or ``--add_missing_images``
(only new ones); then look at every changed image.

The measure is pytest-pyvista's: :func:`pyvista.compare_images`, VTK's
``vtkImageDifference``, tolerant of one-pixel shifts of anti-aliased edges.
:data:`IMAGE_TOLERANCE` was chosen on this project's pictures (400x300, a face
with a scalar field): two renders of the same scene differ by exactly 0,
scaling the field by 2 % gives about 110, moving the camera by one pixel about
260, another colour map over 4000 (``test_regression_catches.py`` keeps these
facts true). pytest-pyvista's own default (500) would let a 2 % change pass.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent
BASELINES = HERE / "baselines"
FAILED = HERE / "_failed"

#: Largest accepted image error (pyvista.compare_images).
IMAGE_TOLERANCE = 50.0


def pytest_configure(config):
    # pytest-pyvista reads its folders from the command line, then the ini file; the
    # baselines keep their place and names whatever the command line says otherwise.
    if config.getoption("image_cache_dir", None) is None:
        config.option.image_cache_dir = str(BASELINES)
    if config.getoption("failed_image_dir", None) is None:
        config.option.failed_image_dir = str(FAILED)


class Snapshot:
    """An image already taken, shown to pytest-pyvista as the plotter it came from.

    ``VerifyImageCache`` asks a plotter for its window size, a screenshot (to
    write the cache or a failed image) and, to compare, anything
    :func:`pyvista.compare_images` reads: here the path of the image written
    losslessly as PNG (``render.write_png``, exact round trip).
    """

    def __init__(self, image: np.ndarray, folder: Path) -> None:
        from workbench.view.render import write_png

        self.image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
        self.window_size = (self.image.shape[1], self.image.shape[0])
        self.path = write_png(self.image, folder / "snapshot.png")
        self._before_close_callback = None

    def screenshot(self, filename=None, return_img: bool = True, **_):
        from workbench.view.render import write_png

        if filename is not None:
            write_png(self.image, Path(filename))
        return self.image

    def __fspath__(self) -> str:
        return str(self.path)

    def __str__(self) -> str:
        return str(self.path)


@pytest.fixture(scope="session")
def model_a():
    """generic-a, shared by the plugin tests (models are read-only)."""
    from workbench.datasets import resolve_model

    return resolve_model("generic-a")


@pytest.fixture(scope="session")
def session_a(model_a):
    """A session on generic-a with the default rig (path length along edges, smooth border),
    built once for all plugin tests."""
    from workbench.view.session import Session

    return Session.of(model_a)


@pytest.fixture
def image_regression(verify_image_cache, tmp_path):
    """``check(name, picture, tolerance=IMAGE_TOLERANCE)``: see the module docstring."""
    import pyvista as pv

    def check(name: str, picture, tolerance: float = IMAGE_TOLERANCE) -> None:
        # One named baseline per call (pytest-pyvista would name them after the test).
        verify_image_cache.test_name = name
        verify_image_cache.n_calls = 0
        verify_image_cache.error_value = tolerance
        verify_image_cache.warning_value = tolerance
        if isinstance(picture, pv.Plotter):
            try:
                verify_image_cache(picture)
            finally:
                picture.close()
        else:
            verify_image_cache(Snapshot(np.asarray(picture), tmp_path))

    return check
