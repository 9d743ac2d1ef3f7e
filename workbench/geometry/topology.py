"""Topology measures of triangle meshes: edges, boundaries, manifoldness, genus.

Pure functions over the ``(V, F)`` arrays of :mod:`workbench.model` (``V`` an
(n, 3) float array in model units, ``F`` an (m, 3) int triangle array), one
function per measure in the style of libigl, and :func:`measure`, which
gathers them into a :class:`TopologyReport` for the clean-up report and the
CLI.

Definitions used throughout
---------------------------
- An *edge* is an unordered vertex pair ``(i, j)``, ``i < j``, of some face.
  A face with a repeated index (``[a, a, b]``) contributes no self-edge
  ``(a, a)``, only its real edges; such faces are degenerate and the measures
  of a mesh holding them describe the faces as written (clean it first).
- A *boundary* edge has exactly one incident face, a *non-manifold* edge
  more than two.
- The *fans* of a vertex are the groups of its incident faces that are
  joined, around the vertex, through shared edges. A vertex with more than
  one fan (two cones touching at their tips, a bow-tie) is non-manifold.
- *Components* are sets of vertices joined by faces (two triangles sharing a
  single vertex are one component). MeshLab joins faces through edges only,
  so it counts a bow-tie as two components.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _cc

from workbench.errors import ModelError

__all__ = [
    "TopologyReport",
    "boundary_edges",
    "boundary_loops",
    "connected_components",
    "degenerate_faces",
    "duplicate_faces",
    "edge_face_counts",
    "edges",
    "euler_characteristic",
    "face_areas",
    "face_components",
    "flipped_faces_against",
    "genus",
    "is_consistently_oriented",
    "measure",
    "non_manifold_edges",
    "non_manifold_vertices",
    "unreferenced_vertices",
]


# -- internals ---------------------------------------------------------------
def _faces(F: np.ndarray) -> np.ndarray:
    F = np.asarray(F)
    if F.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ModelError(f"faces must be an (m, 3) triangle array, got shape {F.shape}")
    if not np.issubdtype(F.dtype, np.integer):
        raise ModelError(f"face indices must be integers, got {F.dtype}")
    if F.min() < 0:
        k = int(np.flatnonzero((F < 0).any(axis=1))[0])
        raise ModelError(f"face {k} has a negative vertex index {F[k].tolist()}")
    return F.astype(np.int64, copy=False)


def _check_indices(F: np.ndarray, n: int) -> None:
    if F.size and F.max() >= n:
        k = int(np.flatnonzero((F >= n).any(axis=1))[0])
        raise ModelError(f"face {k} refers to vertex {F[k].tolist()} but there are {n} vertices")


def _n_vertices(F: np.ndarray, n_vertices: int | None) -> int:
    if n_vertices is None:
        return int(F.max()) + 1 if F.size else 0
    _check_indices(F, int(n_vertices))
    return int(n_vertices)


def _half_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed face edges without self-edges.

    Returns ``(H, face, corner)``: ``H[h] = (F[f, k], F[f, k+1])`` for the
    face ``f = face[h]`` and its corner ``k = corner[h]`` (the tail).
    """
    m = len(F)
    H = np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2)
    face = np.repeat(np.arange(m), 3)
    corner = np.tile(np.arange(3), m)
    keep = H[:, 0] != H[:, 1]
    return H[keep], face[keep], corner[keep]


