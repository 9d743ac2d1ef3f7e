"""Exact 3D Sibson (natural-neighbour) coordinates.

The Sibson coordinate of site ``p_i`` at a point ``x`` is the share of the Voronoi
cell that ``x`` would own, were it inserted, taken from the old cell of ``p_i``::

    lambda_i(x) = vol(V_i ∩ V_x^new) / vol(V_x^new)

They are non-negative, sum to one, reproduce linear functions
(``sum_i lambda_i p_i = x``), equal the Kronecker delta on the sites and are
non-zero only for the natural neighbours of ``x``. Dirichlet free-form deformation
(Moccozet & Magnenat-Thalmann 1997) moves every mesh vertex by the
Sibson-weighted displacement of the control points, so the rig evaluates them once
per vertex: :func:`sibson_coordinates` returns them as a sparse matrix.

How it is computed (details, proofs and measured accuracy in ``docs/sibson.md``):
the Delaunay tetrahedralisation of the sites (Qhull through
:class:`scipy.spatial.Delaunay`) is decomposed into *circumcentric dual volumes*:
for a tetrahedron ``T`` and one of its vertices ``i``, ``tau_i(T)`` is the signed
volume of the part of the Voronoi cell of ``i`` that lies between ``p_i`` and the
circumcentre of ``T``. Summed over the tetrahedra around ``i`` they give the
Voronoi cell of ``i``. Inserting ``x`` replaces the Bowyer-Watson conflict region
(the tetrahedra whose circumsphere holds ``x``) by the star of ``x``, so the volume
site ``i`` loses is the sum of ``tau_i`` over the old conflict tetrahedra minus the
sum over the new ones; only the new ones depend on ``x``.

All lengths are in the units of the sites (model units); the coordinates are
dimensionless.
"""

from __future__ import annotations

import os
import weakref
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, Delaunay, HalfspaceIntersection, QhullError, cKDTree

from workbench.errors import WorkbenchError
from workbench.geometry import _sibson_kernel as _k

#: A tetrahedron (old or new) whose volume relative to its size is below this is
#: treated as flat: it only arises from co-spherical / co-circular ties, where any
#: centre on the tie's axis gives the same Voronoi diagram, so its dual volumes are 0.
FLAT_TOLERANCE = 1e-8
#: A query whose power with respect to a circumsphere is above -TIE_TOLERANCE R^2
#: is outside it. Exact co-spherical ties then go the same way for all tetrahedra
#: on that sphere (their R^2 agree to rounding), which keeps the cavity star-shaped.
TIE_TOLERANCE = 1e-12
#: A query closer than this (times the sites' bounding-box diagonal) to a site gets
#: that site's unit row (Lagrange property); the coordinates of the other sites are
#: O(distance / spacing) there, so snapping changes nothing measurable.
SNAP_TOLERANCE = 1e-12
#: Two sites closer than this (times the bounding-box diagonal) are duplicates.
DUPLICATE_TOLERANCE = 1e-9
#: Computed coordinates in [-NEGATIVE_TOLERANCE, 0) are rounding noise and set to 0;
#: anything more negative is reported as a numerical failure.
NEGATIVE_TOLERANCE = 1e-9

_CHUNK = 256  # queries per parallel work item
_ROOM = 40  # average output slots per row of a chunk before the overflow pass
_WALK_STEPS: int | None = None  # walk length before falling back to Qhull (None: 2T + 16)


