"""Triangulating the skin in its parameter domain around the opening bands.

The skin's parameter domain is the stereographic plane of
:func:`~.head.domain_to_direction` (conformal, so planar Delaunay triangles are
well shaped on the head). The bands of :mod:`.openings` are triangulated
already; the rest of the head, between the bands' outer rings and the neck
cut, is filled with sample points and triangulated with Delaunay:

* ``rows`` sampling (coarse, structured): rings of points around the vertical
  axis, alternate rings shifted by half a step, so the Delaunay triangles form
  regular strips;
* ``blue`` sampling (fine, irregular): dart throwing with a minimum distance
  that varies over the head (finer on the face), measured on the 3-D surface.

The bands' outer rings and the neck cut are kept as edges by keeping samples
out of the circles on those edges (Gabriel edges are Delaunay edges); the
triangulation is checked and samples are dropped until every such edge is in it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from facewb_datasets.facegen.head import HeadShape, domain_to_direction, radius
from scipy.spatial import Delaunay, cKDTree

from workbench.errors import ModelError


@dataclass(frozen=True)
class Sampling:
    """How densely and how regularly the skin outside the bands is sampled.

    Parameters
    ----------
    kind
        ``"rows"`` (structured strips) or ``"blue"`` (irregular blue noise).
    face
        Edge length (mm) on the face.
    back
        Edge length (mm) on the back and top of the head and on the neck.
    seed
        Random seed (``"blue"`` only).
    """

    kind: str
    face: float
    back: float
    seed: int = 0


def spacing(s: Sampling, d: np.ndarray) -> np.ndarray:
    """Wanted edge length (mm) along unit directions ``d`` (n, 3) from the head centre."""
    # the face: directions towards the front, from the chin to the hairline
    front = np.clip((d[:, 2] - 0.15) / 0.45, 0.0, 1.0)
    front = front * front * (3 - 2 * front)
    return s.back + (s.face - s.back) * front


def points_in_polygon(P: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Whether each point of ``P`` (n, 2) is inside the closed polygon ``poly`` (m, 2)."""
    x, y = P[:, 0][:, None], P[:, 1][:, None]
    x0, y0 = poly[:, 0][None, :], poly[:, 1][None, :]
    x1, y1 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (crosses & (x < xint)).sum(axis=1) % 2 == 1


def _scale(shape: HeadShape, w: np.ndarray) -> np.ndarray:
    """mm of skin per unit of domain length at ``w`` (the map is conformal)."""
    return radius(shape, domain_to_direction(w)) / (1.0 + (w**2).sum(axis=1) / 4.0)


def rows_samples(shape: HeadShape, s: Sampling, rho_max: float) -> np.ndarray:
    """Structured samples: rings around the vertical axis, down to polar angle ``rho_max``.

    Ring spacing follows the face edge length; along each ring the step is
    the local edge length (finer towards the face); odd rings are shifted by
    half a step.
    """
    out = []
    rho = 0.0
    k = 0
    az_fine = np.linspace(-np.pi, np.pi, 2049)
    while rho < rho_max:
        if rho == 0.0:
            out.append(np.zeros((1, 2)))
        else:
            d = np.stack([np.sin(rho) * np.sin(az_fine), np.full_like(az_fine, np.cos(rho)),
                          np.sin(rho) * np.cos(az_fine)], 1)
            r = radius(shape, d)
            density = r * np.sin(rho) / spacing(s, d)
            cum = np.concatenate([[0], np.cumsum(0.5 * (density[1:] + density[:-1])
                                                 * np.diff(az_fine))])
            n = max(3, int(round(cum[-1])))
            targets = (np.arange(n) + 0.5 * (k % 2)) * cum[-1] / n
            az = np.interp(targets, cum, az_fine)
            t = 2 * np.tan(rho / 2)
            out.append(np.stack([t * np.sin(az), t * np.cos(az)], 1))
        d0 = np.array([[0.0, np.cos(rho), np.sin(rho)]])
        rho += s.face / float(radius(shape, d0)[0])
        k += 1
    return np.concatenate(out)


@numba.njit(cache=True)
def _dart_throw(P, R, n_fixed, origin, cell, dims):
    """Accept points in order if no accepted point is closer than the mean of their radii.

    The first ``n_fixed`` points are always accepted. Grid hashing in 3-D.
    """
    n = len(P)
    head = -np.ones(dims[0] * dims[1] * dims[2], dtype=np.int64)
    nxt = -np.ones(n, dtype=np.int64)
    keep = np.zeros(n, dtype=np.bool_)
    rmax = R.max()
    reach = int(np.ceil(rmax / cell))
    for i in range(n):
        ci = np.empty(3, dtype=np.int64)
        for a in range(3):
            ci[a] = min(max(int((P[i, a] - origin[a]) / cell), 0), dims[a] - 1)
        ok = True
        if i >= n_fixed:
            for dx in range(-reach, reach + 1):
                gx = ci[0] + dx
                if gx < 0 or gx >= dims[0]:
                    continue
                for dy in range(-reach, reach + 1):
                    gy = ci[1] + dy
                    if gy < 0 or gy >= dims[1]:
                        continue
                    for dz in range(-reach, reach + 1):
                        gz = ci[2] + dz
                        if gz < 0 or gz >= dims[2]:
                            continue
                        j = head[(gx * dims[1] + gy) * dims[2] + gz]
                        while j >= 0:
                            lim = 0.5 * (R[i] + R[j])
                            d2 = 0.0
                            for a in range(3):
                                d2 += (P[i, a] - P[j, a]) ** 2
                            if d2 < lim * lim:
                                ok = False
                                break
                            j = nxt[j]
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
        if ok:
            keep[i] = True
            h = (ci[0] * dims[1] + ci[1]) * dims[2] + ci[2]
            nxt[i] = head[h]
            head[h] = i
    return keep


