"""The steps behind ``sibson_coordinates_without`` for many subsets: Delaunay by insertion
into one base triangulation (``_sibson_kernel.insert_all``) and each row's reach (the
locality bound of the kernel), against independent oracles: brute-force empty spheres and
the hull's volume, Qhull's triangulation of each subset, and the Voronoi cell of the query
by half-space intersection."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull, HalfspaceIntersection

from workbench.geometry import _sibson_kernel as K
from workbench.geometry import sibson as S
from workbench.geometry.cage import enclosing_cage


def grid_case():
    """A 3x3x3 grid (co-spherical cubes everywhere: ties and flat tetrahedra) in a cage."""
    g = np.linspace(-1.0, 1.0, 3)
    inner = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    sites = np.vstack([inner, enclosing_cage(inner, margin=0.3)])
    return sites, len(inner)


def random_case(seed: int):
    rng = np.random.default_rng(seed)
    inner = rng.uniform(-1.0, 1.0, size=(20, 3))
    return np.vstack([inner, enclosing_cage(inner, margin=0.3)]), len(inner)


def subsets(k: int, m: int, seed: int, count: int = 12) -> np.ndarray:
    """(count, m) masks of kept sites: the last m - k (cage) always, inner ones at random."""
    rng = np.random.default_rng(seed)
    keep = np.ones((count, m), bool)
    keep[:, :k] = rng.random((count, k)) < 0.5
    keep[0, :k] = False  # the base itself
    keep[1, :k] = True  # everything inserted
    return keep


def built(sites, keep):
    centre, scale = S._frame(sites)
    pts = np.ascontiguousarray((sites - centre) * scale)
    base = S._base_triangulation(pts, keep)
    assert base is not None
    v0, n0, common = base
    extra = keep & ~common
    ptr = np.r_[0, np.cumsum(extra.sum(axis=1))].astype(np.int64)
    add = np.nonzero(extra)[1].astype(np.int64)
    return pts, K.insert_all(pts, v0, n0, ptr, add, S.FLAT_TOLERANCE, S.TIE_TOLERANCE)


@pytest.mark.parametrize("case", ["grid", "random0", "random1"])
def test_insertion_gives_a_delaunay_tiling_of_each_subset(case):
    sites, k = grid_case() if case == "grid" else random_case(int(case[-1]))
    keep = subsets(k, len(sites), seed=len(case))
    pts, (verts, neigh, start, ok) = built(sites, keep)
    assert ok.sum() >= len(keep) - 2  # co-spherical ties are no reason to refuse
    for g in np.flatnonzero(ok):
        T = verts[start[g]:start[g + 1]]
        kept = np.flatnonzero(keep[g])
        assert set(np.unique(T)) == set(kept)  # every site of the subset is a vertex
        P = pts[T]
        vol = np.abs(np.einsum("ij,ij->i", P[:, 1] - P[:, 0],
                               np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 0]))) / 6.0
        # no overlap and no gap: the volumes add up to the hull's
        assert vol.sum() == pytest.approx(ConvexHull(pts[kept]).volume, rel=1e-12)
        # empty circumspheres (brute force over every kept site), ties allowed
        solid = vol > 1e-9 * vol.max()
        A = 2.0 * (P[solid, 1:] - P[solid, :1])
        b = (P[solid, 1:] ** 2).sum(-1) - (P[solid, :1] ** 2).sum(-1)
        c = np.linalg.solve(A, b[..., None])[..., 0]
        r2 = ((P[solid, 0] - c) ** 2).sum(-1)
        d2 = ((pts[kept][None] - c[:, None]) ** 2).sum(-1)
        assert (d2 >= r2[:, None] * (1 - 1e-9)).all()


def test_a_point_outside_the_base_hull_is_refused():
    sites, k = random_case(3)
    centre, scale = S._frame(sites)
    pts = np.ascontiguousarray((sites - centre) * scale)
    inner = np.ones(len(sites), bool)
    inner[:k] = False  # the base: the cage
    v0, n0, _ = S._base_triangulation(pts, inner[None])
    outside = np.vstack([pts, pts.max(axis=0) * 1.5])
    _, _, start, ok = K.insert_all(outside, v0, n0, np.array([0, 1]), np.array([len(pts)]),
                                   S.FLAT_TOLERANCE, S.TIE_TOLERANCE)
    assert not ok[0] and start[1] == start[0]


@pytest.mark.parametrize("case", ["grid", "random2"])
def test_rows_by_insertion_equal_qhull_subsets(case):
    """The whole pass (insertion, shared tables, one kernel run) against one
    ``sibson_coordinates`` call per subset, on Qhull's triangulation of it."""
    sites, k = grid_case() if case == "grid" else random_case(2)
    keep = subsets(k, len(sites), seed=7)
    rng = np.random.default_rng(5)
    Q = rng.uniform(-0.9, 0.9, size=(150, 3))
    Q[:20] = sites[rng.integers(0, k, 20)] * 0.5  # on the grid's midpoints: more ties
    sub = rng.integers(0, len(keep), size=len(Q))
    left_out = [np.flatnonzero(~row) for row in keep]
    got = S.sibson_coordinates_without(sites, Q, left_out, sub).toarray()
    for g in range(len(keep)):
        rows = np.flatnonzero(sub == g)
        kept = np.flatnonzero(keep[g])
        want = np.zeros((len(rows), len(sites)))
        want[:, kept] = S.sibson_coordinates(sites[kept], Q[rows]).toarray()
        np.testing.assert_allclose(got[rows], want, rtol=0, atol=1e-12)


