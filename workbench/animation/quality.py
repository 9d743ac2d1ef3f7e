"""How a pose changed each part: flipped triangles, moved vertices, largest displacement.

The measure behind ``facewb pose --report``: every posed part against its own
neutral positions, in model units.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from workbench.geometry.topology import flipped_faces_against
from workbench.model import FaceModel

__all__ = ["MOVE_TOLERANCE", "PartChange", "pose_changes"]

#: A vertex counts as moved when it moved farther than this fraction of the face size
#: (rounding in the compiled pose leaves displacements of ~1e-15 model units).
MOVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class PartChange:
    """What a pose did to one part.

    Attributes
    ----------
    flipped_triangles
        Triangles whose normal turned over against the neutral pose.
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


def pose_changes(model: FaceModel, posed: Mapping[str, np.ndarray]) -> dict[str, PartChange]:
    """Per part, how the posed positions differ from the neutral model.

    Parameters
    ----------
    model
        The neutral face.
    posed
        Part name -> (n, 3) posed positions (``Rig.pose``), model units; a part
        not listed did not move.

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
        flipped = flipped_faces_against(part.vertices, V1, part.faces)
        out[name] = PartChange(int(len(flipped)), int((d > tol).sum()),
                               float(d.max(initial=0.0)))
    return out
