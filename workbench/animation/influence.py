"""The steps that build the rig's skin operator, one function each, in the order they run.

:func:`workbench.animation.rig.build_rig` calls them in this order:

1. :func:`skin_sites` — sites and cage: the Sibson sites of the skin;
2. :func:`surface_distances` — the edge-depth region: distances over the mesh's edges
   (from the sites :func:`distance_rows` names);
3. :func:`natural_neighbours` — the natural-neighbour region: Sibson coordinates of the skin;
4. :func:`cell_rule` — each point's topological cell, its depth, margin and taper;
5. :func:`border_factors` — the smooth factors that bring a weight to zero at the borders;
6. :func:`exclude_masked_sites` — coordinates recomputed without the sites masked away;
7. :func:`masked_weights` and :func:`skin_operator` — weights, renormalised, and the
   feature-point rows.

All arrays are over the skin's vertices (``n``) and the sites (``M``: the ``k``
feature-point sites first, then the free points and the cage); distances are in model
units (or hops for ``metric="hops"``), weights and factors are dimensionless. The values
carried from step to step are aligned with the stored entries of the Sibson matrix in CSC
order (``S.indices`` / ``S.data``): every weight of the rig lives inside the natural-
neighbour region, so nothing outside it is ever computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from workbench.animation.motion import Kinematics
from workbench.errors import WorkbenchError
from workbench.geometry import regions
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import (
    kernel_threads,
    sibson_coordinates,
    sibson_coordinates_without,
)
from workbench.model import FaceModel

__all__ = [
    "COMPETITORS",
    "EXCLUDE_KEEP",
    "EXCLUDE_MIN",
    "EXCLUDE_SHARE",
    "JUNCTIONS",
    "RENORMALISE_FLOOR",
    "ROW_TOLERANCE",
    "TWIN_OFFSET",
    "Cells",
    "Distances",
    "Sites",
    "border_factors",
    "cell_rule",
    "distance_rows",
    "exclude_masked_sites",
    "masked_weights",
    "natural_neighbours",
    "skin_operator",
    "skin_sites",
    "smoothstep",
    "surface_distances",
]

#: Feature points where the contours on the two sides of a slit meet: the lip corners
#: (inner and outer) and the eye corners.
JUNCTIONS = frozenset({"2.4", "2.5", "8.3", "8.4", "3.7", "3.8", "3.11", "3.12"})
#: Feature points that bound the topological cells of the others (:func:`cell_rule`):
#: the slit corners and the eyelid margins (3.1-3.4: the brow and the cheek must not
#: lift a lid edge the lid FAPs hold).
COMPETITORS = JUNCTIONS | frozenset({"3.1", "3.2", "3.3", "3.4"})
#: Masked-away Sibson share over which a vertex's coordinates pass from the full diagram
#: to the diagram without the masked sites (:func:`exclude_masked_sites`).
EXCLUDE_SHARE = (0.1, 0.4)
#: Smallest Sibson coordinate of a masked site for it to leave a vertex's diagram.
EXCLUDE_MIN = 0.02
#: Share of the full diagram's coordinates every vertex keeps (:func:`exclude_masked_sites`).
EXCLUDE_KEEP = 0.05
#: Pools smaller than this name their sets by one int64 bit mask each.
_BITS = 63
#: Smallest divisor of the renormalisation (:func:`skin_operator`).
RENORMALISE_FLOOR = 0.5
#: A feature-point row may deviate from the unit row by this much before enforcement
#: is refused (larger means the Sibson coordinates are wrong, not rounded).
ROW_TOLERANCE = 1e-6
#: How far (in units of the vertex's mean edge length) a feature-point site is moved off a
#: coincident twin vertex, into the vertex's own side: enough for Qhull, nothing to see.
TWIN_OFFSET = 1e-3


def smoothstep(x: np.ndarray) -> np.ndarray:
    """C1 step ``3x^2 - 2x^3`` on [0, 1], 0 below, 1 above."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


# -- 1. sites and cage -----------------------------------------------------------------


@dataclass(frozen=True)
class Sites:
    """The Sibson sites of the skin (:func:`skin_sites`).

    Attributes
    ----------
    vertex
        (k,) int64 skin vertex of each feature-point site, ascending (one site per vertex).
    owners
        k tuples: the feature points on each site's vertex, as columns of
        ``kinematics.fp_ids``.
    positions
        (M, 3) model units: the k feature-point sites, the free points, then the cage.
    twins
        Groups of coincident site vertices (a closed slit), whose sites were set apart.
    """

    vertex: np.ndarray
    owners: tuple[tuple[int, ...], ...]
    positions: np.ndarray
    twins: tuple[tuple[int, ...], ...]

    @property
    def k(self) -> int:
        """Number of feature-point sites (the first columns of the Sibson matrix)."""
        return len(self.vertex)


