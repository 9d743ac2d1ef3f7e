"""Painted colours of a generated skin, and the seam of vertices along the hairline.

The skin's colours are per vertex (lips, brows, hair on a skin tone), and
a renderer interpolates them across each triangle. A colour edge that cuts
through triangles at random therefore shows them as a staircase, worst on
a coarse mesh. The hairline is the longest such edge, so it gets a *seam*:
vertices placed exactly on it (:func:`hairline_seam`, fixed points of the
triangulation), which take the halfway colour, with the transition about
one edge length wide on either side. The brows, shorter and softer, are
only blurred to at least the local edge length.

Lengths are millimetres, in the head's coordinates (:mod:`.head`).
"""

from __future__ import annotations

import numpy as np
from facewb_datasets.facegen.head import (
    HeadShape,
    direction_to_domain,
    domain_to_direction,
    ear_height,
    surface_points,
)
from facewb_datasets.facegen.triangulate import Sampling, spacing
from facewb_datasets.facegen.variants import Variant

#: Height (mm) of the hairline at the nape (the back of the head).
NAPE_Y = -5.0


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def hairline_height(fp: dict[str, np.ndarray], P: np.ndarray) -> np.ndarray:
    """Height y (mm) of the hairline at the azimuths of points ``P`` (n, 3).

    High on the forehead (11.1's height), down at the temples (below 11.3),
    over the ears and low at the nape; the azimuth is ``atan2(x, z)``.
    """
    a = np.abs(np.arctan2(P[:, 0], P[:, 2]))
    h_front = fp["11.1"][1]
    return np.interp(a, [0, 0.45, 0.8, 1.35, 1.75, np.pi],
                     [h_front, h_front - 4, fp["11.3"][1] - 5, 58, 30, NAPE_Y])


def on_ears(shape: HeadShape, P: np.ndarray) -> np.ndarray:
    """Whether skin points ``P`` (n, 3) are on an ear (no hair there)."""
    return (ear_height(shape.ear, P) + ear_height(shape.ear, P * [-1, 1, 1])) > 0.3


def _on_hairline(shape: HeadShape, fp: dict[str, np.ndarray], az: np.ndarray) -> np.ndarray:
    """Unit directions (from the head centre) at azimuths ``az`` whose skin points
    lie on the hairline: bisection down each meridian."""
    sa, ca = np.sin(az), np.cos(az)

    def dirs(rho: np.ndarray) -> np.ndarray:
        return np.stack([np.sin(rho) * sa, np.cos(rho), np.sin(rho) * ca], 1)

    lo = np.full(len(az), 0.05)
    hi = np.full(len(az), 2.6)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        P = surface_points(shape, dirs(mid))
        above = P[:, 1] > hairline_height(fp, P)
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return dirs(0.5 * (lo + hi))


def hairline_seam(shape: HeadShape, sampling: Sampling, fp: dict[str, np.ndarray],
                  keep_off: np.ndarray) -> np.ndarray:
    """Domain points along the hairline, about one edge length apart.

    Parameters
    ----------
    shape, sampling
        The head and its meshing (the edge length of :func:`~.triangulate.spacing`).
    fp
        Feature-point positions (mm) the hairline is drawn from (11.1, 11.3).
    keep_off
        (k, 3) mm: vertices placed already (feature points); seam points
        closer than 0.6 edge lengths to one are left out, and so are those on
        the ears.

    Returns
    -------
    (n, 2) domain points (:func:`~.head.direction_to_domain`).
    """
    # the hairline densely, then resampled by arc length at the local edge length
    az = np.linspace(-np.pi, np.pi, 1441)[:-1]
    d = _on_hairline(shape, fp, az)
    P = surface_points(shape, d)
    h = spacing(sampling, d)
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    steps = np.concatenate([[0.0], np.cumsum(seg / h)])
    n = max(8, int(round(steps[-1])))
    az_s = np.interp(np.arange(n) * steps[-1] / n, steps, np.concatenate([az, [np.pi]]))
    d = _on_hairline(shape, fp, az_s)
    P = surface_points(shape, d)
    h = spacing(sampling, d)
    ok = ~on_ears(shape, P)
    if len(keep_off):
        near = np.linalg.norm(P[:, None, :] - keep_off[None, :, :], axis=2).min(axis=1)
        ok &= near > 0.6 * h
    return direction_to_domain(d[ok])


def skin_colours(v: Variant, V: np.ndarray, W: np.ndarray, lip_ring: np.ndarray,
                 lip_red_ring: int, fp: dict[str, np.ndarray]) -> np.ndarray:
    """Per-vertex RGB of the skin: red lips, brows and hair painted on a skin tone.

    Parameters
    ----------
    v
        The model's parameters (colours, meshing).
    V, W
        (n, 3) skin vertices (mm) and (n, 2) their domain points.
    lip_ring, lip_red_ring
        Per vertex, its ring in the mouth band (-1 outside), and the ring of
        the outer lip contour: the rings inside it are red.
    fp
        Feature-point positions (mm): the brows follow 4.1-4.3-4.5, the
        hairline 11.1 and 11.3.

    Returns
    -------
    (n, 3) RGB in [0, 1].
    """
    col = v.colours
    rgb = np.tile(np.asarray(col.skin, dtype=np.float64), (len(V), 1))

    def paint(weight: np.ndarray, colour: tuple[float, float, float]) -> None:
        rgb[:] = rgb * (1 - weight[:, None]) + np.asarray(colour)[None, :] * weight[:, None]

    # lips: the mouth band's rings up to the outer lip contour
    paint(np.where((lip_ring >= 0) & (lip_ring < lip_red_ring), 1.0,
                   np.where(lip_ring == lip_red_ring, 0.5, 0.0)), col.lips)
    h = spacing(v.meshing.sampling, domain_to_direction(W))
    # brows: a band through 4.1 - 4.3 - 4.5 (and mirrored), thinning outwards,
    # blurred to at least the edge length (and then paler: the same amount of ink)
    x = np.abs(V[:, 0])
    p1, p3, p5 = fp["4.1"], fp["4.3"], fp["4.5"]
    xs = np.array([p1[0] - 2, p1[0], p3[0], p5[0], p5[0] + 2])
    ys = np.array([p1[1] - 1.5, p1[1], p3[1], p5[1], p5[1] - 1])
    yc = np.interp(x, xs, ys) - 1.5
    half = np.interp(x, [p1[0], p3[0], p5[0]], [3.8, 3.2, 1.6])
    soft = np.maximum(half, 1.1 * h)
    along = _smoothstep((x - p1[0] + 3.0) / 3.0) * _smoothstep((p5[0] + 3.0 - x) / 4.0)
    paint(_smoothstep(1.2 - np.abs(V[:, 1] - yc) / soft) * along * (V[:, 2] > 40)
          * np.sqrt(half / soft), col.brows)
    # hair: the seam vertices on the hairline get half, the others go over
    # within about one edge length
    wh = _smoothstep((V[:, 1] - hairline_height(fp, V)) / np.maximum(2.0, 1.0 * h) + 0.5)
    paint(np.where(on_ears(v.shape, V), 0.0, wh), col.hair)
    return np.clip(rgb, 0, 1)
