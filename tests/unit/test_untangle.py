"""Untangling (workbench.geometry.untangle) against analytic oracles.

Oracle: an affine displacement is biharmonic, so when a deformation is affine
except for one vertex pushed across its neighbours, the biharmonic patch must
give back the affine map exactly (to 1e-9 of the grid size) and unfold it.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import ModelError
from workbench.geometry.topology import flipped_faces_against
from workbench.geometry.untangle import untangle


def _grid(n=15, size=14.0):
    u = np.linspace(0, size, n)
    X, Y = np.meshgrid(u, u)
    V = np.c_[X.ravel(), Y.ravel(), np.zeros(n * n)]
    F = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1
            F += [[a, b, d], [a, d, c]]
    return V, np.array(F)


def _affine(V):
    A = np.array([[1.2, 0.1, 0.0], [-0.1, 0.8, 0.0], [0.05, 0.02, 1.0]])
    return V @ A.T + [2.0, 1.0, 0.5]


def _folded():
    V, F = _grid()
    W = _affine(V)
    centre = 7 * 15 + 7
    W[centre] += [3.5, 0.0, 0.0]  # two grid steps: its triangles turn over
    fixed = np.zeros(len(V), bool)
    fixed[[0, 14, 210, 224, 3 * 15 + 3, 11 * 15 + 11]] = True  # corners and two "feature points"
    return V, F, W, fixed, centre


def test_a_pushed_vertex_goes_back_to_the_affine_map():
    V, F, W, fixed, centre = _folded()
    assert len(flipped_faces_against(V, W, F)) > 0
    out, rep = untangle(V, W, F, fixed)
    assert rep.flipped_before > 0 and rep.flipped_after == 0
    assert len(flipped_faces_against(V, out, F)) == 0
    np.testing.assert_allclose(out, _affine(V), atol=1e-9 * 14)
    assert rep.max_change == pytest.approx(3.5, rel=1e-9)
    np.testing.assert_array_equal(out[fixed], W[fixed])


def test_nothing_to_do_changes_nothing():
    V, F = _grid()
    W = _affine(V)
    out, rep = untangle(V, W, F, np.zeros(len(V), bool))
    np.testing.assert_array_equal(out, W)
    assert (rep.flipped_before, rep.flipped_after, rep.moved, rep.rounds) == (0, 0, 0, 0)


def test_a_fold_the_fixed_vertices_force_stays_and_is_counted():
    V, F = _grid()
    W = V.copy()
    a, b = 7 * 15 + 7, 7 * 15 + 8  # neighbours swapped and both pinned
    W[a], W[b] = V[b].copy(), V[a].copy()
    fixed = np.zeros(len(V), bool)
    fixed[[a, b]] = True
    out, rep = untangle(V, W, F, fixed, max_rounds=3)
    assert rep.flipped_after > 0
    assert rep.flipped_after == len(flipped_faces_against(V, out, F))
    assert rep.flipped_after <= rep.flipped_before
    np.testing.assert_array_equal(out[fixed], W[fixed])


def test_shape_errors():
    V, F = _grid(4)
    with pytest.raises(ModelError, match="matching"):
        untangle(V, V[:-1], F, np.zeros(len(V), bool))