def skin_sites(model: FaceModel, kin: Kinematics, cage_margin: float, notes: list[str]) -> Sites:
    """Sites and cage: one site per skin vertex carrying feature points, the free points
    (7.1: fixed relative to the head) and an enclosing cage around skin and sites.

    Points bound to other parts (pupils, teeth, tongue) are left out: they move rigidly with
    their parts, so as fixed skin anchors they would hold the lips back when the jaw opens.
    Coincident site vertices (the two lips of a closed slit) are set :data:`TWIN_OFFSET`
    of an edge apart (:func:`apart`); a free point on a skin site is not repeated.

    Parameters
    ----------
    model, kin
        The face and its kinematics (for the feature points' columns).
    cage_margin
        Margin of the cage, a fraction of the bounding-box diagonal
        (:func:`workbench.geometry.cage.enclosing_cage`).
    notes
        Remarks are appended here (points sharing a vertex, twins).

    Returns
    -------
    Sites
    """
    skin = model.skin
    V, F = skin.vertices, skin.faces
    by_vertex: dict[int, list[int]] = {}
    for i, fp in enumerate(model.feature_points.values()):
        if fp.bound and fp.part == skin.name:
            by_vertex.setdefault(int(fp.vertex), []).append(i)
    for v, cols in by_vertex.items():
        if len(cols) > 1:
            ids = ", ".join(kin.fp_ids[c] for c in cols)
            notes.append(f"feature points {ids} share skin vertex {v}: it moves by their mean")
    site_vertex = np.array(sorted(by_vertex), dtype=np.int64)
    diag = model.size
    site_pos, twins = apart(V, F, site_vertex, 1e-9 * diag)
    if twins:
        ids = "; ".join(", ".join(kin.fp_ids[c] for v in g for c in by_vertex[int(v)])
                        for g in twins)
        notes.append(f"feature points on coincident vertices (a closed slit: {ids}): their "
                     f"Delaunay sites are set {TWIN_OFFSET:g} of an edge apart, each into "
                     "its own side")
    sites = [site_pos]
    for fp in model.feature_points.values():
        if not fp.bound:
            near = np.linalg.norm(V[site_vertex] - fp.position, axis=1) if len(site_vertex) else []
            if len(near) and np.min(near) < 1e-9 * diag:
                continue  # coincides with a skin point: already a site
            sites.append(fp.position[None])
    inner = np.vstack(sites)
    cage = enclosing_cage(np.vstack([V, inner]), margin=cage_margin)
    return Sites(vertex=site_vertex,
                 owners=tuple(tuple(by_vertex[int(v)]) for v in site_vertex),
                 positions=np.vstack([inner, cage]),
                 twins=tuple(tuple(g) for g in twins))


def apart(V: np.ndarray, F: np.ndarray, site_vertex: np.ndarray, tol: float
          ) -> tuple[np.ndarray, list[list[int]]]:
    """Site positions of ``site_vertex``, with coincident vertices (the two lips of a closed
    slit, as CANDIDE-3 has them) moved apart towards their own one-ring's centroid.

    Parameters
    ----------
    V, F
        (n, 3) skin vertices (model units) and (m, 3) triangles.
    site_vertex
        (k,) vertices of the sites.
    tol
        Distance below which two vertices coincide, model units.

    Returns
    -------
    positions : numpy.ndarray
        (k, 3) model units.
    twins : list of list of int
        The groups of coincident site vertices.
    """
    P = V[site_vertex].copy()
    if len(P) < 2:
        return P, []
    close = cKDTree(P).query_pairs(tol, output_type="ndarray")
    if not len(close):
        return P, []
    A = regions.vertex_adjacency(F, len(V))
    pairs = sp.coo_matrix((np.ones(len(close)), (close[:, 0], close[:, 1])),
                          shape=(len(P), len(P)))
    _, label = connected_components(pairs, directed=False)
    sizes = np.bincount(label)
    twins = [np.flatnonzero(label == c) for c in np.flatnonzero(sizes > 1)]
    for g in twins:
        for k in g:
            v = int(site_vertex[k])
            ring = A[v].indices
            if not len(ring):
                continue
            towards = V[ring].mean(axis=0) - V[v]
            length = float(np.linalg.norm(towards))
            if length > 0:
                edge = float(np.linalg.norm(V[ring] - V[v], axis=1).mean())
                P[k] = V[v] + TWIN_OFFSET * edge * towards / length
    return P, [[int(site_vertex[k]) for k in g] for g in twins]


