"""``direct``: per-vertex FAP units drawn for one model (CANDIDE-3's ``.wfm``), the reference.

CANDIDE-3 carries, for most FAPs, a hand-made displacement of a few vertices per unit of the
FAP (:class:`workbench.io.wfm.CandideUnit`): the model-dependent direct control the paper
argues against. As a rig, feature point j's weight at vertex v is the unit's displacement
projected on the FAP's direction, relative to that of j's own vertex,
``w_v = (u_v . t) / (u_{v_j} . t)``, averaged over the translation FAPs of j that have a
unit (a rig has one weight per point, the unit one per FAP), so j moves by exactly its FAP.
A point with no unit moves alone. Models without such units are refused
(:class:`~workbench.methods.base.MethodNotApplicable`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from workbench import mpeg4
from workbench.animation.fap import FIRST_LOW_LEVEL
from workbench.animation.rig import Rig
from workbench.io.wfm import CandideUnits, read_wfm_units
from workbench.methods.base import (
    MethodNotApplicable,
    MethodParam,
    moving_points,
    weight_matrix,
)
from workbench.model import FaceModel

#: Projections smaller than this fraction of the largest one count as zero.
DROP = 1e-9


def model_units(model: FaceModel) -> CandideUnits:
    """The per-vertex FAP units of a model read from a CANDIDE ``.wfm``.

    Raises
    ------
    MethodNotApplicable
        The model does not come from a ``.wfm`` file with FAP units.
    """
    src = model.provenance.source
    if model.provenance.format != "candide-wfm" or not src or not Path(src).exists():
        raise MethodNotApplicable(
            f"method direct: model {model.name!r} carries no per-vertex FAP units "
            "(only a CANDIDE .wfm does)")
    units = read_wfm_units(src)
    if units.n_vertices and units.n_vertices != model.skin.n_vertices:
        raise MethodNotApplicable(
            f"method direct: {src} indexes {units.n_vertices} vertices, model {model.name!r} "
            f"has {model.skin.n_vertices} (cleaned or renumbered)")
    return units


def direct_weights(model: FaceModel, base: Rig) -> sp.csr_matrix:
    """(n_skin, K) weights from the model's FAP units (see the module docstring)."""
    units = model_units(model)
    kin = base.kinematics
    n, K = model.skin.n_vertices, len(kin.fp_ids)
    by_fp: dict[str, list] = {}
    for f in mpeg4.faps()[FIRST_LOW_LEVEL - 1:]:
        u = units.fap_unit(f.number)
        if u is not None and f.translation is not None and f.fp is not None:
            by_fp.setdefault(f.fp, []).append((np.asarray(f.translation, float), u))
    columns = {}
    for v, c, share in moving_points(model, base):
        fields = []
        for t, u in by_fp.get(kin.fp_ids[c], []):
            proj = u.dense(n) @ t
            if abs(proj[v]) > DROP * max(float(np.abs(proj).max()), 1e-300):
                fields.append(proj / proj[v])
        w = np.mean(fields, axis=0) if fields else np.eye(1, n, v).ravel()
        keep = np.flatnonzero(np.abs(w) > DROP)
        columns[c] = (keep, w[keep] / share)
    return weight_matrix(n, K, columns)


class Direct:
    """CANDIDE-3's per-vertex FAP units as a rig (the model-dependent reference)."""

    name = "direct"
    description = ("per-vertex FAP units drawn for the model (CANDIDE-3 .wfm), projected on "
                   "each FAP's direction; only models that carry them")
    parameters: tuple[MethodParam, ...] = ()

    def weights(self, model: FaceModel, base: Rig) -> sp.csr_matrix:
        """See :func:`direct_weights`."""
        return direct_weights(model, base)
