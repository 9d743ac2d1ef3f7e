"""An example workbench plugin: curvature of the skin, to see where a face creases."""

from __future__ import annotations

import numpy as np

from workbench.view.meshes import skin_mesh
from workbench.view.plugin import Layer, LayerMesh, Param


class Curvature:
    """Mean or Gaussian curvature of the (posed) skin.

    Creases that a FAP makes show up as bands of high curvature, so comparing
    the neutral and the posed face tells where a deformation folds the skin.
    """

    name = "curvature"
    title = "Skin curvature"
    description = "Mean or Gaussian curvature of the skin (1/model units), posed by the session."
    parameters = (
        Param("kind", "choice", "mean", "which curvature", choices=("mean", "gaussian")),
        Param("clip", "float", 0.05, "colour range +/- (1/model units)", minimum=0.0),
        Param("cmap", "cmap", "coolwarm", "colour map"),
    )

    def compute(self, session, kind: str = "mean", clip: float = 0.05, cmap: str = "coolwarm"):
        model = session.model
        mesh = skin_mesh(model, session.pose()[model.skin.name])
        values = np.asarray(mesh.curvature(kind))
        mesh.point_data[f"{kind} curvature"] = values
        layer_mesh = LayerMesh(mesh, scalars=f"{kind} curvature", cmap=cmap, clim=(-clip, clip))
        note = f"{kind} curvature: median |k| = {np.median(np.abs(values)):.3g} per model unit"
        return Layer(f"{kind.capitalize()} curvature of {model.name}", [layer_mesh], notes=[note])