# -- 2. edge-depth region --------------------------------------------------------------


@dataclass(frozen=True)
class Distances:
    """Distances over the mesh from each feature-point site (:func:`surface_distances`).

    Attributes
    ----------
    h
        (k, n) float64 distance of every skin vertex from each site's vertex along mesh
        edges: model units (``metric="length"``) or hops; ``inf`` beyond the depth, and
        on the rows of sites whose distances no later step reads (:func:`distance_rows`).
    local
        (k, 2) each site's depth and margin in the same units.
    edge
        (n,) mean length of each vertex's edges, model units.
    step
        The smallest margin allowed: one hop, or a millionth of the face size.
    metric
        ``"length"`` or ``"hops"``.
    """

    h: np.ndarray
    local: np.ndarray
    edge: np.ndarray
    step: float
    metric: str


def distance_rows(sites: Sites, kin: Kinematics, moves: np.ndarray) -> np.ndarray:
    """The sites whose distances the later steps read: the moving ones (their border
    factors, :func:`border_factors`, and their cell margins) and the competitors (every
    vertex's rivals, :func:`cell_rule`). A fixed site that bounds no cell needs none.

    Parameters
    ----------
    sites, kin
        The sites and the kinematics (feature-point ids of each site).
    moves
        (K,) bool per feature point: whether any FAP moves it.

    Returns
    -------
    numpy.ndarray
        (k,) bool.
    """
    ids = kin.fp_ids
    return np.array([any(moves[c] or ids[c] in COMPETITORS for c in o) for o in sites.owners],
                    bool)


def surface_distances(V: np.ndarray, F: np.ndarray, site_vertex: np.ndarray, depth: float,
                      margin: float, metric: str, size: float,
                      needed: np.ndarray | None = None) -> Distances:
    """The edge-depth region (Noh et al.): how far each vertex is from each site's vertex.

    Parameters
    ----------
    V, F
        (n, 3) skin vertices (model units) and (m, 3) triangles.
    site_vertex
        (k,) vertices of the feature-point sites.
    depth, margin
        Model units. With ``metric="hops"`` each is converted to hops per site with the
        local mean edge length (of the vertices within ``depth`` of it), at least 1.
    metric
        ``"length"``: shortest path length along edges
        (:func:`workbench.geometry.regions.edge_distance`), searched up to ``depth``;
        ``"hops"``: hop counts (:func:`workbench.geometry.regions.edge_depth`).
    size
        The face size (bounding-box diagonal), model units.
    needed
        (k,) bool: the sites to search from (:func:`distance_rows`); the other rows stay
        ``inf``. None: all.

    Returns
    -------
    Distances
    """
    n = len(V)
    need = (np.ones(len(site_vertex), bool) if needed is None
            else np.asarray(needed, dtype=bool))
    h = np.full((len(site_vertex), n), np.inf)
    edges = regions.mesh_edges(F, n)
    edge = regions.vertex_edge_length(V, F, edges=edges)
    if metric == "hops":
        ell = regions.local_edge_length(V, F, site_vertex, depth)
        local = [(max(1, round(depth / e)), max(1, round(margin / e))) for e in ell]
        limit = max(d for d, _ in local)
        A = regions.vertex_adjacency(F, n, edges=edges)
        if need.any():
            h[need] = regions.edge_depth(None, n, site_vertex[need], limit, adjacency=A)
        return Distances(h, np.array(local, dtype=np.float64), edge, 1.0, metric)
    A = regions.length_adjacency(V, F, edges=edges)
    if need.any():
        h[need] = regions.edge_distance(V, None, site_vertex[need], depth, adjacency=A,
                                        workers=kernel_threads())
    local = np.tile([depth, margin], (len(site_vertex), 1))
    return Distances(h, local, edge, 1e-6 * size, metric)


# -- 3. natural-neighbour region -------------------------------------------------------


def natural_neighbours(sites: Sites, V: np.ndarray) -> sp.csc_matrix:
    """The natural-neighbour region: Sibson coordinates of the skin vertices on the sites.

    Parameters
    ----------
    sites
        From :func:`skin_sites`.
    V
        (n, 3) skin vertices, model units (inside the cage).

    Returns
    -------
    scipy.sparse.csc_matrix
        (n, M) dimensionless, sorted indices, no stored zeros: ``S[v, s] > 0`` where s is a
        natural neighbour of v.
    """
    S = sp.csc_matrix(sibson_coordinates(sites.positions, V))
    S.sort_indices()
    return S


