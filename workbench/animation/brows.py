"""Inner brows that squeeze and lower without folding: their weights kept monotone.

``squeeze_l_eyebrow`` / ``squeeze_r_eyebrow`` (37, 38) move the inner brow points 4.1 / 4.2
horizontally towards the nose by ES units, and ``raise_l_i_eyebrow`` / ``raise_r_i_eyebrow``
(31, 32) vertically by ENS units. Frowns ask for a lot: VREng ``jag.fap`` frame 46 squeezes
by 213 ES and lowers by 255 ENS (13.9 mm in and 11 mm down on generic-b, whose inner brows
are 18.4 mm from the midline), Crystal TTVS ``7_basic_emotion.fap`` frame 0 by 220 ES and
180 ENS. Either squeeze alone folds nothing; together they fold 106 triangles on generic-b
(jag's values): each inner brow's weight reaches past the midline (0.42 on it, 0.25 at
3.9 mm beyond, slope about 0.04 per mm), so over the nose bridge the two opposite motions
add to a field whose slope times the travel exceeds 1 and the skin either side of the
midline crosses over.

The cure is the lids' (:mod:`workbench.animation.lids`): for one point's displacement ``d``
a triangle's ``n . n0`` is affine in ``d`` and in the point's weights, so keeping
:data:`~workbench.animation.lids.KEEP` of every triangle's orientation at the ends of a
travel keeps it over the whole travel. Two points moving towards each other along one
line make one weight field (``w41 - w42``) times one travel, so the pair is one more block
of the same inequalities (:func:`~workbench.animation.lids.monotone_blocks`, the brows
alone and together, solved at once). The travels are the face's own geometry, not the
standard's ranges (0.88 ES0 and 0.88 ENS0 either way, more than any face has room for):
squeezed :data:`SQUEEZE` of the way to the midline (the middle of 4.1 and 4.2), and
lowered down to the height of the upper lid margin below (:data:`LIDS`, jag's 11 mm alone
folded 31 triangles above the inner eye corners of generic-b) or raised as far. Each
correction applies to its own part of the brow's displacement (horizontal, vertical); a
squeeze and a lowering at once are bilinear in the two and not bounded by either. The
point's own vertex keeps weight 1 and every other feature point's vertex 0, so every FAP
still moves its feature point by exactly its value; ``W`` is left as built and the
difference is added in ``Rig.pose`` (:func:`~workbench.animation.lids.correct_lids` with
these corrections).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from workbench.animation.lids import LidCorrection, _corners, monotone_blocks
from workbench.animation.motion import BROWS_MEET
from workbench.errors import FeaturePointError

__all__ = ["BROWS", "brow_corrections"]

#: The inner brow points (left, right).
BROWS: tuple[str, str] = ("4.1", "4.2")
#: How far the squeeze is kept from folding: the inner brows brought this fraction of the
#: way to the midline (both at once; jag asks 0.76 of it on generic-b, 7_basic_emotion
#: 0.78). All the way would crush the skin between them to nothing; the motion stops the
#: brows there (:data:`workbench.animation.motion.BROWS_MEET`).
SQUEEZE = BROWS_MEET

#: The upper lid margins below the inner brows, and the fraction of the height between
#: brow and lid that the brows are kept from folding when lowered (or raised as far).
LIDS: tuple[str, str] = ("3.1", "3.2")
LOWER = 1.0



def brow_corrections(rig) -> tuple[LidCorrection, ...]:
    """The inner brows' weight corrections of ``rig`` (once per rig: :func:`rigcache.derived`).

    Parameters
    ----------
    rig
        A :class:`workbench.animation.rig.Rig`.

    Returns
    -------
    tuple of LidCorrection
        Per inner brow point whose weights change, one for the horizontal part of its
        displacement and one for the vertical part (``direction``); none on a model
        without both 4.1 and 4.2 bound to the skin, no vertical one without 3.1 and 3.2.
    """
    from workbench.animation import rigcache

    return rigcache.derived(rig, "brows", _brow_corrections)  # a solve: kept, also on disk


def _brow_corrections(rig) -> tuple[LidCorrection, ...]:
    model, kin = rig.model, rig.kinematics
    skin = model.skin
    fps = [model.feature_points.get(p) for p in BROWS]
    if any(fp is None or not fp.bound or fp.part != skin.name for fp in fps):
        return ()
    try:
        cols = [kin.index(p) for p in BROWS]
    except FeaturePointError:
        return ()
    half = 0.5 * float(model.position(BROWS[1])[0] - model.position(BROWS[0])[0])
    if half == 0.0:
        return ()
    w = np.asarray(rig.W[:, cols].toarray())  # (n, 2)
    free = w != 0  # other points' vertices have 0 here: they keep it (exact FAPs)
    for c, fp in enumerate(fps):
        free[fp.vertex, c] = False
    if not free.any():
        return ()
    P, T, M = _corners(model, np.flatnonzero(free.any(axis=1)))
    zero = sp.csr_matrix(M.shape)
    d = np.array([[SQUEEZE * half, 0.0, 0.0]])  # 4.1 towards the midline (4.2: -d)
    squeeze = [(sp.hstack([M, zero]).tocsr(), d),       # 4.1 squeezed alone
               (sp.hstack([zero, M]).tocsr(), -d),      # 4.2 alone
               (sp.hstack([M, -M]).tocsr(), d)]         # both towards each other
    out = list(_solved(P, T, squeeze, w, free, cols, np.array([1.0, 0.0, 0.0])))
    drop = LOWER * min(_lowering(model, p, lid) for p, lid in zip(BROWS, LIDS, strict=True))
    if drop > 0:
        d = np.array([[0.0, -drop, 0.0], [0.0, drop, 0.0]])  # lowered and raised as far
        vertical = [(sp.hstack([M, zero]).tocsr(), d), (sp.hstack([zero, M]).tocsr(), d),
                    (sp.hstack([M, M]).tocsr(), d)]  # both the same way
        out += _solved(P, T, vertical, w, free, cols, np.array([0.0, 1.0, 0.0]))
    return tuple(out)


def _lowering(model, point: str, lid: str) -> float:
    """How far below ``point`` the lid margin ``lid`` lies (0 without it), model units."""
    if lid not in model.feature_points:
        return 0.0
    return max(0.0, float(model.position(point)[1] - model.position(lid)[1]))


def _solved(P, T, blocks, w, free, cols, direction) -> list[LidCorrection]:
    """Both brows' weights solved together for ``blocks``: their corrections along
    ``direction``."""
    n = len(w)
    x, unmet = monotone_blocks(P, T, blocks, w.T.ravel(), free.T.ravel())
    fixed = x.reshape(2, n).T
    out = []
    for c, p in enumerate(BROWS):
        changed = np.flatnonzero(np.abs(fixed[:, c] - w[:, c]) > 1e-15)
        if len(changed):
            out.append(LidCorrection(p, cols[c], changed, fixed[changed, c] - w[changed, c],
                                     unmet, direction=direction))
    return out
