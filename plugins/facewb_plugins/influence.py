"""Influence regions of feature points: edge depth, natural neighbours, and the rig's region."""

from __future__ import annotations

import numpy as np
import pyvista as pv
import scipy.sparse as sp

from workbench.geometry import regions
from workbench.view.plugin import Label, Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import (
    Session,
    accessory_meshes,
    feature_point_arg,
    local_hops,
    rig_sibson,
    site_index,
    skin_vertex,
    unit_name,
)

#: Categories of the "point" mode (integer field -> legend label).
OUTSIDE, EDGE_ONLY, NATURAL_ONLY, BOTH_CUT, INFLUENCE = range(5)
POINT_CATEGORIES = {
    OUTSIDE: "outside",
    EDGE_ONLY: "edge depth only",
    NATURAL_ONLY: "natural neighbour only",
    BOTH_CUT: "both, cut by the rig's cell rule",
    INFLUENCE: "influence region (rig weight > 0)",
}
#: Colour classes of the "partition" mode: 0 is the skin no feature point moves.
PARTITION_COLOURS = 9

def vertex_cells(V: np.ndarray, F: np.ndarray) -> tuple[pv.PolyData, np.ndarray]:
    """The mesh cut into one cell per vertex corner, for drawing per-vertex categories.

    Each triangle ``(a, b, c)`` is split into three quads, one per corner
    (corner, edge midpoint, centroid, edge midpoint), so each vertex owns the
    quads around it: its barycentric dual cell. A categorical field stored on
    these cells is drawn with crisp borders half-way between vertices; on the
    triangles themselves the renderer would interpolate the integers and show
    false intermediate categories along every border.

    Parameters
    ----------
    V
        (n, 3) vertices, model units.
    F
        (m, 3) int triangles.

    Returns
    -------
    mesh
        PolyData of 3m quads; its first n points are ``V`` in order.
    owner
        (3m,) int: the vertex each quad belongs to (index into ``V``).
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n, m = len(V), len(F)
    a, b, c = F.T
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(e, axis=0, return_inverse=True)
    ab, bc, ca = (n + inverse.reshape(3, m))
    g = n + len(unique) + np.arange(m)
    points = np.vstack([V, 0.5 * (V[unique[:, 0]] + V[unique[:, 1]]), V[F].mean(axis=1)])
    quads = np.vstack([
        np.stack([a, ab, g, ca], axis=1),
        np.stack([b, bc, g, ab], axis=1),
        np.stack([c, ca, g, bc], axis=1),
    ])
    cells = np.hstack([np.full((len(quads), 1), 4, dtype=np.int64), quads]).ravel()
    return pv.PolyData(points, cells), np.concatenate([a, b, c])


def surface_distance(V: np.ndarray, F: np.ndarray, v: int, metric: str, limit: float
                     ) -> np.ndarray:
    """Distance over the mesh from vertex ``v`` in the rig's metric, ``inf`` beyond ``limit``.

    ``metric="length"``: shortest path along edges, model units
    (:func:`workbench.geometry.regions.edge_distance`); ``"hops"``: edge depth
    (:func:`workbench.geometry.regions.edge_depth`).
    """
    if metric == "hops":
        return regions.edge_depth(F, len(V), v, limit)[0]
    return regions.edge_distance(V, F, v, limit)[0]


def greedy_colouring(adjacency: sp.spmatrix, colours: int) -> np.ndarray:
    """Colour graph nodes so that neighbours differ (smallest-last greedy order).

    Smallest-last ordering needs at most 6 colours on a planar graph (a
    partition of a surface into connected patches); beyond ``colours`` the
    classes wrap around.

    Returns
    -------
    numpy.ndarray
        (N,) int colour per node in ``0..colours-1``.
    """
    A = sp.csr_matrix(adjacency, dtype=bool)
    N = A.shape[0]
    degree = np.asarray(A.sum(axis=1)).ravel().astype(np.int64)
    removed = np.zeros(N, dtype=bool)
    order = []
    for _ in range(N):
        live = np.flatnonzero(~removed)
        k = int(live[np.argmin(degree[live])])  # ties: lowest index, deterministic
        order.append(k)
        removed[k] = True
        nb = A.indices[A.indptr[k]:A.indptr[k + 1]]
        degree[nb[~removed[nb]]] -= 1
    colour = np.full(N, -1, dtype=np.int64)
    for k in reversed(order):
        nb = A.indices[A.indptr[k]:A.indptr[k + 1]]
        used = set(colour[nb][colour[nb] >= 0].tolist())
        c = next(i for i in range(len(used) + 1) if i not in used)
        colour[k] = c % colours
    return colour


class InfluenceRegions:
    """Which skin vertices a feature point moves, and why.

    ``mode="point"`` shows, for one feature point, the two ingredients of its
    influence region and the region the rig actually uses, as categories:

    - the **edge-depth region**: vertices closer than ``depth`` over the mesh,
      in the rig's metric (path length along edges in model units for the
      default ``metric="length"`` rig, hop count for a ``metric="hops"`` rig),
      ``h(v) < depth`` exactly as the rig compares it;
    - the **natural-neighbour region**: vertices whose Sibson coordinate for
      the point's site is > 0, with the rig's sites (``rig.sites``: skin
      feature points, free points and the enclosing cage);
    - the **influence region**: where the rig's weight of the point is > 0
      (``rig.region(fp)``), drawn over the others.

    Why it matters: natural neighbours alone reach far across the head (a
    3D Delaunay neighbour can be on the other side of the mouth or the
    skull); edge depth alone reaches round every slit corner. The rig keeps
    the intersection and applies a third rule, the topological cell grown by
    its margin (``workbench.animation.rig``), which removes the far side of a slit — the
    lower lip from an upper-lip point. The vertices it removes are the
    category "both, cut by the rig's cell rule". The exact relation, at the
    rig's own depth: ``rig.region(fp) == edge_depth & natural & cell``, so the
    influence region always lies within "both" (tested); with the cell rule
    switched off (a rig with ``border="cut"`` and an unbounded margin) it
    equals ``edge_depth & natural`` for the slit-corner points, whose margin
    is not capped (tested). The smooth border band changes the weights, not
    the region: the smoothstep factors are zero only where the cell and depth
    rules already cut. With another ``depth`` the first two categories follow
    the parameter while "influence region" stays the rig's.

    ``mode="partition"`` shows all feature points at once: each skin vertex
    coloured by the feature point with the largest rig weight there (grey:
    no point moves it), with the ids as labels. Neighbouring patches get
    different colours (a greedy graph colouring), so the colours are classes,
    not identities: read the ids.
    """

    name = "influence-regions"
    title = "Influence regions"
    description = (
        "Edge-depth region, natural-neighbour region and the rig's influence region of a "
        "feature point, or the partition of the skin by the feature point of largest weight."
    )
    #: docs/make_gallery.py: a cheek point, whose five categories all show in a
    #: three-quarter view (2.2's region is a few millimetres of upper lip)
    gallery = {"model": "generic-b", "params": {"fp": "5.3"}, "view": "three-quarter"}
    parameters = (
        Param("fp", "fp", None, "feature point (default: the selected one; mode 'point')"),
        Param("depth", "float", None,
              "mode 'point': edge depth, in the rig's metric: model units of path length "
              "along edges (metric 'length', the default) or hops (metric 'hops'); vertices "
              "with h < depth; default: the rig's depth for this point", minimum=0.0),
        Param("mode", "choice", "point",
              "'point': regions of one feature point; 'partition': all points at once",
              choices=("point", "partition")),
    )

    def compute(self, session: Session, fp: str | None = None, depth: float | None = None,
                mode: str = "point") -> Layer:
        """The regions as a :class:`~workbench.view.plugin.Layer` (see the class docstring)."""
        if mode == "partition":
            return self._partition(session)
        return self._point(session, feature_point_arg(session, fp), depth)

    # -- one feature point ---------------------------------------------------
    def _point(self, session: Session, fp: str, depth: float | None) -> Layer:
        model = session.model
        v = skin_vertex(model, fp)
        rig = session.rig()
        skin = model.skin
        V, F = skin.vertices, skin.faces
        metric = rig.metric
        unit = "hops" if metric == "hops" else unit_name(model)
        moving = fp in rig.extents
        if depth is None:
            if moving:
                depth = rig.extents[fp][0]
            else:
                depth = local_hops(V, F, v, rig.depth) if metric == "hops" else rig.depth
        depth = float(depth)
        if not np.isfinite(depth) or depth <= 0:
            raise PluginParamError(f"parameter depth: must be a positive distance, got {depth}")

        h = surface_distance(V, F, v, metric, depth)
        edge_region = h < depth
        j = site_index(rig, fp)
        natural = regions.natural_neighbour_region(rig_sibson(rig), j)
        influence = rig.region(fp) if moving else np.zeros(len(V), dtype=bool)

        category = edge_region.astype(np.int64) + 2 * natural.astype(np.int64)
        category[influence] = INFLUENCE
        mesh, owner = vertex_cells(V, F)
        mesh.cell_data["region"] = category[owner]
        mesh.cell_data["vertex"] = owner
        for key, arr in (("category", category), ("edge-depth region", edge_region),
                         ("natural-neighbour region", natural), ("influence region", influence),
                         ("surface distance", h)):
            mesh.field_data[key] = arr.astype(np.int8) if arr.dtype == bool else arr
        lm = LayerMesh(mesh, scalars="region", categories=POINT_CATEGORIES,
                       scalar_bar_title=f"regions of {fp}")
        label = Label(V[v][None], [fp])

        depth_text = f"{depth:g} hops" if metric == "hops" else f"{depth:.3g} {unit}"
        counts = np.bincount(category, minlength=len(POINT_CATEGORIES))
        table = [{"category": POINT_CATEGORIES[k], "vertices": int(counts[k])}
                 for k in POINT_CATEGORIES]
        notes = [
            f"edge depth: h < {depth_text} ({metric} metric of the rig), "
            f"{int(edge_region.sum())} vertices",
            f"natural neighbours of site {j} ({len(rig.sites)} sites incl. the cage): "
            f"{int(natural.sum())} vertices",
            f"influence region used by the rig: {int(influence.sum())} vertices",
        ]
        if not moving:
            notes.append(f"{fp} is moved by no FAP this model supports: the rig gives it no region")
        outside = int((influence & ~(edge_region & natural)).sum())
        if outside:
            notes.append(f"{outside} vertices of the rig's region lie outside edge depth x natural "
                         f"neighbours at this depth (the rig uses its own depth)")
        title = f"Influence regions of {fp} (edge depth {depth_text})"
        return Layer(title, [lm, *accessory_meshes(model, textures=session.textures)], [label],
                     table=table, notes=notes)

    # -- all feature points ----------------------------------------------------
    def _partition(self, session: Session) -> Layer:
        model = session.model
        rig = session.rig()
        skin = model.skin
        V, F = skin.vertices, skin.faces
        fp_ids = rig.kinematics.fp_ids
        W = sp.csr_matrix(rig.W)
        strongest = np.asarray(W.max(axis=1).toarray()).ravel()
        owner_fp = np.asarray(W.argmax(axis=1)).ravel()
        owner_fp[strongest <= 0] = -1
        used = np.unique(owner_fp[owner_fp >= 0])
        # Patches that touch along an edge need different colours.
        local = np.full(len(fp_ids), -1, dtype=np.int64)
        local[used] = np.arange(len(used))
        e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        pa, pb = local[owner_fp[e[:, 0]].clip(0)], local[owner_fp[e[:, 1]].clip(0)]
        keep = (owner_fp[e[:, 0]] >= 0) & (owner_fp[e[:, 1]] >= 0) & (pa != pb)
        G = sp.coo_matrix((np.ones(int(keep.sum())), (pa[keep], pb[keep])),
                          shape=(len(used), len(used)))
        colour_of = greedy_colouring(G + G.T, PARTITION_COLOURS) + 1
        colour = np.zeros(len(V), dtype=np.int64)
        moved = owner_fp >= 0
        colour[moved] = colour_of[local[owner_fp[moved]]]

        mesh, cell_owner = vertex_cells(V, F)
        mesh.cell_data["patch colour"] = colour[cell_owner]
        mesh.cell_data["vertex"] = cell_owner
        mesh.field_data["owner"] = owner_fp  # column of kinematics.fp_ids, -1: does not move
        categories = {0: "moved by no feature point",
                      **{k: f"colour class {k}" for k in range(1, PARTITION_COLOURS + 1)}}
        lm = LayerMesh(mesh, scalars="patch colour", categories=categories,
                       show_scalar_bar=False)
        ids = [fp_ids[k] for k in used]
        label = Label(np.array([model.position(i) for i in ids]).reshape(-1, 3), ids)
        owned = np.bincount(owner_fp[moved], minlength=len(fp_ids))
        region = np.asarray((W > 0).sum(axis=0)).ravel()
        table = [{"fp": fp_ids[k], "vertices owned": int(owned[k]),
                  "region vertices": int(region[k])} for k in used]
        notes = [f"{int(moved.sum())} of {len(V)} skin vertices move; "
                 f"{len(used)} feature points own at least one vertex",
                 "colours are classes (neighbouring patches differ); the labels name the points"]
        return Layer("Skin partition by the feature point of largest weight",
                     [lm, *accessory_meshes(model, textures=session.textures)], [label],
                     table=table, notes=notes)
