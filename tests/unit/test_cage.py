"""The enclosing cage and the rules that move it (workbench.geometry.cage)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, Delaunay
from scipy.spatial.transform import Rotation

from workbench.errors import WorkbenchError
from workbench.geometry import sibson as S
from workbench.geometry.cage import enclosing_cage, fit_affine, fit_similarity, move_cage


def head_like(n: int = 2000, seed: int = 0) -> np.ndarray:
    """A head-sized ellipsoid surface in mm, off-centre (like a real model)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    return u * [75.0, 110.0, 95.0] + [3.0, 160.0, -20.0]


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    aspect=st.tuples(*[st.floats(0.05, 20.0)] * 3),
    margin=st.floats(0.01, 1.0),
    divisions=st.integers(1, 4),
)
def test_every_point_is_inside_with_the_margin(seed, aspect, margin, divisions):
    """Each input point is at least margin * diagonal inside the cage's hull (the
    hull contains the grown box), up to 1e-9 relative rounding."""
    p = np.random.default_rng(seed).random((50, 3)) * aspect
    cage = enclosing_cage(p, margin, divisions=divisions)
    diag = np.linalg.norm(np.ptp(p, axis=0))
    eq = ConvexHull(cage).equations
    depth = -(p @ eq[:, :3].T + eq[:, 3]).max(axis=1)
    assert depth.min() >= margin * diag * (1 - 1e-9)


@pytest.mark.parametrize("divisions", [1, 2, 3, 4])
def test_count_determinism_and_placement(divisions):
    p = head_like()
    cage = enclosing_cage(p, 0.25, divisions=divisions)
    assert cage.shape == ((divisions + 1) ** 3 - (divisions - 1) ** 3, 3)
    np.testing.assert_array_equal(cage, enclosing_cage(p, 0.25, divisions=divisions))
    # On or outside the grown box, at most (1 + jitter) times as far from its centre.
    diag = np.linalg.norm(np.ptp(p, axis=0))
    lo, hi = p.min(0) - 0.25 * diag, p.max(0) + 0.25 * diag
    c = 0.5 * (lo + hi)
    outside = ((cage <= lo + 1e-9) | (cage >= hi - 1e-9)).any(axis=1)
    assert outside.all()
    assert (np.abs(cage - c) <= 1.1 * (hi - c) + 1e-9).all()


@pytest.mark.parametrize("divisions", [1, 2, 3])
@pytest.mark.parametrize("aspect", [(1, 1, 1), (1, 1.5, 1.3), (3, 1, 0.2)])
def test_cage_has_no_cospherical_degeneracy(divisions, aspect):
    """With the default jitter the cage's own Delaunay tetrahedralisation has no flat
    tetrahedron (6V / L^3 >= 1e-6, far above sibson.FLAT_TOLERANCE = 1e-8) and no
    near-tie: every other cage point has power >= 1e-6 L^2 with respect to each
    circumsphere. With jitter=0 (the exact lattice) flat tetrahedra or exact ties appear
    (the reason for the jitter)."""

    def quality(cage):
        tri = Delaunay(cage)
        V = cage[tri.simplices]
        a, b, c = V[:, 1] - V[:, 0], V[:, 2] - V[:, 0], V[:, 3] - V[:, 0]
        det = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
        L = np.max(
            [np.linalg.norm(V[:, i] - V[:, j], axis=1) for i in range(4) for j in range(i)], axis=0
        )
        flat = (det / L**3).min()
        A = 2 * np.stack([a, b, c], axis=1)
        rhs = np.stack([(V[:, k] ** 2).sum(1) - (V[:, 0] ** 2).sum(1) for k in (1, 2, 3)], 1)
        ok = det / L**3 > 1e-12
        cc = np.linalg.solve(A[ok], rhs[ok][..., None])[..., 0]
        r2 = ((V[ok, 0] - cc) ** 2).sum(1)
        power = ((cage[None] - cc[:, None]) ** 2).sum(2) - r2[:, None]
        power[np.arange(ok.sum())[:, None], tri.simplices[ok]] = np.inf
        return flat, (power / L[ok, None] ** 2).min()

    p = np.random.default_rng(1).random((30, 3)) * aspect
    flat, gap = quality(enclosing_cage(p, divisions=divisions))
    assert flat >= 1e-6
    assert gap >= 1e-6
    flat0, gap0 = quality(enclosing_cage(p, divisions=divisions, jitter=0.0))
    assert flat0 < 1e-12 or abs(gap0) < 1e-12