# -- 4. cell rule ----------------------------------------------------------------------


@dataclass(frozen=True)
class Cells:
    """Each feature-point site's region (:func:`cell_rule`).

    Attributes
    ----------
    spans
        (k, 4): depth ``d_j``, cell margin ``m_j`` (capped near a slit corner), taper start
        ``inner_j`` before the bisector, and the depth band (the uncapped margin); in the
        distances' units.
    rival1, rival2, nearest
        (n,) the distance to the nearest competitor, to the second nearest, and which
        site row is the nearest (-1: none): ``h_c`` for site j is ``rival2`` where j is the
        nearest competitor itself, ``rival1`` elsewhere.
    moves
        (k,) bool: a FAP moves one of the site's feature points.
    """

    spans: np.ndarray
    rival1: np.ndarray
    rival2: np.ndarray
    nearest: np.ndarray
    moves: np.ndarray

    def rival(self, s: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Distance from vertices ``rows`` to the nearest competitor other than site ``s``
        (elementwise; ``inf`` where there is none)."""
        return np.where(self.nearest[rows] == s, self.rival2[rows], self.rival1[rows])


def cell_rule(dist: Distances, sites: Sites, kin: Kinematics, moves: np.ndarray) -> Cells:
    """The topological cell of each feature point, grown by its margin.

    A vertex v is in the cell of site j while ``beyond_j(v) = (h_j(v) - h_c(v)) / 2 <
    m_j``, ``h_c`` the distance to the nearest *competitor* other than j: the slit corners
    (:data:`JUNCTIONS`) and the eyelid margins 3.1-3.4 (:data:`COMPETITORS`). Across a slit
    the walk from j has to go round the corner, where the corner point is nearer, so
    upper-lip FAPs never reach the lower lip (topology decides, not distance). Other points
    do not bound cells: their Sibson coordinates already interpolate smoothly. The margin
    is capped at half the distance to the nearest corner point (less one edge at the
    corner for the length metric), so that rounding on a coarse mesh cannot carry a region
    round the corner. The taper starts ``inner_j = min(margin, h_c(v_j) / 2)`` before the
    bisector, so the factor is exactly 1 at the point itself.

    Parameters
    ----------
    dist
        From :func:`surface_distances`.
    sites, kin
        The sites and the kinematics (feature-point ids of each site).
    moves
        (K,) bool per feature point (column of ``kin.fp_ids``): whether any FAP moves it.

    Returns
    -------
    Cells
    """
    h, ids = dist.h, kin.fp_ids
    n = h.shape[1]
    is_junction = np.array([any(ids[c] in JUNCTIONS for c in o) for o in sites.owners], bool)
    competing = np.array([any(ids[c] in COMPETITORS for c in o) for o in sites.owners], bool)
    comp = np.flatnonzero(competing)
    rival1 = np.full(n, np.inf)
    rival2 = np.full(n, np.inf)
    nearest = np.full(n, -1, np.int64)
    if comp.size:
        hc = h[comp]
        first = np.argmin(hc, axis=0)
        rival1 = hc[first, np.arange(n)]
        nearest = comp[first]
        if comp.size > 1:
            hc = hc.copy()
            hc[first, np.arange(n)] = np.inf
            rival2 = hc.min(axis=0)
        nearest = np.where(np.isfinite(rival1), nearest, -1)
    cells_moves = np.array([any(moves[c] for c in o) for o in sites.owners], bool)
    junctions = sites.vertex[is_junction]
    spans = np.empty((sites.k, 4))
    cells = Cells(spans, rival1, rival2, nearest, cells_moves)
    for s, v in enumerate(sites.vertex):
        d_j, m_j = dist.local[s]
        band = m_j
        inner = m_j
        if junctions.size and not is_junction[s]:
            c = int(np.argmin(h[s, junctions]))
            near = float(h[s, junctions[c]])
            if np.isfinite(near):
                # A path may pass beside the corner vertex rather than through it: one
                # edge (at the corner) of slack for the length metric.
                half = (near // 2 if dist.metric == "hops"
                        else 0.5 * near - float(dist.edge[junctions[c]]))
                m_j = max(dist.step, min(m_j, half))
        near = float(cells.rival(np.array([s]), np.array([int(v)]))[0])
        if np.isfinite(near):
            inner = min(inner, 0.5 * near)
        spans[s] = (d_j, m_j, inner, band)
    return cells


# -- 5. border factors -----------------------------------------------------------------


def border_factors(S: sp.csc_matrix, dist: Distances, cells: Cells, border: str) -> np.ndarray:
    """The border factor of each moving site on each of its natural neighbours.

    ``f = psi((d_j - h_j) / band_j) * psi((m_j - beyond_j) / (m_j + inner_j))`` inside
    the edge-depth region (``h_j < d_j``) and the cell (``beyond_j < m_j``), 0 outside,
    ``psi`` the C1 :func:`smoothstep`: the weight goes to zero with a continuous
    derivative at both borders instead of being cut (``border="cut"``: 1 inside, for
    comparison only). Fixed sites, free points and the cage get 1.

    Parameters
    ----------
    S
        (n, M) CSC Sibson coordinates (:func:`natural_neighbours`).
    dist, cells
        From :func:`surface_distances` and :func:`cell_rule`.
    border
        ``"smooth"`` or ``"cut"``.

    Returns
    -------
    numpy.ndarray
        (S.nnz,) dimensionless factors in [0, 1], aligned with ``S.data``.
    """
    out = np.ones(S.nnz)
    col = np.repeat(np.arange(S.shape[1]), np.diff(S.indptr))
    sel = np.flatnonzero(col < cells.moves.size)
    sel = sel[cells.moves[col[sel]]]
    s, rows = col[sel], S.indices[sel]
    d_j, m_j, inner, band = (cells.spans[s, i] for i in range(4))
    hj = dist.h[s, rows]
    with np.errstate(invalid="ignore"):  # inf - inf beyond the depth limit
        beyond = 0.5 * (hj - cells.rival(s, rows))
    keep = (hj < d_j) & (beyond < m_j)
    f = np.zeros(len(sel))
    hard = (m_j <= 0) if border == "smooth" else np.ones(len(sel), bool)
    f[keep & hard] = 1.0
    soft = keep & ~hard
    f[soft] = smoothstep((d_j[soft] - hj[soft]) / band[soft]) * smoothstep(
        (m_j[soft] - beyond[soft]) / (m_j[soft] + inner[soft]))
    out[sel] = f
    return out


# -- 6. masked-site exclusion ----------------------------------------------------------


def exclude_masked_sites(S: sp.csc_matrix, factors: np.ndarray, moving: np.ndarray,
                         sites: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sibson coordinates where the sites that may not act are left out of the diagram.

    Where a vertex loses a share ``E`` of its Sibson weight to moving sites masked out by
    topology (the lower red lip lies in the 3-D Voronoi cell of the upper-lip point 0.3
    mm above it), renormalising the rest cannot rebuild a sound interpolation. Its
    coordinates are recomputed with the masked sites out of the diagram and blended in:
    ``(1 - a) S + a S'``, ``a = (1 - EXCLUDE_KEEP) psi((E - 0.1) / 0.3)``
    (:data:`EXCLUDE_SHARE`), so nothing changes where little is masked and the change is
    continuous in ``E``; ``S'`` counts only where ``S > 0`` (the natural-neighbour region
    stays the full diagram's).

    A site of the *pool* (a moving site whose factor is 0 somewhere it holds at least
    :data:`EXCLUDE_MIN`) is in a vertex's diagram while its factor ``f_s >= t``, and ``S'``
    is the mean over a threshold ``t`` uniform in [0, 1]: one diagram per interval between
    the distinct factors of the vertex, weighted by the interval's length, so ``S'`` is
    continuous in every factor (leaving only the sites masked to zero made the corner
    8.3's weight fall from 0.86 to 0.25 over one edge beside the mouth corner of
    generic-b and flipped 21 triangles, ``docs/animation.md``). A pool site's share of
    ``S'`` is final (its factor acted as the probability of being in the diagram); the
    other sites' share gets its border factor afterwards, as ``S`` does. The vertices are
    grouped by the set of sites they leave out; each distinct set is triangulated once
    and all are solved in one pass
    (:func:`workbench.geometry.sibson.sibson_coordinates_without`).

    Parameters
    ----------
    S
        (n, M) CSC Sibson coordinates of the skin on ``sites``, sorted indices.
    factors
        (S.nnz,) border factors aligned with ``S.data`` (:func:`border_factors`).
    moving
        (k,) bool: the feature-point sites (the first k columns) that move.
    sites, V
        (M, 3) sites and (n, 3) skin vertices, model units.

    Returns
    -------
    blended : numpy.ndarray
        (S.nnz,) ``(1 - a) S + a S'`` without the pool sites' share of ``S'``, aligned with
        ``S.data``: the coordinates the border factors still apply to.
    done : numpy.ndarray
        (S.nnz,) ``a S'`` of the pool sites, aligned with ``S.data``: masked weights
        already.
    """
    n = S.shape[0]
    rows_of = S.indices
    lost = np.zeros(n)
    f_all = np.zeros(S.nnz)  # f_s = masked / Sibson weight on the moving columns
    pool_list = []
    for s in np.flatnonzero(moving):
        a_, b_ = S.indptr[s], S.indptr[s + 1]
        idx, sib = rows_of[a_:b_], S.data[a_:b_]
        w = sib * factors[a_:b_]
        kept = w > 0
        lost[idx] += sib
        lost[idx[kept]] -= w[kept]  # a column's rows are distinct
        f_all[a_:b_][kept] = np.minimum(w[kept] / sib[kept], 1.0)
        # Only sites holding a real share somewhere leave diagrams: a site with a
        # sliver of weight changes little, and each distinct set costs a Sibson pass.
        if (f_all[a_:b_][sib >= EXCLUDE_MIN] == 0).any():
            pool_list.append(int(s))
    lo, hi = EXCLUDE_SHARE
    # At most 1 - EXCLUDE_KEEP: every natural neighbour of the full diagram keeps some
    # weight, so the natural-neighbour region stays the full diagram's.
    a = (1.0 - EXCLUDE_KEEP) * smoothstep((lost - lo) / (hi - lo))
    rows = np.flatnonzero(a > 0)
    if not rows.size or not pool_list:
        return S.data.copy(), np.zeros(S.nnz)
    pool = np.array(pool_list)
    if len(pool) < _BITS:  # one integer per set: the intervals straight from S's entries
        sel = np.concatenate([np.arange(S.indptr[s], S.indptr[s + 1]) for s in pool])
        j_of = np.repeat(np.arange(len(pool)), np.diff(S.indptr)[pool])
        pos_f = f_all[sel] > 0  # a pool site is in a row's diagram while t < f
        place = np.full(n, -1, np.int64)
        place[rows] = np.arange(len(rows))
        er, ej, ef = place[rows_of[sel][pos_f]], j_of[pos_f], f_all[sel][pos_f]
        inside_rows = er >= 0
        er, ej, ef = er[inside_rows], ej[inside_rows], ef[inside_rows]
        by = np.lexsort((ef, er))
        member, t0, t1, present = _intervals(er[by], ej[by], ef[by], len(rows))
        every = (1 << len(pool)) - 1
        keys, subset = np.unique(every & ~present, return_inverse=True)
        bits = np.left_shift(1, np.arange(len(pool), dtype=np.int64))
        left_out = [pool[(k & bits) != 0] for k in keys]
    else:
        Fp = np.zeros((len(rows), len(pool)))
        place = np.full(n, -1, np.int64)
        place[rows] = np.arange(len(rows))
        for j, s in enumerate(pool):
            a_, b_ = S.indptr[s], S.indptr[s + 1]
            at_ = place[rows_of[a_:b_]]
            Fp[at_[at_ >= 0], j] = f_all[a_:b_][at_ >= 0]
        member, t0, t1 = threshold_intervals(Fp)
        # The diagram of threshold t in (t0, t1) leaves out the pool sites with f <= t0.
        gone = Fp[member] <= t0[:, None]
        keys, subset = np.unique(np.packbits(gone, axis=1), axis=0, return_inverse=True)
        left_out = [pool[np.unpackbits(k, count=len(pool)).astype(bool)] for k in keys]
    r = rows[member]
    Sg = sibson_coordinates_without(sites, V[r], left_out, subset.ravel())
    Sg.sort_indices()
    # The natural-neighbour region stays that of the full diagram (a site that only
    # becomes a neighbour once others are removed gains no weight). Each entry's place
    # in S: S's rows (a CSR copy holding the CSC positions) merged with Sg's.
    by_row = sp.csc_matrix((np.arange(S.nnz, dtype=np.float64), rows_of, S.indptr),
                           shape=S.shape).tocsr()
    by_row.sort_indices()
    in_pool = np.zeros(S.shape[1], bool)
    in_pool[pool] = True
    extra, done = _scatter_rows(by_row.indptr.astype(np.int64), by_row.indices.astype(np.int64),
                                by_row.data.astype(np.int64), Sg.indptr.astype(np.int64),
                                Sg.indices.astype(np.int64), Sg.data, r.astype(np.int64),
                                a[r] * (t1 - t0), in_pool)
    scale = np.ones(n)
    scale[rows] = 1.0 - a[rows]
    return scale[rows_of] * S.data + extra, done


@nb.njit(cache=True, error_model="numpy")
def _scatter_rows(indptr, indices, pos, g_indptr, g_cols, g_data, g_vertex, g_weight,
                  in_pool):  # pragma: no cover - compiled
    """``g_weight[i] * Sg[i, c]`` added at the place of entry (vertex ``g_vertex[i]``, c)
    of S, into ``done`` for the pool columns and ``extra`` for the others; entries S does
    not hold are dropped. Row i of Sg (sorted columns) is merged with that vertex's row of
    S (``indptr``/``indices``/``pos``: a CSR copy of S, sorted, holding S's CSC positions).
    Returns ``(extra, done)``, (S.nnz,) each; the sums run in Sg's entry order."""
    extra = np.zeros(pos.shape[0])
    done = np.zeros(pos.shape[0])
    for i in range(g_indptr.shape[0] - 1):
        v = g_vertex[i]
        k = indptr[v]
        end = indptr[v + 1]
        for e in range(g_indptr[i], g_indptr[i + 1]):
            c = g_cols[e]
            while k < end and indices[k] < c:
                k += 1
            if k < end and indices[k] == c:
                d = g_weight[i] * g_data[e]
                if in_pool[c]:
                    done[pos[k]] += d
                else:
                    extra[pos[k]] += d
    return extra, done


@nb.njit(cache=True, error_model="numpy")
def _intervals(er, ej, ef, n_rows):  # pragma: no cover - compiled
    """:func:`threshold_intervals` from the pool entries of each row, and the sites present
    in each interval's diagram.

    ``er, ej, ef``: the row (0..n_rows-1), pool column and factor (> 0) of each entry,
    sorted by row then factor. A row's cuts are 0, its factors strictly between 0 and 1,
    and 1, each once; the diagram of a threshold in (t0, t1) keeps the pool sites with
    ``f > t0``: bit j of ``present`` (the others, ``f = 0`` or absent, are left out).
    """
    cap = 2 * n_rows + er.shape[0]
    member = np.empty(cap, np.int64)
    t0 = np.empty(cap)
    t1 = np.empty(cap)
    present = np.empty(cap, np.int64)
    m = 0
    k = 0
    ne = er.shape[0]
    for row in range(n_rows):
        lo = k
        while k < ne and er[k] == row:
            k += 1
        prev = 0.0
        for i in range(lo, k + 1):
            cut = ef[i] if i < k else 1.0
            if cut >= 1.0:
                cut = 1.0
            if i < k and cut == prev:
                continue
            if cut <= prev:  # only 1 (or past it) left, already closed
                break
            bits = 0
            for e in range(lo, k):
                if ef[e] > prev:
                    bits |= np.int64(1) << ej[e]
            member[m] = row
            t0[m] = prev
            t1[m] = cut
            present[m] = bits
            m += 1
            prev = cut
            if cut >= 1.0:
                break
    return member[:m], t0[:m], t1[:m], present[:m]


def threshold_intervals(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The intervals of a uniform threshold t in [0, 1] between each row's distinct factors.

    Parameters
    ----------
    F
        (r, p) factors in [0, 1].

    Returns
    -------
    row, t0, t1 : numpy.ndarray
        One entry per interval (t0, t1) of row ``row``: the cuts of a row are 0, its
        factors strictly between 0 and 1, and 1, each once, in ascending order.
    """
    r = len(F)
    inner = np.where((F > 0) & (F < 1), F, np.nan)
    cuts = np.sort(np.hstack([np.zeros((r, 1)), inner, np.ones((r, 1))]), axis=1)
    # NaNs sort last; a cut is new where it differs from the one before it.
    new = np.ones(cuts.shape, bool)
    new[:, 1:] = cuts[:, 1:] != cuts[:, :-1]
    new &= ~np.isnan(cuts)
    row, pos = np.nonzero(new)
    vals = cuts[row, pos]
    last = np.ones(len(row), bool)
    last[:-1] = row[1:] != row[:-1]
    return row[~last], vals[~last], vals[1:][~last[:-1]]


# -- 7. weights ------------------------------------------------------------------------


def masked_weights(S: sp.csc_matrix, coords: np.ndarray, done: np.ndarray,
                   factors: np.ndarray, k: int, moving: np.ndarray) -> np.ndarray:
    """Masked Sibson weights ``S[v, s] f_s(v)`` of the feature-point sites.

    Parameters
    ----------
    S
        (n, M) CSC Sibson coordinates (for the pattern).
    coords
        (S.nnz,) coordinates the factors apply to (``S.data``, or ``blended`` from
        :func:`exclude_masked_sites`).
    done
        (S.nnz,) weights already masked (``done``), or zeros.
    factors
        (S.nnz,) border factors (:func:`border_factors`).
    k, moving
        The number of feature-point sites and which of them move; a fixed point only
        anchors and keeps its plain coordinate.

    Returns
    -------
    numpy.ndarray
        (S.nnz,) masked weights, aligned with ``S.data``; free points and cage unmasked.
    """
    col = np.repeat(np.arange(S.shape[1]), np.diff(S.indptr))
    mov = np.zeros(S.shape[1], bool)
    mov[:k] = moving
    m = mov[col]
    out = coords.copy()
    out[m] = coords[m] * factors[m] + done[m]
    return out


def skin_operator(S: sp.csc_matrix, coords: np.ndarray, weights: np.ndarray, sites: Sites,
                  fp_moves: np.ndarray, n_fp: int, model_name: str
                  ) -> tuple[sp.csr_matrix, float]:
    """The skin operator: renormalised weights per feature point, and exact feature rows.

    The weights of each vertex are divided by the sum of the masked weights of all sites
    (moving points masked, fixed points, free points and cage unmasked), at least
    :data:`RENORMALISE_FLOOR`: the share of a site masked out by topology goes to the
    sites that may act there, so a lip between two of its points follows them as a whole,
    and where most of the weight was masked away a small weight still falls smoothly
    instead of becoming a step (0/0). The weight given to fixed sites stays with them.
    A site's weight is shared equally by the feature points on its vertex. The rows of
    the feature-point vertices are then set to their unit rows (the Lagrange property
    rounded), shared equally by the points of one vertex.

    Parameters
    ----------
    S
        (n, M) CSC Sibson coordinates (for the pattern).
    coords
        (S.nnz,) coordinates after the exclusion (for the free points' and cage's share).
    weights
        (S.nnz,) masked weights (:func:`masked_weights`).
    sites
        From :func:`skin_sites`.
    fp_moves
        (K,) bool per feature point: whether a FAP moves it.
    n_fp
        K, the number of feature points (columns of the result).
    model_name
        For the error message.

    Returns
    -------
    W : scipy.sparse.csr_matrix
        (n, K), sorted indices, no stored zeros.
    row_error : float
        Largest deviation of a feature-point row from its unit row before enforcement
        (twins, whose sites are beside their vertices, excepted).

    Raises
    ------
    WorkbenchError
        A feature-point row is more than :data:`ROW_TOLERANCE` from its unit row.
    """
    n, M = S.shape
    k = sites.k
    col = np.repeat(np.arange(M), np.diff(S.indptr))
    rows_of = S.indices
    total = np.bincount(rows_of[col >= k], coords[col >= k], minlength=n)
    fp = (col < k) & (weights > 0)
    total += np.bincount(rows_of[fp], weights[fp], minlength=n)
    denom = np.maximum(total, RENORMALISE_FLOOR)
    r_, c_, d_ = [], [], []
    for s, owners in enumerate(sites.owners):
        a_, b_ = S.indptr[s], S.indptr[s + 1]
        keep = weights[a_:b_] > 0
        r = rows_of[a_:b_][keep]
        w = weights[a_:b_][keep] / denom[r] / len(owners)
        for c in owners:
            if fp_moves[c] and len(r):
                r_.append(r)
                c_.append(np.full(len(r), c))
                d_.append(w)
    data = np.concatenate(d_) if d_ else np.zeros(0)
    ij = (np.concatenate(r_), np.concatenate(c_)) if r_ else (np.zeros(0, int), np.zeros(0, int))
    W = sp.csr_matrix((data, ij), shape=(n, n_fp))
    W.sort_indices()
    # Feature-point rows: the unit row (shared equally by the points on one vertex).
    want = np.zeros((k, n_fp))
    for s, owners in enumerate(sites.owners):
        for c in owners:
            if fp_moves[c]:
                want[s, c] = 1.0 / len(owners)
    got = W[sites.vertex].toarray()
    twin = np.isin(sites.vertex, [v for g in sites.twins for v in g])
    dev = np.abs(got - want)[~twin]
    row_error = float(dev.max()) if dev.size else 0.0
    if row_error > ROW_TOLERANCE:
        raise WorkbenchError(
            f"model {model_name!r}: a feature-point row is {row_error:.3g} away from its unit "
            f"row (Sibson coordinates at a site must be a unit vector)")
    clear = np.ones(n)
    clear[sites.vertex] = 0.0
    W = sp.diags(clear) @ W + sp.csr_matrix(
        (want[want > 0], (sites.vertex[np.nonzero(want)[0]], np.nonzero(want)[1])),
        shape=(n, n_fp))
    W = sp.csr_matrix(W)
    W.eliminate_zeros()
    W.sort_indices()
    return W, row_error
