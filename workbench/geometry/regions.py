"""Regions of a mesh around a vertex: edge depth, natural neighbours, geodesic distance.

A feature point moves only the vertices of its *influence region*. Two
model-independent ingredients define it:

- the **edge-depth region** (Noh et al.): the vertices reached from the feature
  point's vertex by a breadth-first walk over mesh edges within a given number of
  hops. It follows the mesh's *topology*, not Euclidean distance: across the
  slit of a mouth or an eye the walk has to go round the corner, so the upper
  lip is far from the lower lip although the two touch;
- the **natural-neighbour region** from the Delaunay structure of the sites
  (feature points plus an enclosing cage): the vertices whose Sibson coordinate
  of the feature point is positive (:mod:`workbench.geometry.sibson`).

The influence region is their intersection (:func:`influence_region`); the rig
(:mod:`workbench.animation.rig`) adds its border rule and weights on top.

Pure functions over ``(V, F)`` arrays (``V`` (n, 3) float64 in model units, ``F``
(m, 3) int triangles) and scipy sparse matrices; hop counts come from
``scipy.sparse.csgraph.dijkstra(unweighted=True)``, geodesic distances from
libigl. Hop counts are returned as float64 (exact small integers) with
``numpy.inf`` for vertices farther than the depth limit or unreachable.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numba as nb
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from workbench.errors import ModelError, WorkbenchError

__all__ = [
    "edge_depth",
    "edge_depth_region",
    "edge_distance",
    "edge_depth_to_nearest",
    "geodesic_distance",
    "influence_region",
    "length_adjacency",
    "local_edge_length",
    "mean_edge_length",
    "mesh_edges",
    "natural_neighbour_region",
    "vertex_adjacency",
    "vertex_edge_length",
]


def _faces(F: np.ndarray, n: int) -> np.ndarray:
    F = np.asarray(F)
    if F.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ModelError(f"faces must be an (m, 3) integer triangle array, got {F.dtype} {F.shape}")
    F = F.astype(np.int64, copy=False)
    if F.min() < 0 or F.max() >= n:
        k = int(np.flatnonzero((F < 0).any(axis=1) | (F >= n).any(axis=1))[0])
        raise ModelError(f"face {k} refers to vertex {F[k].tolist()} but there are {n} vertices")
    return F


def _edges(F: np.ndarray) -> np.ndarray:
    """(e, 2) unique undirected edges ``i < j`` (self-edges of degenerate faces dropped),
    in lexicographic order."""
    if not len(F):
        return np.zeros((0, 2), dtype=np.int64)
    return _unique_edges(np.ascontiguousarray(F, dtype=np.int64), int(F.max()) + 1)


@nb.njit(cache=True, error_model="numpy")
def _unique_edges(F, n):  # pragma: no cover - compiled
    """The edges of the triangles ``F`` bucketed by their lower vertex (a counting sort),
    each bucket sorted and deduplicated: lexicographic order in time linear in the faces."""
    count = np.zeros(n + 1, np.int64)
    for f in range(F.shape[0]):
        for k in range(3):
            a, b = F[f, k], F[f, (k + 1) % 3]
            if a != b:
                count[min(a, b) + 1] += 1
    for i in range(n):
        count[i + 1] += count[i]
    fill = count[:-1].copy()
    hi = np.empty(count[n], np.int64)
    for f in range(F.shape[0]):
        for k in range(3):
            a, b = F[f, k], F[f, (k + 1) % 3]
            if a != b:
                lo = min(a, b)
                hi[fill[lo]] = max(a, b)
                fill[lo] += 1
    out = np.empty((count[n], 2), np.int64)
    m = 0
    for a in range(n):
        s, e = count[a], count[a + 1]
        for i in range(s + 1, e):  # insertion sort: a handful of edges per vertex
            x = hi[i]
            j = i - 1
            while j >= s and hi[j] > x:
                hi[j + 1] = hi[j]
                j -= 1
            hi[j + 1] = x
        for i in range(s, e):
            if i == s or hi[i] != hi[i - 1]:
                out[m, 0] = a
                out[m, 1] = hi[i]
                m += 1
    return out[:m]


def mesh_edges(F: np.ndarray, n: int) -> np.ndarray:
    """The unique undirected edges of a triangle mesh.

    Parameters
    ----------
    F
        (m, 3) int triangles.
    n
        Number of vertices.

    Returns
    -------
    numpy.ndarray
        (e, 2) int64 vertex pairs ``i < j`` in lexicographic order, for the ``edges=``
        argument of :func:`vertex_adjacency`, :func:`length_adjacency` and
        :func:`vertex_edge_length` (one pass over the faces for all three).

    Raises
    ------
    ModelError
        Malformed faces or an index outside ``0..n-1``.
    """
    return _edges(_faces(F, n))


def vertex_adjacency(F: np.ndarray, n: int, *, edges: np.ndarray | None = None
                     ) -> sp.csr_matrix:
    """Vertex adjacency matrix of a triangle mesh.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.
    n
        Number of vertices (isolated vertices get empty rows).
    edges
        The mesh's :func:`mesh_edges`, when already at hand (``F`` is then not read).

    Returns
    -------
    scipy.sparse.csr_matrix
        (n, n) float64, symmetric, 1.0 where two vertices share an edge, no
        diagonal, sorted indices.

    Raises
    ------
    ModelError
        Malformed faces or an index outside ``0..n-1``.
    """
    e = mesh_edges(F, n) if edges is None else edges
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    A = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    A.sort_indices()
    return A


def _adjacency(F: np.ndarray | None, n: int, adjacency: sp.spmatrix | None) -> sp.csr_matrix:
    if adjacency is not None:
        A = sp.csr_matrix(adjacency)
        if A.shape != (n, n):
            raise WorkbenchError(f"adjacency must be ({n}, {n}), got {A.shape}")
        return A
    if F is None:
        raise WorkbenchError("give faces F or a precomputed adjacency")
    return vertex_adjacency(F, n)


def _seeds(seeds: int | Sequence[int] | np.ndarray, n: int) -> np.ndarray:
    s = np.atleast_1d(np.asarray(seeds))
    if s.ndim != 1 or (s.size and not np.issubdtype(s.dtype, np.integer)):
        raise WorkbenchError(f"seeds must be vertex indices, got {seeds!r}")
    s = s.astype(np.int64)
    if s.size and (s.min() < 0 or s.max() >= n):
        bad = int(s[(s < 0) | (s >= n)][0])
        raise WorkbenchError(f"seed vertex {bad} is outside 0..{n - 1}")
    return s


def edge_depth(
    F: np.ndarray | None,
    n: int,
    seeds: int | Sequence[int] | np.ndarray,
    max_depth: float = np.inf,
    *,
    adjacency: sp.spmatrix | None = None,
) -> np.ndarray:
    """Edge depth (hop count) from each seed vertex to every vertex.

    Parameters
    ----------
    F
        (m, 3) int triangles (ignored when ``adjacency`` is given; may be ``None``).
    n
        Number of vertices.
    seeds
        One vertex index or a sequence of them.
    max_depth
        Hops beyond which the walk stops (``numpy.inf``: no limit).
    adjacency
        Precomputed :func:`vertex_adjacency` to reuse across calls.

    Returns
    -------
    numpy.ndarray
        (len(seeds), n) float64 hop counts (0 at the seed); ``numpy.inf`` for
        vertices farther than ``max_depth`` or not connected to the seed. For a
        single int seed the shape is still (1, n).
    """
    A = _adjacency(F, n, adjacency)
    s = _seeds(seeds, n)
    if s.size == 0:
        return np.zeros((0, n))
    D = dijkstra(A, directed=False, unweighted=True, indices=s, limit=float(max_depth))
    return np.atleast_2d(D)


def edge_depth_to_nearest(
    F: np.ndarray | None,
    n: int,
    seeds: Sequence[int] | np.ndarray,
    max_depth: float = np.inf,
    *,
    adjacency: sp.spmatrix | None = None,
) -> np.ndarray:
    """Hop count from every vertex to the nearest of several seeds.

    Parameters
    ----------
    F, n, max_depth, adjacency
        As for :func:`edge_depth`.
    seeds
        Vertex indices (at least one).

    Returns
    -------
    numpy.ndarray
        (n,) float64: ``min`` over the seeds of :func:`edge_depth`, ``numpy.inf``
        where no seed is within ``max_depth``.
    """
    A = _adjacency(F, n, adjacency)
    s = _seeds(seeds, n)
    if s.size == 0:
        raise WorkbenchError("edge_depth_to_nearest needs at least one seed")
    return dijkstra(A, directed=False, unweighted=True, indices=s, limit=float(max_depth),
                    min_only=True)


def length_adjacency(V: np.ndarray, F: np.ndarray, *, edges: np.ndarray | None = None
                     ) -> sp.csr_matrix:
    """Vertex adjacency weighted by edge length (model units).

    ``edges``: the mesh's :func:`mesh_edges`, when already at hand.

    Returns
    -------
    scipy.sparse.csr_matrix
        (n, n) float64, symmetric, the length of each edge, no diagonal.
    """
    V = np.asarray(V, dtype=np.float64)
    e = mesh_edges(F, len(V)) if edges is None else edges
    length = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    # Coincident vertices joined by an edge would be a zero weight, which csgraph
    # reads as "no edge": keep them joined at a negligible length.
    length = np.maximum(length, 1e-12 * max(float(length.max(initial=0.0)), 1.0))
    n = len(V)
    A = sp.csr_matrix((np.concatenate([length, length]),
                       (np.concatenate([e[:, 0], e[:, 1]]), np.concatenate([e[:, 1], e[:, 0]]))),
                      shape=(n, n))
    A.sort_indices()
    return A


def edge_distance(
    V: np.ndarray,
    F: np.ndarray | None,
    seeds: int | Sequence[int] | np.ndarray,
    max_distance: float = np.inf,
    *,
    adjacency: sp.spmatrix | None = None,
    workers: int = 1,
) -> np.ndarray:
    """Shortest path length along mesh edges from each seed (model units).

    The weighted counterpart of :func:`edge_depth`: the same walk over the
    mesh's topology, but each edge counts its length instead of one hop, so the
    result does not depend on how finely or how evenly the mesh is sampled (it
    over-estimates the geodesic distance by the zig-zag of the edge paths, a
    few percent to ~15 % depending on the triangulation, not on its resolution).

    Parameters
    ----------
    V
        (n, 3) vertices, model units.
    F
        (m, 3) triangles (ignored when ``adjacency`` is given).
    seeds
        Vertex index or indices.
    max_distance
        Model units beyond which the search stops.
    adjacency
        Precomputed :func:`length_adjacency`.
    workers
        Threads to share the seeds among (compiled, one search per seed), at most the
        caller's numba setting; give no more than the free cores.

    Returns
    -------
    numpy.ndarray
        (len(seeds), n) float64 path lengths, ``numpy.inf`` beyond
        ``max_distance`` or where unreachable.
    """
    n = len(V)
    A = _adjacency(None, n, adjacency) if adjacency is not None else length_adjacency(V, F)
    s = _seeds(seeds, n)
    if s.size == 0:
        return np.zeros((0, n))
    A = sp.csr_matrix(A, dtype=np.float64, copy=True)
    A.eliminate_zeros()  # as csgraph reads them: no edge
    if (A.data < 0).any() or not np.isfinite(A.data).all():
        raise WorkbenchError("edge lengths must be non-negative and finite")
    B = A.T.tocsr()
    if (A != B).nnz:  # undirected: an edge either way, the shorter where both are given
        both = A.minimum(B)
        A = A.maximum(B) - A.maximum(B).multiply(both > 0) + both
    A.sort_indices()
    out = np.full((len(s), n), np.inf)
    before = numba.get_num_threads()  # never more than the caller's (1 in a sweep worker)
    numba.set_num_threads(max(1, min(int(workers), before)))
    graph = (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data.astype(np.float64))
    shortest = float(A.data.min(initial=np.inf))
    longest = float(A.data.max(initial=0.0))
    try:
        if 0.0 < shortest and longest / shortest < BUCKET_SPREAD:
            _dial_rows(*graph, s, float(max_distance), 0.5 * shortest, out)
        else:
            _dijkstra_rows(*graph, s, float(max_distance), out)
    finally:
        numba.set_num_threads(before)
    return out


#: Longest over shortest edge up to which :func:`edge_distance` uses a bucket queue (a
#: ring of ``2 * spread + 2`` buckets) rather than a binary heap.
BUCKET_SPREAD = 1000.0


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _dial_rows(indptr, indices, weights, seeds, limit, width, out):  # pragma: no cover
    """Dijkstra from each seed with a bucket queue (Dial): bucket ``floor(d / width)``,
    ``width`` half the shortest edge, so a relaxation lands at least one bucket (two, less
    rounding) beyond the vertex it comes from, and a vertex is final when its bucket comes
    up: every neighbour that could lower it lies in an earlier bucket. So, as for the heap
    (:func:`_dijkstra_rows`), each vertex ends with the smallest ``dist[u] + w(u, v)`` over
    the neighbours settled before it, the same value to the bit. Entries are pushed again
    when a distance drops and skipped when stale; the buckets form a ring of
    ``longest / width + 2`` lists (the live entries span at most one edge).
    """
    n = indptr.shape[0] - 1
    longest = 0.0
    for k in range(weights.shape[0]):
        longest = max(longest, weights[k])
    ring = int(longest / width) + 3
    for si in nb.prange(seeds.shape[0]):
        dist = out[si]
        done = np.zeros(n, np.bool_)
        head = np.full(ring, -1, np.int64)
        cap = indices.shape[0] + 1
        nxt = np.empty(cap, np.int64)
        who = np.empty(cap, np.int64)
        used = 0
        src = seeds[si]
        dist[src] = 0.0
        who[0] = src
        nxt[0] = -1
        head[0] = 0
        used = 1
        live = 1
        b = 0
        while live > 0:
            slot = b % ring
            e = head[slot]
            if e < 0:
                b += 1
                continue
            head[slot] = nxt[e]
            live -= 1
            u = who[e]
            if done[u] or int(dist[u] / width) != b:
                continue  # stale: settled already, or moved to an earlier bucket
            done[u] = True
            du = dist[u]
            for k in range(indptr[u], indptr[u + 1]):
                v = indices[k]
                if done[v]:
                    continue
                nd = du + weights[k]
                if nd > limit or nd >= dist[v]:
                    continue
                dist[v] = nd
                if used >= cap:  # more pushes than edges cannot happen; keep it safe
                    cap2 = 2 * cap
                    nxt2 = np.empty(cap2, np.int64)
                    who2 = np.empty(cap2, np.int64)
                    nxt2[:cap] = nxt
                    who2[:cap] = who
                    nxt, who, cap = nxt2, who2, cap2
                bv = int(nd / width) % ring
                who[used] = v
                nxt[used] = head[bv]
                head[bv] = used
                used += 1
                live += 1


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _dijkstra_rows(indptr, indices, weights, seeds, limit, out):  # pragma: no cover - compiled
    """Dijkstra from each seed (one parallel work item each) into its row of ``out``
    (prefilled with inf), keeping paths up to ``limit`` as scipy's ``dijkstra(limit=)``
    does (a tentative distance above it is never stored).

    Every vertex ends with the smallest ``dist[u] + w(u, v)`` over the neighbours settled
    before it, whatever the order among equal keys, so the values equal scipy's bit for
    bit. Indexed binary heap (decrease-key), ``pos[v]`` its slot, -2 once settled.
    """
    n = indptr.shape[0] - 1
    for si in nb.prange(seeds.shape[0]):
        dist = out[si]
        heap = np.empty(n, np.int64)
        key = np.empty(n)  # the keys beside the heap: no indirect load per comparison
        pos = np.full(n, -1, np.int64)
        size = 1
        heap[0] = seeds[si]
        key[0] = 0.0
        pos[seeds[si]] = 0
        dist[seeds[si]] = 0.0
        while size > 0:
            u = heap[0]
            du = key[0]
            pos[u] = -2
            size -= 1
            if size > 0:  # last leaf to the root, sifted down
                x = heap[size]
                kx = key[size]
                i = 0
                while True:
                    c = 2 * i + 1
                    if c >= size:
                        break
                    if c + 1 < size and key[c + 1] < key[c]:
                        c += 1
                    if key[c] < kx:
                        heap[i] = heap[c]
                        key[i] = key[c]
                        pos[heap[i]] = i
                        i = c
                    else:
                        break
                heap[i] = x
                key[i] = kx
                pos[x] = i
            for k in range(indptr[u], indptr[u + 1]):
                v = indices[k]
                if pos[v] == -2:
                    continue
                nd = du + weights[k]
                if nd > limit or nd >= dist[v]:
                    continue
                dist[v] = nd
                i = pos[v]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:  # sift up
                    p = (i - 1) // 2
                    if key[p] > nd:
                        heap[i] = heap[p]
                        key[i] = key[p]
                        pos[heap[i]] = i
                        i = p
                    else:
                        break
                heap[i] = v
                key[i] = nd
                pos[v] = i


def edge_depth_region(
    F: np.ndarray | None,
    n: int,
    seed: int,
    max_depth: float,
    *,
    adjacency: sp.spmatrix | None = None,
) -> np.ndarray:
    """The vertices within ``max_depth`` hops of ``seed`` (Noh et al.'s edge-depth region).

    Returns
    -------
    numpy.ndarray
        (n,) bool mask, the seed included.
    """
    return np.isfinite(edge_depth(F, n, int(seed), max_depth, adjacency=adjacency)[0])


def natural_neighbour_region(W: sp.spmatrix, j: int) -> np.ndarray:
    """The queries that have site ``j`` as a natural neighbour.

    Parameters
    ----------
    W
        (N, M) Sibson coordinates of N queries (mesh vertices) with respect to M
        sites, e.g. :func:`workbench.geometry.sibson.sibson_coordinates`.
    j
        Site (column) index.

    Returns
    -------
    numpy.ndarray
        (N,) bool mask: ``W[:, j] > 0``.
    """
    W = sp.csc_matrix(W)
    if not 0 <= j < W.shape[1]:
        raise WorkbenchError(f"site {j} is outside 0..{W.shape[1] - 1}")
    col = W[:, j]
    out = np.zeros(W.shape[0], dtype=bool)
    out[col.indices[col.data > 0]] = True
    return out


def influence_region(
    F: np.ndarray | None,
    n: int,
    seed: int,
    max_depth: float,
    W: sp.spmatrix,
    j: int,
    *,
    adjacency: sp.spmatrix | None = None,
) -> np.ndarray:
    """Edge-depth region of a vertex intersected with the natural-neighbour region of a site.

    Parameters
    ----------
    F, n, adjacency
        The mesh (as for :func:`edge_depth`).
    seed
        Vertex the feature point is bound to.
    max_depth
        Edge depth in hops.
    W, j
        Sibson coordinates of the mesh vertices (n rows) and the feature point's
        site column.

    Returns
    -------
    numpy.ndarray
        (n,) bool mask.
    """
    if W.shape[0] != n:
        raise WorkbenchError(f"W has {W.shape[0]} rows but the mesh has {n} vertices")
    return edge_depth_region(F, n, seed, max_depth, adjacency=adjacency) & natural_neighbour_region(
        W, j
    )


def vertex_edge_length(V: np.ndarray, F: np.ndarray, *, edges: np.ndarray | None = None
                       ) -> np.ndarray:
    """Mean length of the edges incident to each vertex, model units.

    ``edges``: the mesh's :func:`mesh_edges`, when already at hand.

    Returns
    -------
    numpy.ndarray
        (n,) float64; 0 for isolated vertices.
    """
    V = np.asarray(V, dtype=np.float64)
    e = mesh_edges(F, len(V)) if edges is None else edges
    length = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    total = np.bincount(e.ravel(), np.repeat(length, 2), minlength=len(V))
    count = np.bincount(e.ravel(), minlength=len(V))
    return np.divide(total, count, out=np.zeros(len(V)), where=count > 0)


def local_edge_length(
    V: np.ndarray, F: np.ndarray, vertices: Sequence[int] | np.ndarray, radius: float
) -> np.ndarray:
    """Mean edge length around vertices: of the vertices within ``radius`` of each.

    The scale that turns a distance into hops where the meshing is finer or
    coarser (``hops = max(1, round(distance / local_edge_length))``, the rule of
    the ``metric="hops"`` rig). Isolated vertices are left out; where none is
    near, the mean over the whole mesh is used.

    Parameters
    ----------
    V, F
        (n, 3) vertices (model units) and (m, 3) triangles.
    vertices
        (k,) indices of the centres.
    radius
        Radius of the neighbourhood, model units (Euclidean, inclusive).

    Returns
    -------
    numpy.ndarray
        (k,) float64, model units.
    """
    from scipy.spatial import cKDTree

    V = np.asarray(V, dtype=np.float64)
    edge = vertex_edge_length(V, F)
    fallback = float(edge[edge > 0].mean())
    tree = cKDTree(V)
    out = np.empty(len(vertices))
    for k, v in enumerate(np.asarray(vertices, dtype=np.int64)):
        e = edge[tree.query_ball_point(V[v], radius)]
        out[k] = float(e[e > 0].mean()) if (e > 0).any() else fallback
    return out


def mean_edge_length(V: np.ndarray, F: np.ndarray) -> float:
    """Mean length of the unique edges of a mesh, model units."""
    V = np.asarray(V, dtype=np.float64)
    e = _edges(_faces(F, len(V)))
    if len(e) == 0:
        raise ModelError("the mesh has no edges")
    return float(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1).mean())


def geodesic_distance(
    V: np.ndarray, F: np.ndarray, source: int | Sequence[int], method: str = "heat"
) -> np.ndarray:
    """Geodesic distance over the surface from source vertices (libigl).

    Parameters
    ----------
    V
        (n, 3) vertices, model units.
    F
        (m, 3) triangles.
    source
        Vertex index or indices; the distance is to the nearest of them.
    method
        ``"heat"``: the heat method (Crane et al. 2013; ``igl.heat_geodesics_*``),
        fast, approximate (about 1% on a smooth well-meshed surface, worse near
        the source); ``"exact"``: the exact polyhedral distance (MMP,
        ``igl.exact_geodesic``), about a second per source on 10k vertices.

    Returns
    -------
    numpy.ndarray
        (n,) float64 distances in model units (0 at the sources).
    """
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = _faces(F, len(V))
    # libigl's solvers break on zero-area triangles (all-NaN heat, runaway exact):
    # they carry no surface, so dropping them changes no distance.
    area2 = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    F = np.ascontiguousarray(F[area2 > 1e-12 * max(float(np.ptp(V, axis=0).max()), 1e-300) ** 2])
    s = _seeds(source, len(V))
    if s.size == 0:
        raise WorkbenchError("geodesic_distance needs at least one source vertex")
    import igl

    if method == "heat":
        data = igl.HeatGeodesicsData()
        igl.heat_geodesics_precompute(V, F, data)
        d = np.asarray(igl.heat_geodesics_solve(data, s), dtype=np.float64)
        # The heat method fixes the distance up to a constant; the solve shifts it
        # so that the sources are at 0, rounding may leave tiny negatives.
        return np.maximum(d, 0.0)
    if method == "exact":
        targets = np.arange(len(V), dtype=np.int64)
        return np.asarray(igl.exact_geodesic(V, F, VS=s, VT=targets), dtype=np.float64)
    raise WorkbenchError(f"unknown geodesic method {method!r} (heat or exact)")
