"""``raised-cosine``: Xface-style regions with a raised-cosine falloff per feature point.

Xface (Balci 2004) gives each feature point a hand-made region (the ``<indices>`` of its
``.fdp`` entry) and a deformation function per FAP (``<influence type=...>``):
``RaisedCosInfluenceSph`` falls off with the distance to the feature point,
``RaisedCosInfluenceWaveX/Y/Z`` with the distance along one axis only. The weight of a region
vertex at distance ``d`` is ``(1 + cos(pi d / d_max)) / 2``, ``d_max`` the largest such
distance in the region, so the farthest region vertex stays still.

Where the model has such a file (song.fdp next to song.WRL), its regions are used; a point
with several influences takes the first one's function (the rig has one weight per point, not
per FAP; the influences' weights scale FAPs, not the region, and are not used: every method
moves each feature point by exactly its FAP). Feature points without an entry, and models
without a file, get the spherical function inside a radius given in ES0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from workbench.animation.rig import Rig
from workbench.io import points_file_for
from workbench.io.xface_fdp import FdpPoint, read_fdp_file
from workbench.methods.base import (
    MethodParam,
    eye_separation,
    moving_points,
    weight_matrix,
)
from workbench.methods.geodesic import raised_cosine
from workbench.model import FaceModel

#: Default radius where no ``.fdp`` region is given, ES0.
DEFAULT_RADIUS = 0.5
#: Axis of each Xface influence function (``None``: spherical).
INFLUENCE_AXES = {"RaisedCosInfluenceSph": None, "RaisedCosInfluenceWaveX": 0,
                  "RaisedCosInfluenceWaveY": 1, "RaisedCosInfluenceWaveZ": 2}


def fdp_regions(model: FaceModel) -> dict[str, FdpPoint]:
    """The ``.fdp`` entries on the skin next to the model's source file, by feature point.

    Entries whose vertex is not the model's vertex of that point (a cleaned model
    renumbered) are left out.
    """
    src = Path(model.provenance.source) if model.provenance.source else None
    pfile = points_file_for(src) if src is not None and src.exists() else None
    if pfile is None or pfile.suffix.lower() != ".fdp":
        return {}
    skin = model.skin.name
    out = {}
    for p in read_fdp_file(pfile).points:
        fp = model.feature_points.get(p.id)
        if (p.affects == skin and p.indices and fp is not None and fp.part == skin
                and fp.vertex == p.index):
            out.setdefault(p.id, p)
    return out


def falloff(V: np.ndarray, centre: np.ndarray, region: np.ndarray, axis: int | None
            ) -> np.ndarray:
    """Raised-cosine weights of ``region`` vertices about ``centre`` (along ``axis``, or 3-D)."""
    delta = V[region] - centre
    d = np.linalg.norm(delta, axis=1) if axis is None else np.abs(delta[:, axis])
    d_max = float(d.max())
    if d_max <= 0:
        return np.ones(len(region))
    # inclusive at d_max's neighbourhood: the farthest vertex gets weight 0
    return raised_cosine(d, d_max * (1 + 1e-12))


def raised_cosine_weights(model: FaceModel, base: Rig, radius: float = DEFAULT_RADIUS,
                          fdp: str = "auto") -> tuple[sp.csr_matrix, int]:
    """(n_skin, K) weights and the number of points whose region came from the ``.fdp``.

    Parameters
    ----------
    model, base
        The face and its workbench rig.
    radius
        Radius of the spherical region where no ``.fdp`` region is given, ES0.
    fdp
        ``"auto"``: use the model's ``.fdp`` regions where present; ``"ignore"``: radius only.
    """
    kin = base.kinematics
    V = model.skin.vertices
    n, K = len(V), len(kin.fp_ids)
    given = fdp_regions(model) if fdp == "auto" else {}
    r = radius * eye_separation(model, base)
    tree = cKDTree(V)
    columns, from_file = {}, 0
    for v, c, share in moving_points(model, base):
        entry = given.get(kin.fp_ids[c])
        if entry is not None:
            region = np.unique(np.r_[np.asarray(entry.indices, dtype=np.int64), v])
            kind = entry.influences[0].type if entry.influences else "RaisedCosInfluenceSph"
            w = falloff(V, V[v], region, INFLUENCE_AXES.get(kind))
            from_file += 1
        else:
            region = np.asarray(tree.query_ball_point(V[v], r), dtype=np.int64)
            w = raised_cosine(np.linalg.norm(V[region] - V[v], axis=1), r)
        keep = w > 0
        columns[c] = (region[keep], w[keep] / share)
    return weight_matrix(n, K, columns), from_file


class RaisedCosine:
    """Xface-style raised-cosine regions: from the model's ``.fdp`` where present."""

    name = "raised-cosine"
    description = ("Xface-style raised-cosine falloff per feature point: .fdp <indices>/"
                   "<influence> regions where present, else a sphere of radius in ES0")
    parameters = (
        MethodParam("radius", "float", DEFAULT_RADIUS,
                    "radius where no .fdp region is given, ES0 (eye separation)", minimum=1e-6),
        MethodParam("fdp", "choice", "auto", "use the model's .fdp regions (auto) or not",
                    choices=("auto", "ignore")),
    )

    def weights(self, model: FaceModel, base: Rig, radius: float = DEFAULT_RADIUS,
                fdp: str = "auto") -> sp.csr_matrix:
        """See :func:`raised_cosine_weights`."""
        return raised_cosine_weights(model, base, radius, fdp)[0]
