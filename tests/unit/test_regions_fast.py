"""The compiled mesh walks of ``workbench.geometry.regions`` against the library code
they replace: ``edge_distance`` (Dijkstra, one search per seed) against scipy's
``csgraph.dijkstra``, bit for bit, at the limit too; ``mesh_edges`` against a sort and
unique."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

sys.path.insert(0, str(Path(__file__).resolve().parent))

from slit_face import slit_face  # noqa: E402

from workbench.errors import WorkbenchError  # noqa: E402
from workbench.geometry import regions  # noqa: E402


@pytest.mark.parametrize("queue", ["buckets", "heap"])
@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("limit", [np.inf, 12.0])
def test_equal_to_scipy_on_a_face(workers, limit, queue, monkeypatch):
    if queue == "heap":  # edges too uneven for the bucket ring
        monkeypatch.setattr(regions, "BUCKET_SPREAD", 0.0)
    model = slit_face(3.0, "alt")
    V, F = model.skin.vertices, model.skin.faces
    A = regions.length_adjacency(V, F)
    seeds = np.random.default_rng(0).choice(len(V), 9, replace=False)
    got = regions.edge_distance(V, None, seeds, limit, adjacency=A, workers=workers)
    want = dijkstra(A, directed=False, indices=seeds, limit=limit)
    assert np.array_equal(got, want)  # inf where beyond the limit, in both
    if np.isfinite(limit):
        assert np.isinf(got).any() and (got[np.isfinite(got)] <= limit).all()


@pytest.mark.parametrize("spread", [1000.0, 0.0])
def test_limit_is_inclusive_like_scipy(spread, monkeypatch):
    monkeypatch.setattr(regions, "BUCKET_SPREAD", spread)
    # a path 0-1-2 of lengths 1 and 2: limit 3 keeps vertex 2, a hair less drops it
    A = sp.csr_matrix(np.array([[0, 1.0, 0], [1.0, 0, 2.0], [0, 2.0, 0]]))
    V = np.zeros((3, 3))
    for limit in (3.0, np.nextafter(3.0, 0.0)):
        got = regions.edge_distance(V, None, [0], limit, adjacency=A)
        assert np.array_equal(got, dijkstra(A, directed=False, indices=[0], limit=limit))


def test_uneven_edges_and_ties_equal_scipy():
    """Random lengths over six orders of magnitude (heap) and lengths on a coarse grid, so
    that many paths tie (buckets), against scipy."""
    model = slit_face(3.0, "alt")
    A = regions.length_adjacency(model.skin.vertices, model.skin.faces).tocoo()
    rng = np.random.default_rng(2)
    seeds = rng.choice(A.shape[0], 5, replace=False)
    upper = A.row < A.col
    for lengths in (10.0 ** rng.uniform(-3, 3, upper.sum()),
                    rng.integers(1, 4, upper.sum()) * 0.25):
        B = sp.coo_matrix((lengths, (A.row[upper], A.col[upper])), shape=A.shape)
        B = (B + B.T).tocsr()
        got = regions.edge_distance(np.zeros((A.shape[0], 3)), None, seeds, adjacency=B)
        assert np.array_equal(got, dijkstra(B, directed=False, indices=seeds))


def test_one_sided_and_unequal_edges_read_as_undirected():
    A = sp.csr_matrix(np.array([[0, 1.0, 5.0, 0], [3.0, 0, 0, 0], [0, 0, 0, 0.5],
                                [0, 0, 0, 0]]))
    got = regions.edge_distance(np.zeros((4, 3)), None, [0, 3], adjacency=A)
    assert np.array_equal(got, dijkstra(A, directed=False, indices=[0, 3]))


def test_negative_lengths_are_refused():
    A = sp.csr_matrix(np.array([[0, -1.0], [-1.0, 0]]))
    with pytest.raises(WorkbenchError, match="non-negative"):
        regions.edge_distance(np.zeros((2, 3)), None, [0], adjacency=A)


def test_mesh_edges_equal_a_sort_and_unique():
    """The compiled edge list against the plain numpy construction (the previous one)."""
    F = slit_face(3.0, "alt").skin.faces.astype(np.int64).copy()
    F[7, 2] = F[7, 0]  # a degenerate face: its self-edge is dropped
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    e = e[e[:, 0] != e[:, 1]]
    want = np.unique(e, axis=0)
    got = regions.mesh_edges(F, int(F.max()) + 1)
    assert got.dtype == np.int64 and np.array_equal(got, want)
    assert regions.mesh_edges(F[:0], 5).shape == (0, 2)
