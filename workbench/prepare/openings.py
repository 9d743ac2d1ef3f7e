"""Eye corners from the eye openings: the feature points the lids need, derived from the mesh.

The rig keeps an upper-lid FAP off the lower lid by the eye corners (3.7/3.11 on the
left eye, 3.8/3.12 on the right): they bound the lid points' topological cells, so a walk
from 3.1 to the lower lid must pass a corner, where the corner is nearer
(:func:`workbench.animation.influence.cell_rule`). Many heads come without them (song.fdp
gives 3.1-3.6 only), and then closing an upper lid drags the lower lid and folds the skin.
The openings are in the mesh: each eye is a boundary loop of the skin through its lid
points. This module finds that loop and binds the missing corners to its two ends.

Finding the opening
-------------------
For one eye, the loop is the skin boundary loop whose centroid is nearest to the middle of
the lid-margin points (3.1 and 3.3 on the left, 3.2 and 3.4 on the right), among the loops
that are smaller than the face (extent at most :data:`MAX_EXTENT` of the face size: a face
mask's outer rim is not an eye) and whose centroid is within :data:`NEAR_EYE` loop extents
of that middle. The loop need not pass through the lid points: modellers often roll the
lid skin into the socket and leave the hole behind the visible margin (song's lies 9 units
behind 3.1). The loop is then split at its ends: the two loop vertices farthest apart
along the lid line's normal in the loop's plane (the plane's normal is the loop's
direction of least spread). The end farther from the midline (larger ``|x|``) is the outer
one. When the lid points lie on the loop (within one mean loop edge: the hole is the lid
margin, as on our generic faces) the ends are the corners. When the hole lies behind the
margin, the corners are found on the lids' surface beside each end (:func:`_canthus`). A
corner the model already has is kept as given.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from workbench.geometry import topology
from workbench.model import FaceModel, FeaturePoint

__all__ = ["EYES", "NEAR_EYE", "MAX_EXTENT", "EyeOpening", "eye_openings", "with_eye_corners"]

#: Per eye: (upper lid margin, lower lid margin, outer corner, inner corner).
EYES: dict[str, tuple[str, str, str, str]] = {
    "left": ("3.1", "3.3", "3.7", "3.11"),
    "right": ("3.2", "3.4", "3.12", "3.8"),
}
#: A loop is an eye's opening when its centroid is within this many of its extents of the
#: middle of the eye's lid points.
NEAR_EYE = 0.5
#: Slack, in mean edges, of a walk through the corner over the shortest one (:func:`_canthus`).
SLACK = 1.0
#: An eye opening spans at most this fraction of the face size.
MAX_EXTENT = 0.4


@dataclass(frozen=True, eq=False)
class EyeOpening:
    """The boundary loop of one eye opening and its split into lids.

    Attributes
    ----------
    eye
        ``"left"`` or ``"right"``.
    loop
        Skin vertex indices of the loop, in boundary order.
    outer, inner
        Skin vertex indices of the loop's outer and inner end.
    upper, lower
        Loop vertices strictly between the loop's ends on the upper lid's side
        (the one holding the upper lid point) and on the lower lid's.
    outer_corner, inner_corner
        Skin vertices of the eye's corners on the lids' surface (see
        :func:`_canthus`); where the loop comes to the front they are its ends.
    """

    eye: str
    loop: np.ndarray
    outer: int
    inner: int
    upper: np.ndarray
    lower: np.ndarray
    outer_corner: int
    inner_corner: int


def _arcs(loop: np.ndarray, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """The two open arcs of a cyclic ``loop`` between positions ``a`` and ``b``."""
    n = len(loop)
    i, j = sorted((a, b))
    one = loop[i + 1:j]
    other = np.concatenate([loop[j + 1:], loop[:i]]) if n else loop
    return one, other


def _opening(model: FaceModel, eye: str, loops: list[np.ndarray]) -> EyeOpening | None:
    up_id, low_id, outer_id, inner_id = EYES[eye]
    skin = model.skin
    fps = model.feature_points
    ups, lows = fps.get(up_id), fps.get(low_id)
    if ups is None or lows is None or ups.part != skin.name or lows.part != skin.name:
        return None
    V = skin.vertices
    up, low = V[ups.vertex], V[lows.vertex]
    mid = 0.5 * (up + low)
    best, best_d = None, np.inf
    for lp in loops:
        P = V[lp]
        extent = float(np.linalg.norm(np.ptp(P, axis=0)))
        if len(lp) < 4 or extent > MAX_EXTENT * model.size:
            continue
        d = float(np.linalg.norm(P.mean(axis=0) - mid))
        if d <= NEAR_EYE * extent and d < best_d:
            best, best_d = lp, d
    if best is None:
        return None
    P = V[best]
    centre = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - centre, full_matrices=False)
    normal = vt[2]
    across = np.cross(up - low, normal)
    if not np.linalg.norm(across) > 0:
        return None
    axis = across / np.linalg.norm(across)
    t = (P - centre) @ axis
    ends = (int(np.argmax(t)), int(np.argmin(t)))
    side = 1.0 if eye == "left" else -1.0  # +x is the face's left
    k_out, k_in = sorted(ends, key=lambda k: -side * P[k, 0])
    one, other = _arcs(best, k_out, k_in)
    iu = int(np.argmin(np.linalg.norm(V[best] - up, axis=1)))
    upper, lower = (one, other) if best[iu] in one else (other, one)
    edge = float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).mean())
    on_margin = max(float(np.linalg.norm(P - up, axis=1).min()),
                    float(np.linalg.norm(P - low, axis=1).min())) <= edge
    if on_margin:  # the hole is the lid margin: its ends are the corners
        outer, inner = int(best[k_out]), int(best[k_in])
    else:  # the hole lies behind the margin: find the corners on the lids' surface
        outer, inner = (_canthus(skin.vertices, skin.faces, ups.vertex, lows.vertex,
                                 int(best[k]), centre, axis) for k in (k_out, k_in))
    return EyeOpening(eye, best, int(best[k_out]), int(best[k_in]), upper, lower, outer,
                      inner)


def _canthus(V: np.ndarray, F: np.ndarray, up: int, low: int, end: int, centre: np.ndarray,
             axis: np.ndarray) -> int:
    """The vertex where the lid margins meet beside one end of the opening.

    The shortest walk over the skin from the upper to the lower lid point round that end
    of the hole passes the corner of the eye on the lids' surface: among the vertices
    near the end (within half the loop-end's distance to the centre, on its side), those
    on that walk (``d_up + d_low`` within one mean edge of its minimum) are the candidates,
    and the one farthest out along the eye's axis is the corner.
    """
    from workbench.geometry.regions import edge_distance, mean_edge_length

    sign = 1.0 if (V[end] - centre) @ axis > 0 else -1.0
    reach = float(np.linalg.norm(V[end] - centre))
    t = sign * ((V - centre) @ axis)
    near = np.flatnonzero((np.linalg.norm(V - V[end], axis=1) <= 0.5 * reach)
                          & (t >= 0.5 * t[end]))
    d = edge_distance(V, F, [up, low], max_distance=4.0 * reach)
    s = d[0, near] + d[1, near]
    ok = np.isfinite(s)
    if not ok.any():
        return end
    near, s = near[ok], s[ok]
    cand = near[s <= s.min() + SLACK * mean_edge_length(V, F)]
    return int(cand[np.argmax(t[cand])])


def eye_openings(model: FaceModel) -> dict[str, EyeOpening]:
    """The eye openings of ``model``'s skin, by eye (an eye without one is absent).

    Parameters
    ----------
    model
        A face whose lid-margin points (3.1-3.4) are bound to its skin.

    Returns
    -------
    dict
        ``"left"`` / ``"right"`` -> :class:`EyeOpening`.
    """
    loops = topology.boundary_loops(model.skin.faces)
    out = {}
    for eye in EYES:
        op = _opening(model, eye, loops)
        if op is not None:
            out[eye] = op
    return out


def with_eye_corners(model: FaceModel) -> FaceModel:
    """``model`` with the eye corners it lacks bound to the ends of its eye openings.

    The new points are flagged ``"derived"`` and a provenance note names them. A model
    that has its corners, or whose eyes have no opening in the mesh (a closed slit, lid
    points off the loop), is returned as it is.

    Parameters
    ----------
    model
        The neutral face.

    Returns
    -------
    FaceModel
    """
    missing = [eye for eye, (_, _, o, i) in EYES.items()
               if o not in model.feature_points or i not in model.feature_points]
    if not missing:
        return model
    skin = model.skin.name
    added: dict[str, FeaturePoint] = {}
    for eye, op in eye_openings(model).items():
        if eye not in missing:
            continue
        _, _, outer_id, inner_id = EYES[eye]
        for fp_id, v in ((outer_id, op.outer_corner), (inner_id, op.inner_corner)):
            if fp_id not in model.feature_points:
                added[fp_id] = FeaturePoint(fp_id, skin, v, flags=("derived",))
    if not added:
        return model
    points = {**model.feature_points, **added}
    note = ("eye corners " + ", ".join(sorted(added)) + " derived from the ends of the eye "
            "openings (workbench.prepare.openings)")
    return dataclasses.replace(model, feature_points=points,
                               provenance=model.provenance.with_note(note))
