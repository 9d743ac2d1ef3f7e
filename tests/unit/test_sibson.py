"""Properties of exact Sibson coordinates (workbench.geometry.sibson).

Every property below holds exactly for Sibson coordinates, so the tolerances are
rounding-level and stated per test. Site sets include the degenerate ones that a
face produces: mirror-symmetric points (co-circular coplanar quadruples, flat
Delaunay tetrahedra), grids (many co-spherical octuples), points nearly on a
surface (sliver tetrahedra), and an exactly co-spherical set.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, cKDTree

from workbench.errors import WorkbenchError
from workbench.geometry import sibson as S
from workbench.geometry.cage import enclosing_cage


def face_like(n: int = 84, seed: int = 0, mirror: bool = False) -> np.ndarray:
    """Points on an ellipsoid cap (a face's front), optionally mirror-symmetric in x."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(0.0, 0.9, n)
    ph = rng.uniform(0.0, 2 * np.pi, n)
    p = np.c_[0.8 * np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), 0.6 * np.cos(th)]
    if mirror:
        half = p[: n // 2].copy()
        half[:, 0] = np.abs(half[:, 0]) + 0.01
        p = np.vstack([half, half * [-1.0, 1.0, 1.0]])
    return p


def with_cage(p: np.ndarray) -> np.ndarray:
    return np.vstack([p, enclosing_cage(p)])


def exact_box(p: np.ndarray) -> np.ndarray:
    """p inside an unjittered cage: its box corners are co-spherical."""
    return np.vstack([p, enclosing_cage(p, jitter=0.0)])


def grid(k: int = 4) -> np.ndarray:
    t = np.arange(float(k))
    return np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)


