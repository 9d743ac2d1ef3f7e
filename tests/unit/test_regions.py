"""Regions: edge depth vs a hand-written BFS, natural-neighbour masks, geodesics vs analytic."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay

from workbench.errors import ModelError, WorkbenchError
from workbench.geometry import regions


def random_mesh(seed: int, n: int, holes: int = 0):
    """A random planar Delaunay mesh lifted onto a bumpy height field, optionally with holes.

    Holes (faces removed around random centres) make the graph distance differ
    from the Euclidean one, which is what edge depth is for.
    """
    rng = np.random.default_rng(seed)
    P = rng.random((n, 2))
    F = Delaunay(P).simplices.astype(np.int64)
    for _ in range(holes):
        c = rng.random(2)
        centroid = P[F].mean(axis=1)
        F = F[np.linalg.norm(centroid - c, axis=1) > 0.12]
    V = np.column_stack([P, 0.2 * np.sin(5 * P[:, 0]) * np.cos(3 * P[:, 1])])
    return V, F


def bfs(F: np.ndarray, n: int, seed: int, max_depth: float) -> np.ndarray:
    """Oracle: breadth-first hop counts with a deque over an adjacency list."""
    nbrs: list[set[int]] = [set() for _ in range(n)]
    for a, b, c in F:
        for u, v in ((a, b), (b, c), (c, a)):
            if u != v:
                nbrs[u].add(v)
                nbrs[v].add(u)
    depth = np.full(n, np.inf)
    depth[seed] = 0
    queue = deque([seed])
    while queue:
        u = queue.popleft()
        if depth[u] >= max_depth:
            continue
        for v in nbrs[u]:
            if depth[v] == np.inf:
                depth[v] = depth[u] + 1
                queue.append(v)
    return depth


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(20, 300),
    holes=st.integers(0, 3),
    max_depth=st.one_of(st.integers(0, 12), st.just(np.inf)),
    data=st.data(),
)
def test_edge_depth_matches_hand_bfs(seed, n, holes, max_depth, data):
    V, F = random_mesh(seed, n, holes)
    seeds = data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=4))
    got = regions.edge_depth(F, n, seeds, max_depth)
    assert got.shape == (len(seeds), n)
    for row, s in zip(got, seeds, strict=True):
        np.testing.assert_array_equal(row, bfs(F, n, s, max_depth))
    region = regions.edge_depth_region(F, n, seeds[0], max_depth)
    np.testing.assert_array_equal(region, np.isfinite(bfs(F, n, seeds[0], max_depth)))
    nearest = regions.edge_depth_to_nearest(F, n, seeds, max_depth)
    np.testing.assert_array_equal(nearest, np.min([bfs(F, n, s, max_depth) for s in seeds], 0))


def test_adjacency_is_symmetric_unit_and_matches_libigl():
    import igl

    V, F = random_mesh(3, 200, holes=2)
    A = regions.vertex_adjacency(F, len(V))
    assert (A != A.T).nnz == 0
    assert A.diagonal().sum() == 0
    assert set(np.unique(A.data)) == {1.0}
    B = sp.csr_matrix(igl.adjacency_matrix(F), shape=A.shape)
    # libigl's matrix only has the referenced vertices; compare the patterns.
    assert ((A != 0) != (B != 0)).nnz == 0


def test_degenerate_faces_give_no_self_edges_and_isolated_vertices_are_unreached():
    F = np.array([[0, 1, 2], [2, 2, 3]])
    A = regions.vertex_adjacency(F, 5)
    assert A.diagonal().sum() == 0
    assert A[2, 3] == 1
    d = regions.edge_depth(F, 5, 0)[0]
    np.testing.assert_array_equal(d, [0, 1, 1, 2, np.inf])


def test_slit_makes_edge_depth_go_round_the_corner():
    # A 5 x 11 grid of unit quads whose faces between rows 2 and 3 are removed except
    # in the first and last column: a "mouth" slit. Across the slit the Euclidean
    # distance is 1 but the walk has to go round a corner.
    nx, ny = 11, 5
    grid = np.arange(ny * nx).reshape(ny, nx)
    faces = []
    for y in range(ny - 1):
        for x in range(nx - 1):
            if y == 2 and 0 < x < nx - 2:
                continue
            a, b, c, d = grid[y, x], grid[y, x + 1], grid[y + 1, x], grid[y + 1, x + 1]
            faces += [[a, b, d], [a, d, c]]
    F = np.array(faces)
    mid = nx // 2
    d = regions.edge_depth(F, ny * nx, grid[2, mid])[0]
    # along row 2 to column 1, up to row 3, back along row 3: 2 (mid - 1) + 1 hops
    assert d[grid[3, mid]] == 2 * (mid - 1) + 1
    assert d[grid[3, mid]] == bfs(F, ny * nx, grid[2, mid], np.inf)[grid[3, mid]]
    region = regions.edge_depth_region(F, ny * nx, grid[2, mid], 3)
    assert not region[grid[3, 2:nx - 2]].any()  # the far lip is out of reach


def test_natural_neighbour_and_influence_region():
    V, F = random_mesh(11, 120)
    n = len(V)
    rng = np.random.default_rng(0)
    W = sp.random(n, 5, density=0.3, random_state=rng, format="csr")
    W.data[::7] = 0.0  # stored zeros are not neighbours
    dense = W.toarray()
    for j in range(5):
        np.testing.assert_array_equal(regions.natural_neighbour_region(W, j), dense[:, j] > 0)
    got = regions.influence_region(F, n, 4, 3, W, 2)
    want = np.isfinite(bfs(F, n, 4, 3)) & (dense[:, 2] > 0)
    np.testing.assert_array_equal(got, want)
    with pytest.raises(WorkbenchError):
        regions.natural_neighbour_region(W, 5)
    with pytest.raises(WorkbenchError):
        regions.influence_region(F, n + 1, 0, 2, W, 0)


def test_bad_inputs_raise_named_errors():
    F = np.array([[0, 1, 2]])
    with pytest.raises(ModelError, match="face 0"):
        regions.vertex_adjacency(F, 2)
    with pytest.raises(WorkbenchError, match="seed vertex 7"):
        regions.edge_depth(F, 3, [0, 7])
    with pytest.raises(WorkbenchError, match="adjacency"):
        regions.edge_depth(None, 3, 0, adjacency=sp.eye(4))
    with pytest.raises(WorkbenchError, match="unknown geodesic method"):
        regions.geodesic_distance(np.eye(3), F, 0, method="fast")


def test_edge_lengths():
    V = np.array([[0, 0, 0], [3, 0, 0], [0, 4, 0], [9, 9, 9]], dtype=float)
    F = np.array([[0, 1, 2]])
    np.testing.assert_allclose(regions.vertex_edge_length(V, F), [3.5, 4.0, 4.5, 0.0])
    assert regions.mean_edge_length(V, F) == pytest.approx(4.0)


def unit_sphere(nsub: int):
    import pyvista as pv

    s = pv.Icosphere(radius=1.0, nsub=nsub)
    V = np.asarray(s.points, dtype=np.float64)
    V /= np.linalg.norm(V, axis=1)[:, None]
    return V, s.faces.reshape(-1, 4)[:, 1:].astype(np.int64)


@pytest.mark.slow
def test_geodesics_on_a_sphere_match_great_circles():
    """Heat and exact geodesics against the analytic great-circle distance.

    Tolerances (unit sphere, icosphere with 2562 vertices, mean edge 0.076):
    exact (MMP on the inscribed polyhedron) within 0.005 everywhere — the
    polyhedron is shorter than the sphere by O(edge^2); heat within 0.04
    everywhere and 1.5 % on average (the heat method is first-order accurate and
    least accurate at the antipode, where the gradient field is singular).
    """
    V, F = unit_sphere(4)
    for src in (0, 100, 2000):
        gc = np.arccos(np.clip(V @ V[src], -1.0, 1.0))
        exact = regions.geodesic_distance(V, F, src, "exact")
        heat = regions.geodesic_distance(V, F, src, "heat")
        assert exact[src] == 0.0 and heat[src] == pytest.approx(0.0, abs=1e-9)
        assert np.abs(exact - gc).max() < 0.005
        assert np.abs(heat - gc).max() < 0.04
        assert np.abs(heat - gc).mean() / gc.mean() < 0.015
        assert np.abs(heat - exact).max() < 0.04


def test_heat_geodesic_to_several_sources_is_the_minimum():
    V, F = unit_sphere(4)
    both = regions.geodesic_distance(V, F, [0, 1200])
    gc = np.minimum(*(np.arccos(np.clip(V @ V[s], -1, 1)) for s in (0, 1200)))
    # Where the two fronts meet the distance has a kink that the heat method rounds
    # off: larger error there than for one source, still small on average.
    assert np.abs(both - gc).max() < 0.08
    assert np.abs(both - gc).mean() / gc.mean() < 0.015