def test_reach_is_the_farthest_vertex_of_the_cell():
    """``reach`` against the Voronoi cell of the query among the sites and itself."""
    sites, k = random_case(4)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-0.8, 0.8, size=(25, 3))
    _, reach = S._stacked(sites, Q, np.ones((1, len(sites)), bool), np.zeros(len(Q), int),
                          False)
    for x, r in zip(Q, reach, strict=True):
        # |y - x| <= |y - p|  <=>  2 (p - x) . y + |x|^2 - |p|^2 <= 0
        hs = np.hstack([2.0 * (sites - x), (x @ x - (sites**2).sum(1))[:, None]])
        cell = HalfspaceIntersection(hs, x).intersections
        assert r == pytest.approx(np.linalg.norm(cell - x, axis=1).max(), rel=1e-9)


def test_sites_beyond_twice_the_reach_do_not_change_a_row():
    """The locality the reach states: adding sites farther than 2 reach leaves a row as
    it is (and a site just inside changes it)."""
    sites, k = random_case(6)
    x = np.array([[0.1, -0.2, 0.05]])
    row, reach = S._stacked(sites, x, np.ones((1, len(sites)), bool), np.zeros(1, int), False)
    r = float(reach[0])
    d = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    far = np.vstack([sites, x + 2.0001 * r * d])
    near = np.vstack([sites, x + 0.5 * r * d])
    a = S.sibson_coordinates(far, x).toarray()[0]
    assert a[-1] == 0.0
    np.testing.assert_allclose(a[:-1], row.toarray()[0], rtol=0, atol=1e-14)
    assert S.sibson_coordinates(near, x).toarray()[0, -1] > 0.0


def test_a_workers_single_thread_is_kept():
    """A sweep worker sets numba to one thread: the Sibson passes and the mesh walks use
    no more, and leave the caller's setting as it was (issue 12: no oversubscription)."""
    import threading

    import numba

    from workbench.geometry import regions

    sites, k = random_case(8)
    Q = np.random.default_rng(2).uniform(-0.5, 0.5, size=(40, 3))
    seen = {}

    def worker():
        numba.set_num_threads(1)
        seen["threads"] = S.kernel_threads()
        S.sibson_coordinates(sites, Q)
        A = regions.length_adjacency(*_strip())
        regions.edge_distance(np.zeros((A.shape[0], 3)), None, [0, 1], adjacency=A, workers=2)
        seen["after"] = numba.get_num_threads()

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert seen == {"threads": 1, "after": 1}
    before = numba.get_num_threads()
    S.sibson_coordinates(sites, Q)
    assert numba.get_num_threads() == before


def _strip():
    """A strip of 8 triangles."""
    V = np.array([[i, j, 0.0] for i in range(5) for j in range(2)])
    F = np.array([[2 * i, 2 * i + 2, 2 * i + 1] for i in range(4)]
                 + [[2 * i + 1, 2 * i + 2, 2 * i + 3] for i in range(4)])
    return V, F
