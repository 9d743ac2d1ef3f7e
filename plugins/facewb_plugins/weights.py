"""Sibson weight field of one feature point, and the partition-of-unity check field."""

from __future__ import annotations

import numpy as np

from workbench.view.meshes import skin_mesh
from workbench.view.plugin import Label, Layer, LayerMesh, Param
from workbench.view.toolkit import Session, accessory_meshes, feature_point_arg, rig_sibson


class SibsonWeights:
    """The weight with which a feature point moves each skin vertex.

    ``field="point"`` shows the rig's weight of the selected feature point (its
    Sibson coordinate inside the influence region, tapered at the border);
    ``field="sum"`` shows the sum of the raw Sibson coordinates over all sites
    (feature points and cage), which must be 1 everywhere — a check field.
    """

    name = "sibson-weights"
    title = "Sibson weight field"
    description = (
        "Weight of a feature point on every skin vertex (Sibson coordinate within its "
        "influence region), or the sum over all points as a partition-of-unity check."
    )
    parameters = (
        Param("fp", "fp", None, "feature point (default: the selected one)"),
        Param("field", "choice", "point", "'point': one point's weight; 'sum': check field",
              choices=("point", "sum")),
        Param("cmap", "cmap", "magma_r", "colour map (light = weight 0)"),
    )
    #: docs/make_gallery.py: the default point (2.2, inner upper lip) hides behind the
    #: lips; a cheek point shows the shape of a region and its smooth border
    gallery = {"model": "generic-b", "params": {"fp": "5.1"}, "view": "three-quarter"}

    def compute(self, session: Session, fp: str | None = None, field: str = "point",
                cmap: str = "magma_r") -> Layer:
        model = session.model
        mesh = skin_mesh(model)
        others = accessory_meshes(model, color=(0.95, 0.95, 0.95))
        if field == "sum":
            total = np.asarray(rig_sibson(session.rig()).sum(axis=1)).ravel()
            mesh.point_data["sum of weights"] = total
            notes = [f"sum of Sibson coordinates: min {total.min():.15f}, max {total.max():.15f}"]
            lm = LayerMesh(mesh, scalars="sum of weights", cmap=cmap, clim=(0.99, 1.01))
            return Layer("Sibson coordinates: sum over all sites (should be 1)",
                         [lm, *others], notes=notes)
        fp = feature_point_arg(session, fp)
        w = session.rig().weights(fp)
        mesh.point_data[f"weight of {fp}"] = w
        lm = LayerMesh(mesh, scalars=f"weight of {fp}", cmap=cmap, clim=(0.0, 1.0))
        label = Label(model.position(fp)[None], [fp])
        n = int(np.count_nonzero(w))
        return Layer(f"Sibson weight of {fp}", [lm, *others], [label],
                     notes=[f"{n} vertices move with {fp}; max weight {w.max():.3f}"])