def blue_samples(shape: HeadShape, s: Sampling, fixed_w: np.ndarray, fixed_h: np.ndarray,
                 rho_max: float) -> np.ndarray:
    """Irregular samples: dart throwing on the surface, around already fixed points.

    Parameters
    ----------
    fixed_w
        (k, 2) domain points that are vertices already (band rings, the neck
        cut, feature points); samples keep their distance from them.
    fixed_h
        (k,) mm: the edge length wanted around each fixed point.
    rho_max
        Polar angle (radians from straight up) below which nothing is sampled.

    Returns
    -------
    (n, 2) new domain points.
    """
    rng = np.random.default_rng(s.seed)
    # candidates: uniform directions, thinned to the wanted density (~ 1/h^2)
    c = np.asarray(shape.centre, dtype=np.float64)
    n_cand = int(6 * 4 * np.pi * 100.0**2 / (0.87 * s.face**2) * 0.5)
    v = rng.normal(size=(n_cand, 3))
    d = v / np.linalg.norm(v, axis=1, keepdims=True)
    d = d[np.arccos(np.clip(d[:, 1], -1, 1)) < rho_max]
    h = spacing(s, d)
    d = d[rng.random(len(d)) < (s.face / h) ** 2]
    h = spacing(s, d)
    P = c + radius(shape, d)[:, None] * d
    fixed_d = domain_to_direction(fixed_w)
    fixed_P = c + radius(shape, fixed_d)[:, None] * fixed_d
    allP = np.concatenate([fixed_P, P])
    allR = np.concatenate([fixed_h, h])
    lo = allP.min(axis=0) - 1.0
    cell = float(s.face)
    dims = (np.ceil((allP.max(axis=0) + 1.0 - lo) / cell)).astype(np.int64) + 1
    keep = _dart_throw(allP, allR, len(fixed_P), lo, cell, dims)
    from facewb_datasets.facegen.head import direction_to_domain

    return direction_to_domain(d[keep[len(fixed_P):]])


def _edge_set(F: np.ndarray) -> set[tuple[int, int]]:
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E.sort(axis=1)
    return set(map(tuple, E.tolist()))


def fill(
    boundary_loops: list[np.ndarray],
    holes: list[np.ndarray],
    outer: np.ndarray,
    W: np.ndarray,
    n_fixed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Delaunay-triangulate the domain between the band edges and the neck cut.

    Parameters
    ----------
    boundary_loops
        Index arrays into ``W`` of closed loops whose edges must be kept
        (the bands' outer rings and the neck cut).
    holes
        Index arrays of the loops whose inside is left empty (the bands' outer
        rings: the bands fill them).
    outer
        Index array of the neck cut; triangles outside it are dropped.
    W
        (n, 2) domain points: the first ``n_fixed`` must be kept, the rest are
        samples that may be dropped to keep the loops' edges.

    Returns
    -------
    kept
        Indices of the points of ``W`` still used (all fixed ones first).
    faces
        (m, 3) triangles indexing ``W`` (not ``kept``).
    """
    needed = []
    for loop in boundary_loops:
        needed.append(np.stack([loop, np.roll(loop, -1)], 1))
    needed = np.concatenate(needed)
    alive = np.ones(len(W), dtype=bool)
    # Samples inside a hole or outside the cut are never needed.
    for h in holes:
        alive[n_fixed:] &= ~points_in_polygon(W[n_fixed:], W[h])
    alive[n_fixed:] &= points_in_polygon(W[n_fixed:], W[outer])
    for _ in range(20):
        idx = np.flatnonzero(alive)
        tri = Delaunay(W[idx])
        F = idx[tri.simplices]
        have = _edge_set(F)
        missing = [e for e in map(tuple, np.sort(needed, axis=1).tolist()) if e not in have]
        if not missing:
            break
        # drop the samples inside the diametral circles of the missing edges
        tree = cKDTree(W[idx])
        for a, b in missing:
            m = 0.5 * (W[a] + W[b])
            r = 0.5 * np.linalg.norm(W[a] - W[b]) * 1.05
            for j in tree.query_ball_point(m, r):
                if idx[j] >= n_fixed:
                    alive[idx[j]] = False
    else:
        raise ModelError(f"facegen: {len(missing)} band edges are missing from the "
                         f"triangulation: {missing}")
    cen = W[F].mean(axis=1)
    keep = points_in_polygon(cen, W[outer])
    for h in holes:
        keep &= ~points_in_polygon(cen, W[h])
    return np.flatnonzero(alive), F[keep]
