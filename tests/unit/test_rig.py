"""The rig on synthetic faces of known geometry (``slit_face``).

The method's own displacement (``untangle=False``) except in (a), which shows that the fold
guard keeps every FAP's motion of its point exact.

(a) every supported FAP moves its point along its axis by value x FAPU, exactly;
(b) model independence: two meshes of different resolution and connectivity move
    each feature point by the same amount in FAPU;
(c) lip and eyelid separation by topology;
(d) accessories: lower teeth with the jaw, eyeballs on their sphere, rigid head;
(e) viseme / expression frames equal their low-level values;
(f) smoothness at the region border.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from slit_face import EYE, skin_mesh, slit_face

from workbench import mpeg4
from workbench.animation.fap import ExpressionParam, VisemeParam, frame_from_values
from workbench.animation.motion import blend_expressions, blend_visemes
from workbench.animation.rig import build_rig, smoothstep
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry import regions
from workbench.model import FeaturePoint

AXES = {"left": (1, 0, 0), "right": (-1, 0, 0), "up": (0, 1, 0), "down": (0, -1, 0),
        "forward": (0, 0, 1)}
UPPER = ("2.2", "2.6", "2.7", "8.1", "8.5", "8.6")  # FAPs 4, 8, 9, 51, 55, 56
LOWER = ("2.3", "2.8", "2.9", "8.2", "8.7", "8.8")  # FAPs 5, 10, 11, 52, 57, 58


@pytest.fixture(scope="module")
def coarse():
    return build_rig(slit_face(3.0, "/", name="coarse"))


@pytest.fixture(scope="module")
def fine():
    return build_rig(slit_face(1.5, "alt", name="fine"))


def fapu_unit(rig, units):
    return rig.kinematics.fapu.unit(units)


def fp_vertex_positions(rig, posed):
    """Posed position of every bound feature point, by id."""
    return {k: posed[fp.part][fp.vertex] for k, fp in rig.model.feature_points.items()
            if fp.bound}


# -- (a) ------------------------------------------------------------------------------


def test_each_fap_moves_its_point_along_its_axis_by_value_times_fapu(coarse):
    m = coarse.model
    checked = []
    for f in mpeg4.faps()[2:]:
        if f.role != "moves" or f.fp is None or f.number not in coarse.kinematics.supported:
            continue
        for value in (137.0, -64.0):
            if f.direction == "U" and value < 0:
                continue
            posed = coarse.pose({f.number: value})
            fp = m.feature_point(f.fp)
            got = posed[fp.part][fp.vertex] - m.parts[fp.part].vertices[fp.vertex]
            want = value * fapu_unit(coarse, f.units) * np.array(AXES[f.positive_motion])
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
            # Every other feature point stays, except that the jaw FAPs move the chin
            # points and the tongue with 2.1, and a lip FAP alone moves the same point
            # of the other contour too (the lip pairs are completed).
            partner = {n: mpeg4.fap(n + 47).fp for n in range(4, 14)}
            partner.update({n + 47: mpeg4.fap(n).fp for n in range(4, 14)})
            for k, q in fp_vertex_positions(coarse, posed).items():
                if f.number in (3, 14, 15) and (k in ("2.10", "2.11", "2.12")
                                                or m.feature_point(k).part == "tongue"):
                    np.testing.assert_allclose(q - m.position(k), want, atol=1e-12)
                elif partner.get(f.number) == k:
                    np.testing.assert_allclose(q - m.position(k), want, atol=1e-12)
                elif k != f.fp:
                    np.testing.assert_array_equal(q, m.position(k))
        checked.append(f.number)
    assert len(checked) == 54


def test_feature_point_rows_are_unit_rows(coarse, fine):
    for rig in (coarse, fine):
        W = rig.W.tocsr()
        moving = rig.kinematics.basis.any(axis=(0, 2))
        for fp in rig.model.feature_points.values():
            if fp.part != "skin":
                continue
            row = W[fp.vertex].toarray().ravel()
            want = np.zeros(W.shape[1])
            j = rig.kinematics.index(fp.id)
            want[j] = 1.0 if moving[j] else 0.0
            np.testing.assert_array_equal(row, want)
        assert rig.row_error < 1e-9
        assert (W.data > 0).all()
        assert (np.asarray(W.sum(axis=1)).ravel() <= 1 + 1e-12).all()


# -- (b) ------------------------------------------------------------------------------


@settings(max_examples=15, deadline=None)
@given(st.dictionaries(st.sampled_from([3, 4, 5, 6, 12, 19, 21, 31, 37, 41, 51, 53, 59, 63,
                                        65, 67]),
                       st.integers(-300, 300), min_size=1, max_size=8))
def test_model_independence_same_faps_same_motion_in_fapu(coarse, fine, values):
    values = {k: abs(v) if mpeg4.fap(k).direction == "U" else v for k, v in values.items()}
    motions = []
    for rig in (coarse, fine):
        posed = rig.pose(values, untangle=False)
        moved = {}
        for k, fp in rig.model.feature_points.items():
            if fp.part != "skin":
                continue
            d = posed["skin"][fp.vertex] - rig.model.position(k)
            # Express each axis in the unit of the FAPs that act on it (x in MW or ES...):
            # any FAPU works as long as both models use the same one per point and axis.
            moved[k] = d
        motions.append(moved)
    for k in motions[0]:
        j = coarse.kinematics.index(k)
        given = np.flatnonzero(coarse.motion(values).values)  # lip pairs completed
        fapus = {mpeg4.fap(int(n)).units for n in given if coarse.kinematics.basis[n, j].any()}
        if not fapus:
            assert not motions[0][k].any() and not motions[1][k].any()
            continue
        unit = next(iter(fapus))
        if len(fapus) > 1:  # mixed units on one point: compare per FAP instead
            continue
        a = motions[0][k] / fapu_unit(coarse, unit)
        b = motions[1][k] / fapu_unit(fine, unit)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)


def test_model_independence_per_fap(coarse, fine):
    for f in mpeg4.faps()[2:]:
        if f.role != "moves" or f.fp is None:
            continue
        out = []
        for rig in (coarse, fine):
            fp = rig.model.feature_point(f.fp)
            posed = rig.pose({f.number: 250}, untangle=False)
            out.append((posed[fp.part][fp.vertex] - rig.model.position(f.fp))
                       / fapu_unit(rig, f.units))
        np.testing.assert_allclose(out[0], out[1], rtol=1e-12, atol=1e-12)
    assert coarse.model.skin.n_vertices * 3 < fine.model.skin.n_vertices


def vertex_areas(V, F):
    a = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    return np.bincount(F.ravel(), np.repeat(a / 3, 3), minlength=len(V))


@pytest.mark.parametrize("metric", ["length", "hops"])
def test_regions_are_comparable_across_resolution(coarse, fine, metric):
    """The same influence in square millimetres on a 3 mm and a 1.5 mm mesh.

    The integral of a point's weight over the skin (mm^2) agrees within 25 % between
    the 3 mm "/" mesh and the 1.5 mm alternating mesh (their edge paths zig-zag
    differently, by up to ~20 % in some directions); with hops the hop counts
    double while the regions keep their size.
    """
    rigs = (coarse, fine) if metric == "length" else (
        build_rig(coarse.model, metric="hops"), build_rig(fine.model, metric="hops"))
    for k in ("4.3", "5.3", "2.1"):
        dc, df = rigs[0].extents[k][0], rigs[1].extents[k][0]
        if metric == "hops":
            assert 1.7 < df / dc < 2.4  # the edge length halves
        else:
            assert dc == df == coarse.depth
        mass = [float(vertex_areas(r.model.skin.vertices, r.model.skin.faces) @ r.weights(k))
                for r in rigs]
        assert mass[0] == pytest.approx(mass[1], rel=0.25)


# -- (c) ------------------------------------------------------------------------------


@pytest.mark.parametrize("metric", ["length", "hops"])
@pytest.mark.parametrize("h,diagonal", [(3.0, "/"), (3.0, "\\"), (2.0, "alt"), (1.5, "alt")])
def test_upper_lip_faps_never_move_the_lower_lip_and_vice_versa(h, diagonal, metric, coarse,
                                                                 fine):
    known = {(3.0, "/", "length"): coarse, (1.5, "alt", "length"): fine}
    rig = known.get((h, diagonal, metric)) or build_rig(slit_face(h, diagonal), metric=metric)
    _, _, info = skin_mesh(h, diagonal)
    upper_values = {4: -200, 8: -200, 9: -200, 51: -200, 55: -200, 56: -200}
    lower_values = {5: -300, 10: -300, 11: -300, 52: -300, 57: -300, 58: -300}
    V0 = rig.model.skin.vertices
    up = rig.pose(upper_values, untangle=False)["skin"] - V0
    lo = rig.pose(lower_values, untangle=False)["skin"] - V0
    assert not up[info["lower_lip"]].any()
    assert not lo[info["upper_lip"]].any()
    assert np.abs(up[info["upper_lip"]]).max() > 0 and np.abs(lo[info["lower_lip"]]).max() > 0
    # Distance alone would not separate them: the two lips are a fraction of a mm apart.
    gap = np.linalg.norm(V0[info["upper"]] - V0[info["lower"]], axis=1).max()
    assert gap < 1.0 and rig.margin > 3 * gap


def test_eyelids_are_separated_too(fine):
    _, _, info = skin_mesh(1.5, "alt")
    V0 = fine.model.skin.vertices
    for side, top, bottom in (("l", 19, 21), ("r", 20, 22)):
        b = info["eye_border"][side]
        upper_lid, lower_lid = b[V0[b, 1] > EYE[1] + 1], b[V0[b, 1] < EYE[1] - 1]
        assert not (fine.pose({top: 500}, untangle=False)["skin"] - V0)[lower_lid].any()
        assert not (fine.pose({bottom: 500}, untangle=False)["skin"] - V0)[upper_lid].any()


# -- (d) ------------------------------------------------------------------------------


def test_lower_teeth_and_tongue_follow_the_jaw(coarse):
    values = {3: 400, 14: 60, 15: -100}
    posed = coarse.pose(values)
    m = coarse.model
    d_chin = posed["skin"][m.feature_point("2.1").vertex] - m.position("2.1")
    for name in ("teeth_lower", "tongue"):
        np.testing.assert_allclose(posed[name] - m.parts[name].vertices,
                                   np.broadcast_to(d_chin, posed[name].shape), atol=1e-12)
    assert posed["teeth_upper"] is m.parts["teeth_upper"].vertices  # untouched


def test_eyeball_rotation_keeps_the_pupil_on_the_sphere(coarse):
    m = coarse.model
    pivot = m.parts["eye_l"].pivot
    pupil = m.feature_point("3.5")
    for yaw, pitch in ((15000, 0), (0, -12000), (20000, 9000)):
        posed = coarse.pose({23: yaw, 25: pitch})
        p0 = m.parts["eye_l"].vertices[pupil.vertex] - pivot
        p1 = posed["eye_l"][pupil.vertex] - pivot
        assert np.linalg.norm(p1) == pytest.approx(np.linalg.norm(p0), rel=1e-12)
        # The gaze elevation and azimuth are the pitch and the yaw (R = R_yaw R_pitch).
        g = p1 / np.linalg.norm(p1)
        assert math.atan2(g[0], g[2]) == pytest.approx(yaw * 1e-5, abs=1e-9)
        assert math.asin(-g[1]) == pytest.approx(pitch * 1e-5, abs=1e-9)
        # The whole eyeball moved rigidly about its centre; the other eye did not move.
        d0 = np.linalg.norm(m.parts["eye_l"].vertices - pivot, axis=1)
        np.testing.assert_allclose(np.linalg.norm(posed["eye_l"] - pivot, axis=1), d0)
        assert posed["eye_r"] is m.parts["eye_r"].vertices


def test_pupil_dilation_grows_the_pupil_on_the_sphere(coarse):
    m = coarse.model
    eye = m.parts["eye_l"]
    irisd0 = coarse.kinematics.fapu.IRISD0
    posed = coarse.pose({29: 200})["eye_l"]
    r0 = np.linalg.norm(eye.vertices - eye.pivot, axis=1)
    np.testing.assert_allclose(np.linalg.norm(posed - eye.pivot, axis=1), r0, rtol=1e-12)
    gaze = np.array([0.0, 0.0, 1.0])

    def angle(P):
        d = P - eye.pivot
        return np.arccos(np.clip(d @ gaze / np.linalg.norm(d, axis=1), -1, 1))

    a0, a1 = angle(eye.vertices), angle(posed)
    R = 11.0
    pupil = a0 < math.asin(irisd0 / 6 / R)
    moved = a0 < math.asin(irisd0 / 2 / R)
    assert (a1[pupil & (a0 > 0)] > a0[pupil & (a0 > 0)]).all()  # the pupil grew
    np.testing.assert_array_equal(posed[~moved], eye.vertices[~moved])  # the rest stayed


def test_head_rotation_is_rigid_about_7_1(coarse):
    m = coarse.model
    posed = coarse.pose({48: 8000, 49: -12000, 50: 5000, 3: 200})
    c = m.position("7.1")
    R = coarse.motion({48: 8000, 49: -12000, 50: 5000}).head[:3, :3]
    local = coarse.pose({3: 200})
    for name in m.parts:
        np.testing.assert_allclose(posed[name], (local[name] - c) @ R.T + c, atol=1e-10)
    posed_model = coarse.deformed_model({48: 8000, 49: -12000, 50: 5000})
    np.testing.assert_allclose(posed_model.position("7.1"), c, atol=1e-12)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1)


def test_deformed_model_carries_the_pose(coarse):
    frame = frame_from_values({3: 300, 23: 10000, 31: 100})
    dm = coarse.deformed_model(frame)
    posed = coarse.pose(frame)
    for name, part in dm.parts.items():
        np.testing.assert_array_equal(part.vertices, posed[name])
    T = coarse.motion(frame).transforms["eye_l"]
    pivot = coarse.model.parts["eye_l"].pivot
    np.testing.assert_allclose(dm.parts["eye_l"].pivot, T[:3, :3] @ pivot + T[:3, 3])
    assert dm.position("4.1")[1] > coarse.model.position("4.1")[1]
    assert "posed" in dm.provenance.notes[-1]


# -- (e) ------------------------------------------------------------------------------


def test_high_level_frames_equal_their_low_level_values(coarse):
    frame = frame_from_values({31: 40}, viseme=VisemeParam(10, 1, 21),
                              expression=ExpressionParam(1, 42, 6, 21))
    values = blend_visemes(10, 1, 21) + blend_expressions(1, 42, 6, 21)
    values[31] += 40
    np.testing.assert_allclose(coarse.pose(frame)["skin"], coarse.pose(values)["skin"],
                               atol=1e-12)
    half = coarse.pose(frame_from_values({}, viseme=VisemeParam(10, 0, 0)))["skin"]
    np.testing.assert_array_equal(half, coarse.model.skin.vertices)  # blend 0 = select2 = sil


# -- (f) ------------------------------------------------------------------------------


def border_jumps(rig, fp_id):
    """Largest weight change across the region border and inside the region.

    Edges touching a feature-point vertex are left out: there the weight is pinned
    (1 at the point itself, 0 at the other points: the Lagrange property), which is a
    property of the interpolation, not of the border.
    """
    skin = rig.model.skin
    e = regions._edges(skin.faces)
    pinned = np.zeros(skin.n_vertices, dtype=bool)
    pinned[[fp.vertex for fp in rig.model.feature_points.values() if fp.part == "skin"]] = True
    e = e[~(pinned[e[:, 0]] | pinned[e[:, 1]])]
    w = rig.weights(fp_id)
    inside = w > 0
    cross = inside[e[:, 0]] != inside[e[:, 1]]
    both = inside[e[:, 0]] & inside[e[:, 1]]
    step = np.abs(w[e[:, 0]] - w[e[:, 1]])
    return step[cross].max(), step[both].max()


def test_border_is_smooth(fine):
    """Bound: across the region border the weight changes by less than 0.2 (of the
    feature point's displacement) and by less than 0.7 of the steepest change inside
    the region, so the border adds no step to the surface. Where a topological cell
    bounds the region (5.3, 9.3, 10.1, 8.5, 4.1 on this face), cutting the Sibson
    weights at the same border instead jumps by more than twice as much (4.3, whose
    region a cell bounds only near the eyelid: 1.5 times); 2.1 reaches no cell
    border, so its border is the natural-neighbour one, where the Sibson coordinate
    itself goes to zero continuously, and cutting changes it by a few per cent."""
    cut = build_rig(fine.model, border="cut")
    for k in ("2.1", "4.3", "5.3", "9.3", "10.1", "8.5", "4.1"):
        jump, inner = border_jumps(fine, k)
        jump_cut, _ = border_jumps(cut, k)
        assert jump < 0.2 and jump < 0.7 * inner, (k, jump, inner)
        if k == "2.1":
            assert jump_cut == pytest.approx(jump, rel=0.05), (k, jump_cut, jump)
        else:
            assert jump_cut > (1.5 if k == "4.3" else 2) * jump, (k, jump_cut, jump)


def face_gradients(V, F, U):
    """(m, 3, 3) gradient of the piecewise-linear field U on each triangle (in its plane)."""
    E = np.stack([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]], axis=2)
    dU = np.stack([U[F[:, 1]] - U[F[:, 0]], U[F[:, 2]] - U[F[:, 0]]], axis=2)
    return dU @ np.linalg.pinv(E)


def border_gradient_jump(rig, fp_id, fap):
    """Largest jump of the displacement gradient (per unit of the point's displacement,
    1/mm) between two triangles sharing an edge, across the region border of fp_id and
    inside it; triangles touching a feature point are left out (the Sibson cone)."""
    m = rig.model
    V, F = m.skin.vertices, m.skin.faces
    U = rig.pose({fap: 200}, head=False, untangle=False)["skin"] - V
    U /= np.linalg.norm(U[m.feature_point(fp_id).vertex])
    inside = rig.weights(fp_id) > 0
    whole, some = inside[F].all(axis=1), inside[F].any(axis=1)
    pinned = np.zeros(len(V), dtype=bool)
    pinned[[fp.vertex for fp in m.feature_points.values() if fp.part == "skin"]] = True
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fid = np.tile(np.arange(len(F)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, fid = key[order], fid[order]
    pair = (key[1:] == key[:-1]).all(axis=1)
    a, b = fid[:-1][pair], fid[1:][pair]
    ok = ~(pinned[F[a]].any(axis=1) | pinned[F[b]].any(axis=1))
    G = face_gradients(V, F, U)
    jump = np.linalg.norm(G[a] - G[b], axis=(1, 2))
    across = ok & ((whole[a] != whole[b]) | (some[a] != some[b]))
    return jump[across].max(), jump[ok & whole[a] & whole[b]].max()


def test_displacement_gradient_at_the_border_shrinks_with_the_mesh(fine):
    """C1 oracle: for a field with a continuous gradient, the gradient jump between
    neighbouring triangles is O(h) (it halves when the mesh spacing halves); a kink
    keeps it O(1) and a step makes it grow like 1/h. lift_l_cheek (5.3) and
    raise_l_m_eyebrow (4.3) at 200 on the 3 mm and 1.5 mm faces (same triangulation
    pattern): across the region border the jump falls below 0.6 of the coarse one and
    below the largest jump inside the region, while the Sibson weights cut at the
    same border make it grow (5.3: by more than 1.5 times)."""
    coarse_alt = build_rig(slit_face(3.0, "alt", name="coarse-alt"))
    for fp_id, fap in (("5.3", 41), ("4.3", 33)):
        j_fine, inside = border_gradient_jump(fine, fp_id, fap)
        j_coarse, _ = border_gradient_jump(coarse_alt, fp_id, fap)
        assert j_fine < 0.6 * j_coarse, (fp_id, j_fine, j_coarse)
        assert j_fine < inside, (fp_id, j_fine, inside)
    cut_fine = border_gradient_jump(build_rig(fine.model, border="cut"), "5.3", 41)[0]
    cut_coarse = border_gradient_jump(build_rig(coarse_alt.model, border="cut"), "5.3", 41)[0]
    assert cut_fine > 1.5 * cut_coarse, (cut_fine, cut_coarse)


def test_displacement_is_continuous_at_the_border(fine):
    """The same bound on displacements: lift the cheek by 300 ENS units."""
    d = 300 * fine.kinematics.fapu.unit("ENS")
    # the method's own field (W d): the fold guard repairs the fold this lift makes
    posed = fine.pose({41: 300}, untangle=False)["skin"]
    moved = np.linalg.norm(posed - fine.model.skin.vertices, axis=1)
    jump, _ = border_jumps(fine, "5.3")
    w = fine.weights("5.3")
    np.testing.assert_allclose(moved, w * d, rtol=1e-12, atol=1e-12)
    assert jump * d < 0.2 * d


def test_smoothstep():
    x = np.array([-1, 0, 0.25, 0.5, 1, 2])
    np.testing.assert_allclose(smoothstep(x), [0, 0, 0.15625, 0.5, 1, 1])


# -- parameters and errors ---------------------------------------------------------------


def test_explicit_depth_and_fapu_pairs(coarse):
    m = coarse.model
    r = build_rig(m, depth=("ENS", 0.5), margin=3.0)
    assert r.depth == pytest.approx(0.5 * coarse.kinematics.fapu.ENS0)
    assert r.margin == 3.0
    small = build_rig(m, depth=6.0)
    assert small.W.nnz < coarse.W.nnz
    with pytest.raises(WorkbenchError):
        build_rig(m, depth=-1.0)
    with pytest.raises(WorkbenchError):
        build_rig(m, border="soft")
    with pytest.raises(WorkbenchError):
        build_rig(m, metric="geodesic")


def test_missing_fapu_points_explicit_distances_and_unsupported_faps(coarse):
    m = coarse.model
    fps = [fp for fp in m.feature_points.values() if fp.id not in ("3.5", "3.6")]
    bare = m.replace(feature_points=fps)
    with pytest.raises(FeaturePointError, match="depth="):
        build_rig(bare, depth=("ES", 1.0))
    r = build_rig(bare, depth=30.0)
    assert 23 in r.kinematics.unsupported or 37 in r.kinematics.unsupported
    assert any("FAP 37" in n for n in r.notes)


def test_points_sharing_a_vertex_move_by_their_mean(coarse):
    m = coarse.model
    v = m.feature_point("8.3").vertex
    fps = [fp if fp.id != "2.4" else FeaturePoint("2.4", "skin", v)
           for fp in m.feature_points.values()]
    r = build_rig(m.replace(feature_points=fps))
    assert any("share skin vertex" in n for n in r.notes)
    posed = r.pose({6: 100, 53: 300})["skin"]
    d = posed[v] - m.skin.vertices[v]
    np.testing.assert_allclose(d, [200 * r.kinematics.fapu.unit("MW"), 0, 0], rtol=1e-12)


def test_weights_are_a_sparse_operator(coarse):
    assert sp.issparse(coarse.W) and coarse.W.shape == (coarse.model.skin.n_vertices,
                                                       len(coarse.kinematics.fp_ids))
    assert not coarse.weights("11.1").any()  # a point no FAP moves has no column
    assert coarse.region("2.1").sum() > 10


def test_compiled_pose_equals_the_sparse_product(coarse):
    """The fused kernel of pose() against the plain scipy expression."""
    # a brow FAP of the middle brow: the inner brows' (31, 32, 37, 38) and the lids' motions
    # get their weight corrections on top (workbench.animation.brows, .lids)
    m = coarse.motion({3: 250, 33: -80, 48: 7000, 49: -4000, 47: 20000, 44: 100})
    posed = coarse.pose(m)
    H = m.head
    V = coarse.model.skin.vertices + coarse.W @ m.displacement
    np.testing.assert_allclose(posed["skin"], V @ H[:3, :3].T + H[:3, 3], atol=1e-12)
    name, T = coarse.tongue
    J = H @ m.transforms[name]
    Vt = coarse.model.parts[name].vertices + T @ m.displacement
    np.testing.assert_allclose(posed[name], Vt @ J[:3, :3].T + J[:3, 3], atol=1e-12)
    local = coarse.pose(m, head=False)
    np.testing.assert_allclose(local["skin"], V, atol=1e-12)


def test_rig_of_a_model_whose_points_no_fap_moves():
    """Only hairline points (no FAP moves them): the rig builds, says so, and poses to neutral."""
    from synthetic import blob_model

    from workbench.model import FeaturePoint

    m = blob_model()
    V = m.skin.vertices
    top = [int(i) for i in np.argsort(-V[:, 1])[:3]]
    m = m.with_feature_points([FeaturePoint(f"11.{k + 1}", "skin", v) for k, v in enumerate(top)])
    rig = build_rig(m, depth=20.0, margin=5.0)
    assert any("no skin feature point is moved" in n for n in rig.notes)
    posed = rig.pose({"open_jaw": 500})
    np.testing.assert_array_equal(posed["skin"], V)


# -- real files on the generic faces ---------------------------------------------------


@pytest.fixture(scope="module")
def generic_rigs():
    from workbench.datasets import resolve_model

    return [build_rig(resolve_model(name)) for name in ("generic-a", "generic-b")]


def red_lower_lip(rig):
    """Skin vertices of the lower red lip between the inner and the outer contour.

    Between the middle and the halfway points (|x| < x(2.8)), strictly between the
    heights of the two lower contours at the middle (2.3 above, 8.2 below), in front.
    """
    V = rig.model.skin.vertices
    p = rig.model.position
    x = abs(p("2.8")[0])
    top, bottom = p("2.3")[1], p("8.2")[1]
    inside = (np.abs(V[:, 0]) < x) & (V[:, 1] < top - 0.3) & (V[:, 1] > bottom + 0.3)
    return np.flatnonzero(inside & (V[:, 2] > p("2.4")[2]))


def test_the_red_lower_lip_moves_as_a_whole(generic_rigs):
    """Both lower contours lowered together: the lip between them follows.

    The lower red lip lies in the 3-D Voronoi cell of the upper-lip point 2.6,
    0.3 mm above 2.8; masked by topology and renormalised, its weight fell to
    0.05-0.2 and the lip folded between its contours. With the masked sites left
    out of the diagram every vertex follows by at least half (most within 10 %).
    """
    for rig in generic_rigs:
        values = {5: -300, 10: -300, 11: -300, 52: -300, 57: -300, 58: -300}
        want = -300 * rig.kinematics.fapu.MNS0 / 1024
        rows = red_lower_lip(rig)
        assert len(rows) >= 8
        dy = rig.pose(values, untangle=False)["skin"][rows, 1] - rig.model.skin.vertices[rows, 1]
        assert dy.max() < 0.5 * want < 0, (rig.model.name, dy.max() / want)
        assert dy.min() > 1.1 * want, rig.model.name


def test_the_lower_lip_does_not_follow_open_jaw(generic_rigs):
    """open_jaw lowers the chin; the lip FAPs, not the jaw, set the mouth opening."""
    for rig in generic_rigs:
        D = rig.motion({3: 400}).displacement
        k = rig.kinematics
        assert D[k.index("2.1"), 1] < 0
        for fp in ("2.3", "2.8", "2.9", "8.2", "8.7", "8.8"):
            assert not D[k.index(fp)].any(), fp


def test_xface_joy_frame_75_smiles(third_party, generic_rigs):
    """Xface joy at its most active frame: corners up, lower lip whole, no fold."""
    from workbench.animation.fapfile import read_fap

    values = read_fap(third_party("xface", "joy.fap")).values_held()[75]
    assert values[12] == values[13] == values[59] == values[60] == 150
    for rig in generic_rigs:
        mns = rig.kinematics.fapu.MNS0 / 1024
        posed = rig.pose(values, head=False, untangle=False)["skin"]
        V = rig.model.skin.vertices
        for fp in ("2.4", "2.5", "8.3", "8.4"):
            v = rig.model.feature_point(fp).vertex
            assert (posed[v, 1] - V[v, 1]) / mns > 140, (rig.model.name, fp)
        rows = red_lower_lip(rig)
        dy = (posed[rows, 1] - V[rows, 1]) / mns
        assert dy.max() < -0.5 * 327, (rig.model.name, dy.max())
        # no skin triangle of the lips (inside the corners) turns over
        F = rig.model.skin.faces
        c = V[F].mean(axis=1)
        p = rig.model.position
        lips = ((np.abs(c[:, 0]) < p("2.4")[0] - 3) & (c[:, 1] < p("8.1")[1])
                & (c[:, 1] > p("8.2")[1]) & (c[:, 2] > p("2.4")[2]))
        F = F[lips]
        n0 = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        n1 = np.cross(posed[F[:, 1]] - posed[F[:, 0]], posed[F[:, 2]] - posed[F[:, 0]])
        assert ((n0 * n1).sum(axis=1) > 0).all(), rig.model.name


def test_vreng_surprise_moves_the_inner_lip_with_the_outer(third_party, generic_rigs):
    """VREng sends only outer-lip FAPs: the inner contour takes their values."""
    from workbench.animation.fapfile import read_fap

    values = read_fap(third_party("vreng", "surp.fap")).values_held()[13]
    assert not values[4:14].any() and values[52] == -997
    for rig in generic_rigs:
        D = rig.motion(values).displacement
        k = rig.kinematics
        for inner, outer in (("2.3", "8.2"), ("2.4", "8.3"), ("2.7", "8.6")):
            np.testing.assert_allclose(D[k.index(inner)], D[k.index(outer)], atol=1e-12)
        assert D[k.index("2.3"), 1] == pytest.approx(-997 * k.fapu.MNS0 / 1024)


def test_a_closed_slit_with_coincident_lips_rigs_and_keeps_the_lips_apart():
    """CANDIDE-3 style: the two lips' vertices coincide (gap 0), so 2.2/2.3, 2.6/2.8 and
    2.7/2.9 sit on one spot. Their Delaunay sites are set apart into their own sides; each
    FAP still moves its own point by exactly value x FAPU and topology keeps the lips apart."""
    m = slit_face(3.0, "/", gap=0.0)
    assert np.allclose(m.position("2.2"), m.position("2.3"))
    rig = build_rig(m)
    assert any("coincident vertices" in n for n in rig.notes)
    _, _, info = skin_mesh(3.0, "/", 0.0)
    V0 = m.skin.vertices
    mns = rig.kinematics.fapu.MNS0 / 1024
    for fap, fp, other in ((4, "2.2", "2.3"), (5, "2.3", "2.2")):
        d = rig.pose({fap: 200}, untangle=False)["skin"] - V0
        move = d[m.feature_point(fp).vertex]
        sign = -1.0 if fap == 4 else 1.0  # lower_t_midlip moves down, raise_b_midlip up
        np.testing.assert_allclose(move, [0.0, sign * 200 * mns, 0.0], atol=1e-12)
        assert not d[m.feature_point(other).vertex].any()
    up = rig.pose({4: -200, 8: -200, 9: -200}, untangle=False)["skin"] - V0
    lo = rig.pose({5: -300, 10: -300, 11: -300}, untangle=False)["skin"] - V0
    assert not up[info["lower_lip"]].any() and not lo[info["upper_lip"]].any()


def test_default_distances_fall_back_to_the_face_size_without_fapu():
    """Greta-like: no pupils, so no ES0. The default depth (1 ES0) becomes 0.165 of the
    face size, as on the generic faces, and the rig says so; asking for ES0 explicitly
    still fails, naming it."""
    from synthetic import blob_model

    from workbench.animation.rig import FAPU_PER_SIZE

    m = blob_model()  # one pupil only: ES0 is unmeasurable
    rig = build_rig(m)
    assert rig.depth == pytest.approx(FAPU_PER_SIZE["ES"] * m.size)
    assert any("ES0 cannot be measured" in n for n in rig.notes)
    with pytest.raises(FeaturePointError, match="ES0"):
        build_rig(m, depth=("ES", 1.0))
