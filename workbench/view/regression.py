"""Screenshot regression: compare a rendered image with a committed baseline.

The workbench's own tests use it, and so can a plugin author's: render
deterministically (:mod:`workbench.view.render` fixes window size, camera, lights
and colours), then :func:`check_image` against a baseline PNG.

The error measure is VTK's ``vtkImageDifference`` as wrapped by
:func:`pyvista.compare_images` (the one pytest-pyvista uses): the mean over
pixels of a thresholded colour difference, tolerant of one-pixel shifts of
anti-aliased edges. :data:`DEFAULT_TOLERANCE` was chosen from measurements
on this project's images (400x300, a face with a scalar field): two renders
of the same scene give exactly 0; scaling the field by 2 % gives about 110,
moving the camera by one pixel about 260, another colour map over 4000
(``tests/plotting/test_regression_catches.py`` keeps these facts true).

On failure the new image and a diff image (absolute difference, amplified)
are written next to each other in ``failed_dir`` for review.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.view.render import read_png, write_png

#: Largest accepted error (pyvista.compare_images, vtkImageDifference based).
DEFAULT_TOLERANCE = 50.0


@dataclass(frozen=True)
class ImageCheck:
    """Outcome of one comparison."""

    name: str
    error: float
    tolerance: float
    baseline: Path
    new_image: Path | None = None
    diff_image: Path | None = None

    @property
    def passed(self) -> bool:
        return self.error <= self.tolerance

    def message(self) -> str:
        msg = f"{self.name}: image error {self.error:.2f} (tolerance {self.tolerance:g})"
        if self.new_image is not None:
            msg += f"; new image {self.new_image}, diff {self.diff_image}"
        return msg


def image_error(image: np.ndarray, baseline: np.ndarray) -> float:
    """vtkImageDifference error between two RGB arrays; ``inf`` if the sizes differ."""
    import pyvista as pv

    if image.shape != baseline.shape:
        return float("inf")

    def to_grid(a: np.ndarray):
        a = np.ascontiguousarray(a[::-1])
        g = pv.ImageData(dimensions=(a.shape[1], a.shape[0], 1))
        g.point_data["rgb"] = a.reshape(-1, a.shape[2])
        return g

    return float(pv.compare_images(to_grid(image), to_grid(baseline), use_vtk=True))


def diff_image(image: np.ndarray, baseline: np.ndarray, gain: float = 4.0) -> np.ndarray:
    """Amplified absolute difference, for people to look at."""
    d = np.abs(image.astype(np.int16) - baseline.astype(np.int16)) * gain
    return np.clip(d, 0, 255).astype(np.uint8)


def check_image(
    image: np.ndarray,
    baseline: str | Path,
    *,
    name: str | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    failed_dir: str | Path | None = None,
    reset: bool = False,
) -> ImageCheck:
    """Compare ``image`` with the baseline PNG; (re)write the baseline when ``reset``.

    A missing baseline counts as a failure (error ``inf``) unless ``reset``:
    baselines are created on purpose only.
    """
    baseline = Path(baseline)
    name = name or baseline.stem
    if reset:
        write_png(image, baseline)
        return ImageCheck(name, 0.0, tolerance, baseline)
    if not baseline.exists():
        err = float("inf")
        base = None
    else:
        base = read_png(baseline)
        err = image_error(image, base)
    if err <= tolerance or failed_dir is None:
        return ImageCheck(name, err, tolerance, baseline)
    failed_dir = Path(failed_dir)
    new_path = write_png(image, failed_dir / f"{name}.new.png")
    diff_path = None
    if base is not None and base.shape == image.shape:
        diff_path = write_png(diff_image(image, base), failed_dir / f"{name}.diff.png")
    return ImageCheck(name, err, tolerance, baseline, new_path, diff_path)
