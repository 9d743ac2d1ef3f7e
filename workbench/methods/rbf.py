"""``rbf``: the feature-point displacements interpolated over the whole skin, no regions.

Thin-plate-spline radial basis functions with a linear polynomial
(:class:`scipy.interpolate.RBFInterpolator`, ``kernel="thin_plate_spline"``), as Noh et al.
use for scattered-data deformation: the interpolant of the unit displacement of each
skin feature point (every other skin feature point held at zero) is its weight column.
Every skin vertex moves for every FAP, however far; the linear term reproduces a rigid shift
of all points exactly. Feature points on one spot make one centre and share it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import RBFInterpolator

from workbench.animation.rig import Rig
from workbench.methods.base import (
    MethodParam,
    feature_sites,
    moving_columns,
    skin_points,
    weight_matrix,
)
from workbench.model import FaceModel

#: Weights below this are dropped (the operator stays sparse where the spline is ~0).
DROP = 1e-6


def rbf_weights(model: FaceModel, base: Rig, smoothing: float = 0.0) -> sp.csr_matrix:
    """(n_skin, K) thin-plate weights of the skin feature points.

    Parameters
    ----------
    model, base
        The face and its workbench rig (column order, which points move).
    smoothing
        :class:`~scipy.interpolate.RBFInterpolator` smoothing (0: exact interpolation).
    """
    kin = base.kinematics
    V = model.skin.vertices
    n, K = len(V), len(kin.fp_ids)
    by_vertex = skin_points(model, base)
    cols = [c for cs in by_vertex.values() for c in cs]
    ids = tuple(kin.fp_ids[c] for c in cols)
    centres, owners = feature_sites(model, ids)
    phi = RBFInterpolator(centres, np.eye(len(centres)), kernel="thin_plate_spline",
                          smoothing=smoothing)(V)
    moves = moving_columns(base)
    columns = {}
    for s, own in enumerate(owners):
        keep = np.flatnonzero(np.abs(phi[:, s]) > DROP)
        for o in own:
            if moves[cols[o]]:
                columns[cols[o]] = (keep, phi[keep, s] / len(own))
    return weight_matrix(n, K, columns)


class Rbf:
    """Thin-plate RBF interpolation over the whole skin."""

    name = "rbf"
    description = ("scattered-data interpolation of the feature-point displacements over the "
                   "whole skin (scipy RBFInterpolator, thin plate); no regions")
    parameters = (MethodParam("smoothing", "float", 0.0,
                              "RBFInterpolator smoothing (0: interpolate exactly)", minimum=0.0),)

    def weights(self, model: FaceModel, base: Rig, smoothing: float = 0.0) -> sp.csr_matrix:
        """See :func:`rbf_weights`."""
        return rbf_weights(model, base, smoothing)