def _edge_ids(H: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges of half-edges ``H``: ``(E, inverse, counts)``."""
    if len(H) == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    n = int(H.max()) + 1
    lo, hi = np.minimum(H[:, 0], H[:, 1]), np.maximum(H[:, 0], H[:, 1])
    # one int64 key per edge: a 1-d unique is far faster than unique(axis=0)
    keys, inv, counts = np.unique(lo * n + hi, return_inverse=True, return_counts=True)
    E = np.stack([keys // n, keys % n], axis=1)
    return E, inv.reshape(-1), counts


class _Topo:
    """Shared intermediate results of one face array, computed once on demand."""

    def __init__(self, F: np.ndarray) -> None:
        self.F = F

    @cached_property
    def half(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _half_edges(self.F)

    @cached_property
    def edge_ids(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _edge_ids(self.half[0])

    @cached_property
    def fans_manifold(self) -> np.ndarray:
        return _corner_fans(self, manifold_only=True)

    @cached_property
    def fans_all(self) -> np.ndarray:
        return _corner_fans(self, manifold_only=False)

    @cached_property
    def walk(self) -> tuple[list[np.ndarray], list[bool]]:
        return _boundary_walk(self)

    @cached_property
    def nm_edges(self) -> np.ndarray:
        E, _, counts = self.edge_ids
        return E[counts > 2]

    @cached_property
    def nm_vertices(self) -> np.ndarray:
        F = self.F
        if len(F) == 0:
            return np.zeros(0, np.int64)
        fans = self.fans_all
        keys = np.unique(F.reshape(-1) * (3 * len(F)) + fans)
        n_fans = np.bincount(keys // (3 * len(F)))
        return np.flatnonzero(n_fans > 1).astype(np.int64)

    @cached_property
    def labels(self) -> np.ndarray:
        return connected_components(self.F)


def _corner_fans(t: _Topo, manifold_only: bool) -> np.ndarray:
    """Fan label of every corner ``3 * f + k``.

    Two corners at the same vertex share a fan when their faces are joined
    through a chain of edges around that vertex: through every shared edge,
    or only through edges with exactly two faces when ``manifold_only``.
    Corners of one face at one vertex (repeated indices) share a fan.
    """
    F = t.F
    m = len(F)
    n_corners = 3 * m
    if m == 0:
        return np.zeros(0, np.int64)
    H, face, corner = t.half
    _, inv, counts = t.edge_ids
    if manifold_only:
        sel = counts[inv] == 2
        H, face, corner, inv = H[sel], face[sel], corner[sel], inv[sel]
    tail = 3 * face + corner
    head = 3 * face + (corner + 1) % 3
    # corner at the smaller / larger endpoint of each half-edge's edge
    lo = np.where(H[:, 0] < H[:, 1], tail, head)
    hi = np.where(H[:, 0] < H[:, 1], head, tail)
    # join every half-edge of an edge to the first one of that edge
    ids, first = np.unique(inv, return_index=True)
    first_of_edge = np.zeros(int(ids.max()) + 1 if len(ids) else 0, np.int64)
    first_of_edge[ids] = first
    ref = first_of_edge[inv]
    rows = [lo, hi]
    cols = [lo[ref], hi[ref]]
    for a, b in ((0, 1), (1, 2), (0, 2)):
        same = np.flatnonzero(F[:, a] == F[:, b])
        rows.append(3 * same + a)
        cols.append(3 * same + b)
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    A = sp.coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(n_corners, n_corners))
    _, labels = _cc(A, directed=False)
    return labels.astype(np.int64)


# -- edges -------------------------------------------------------------------
def edges(F: np.ndarray) -> np.ndarray:
    """Unique undirected edges of a triangle mesh.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (k, 2) int64 edges ``(i, j)`` with ``i < j``, sorted lexicographically.
    """
    return _edge_ids(_half_edges(_faces(F))[0])[0]


def edge_face_counts(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges and the number of faces incident on each.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    E : numpy.ndarray
        (k, 2) edges as returned by :func:`edges`.
    counts : numpy.ndarray
        (k,) number of faces that have edge ``E[i]`` (1: boundary, 2: manifold
        interior, more: non-manifold).
    """
    E, _, counts = _edge_ids(_half_edges(_faces(F))[0])
    return E, counts


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """Edges with exactly one incident face, directed as in that face.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (b, 2) int64 directed edges ``(tail, head)`` in the order of the faces;
        for a consistently oriented mesh they run head-to-tail around each hole.
    """
    H, _, _ = _half_edges(_faces(F))
    _, inv, counts = _edge_ids(H)
    return H[counts[inv] == 1] if len(H) else np.zeros((0, 2), np.int64)


def non_manifold_edges(F: np.ndarray) -> np.ndarray:
    """Edges shared by more than two faces.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (k, 2) int64 undirected edges ``(i, j)``, ``i < j``.
    """
    E, counts = edge_face_counts(F)
    return E[counts > 2]


# -- boundary loops ----------------------------------------------------------
def boundary_loops(F: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex loops of the mesh boundary.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    list of numpy.ndarray
        One int64 array of vertex indices per loop; the last vertex connects
        back to the first, so a closed loop's length equals its number of
        boundary edges. Closed loops start at their smallest vertex and run
        along the face orientation (the direction of :func:`boundary_edges`).
        The list is sorted by first vertex.

    Notes
    -----
    Rule at a vertex where several loops meet (a *pinch*: two holes touching
    at a corner, or a hole touching itself), with the vertex's faces split
    into fans joined through manifold edges: a loop that arrives at the vertex
    along a boundary edge of one fan leaves it along the outgoing boundary
    edge of *another* fan, because the hole it runs along lies between two
    fans; at an ordinary boundary vertex (one fan) it leaves through the same
    fan. Loops are thus the rims of the holes as one sees them: where two
    fans meet, the usual pinch, two holes that touch at a corner stay two
    loops with the pinch vertex once in each, while the rim around two
    triangles that meet at a tip (a bow-tie) is one loop through the tip
    twice. (Splitting the pinch vertex per fan, as MeshLab's repair does,
    gives the other pairing.) With three or more fans the cyclic order of the fans cannot be
    known without positions and the next fan in label order is taken.
    Boundary edges left unpaired, which only happens next to non-manifold
    edges or where the orientation flips, are paired in index order; a walk
    that still cannot close (an odd number of boundary edges at a vertex, as
    at a fin of three faces on one edge) is returned as an *open chain* from
    one loose end to the other, its last vertex not joined to its first.
    """
    return _Topo(_faces(F)).walk[0]


def _match_ends(ins: list[tuple[int, int]], outs: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Pair edge ends at one vertex (see :func:`boundary_loops`).

    ``ins`` / ``outs`` are ``(fan, end)`` of the boundary edges arriving at /
    leaving the vertex. Returns the pairs of ends; loose ends are left out.
    """
    fans = sorted({f for f, _ in ins} | {f for f, _ in outs})
    free: dict[int, list[int]] = {f: [] for f in fans}
    for f, e in sorted(outs):
        free[f].append(e)
    pairs: list[tuple[int, int]] = []
    loose: list[int] = []
    for f, e in sorted(ins):
        k = fans.index(f)
        for g in fans[k + 1:] + fans[:k] + [f]:  # another fan first, cyclically
            if free[g]:
                pairs.append((e, free[g].pop(0)))
                break
        else:
            loose.append(e)
    loose = sorted(loose + [e for f in fans for e in free[f]])
    pairs += [(loose[i], loose[i + 1]) for i in range(0, len(loose) - 1, 2)]
    return pairs


def _boundary_walk(t: _Topo) -> tuple[list[np.ndarray], list[bool]]:
    """:func:`boundary_loops` plus, per loop, whether it closes."""
    H, face, corner = t.half
    if len(H) == 0:
        return [], []
    _, inv, counts = t.edge_ids
    on_b = counts[inv] == 1
    B = H[on_b]
    if len(B) == 0:
        return [], []
    fans = t.fans_manifold
    f, k = face[on_b], corner[on_b]
    # edge e has two ends: 2e (its tail, leaving B[e, 0]) and 2e+1 (its head)
    end_vertex = B.reshape(-1)
    end_fan = np.stack([fans[3 * f + k], fans[3 * f + (k + 1) % 3]], axis=1).reshape(-1)
    n_ends = len(end_vertex)
    match = np.full(n_ends, -1, np.int64)

    order = np.argsort(end_vertex, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(end_vertex[order]) != 0])
    sizes = np.diff(np.r_[starts, n_ends])
    # fast path: an ordinary boundary vertex has one arriving and one leaving end
    two = starts[sizes == 2]
    e1, e2 = order[two], order[two + 1]
    simple = (e1 % 2) != (e2 % 2)
    match[e1[simple]] = e2[simple]
    match[e2[simple]] = e1[simple]
    rest = np.r_[starts[sizes != 2], two[~simple]]
    for st in rest.tolist():
        ends = order[st: st + sizes[np.searchsorted(starts, st)]].tolist()
        ins = [(int(end_fan[e]), e) for e in ends if e % 2 == 1]
        outs = [(int(end_fan[e]), e) for e in ends if e % 2 == 0]
        for x, y in _match_ends(ins, outs):
            match[x], match[y] = y, x

    used = np.zeros(len(B), bool)
    result: list[tuple[np.ndarray, bool]] = []

    def walk(x: int) -> None:
        """Walk from end ``x`` (entering its edge there) until the loop closes or ends."""
        verts: list[int] = []
        while True:
            used[x // 2] = True
            y = x ^ 1
            verts.append(int(end_vertex[x]))
            nxt = int(match[y])
            if nxt < 0:  # a loose end: an open chain
                verts.append(int(end_vertex[y]))
                result.append((np.asarray(verts, np.int64), False))
                return
            if used[nxt // 2]:
                loop = np.asarray(verts, np.int64)
                result.append((np.roll(loop, -int(np.argmin(loop))), True))
                return
            x = nxt

    for x in np.flatnonzero(match < 0).tolist():
        if not used[x // 2]:
            walk(x)
    for e in range(len(B)):
        if not used[e]:
            walk(2 * e)  # from the tail: along the face orientation
    result.sort(key=lambda lc: (int(lc[0][0]), len(lc[0])))
    return [lc[0] for lc in result], [lc[1] for lc in result]


# -- vertices and components -------------------------------------------------
def non_manifold_vertices(F: np.ndarray) -> np.ndarray:
    """Vertices whose incident faces form more than one fan.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        Sorted int64 vertex indices.

    Notes
    -----
    Faces are joined around a vertex through any shared edge, non-manifold
    ones included, so the endpoints of a fin (three faces on one edge) are
    not non-manifold vertices unless a separate fan also touches them. MeshLab
    leaves every endpoint of a non-manifold edge out of this count; the two
    definitions agree on meshes without non-manifold edges.
    """
    return _Topo(_faces(F)).nm_vertices


def unreferenced_vertices(F: np.ndarray, n_vertices: int) -> np.ndarray:
    """Vertices that no face uses.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.
    n_vertices
        Number of vertices of the mesh.

    Returns
    -------
    numpy.ndarray
        Sorted int64 vertex indices.
    """
    F = _faces(F)
    n = _n_vertices(F, n_vertices)
    used = np.zeros(n, bool)
    used[F.reshape(-1)] = True
    return np.flatnonzero(~used).astype(np.int64)


def connected_components(F: np.ndarray, n_vertices: int | None = None) -> np.ndarray:
    """Component label of every vertex; vertices are joined by the faces.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.
    n_vertices
        Number of vertices (default: largest index in ``F`` plus one).

    Returns
    -------
    numpy.ndarray
        (n,) int64 labels ``0 .. c-1``, numbered in the order of each
        component's smallest vertex; ``-1`` for unreferenced vertices.
    """
    F = _faces(F)
    n = _n_vertices(F, n_vertices)
    labels = np.full(n, -1, np.int64)
    if len(F) == 0:
        return labels
    r = np.concatenate([F[:, 0], F[:, 1]])
    c = np.concatenate([F[:, 1], F[:, 2]])
    A = sp.coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(n, n))
    _, raw = _cc(A, directed=False)
    used = np.zeros(n, bool)
    used[F.reshape(-1)] = True
    # renumber by first appearance so the labels do not depend on scipy's order
    _, first, inv = np.unique(raw[used], return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    labels[used] = rank[inv.reshape(-1)]
    return labels


def face_components(F: np.ndarray) -> np.ndarray:
    """Component label of every face; faces are joined through shared edges.

    This is MeshLab's notion of a connected component: two triangles that
    share only a vertex are two components here but one for
    :func:`connected_components`.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (m,) int64 labels ``0 .. c-1`` numbered in the order of each
        component's first face.
    """
    F = _faces(F)
    m = len(F)
    if m == 0:
        return np.zeros(0, np.int64)
    H, face, _ = _half_edges(F)
    _, inv, _ = _edge_ids(H)
    ids, first = np.unique(inv, return_index=True)
    first_face = np.zeros(int(ids.max()) + 1 if len(ids) else 0, np.int64)
    first_face[ids] = face[first]
    A = sp.coo_matrix((np.ones(len(face), np.int8), (face, first_face[inv])), shape=(m, m))
    _, raw = _cc(A, directed=False)
    _, first, inv_lab = np.unique(raw, return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inv_lab.reshape(-1)]


def euler_characteristic(F: np.ndarray) -> int:
    """Euler characteristic ``V - E + F`` of the surface the faces span.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    int
        ``V`` counts referenced vertices only (an unreferenced vertex is no
        part of the surface), ``E`` the unique edges, ``F`` the faces.
    """
    F = _faces(F)
    n_v = len(np.unique(F)) if F.size else 0
    return int(n_v - len(edges(F)) + len(F))


def genus(F: np.ndarray) -> np.ndarray:
    """Genus of each connected component, boundaries allowed.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (c,) int64, one entry per label of :func:`connected_components`:
        ``g = (2 - b - chi) / 2`` from ``chi = 2 - 2g - b``, with ``chi`` the
        component's Euler characteristic and ``b`` its number of boundary
        loops. ``-1`` where the genus is undefined: the component has a
        non-manifold edge or vertex, an open boundary chain, or ``2 - b - chi``
        is odd or negative (a non-orientable surface such as a Moebius strip).
    """
    return _genus(_Topo(_faces(F)))


def _genus(t: _Topo) -> np.ndarray:
    F, labels = t.F, t.labels
    nc = int(labels.max()) + 1 if labels.size else 0
    if nc == 0:
        return np.zeros(0, np.int64)
    ref = labels[labels >= 0]
    n_v = np.bincount(ref, minlength=nc)
    E = t.edge_ids[0]
    n_e = np.bincount(labels[E[:, 0]], minlength=nc)
    n_f = np.bincount(labels[F[:, 0]], minlength=nc)
    loops, closed = t.walk
    n_b = np.bincount([labels[lp[0]] for lp in loops], minlength=nc) if loops else 0
    bad = np.zeros(nc, bool)
    bad[[labels[lp[0]] for lp, ok in zip(loops, closed, strict=True) if not ok]] = True
    bad[labels[t.nm_edges[:, 0]]] = True
    bad[labels[t.nm_vertices]] = True
    twice = 2 - n_b - (n_v - n_e + n_f)
    bad |= (twice % 2 != 0) | (twice < 0)
    return np.where(bad, -1, twice // 2).astype(np.int64)


# -- faces -------------------------------------------------------------------
def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area of every triangle.

    Parameters
    ----------
    V
        (n, 3) vertex positions, model units.
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        (m,) float64 areas in model units squared.
    """
    V = np.asarray(V, np.float64)
    F = _faces(F)
    T = V[F]
    return 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)


def degenerate_faces(V: np.ndarray, F: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Faces with a repeated vertex index or no area at the mesh's scale.

    Parameters
    ----------
    V
        (n, 3) vertex positions, model units.
    F
        (m, 3) int triangle indices.
    eps
        Relative area threshold: a face is degenerate when its area is at
        most ``eps * L**2``, ``L`` the bounding-box diagonal of the referenced
        vertices (so the test does not depend on the model units).

    Returns
    -------
    numpy.ndarray
        Sorted int64 face indices.
    """
    F = _faces(F)
    if len(F) == 0:
        return np.zeros(0, np.int64)
    V = np.asarray(V, np.float64)
    used = V[np.unique(F)]
    L = float(np.linalg.norm(used.max(axis=0) - used.min(axis=0)))
    repeated = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])
    flat = face_areas(V, F) <= eps * L * L
    return np.flatnonzero(repeated | flat).astype(np.int64)


def duplicate_faces(F: np.ndarray) -> np.ndarray:
    """Faces on the same three vertices as an earlier face.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    numpy.ndarray
        Sorted int64 indices of the later copies (any rotation or orientation
        of the same vertex set); the first occurrence is not listed.
    """
    F = _faces(F)
    if len(F) == 0:
        return np.zeros(0, np.int64)
    S = np.sort(F, axis=1)
    n = int(S.max()) + 1
    if n < 2**20:  # n**3 fits an int64 key
        _, first = np.unique((S[:, 0] * n + S[:, 1]) * n + S[:, 2], return_index=True)
    else:
        _, first = np.unique(S, axis=0, return_index=True)
    dup = np.ones(len(F), bool)
    dup[first] = False
    return np.flatnonzero(dup).astype(np.int64)


def is_consistently_oriented(F: np.ndarray) -> bool:
    """Whether every manifold edge is traversed in opposite directions by its two faces.

    Parameters
    ----------
    F
        (m, 3) int triangle indices.

    Returns
    -------
    bool
        ``True`` when neighbouring faces agree on orientation across every
        edge with exactly two faces (boundary and non-manifold edges do not
        constrain orientation).
    """
    return _oriented(_Topo(_faces(F)))


def _oriented(t: _Topo) -> bool:
    H = t.half[0]
    if len(H) == 0:
        return True
    _, inv, counts = t.edge_ids
    M = H[counts[inv] == 2]
    # two faces that agree run the edge as (a, b) and (b, a): no directed repeat
    n = int(H.max()) + 1
    return len(np.unique(M[:, 0] * n + M[:, 1])) == len(M)


def flipped_faces_against(V0: np.ndarray, V1: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Triangles whose normal turns over between two positions of the same mesh.

    Parameters
    ----------
    V0, V1
        (n, 3) vertex positions before and after (e.g. a generic face and its
        calibrated version), model units.
    F
        (m, 3) int triangle indices shared by both.

    Returns
    -------
    numpy.ndarray
        Sorted int64 indices of the faces with ``dot(n0, n1) < 0``, ``n0`` and
        ``n1`` the face normals under ``V0`` and ``V1``. A face without area in
        either position has no orientation and is not listed (find those with
        :func:`degenerate_faces`).
    """
    V0 = np.asarray(V0, np.float64)
    V1 = np.asarray(V1, np.float64)
    if V0.shape != V1.shape or V0.ndim != 2 or V0.shape[1] != 3:
        raise ModelError(f"vertex arrays must both be (n, 3), got {V0.shape} and {V1.shape}")
    F = _faces(F)
    _check_indices(F, len(V0))
    if len(F) == 0:
        return np.zeros(0, np.int64)

    def normals(V):
        T = V[F]
        return np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])

    d = np.einsum("ij,ij->i", normals(V0), normals(V1))
    return np.flatnonzero(d < 0).astype(np.int64)


# -- summary -----------------------------------------------------------------
@dataclass(frozen=True)
class TopologyReport:
    """Counts that describe a mesh's topology (see :func:`measure`).

    Attributes
    ----------
    n_vertices, n_faces, n_edges
        Sizes of the mesh (all vertices, referenced or not).
    n_boundary_edges
        Edges with one face.
    n_boundary_loops, boundary_loop_lengths
        Loops of :func:`boundary_loops` and their numbers of edges, longest
        first (on a face mask: the outer border, then mouth and eyes).
    n_open_boundary_chains
        Loops that do not close (only next to non-manifold edges).
    n_non_manifold_edges, n_non_manifold_vertices
        See :func:`non_manifold_edges` and :func:`non_manifold_vertices`.
    n_components, genus
        Number of vertex-connected components and the genus of each
        (:func:`genus`, ``-1`` where undefined).
    n_degenerate_faces, n_duplicate_faces, n_unreferenced_vertices
        See the functions of the same names.
    oriented
        :func:`is_consistently_oriented`.
    """

    n_vertices: int
    n_faces: int
    n_edges: int
    n_boundary_edges: int
    n_boundary_loops: int
    boundary_loop_lengths: tuple[int, ...]
    n_open_boundary_chains: int
    n_non_manifold_edges: int
    n_non_manifold_vertices: int
    n_components: int
    genus: tuple[int, ...]
    n_degenerate_faces: int
    n_duplicate_faces: int
    n_unreferenced_vertices: int
    oriented: bool

    @property
    def is_manifold(self) -> bool:
        """No non-manifold edge or vertex."""
        return self.n_non_manifold_edges == 0 and self.n_non_manifold_vertices == 0

    @property
    def is_closed(self) -> bool:
        """No boundary edge."""
        return self.n_boundary_edges == 0

    @property
    def total_genus(self) -> int:
        """Sum of the components' genera, or -1 when any is undefined."""
        return -1 if any(g < 0 for g in self.genus) else int(sum(self.genus))

    def as_dict(self) -> dict:
        """Plain JSON-serialisable dict (tuples become lists)."""
        d = asdict(self)
        d["boundary_loop_lengths"] = list(self.boundary_loop_lengths)
        d["genus"] = list(self.genus)
        return d


def measure(V: np.ndarray, F: np.ndarray, eps: float = 1e-12) -> TopologyReport:
    """Measure a mesh's topology.

    Parameters
    ----------
    V
        (n, 3) vertex positions, model units.
    F
        (m, 3) int triangle indices into ``V``.
    eps
        Relative area threshold of :func:`degenerate_faces`.

    Returns
    -------
    TopologyReport
    """
    V = np.asarray(V, np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ModelError(f"vertices must be an (n, 3) array, got shape {V.shape}")
    F = _faces(F)
    _check_indices(F, len(V))
    t = _Topo(F)
    E, _, counts = t.edge_ids
    loops, closed = t.walk
    lengths = sorted((len(lp) - (0 if ok else 1) for lp, ok in zip(loops, closed, strict=True)),
                     reverse=True)
    g = _genus(t)
    return TopologyReport(
        n_vertices=len(V),
        n_faces=len(F),
        n_edges=len(E),
        n_boundary_edges=int((counts == 1).sum()),
        n_boundary_loops=len(loops),
        boundary_loop_lengths=tuple(int(x) for x in lengths),
        n_open_boundary_chains=int(sum(not ok for ok in closed)),
        n_non_manifold_edges=int((counts > 2).sum()),
        n_non_manifold_vertices=len(t.nm_vertices),
        n_components=len(g),
        genus=tuple(int(x) for x in g),
        n_degenerate_faces=len(degenerate_faces(V, F, eps)),
        n_duplicate_faces=len(duplicate_faces(F)),
        n_unreferenced_vertices=len(unreferenced_vertices(F, len(V))),
        oriented=_oriented(t),
    )
