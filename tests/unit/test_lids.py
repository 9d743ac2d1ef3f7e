"""Lids that shut without folding (issue 14): the weight correction and the margins' meeting.

Oracles: on a flat strip in the x-y plane a weight that rises along +y with slope ``s``
turns a triangle over under a drop ``D`` exactly when ``D * s > 1`` (the map
``y -> y - w(y) D`` stops increasing); the corrected weights are checked by moving the
vertices and computing the normals directly, not through the inequality they were
solved from.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from synthetic import grid_strip

from workbench.animation.lids import KEEP, correct_lids, lid_corrections, monotone_weights
from workbench.animation.motion import kinematics, motion
from workbench.geometry.topology import flipped_faces_against


def _strip(nx: int = 6, ny: int = 9, h: float = 1.0):
    return grid_strip(nx, ny, h)


def test_a_steep_ramp_folds_and_the_corrected_weights_do_not():
    V, F = _strip()
    ny_top = V[:, 1].max()
    # weight 0 at the bottom row, rising with slope 0.25 to 1 at the top of the ramp
    w = np.clip(V[:, 1] * 0.25 - 0.5 + 0.25, 0.0, 1.0)
    w[V[:, 1] < 1] = 0.0
    pinned = int(np.flatnonzero((V[:, 1] == ny_top) & (V[:, 0] == 0))[0])
    w[V[:, 1] == ny_top] = 1.0
    D = 6.0  # D * slope = 1.5 > 1: the ramp's triangles turn over
    d = np.array([0.0, -D, 0.0])
    assert len(flipped_faces_against(V, V + w[:, None] * d, F)) > 0
    free = w != 0
    free[pinned] = False
    fixed, unmet = monotone_weights(V, F, sp.identity(len(V), format="csr"), w, free, d)
    assert unmet == 0
    assert fixed[pinned] == w[pinned] and np.all(fixed[~free] == w[~free])
    # every triangle keeps at least KEEP of its orientation at every travel up to d
    n0 = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    for t in np.linspace(0.0, 1.0, 11):
        P = V + fixed[:, None] * (t * d)
        n1 = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
        assert np.all(np.einsum("ij,ij->i", n1, n0) >= KEEP * (n0 * n0).sum(1) - 1e-9)


def test_weights_that_do_not_fold_are_left_alone():
    V, F = _strip()
    w = np.clip(V[:, 1] / V[:, 1].max(), 0.0, 1.0)  # slope 1/8: D = 6 gives D * s = 0.75
    free = (w != 0) & (w != 1)
    fixed, unmet = monotone_weights(V, F, sp.identity(len(V), format="csr"), w, free,
                                    np.array([0.0, -6.0, 0.0]), keep=0.2)
    assert unmet == 0 and np.array_equal(fixed, w)


def test_a_follower_triangle_is_constrained_through_its_binding():
    # one triangle standing off the strip, its corners bound to strip vertices
    V, F = _strip(2, 3)
    n = len(V)
    P = np.concatenate([V, V[[0, 1, 4]] + [0.0, 0.0, 0.5]])
    M = sp.vstack([sp.identity(n, format="csr"),
                   sp.csr_matrix((np.ones(3), ([0, 1, 2], [0, 1, 4])), shape=(3, n))]).tocsr()
    T = np.array([[n, n + 1, n + 2]])
    w = np.array([0.0, 0.0, 0.2, 0.2, 1.0, 1.0])
    d = np.array([0.0, -4.0, 0.0])  # the follower's corners 0/1 stay, 2 (on vertex 4) drops 4
    free = np.array([False, False, True, True, False, False])
    fixed, unmet = monotone_weights(P, T, M, w, free, d)
    assert unmet == 0 and np.array_equal(fixed, w)  # vertex 4 is pinned: nothing to do
    w2 = np.array([0.0, 0.0, 0.2, 0.2, 1.0, 1.0])
    free2 = np.array([False, False, True, True, True, False])
    w2[4] = 0.9
    fixed2, unmet2 = monotone_weights(P, T, M, w2, free2, np.array([0.0, -8.0, 0.0]))
    Q = P + (M @ fixed2)[:, None] * [0.0, -8.0, 0.0]
    assert unmet2 == 0 and len(flipped_faces_against(P, Q, T)) == 0
    assert len(flipped_faces_against(P, P + (M @ w2)[:, None] * [0.0, -8.0, 0.0], T)) == 1


def test_lid_margins_stop_where_they_meet():
    from workbench.datasets import resolve_model

    m = resolve_model("generic-a")
    kin = kinematics(m)
    i, j = kin.index("3.1"), kin.index("3.3")
    g = kin.positions[i, 1] - kin.positions[j, 1]
    irisd = kin.unit[19]
    # within the opening: exactly the FAP
    D = motion(kin, {"close_t_l_eyelid": 300}).displacement
    assert D[i, 1] == pytest.approx(-300 * irisd, rel=1e-12)
    # far past it: the upper margin stops at the lower one's height
    D = motion(kin, {"close_t_l_eyelid": 5000}).displacement
    assert D[i, 1] == pytest.approx(-g, rel=1e-12) and D[j, 1] == 0
    # both moving: each at its own pace, a = 900 and b = 600 IRISD -> scaled by g / (a + b)
    D = motion(kin, {"close_t_l_eyelid": 900, "close_b_l_eyelid": 600}).displacement
    t = g / (1500 * irisd)
    assert D[i, 1] == pytest.approx(-900 * irisd * t, rel=1e-12)
    assert D[j, 1] == pytest.approx(600 * irisd * t, rel=1e-12)
    assert kin.positions[i, 1] + D[i, 1] == pytest.approx(kin.positions[j, 1] + D[j, 1])
    # the other eye is untouched
    assert not D[kin.index("3.2")].any() and not D[kin.index("3.4")].any()


def test_correct_lids_leaves_poses_without_lid_motion_alone():
    from workbench.animation.rig import build_rig
    from workbench.datasets import resolve_model

    rig = build_rig(resolve_model("generic-a"))
    assert {c.point for c in lid_corrections(rig)} <= {"3.1", "3.2", "3.3", "3.4"}
    m = rig.motion({"open_jaw": 300})
    posed = {k: np.array(v) for k, v in rig.pose(m, untangle=False).items()}
    assert correct_lids(rig, posed, m.displacement) is posed
