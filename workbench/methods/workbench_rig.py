"""``workbench``: today's refined rig (:func:`workbench.animation.rig.build_rig`), as is.

Smooth borders, the topological cell rule between slit corners and eyelid margins, masked
sites leaving a vertex's diagram, bounded renormalisation (``docs/animation.md``). It is the
default of every front end, so choosing no method changes nothing.
"""

from __future__ import annotations

import scipy.sparse as sp

from workbench.animation.rig import Rig
from workbench.methods.base import MethodParam
from workbench.model import FaceModel


class WorkbenchRig:
    """The workbench's own rig (the registry's default method)."""

    name = "workbench"
    description = ("today's rig: edge-length region, Sibson weights with smooth borders, "
                   "cell rule at slit corners and lids, masked sites (docs/animation.md)")
    parameters: tuple[MethodParam, ...] = ()

    def weights(self, model: FaceModel, base: Rig) -> sp.csr_matrix:
        """The base rig's own skin operator (``base.W``), unchanged."""
        return base.W