def test_cage_makes_every_vertex_a_valid_query():
    """Feature points on the face plus the cage: every head vertex (most outside the
    feature points' hull) gets Sibson coordinates with linear precision 1e-9 mm."""
    head = head_like()
    front = head[head[:, 2] > 30.0]
    fps = front[np.random.default_rng(2).choice(len(front), 84, replace=False)]
    sites = np.vstack([fps, enclosing_cage(np.vstack([head, fps]))])
    W = S.sibson_coordinates(sites, head)
    assert np.abs(W @ sites - head).max() <= 1e-9
    with pytest.raises(WorkbenchError, match="not strictly inside"):
        S.sibson_coordinates(fps, head)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"margin": 0.0}, "margin"),
        ({"divisions": 0}, "divisions"),
        ({"divisions": 1.5}, "divisions"),
        ({"jitter": 1.0}, "jitter"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(WorkbenchError, match=match):
        enclosing_cage(head_like(10), **kwargs)


def test_bad_points():
    with pytest.raises(WorkbenchError, match="coincide"):
        enclosing_cage(np.ones((5, 3)))
    with pytest.raises(WorkbenchError, match="at least one"):
        enclosing_cage(np.zeros((0, 3)))
    with pytest.raises(WorkbenchError, match=r"\(n, 3\)"):
        enclosing_cage(np.zeros((4, 2)))
    with pytest.raises(WorkbenchError, match="non-finite"):
        enclosing_cage(np.array([[0.0, 0, 0], [np.nan, 1, 1]]))


# -- fits ------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.1, 10.0))
def test_similarity_recovers_a_known_transform(seed, scale):
    """Noise-free data: s, R, t recovered to 1e-9 (relative), R proper."""
    rng = np.random.default_rng(seed)
    src = rng.normal(size=(20, 3)) * 50
    R = Rotation.random(random_state=seed).as_matrix()
    t = rng.normal(size=3) * 100
    sim = fit_similarity(src, scale * src @ R.T + t)
    assert sim.scale == pytest.approx(scale, rel=1e-9)
    np.testing.assert_allclose(sim.rotation, R, atol=1e-9)
    np.testing.assert_allclose(sim.translation, t, atol=1e-7 * (1 + scale) * 100)
    assert np.linalg.det(sim.rotation) == pytest.approx(1.0)


def test_similarity_rotation_matches_kabsch_from_scipy():
    """Second library: with noise, the rotation equals scipy's Rotation.align_vectors
    (Kabsch) on the centred point sets, 1e-9; a mirrored target still gives det +1."""
    rng = np.random.default_rng(3)
    src = rng.normal(size=(30, 3))
    dst = 2.0 * src @ Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_matrix().T
    dst += 0.05 * rng.normal(size=dst.shape) + [1, 2, 3]
    sim = fit_similarity(src, dst)
    ref, _ = Rotation.align_vectors(dst - dst.mean(0), src - src.mean(0))
    np.testing.assert_allclose(sim.rotation, ref.as_matrix(), atol=1e-9)
    mirrored = fit_similarity(src, src * [-1, 1, 1])
    assert np.linalg.det(mirrored.rotation) == pytest.approx(1.0)


def test_affine_recovers_a_known_map():
    rng = np.random.default_rng(4)
    src = rng.normal(size=(12, 3))
    A = rng.normal(size=(3, 3)) + 3 * np.eye(3)
    t = rng.normal(size=3)
    A2, t2 = fit_affine(src, src @ A.T + t)
    np.testing.assert_allclose(A2, A, atol=1e-10)
    np.testing.assert_allclose(t2, t, atol=1e-10)


def test_fits_refuse_degenerate_input():
    line = np.c_[np.arange(5.0), np.zeros(5), np.zeros(5)]
    plane = np.c_[np.random.default_rng(0).random((6, 2)), np.zeros(6)]
    with pytest.raises(WorkbenchError, match="collinear"):
        fit_similarity(line, line)
    with pytest.raises(WorkbenchError, match="at least 3"):
        fit_similarity(line[:2], line[:2])
    with pytest.raises(WorkbenchError, match="coplanar"):
        fit_affine(plane, plane)
    with pytest.raises(WorkbenchError, match="at least 4"):
        fit_affine(plane[:3], plane[:3])
    with pytest.raises(WorkbenchError, match="shapes differ"):
        fit_similarity(plane, plane[:5])


def test_move_cage_rules():
    rng = np.random.default_rng(5)
    src = rng.normal(size=(84, 3)) * 40
    R = Rotation.from_euler("y", 0.2).as_matrix()
    dst = 1.1 * src @ R.T + [5.0, 0, 0]
    cage = enclosing_cage(src)
    fixed = move_cage(cage, src, dst)
    np.testing.assert_array_equal(fixed, cage)
    assert fixed is not cage
    moved = 1.1 * cage @ R.T + [5.0, 0, 0]
    np.testing.assert_allclose(move_cage(cage, src, dst, "similarity"), moved)
    np.testing.assert_allclose(move_cage(cage, src, dst, "affine"), moved)
    with pytest.raises(WorkbenchError, match="rule"):
        move_cage(cage, src, dst, "rigid")
    with pytest.raises(WorkbenchError, match="shapes differ"):
        move_cage(cage, src, dst[:3])