def inside(sites: np.ndarray, q: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """Rows of q at least rel * diagonal inside the hull of sites."""
    eq = ConvexHull(sites).equations
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    return q[(q @ eq[:, :3].T + eq[:, 3]).max(axis=1) < -rel * diag]


def check_rows(W: sp.csr_matrix, sites: np.ndarray, q: np.ndarray, lin_tol: float) -> None:
    """Partition of unity (1e-12), non-negativity (exact, after clamping) and linear
    precision sum_i lambda_i p_i = x (lin_tol * bounding-box diagonal)."""
    assert W.shape == (len(q), len(sites))
    assert W.has_sorted_indices
    np.testing.assert_allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    assert W.data.min() >= 0.0
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    assert np.abs(W @ sites - q).max() <= lin_tol * diag


def conflict_vertices(sites: np.ndarray, x: np.ndarray, tri) -> set[int]:
    """Independent locality oracle: vertices of every tetrahedron (global scan, each
    circumsphere from np.linalg.solve) whose circumsphere strictly contains x."""
    out: set[int] = set()
    for simplex in tri.simplices:
        v = sites[simplex]
        A = 2.0 * (v[1:] - v[0])
        b = (v[1:] ** 2).sum(1) - (v[0] ** 2).sum()
        c = np.linalg.solve(A, b)
        if np.sum((x - c) ** 2) < np.sum((v[0] - c) ** 2) * (1 - 1e-9):
            out.update(int(i) for i in simplex)
    return out


CASES = {
    "random": lambda: with_cage(np.random.default_rng(1).random((40, 3))),
    "face": lambda: with_cage(face_like()),
    "mirror-face": lambda: with_cage(face_like(seed=1, mirror=True)),
    "exact-box": lambda: exact_box(face_like(seed=1, mirror=True)),
    "grid": lambda: grid(4),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_partition_positivity_linear_precision(name):
    """Tolerances: row sums 1 +- 1e-12; coordinates >= 0; |W p - x| <= 1e-12 diag."""
    sites = CASES[name]()
    rng = np.random.default_rng(7)
    lo, hi = sites.min(0), sites.max(0)
    q = inside(sites, lo + rng.random((3000, 3)) * (hi - lo))
    W = S.sibson_coordinates(sites, q)
    check_rows(W, sites, q, 1e-12)


@pytest.mark.parametrize("name", sorted(CASES))
def test_lagrange_property_on_sites(name):
    """A query exactly on a site gets the unit row (exact)."""
    sites = CASES[name]()
    interior = inside(sites, sites)
    idx = [int(np.flatnonzero((sites == r).all(1))[0]) for r in interior]
    W = S.sibson_coordinates(sites, interior)
    expected = sp.csr_matrix((np.ones(len(idx)), (np.arange(len(idx)), idx)), W.shape)
    assert (W != expected).nnz == 0


def test_lagrange_limit_near_a_site():
    """Within SNAP_TOLERANCE * diag the row snaps to the site. At distance d from site
    i (d = 1e-9 and 1e-6 of the diagonal, not snapped) the other sites' coordinates
    grow linearly: 1 - lambda_i <= 20 d / (distance from i to its nearest site); the
    measured constant is 7.8 for this set, the same at both distances."""
    sites = CASES["face"]()
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    rng = np.random.default_rng(3)
    u = rng.normal(size=(84, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    snapped = S.sibson_coordinates(sites, sites[:84] + 0.5 * S.SNAP_TOLERANCE * diag * u)
    np.testing.assert_array_equal(snapped.diagonal(), 1.0)
    assert snapped.nnz == 84
    spacing = cKDTree(sites).query(sites[:84], 2)[0][:, 1]
    for d in (1e-9 * diag, 1e-6 * diag):
        near = sites[:84] + d * u
        W = S.sibson_coordinates(sites, near)
        assert (1.0 - W.diagonal() <= 20.0 * d / spacing).all()
        check_rows(W, sites, near, 1e-12)


def test_locality_matches_global_conflict_scan():
    """Support == natural neighbours == vertices of conflict tetrahedra found by a
    global scan (generic random sites: no ties, so all three sets are equal)."""
    sites = CASES["random"]()
    tri = S.triangulate(sites)
    q = inside(sites, np.random.default_rng(5).random((40, 3)))
    W = S.sibson_coordinates(sites, q, tri=tri)
    N = S.natural_neighbours(sites, q, tri=tri)
    assert N.dtype == bool
    for r in range(len(q)):
        expected = conflict_vertices(sites, q[r], tri)
        assert set(W[r].indices.tolist()) == expected
        assert set(N[r].indices.tolist()) == expected


@pytest.mark.parametrize("name", ["grid", "mirror-face"])
def test_support_within_natural_neighbours_on_degenerate_sites(name):
    """With co-spherical ties a natural neighbour may lose exactly zero volume, so
    only support ⊆ pattern holds; the pattern is W's pattern plus explicit zeros."""
    sites = CASES[name]()
    q = inside(sites, sites.min(0) + np.random.default_rng(2).random((500, 3)) * np.ptp(sites, 0))
    tri = S.triangulate(sites)
    W = S.sibson_coordinates(sites, q, tri=tri)
    N = S.natural_neighbours(sites, q, tri=tri)
    assert (W.astype(bool) > N).nnz == 0


@pytest.mark.parametrize("name", sorted(CASES))
def test_continuity_under_small_moves(name):
    """Sibson coordinates are Lipschitz (constant ~ 1 / local spacing): moving the
    query by 1e-7 * diag changes the row by at most 1e-4 in L1, also across the
    co-spherical ties of the grid (queries at cube centres, face and edge midpoints)."""
    sites = CASES[name]()
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    rng = np.random.default_rng(11)
    if name == "grid":
        # cube centres, square centres, edge midpoints and lattice points
        q = np.vstack([grid(3) + s for s in ([0.5] * 3, [0.5, 0.5, 0], [0.5, 0, 0], [0, 0, 0])])
    else:
        q = sites.min(0) + rng.random((300, 3)) * np.ptp(sites, 0)
    q = inside(sites, q, rel=1e-3)
    tri = S.triangulate(sites)
    W0 = S.sibson_coordinates(sites, q, tri=tri)
    for _ in range(3):
        d = rng.normal(size=q.shape)
        d *= 1e-7 * diag / np.linalg.norm(d, axis=1)[:, None]
        W1 = S.sibson_coordinates(sites, q + d, tri=tri)
        assert np.abs(W1 - W0).sum(axis=1).max() <= 1e-4


def test_queries_on_delaunay_edges_faces_and_circumcentres():
    """Queries on Delaunay edges, on faces, and at circumcentres (x co-spherical with a
    tetrahedron) of the mirror-symmetric face: properties hold to 1e-12."""
    sites = CASES["mirror-face"]()
    tri = S.triangulate(sites)
    V = sites[tri.simplices]
    edges = 0.5 * (V[:, 0] + V[:, 1])
    faces = V[:, :3].mean(axis=1)
    tab = S._tables_for(sites, tri)[1]
    centres = tab.cc[~tab.flat] / tab.scale + tab.centre
    q = inside(sites, np.vstack([edges, faces, centres]))
    W = S.sibson_coordinates(sites, q, tri=tri)
    check_rows(W, sites, q, 1e-12)


def test_exactly_cospherical_sites_and_overflow_rows():
    """300 sites on a sphere, queries at its centre: every site is a natural
    neighbour (rows wider than the first pass's room, recomputed in the overflow
    pass); linear precision 1e-12 and symmetry: sum of coordinates over each
    hemisphere is 1/2 +- 0.05 (coarse: the sites are random, not uniform)."""
    rng = np.random.default_rng(4)
    u = rng.normal(size=(300, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    q = np.vstack([np.zeros((700, 3)), 0.1 * rng.normal(size=(300, 3)) / 3])
    W = S.sibson_coordinates(u, q)
    assert (np.diff(W.indptr)[:700] == 300).all()
    check_rows(W, u, q, 1e-12)
    up = W[:700] @ (u[:, 2] > 0)
    assert np.abs(up - 0.5).max() < 0.05


def test_walk_fallback_gives_identical_rows(monkeypatch):
    """Queries the in-kernel walk gives up on are located by Qhull and recomputed in
    the second pass: forcing that for almost every query changes nothing (exact)."""
    sites = CASES["exact-box"]()
    q = inside(sites, face_like(500, seed=3) * 1.05)
    tri = S.triangulate(sites)
    W = S.sibson_coordinates(sites, q, tri=tri)
    monkeypatch.setattr(S, "_WALK_STEPS", 1)
    assert (S.sibson_coordinates(sites, q, tri=tri) != W).nnz == 0


def test_tables_decompose_each_tetrahedron():
    """Circumcentric dual volumes of a tetrahedron's four vertices add up to its
    volume (signed decomposition around the circumcentre): to 1e-14 absolute in the
    tables' units (bounding-box diagonal 1; hull slivers with circumradius ~10 have
    cancelling terms and errors ~1e-16) plus 1e-12 of the largest term."""
    for name in sorted(CASES):
        sites = CASES[name]()
        tri = S.triangulate(sites)
        tab = S._tables_for(sites, tri)[1]
        V = tab.pts[tab.verts]
        vol = (
            np.abs(
                np.einsum(
                    "ij,ij->i", V[:, 1] - V[:, 0], np.cross(V[:, 2] - V[:, 0], V[:, 3] - V[:, 0])
                )
            )
            / 6
        )
        keep = ~tab.flat
        scale = np.abs(tab.tau).max(axis=1)
        assert (np.abs(tab.tau.sum(1) - vol)[keep] <= 1e-14 + 1e-12 * scale[keep]).all()
        assert (tab.tau[tab.flat] == 0).all()


def test_tri_reuse_and_caching():
    """Reusing a triangulation gives identical results and builds tables once."""
    sites = CASES["face"]()
    q = inside(sites, face_like(seed=9) * 1.02)
    tri = S.triangulate(sites)
    a = S.sibson_coordinates(sites, q, tri=tri)
    tab = S._TABLES[tri]
    b = S.sibson_coordinates(sites, q, tri=tri)
    assert S._TABLES[tri] is tab
    assert (a != b).nnz == 0
    assert (a != S.sibson_coordinates(sites, q)).nnz == 0


def test_tri_built_on_other_sites_is_refused():
    sites = CASES["random"]()
    tri = S.triangulate(sites)
    with pytest.raises(WorkbenchError, match="other sites"):
        S.sibson_coordinates(sites * 2.0, sites[:1] * 2.0, tri=tri)
    with pytest.raises(WorkbenchError, match="Delaunay"):
        S.sibson_coordinates(sites, sites[:1], tri="not a triangulation")


def test_outside_queries_name_count_and_first_index():
    sites = CASES["random"]()
    q = np.vstack([sites.mean(0), [50.0, 0.0, 0.0], sites.mean(0), [0.0, -50.0, 0.0]])
    with pytest.raises(WorkbenchError, match=r"2 of 4 queries .*2 outside.*first: query 1 "):
        S.sibson_coordinates(sites, q)


def test_queries_on_the_hull_are_refused():
    """Hull facet centroids and hull vertices' neighbourhood: on the boundary means
    no bounded Voronoi cell, so it is an error, never a silent answer."""
    sites = CASES["random"]()
    h = ConvexHull(sites)
    q = sites[h.simplices[:5]].mean(axis=1)
    with pytest.raises(WorkbenchError, match=r"5 of 5 queries are not strictly inside"):
        S.sibson_coordinates(sites, q)


def test_empty_queries():
    sites = CASES["random"]()
    W = S.sibson_coordinates(sites, np.zeros((0, 3)))
    assert W.shape == (0, len(sites))


@pytest.mark.parametrize(
    ("sites", "match"),
    [
        (np.zeros((3, 3)), "at least 4"),
        (np.eye(4)[:, :2], r"\(n, 3\)"),
        (np.r_[np.eye(3), [[0.0, 0, 0], [np.nan, 0, 0]]], "not finite"),
        (np.r_[np.eye(3), [[0.0, 0, 0], [1.0, 0, 0]]], "sites 0 and 4 coincide"),
        (np.c_[np.random.default_rng(0).random((10, 2)), np.zeros(10)], "coplanar"),
    ],
)
def test_bad_sites(sites, match):
    with pytest.raises(WorkbenchError, match=match):
        S.sibson_coordinates(sites, np.full((1, 3), 0.2))


def test_bad_queries():
    sites = CASES["random"]()
    with pytest.raises(WorkbenchError, match=r"queries: 1 rows are not finite \(first: row 1\)"):
        S.sibson_coordinates(sites, [[0.5, 0.5, 0.5], [np.inf, 0, 0]])
    with pytest.raises(WorkbenchError, match=r"queries: expected an \(n, 3\)"):
        S.sibson_coordinates(sites, [0.5, 0.5, 0.5])


# -- hypothesis: integer sites (grid-aligned, full of ties) -----------------------

int_sites = st.lists(st.tuples(*[st.integers(0, 4)] * 3), min_size=4, max_size=40, unique=True).map(
    lambda pts: np.array(pts, dtype=float)
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inner=int_sites, seed=st.integers(0, 2**31 - 1), with_box=st.booleans())
def test_hypothesis_degenerate_integer_sites(inner, seed, with_box):
    """Sites on the integer lattice (co-spherical and co-planar subsets everywhere),
    optionally inside an exact box (co-spherical corners); queries on sites, on
    Delaunay edge midpoints, face centroids, lattice half-points and random points.
    Tolerances: unity 1e-12, linear precision 1e-11 diag, Lagrange exact."""
    box = np.array([[x, y, z] for x in (-2, 6) for y in (-2, 6) for z in (-2, 6)], float)
    sites = np.vstack([inner, box]) if with_box else inner
    try:
        tri = S.triangulate(sites)
    except WorkbenchError:  # coplanar draws
        return
    rng = np.random.default_rng(seed)
    V = sites[tri.simplices]
    cand = np.vstack(
        [
            sites,
            0.5 * (V[:, 0] + V[:, 1]),
            V[:, 1:].mean(axis=1),
            rng.integers(-4, 13, size=(20, 3)) / 2.0,
            sites.min(0) + rng.random((20, 3)) * np.ptp(sites, 0),
        ]
    )
    q = inside(sites, cand)
    if len(q) == 0:
        return
    W = S.sibson_coordinates(sites, q, tri=tri)
    check_rows(W, sites, q, 1e-11)
    on_site = (q[:, None, :] == sites[None]).all(-1)
    rows = np.flatnonzero(on_site.any(1))
    assert (W[rows] != sp.csr_matrix(on_site[rows].astype(float))).nnz == 0
