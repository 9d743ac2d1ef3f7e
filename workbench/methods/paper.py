"""``paper``: exactly the paper's rule, nothing else.

The influence region of feature point j (bound to skin vertex v_j) is the intersection of

1. the edge-depth region of Noh et al., which the paper cites: the vertices at most
   ``depth`` hops from v_j, counted breadth-first over the mesh edges
   (:func:`workbench.geometry.regions.edge_depth`); the paper gives no value, so ``depth`` is
   a parameter (default :data:`DEFAULT_DEPTH` hops; the study report shows its effect);
2. the natural-neighbour region of the calibration stage: the vertices whose natural
   neighbours, in the Delaunay tetrahedralisation of the feature points plus an enclosing
   cage (the sites calibration uses, :mod:`workbench.prepare.calibrate`), include j.

Inside it the weight is the raw Sibson coordinate of j, outside it zero: no smoothing of the
borders, no renormalisation, no cell rule. Feature points that sit on one spot (song binds
2.4 and 8.3 to one vertex; CANDIDE-3's closed lips put 8.1 and 8.2 on coincident vertices)
make one site, as in calibration, and share its coordinate equally.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from workbench.animation.rig import Rig
from workbench.geometry import regions
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates
from workbench.methods.base import (
    MethodParam,
    feature_sites,
    moving_points,
    weight_matrix,
)
from workbench.model import FaceModel

#: Default edge depth, hops (about 1 ES0 on generic-a, whose edges are ~5 mm).
DEFAULT_DEPTH = 8
#: Cage margin as a fraction of the bounding-box diagonal (as calibration and the rig use).
CAGE_MARGIN = 0.25


def calibration_coordinates(V: np.ndarray, sites: np.ndarray) -> sp.csc_matrix:
    """(n, M + cage) raw Sibson coordinates of the vertices among the sites and a cage."""
    cage = enclosing_cage(np.vstack([V, sites]), margin=CAGE_MARGIN)
    return sp.csc_matrix(sibson_coordinates(np.vstack([sites, cage]), V))


def paper_weights(model: FaceModel, base: Rig, depth: int = DEFAULT_DEPTH) -> sp.csr_matrix:
    """(n_skin, K) weights of the paper's rule (see the module docstring).

    Parameters
    ----------
    model
        The neutral face.
    base
        Its rig (for the kinematics: which feature points move, column order).
    depth
        Edge depth, hops (inclusive: v_j itself is at 0 hops).
    """
    kin = base.kinematics
    V, F = model.skin.vertices, model.skin.faces
    n, K = len(V), len(kin.fp_ids)
    sites, owners = feature_sites(model, kin.fp_ids)
    site_of = {c: s for s, cols in enumerate(owners) for c in cols}
    S = calibration_coordinates(V, sites)
    cols = moving_points(model, base)
    if not cols:
        return weight_matrix(n, K, {})
    hops = regions.edge_depth(F, n, np.array([v for v, _, _ in cols]), max_depth=depth)
    columns = {}
    for (_, c, _), h in zip(cols, hops, strict=True):
        s = site_of[c]
        col = S[:, [s]]
        keep = h[col.indices] <= depth  # natural neighbours of s within the edge depth
        columns[c] = (col.indices[keep], col.data[keep] / len(owners[s]))
    return weight_matrix(n, K, columns)


class Paper:
    """The paper's rule: hop region ∩ natural-neighbour region, raw Sibson weights."""

    name = "paper"
    description = ("the paper's rule: edge depth in hops (BFS) ∩ calibration natural-neighbour "
                   "region, weights = raw Sibson coordinates")
    parameters = (MethodParam("depth", "int", DEFAULT_DEPTH,
                              "edge depth of the region, hops from the feature point's vertex",
                              minimum=0),)

    def weights(self, model: FaceModel, base: Rig, depth: int = DEFAULT_DEPTH) -> sp.csr_matrix:
        """See :func:`paper_weights`."""
        return paper_weights(model, base, depth)
