"""The compiled bookkeeping of ``influence.exclude_masked_sites`` against the numpy code it
replaces and brute force: the threshold intervals and their sets straight from the sparse
entries (``_intervals``) against ``threshold_intervals`` on the dense factors and a loop,
the scatter of the recomputed entries into S's places (``_scatter_rows``) against a dense
table and bincount, and the bit-mask path of the whole step against its dense path (the
one pools of 63 sites or more take)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from test_rig_corners import exclude, exclusion_case

from workbench.animation import influence as steps


@pytest.mark.parametrize("seed", [0, 1])
def test_intervals_and_present_sets_against_the_dense_rule(seed):
    rng = np.random.default_rng(seed)
    F = rng.choice([0.0, 1.0, 0.25, 0.5, 0.75], size=(60, 5))
    F[:15] = rng.uniform(0, 1, size=(15, 5))
    F[20] = 0.0  # a row with no pool entry at all
    er, ej = np.nonzero(F > 0)
    ef = F[er, ej]
    by = np.lexsort((ef, er))
    member, t0, t1, present = steps._intervals(er[by], ej[by], ef[by], len(F))
    row, w0, w1 = steps.threshold_intervals(F)
    assert np.array_equal(member, row) and np.array_equal(t0, w0) and np.array_equal(t1, w1)
    bits = 1 << np.arange(F.shape[1])
    want = ((F[row] > w0[:, None]) * bits).sum(axis=1)  # in the diagram while f > t
    assert np.array_equal(present, want)


def test_scatter_rows_against_a_dense_table():
    """Each entry of G lands where S holds (its vertex, its column), weighted per row,
    split by the pool mask; the rest is dropped (oracle: dense position table, bincount)."""
    rng = np.random.default_rng(3)
    A = sp.random(40, 30, density=0.2, random_state=4, format="csc")
    A.sort_indices()
    pos = -np.ones(A.shape, np.int64)
    cols = np.repeat(np.arange(A.shape[1]), np.diff(A.indptr))
    pos[A.indices, cols] = np.arange(A.nnz)
    by_row = sp.csc_matrix((np.arange(A.nnz, dtype=float), A.indices, A.indptr),
                           shape=A.shape).tocsr()
    by_row.sort_indices()
    G = sp.random(70, 30, density=0.3, random_state=5, format="csr")  # rows: some vertex
    G.sort_indices()
    vertex = rng.integers(0, A.shape[0], G.shape[0])
    weight = rng.uniform(0.1, 1.0, G.shape[0])
    in_pool = rng.random(A.shape[1]) < 0.3
    extra, done = steps._scatter_rows(
        by_row.indptr.astype(np.int64), by_row.indices.astype(np.int64),
        by_row.data.astype(np.int64), G.indptr.astype(np.int64), G.indices.astype(np.int64),
        G.data, vertex.astype(np.int64), weight, in_pool)
    g_row = np.repeat(np.arange(G.shape[0]), np.diff(G.indptr))
    at = pos[vertex[g_row], G.indices]
    hit = at >= 0
    assert hit.any() and (~hit).any()
    d = (weight[g_row] * G.data)[hit]
    p = in_pool[G.indices[hit]]
    assert np.array_equal(extra, np.bincount(at[hit][~p], d[~p], minlength=A.nnz))
    assert np.array_equal(done, np.bincount(at[hit][p], d[p], minlength=A.nnz))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bit_masks_and_dense_sets_give_the_same_exclusion(seed, monkeypatch):
    sites, V, S, dense, f, site_moves, rows, w = exclusion_case(seed)
    fast = exclude(S, f, site_moves, sites, V)
    monkeypatch.setattr(steps, "_BITS", 0)
    slow = exclude(S, f, site_moves, sites, V)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


@pytest.mark.parametrize("metric", ["length", "hops"])
def test_distances_of_the_needed_sites_only_change_nothing(metric):
    """The sites :func:`distance_rows` leaves out (fixed, bounding no cell) are read by no
    later step: the cell rule and the border factors are the same without their rows."""
    from slit_face import slit_face

    from workbench.animation.motion import kinematics
    from workbench.animation.rig import moving_points

    m = slit_face(4.0, "alt", name="rows")
    kin = kinematics(m)
    moves = moving_points(kin)
    sites = steps.skin_sites(m, kin, 0.25, [])
    S = steps.natural_neighbours(sites, m.skin.vertices)
    need = steps.distance_rows(sites, kin, moves)
    assert need.any() and not need.all()
    V, F = m.skin.vertices, m.skin.faces
    args = (V, F, sites.vertex, 30.0, 4.0, metric, m.size)
    full = steps.surface_distances(*args)
    part = steps.surface_distances(*args, need)
    assert np.array_equal(part.h[need], full.h[need]) and np.isinf(part.h[~need]).all()
    a, b = steps.cell_rule(full, sites, kin, moves), steps.cell_rule(part, sites, kin, moves)
    mv = a.moves
    assert np.array_equal(a.spans[mv], b.spans[mv])
    for x in ("rival1", "rival2", "nearest"):
        assert np.array_equal(getattr(a, x), getattr(b, x))
    np.testing.assert_array_equal(steps.border_factors(S, full, a, "smooth"),
                                  steps.border_factors(S, part, b, "smooth"))
