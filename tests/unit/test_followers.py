"""Parts resting on the skin follow it (issue 14.4): binding and carrying, against oracles."""

from __future__ import annotations

import numpy as np
import pytest
from grids import grid
from scipy.spatial.transform import Rotation

from workbench.animation.followers import (
    bind_to_skin,
    carry,
    carry_followers,
    followers,
    part_follows,
)
from workbench.model import FaceModel, Part


def _brute_closest(P, V, F):
    """Closest point on each triangle by dense barycentric sampling (slow, independent)."""
    u, v = np.meshgrid(np.linspace(0, 1, 81), np.linspace(0, 1, 81))
    keep = u + v <= 1
    B = np.c_[1 - u[keep] - v[keep], u[keep], v[keep]]
    S = np.einsum("sk,fkd->fsd", B, V[F]).reshape(-1, 3)
    d = np.linalg.norm(P[:, None] - S[None], axis=2)
    return d.min(axis=1)


def _face(lash_height: float = 0.05, follows=None):
    V, F = grid(9, 9)
    V = V + [0, 0, 0.0]
    V[:, 2] = 0.05 * (V[:, 0] - 4) ** 2  # a gently curved skin
    lash_v = np.array([[3.3, 4.2, 0.0], [4.1, 4.4, 0.0], [3.6, 5.1, 0.0]])
    lash_v[:, 2] = 0.05 * (lash_v[:, 0] - 4) ** 2 + lash_height
    skin = Part("skin", V, F, role="skin")
    lash = Part("lash", lash_v, [[0, 1, 2]], role="other", follows=follows)
    far = Part("cap", lash_v + [0, 0, 5.0], [[0, 1, 2]], role="hair")
    return FaceModel([skin, lash, far], name="t", units="mm")


def test_binding_finds_the_closest_skin_point():
    m = _face()
    b = bind_to_skin(m.skin, m.parts["lash"])
    np.testing.assert_allclose(b.distance, _brute_closest(m.parts["lash"].vertices,
                                                          m.skin.vertices, m.skin.faces),
                               atol=2e-3)
    np.testing.assert_allclose(b.bary.sum(1), 1.0)
    # the binding reproduces the neutral positions exactly
    np.testing.assert_allclose(carry(b, m.skin.vertices, m.skin.vertices, m.skin.faces),
                               m.parts["lash"].vertices, atol=1e-12)


def test_resting_parts_follow_and_far_or_rigid_ones_do_not():
    m = _face()
    assert [b.part for b in followers(m)] == ["lash"]
    assert part_follows(m) == {"skin": "feature points", "lash": "skin", "cap": "head"}
    rigid = _face(follows="rigid")
    assert followers(rigid) == ()
    forced = FaceModel([*_face().parts.values()][:2]
                       + [Part("cap", _face().parts["cap"].vertices, [[0, 1, 2]], role="hair",
                               follows="skin")])
    assert [b.part for b in followers(forced)] == ["lash", "cap"]


@pytest.mark.parametrize("seed", [0, 1])
def test_each_vertex_moves_as_the_skin_point_under_it(seed):
    """Oracle: an affine map of the skin moves every point of a triangle affinely, so a
    bound vertex moves by the map's displacement at its closest point."""
    m = _face()
    rng = np.random.default_rng(seed)
    A = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    t = rng.normal(size=3)
    V1 = m.skin.vertices @ A.T + t
    b = followers(m)[0]
    lash = m.parts["lash"].vertices
    c = lash - b.offset
    np.testing.assert_allclose(carry(b, m.skin.vertices, V1, m.skin.faces),
                               c @ A.T + t + b.offset, atol=1e-9)
    # the closest points are on the skin: at their distance from the lash
    np.testing.assert_allclose(np.linalg.norm(b.offset, axis=1), b.distance, atol=1e-9)


def test_local_deformation_moves_the_part_with_its_own_triangle_only():
    m = _face()
    V1 = m.skin.vertices.copy()
    lifted = np.flatnonzero(m.skin.vertices[:, 1] >= 7)  # far from the lash
    V1[lifted] += [0, 0, 3.0]
    posed = {"skin": V1, "lash": m.parts["lash"].vertices, "cap": m.parts["cap"].vertices}
    out = carry_followers(m, posed)
    np.testing.assert_allclose(out["lash"], m.parts["lash"].vertices, atol=1e-12)
    # a translation of the skin under the lash lifts it by as much
    V2 = m.skin.vertices + [0, 0, 1.5]
    out = carry_followers(m, {**posed, "skin": V2})
    np.testing.assert_allclose(out["lash"], m.parts["lash"].vertices + [0, 0, 1.5], atol=1e-12)
    assert out["cap"] is posed["cap"]


def test_head_transform_is_undone_before_and_redone_after():
    m = _face()
    H = np.eye(4)
    H[:3, :3] = Rotation.from_euler("y", 0.4).as_matrix()
    H[:3, 3] = [0.0, 1.0, 2.0]
    V = m.skin.vertices + [0, 0, 1.0]  # a lift in the head frame
    world = V @ H[:3, :3].T + H[:3, 3]
    out = carry_followers(m, {"skin": world}, H)
    want = (m.parts["lash"].vertices + [0, 0, 1.0]) @ H[:3, :3].T + H[:3, 3]
    np.testing.assert_allclose(out["lash"], want, atol=1e-9)
