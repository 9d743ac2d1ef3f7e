"""Inner brows squeezed towards each other without folding (issue 14 item 8).

Oracles: on a flat strip two points' weights that overlap across the midline, each with
slope ``s`` there, move the midline's neighbours past each other under opposite squeezes
``D`` exactly when ``2 s D > 1``; the corrected weights are checked by moving the vertices
and computing the normals directly (:func:`flipped_faces_against`), not through the
inequalities they were solved from. On generic-b the count is the one of
``facewb pose --report`` (:func:`workbench.animation.quality.pose_changes`), and every
feature point still moves by exactly its FAP's displacement.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from synthetic import grid_strip

from workbench.animation.lids import KEEP, monotone_blocks
from workbench.geometry.topology import flipped_faces_against


def _strip(nx: int = 21, ny: int = 3):
    return grid_strip(nx, ny, x0=-(nx - 1) / 2)


def _squeezed(V, wl, wr, D):
    """Left point (at +x) moved by -D along x, right point (at -x) by +D."""
    out = V.copy()
    out[:, 0] += D * (wr - wl)
    return out


def test_opposite_squeezes_fold_overlapping_weights_and_the_pair_correction_does_not():
    V, F = _strip()
    x = V[:, 0]
    # 4.1-like point at x = +8, 4.2-like at x = -8; each weight falls linearly to 0 over
    # 10 units from its point, past the midline (slope 1/10 there): together the two
    # squeezes fold when 2 D / 10 > 1, each alone only when D / 10 > 1
    D = 6.0
    wl = np.clip((x + 2) / 10, 0, 1)
    wr = np.clip((2 - x) / 10, 0, 1)
    assert len(flipped_faces_against(V, _squeezed(V, wl, wr, D), F)) > 0  # 2 D / 10 > 1
    assert len(flipped_faces_against(V, _squeezed(V, wl, 0 * wr, D), F)) == 0  # alone: fine
    n = len(V)
    pl, pr = int(np.argmin(np.abs(x - 8) + V[:, 1])), int(np.argmin(np.abs(x + 8) + V[:, 1]))
    wl[x == 8], wr[x == -8] = 1.0, 1.0
    free = np.concatenate([(wl != 0) & (x != 8), (wr != 0) & (x != -8)])
    I, Z = sp.identity(n, format="csr"), sp.csr_matrix((n, n))
    d = np.array([[-D, 0.0, 0.0]])
    blocks = [(sp.hstack([I, Z]).tocsr(), d), (sp.hstack([Z, I]).tocsr(), -d),
              (sp.hstack([I, -I]).tocsr(), d)]
    fixed, unmet = monotone_blocks(V, F, blocks, np.concatenate([wl, wr]), free)
    assert unmet == 0
    fl, fr = fixed[:n], fixed[n:]
    assert fl[pl] == 1.0 and fr[pr] == 1.0  # the points keep their own motion
    assert np.all(fl[wl == 0] == 0) and np.all(fr[wr == 0] == 0)  # regions kept
    for t in np.linspace(0, 1, 11):  # every travel up to D, together and alone
        for a, b in ((fl, fr), (fl, 0 * fr), (0 * fl, fr)):
            P1 = _squeezed(V, a, b, t * D)
            assert len(flipped_faces_against(V, P1, F)) == 0
            e1, e2 = P1[F[:, 1]] - P1[F[:, 0]], P1[F[:, 2]] - P1[F[:, 0]]
            assert (np.cross(e1, e2)[:, 2] >= KEEP - 1e-9).all()  # unit-area triangles x2


@pytest.fixture(scope="module")
def generic_b_rig():
    from workbench.animation.rig import build_rig
    from workbench.datasets import resolve_model

    return build_rig(resolve_model("generic-b"))


def test_generic_b_squeezed_brows_fold_less_and_points_move_exactly(generic_b_rig):
    from workbench.animation.brows import brow_corrections
    from workbench.animation.motion import motion
    from workbench.animation.quality import pose_changes

    rig = generic_b_rig
    model, skin = rig.model, rig.model.skin
    frame = {"squeeze_l_eyebrow": 213, "squeeze_r_eyebrow": 213}  # VREng jag frame 46
    m = motion(rig.kinematics, frame)
    D = m.displacement
    uncorrected = skin.vertices + rig.W @ D
    before = len(flipped_faces_against(skin.vertices, uncorrected, skin.faces))
    posed = rig.pose(m, untangle=False)  # the correction itself, not the fold guard
    after = pose_changes(model, posed)[skin.name].flipped_triangles
    assert before > 50  # the mechanism: the two brows' weights overlap over the nose
    assert after <= before // 4
    fixes = brow_corrections(rig)
    assert {c.point for c in fixes} == {"4.1", "4.2"}
    # no feature point's vertex is corrected: every point moves by exactly its displacement
    fp_vertices = {int(fp.vertex) for fp in model.feature_points.values()
                   if fp.bound and fp.part == skin.name}
    for c in fixes:
        assert not fp_vertices & set(map(int, c.vertices))
    for fp in model.feature_points.values():
        if fp.bound and fp.part == skin.name and fp.id in rig.kinematics.fp_ids:
            j = rig.kinematics.index(fp.id)
            assert np.allclose(posed[skin.name][fp.vertex] - skin.vertices[fp.vertex], D[j],
                               atol=1e-9)


def test_generic_b_lowered_brows_fold_no_more(generic_b_rig):
    """The inner brows lowered by jag's 255 ENS (11 mm, within the lid's height below)."""
    from workbench.animation.brows import brow_corrections
    from workbench.animation.motion import motion
    from workbench.animation.quality import pose_changes

    rig = generic_b_rig
    model, skin = rig.model, rig.model.skin
    m = motion(rig.kinematics, {"raise_l_i_eyebrow": -255, "raise_r_i_eyebrow": -255})
    D = m.displacement
    before = len(flipped_faces_against(skin.vertices, skin.vertices + rig.W @ D, skin.faces))
    posed = rig.pose(m, untangle=False)  # the correction itself, not the fold guard
    assert before > 10
    assert pose_changes(model, posed)[skin.name].flipped_triangles == 0
    vertical = [c for c in brow_corrections(rig) if c.direction[1] == 1.0]
    assert {c.point for c in vertical} == {"4.1", "4.2"}
    for p in ("4.1", "4.2"):
        fp = model.feature_points[p]
        j = rig.kinematics.index(p)
        np.testing.assert_allclose(posed[skin.name][fp.vertex] - skin.vertices[fp.vertex],
                                   D[j], atol=1e-9)
