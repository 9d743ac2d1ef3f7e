"""`pose --report`'s measure (workbench.animation.quality): a rigid turn folds nothing, a
pushed-through vertex does, whatever the part's rotation."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.motion import rotation_matrix
from workbench.animation.quality import best_rotation, pose_changes
from workbench.datasets import resolve_model
from workbench.geometry.topology import flipped_faces_against


@pytest.fixture(scope="module")
def face():
    return resolve_model("generic-a")


def test_best_rotation_recovers_a_known_turn():
    rng = np.random.default_rng(4)
    V = rng.normal(size=(50, 3))
    R = rotation_matrix((0.3, -1.0, 0.5), 2.6)
    got = best_rotation(V, V @ R.T + [4.0, -2.0, 7.0])
    np.testing.assert_allclose(got, R, atol=1e-12)
    # a mirror image has no proper rotation onto it: the fit stays a rotation
    M = np.diag([-1.0, 1.0, 1.0])
    assert np.linalg.det(best_rotation(V, V @ M)) == pytest.approx(1.0)


def test_a_rigid_turn_past_90_degrees_flips_nothing(face):
    ball = face.part("eyeball_l")
    R = rotation_matrix((1.0, 0.0, 0.0), np.radians(148.0))  # interpolation_emot's pitch
    turned = (ball.vertices - ball.pivot) @ R.T + ball.pivot
    # the old measure (against the unturned neutral) called most of it flipped
    assert len(flipped_faces_against(ball.vertices, turned, ball.faces)) > ball.n_faces // 2
    ch = pose_changes(face, {ball.name: turned})[ball.name]
    assert ch.flipped_triangles == 0 and ch.moved_vertices == ball.n_vertices


def test_a_local_fold_is_found_even_when_the_head_turned(face):
    skin = face.skin
    V = skin.vertices.copy()
    # push the tip of the nose (9.3) through the skin behind it, then turn the whole head
    i = face.feature_point("9.3").vertex
    V[i] -= [0.0, 0.0, 30.0]
    want = len(flipped_faces_against(skin.vertices, V, skin.faces))
    assert want > 0
    R = rotation_matrix((0.0, 1.0, 0.0), np.radians(120.0))
    got = pose_changes(face, {skin.name: V @ R.T})[skin.name].flipped_triangles
    assert got == want
