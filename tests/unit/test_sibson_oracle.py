"""Sibson coordinates against independent oracles.

1. Brute force (``sibson_coordinates_bruteforce``): the new Voronoi cell of x and
   the old and new cells of each neighbour as half-space intersections clipped to
   a big box, measured with ``ConvexHull.volume``; no Delaunay tetrahedralisation,
   no circumcentre decomposition. Exact up to floating point (its stolen volumes
   are differences of cell volumes, good to ~1e-12 relative here).
2. Analytic symmetric cases (exact co-spherical ties): x at the centre of a regular
   octahedron or of a cube gets 1/6 resp. 1/8 from each vertex.
3. Monte Carlo (nearest-site counts with cKDTree, no Qhull at all) as a sanity check
   with a statistical tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, HalfspaceIntersection, cKDTree

from workbench.geometry import sibson as S
from workbench.geometry.cage import enclosing_cage

ORACLE_ATOL = 1e-9  # brute force vs exact, absolute, per coordinate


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


def strictly_inside(sites: np.ndarray, q: np.ndarray, rel: float = 1e-2) -> np.ndarray:
    """Rows of q at least rel * diagonal inside the hull (the reference's cell, which
    grows like 1 / distance to the hull, then stays well inside its box)."""
    eq = ConvexHull(sites).equations
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    return q[(q @ eq[:, :3].T + eq[:, 3]).max(axis=1) < -rel * diag]


def compare(sites: np.ndarray, q: np.ndarray, box_scale: float = 1e3) -> float:
    W = S.sibson_coordinates(sites, q).toarray()
    ref = np.array([S.sibson_coordinates_bruteforce(sites, x, box_scale=box_scale) for x in q])
    return float(np.abs(W - ref).max())


def test_bruteforce_random_sites():
    """20 random queries among 40 random sites + cage: |exact - brute| <= 1e-9."""
    rng = np.random.default_rng(0)
    p = rng.random((40, 3))
    sites = np.vstack([p, enclosing_cage(p)])
    q = rng.random((20, 3))
    assert compare(sites, q) <= ORACLE_ATOL


@pytest.mark.slow
@pytest.mark.parametrize("mirror", [False, True])
def test_bruteforce_face_like_sites(mirror):
    """84 points on an ellipsoid cap + cage (mirror=True: exact left/right pairs, so
    co-circular quadruples and flat tetrahedra). Queries: near the surface (where
    mesh vertices are), 1e-6 from sites, on Delaunay edge midpoints and face
    centroids, and beyond the cap towards the cage. |exact - brute| <= 1e-9."""
    p = face_like(seed=1, mirror=mirror)
    sites = np.vstack([p, enclosing_cage(p)])
    rng = np.random.default_rng(1)
    tri = S.triangulate(sites)
    V = sites[tri.simplices[rng.choice(tri.nsimplex, 5, replace=False)]]
    q = np.vstack(
        [
            face_like(10, seed=2, mirror=mirror) * rng.uniform(0.97, 1.03, (10, 1)),
            p[:5] + 1e-6 * rng.normal(size=(5, 3)),
            0.5 * (V[:, 0] + V[:, 1]),
            V[:, :3].mean(axis=1),
            rng.normal(size=(5, 3)) * 1.2,
        ]
    )
    q = strictly_inside(sites, q)
    assert len(q) >= 20
    assert compare(sites, q) <= ORACLE_ATOL


@pytest.mark.slow
@pytest.mark.parametrize("curvature", [1e-3, 0.0])
def test_bruteforce_sites_nearly_on_a_plane(curvature):
    """84 sites on z = c (x^2 + y^2) with c = 1e-3 and exactly 0 (coplanar: slivers
    with circumradii ~1e3 times the diagonal), queries near and exactly in the plane.
    |exact - brute| <= 1e-9 (measured ~1e-14)."""
    rng = np.random.default_rng(6)
    xy = rng.uniform(-1, 1, (84, 2))
    p = np.c_[xy, curvature * (xy**2).sum(1)]
    sites = np.vstack([p, enclosing_cage(p)])
    q = np.vstack(
        [
            np.c_[rng.uniform(-1, 1, (15, 2)), rng.normal(scale=0.05, size=15)],
            np.c_[rng.uniform(-1, 1, (10, 2)), np.zeros(10)],
        ]
    )
    assert compare(sites, q) <= ORACLE_ATOL


@pytest.mark.slow
def test_bruteforce_near_the_hull():
    """Queries 1e-2, 1e-3 and 1e-4 of the diagonal inside hull facets of the face +
    cage set (huge new cells: their far vertices go like 1 / distance).
    |exact - brute| <= 1e-9; measured 1e-15, 5e-15 and 1e-10. Closer than that the
    reference itself loses digits (its pieces stop adding up to the cell to 1e-9)."""
    p = face_like(seed=1)
    sites = np.vstack([p, enclosing_cage(p)])
    hull = ConvexHull(sites)
    diag = np.linalg.norm(np.ptp(sites, axis=0))
    c = sites[hull.simplices[:4]].mean(axis=1)
    inward = -hull.equations[:4, :3]
    q = np.vstack([c + d * diag * inward for d in (1e-2, 1e-3, 1e-4)])
    assert compare(sites, q, box_scale=1e9) <= ORACLE_ATOL


@pytest.mark.slow
def test_bruteforce_grid_ties():
    """4x4x4 lattice (co-spherical octuples everywhere, flat tetrahedra in Qhull's
    output): cube centres, square centres, edge midpoints and random points."""
    t = np.arange(4.0)
    g = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(3)
    q = np.vstack(
        [
            [1.5, 1.5, 1.5],
            [1.5, 1.5, 1.0],
            [1.5, 1.0, 1.0],
            [0.5, 1.5, 2.5],
            [2.5, 2.0, 0.5],
            rng.random((10, 3)) * 3,
        ]
    )
    q = strictly_inside(g, q)
    assert compare(g, q) <= ORACLE_ATOL


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(4, 30))
@pytest.mark.slow
def test_bruteforce_hypothesis_symmetric_sets_in_an_exact_box(seed, n):
    """Mirror-symmetric random sites inside an exact (co-spherical) box: 3 random
    queries, one of them in the mirror plane. |exact - brute| <= 1e-9."""
    rng = np.random.default_rng(seed)
    half = rng.random((n, 3))
    sites = np.vstack(
        [half, half * [-1, 1, 1], [[x, y, z] for x in (-2, 2) for y in (-1, 2) for z in (-1, 2)]]
    )
    q = rng.random((3, 3)) * [2, 1, 1] - [1, 0, 0]
    q[0, 0] = 0.0
    assert compare(sites, strictly_inside(sites, q)) <= ORACLE_ATOL


@pytest.mark.parametrize(
    ("shape", "share"),
    [
        (np.vstack([np.eye(3), -np.eye(3)]), 1 / 6),
        (np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float), 1 / 8),
    ],
    ids=["octahedron", "cube"],
)
def test_centre_of_regular_solids(shape, share):
    """Analytic: by symmetry the centre of a regular octahedron (cube) takes 1/6
    (1/8) from each vertex, nothing from the cage (placed far enough that it is
    not a natural neighbour). All vertices are co-spherical with ties at x. 1e-13."""
    sites = np.vstack([shape, enclosing_cage(shape, margin=1.0)])
    W = S.sibson_coordinates(sites, np.zeros((1, 3))).toarray()[0]
    np.testing.assert_allclose(W[: len(shape)], share, atol=1e-13)
    assert np.abs(W[len(shape) :]).max() == 0.0


@pytest.mark.slow
def test_monte_carlo_sanity():
    """Nearest-site counting on 1.5M uniform samples around x (cKDTree; no Qhull):
    each coordinate agrees within 5 standard errors + 1e-3."""
    p = face_like(seed=1, mirror=True)
    sites = np.vstack([p, enclosing_cage(p)])
    rng = np.random.default_rng(5)
    x = p[10] * 1.01 + 0.01
    w = S.sibson_coordinates(sites, x[None]).toarray()[0]
    # The new cell lies within the distance of the farthest natural neighbour's
    # bisector vertices; 2x the farthest neighbour distance is a safe box.
    r = 2.0 * np.linalg.norm(sites[w > 0] - x, axis=1).max()
    y = x + (rng.random((1_500_000, 3)) * 2 - 1) * r
    tree_old = cKDTree(sites)
    d_old, lab = tree_old.query(y)
    mine = np.linalg.norm(y - x, axis=1) < d_old
    assert np.abs(y[mine] - x).max() < 0.95 * r  # the box holds the whole cell
    counts = np.bincount(lab[mine], minlength=len(sites))
    mc = counts / mine.sum()
    se = np.sqrt(mc * (1 - mc) / mine.sum())
    assert (np.abs(mc - w) <= 5 * se + 1e-3).all()


@pytest.mark.parametrize("mirror", [False, True])
def test_dual_volumes_rebuild_voronoi_cells(mirror):
    """The decomposition the method rests on: for each face point (bounded Voronoi
    cell, the cage around), the circumcentric dual volumes of its tetrahedra add up
    to its Voronoi cell volume from a half-space intersection, 1e-10 relative;
    with mirror=True, through flat tetrahedra."""
    p = face_like(seed=1, mirror=mirror)
    sites = np.vstack([p, enclosing_cage(p)])
    tri = S.triangulate(sites)
    tab = S._tables_for(sites, tri)[1]
    dual = np.zeros(len(sites))
    np.add.at(dual, tab.verts.ravel(), tab.tau.ravel())
    dual /= tab.scale**3
    assert not mirror or tab.flat.any()
    for i in range(len(p)):
        o = np.delete(sites, i, axis=0)
        hs = np.hstack([2 * (o - sites[i]), (sites[i] @ sites[i] - (o * o).sum(1))[:, None]])
        vol = ConvexHull(HalfspaceIntersection(hs, sites[i]).intersections).volume
        assert dual[i] == pytest.approx(vol, rel=1e-10)
