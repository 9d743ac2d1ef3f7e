"""Untangling: remove the folds a deformation left, without moving its constrained vertices.

Scattered-data interpolation (Sibson coordinates, RBF) is only C0 at its sites
and mixes sites that are close in space but far apart on the surface (upper and
lower lip), so where targets crowd together a few triangles can turn over. This
module replaces the displacement of the vertices around each flipped triangle
by the **biharmonic** field (``Δ²d = 0``, libigl's ``harmonic`` with k = 2 on
the rest mesh) that matches the deformation on the surrounding rings and at the
constrained vertices (feature points). Biharmonic rather than harmonic: a
harmonic field pinned at isolated points makes spikes there and folds more;
the biharmonic one is smooth through them.

The patch starts at the flipped triangles' vertices grown by ``rings`` rings and
grows by one ring per round while folds remain, up to ``max_rounds``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from workbench.errors import ModelError
from workbench.geometry.regions import vertex_adjacency
from workbench.geometry.topology import flipped_faces_against


@dataclass(frozen=True)
class UntangleReport:
    """What :func:`untangle` did.

    Attributes
    ----------
    flipped_before, flipped_after
        Triangles turned over against the rest mesh before and after.
    moved
        Vertices whose displacement was replaced.
    max_change
        Largest change of a vertex position (model units).
    rounds
        Patches solved.
    """

    flipped_before: int
    flipped_after: int
    moved: int
    max_change: float
    rounds: int

    def as_dict(self) -> dict:
        return {"flipped_before": self.flipped_before, "flipped_after": self.flipped_after,
                "moved": self.moved, "max_change": self.max_change, "rounds": self.rounds}


def _grow(sel: np.ndarray, A: sp.csr_matrix, rings: int) -> np.ndarray:
    for _ in range(rings):
        sel = sel | ((A @ sel.astype(np.float64)) > 0)
    return sel


def untangle(
    rest: np.ndarray,
    deformed: np.ndarray,
    faces: np.ndarray,
    fixed: np.ndarray,
    orientation: np.ndarray | None = None,
    rings: int = 2,
    max_rounds: int = 8,
) -> tuple[np.ndarray, UntangleReport]:
    """Replace the displacement around flipped triangles by a smooth biharmonic patch.

    Parameters
    ----------
    rest
        (n, 3) rest positions the patch is solved on (e.g. the generic skin after
        the global similarity), model units.
    deformed
        (n, 3) deformed positions, same units.
    faces
        (m, 3) int triangles.
    fixed
        (n,) bool: vertices that must not move (feature points).
    orientation
        (n, 3) positions whose triangle normals define "not flipped" (default
        ``rest``; pass the unaligned original when ``rest`` is rotated, it gives
        the same answer for a proper similarity).
    rings
        Rings around the flipped triangles in the first patch.
    max_rounds
        Patches to try, each one ring wider, before giving up.

    Returns
    -------
    (untangled (n, 3) positions, :class:`UntangleReport`). Folds that the fixed
    vertices force (e.g. two fixed points in swapped order) stay, and
    ``flipped_after`` says how many.
    """
    import igl

    X0 = np.asarray(rest, np.float64)
    X1 = np.asarray(deformed, np.float64)
    F = np.asarray(faces, np.int64)
    fixed = np.asarray(fixed, bool)
    if X0.shape != X1.shape or X0.ndim != 2 or X0.shape[1] != 3 or fixed.shape != (len(X0),):
        raise ModelError(f"untangle needs matching (n, 3) positions and an (n,) mask, got "
                         f"{X0.shape}, {X1.shape}, {fixed.shape}")
    ref = X0 if orientation is None else np.asarray(orientation, np.float64)
    n = len(X0)
    A = vertex_adjacency(F, n)
    D = X1 - X0
    before = len(flipped_faces_against(ref, X1, F))
    best, best_flips = D.copy(), before
    rounds = 0
    flips = flipped_faces_against(ref, X0 + D, F)
    while len(flips) and rounds < max_rounds:
        seed = np.zeros(n, bool)
        seed[F[flips].ravel()] = True
        free = _grow(seed, A, rings + rounds) & ~fixed
        # Two rings of known vertices around the patch: a biharmonic solve needs
        # both value and slope at its border to join the field smoothly.
        sub = _grow(free, A, 2)
        Fs = F[sub[F].all(axis=1)]
        verts = np.unique(Fs)
        local = np.full(n, -1, np.int64)
        local[verts] = np.arange(len(verts))
        known = np.flatnonzero(~free[verts]).astype(np.int64)
        rounds += 1
        if len(known) == 0 or len(known) == len(verts):
            break
        trial = best.copy()
        trial[verts] = igl.harmonic(X0[verts], local[Fs], known, np.ascontiguousarray(
            best[verts][known]), 2)
        flips = flipped_faces_against(ref, X0 + trial, F)
        if len(flips) < best_flips:
            best, best_flips = trial, len(flips)
        else:
            flips = flipped_faces_against(ref, X0 + best, F)
    out = X0 + best
    change = np.linalg.norm(out - X1, axis=1)
    return out, UntangleReport(before, best_flips, int((change > 0).sum()),
                               float(change.max(initial=0.0)), rounds)
