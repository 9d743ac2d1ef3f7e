"""``geodesic``: weights falling off with the geodesic distance from the feature point.

For each moving skin feature point j, the heat-method geodesic distance ``d_j`` over the skin
from its vertex (libigl, :func:`workbench.geometry.regions.geodesic_distance`) and the
raised-cosine falloff ``w = (1 + cos(pi d_j / r)) / 2`` (libigl's exact distance on meshes whose
heat precomputation fails) inside the radius ``r`` (given in ES0,
the eye separation), zero beyond it and on other connected pieces of the skin. Distances over
the surface go round a slit's corner, so an upper-lip point reaches the lower lip only if the
corner is within ``r``. Weights of neighbouring points add up unnormalised (a vertex between
two points pulled the same way moves by more than either).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from workbench.animation.rig import Rig
from workbench.geometry import regions
from workbench.methods.base import (
    MethodParam,
    eye_separation,
    moving_points,
    weight_matrix,
)
from workbench.model import FaceModel

#: Default radius, ES0.
DEFAULT_RADIUS = 0.5


def raised_cosine(d: np.ndarray, r: float) -> np.ndarray:
    """``(1 + cos(pi d / r)) / 2`` for ``0 <= d < r``, 0 beyond (and for NaN)."""
    d = np.asarray(d, dtype=np.float64)
    out = np.zeros(d.shape)
    inside = np.isfinite(d) & (d < r)
    out[inside] = 0.5 * (1.0 + np.cos(np.pi * d[inside] / r))
    return out


class SurfaceDistance:
    """Geodesic distances over one mesh from any vertex, model units.

    The heat method (libigl) factorises the mesh once and then solves per source in
    milliseconds. Vertices no triangle uses (Greta has 8) would make its Laplacian singular:
    it runs on the used ones and the others are at infinity. Where the precomputation still
    fails (CANDIDE-3's 113-vertex mask) libigl's exact distance is used
    (:func:`workbench.geometry.regions.geodesic_distance`), cheap on meshes that small.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray) -> None:
        import igl

        self.V, self.F = np.ascontiguousarray(V, dtype=np.float64), F
        self.used = np.unique(F)
        index = np.full(len(V), -1, dtype=np.int64)
        index[self.used] = np.arange(len(self.used))
        self._index = index
        sub = self.V[self.used]
        G = index[F]
        # Zero-area triangles carry no surface but break libigl's solvers.
        area2 = np.linalg.norm(np.cross(sub[G[:, 1]] - sub[G[:, 0]], sub[G[:, 2]] - sub[G[:, 0]]),
                               axis=1)
        good = np.ascontiguousarray(G[area2 > 1e-24 * float(np.ptp(sub, axis=0).max()) ** 4])
        self._heat = igl.HeatGeodesicsData()
        try:
            igl.heat_geodesics_precompute(np.ascontiguousarray(sub), good, self._heat)
        except RuntimeError:
            self._heat = None

    @property
    def method(self) -> str:
        """``"heat"`` or ``"exact"``."""
        return "exact" if self._heat is None else "heat"

    def __call__(self, v: int) -> np.ndarray:
        """(n,) distances from vertex ``v`` (0 there, infinity where unreachable)."""
        if self._heat is None:
            return regions.geodesic_distance(self.V, self.F, v, method="exact")
        import igl

        out = np.full(len(self.V), np.inf)
        if self._index[v] < 0:
            out[v] = 0.0
            return out
        d = igl.heat_geodesics_solve(self._heat, np.array([self._index[v]], dtype=np.int64))
        out[self.used] = np.maximum(np.asarray(d), 0.0)  # rounding leaves -eps at the source
        return out


def geodesic_weights(model: FaceModel, base: Rig, radius: float = DEFAULT_RADIUS
                     ) -> sp.csr_matrix:
    """(n_skin, K) geodesic raised-cosine weights.

    Parameters
    ----------
    model, base
        The face and its workbench rig.
    radius
        Support radius, ES0 (:func:`workbench.methods.base.eye_separation`).
    """
    kin = base.kinematics
    V, F = model.skin.vertices, model.skin.faces
    n, K = len(V), len(kin.fp_ids)
    r = radius * eye_separation(model, base)
    _, piece = connected_components(regions.vertex_adjacency(F, n), directed=False)
    distance = SurfaceDistance(V, F)
    columns = {}
    for v, c, share in moving_points(model, base):
        d = distance(v)
        d[piece != piece[v]] = np.inf  # the heat solve is meaningless off v's piece
        w = raised_cosine(d, r)
        keep = np.flatnonzero(w > 0)
        columns[c] = (keep, w[keep] / share)
    return weight_matrix(n, K, columns)


class Geodesic:
    """Raised-cosine falloff of the heat-method geodesic distance, inside a radius."""

    name = "geodesic"
    description = ("weights falling off with geodesic distance (libigl heat method), raised "
                   "cosine inside a radius in ES0")
    parameters = (MethodParam("radius", "float", DEFAULT_RADIUS,
                              "support radius, ES0 (eye separation)", minimum=1e-6),)

    def weights(self, model: FaceModel, base: Rig, radius: float = DEFAULT_RADIUS
                ) -> sp.csr_matrix:
        """See :func:`geodesic_weights`."""
        return geodesic_weights(model, base, radius)
