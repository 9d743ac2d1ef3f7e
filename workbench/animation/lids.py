"""Eyelids that shut without folding: the lid weights kept monotone over a full closure.

The lid FAPs 19-22 move the lid margins 3.1-3.4 vertically by IRISD units; IRISD0 is the
height of the opening, so ``close_t_l_eyelid`` = 1024 brings 3.1 down to the lower lid
(:func:`workbench.animation.motion.motion` stops the two margins where they meet when a
frame asks for more). The rig spreads a margin's motion over its lid by the Sibson weights
of its column of ``W``. Where a lid's weight rises steeply towards the margin point (beside
the eye corners, where the margin is lower than 3.1 and the corner points pull the weight
down) a vertex below moves less than the vertex above it by more than they are apart, and
the triangle between them turns over: song folded 7 triangles per upper lid and 2 per lower
lid at 1024, with the other lid unmoved.

The fold has a closed form. Under a displacement ``d`` of the margin point, vertex ``k`` of
a triangle moves by ``w_k d``, and the triangle's normal becomes
``n0 + (w3 - w1) e1 x d + (w2 - w1) d x e2`` (``e1``, ``e2`` its edges from vertex 1): the
``d x d`` term vanishes, so ``n . n0`` is *affine* in both the travel and the weights. A
triangle keeps at least :data:`KEEP` of its orientation over every travel up to the full
closure ``d_max`` (the margin point reaching the other margin point's height) exactly when
one linear inequality in its three weights holds at ``d_max``. :func:`lid_corrections`
finds, once per rig, weights that satisfy every such inequality of the lid's triangles and
stay close to the rig's own (simultaneous projections onto the violated half-spaces, a
Cimmino iteration, from the rig's weights): the margin point keeps weight 1, vertices
outside the lid's region keep 0 (so the other lid still does not move). On song the
correction changes 13 weights of each upper lid by at most 0.023 and 4 of each lower lid
by at most 0.042. :func:`correct_lids` adds the difference times the margin point's
displacement in a pose. The rig's ``W`` (and the weight views, which show it) is left as
built; the correction applies to the pose only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from workbench.animation.followers import followers
from workbench.errors import FeaturePointError

__all__ = ["KEEP", "LIDS", "LidCorrection", "correct_lids", "lid_corrections"]

#: (lid margin point, the other lid's margin point).
LIDS: tuple[tuple[str, str], ...] = (("3.1", "3.3"), ("3.2", "3.4"), ("3.3", "3.1"),
                                     ("3.4", "3.2"))
#: Fraction of each triangle's neutral ``|n0|^2`` its normal keeps along ``n0`` at full
#: closure (0 would allow a triangle to lie flat).
KEEP = 0.05
#: Cimmino iterations at most, and the step's relaxation (1: the averaged projection;
#: up to 2 converges, faster).
MAX_ITERATIONS = 2000
RELAX = 1.5


@dataclass(frozen=True, eq=False)
class LidCorrection:
    """The weight correction of one lid margin point's column.

    Attributes
    ----------
    point
        The margin point (``"3.1"`` ...).
    column
        Its column in the rig's ``W`` (and row of a motion's displacement).
    vertices
        (n,) skin vertices whose weight changes.
    delta
        (n,) corrected minus rig weight.
    unmet
        Triangles whose inequality still fails after the iterations (0 when solved).
    direction
        (3,) unit vector: the correction applies to this component of the point's
        displacement only (the inner brows' squeeze, :mod:`workbench.animation.brows`);
        ``None`` for the whole displacement (the lids).
    """

    point: str
    column: int
    vertices: np.ndarray
    delta: np.ndarray
    unmet: int
    direction: np.ndarray | None = None

    def part_of(self, d: np.ndarray) -> np.ndarray:
        """The part of a displacement ``d`` (3,) that this correction applies to."""
        return d if self.direction is None else (d @ self.direction) * self.direction


def monotone_weights(P: np.ndarray, T: np.ndarray, M: sp.csr_matrix, w: np.ndarray,
                     free: np.ndarray, d: np.ndarray, keep: float = KEEP,
                     max_iterations: int = MAX_ITERATIONS) -> tuple[np.ndarray, int]:
    """Weights near ``w`` under which no triangle folds up to travel ``d``.

    Parameters
    ----------
    P, T
        (m, 3) neutral positions of the triangles' corners (model units) and (t, 3)
        triangles over them.
    M
        (m, n) sparse: corner weights from the skin weights (identity rows for the skin's
        own vertices; barycentric rows for a follower's vertices, which move as the skin
        point under them).
    w
        (n,) the rig's weights of one point (0 outside its region).
    free
        (n,) bool: the weights that may change (the point's own vertex and the vertices
        outside its region keep theirs).
    d
        (3,) the largest displacement of the point, model units; or (k, 3) the corners
        of a polygon of displacements (every travel inside it is then kept from
        folding: ``n . n0`` is affine in the travel).
    keep, max_iterations
        See :data:`KEEP`, :data:`MAX_ITERATIONS`.

    Returns
    -------
    weights : numpy.ndarray
        (n,) corrected weights.
    unmet : int
        Inequalities (triangle, travel) still failing (0 when every one holds).
    """
    return monotone_blocks(P, T, [(M, d)], w, free, keep, max_iterations)


def monotone_blocks(P: np.ndarray, T: np.ndarray, blocks, w: np.ndarray, free: np.ndarray,
                    keep: float = KEEP, max_iterations: int = MAX_ITERATIONS
                    ) -> tuple[np.ndarray, int]:
    """:func:`monotone_weights` for several motions of the same unknowns at once.

    ``blocks`` lists ``(M, d)``: the corners' weights along ``d`` are ``M @ w``. One block
    ``(M, d)`` is :func:`monotone_weights`; two points moving in opposite directions
    along one line (the inner brows squeezed towards each other) are one more block with
    ``w`` both points' weights stacked and ``M = [M1, -M2]``: their displacements are
    parallel, so the field is again one weight times one travel and ``n . n0`` affine.
    """
    x = np.array(w, dtype=np.float64)
    e1, e2 = P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]
    n0 = np.cross(e1, e2)
    Gs, bs = [], []
    # n . n0 is affine in the travel: holding at each corner of a polygon of travels, the
    # inequality holds over all of it (several rows per triangle, one per corner)
    for M, d in blocks:
        Gk, bk = _rows(e1, e2, n0, T, len(P), M, d, x, free, keep)
        Gs += Gk
        bs += bk
    G, b = sp.vstack(Gs).tocsr(), np.concatenate(bs)
    return _cimmino(G, b, x, free, max_iterations)


def _rows(e1, e2, n0, T, m, M, d, x, free, keep):
    """The inequalities ``G @ x[free] >= b`` of every triangle at each travel of ``d``."""
    Gs, bs = [], []
    for dk in np.atleast_2d(np.asarray(d, dtype=np.float64)):
        c3 = np.einsum("ij,ij->i", np.cross(e1, dk), n0)
        c2 = np.einsum("ij,ij->i", np.cross(np.broadcast_to(dk, e2.shape), e2), n0)
        # n . n0 = |n0|^2 + A . (corner weights); corner weights = M w: a row per triangle
        A = np.stack([-c2 - c3, c2, c3], axis=1)
        C = sp.csr_matrix((A.ravel(), (np.repeat(np.arange(len(T)), 3), T.ravel())),
                          shape=(len(T), m))
        Gk = (C @ M).tocsc()
        Gs.append(Gk[:, np.flatnonzero(free)].tocsr())
        bs.append((keep - 1.0) * (n0 * n0).sum(axis=1) - (C @ (M @ np.where(free, 0.0, x))))
    return Gs, bs


def _cimmino(G, b, x, free, max_iterations):
    """Simultaneous projections onto the violated half-spaces of ``G @ x[free] >= b``."""
    den = np.asarray(G.multiply(G).sum(axis=1)).ravel()
    rows = np.flatnonzero(den > 0)
    G, b, den = G[rows], b[rows], den[rows]
    xf = x[free]
    nz = (G != 0).astype(np.float64).T.tocsr()  # weight x triangle: which rows touch it
    unmet = 0
    for _ in range(max_iterations):
        viol = b - G @ xf
        bad = viol > 1e-12 * np.abs(b)
        unmet = int(bad.sum())
        if not unmet:
            break
        # each violated triangle's projection onto its half-space, averaged per weight
        step = G.T @ np.where(bad, viol / den, 0.0)
        hits = nz @ bad.astype(np.float64)
        xf = xf + RELAX * np.where(hits > 0, step / np.maximum(hits, 1.0), 0.0)
    x[free] = xf
    return x, unmet


def _corners(model, lid: np.ndarray) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix]:
    """Triangles that the lid's weights move: the skin's, then the followers' bound to it."""
    skin = model.skin
    V, F = skin.vertices, skin.faces
    n = len(V)
    in_lid = np.zeros(n, bool)
    in_lid[lid] = True
    Ps, Ts, Ms = [V], [F[in_lid[F].any(axis=1)]], [sp.identity(n, format="csr")]
    offset = n
    for bnd in followers(model):
        tri = F[bnd.triangles]  # (m, 3) skin vertices under each follower vertex
        if not in_lid[tri].any():
            continue
        part = model.parts[bnd.part]
        m = part.n_vertices
        Ps.append(part.vertices)
        Ms.append(sp.csr_matrix((bnd.bary.ravel(), (np.repeat(np.arange(m), 3), tri.ravel())),
                                shape=(m, n)))
        moved = in_lid[tri].any(axis=1)
        Ts.append(part.faces[moved[part.faces].any(axis=1)] + offset)
        offset += m
    return np.concatenate(Ps), np.concatenate(Ts), sp.vstack(Ms).tocsr()




def lid_corrections(rig) -> tuple[LidCorrection, ...]:
    """The lid weight corrections of ``rig``, one per lid margin point that moves skin.

    Full closure of a lid is its margin point travelling vertically to the other margin
    point's height. Computed once per rig, and kept on disk (:func:`rigcache.derived`).

    Parameters
    ----------
    rig
        A :class:`workbench.animation.rig.Rig`.

    Returns
    -------
    tuple of LidCorrection
        Only the points whose weights change.
    """
    from workbench.animation import rigcache

    return rigcache.derived(rig, "lids", _lid_corrections)  # a solve: kept, also on disk


def _lid_corrections(rig) -> tuple[LidCorrection, ...]:
    model, kin = rig.model, rig.kinematics
    skin = model.skin
    out = []
    for point, other in LIDS:
        fp = model.feature_points.get(point)
        if fp is None or not fp.bound or fp.part != skin.name or \
                other not in model.feature_points:
            continue
        try:
            j = kin.index(point)
        except FeaturePointError:
            continue
        gap = float(model.position(other)[1] - model.position(point)[1])
        if gap == 0.0:
            continue
        w = np.asarray(rig.W[:, [j]].toarray()).ravel()
        free = w != 0
        free[fp.vertex] = False
        if not free.any():
            continue
        P, T, M = _corners(model, np.flatnonzero(free))
        fixed, unmet = monotone_weights(P, T, M, w, free, np.array([0.0, gap, 0.0]))
        changed = np.flatnonzero(np.abs(fixed - w) > 1e-15)
        if len(changed):
            out.append(LidCorrection(point, j, changed, fixed[changed] - w[changed], unmet))
    return tuple(out)


def correct_lids(rig, posed: dict[str, np.ndarray], displacement: np.ndarray,
                 head: np.ndarray | None = None,
                 corrections: tuple[LidCorrection, ...] | None = None
                 ) -> dict[str, np.ndarray]:
    """``posed`` with the lid weight corrections of ``rig`` applied to the skin.

    Parameters
    ----------
    rig
        The rig that posed the face.
    posed
        Part name -> posed positions (``Rig.pose``), the head transform ``head``
        applied when it is given.
    displacement
        (K, 3) the motion's feature-point displacements, model units (head frame).
    head
        (4, 4) head transform applied to ``posed``, or ``None``.
    corrections
        The weight corrections to apply; ``None`` for :func:`lid_corrections` (the same
        sum serves the brows' corrections, :mod:`workbench.animation.brows`).

    Returns
    -------
    dict
        ``posed`` itself when no corrected lid point moves, else a new mapping with a
        new skin array.
    """
    if corrections is None:
        corrections = lid_corrections(rig)
    moving = [c for c in corrections if c.part_of(displacement[c.column]).any()]
    if not moving:
        return posed
    name = rig.model.skin.name
    S = np.array(posed[name], dtype=np.float64)
    R = np.eye(3) if head is None else head[:3, :3]
    for c in moving:
        S[c.vertices] += c.delta[:, None] * (R @ c.part_of(displacement[c.column]))
    out = dict(posed)
    out[name] = S
    return out
