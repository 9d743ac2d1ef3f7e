"""Each step of the rig build (:mod:`workbench.animation.influence`) on its own, against an
independent oracle: brute force over the definitions, a hand-built case or a property
(linear precision) the result must have."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import Delaunay
from slit_face import slit_face

from workbench.animation import influence as steps
from workbench.animation.motion import kinematics
from workbench.animation.rig import moving_points
from workbench.geometry import regions


@pytest.fixture(scope="module")
def face():
    m = slit_face(4.0, "alt", name="steps")
    kin = kinematics(m)
    notes: list[str] = []
    sites = steps.skin_sites(m, kin, 0.25, notes)
    S = steps.natural_neighbours(sites, m.skin.vertices)
    return m, kin, sites, S


def test_sites_and_cage(face):
    m, kin, sites, _ = face
    V = m.skin.vertices
    on_skin = {fp.vertex for fp in m.feature_points.values() if fp.bound and fp.part == "skin"}
    assert sorted(on_skin) == sites.vertex.tolist()
    np.testing.assert_array_equal(sites.positions[:sites.k], V[sites.vertex])
    for v, owners in zip(sites.vertex, sites.owners, strict=True):
        assert {kin.fp_ids[c] for c in owners} == {
            fp.id for fp in m.feature_points.values() if fp.vertex == v and fp.part == "skin"}
    free = [fp.position for fp in m.feature_points.values() if not fp.bound]
    assert free and all(np.isclose(sites.positions[sites.k:], p).all(axis=1).any() for p in free)
    # the cage encloses every skin vertex: each lies in a tetrahedron of the sites
    assert (Delaunay(sites.positions).find_simplex(V) >= 0).all()


def test_coincident_lips_are_set_apart():
    m = slit_face(4.0, "/", gap=0.0)
    notes: list[str] = []
    sites = steps.skin_sites(m, kinematics(m), 0.25, notes)
    assert sites.twins and any("coincident vertices" in n for n in notes)
    P = sites.positions[:sites.k]
    d = np.linalg.norm(P[:, None] - P[None], axis=2) + np.eye(len(P))
    assert d.min() > 0


def dijkstra_by_hand(V, F, seed, hops: bool) -> np.ndarray:
    """Shortest paths over the mesh edges with a heap (the oracle of surface_distances)."""
    nbr: dict[int, set[int]] = {}
    for a, b, c in F:
        for i, j in ((a, b), (b, c), (c, a)):
            nbr.setdefault(int(i), set()).add(int(j))
            nbr.setdefault(int(j), set()).add(int(i))
    out = np.full(len(V), np.inf)
    out[seed] = 0.0
    heap = [(0.0, int(seed))]
    while heap:
        d, v = heapq.heappop(heap)
        if d > out[v]:
            continue
        for u in nbr.get(v, ()):
            e = d + (1.0 if hops else float(np.linalg.norm(V[u] - V[v])))
            if e < out[u]:
                out[u] = e
                heapq.heappush(heap, (e, u))
    return out


@pytest.mark.parametrize("metric", ["length", "hops"])
def test_edge_depth_region(face, metric):
    m, _, sites, _ = face
    V, F = m.skin.vertices, m.skin.faces
    depth, margin = 40.0, 5.0
    dist = steps.surface_distances(V, F, sites.vertex, depth, margin, metric, m.size)
    for s in (0, sites.k // 2, sites.k - 1):
        want = dijkstra_by_hand(V, F, sites.vertex[s], metric == "hops")
        limit = depth if metric == "length" else dist.local[s, 0]
        finite = want <= limit
        np.testing.assert_allclose(dist.h[s, finite], want[finite], rtol=1e-12)
    if metric == "hops":
        assert (dist.local >= 1).all() and dist.step == 1.0
    else:
        np.testing.assert_array_equal(dist.local, [[depth, margin]] * sites.k)


def test_edge_distances_shared_among_threads_are_the_same(face):
    m, _, sites, _ = face
    V, F = m.skin.vertices, m.skin.faces
    one = regions.edge_distance(V, F, sites.vertex, 40.0)
    np.testing.assert_array_equal(regions.edge_distance(V, F, sites.vertex, 40.0, workers=2), one)


def test_natural_neighbour_region_reproduces_the_vertices(face):
    m, _, sites, S = face
    V = m.skin.vertices
    np.testing.assert_allclose(np.asarray(S.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    np.testing.assert_allclose(S @ sites.positions, V, atol=1e-9 * m.size)
    assert (S.data > 0).all() and S.has_sorted_indices


def test_cell_rule_rival_is_the_nearest_other_competitor(face):
    m, kin, sites, _ = face
    V, F = m.skin.vertices, m.skin.faces
    dist = steps.surface_distances(V, F, sites.vertex, 60.0, 5.0, "length", m.size)
    moves = moving_points(kin)
    cells = steps.cell_rule(dist, sites, kin, moves)
    comp = [s for s, o in enumerate(sites.owners)
            if any(kin.fp_ids[c] in steps.COMPETITORS for c in o)]
    rows = np.arange(len(V))
    for s in range(sites.k):
        others = [c for c in comp if c != s]
        want = dist.h[others].min(axis=0) if others else np.full(len(V), np.inf)
        np.testing.assert_array_equal(cells.rival(np.full(len(V), s), rows), want)
    # margins: capped near a corner, never above the band, inner taper at most the margin
    d_j, m_j, inner, band = cells.spans.T
    assert (m_j <= band).all() and (inner <= band).all() and (m_j > 0).all()
    junction = [s for s, o in enumerate(sites.owners)
                if any(kin.fp_ids[c] in steps.JUNCTIONS for c in o)]
    assert np.array_equal(m_j[junction], band[junction])  # a corner is never capped


def test_border_factors_follow_the_rule(face):
    m, kin, sites, S = face
    V, F = m.skin.vertices, m.skin.faces
    dist = steps.surface_distances(V, F, sites.vertex, 60.0, 5.0, "length", m.size)
    cells = steps.cell_rule(dist, sites, kin, moving_points(kin))
    f = steps.border_factors(S, dist, cells, "smooth")
    cut = steps.border_factors(S, dist, cells, "cut")
    comp = [s for s, o in enumerate(sites.owners)
            if any(kin.fp_ids[c] in steps.COMPETITORS for c in o)]
    C = S.tocoo()  # same entry order as the CSC data
    col = np.repeat(np.arange(S.shape[1]), np.diff(S.indptr))
    assert np.array_equal(C.col, col)
    for p in range(0, S.nnz, 7):
        v, s = int(S.indices[p]), int(col[p])
        if s >= sites.k or not cells.moves[s]:
            assert f[p] == 1.0 and cut[p] == 1.0
            continue
        d_j, m_j, inner, band = cells.spans[s]
        hj = dist.h[s, v]
        hc = min((dist.h[c, v] for c in comp if c != s), default=np.inf)
        beyond = 0.5 * (hj - hc) if np.isfinite(hj) else np.inf
        inside = hj < d_j and beyond < m_j
        psi = steps.smoothstep
        want = (float(psi(np.array((d_j - hj) / band)) * psi(np.array((m_j - beyond)
                                                                        / (m_j + inner))))
                if inside else 0.0)
        assert f[p] == pytest.approx(want, abs=1e-15)
        assert cut[p] == (1.0 if inside else 0.0)


def test_threshold_intervals_against_a_loop():
    rng = np.random.default_rng(5)
    F = rng.choice([0.0, 1.0, 0.25, 0.5, 0.75], size=(50, 4))
    F[:10] = rng.uniform(0, 1, size=(10, 4))
    row, t0, t1 = steps.threshold_intervals(F)
    want = []
    for i, f in enumerate(F):
        cuts = np.unique(np.concatenate([[0.0], f[(f > 0) & (f < 1)], [1.0]]))
        want += [(i, a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    assert list(zip(row.tolist(), t0.tolist(), t1.tolist(), strict=True)) == want
    assert np.bincount(row, t1 - t0) == pytest.approx(np.ones(len(F)))


def hand_case():
    """Four vertices, two feature-point sites (on vertices 2 and 3; one moving, one fixed)
    and two cage sites."""
    dense = np.array([[0.6, 0.0, 0.3, 0.1],
                      [0.2, 0.5, 0.2, 0.1],
                      [1.0, 0.0, 0.0, 0.0],
                      [0.0, 1.0, 0.0, 0.0]])
    S = sp.csc_matrix(dense)
    S.sort_indices()
    sites = steps.Sites(vertex=np.array([2, 3]), owners=((0,), (1, 2)),
                        positions=np.zeros((4, 3)), twins=())
    return dense, S, sites


def test_masked_weights_and_the_operator_by_hand():
    dense, S, sites = hand_case()
    col = np.repeat(np.arange(4), np.diff(S.indptr))
    fac = np.where(col == 0, 0.5, 1.0)  # site 0 moves, with factor 0.5 everywhere
    fac[(col == 0) & (S.indices == 2)] = 1.0  # ... and 1 on its own vertex
    done = np.zeros(S.nnz)
    done[(col == 2) & (S.indices == 0)] = 0.05  # as if the exclusion had masked it
    w = steps.masked_weights(S, S.data, done, fac, 2, np.array([True, False]))
    Wd = sp.csc_matrix((w, S.indices, S.indptr), shape=S.shape).toarray()
    want = dense.copy()
    want[:2, 0] *= 0.5
    # columns >= k are not feature-point sites: neither masked nor given done weight
    np.testing.assert_allclose(Wd, want)
    fp_moves = np.array([True, False, True])  # point 1 (on site 1) does not move
    W, err = steps.skin_operator(S, S.data, w, sites, fp_moves, 3, "hand")
    # vertex 0: total = cage 0.3 + 0.1 + site 0's 0.3 (site 1 holds nothing) = 0.7
    # vertex 1: total = 0.3 + 0.1 + 0.5 (site 1, fixed) = 0.9 ... at least the floor 0.5
    got = W.toarray()
    np.testing.assert_allclose(got[0], [0.3 / 0.7, 0.0, 0.0])
    # site 1 is shared by points 1 and 2: half each, and point 1 does not move
    np.testing.assert_allclose(got[1], [0.1 / 0.9, 0.0, 0.5 / 0.9 / 2])
    np.testing.assert_allclose(got[2], [1.0, 0.0, 0.0])  # the unit row of site 0's vertex
    np.testing.assert_allclose(got[3], [0.0, 0.0, 0.5])  # site 1's: shared, point 1 still
    assert err == pytest.approx(0.0, abs=1e-15)


def test_a_bad_feature_point_row_is_refused():
    dense, S, sites = hand_case()
    sites = steps.Sites(vertex=np.array([1, 3]), owners=((0,), (1, 2)),
                        positions=np.zeros((4, 3)), twins=())
    with pytest.raises(steps.WorkbenchError, match="unit"):
        steps.skin_operator(S, S.data, S.data, sites, np.array([True, True, True]), 3, "bad")


def test_mesh_edges_are_the_unique_sorted_pairs():
    m = slit_face(4.0, "alt")
    F = m.skin.faces
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    want = np.unique(e[e[:, 0] != e[:, 1]], axis=0)
    np.testing.assert_array_equal(regions.mesh_edges(F, m.skin.n_vertices), want)
    A = regions.vertex_adjacency(F, m.skin.n_vertices)
    assert A.nnz == 2 * len(want)