def _as_points(a: np.ndarray, what: str) -> np.ndarray:
    try:
        p = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise WorkbenchError(f"{what}: expected an (n, 3) array of numbers ({exc})") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise WorkbenchError(f"{what}: expected an (n, 3) array, got shape {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise WorkbenchError(f"{what}: {int(bad.sum())} rows are not finite (first: row {i})")
    return p


def triangulate(sites: np.ndarray) -> Delaunay:
    """Delaunay tetrahedralisation of the sites, checked for use as Sibson sites.

    Parameters
    ----------
    sites
        (M, 3) float64 site positions in model units, M >= 4, not all coplanar.

    Returns
    -------
    scipy.spatial.Delaunay
        Triangulation with Qhull's default options (``Qbb Qc Qz Q12 Qt``): exact
        co-spherical ties are triangulated, possibly with flat tetrahedra, which
        :func:`sibson_coordinates` handles. Pass it back as ``tri=`` to reuse it.

    Raises
    ------
    WorkbenchError
        Fewer than 4 sites, non-finite values, all sites coplanar, or two sites
        closer than ``DUPLICATE_TOLERANCE`` times the bounding-box diagonal
        (the error names both indices).
    """
    p = _as_points(sites, "sites")
    if len(p) < 4:
        raise WorkbenchError(f"sites: need at least 4 points in 3D, got {len(p)}")
    _check_distinct(p)
    return _qhull(p)


def _qhull(p: np.ndarray) -> Delaunay:
    """Qhull's triangulation of distinct points, refused when Qhull merges or fails."""
    try:
        tri = Delaunay(p)
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "Qhull error"
        raise WorkbenchError(f"sites: no 3D Delaunay triangulation (coplanar?): {first}") from None
    if len(tri.coplanar):
        i, _, j = (int(v) for v in tri.coplanar[0])
        raise WorkbenchError(
            f"sites: site {i} was merged into site {j} by Qhull (nearly coincident); "
            f"{len(tri.coplanar)} sites dropped"
        )
    return tri


@dataclass(frozen=True)
class _Tables:
    """Per-triangulation arrays of the kernel, in the normalised frame."""

    centre: np.ndarray
    scale: float  # normalised = (model - centre) * scale
    pts: np.ndarray  # (M, 3)
    verts: np.ndarray  # (T, 4) int64
    neigh: np.ndarray  # (T, 4) int64, -1 on the hull
    geo: np.ndarray  # (T,) int64 row of each tetrahedron in the geometric arrays below
    cc: np.ndarray  # (T, 3) circumcentres
    r2: np.ndarray  # (T,) squared circumradii, times (1 - TIE_TOLERANCE)
    flat: np.ndarray  # (T,) bool
    fsgn: np.ndarray  # (T, 4) expected sign of orient(x, face j), 0 = unknown (per copy)
    tau: np.ndarray  # (T, 4) circumcentric dual volume of each vertex
    fc: np.ndarray  # (T, 4, 3) circumcentre of the face opposite vertex j
    fn: np.ndarray  # (T, 4, 3) unit normal (P1 - P0) x (P2 - P0) of that face
    fa: np.ndarray  # (T, 4, 3) dual (Voronoi) area of each face vertex


_TABLES: weakref.WeakKeyDictionary[Delaunay, _Tables] = weakref.WeakKeyDictionary()


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


def _frame(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and scale of the normalised frame: ``(p - centre) * scale`` has a unit
    bounding-box diagonal."""
    lo, hi = p.min(axis=0), p.max(axis=0)
    return 0.5 * (lo + hi), 1.0 / float(np.linalg.norm(hi - lo))


def _build_tables(tri: Delaunay) -> _Tables:
    p = np.asarray(tri.points, dtype=np.float64)
    centre, scale = _frame(p)
    pts = np.ascontiguousarray((p - centre) * scale)
    verts = np.ascontiguousarray(tri.simplices, dtype=np.int64)
    neigh = np.ascontiguousarray(tri.neighbors, dtype=np.int64)
    return _tables_of(pts, verts, neigh, pts.mean(axis=0), centre, scale)


def _tables_of(pts: np.ndarray, verts: np.ndarray, neigh: np.ndarray, inside: np.ndarray,
               centre: np.ndarray, scale: float) -> _Tables:
    """The kernel's tables of tetrahedra ``verts`` (with neighbours ``neigh``) on the
    normalised points ``pts``; ``inside`` is a point strictly inside the hull, (3,) or one
    per tetrahedron (T, 3) when several triangulations are stacked."""
    V = pts[verts]  # (T, 4, 3)
    a, b, c = V[:, 1] - V[:, 0], V[:, 2] - V[:, 0], V[:, 3] - V[:, 0]
    bxc, cxa, axb = _cross(b, c), _cross(c, a), _cross(a, b)
    det = _dot(a, bxc)  # 6 x signed volume
    edges = np.stack([a, b, c, V[:, 2] - V[:, 1], V[:, 3] - V[:, 1], V[:, 3] - V[:, 2]], 1)
    lmax = np.sqrt(_dot(edges, edges).max(axis=1))
    flat = np.abs(det) <= FLAT_TOLERANCE * lmax**3
    safe = np.where(flat, 1.0, det)
    off = (_dot(a, a)[:, None] * bxc + _dot(b, b)[:, None] * cxa + _dot(c, c)[:, None] * axb) / (
        2.0 * safe[:, None]
    )
    off[flat] = 0.0
    cc = V[:, 0] + off
    r2 = _dot(off, off) * (1.0 - TIE_TOLERANCE)
    nt = len(verts)
    fc = np.empty((nt, 4, 3))
    fn = np.empty((nt, 4, 3))
    fa = np.empty((nt, 4, 3))
    fsgn = np.zeros((nt, 4))
    tau = np.zeros((nt, 4))
    for j, others in enumerate(_k._FACE):
        P0, P1, P2 = V[:, others[0]], V[:, others[1]], V[:, others[2]]
        e1, e2, e3 = P1 - P0, P2 - P0, P2 - P1
        nrm = _cross(e1, e2)
        twice_area = np.sqrt(_dot(nrm, nrm))
        l1, l2, l3 = _dot(e1, e1), _dot(e2, e2), _dot(e3, e3)
        fc[:, j] = P0 + _cross(l1[:, None] * e2 - l2[:, None] * e1, nrm) / (
            2.0 * twice_area[:, None] ** 2
        )
        fn[:, j] = nrm / twice_area[:, None]
        # Signed Voronoi areas of the triangle's vertices: (|PQ|^2 cot R + |PR|^2 cot Q)/8.
        cot0 = _dot(e1, e2) / twice_area
        cot1 = _dot(-e1, e3) / twice_area
        cot2 = _dot(e2, e3) / twice_area
        fa[:, j, 0] = (l1 * cot2 + l2 * cot1) / 8.0
        fa[:, j, 1] = (l1 * cot2 + l3 * cot0) / 8.0
        fa[:, j, 2] = (l2 * cot1 + l3 * cot0) / 8.0
        # A query x replacing vertex j must lie on the side of vertex j (flat
        # tetrahedra: see _flat_sides).
        toward = np.sign(_dot(fn[:, j], V[:, j] - P0))
        fsgn[:, j] = -toward
        # Height of the tetrahedron's circumcentre above the face, towards vertex j.
        h = _dot(cc - fc[:, j], fn[:, j]) * toward
        h[flat] = 0.0
        for m, k in enumerate(others):
            tau[:, k] += fa[:, j, m] * h / 3.0
    rows = np.flatnonzero(flat)
    fsgn[rows] = _flat_sides(pts, verts, neigh, flat, fn[rows], inside, rows)
    return _Tables(
        centre=centre,
        scale=scale,
        pts=pts,
        verts=verts,
        neigh=neigh,
        geo=np.arange(nt, dtype=np.int64),
        cc=cc,
        r2=r2,
        flat=flat,
        fsgn=fsgn,
        tau=tau,
        fc=fc,
        fn=fn,
        fa=fa,
    )


def _flat_sides(pts: np.ndarray, verts: np.ndarray, neigh: np.ndarray, flat: np.ndarray,
                fn_rows: np.ndarray, inside: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``fsgn`` of the flat tetrahedra ``rows``: the side of each face a query replacing
    its vertex lies on, read from the neighbour (x is on the far side of the neighbour's
    apex) or, on the hull, from a point inside the hull; 0 (unknown) between two flat ones.
    """
    out = np.zeros((len(rows), 4))
    V = pts[verts[rows]]
    ins = inside if np.ndim(inside) == 1 else inside[rows]
    for j, others in enumerate(_k._FACE):
        P0 = V[:, others[0]]
        u = neigh[rows, j]
        apex = np.zeros((len(rows), 3))
        has = u >= 0
        back = np.argmax(neigh[u[has]] == rows[has][:, None], axis=1)
        apex[has] = pts[verts[u[has], back]]
        f = fn_rows[:, j]
        side = np.where(has, -np.sign(_dot(f, apex - P0)), np.sign(_dot(f, ins - P0)))
        side[has & flat[np.maximum(u, 0)]] = 0.0
        out[:, j] = -side
    return out


def _tables_for(sites: np.ndarray, tri: Delaunay | None) -> tuple[Delaunay, _Tables]:
    if tri is None:
        tri = triangulate(sites)
    else:
        if not isinstance(tri, Delaunay) or tri.ndim != 3:
            raise WorkbenchError("tri: expected a 3D scipy.spatial.Delaunay (see triangulate)")
        p = np.asarray(sites, dtype=np.float64)
        if p.shape != tri.points.shape or not np.array_equal(p, tri.points):
            raise WorkbenchError("tri: the triangulation was built on other sites")
    tab = _TABLES.get(tri)
    if tab is None:
        tab = _build_tables(tri)
        _TABLES[tri] = tab
    return tri, tab


def kernel_threads() -> int:
    """Threads for the compiled Sibson passes: never more than the cores left free.

    At most the caller's own numba setting (``numba.get_num_threads()``: one inside a sweep
    worker, which sets it so, see ``workbench.study.job``); ``NUMBA_NUM_THREADS`` in the
    environment is then obeyed as it is; otherwise at most the cores this process may run
    on, and one alone when the 1-minute load average says the others are busy: numba's
    parallel loops slow down several-fold when they share their cores (a rig build
    measured 1.3 s idle, 10-14 s oversubscribed).
    """
    import numba

    cap = numba.get_num_threads()
    if "NUMBA_NUM_THREADS" in os.environ:
        return cap
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    free = int((cores or 1) - os.getloadavg()[0] + 0.5)
    return max(1, min(cap, cores or 1, free))


@contextmanager
def thread_limit(threads: int):
    """Run numba's parallel loops on at most ``threads`` threads (and never more than the
    caller's setting), restoring the caller's setting afterwards."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(before, int(threads))))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _run_kernel(tab: _Tables, X: np.ndarray, start: np.ndarray, cap: int, keep_zeros: bool,
                chunk: int = _CHUNK, home: np.ndarray | None = None):

    n = len(X)
    home = np.zeros(n, np.int64) if home is None else home
    nchunks = -(-n // chunk)  # ceil
    buf_idx = np.empty(nchunks * chunk * cap, np.int32)
    buf_val = np.empty(nchunks * chunk * cap, np.float64)
    pos = np.zeros(n, np.int64)
    cnt = np.zeros(n, np.int64)
    status = np.zeros(n, np.int64)
    reach = np.zeros(n, np.float64)
    steps = 2 * len(tab.verts) + 16 if _WALK_STEPS is None else _WALK_STEPS
    with thread_limit(kernel_threads()):
        _k.sibson_rows(
            X,
            start,
            home,
            tab.pts,
            tab.verts,
            tab.neigh,
            tab.geo,
            tab.cc,
            tab.r2,
            tab.flat,
            tab.fsgn,
            tab.tau,
            tab.fc,
            tab.fn,
            tab.fa,
            SNAP_TOLERANCE**2,
            FLAT_TOLERANCE,
            NEGATIVE_TOLERANCE,
            keep_zeros,
            chunk,
            cap,
            steps,
            buf_idx,
            buf_val,
            pos,
            cnt,
            status,
            reach,
        )
    return buf_idx, buf_val, pos, cnt, status, reach


def _raise_for(status: np.ndarray, codes: tuple[int, ...], queries: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(np.isin(status, codes))
    if len(bad):
        i = int(bad[0])
        x, y, z = (float(v) for v in queries[i])
        raise WorkbenchError(
            f"{len(bad)} of {len(status)} queries {what} (first: query {i} at "
            f"({x:.6g}, {y:.6g}, {z:.6g}))"
        )


def _solve(tab: _Tables, Q: np.ndarray, X: np.ndarray, start: np.ndarray, locate,
           keep_zeros: bool, n_cols: int, column: np.ndarray | None = None,
           chunk: int = _CHUNK, home: np.ndarray | None = None
           ) -> tuple[sp.csr_matrix, np.ndarray]:
    """Run the kernel on normalised queries ``X`` and assemble the CSR rows.

    ``Q`` (model units) names failing queries; ``locate(rows)`` gives Qhull's containing
    tetrahedra for the second pass; ``column`` maps the tables' point index to the output
    column (stacked triangulations), ``n_cols`` is the number of columns. Returns the
    matrix and each query's reach (normalised units, see ``_sibson_kernel.sibson_rows``).
    """
    n = len(X)
    buf_idx, buf_val, pos, cnt, status, reach = _run_kernel(tab, X, start, _ROOM, keep_zeros,
                                                            chunk, home)
    # Second pass, with room for every site and Qhull's point location, for the rows
    # that did not fit and the (rare) queries the walk gave up on.
    redo = np.flatnonzero((status == _k.OVERFLOW) | (status == _k.LOST))
    if len(redo):
        start2 = np.asarray(locate(redo), dtype=np.int64)
        b_idx, b_val, p2, c2, s2, r2 = _run_kernel(tab, X[redo], start2, len(tab.pts),
                                                   keep_zeros,
                                                   home=None if home is None else home[redo])
        status[redo], cnt[redo], reach[redo] = s2, c2, r2
    n_out = int((status == _k.OUTSIDE).sum())
    n_on = int((status == _k.ON_HULL).sum())
    _raise_for(
        status,
        (_k.OUTSIDE, _k.ON_HULL),
        Q,
        f"are not strictly inside the convex hull of the sites ({n_out} outside, {n_on} on "
        "its boundary); enclose them with workbench.geometry.cage.enclosing_cage",
    )
    _raise_for(
        status, (_k.NUMERIC,), Q, "hit a numerical failure (negative coordinate or cell volume)"
    )
    if (status != _k.OK).any():  # the second pass has room for all: cannot happen
        raise WorkbenchError("sibson: internal error, unresolved rows after the second pass")
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(cnt, out=indptr[1:])
    indices = np.empty(int(indptr[-1]), np.int32)
    data = np.empty(int(indptr[-1]), np.float64)
    first = np.ones(n, bool)
    first[redo] = False
    rows = np.flatnonzero(first) if len(redo) else np.arange(n)
    _k.compact_rows(rows, pos[rows], cnt[rows], buf_idx, buf_val, indptr, indices, data)
    if len(redo):
        _k.compact_rows(redo, p2, c2, b_idx, b_val, indptr, indices, data)
    if column is not None:
        indices = column[indices].astype(np.int32)
    mat = sp.csr_matrix((data, indices, indptr), shape=(n, n_cols), copy=False)
    mat.has_sorted_indices = True
    return mat, reach


def _rows(sites, queries, tri, keep_zeros: bool) -> sp.csr_matrix:
    tri, tab = _tables_for(sites, tri)
    Q = _as_points(queries, "queries")
    m, n = len(tab.pts), len(Q)
    if n == 0:
        return sp.csr_matrix((0, m))
    X = np.ascontiguousarray((Q - tab.centre) * tab.scale)
    start = np.full(n, _k.WALK, np.int64)
    return _solve(tab, Q, X, start, lambda r: tri.find_simplex(Q[r]), keep_zeros, m)[0]


def sibson_coordinates_without(
    sites: np.ndarray, queries: np.ndarray, left_out: list[np.ndarray], subset: np.ndarray
) -> sp.csr_matrix:
    """Sibson coordinates of each query with some of the sites left out of the diagram.

    The same as ``sibson_coordinates(sites[keep_q], queries[q])`` row by row, with
    ``keep_q`` the sites not in ``left_out[subset[q]]`` and the columns numbered as in
    ``sites``, but in one compiled pass: each distinct subset is triangulated once, the
    triangulations are stacked into one set of tables and every query walks in its own.
    When the subsets share their bounding box (an enclosing cage they all keep), one Qhull
    triangulation of the sites they all keep is the base and each subset is that plus its
    other sites inserted (Bowyer-Watson, with co-spherical ties kept outside as in the
    kernel), checked to be Delaunay face by face; a subset the insertion refuses gets
    Qhull's own. Any Delaunay tetrahedralisation gives the same coordinates (ties only
    change how a co-spherical group is cut, not the Voronoi diagram), so the rows equal
    separate calls to rounding. Otherwise each subset is Qhull's, in its own normalised
    frame, as a separate call would have it.

    Parameters
    ----------
    sites
        (M, 3) float64 site positions in model units (see :func:`triangulate`).
    queries
        (N, 3) float64 query positions, strictly inside the hull of every subset.
    left_out
        G int arrays: the site indices each subset leaves out (each leaving at least 4
        sites, not all coplanar).
    subset
        (N,) int in ``0..G-1``: the subset of each query.

    Returns
    -------
    scipy.sparse.csr_matrix
        (N, M) float64, sorted indices, no stored zeros; column ``i`` is site ``i``
        (zero where it was left out).

    Raises
    ------
    WorkbenchError
        As :func:`sibson_coordinates`, for any subset.
    """
    p = _as_points(sites, "sites")
    Q = _as_points(queries, "queries")
    subset = np.asarray(subset, dtype=np.int64)
    m, n = len(p), len(Q)
    if subset.shape != (n,) or (n and (subset.min() < 0 or subset.max() >= len(left_out))):
        raise WorkbenchError(f"subset: expected ({n},) indices into the {len(left_out)} subsets")
    if n == 0:
        return sp.csr_matrix((0, m))
    gone = np.zeros((len(left_out), m), bool)
    for g, out in enumerate(left_out):
        gone[g, np.asarray(out, dtype=np.int64)] = True
    return _stacked(p, Q, ~gone, subset, False)[0]


def _stacked(p: np.ndarray, Q: np.ndarray, keep: np.ndarray, subset: np.ndarray,
             keep_zeros: bool) -> tuple[sp.csr_matrix, np.ndarray]:
    """Rows of queries ``Q`` each in the diagram of the sites ``keep[subset[q]]``.

    Every subset used is triangulated once; the triangulations are stacked into one set of
    tables and solved in one compiled pass, each query walking in its own. When every
    subset has the same bounding box (an enclosing cage they all keep), they share one
    normalised frame and are built from one Qhull triangulation of the sites they all keep
    by inserting the others (``_sibson_kernel.insert_all``, checked to be Delaunay; Qhull
    for any it refuses). Otherwise each is Qhull's, in its own frame, as a separate
    :func:`sibson_coordinates` call would have it.

    Parameters
    ----------
    p, Q
        (M, 3) sites and (N, 3) queries, model units (checked).
    keep
        (G, M) bool: the sites of each subset.
    subset
        (N,) int in ``0..G-1``.
    keep_zeros
        Keep the natural neighbours with a zero coordinate (as :func:`natural_neighbours`).

    Returns
    -------
    rows : scipy.sparse.csr_matrix
        (N, M), columns numbered as in ``p``.
    reach : numpy.ndarray
        (N,) model units: the largest distance from each query to a vertex of its Voronoi
        cell (``inf`` where unmeasured, see ``_sibson_kernel.sibson_rows``).
    """
    m, n = len(p), len(Q)
    used = np.unique(subset)
    kept = keep[used]
    _check_distinct(p[kept.any(axis=0)])
    lo, hi = p.min(axis=0), p.max(axis=0)
    # An enclosing cage that stays in every subset keeps one frame for all of them.
    big = np.where(kept[:, :, None], p[None], np.inf).min(axis=1)
    small = np.where(kept[:, :, None], p[None], -np.inf).max(axis=1)
    shared = bool((big == lo).all() and (small == hi).all())
    if not shared:
        return _stacked_apart(p, Q, keep, subset, keep_zeros)
    centre, scale = _frame(p)
    pts = np.ascontiguousarray((p - centre) * scale)
    base = _base_triangulation(pts, kept)
    G = len(used)
    if base is not None:
        v0, n0, common = base
        extra = kept & ~common
        add_ptr = np.zeros(G + 1, np.int64)
        np.cumsum(extra.sum(axis=1), out=add_ptr[1:])
        add = np.ascontiguousarray(np.nonzero(extra)[1], dtype=np.int64)
        verts, neigh, start, ok = _k.insert_all(pts, v0, n0, add_ptr, add, FLAT_TOLERANCE,
                                                TIE_TOLERANCE)
        inside = pts[common].mean(axis=0)
    else:
        verts, neigh = np.zeros((0, 4), np.int64), np.zeros((0, 4), np.int64)
        start, ok = np.zeros(G + 1, np.int64), np.zeros(G, bool)
        inside = pts.mean(axis=0)
    lo_t, hi_t, tris = start[:-1].copy(), start[1:].copy(), {}
    more_v, more_n, n_tet = [verts], [neigh], len(verts)
    for g in np.flatnonzero(~ok):  # refused by the insertion: Qhull's
        sel = np.flatnonzero(kept[g])
        tri = _qhull(p[sel])
        perm = np.argsort(sel[tri.simplices], axis=1)  # ascending, as insert_all's
        more_v.append(np.take_along_axis(sel[tri.simplices], perm, axis=1).astype(np.int64))
        more_n.append(np.take_along_axis(
            np.where(tri.neighbors >= 0, tri.neighbors + n_tet, -1), perm, axis=1
        ).astype(np.int64))
        tris[int(g)] = tri
        lo_t[g], hi_t[g] = n_tet, n_tet + len(tri.simplices)
        n_tet = int(hi_t[g])
    if len(more_v) > 1:
        verts, neigh = np.concatenate(more_v), np.concatenate(more_n)
    tab = _shared_tables(pts, verts, neigh, inside, ascending=True)
    g_of = np.searchsorted(used, subset)  # position of each query's subset in ``used``
    order = np.argsort(g_of, kind="stable")
    home = lo_t[g_of[order]]  # the walk starts in the query's own triangulation

    def locate(rows: np.ndarray) -> np.ndarray:
        q = order[rows]
        out = np.empty(len(rows), np.int64)
        for i, (qi, g) in enumerate(zip(q, g_of[q], strict=True)):
            if int(g) in tris:
                s_ = int(tris[int(g)].find_simplex(Q[qi]))
                out[i] = s_ + lo_t[g] if s_ >= 0 else s_
            else:
                out[i] = _containing(tab, int(lo_t[g]), int(hi_t[g]), X[rows[i]])
        return out

    X = np.ascontiguousarray((Q[order] - centre) * scale)
    # Few large work items: the per-item work arrays span all stacked tetrahedra.
    chunk = max(_CHUNK, -(-n // (4 * kernel_threads())))
    mat, reach = _solve(tab, Q[order], X, np.full(n, _k.WALK, np.int64), locate, keep_zeros,
                        m, None, chunk, home)
    back = np.argsort(order)
    return mat[back], reach[back] / scale


def _stacked_apart(p: np.ndarray, Q: np.ndarray, keep: np.ndarray, subset: np.ndarray,
                   keep_zeros: bool) -> tuple[sp.csr_matrix, np.ndarray]:
    """:func:`_stacked` for subsets with different bounding boxes: Qhull's triangulation
    of each in its own normalised frame."""
    m, n = len(p), len(Q)
    used = np.unique(subset)
    verts, neigh, inside, column, pts, frame = [], [], [], [], [], {}
    n_pts = n_tet = 0
    X = np.empty_like(Q)
    home = np.empty(n, np.int64)
    unit = np.empty(n)  # model units per normalised unit, per query
    order = np.argsort(subset, kind="stable")
    bounds = np.searchsorted(subset[order], used, side="left")
    for g, lo, hi in zip(used, bounds, [*bounds[1:], n], strict=True):
        kept = np.flatnonzero(keep[g])
        tri = _qhull(p[kept])
        c, sc = _frame(p[kept])
        q = order[lo:hi]
        X[q] = (Q[q] - c) * sc
        unit[q] = 1.0 / sc
        home[q] = n_tet
        frame[g] = (n_tet, tri)
        local = np.ascontiguousarray((p[kept] - c) * sc)
        pts.append(local)
        verts.append(tri.simplices.astype(np.int64) + n_pts)
        inside.append(np.broadcast_to(local.mean(axis=0), (len(tri.simplices), 3)))
        column.append(kept)
        neigh.append(np.where(tri.neighbors >= 0, tri.neighbors + n_tet, -1).astype(np.int64))
        n_pts += len(kept)
        n_tet += len(tri.simplices)
    verts, neigh, inside = (np.ascontiguousarray(np.concatenate(x)) for x in (verts, neigh, inside))
    tab = _tables_of(np.ascontiguousarray(np.concatenate(pts)), verts, neigh, inside,
                     np.zeros(3), 1.0)

    def locate(rows: np.ndarray) -> np.ndarray:
        out = np.empty(len(rows), np.int64)
        for g in np.unique(subset[rows]):
            sel = subset[rows] == g
            off, tri = frame[int(g)]
            s_ = tri.find_simplex(Q[rows[sel]])
            out[sel] = np.where(s_ >= 0, s_ + off, s_)
        return out

    chunk = max(_CHUNK, -(-n // (4 * kernel_threads())))
    mat, reach = _solve(tab, Q[order], np.ascontiguousarray(X[order]),
                        np.full(n, _k.WALK, np.int64), lambda r: locate(order[r]), keep_zeros,
                        m, np.concatenate(column), chunk, home[order])
    back = np.argsort(order)
    return mat[back], reach[back] * unit[back]


def _check_distinct(p: np.ndarray) -> None:
    """Refuse two sites closer than ``DUPLICATE_TOLERANCE`` times the bounding-box diagonal."""
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    pairs = cKDTree(p).query_pairs(DUPLICATE_TOLERANCE * diag, output_type="ndarray")
    if len(pairs):
        i, j = sorted(int(v) for v in pairs[0])
        raise WorkbenchError(
            f"sites: sites {i} and {j} coincide (distance "
            f"{np.linalg.norm(p[i] - p[j]):.3g}); {len(pairs)} such pairs"
        )


def _base_triangulation(pts: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray] | None:
    """Qhull's triangulation of the sites every subset keeps (normalised ``pts``), with
    global vertex numbers, and the mask of those sites; None when they span no volume or
    the triangulation is not Delaunay to the tolerances of :func:`_insert`."""
    common = keep.all(axis=0)
    idx = np.flatnonzero(common)
    if len(idx) < 4:
        return None
    try:
        tri = _qhull(pts[idx])
    except WorkbenchError:
        return None
    verts = np.ascontiguousarray(idx[tri.simplices], dtype=np.int64)
    neigh = np.ascontiguousarray(tri.neighbors, dtype=np.int64)
    if not _k.is_delaunay(pts, verts, neigh, FLAT_TOLERANCE, TIE_TOLERANCE):
        return None
    return verts, neigh, common


def _containing(tab: _Tables, lo: int, hi: int, x: np.ndarray) -> int:
    """A non-flat tetrahedron among ``lo:hi`` of the tables that contains the normalised
    point ``x`` (closed), -1 when none does (brute force, for the rare lost walks)."""
    V = tab.pts[tab.verts[lo:hi]]
    inside = ~tab.flat[tab.geo[lo:hi]]
    for j, others in enumerate(_k._FACE):
        a, b, c = (V[:, o] for o in others)
        n_ = _cross(b - a, c - a)
        inside &= _dot(n_, x - a) * _dot(n_, V[:, j] - a) >= 0.0
    hit = np.flatnonzero(inside)
    return int(hit[0]) + lo if len(hit) else -1


def _shared_tables(pts: np.ndarray, verts: np.ndarray, neigh: np.ndarray,
                   inside: np.ndarray, ascending: bool = False) -> _Tables:
    """Tables of stacked triangulations on the same points: each distinct tetrahedron's
    geometry once (its copies point to it through ``geo``, with their vertices in the same
    order); only the flat ones' sides depend on the copy's neighbours. ``ascending``: the
    rows' vertices are in ascending order already."""
    if not ascending:  # one vertex order per tetrahedron, whichever copy
        perm = np.argsort(verts, axis=1)
        verts = np.ascontiguousarray(np.take_along_axis(verts, perm, axis=1))
        neigh = np.ascontiguousarray(np.take_along_axis(neigh, perm, axis=1))
    m = len(pts)
    key = ((verts[:, 0] * m + verts[:, 1]) * m + verts[:, 2]) * m + verts[:, 3]
    _, first, uid = np.unique(key, return_index=True, return_inverse=True)
    uid = uid.ravel().astype(np.int64)
    u = _tables_of(pts, verts[first], np.full((len(first), 4), -1, np.int64),
                   pts.mean(axis=0), np.zeros(3), 1.0)
    fsgn = u.fsgn[uid]
    rows = np.flatnonzero(u.flat[uid])
    fsgn[rows] = _flat_sides(pts, verts, neigh, u.flat[uid], u.fn[uid[rows]], inside, rows)
    return _Tables(centre=u.centre, scale=u.scale, pts=pts, verts=verts, neigh=neigh, geo=uid,
                   cc=u.cc, r2=u.r2, flat=u.flat, fsgn=fsgn, tau=u.tau, fc=u.fc, fn=u.fn,
                   fa=u.fa)


def sibson_coordinates(
    sites: np.ndarray, queries: np.ndarray, *, tri: Delaunay | None = None
) -> sp.csr_matrix:
    """Exact Sibson coordinates of query points with respect to sites.

    Parameters
    ----------
    sites
        (M, 3) float64 site positions in model units (see :func:`triangulate` for
        what is refused).
    queries
        (N, 3) float64 query positions in the same units, all strictly inside the
        convex hull of the sites (use :func:`workbench.geometry.cage.enclosing_cage`).
    tri
        The triangulation of exactly these sites from :func:`triangulate`; pass it
        when calling repeatedly on the same sites (the per-tetrahedron tables are
        cached on it, so later calls only pay for the queries).

    Returns
    -------
    scipy.sparse.csr_matrix
        (N, M) float64, sorted indices, no stored zeros. Row ``q`` holds the
        coordinates of query ``q``: non-negative, summing to 1 (to rounding), and
        ``W @ sites`` reproduces ``queries``. A query within
        ``SNAP_TOLERANCE * diagonal`` of a site gets that site's unit row.

    Raises
    ------
    WorkbenchError
        Bad sites (see :func:`triangulate`), non-finite queries, or queries outside
        or on the boundary of the convex hull: the message says how many and gives
        the first index and position.
    """
    return _rows(sites, queries, tri, keep_zeros=False)


def natural_neighbours(
    sites: np.ndarray, queries: np.ndarray, *, tri: Delaunay | None = None
) -> sp.csr_matrix:
    """Natural neighbours of each query: the vertices of its conflict tetrahedra.

    Parameters
    ----------
    sites, queries, tri
        As for :func:`sibson_coordinates`.

    Returns
    -------
    scipy.sparse.csr_matrix
        (N, M) bool pattern, sorted indices. It contains the support of
        :func:`sibson_coordinates` (equal to it except at co-spherical ties, where a
        neighbour can lose exactly zero volume); a query on a site has that site only.
    """
    mat = _rows(sites, queries, tri, keep_zeros=True)
    pattern = sp.csr_matrix(
        (np.ones(mat.nnz, dtype=bool), mat.indices, mat.indptr), shape=mat.shape
    )
    pattern.has_sorted_indices = True
    return pattern


def _clip_volume(verts: np.ndarray, planes: np.ndarray, tol: float) -> float:
    """Volume of conv(verts) ∩ {y : a.y + b <= 0 for each row (a, b) of planes}."""
    for a_b in planes:
        side = verts @ a_b[:3] + a_b[3]
        if (side <= tol).all():
            continue
        if (side >= -tol).all():
            return 0.0
        try:
            hull = ConvexHull(verts)
        except QhullError:
            return 0.0  # flat: no volume left
        # Edges of the triangulated hull (diagonals of flat facets included: the
        # points where they cross the plane lie in the clipped polytope anyway).
        s = hull.simplices
        e = np.unique(np.sort(np.vstack([s[:, [0, 1]], s[:, [1, 2]], s[:, [0, 2]]]), 1), axis=0)
        si, sj = side[e[:, 0]], side[e[:, 1]]
        cross = ((si < -tol) & (sj > tol)) | ((si > tol) & (sj < -tol))
        t = si[cross] / (si[cross] - sj[cross])
        new = verts[e[cross, 0]] + t[:, None] * (verts[e[cross, 1]] - verts[e[cross, 0]])
        verts = np.vstack([verts[side <= tol], new])
    if len(verts) < 4:
        return 0.0
    try:
        return float(ConvexHull(verts).volume)
    except QhullError:
        return 0.0


def sibson_coordinates_bruteforce(
    sites: np.ndarray, query: np.ndarray, *, box_scale: float = 1e3
) -> np.ndarray:
    """Slow reference: Sibson coordinates from explicit Voronoi cell volumes.

    Independent of the Delaunay machinery above: the new Voronoi cell ``V_x`` of
    ``x`` is a half-space intersection (Qhull's ``HalfspaceIntersection``, with
    ``x`` itself as the interior point); the part ``V_x ∩ V_i`` taken from each
    site is ``V_x`` clipped by the bisector half-spaces of ``p_i`` (vertices inside
    kept, edge crossings added, hull retaken), measured with ``ConvexHull.volume``.
    No volume is a difference, so the result keeps its relative precision even for
    the huge cells near the hull. Tens of milliseconds per query; meant for tests
    and benchmarks.

    Parameters
    ----------
    sites
        (M, 3) site positions in model units.
    query
        (3,) query position strictly inside the convex hull of the sites.
    box_scale
        ``V_x`` is clipped to the sites' bounding box grown to this many times its
        size, only to keep Qhull's input bounded; the function checks that the box
        does not cut the cell.

    Returns
    -------
    numpy.ndarray
        (M,) coordinates, summing to 1.

    Raises
    ------
    WorkbenchError
        The query is not strictly inside the hull (its cell reaches the box), or the
        pieces do not add up to the cell (a failure of the reference itself).
    """
    p = _as_points(sites, "sites")
    x = _as_points(np.reshape(query, (1, 3)), "query")[0]
    d = np.linalg.norm(p - x, axis=1)
    if d.min() == 0.0:
        out = np.zeros(len(p))
        out[int(np.argmin(d))] = 1.0
        return out
    lo, hi = p.min(axis=0), p.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * box_scale * float(np.max(hi - lo))
    box = np.vstack(
        [
            np.hstack([np.eye(3), -(mid + half)[:, None]]),
            np.hstack([-np.eye(3), (mid - half)[:, None]]),
        ]
    )
    # |y - x| <= |y - p_j|  <=>  2 (p_j - x) . y + |x|^2 - |p_j|^2 <= 0
    hx = np.hstack([2.0 * (p - x), (x @ x - _dot(p, p))[:, None]])
    verts = HalfspaceIntersection(np.vstack([hx, box]), x).intersections
    if (np.abs(verts - mid) >= 0.999 * half).any():
        raise WorkbenchError("bruteforce: the query's Voronoi cell is unbounded (outside the hull)")
    vol_x = ConvexHull(verts).volume
    # Plane offsets are in squared length units: compare with a relative tolerance.
    tol = 1e-12 * float(np.max(np.abs(verts - x)) + np.max(d)) ** 2
    # Candidates: sites whose bisector with x carries cell vertices.
    cand = np.flatnonzero((np.abs(verts @ hx[:, :3].T + hx[:, 3]) <= 1e3 * tol).any(axis=0))
    lam = np.zeros(len(p))
    for i in cand:
        o = np.delete(p, i, axis=0)
        planes = np.hstack([2.0 * (o - p[i]), (p[i] @ p[i] - _dot(o, o))[:, None]])
        lam[i] = _clip_volume(verts, planes, tol)
    total = lam.sum()
    if not np.isclose(total, vol_x, rtol=1e-9):
        raise WorkbenchError(f"bruteforce: pieces {total:.12g} != cell volume {vol_x:.12g}")
    return lam / vol_x
