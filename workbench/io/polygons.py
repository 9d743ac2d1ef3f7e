"""Polygon faces to triangles, for every reader: fans for convex polygons, ear clipping else.

Format-neutral: a reader gives a ``coordIndex``-style array (polygons separated by ``-1``) and
the vertices (model units); it gets triangles in polygon order and counts of what was done,
for its notes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PolyStats", "triangulate"]


def _newell(P: np.ndarray) -> np.ndarray:
    """Newell normals of polygons ``P`` (m, k, 3) -> (m, 3), not normalised."""
    Q = np.roll(P, -1, axis=1)
    return np.stack([
        ((P[..., 1] - Q[..., 1]) * (P[..., 2] + Q[..., 2])).sum(1),
        ((P[..., 2] - Q[..., 2]) * (P[..., 0] + Q[..., 0])).sum(1),
        ((P[..., 0] - Q[..., 0]) * (P[..., 1] + Q[..., 1])).sum(1),
    ], axis=1)


def _is_convex(P: np.ndarray) -> np.ndarray:
    """(m,) whether each polygon of ``P`` (m, k, 3) has no reflex corner."""
    n = _newell(P)
    e = np.roll(P, -1, axis=1) - P
    turn = np.cross(e, np.roll(e, -1, axis=1))
    return ((turn * n[:, None, :]).sum(-1) >= 0).all(axis=1)


def _fan(P: np.ndarray) -> np.ndarray:
    """Fan triangles of index rows ``P`` (m, k) -> (m*(k-2), 3), per polygon in order."""
    m, k = P.shape
    j = np.arange(1, k - 1)
    tris = np.stack([np.broadcast_to(P[:, :1], (m, k - 2)), P[:, j], P[:, j + 1]], axis=2)
    return tris.reshape(-1, 3)


def _ear_clip(poly: list[int], V: np.ndarray) -> tuple[list[tuple[int, int, int]], bool]:
    """Triangulate one simple polygon by ear clipping in its Newell plane.

    Returns the triangles (winding as the polygon's) and whether it succeeded
    (``False``: no ear found, the rest was fanned: a self-intersecting outline).
    """
    P = V[poly]
    n = _newell(P[None])[0]
    norm = np.linalg.norm(n)
    if norm == 0.0:
        return [(poly[0], poly[i], poly[i + 1]) for i in range(1, len(poly) - 1)], False
    n = n / norm
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    xy = np.stack([P @ u, P @ w], axis=1)  # counter-clockwise seen along -n
    idx = list(range(len(poly)))
    tris: list[tuple[int, int, int]] = []

    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        found = False
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            A, B, C = xy[i0], xy[i1], xy[i2]
            if cross(A, B, C) <= 0:
                continue  # reflex or flat corner
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = xy[j]
                if cross(A, B, p) >= 0 and cross(B, C, p) >= 0 and cross(C, A, p) >= 0:
                    inside = True
                    break
            if inside:
                continue
            tris.append((poly[i0], poly[i1], poly[i2]))
            del idx[k]
            found = True
            break
        if not found:
            rest = [poly[i] for i in idx]
            tris += [(rest[0], rest[i], rest[i + 1]) for i in range(1, len(rest) - 1)]
            return tris, False
    tris.append(tuple(poly[i] for i in idx))
    return tris, True


@dataclass
class PolyStats:
    """What triangulating a file's polygons did (counts of polygons)."""

    degenerate: int = 0
    fanned: int = 0
    clipped: int = 0
    self_intersecting: int = 0


def triangulate(idx: np.ndarray, V: np.ndarray, stats: PolyStats) -> np.ndarray:
    """Triangles of a validated ``coordIndex`` array (``-1`` separators), in polygon order."""
    if len(idx) == 0:
        return np.zeros((0, 3), np.int64)
    if idx[-1] != -1:
        idx = np.append(idx, -1)
    sep = np.flatnonzero(idx == -1)
    starts = np.r_[0, sep[:-1] + 1]
    lengths = sep - starts
    ids: list[np.ndarray] = []  # polygon number of each triangle
    tris: list[np.ndarray] = []
    slow: list[int] = []
    for k in np.unique(lengths).tolist():
        sel = np.flatnonzero(lengths == k)
        if k < 3:
            stats.degenerate += len(sel) if k > 0 else 0  # k == 0: "-1 -1", no polygon
            continue
        P = idx[starts[sel, None] + np.arange(k)]
        distinct = (np.diff(np.sort(P, axis=1), axis=1) != 0).all(axis=1)
        if k == 3:
            good = distinct
        else:
            good = np.zeros(len(sel), bool)
            good[distinct] = _is_convex(V[P[distinct]])
            stats.fanned += int(good.sum())
        slow += sel[~good].tolist()
        ids.append(np.repeat(sel[good], k - 2))
        tris.append(_fan(P[good]))
    for s in slow:
        poly = idx[starts[s]:starts[s] + lengths[s]].tolist()
        # merge repeated consecutive corners (cyclically), keeping the first corner first
        merged = [poly[0]] + [v for prev, v in zip(poly[:-1], poly[1:], strict=True) if v != prev]
        while len(merged) > 1 and merged[-1] == merged[0]:
            merged.pop()
        if len(set(merged)) < 3:
            stats.degenerate += 1
            continue
        if len(merged) == 3:
            t = np.array([merged], dtype=np.int64)
        elif len(set(merged)) == len(merged) and _is_convex(V[merged][None])[0]:
            stats.fanned += 1
            t = _fan(np.array([merged], dtype=np.int64))
        else:
            clipped, ok = _ear_clip(merged, V)
            stats.clipped += 1
            stats.self_intersecting += not ok
            t = np.array(clipped, dtype=np.int64)
        ids.append(np.full(len(t), s))
        tris.append(t)
    if not tris:
        return np.zeros((0, 3), np.int64)
    order = np.argsort(np.concatenate(ids), kind="stable")
    return np.concatenate(tris).astype(np.int64)[order]
