"""Geodesic distance and edge depth from a feature point, their regions and the rig's region."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.errors import WorkbenchError
from workbench.geometry import regions, topology
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import Label, Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import (
    Session,
    accessory_meshes,
    feature_point_arg,
    local_hops,
    outward_normals,
    skin_vertex,
    unit_name,
)

#: Iso-lines per region radius (the field is drawn up to twice the radius).
ISO_PER_RADIUS = 4
#: Lines are lifted this far (fraction of the face size) off the surface along its
#: normal, so that the surface does not hide half of them.
LINE_LIFT = 0.002
REGION_COLOUR = (0.0, 0.0, 0.0)
RIG_COLOUR = (0.9, 0.1, 0.6)


def geodesic_field(V: np.ndarray, F: np.ndarray, source: int, method: str) -> np.ndarray:
    """Geodesic distance from one vertex (model units), ``inf`` where it is not defined.

    ``method`` is ``"heat"`` or ``"exact"`` (:func:`workbench.geometry.regions.geodesic_distance`).
    Zero-area faces are left out first: they carry no surface, and libigl
    fails on them (the heat method returns NaN everywhere, the exact one runs
    out of memory). Vertices off the source's connected component, or on
    zero-area faces only, get ``inf`` (the heat method would give them
    meaningless numbers).

    Raises
    ------
    WorkbenchError
        The source lies on zero-area faces only, or libigl returned non-finite
        distances on the source's component.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    keep = np.setdiff1d(np.arange(len(F)), topology.degenerate_faces(V, F))
    used = np.unique(F[keep])
    index = np.full(n, -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    if index[source] < 0:
        raise WorkbenchError(f"skin vertex {source} lies on zero-area faces only: "
                             f"no geodesic distance from it")
    sub = index[F[keep]]
    d = regions.geodesic_distance(V[used], sub, int(index[source]), method)
    reach = np.isfinite(regions.edge_depth(sub, len(used), int(index[source]))[0])
    if not np.isfinite(d[reach]).all():
        raise WorkbenchError(f"the {method} geodesic distance from skin vertex {source} is "
                             f"not finite on {int((~np.isfinite(d[reach])).sum())} vertices")
    out = np.full(n, np.inf)
    out[used[reach]] = d[reach]
    return out


def hop_field(F: np.ndarray, n: int, source: int) -> np.ndarray:
    """Edge depth (hop count) from one vertex, ``inf`` where unreachable."""
    return regions.edge_depth(F, n, source)[0]


def lifted_contours(mesh: pv.PolyData, scalars: np.ndarray, levels: np.ndarray, lift: float
                    ) -> pv.PolyData:
    """Iso-lines of a vertex field, moved ``lift`` model units off the surface along its normal.

    Non-finite values are replaced by a value above every level (no line there).
    """
    m = pv.PolyData(mesh.points.copy(), mesh.faces.copy())
    s = np.asarray(scalars, dtype=np.float64)
    top = float(np.max(levels)) if len(levels) else 0.0
    m.point_data["f"] = np.where(np.isfinite(s), s, 2.0 * abs(top) + 1.0)
    m.point_data["n"] = outward_normals(m)  # so that lines sit in front of the skin
    lines = m.contour(isosurfaces=list(map(float, levels)), scalars="f")
    if lines.n_points:
        lines.points = np.asarray(lines.points) + lift * np.asarray(lines.point_data["n"])
    return lines


class GeodesicRegions:
    """How far over the skin every vertex is from a feature point, and which region that gives.

    The skin is coloured by the chosen distance field from the feature point:

    - ``field="geodesic"``: geodesic distance over the surface, model units
      (``method="heat"``: the heat method, fast, a few percent off — see the
      tests; ``method="exact"``: exact polyhedral distance, about a second per
      source on 10k vertices);
    - ``field="edge-depth"``: edge depth, the hop count of Noh et al.
      (``scipy.sparse.csgraph`` breadth-first distances).

    Thin black iso-lines every ``radius / 4`` (about ``depth / 4`` hops, a
    whole number) up to twice the radius, a thick black line at the region's
    border: ``distance <= radius`` (model units) or ``hops <= depth``. The
    thick magenta line is the border of the influence region the rig actually
    uses (``rig.region(fp)``), so the picture says how the rig's region
    relates to a plain distance disc: where it stops short (the other side of
    a slit, a competing feature point), where it follows the surface.

    Why it matters: a region defined by distance over the surface follows
    the topology (the walk round a mouth corner), a Euclidean ball would
    not; hop counts depend on the meshing (finer mesh, more hops), geodesic
    distance does not. The table gives each region's size and its overlap
    with the rig's region.
    """

    name = "geodesic-regions"
    title = "Geodesic regions"
    description = (
        "Geodesic distance (heat or exact) or edge depth from a feature point with iso-lines, "
        "the region within a radius / depth, and the rig's influence region as an outline."
    )
    #: docs/make_gallery.py: an eyebrow point, whose rig region (a strip between its
    #: neighbours) is clearly not a geodesic disc
    gallery = {"model": "generic-b", "params": {"fp": "4.1"}, "view": "three-quarter"}
    parameters = (
        Param("fp", "fp", None, "feature point (default: the selected one)"),
        Param("field", "choice", "geodesic",
              "'geodesic': distance over the surface (model units); 'edge-depth': hops",
              choices=("geodesic", "edge-depth")),
        Param("method", "choice", "heat",
              "geodesic method: 'heat' (fast, approximate) or 'exact' (~1 s per 10k vertices)",
              choices=("heat", "exact")),
        Param("radius", "float", None,
              "region radius, model units (default: the rig's depth)", minimum=0.0),
        Param("depth", "int", None,
              "region depth, hops (default: the radius over the local mean edge length)",
              minimum=0),
        Param("cmap", "cmap", "viridis", "colour map of the distance field"),
    )

    def compute(self, session: Session, fp: str | None = None, field: str = "geodesic",
                method: str = "heat", radius: float | None = None, depth: int | None = None,
                cmap: str = "viridis") -> Layer:
        """The distance field, its iso-lines and the region borders (see the class docstring)."""
        model = session.model
        fp = feature_point_arg(session, fp)
        v = skin_vertex(model, fp)
        rig = session.rig()
        skin = model.skin
        V, F = skin.vertices, skin.faces
        n = len(V)
        units = unit_name(model)
        radius = float(rig.depth if radius is None else radius)
        if not (np.isfinite(radius) and radius > 0):
            raise PluginParamError(f"parameter radius: must be a positive distance, got {radius}")
        depth = local_hops(V, F, v, radius) if depth is None else int(depth)
        if depth < 1:
            raise PluginParamError(f"parameter depth: must be at least 1 hop, got {depth}")

        hops = hop_field(F, n, v)
        hop_region = hops <= depth
        rig_region = rig.region(fp) if fp in rig.extents else np.zeros(n, dtype=bool)
        mesh = part_to_polydata(skin)
        mesh.point_data["edge depth"] = hops
        rows = [("edge depth", f"<= {depth} hops", hop_region)]
        if field == "geodesic":
            dist = geodesic_field(V, F, v, method)
            mesh.point_data["geodesic distance"] = dist
            geo_region = dist <= radius
            rows.insert(0, ("geodesic", f"<= {radius:.3g} {units} ({method})", geo_region))
            shown, region, reach = dist, geo_region, radius
            bar = f"distance ({unit_name(model, short=True)})"
            what = f"geodesic distance from {fp} ({method} method)"
            border = f"distance <= {radius:.3g} {units}"
        else:
            shown, region, reach = hops, hop_region, float(depth)
            bar = "edge depth (hops)"
            what = f"edge depth from {fp}"
            border = f"hops <= {depth}"
        mesh.point_data["region"] = region.astype(np.int8)
        mesh.point_data["rig region"] = rig_region.astype(np.int8)

        lift = LINE_LIFT * model.size
        if field == "edge-depth":
            # Hops are integers on the vertices: lines half-way between two rings, every
            # whole number of hops.
            half, step, step_text = 0.5, float(max(1, round(reach / ISO_PER_RADIUS))), "hops"
        else:
            half, step, step_text = 0.0, reach / ISO_PER_RADIUS, units
        levels = np.arange(1, int(2 * reach / step) + 1) * step
        iso = levels[np.abs(levels - reach) > 1e-9 * reach] + half
        meshes = [LayerMesh(mesh, scalars=bar_key(field), cmap=cmap, clim=(0.0, 2.0 * reach),
                            scalar_bar_title=bar)]
        lines = [(shown, iso, (0.15, 0.15, 0.15), 1.0, lift),
                 (shown, np.array([reach + half]), REGION_COLOUR, 4.0, lift),
                 (rig_region.astype(np.float64), np.array([0.5]), RIG_COLOUR, 4.0, 2 * lift)]
        for values, levels, colour, width, up in lines:
            contour = lifted_contours(mesh, values, levels, up)
            if contour.n_points:  # no line: the level is beyond the mesh, or no rig region
                meshes.append(LayerMesh(contour, color=colour, line_width=width,
                                        show_scalar_bar=False, smooth_shading=False))
        meshes += accessory_meshes(model, textures=session.textures)

        n_rig = int(rig_region.sum())
        table = []
        for name, rule, mask in rows:
            both = int((mask & rig_region).sum())
            union = int((mask | rig_region).sum())
            table.append({"region": name, "rule": rule, "vertices": int(mask.sum()),
                          "in rig region": both,
                          "overlap (IoU)": both / union if union else float("nan")})
        table.append({"region": "rig influence", "rule": "weight > 0", "vertices": n_rig,
                      "in rig region": n_rig, "overlap (IoU)": 1.0 if n_rig else float("nan")})
        notes = [f"black: {what}, iso-lines every {step:.3g} {step_text}, thick at the region "
                 f"border ({border}); magenta: border of the rig's influence region "
                 f"({n_rig} vertices)"]
        if not rig_region.any():
            notes.append(f"{fp} is moved by no FAP this model supports: the rig gives it no region")
        title = f"{what[0].upper()}{what[1:]}, region {border}"
        return Layer(title, meshes, [Label(V[v][None], [fp])], table=table, notes=notes)


def bar_key(field: str) -> str:
    """Name of the point array the picture colours by."""
    return "geodesic distance" if field == "geodesic" else "edge depth"
