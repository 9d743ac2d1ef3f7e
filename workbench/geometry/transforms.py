"""Small rigid-motion arithmetic shared by the readers and the animation engine."""

from __future__ import annotations

import math

import numpy as np


def rotation_matrix(axis: np.ndarray | tuple[float, float, float], angle: float) -> np.ndarray:
    """3x3 right-handed rotation by ``angle`` radians about ``axis`` (Rodrigues).

    ``axis`` need not be normalised; written with scalars because it runs several
    times per animation frame.
    """
    x, y, z = (float(a) for a in axis)
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])
