"""The rig's weight field of one feature point, its raw Sibson coordinate, their difference,
and the partition-of-unity check field."""

from __future__ import annotations

import numpy as np

from workbench.view.meshes import skin_mesh
from workbench.view.plugin import Label, Layer, LayerMesh, Param
from workbench.view.toolkit import (
    Session,
    accessory_meshes,
    feature_point_arg,
    rig_sibson,
    sibson_field,
)

#: A vertex "differs" when the rig weight and the Sibson coordinate differ by more.
DIFFERS = 0.01


class SibsonWeights:
    """With which weight a feature point moves each skin vertex, and where it comes from.

    ``field="point"`` shows the **rig weight** of the feature point: the column
    of the rig's operator (``rig.weights(fp)``), what animation uses. It starts
    from the point's Sibson coordinate but is not that coordinate: the rig
    keeps it only inside the influence region (edge depth, natural neighbours
    and the topological cell), tapers it over the border band, leaves masked
    sites out of a vertex's diagram and renormalises over the sites that may
    act there (``workbench.animation.rig``). ``field="sibson"`` shows the
    **raw Sibson coordinate** of the point's site among all the rig's sites
    (skin feature points, free points, the enclosing cage), before any of
    that; ``field="difference"`` shows rig weight minus Sibson coordinate:
    negative where the rig cuts or tapers the point's share (the far side of a
    slit, beyond its region), positive where it hands the point shares of
    sites masked out there. ``field="sum"`` shows the sum of the raw Sibson
    coordinates over all sites, which must be 1 everywhere — a check field.

    Why it matters: on generic-b the rig weight of 2.3 (lower lip) exceeds its
    Sibson coordinate by up to 0.66 — the lower lip inherits the shares of the
    upper-lip points it may not follow — and the difference field shows where
    the rig's rules, not the Voronoi geometry, decide the motion.
    """

    name = "sibson-weights"
    title = "Rig weight and Sibson coordinate"
    description = (
        "Rig weight of a feature point on every skin vertex (what animation uses), its raw "
        "Sibson coordinate among all sites, or their difference; or the sum of the Sibson "
        "coordinates over all sites as a partition-of-unity check."
    )
    parameters = (
        Param("fp", "fp", None, "feature point (default: the selected one)"),
        Param("field", "choice", "point",
              "'point': the rig weight; 'sibson': the raw Sibson coordinate; 'difference': "
              "rig weight - Sibson coordinate; 'sum': check field",
              choices=("point", "sibson", "difference", "sum")),
        Param("cmap", "cmap", "magma_r", "colour map of the weights (light = weight 0)"),
        Param("difference_cmap", "cmap", "RdBu_r",
              "colour map of the difference (diverging: white = 0)"),
    )
    #: docs/make_gallery.py: the default point (2.2, inner upper lip) hides behind the
    #: lips; a cheek point shows the shape of a region and its smooth border
    gallery = {"model": "generic-b", "params": {"fp": "5.1"}, "view": "three-quarter"}

    def compute(self, session: Session, fp: str | None = None, field: str = "point",
                cmap: str = "magma_r", difference_cmap: str = "RdBu_r") -> Layer:
        """The chosen field as a layer (see the class docstring)."""
        model = session.model
        rig = session.rig()
        mesh = skin_mesh(model)
        others = accessory_meshes(model, color=(0.95, 0.95, 0.95), textures=session.textures)
        if field == "sum":
            total = np.asarray(rig_sibson(rig).sum(axis=1)).ravel()
            mesh.point_data["sum of weights"] = total
            notes = [f"sum of Sibson coordinates: min {total.min():.15f}, max {total.max():.15f}"]
            lm = LayerMesh(mesh, scalars="sum of weights", cmap=cmap,
                           clim=(0.99, 1.01))
            return Layer("Sibson coordinates: sum over all sites (should be 1)",
                         [lm, *others], notes=notes)

        fp = feature_point_arg(session, fp)
        label = [Label(model.position(fp)[None], [fp])]
        w = rig.weights(fp)
        n_sites = len(rig.sites)
        if field == "point":
            key = f"weight of {fp}"  # the array name scripts read; the bar says what it is
            mesh.point_data[key] = w
            lm = LayerMesh(mesh, scalars=key, cmap=cmap, clim=(0.0, 1.0),
                           scalar_bar_title=f"rig weight of {fp}")
            n = int(np.count_nonzero(w))
            return Layer(f"Rig weight of {fp}", [lm, *others], label,
                         notes=[f"{n} vertices move with {fp}; max weight {w.max():.3f}"])
        s = sibson_field(rig, fp)
        if field == "sibson":
            key = f"Sibson coordinate of {fp}"
            mesh.point_data[key] = s
            lm = LayerMesh(mesh, scalars=key, cmap=cmap, clim=(0.0, 1.0),
                           scalar_bar_title=f"Sibson coord. {fp}")
            n = int(np.count_nonzero(s))
            return Layer(f"Sibson coordinate of {fp} among all {n_sites} sites",
                         [lm, *others], label,
                         notes=[f"{n} vertices have {fp} as a natural neighbour "
                                f"(coordinate > 0); max off its vertex "
                                f"{np.delete(s, model.feature_points[fp].vertex).max():.3f}"])
        d = w - s
        key = f"rig weight - Sibson coordinate of {fp}"
        mesh.point_data[key] = d
        top = max(float(np.abs(d).max()), 1e-12)
        lm = LayerMesh(mesh, scalars=key, cmap=difference_cmap, clim=(-top, top),
                       scalar_bar_title="weight - Sibson")
        cut, given = int((d < -DIFFERS).sum()), int((d > DIFFERS).sum())
        return Layer(f"Rig weight - Sibson coordinate of {fp}", [lm, *others], label, notes=[
            f"rig weight - Sibson coordinate: min {d.min():.3f}, max {d.max():.3f}",
            f"{cut} vertices where the rig takes more than {DIFFERS:g} of {fp}'s share away "
            f"(region, border, cell rules), {given} where it gives {fp} more (shares of "
            f"masked sites)",
        ])
