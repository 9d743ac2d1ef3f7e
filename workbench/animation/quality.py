"""How a pose changed each part: flipped triangles, moved vertices, largest displacement.

The measure behind ``facewb pose --report``: every posed part against its own
neutral positions, in model units.

A triangle counts as flipped when its normal turned over against the neutral; for a part
that turned by more than :data:`TURN_TOLERANCE` (the angle of its best-fitting rotation,
:func:`best_rotation`, the Kabsch fit of the posed vertices to the neutral ones), against
the neutral *turned as the part turned*. A rigid turn is not a fold: without this an
eyeball looking 148 degrees down (``interpolation_emot.fap`` asks that, 2.2 times the
standard's range) counted 400 "flipped" triangles, and a head turned past 90 degrees all
of the skin's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from workbench.geometry.topology import flipped_faces_against
from workbench.model import FaceModel

__all__ = ["MOVE_TOLERANCE", "TURN_TOLERANCE", "PartChange", "best_rotation", "flipped",
           "motion_turns", "pose_changes", "repaired_triangles"]

#: A vertex counts as moved when it moved farther than this fraction of the face size
#: (rounding in the compiled pose leaves displacements of ~1e-15 model units).
MOVE_TOLERANCE = 1e-9
#: A part whose best-fitting rotation turns it by more than this (radians, 10 degrees) is
#: compared with its neutral turned the same way. Below it, the neutral as it is: the fit
#: of a deformed, unturned part is a small spurious turn that would move the verdict on
#: triangles near 90 degrees (song, Xface beg: 0 flipped against the neutral, 2 against a
#: 0.3-degree fit).
TURN_TOLERANCE = float(np.radians(10.0))


def best_rotation(V0: np.ndarray, V1: np.ndarray) -> np.ndarray:
    """The rotation ``R`` (3, 3) that best maps ``V0`` onto ``V1`` about their centroids.

    Least squares (Kabsch): ``R`` minimises ``sum |(V1 - c1) - R (V0 - c0)|^2`` over proper
    rotations (det +1, so a mirror image is not "rotated back").
    """
    A = np.asarray(V0, np.float64) - np.mean(V0, axis=0)
    B = np.asarray(V1, np.float64) - np.mean(V1, axis=0)
    U, _, Vt = np.linalg.svd(B.T @ A)
    d = np.sign(np.linalg.det(U @ Vt)) or 1.0
    return U @ np.diag([1.0, 1.0, d]) @ Vt


@dataclass(frozen=True)
class PartChange:
    """What a pose did to one part.

    Attributes
    ----------
    flipped_triangles
        Triangles whose normal turned over against the neutral pose (turned by the
        part's best-fitting rotation when that exceeds :data:`TURN_TOLERANCE`: a
        rigid turn flips nothing).
    moved_vertices
        Vertices that moved farther than :data:`MOVE_TOLERANCE` times the face size.
    max_displacement
        Largest vertex displacement, model units.
    """

    flipped_triangles: int
    moved_vertices: int
    max_displacement: float

    def as_dict(self) -> dict:
        return {"flipped_triangles": self.flipped_triangles,
                "moved_vertices": self.moved_vertices,
                "max_displacement": self.max_displacement}


def pose_changes(model: FaceModel, posed: Mapping[str, np.ndarray],
                 turns: Mapping[str, np.ndarray] | None = None) -> dict[str, PartChange]:
    """Per part, how the posed positions differ from the neutral model.

    Parameters
    ----------
    model
        The neutral face.
    posed
        Part name -> (n, 3) posed positions (``Rig.pose``), model units; a part
        not listed did not move.
    turns
        Part name -> (3, 3) the rotation the pose gave the part, when known
        (:func:`motion_turns`): its triangles are compared with the neutral turned by it
        instead of by the best-fitting rotation (a head turned by less than
        :data:`TURN_TOLERANCE` otherwise counts the triangles near edge-on as flipped).

    Returns
    -------
    dict
        Part name -> :class:`PartChange`, in model order.
    """
    tol = MOVE_TOLERANCE * model.size
    out: dict[str, PartChange] = {}
    for name, part in model.parts.items():
        V1 = np.asarray(posed.get(name, part.vertices), np.float64)
        d = np.linalg.norm(V1 - part.vertices, axis=1)
        turn = None if turns is None else turns.get(name)
        out[name] = PartChange(int(len(flipped(part.vertices, V1, part.faces, turn))),
                               int((d > tol).sum()), float(d.max(initial=0.0)))
    return out


def motion_turns(model: FaceModel, m, head: bool = True) -> dict[str, np.ndarray]:
    """Part name -> (3, 3) rotation a :class:`~workbench.animation.motion.Motion` gives each
    part (its own transform, then the head's when ``head``), for :func:`pose_changes`."""
    H = np.asarray(m.head, np.float64)[:3, :3] if head else np.eye(3)
    out = {}
    for name in model.parts:
        T = m.transforms.get(name)
        out[name] = H if T is None else H @ np.asarray(T, np.float64)[:3, :3]
    return out


def flipped(V0: np.ndarray, V1: np.ndarray, faces: np.ndarray,
            turn: np.ndarray | None = None) -> np.ndarray:
    """Indices of the triangles of a part flipped from ``V0`` (neutral) to ``V1`` (posed),
    against the neutral turned by ``turn`` ((3, 3)) when it is given, else turned as the
    part turned (best fit) when that exceeds :data:`TURN_TOLERANCE`."""
    V0 = np.asarray(V0, np.float64)
    V1 = np.asarray(V1, np.float64)
    if turn is not None:
        return flipped_faces_against(V0 @ np.asarray(turn, np.float64).T, V1, faces)
    out = flipped_faces_against(V0, V1, faces)
    if len(out) and len(V0) >= 3:
        R = best_rotation(V0, V1)
        if np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)) > TURN_TOLERANCE:
            # the part turned: compare with the neutral turned as it did
            out = flipped_faces_against(V0 @ R.T, V1, faces)
    return out


def repaired_triangles(model: FaceModel, raw: Mapping[str, np.ndarray],
                       guarded: Mapping[str, np.ndarray],
                       turns: Mapping[str, np.ndarray] | None = None) -> dict[str, int]:
    """Per part, the triangles flipped in the ``raw`` pose that are not in ``guarded``.

    Parameters
    ----------
    model
        The neutral face.
    raw, guarded
        Part name -> posed positions without and with the fold guard
        (``Rig.pose(..., untangle=False)`` and ``Rig.pose(...)``), model units.
    turns
        As in :func:`pose_changes`.

    Returns
    -------
    dict
        Part name -> count, in model order (0 for a part the guard left alone).
    """
    out: dict[str, int] = {}
    for name, part in model.parts.items():
        a, b = raw.get(name, part.vertices), guarded.get(name, part.vertices)
        if a is b:
            out[name] = 0
            continue
        turn = None if turns is None else turns.get(name)
        out[name] = int(len(np.setdiff1d(flipped(part.vertices, a, part.faces, turn),
                                         flipped(part.vertices, b, part.faces, turn))))
    return out
