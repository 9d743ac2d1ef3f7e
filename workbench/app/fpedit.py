"""Feature-point editing on the web page: move a point to a clicked vertex, report constraints.

Pure functions over a :class:`~workbench.model.FaceModel` (immutable: every
edit returns a new model) and over the constraint checker's report
(:func:`workbench.mpeg4.check_constraints`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from workbench.errors import FeaturePointError
from workbench.model import FaceModel, FeaturePoint
from workbench.mpeg4 import ConstraintReport, is_feature_point_id

#: Flags that say how a point's position was obtained; a hand edit voids them.
POSITION_FLAGS = ("rebound", "derived", "snapped")

#: Flag of a point placed by hand in the editor.
EDITED_FLAG = "edited"


def nearest_vertex(vertices: np.ndarray, point: np.ndarray) -> int:
    """Index of the vertex nearest to ``point`` (model units; the lowest index on a tie).

    Parameters
    ----------
    vertices
        (n, 3) positions, n >= 1.
    point
        (3,) position.
    """
    V = np.asarray(vertices, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or not len(V):
        raise FeaturePointError(f"nearest vertex: need (n, 3) vertices with n >= 1, got {V.shape}")
    d = np.einsum("ij,ij->i", V - point, V - point)
    return int(np.argmin(d))


def edit_part(model: FaceModel, fp_id: str) -> str:
    """The part a clicked point binds ``fp_id`` to: its own part for a point bound to an
    eyeball, teeth or tongue, the skin otherwise."""
    fp = model.feature_points.get(fp_id)
    if fp is not None and fp.bound and fp.part != model.skin.name:
        return fp.part
    return model.skin.name


def move_feature_point(
    model: FaceModel,
    fp_id: str,
    posed: Mapping[str, np.ndarray],
    point: np.ndarray,
) -> tuple[FaceModel, FeaturePoint]:
    """Move (or add) feature point ``fp_id`` to the vertex under a clicked surface point.

    Parameters
    ----------
    model
        The neutral model.
    fp_id
        A standard feature-point id; a point the model lacks is added (bound).
    posed
        Part name -> (n, 3) vertex positions as shown when the click happened
        (the neutral ones when no FAP is set), model units.
    point
        (3,) the picked surface point on the shown mesh, model units.

    Returns
    -------
    FaceModel
        A new model with the point moved: a bound point (or a new one) is bound
        to the vertex of :func:`edit_part` nearest to ``point`` on the shown
        mesh, at that vertex's neutral position; a free point stays free, at
        ``point`` carried back to the neutral face by the nearest skin vertex's
        displacement. The point's position flags (:data:`POSITION_FLAGS`) give
        way to :data:`EDITED_FLAG`.
    FeaturePoint
        The moved point as the new model has it.

    Raises
    ------
    FeaturePointError
        ``fp_id`` is not a standard id, or ``posed`` lacks the part.
    """
    if not is_feature_point_id(fp_id):
        raise FeaturePointError(f"{fp_id!r} is not an MPEG-4 feature point id")
    point = np.asarray(point, dtype=np.float64).reshape(3)
    old = model.feature_points.get(fp_id)
    flags = tuple(f for f in (old.flags if old else ()) if f not in POSITION_FLAGS)
    if EDITED_FLAG not in flags:
        flags = (*flags, EDITED_FLAG)
    part = edit_part(model, fp_id)
    if part not in posed:
        raise FeaturePointError(f"cannot place {fp_id}: no shown vertices of part {part!r}")
    v = nearest_vertex(posed[part], point)
    if old is not None and not old.bound:
        # carry the picked point back to the neutral face with its vertex's displacement
        neutral = point + model.parts[part].vertices[v] - np.asarray(posed[part][v])
        new = FeaturePoint(fp_id, None, None, neutral, flags)
    else:
        new = FeaturePoint(fp_id, part, v, None, flags)
    points = dict(model.feature_points)
    points[fp_id] = new
    out = model.with_feature_points(points)
    return out, out.feature_points[fp_id]


def violation_messages(report: ConstraintReport, units: str = "unknown") -> list[str]:
    """One line per violated constraint clause, e.g. ``3.1.x = (3.7.x + 3.11.x)/2 off by
    2.3 mm``; ``(unverified)`` marks a clause the sources do not confirm.

    Parameters
    ----------
    report
        From :func:`workbench.mpeg4.check_constraints`.
    units
        The model's units (``"unknown"``: "model units").
    """
    unit = "model units" if units == "unknown" else units
    out = []
    for v in report:
        text = f"{v.point}.{v.clause} off by {abs(v.residual):.3g} {unit}"
        if v.unverified:
            text += " (unverified)"
        out.append(text)
    return out
