"""Parts that rest on the skin follow it: eyelashes, eyebrow meshes, stubble, a hair cap.

FAPs address the skin (deformed through the feature points), the eyeballs, the jaw parts,
the tongue and the head; any other part would stay where it was while the skin under it
moves, so an eyelash mesh stays open over a closed lid. A part *follows the skin* when it
says so (``Part.follows == "skin"``) or, by default, when it is of role ``other`` or
``hair`` and rests on the skin: the median distance of its vertices to the skin surface is
at most :data:`REST_DISTANCE` times the face size. ``Part.follows == "rigid"`` keeps any
part rigid (it moves with the head only).

Binding and carrying
--------------------
Each vertex ``x`` of a follower is bound once to its closest point on the neutral skin:
triangle ``t``, barycentric weights ``b`` and the offset ``o = x - c`` from that point
``c = b . V[t]``. In a pose the vertex goes to ``c' + o``, ``c'`` the same barycentric
point of the posed skin: it moves exactly as the skin point under it. The offset is not
turned with the triangle: on song, turning it with each root triangle's frame folded lash
triangles whose roots sit on differently turning triangles (1 at close_b_l_eyelid=512, 4
at 1024), carrying it unturned folded none at 512. Positions are computed in the head
frame and the head rotation is applied after, as for every other part.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from workbench.model import FaceModel, Part

__all__ = [
    "REST_DISTANCE",
    "FOLLOWER_ROLES",
    "SkinBinding",
    "followers",
    "bind_to_skin",
    "carry",
    "carry_followers",
    "part_follows",
]

#: A part rests on the skin when the median distance of its vertices to it is at most
#: this fraction of the face size (song's eyelashes: 0.3 %; its throat and hair cap: 5 %, 2 %).
REST_DISTANCE = 0.01
#: Roles that follow the skin by default when they rest on it.
FOLLOWER_ROLES = ("other", "hair")


@dataclass(frozen=True, eq=False)
class SkinBinding:
    """Where the vertices of one part sit on the skin.

    Attributes
    ----------
    part
        The follower's name.
    triangles
        (n,) index of each vertex's closest skin triangle.
    bary
        (n, 3) barycentric weights of the closest point in that triangle.
    offset
        (n, 3) vertex minus closest point, model units.
    distance
        (n,) distance to the skin, model units.
    """

    part: str
    triangles: np.ndarray
    bary: np.ndarray
    offset: np.ndarray
    distance: np.ndarray


def _barycentric(P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """(n, 3) barycentric weights of points ``P`` lying on triangles ``ABC`` (clipped to >= 0)."""
    v0, v1, v2 = B - A, C - A, P - A
    d00 = (v0 * v0).sum(1)
    d01 = (v0 * v1).sum(1)
    d11 = (v1 * v1).sum(1)
    d20 = (v2 * v0).sum(1)
    d21 = (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    safe = np.where(den > 0, den, 1.0)
    v = np.where(den > 0, (d11 * d20 - d01 * d21) / safe, 0.0)
    w = np.where(den > 0, (d00 * d21 - d01 * d20) / safe, 0.0)
    bary = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, None)
    return bary / bary.sum(1, keepdims=True)


def bind_to_skin(skin: Part, part: Part) -> SkinBinding:
    """Bind every vertex of ``part`` to its closest point on ``skin`` (neutral positions).

    Parameters
    ----------
    skin
        The skin part (triangles, model units).
    part
        The follower.

    Returns
    -------
    SkinBinding
    """
    import igl

    V, F = skin.vertices, skin.faces
    sq, tri, C = igl.point_mesh_squared_distance(
        np.ascontiguousarray(part.vertices), np.ascontiguousarray(V),
        np.ascontiguousarray(F))
    tri = np.asarray(tri, np.int64).reshape(-1)
    C = np.asarray(C, np.float64).reshape(-1, 3)
    T = F[tri]
    bary = _barycentric(C, V[T[:, 0]], V[T[:, 1]], V[T[:, 2]])
    c = np.einsum("nk,nkd->nd", bary, V[T])
    return SkinBinding(part.name, tri, bary, part.vertices - c, np.sqrt(np.asarray(sq).reshape(-1)))


_CACHE: weakref.WeakKeyDictionary[FaceModel, tuple[SkinBinding, ...]] = (
    weakref.WeakKeyDictionary())


def followers(model: FaceModel) -> tuple[SkinBinding, ...]:
    """The bindings of the parts of ``model`` that follow the skin, in model order.

    Computed once per model object (models are immutable) and cached while it lives.
    """
    hit = _CACHE.get(model)
    if hit is not None:
        return hit
    skin = model.skin
    out = []
    for p in model.parts.values():
        if p is skin or p.role == "skin" or p.follows == "rigid":
            continue
        if p.follows == "skin" or p.role in FOLLOWER_ROLES:
            b = bind_to_skin(skin, p)
            if p.follows == "skin" or np.median(b.distance) <= REST_DISTANCE * model.size:
                out.append(b)
    result = tuple(out)
    _CACHE[model] = result
    return result


def carry(binding: SkinBinding, V0: np.ndarray, V1: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Positions of a follower on a deformed skin.

    Parameters
    ----------
    binding
        From :func:`bind_to_skin` on the neutral skin ``V0``.
    V0, V1
        (n_skin, 3) neutral and deformed skin positions, model units (same frame).
    F
        (m, 3) skin triangles.

    Returns
    -------
    numpy.ndarray
        (n, 3) follower positions, model units.
    """
    T = F[binding.triangles]
    return np.einsum("nk,nkd->nd", binding.bary, V1[T]) + binding.offset


def carry_followers(model: FaceModel, posed: Mapping[str, np.ndarray],
                    head: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """``posed`` with every follower of ``model`` carried along by the posed skin.

    Parameters
    ----------
    model
        The neutral face.
    posed
        Part name -> posed positions (``Rig.pose``), with the head transform
        ``head`` applied when it is given.
    head
        (4, 4) head transform applied to ``posed``, or ``None``.

    Returns
    -------
    dict
        A new mapping; the followers' arrays are replaced, the others shared.
    """
    out = dict(posed)
    binds = followers(model)
    if not binds:
        return out
    skin = model.skin
    S1 = np.asarray(posed[skin.name], np.float64)
    if head is not None:  # back to the head frame, where the binding was made
        S1 = (S1 - head[:3, 3]) @ head[:3, :3]
    for b in binds:
        X = carry(b, skin.vertices, S1, skin.faces)
        if head is not None:
            X = X @ head[:3, :3].T + head[:3, 3]
        out[b.part] = X
    return out


def part_follows(model: FaceModel) -> dict[str, str]:
    """What each part moves with, as ``facewb info`` says it.

    ``"feature points"`` (the skin, deformed by FAPs), ``"skin"`` (a follower),
    ``"gaze"`` (eyeballs: FAPs 23-30), ``"jaw"`` (lower teeth; the tongue also
    deforms by its own points: ``"jaw, tongue points"``), ``"head"`` (rigid:
    upper teeth, glasses, parts that do not rest on the skin or are marked rigid).
    """
    carried = {b.part for b in followers(model)}
    out = {}
    for name, p in model.parts.items():
        if p.role == "skin":
            out[name] = "feature points"
        elif name in carried:
            out[name] = "skin"
        elif p.role in ("eyeball_l", "eyeball_r"):
            out[name] = "gaze"
        elif p.role == "teeth_lower":
            out[name] = "jaw"
        elif p.role == "tongue":
            out[name] = "jaw, tongue points"
        else:
            out[name] = "head"
    return out
