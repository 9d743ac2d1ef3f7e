"""FAP arithmetic: directions, units, rotations, jaw, tongue, visemes and expressions.

Oracles: FAPU base distances measured by hand from the model's points, rotation
matrices written out element by element, and the library CSVs read with the
``csv`` module (not through the loader).
"""

from __future__ import annotations

import csv
import math
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from slit_face import slit_face

from workbench import mpeg4
from workbench.animation.fap import ExpressionParam, VisemeParam, frame_from_values
from workbench.animation.motion import (
    blend_expressions,
    blend_visemes,
    complete_lip_pairs,
    frame_values,
    kinematics,
    motion,
    rotation_matrix,
)
from workbench.errors import WorkbenchError

AXES = {"left": (1, 0, 0), "right": (-1, 0, 0), "up": (0, 1, 0), "down": (0, -1, 0),
        "forward": (0, 0, 1)}


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.fixture(scope="module")
def model():
    return slit_face(3.0)


@pytest.fixture(scope="module")
def kin(model):
    return kinematics(model)


def hand_units(model):
    """Size of one unit of each FAPU, measured by hand (model units)."""
    p = model.position
    return {
        "ES": (p("3.5")[0] - p("3.6")[0]) / 1024,
        "IRISD": ((p("3.1")[1] - p("3.3")[1]) + (p("3.2")[1] - p("3.4")[1])) / 2 / 1024,
        "ENS": (p("3.5")[1] - p("9.15")[1]) / 1024,
        "MNS": (p("9.15")[1] - p("2.2")[1]) / 1024,
        "MW": (p("8.3")[0] - p("8.4")[0]) / 1024,
        "AU": 1e-5,
    }


def test_every_translation_fap_moves_its_point_along_its_axis(model):
    kin = kinematics(model, copy_lips=False)  # one FAP, one point
    units = hand_units(model)
    checked = 0
    for f in mpeg4.faps()[2:]:
        if f.role != "moves" or f.fp is None:
            continue
        assert f.number in kin.supported, kin.unsupported.get(f.number)
        m = motion(kin, {f.number: 100.0})
        D = m.displacement
        i = kin.index(f.fp)
        want = 100.0 * units[f.units] * np.array(AXES[f.positive_motion], dtype=float)
        np.testing.assert_allclose(D[i], want, rtol=1e-12, atol=1e-15)
        moved = [i]
        if f.number in (3, 14, 15):  # the chin moves as a whole with the jaw
            moved = [kin.index(k) for k in ("2.1", "2.10", "2.11", "2.12")]
            np.testing.assert_array_equal(D[moved], np.broadcast_to(D[i], (4, 3)))
        assert not np.delete(D, moved, axis=0).any()
        checked += 1
    assert checked == 54  # 3-22, 31-46 and 51-68


def test_faps_on_one_point_add(kin, model):
    u = hand_units(model)
    D = motion(kin, {"open_jaw": 200, "thrust_jaw": 50, "shift_jaw": -30}).displacement
    np.testing.assert_allclose(D[kin.index("2.1")],
                               [30 * u["MW"], -200 * u["MNS"], 50 * u["MNS"]], rtol=1e-12)
    D = motion(kin, {6: 100, 12: -40}).displacement
    np.testing.assert_allclose(D[kin.index("2.4")], [100 * u["MW"], -40 * u["MNS"], 0],
                               rtol=1e-12)


def test_jaw_parts_translate_by_the_chin_displacement(kin):
    m = motion(kin, {3: 300, 14: 80, 15: 120})
    t = m.displacement[kin.index("2.1")]
    for name in ("teeth_lower", "tongue"):
        T = m.transforms[name]
        np.testing.assert_allclose(T[:3, :3], np.eye(3))
        np.testing.assert_allclose(T[:3, 3], t, rtol=1e-12)
    assert "teeth_upper" not in m.transforms


@pytest.mark.parametrize("values", [{48: 12000}, {49: -9000}, {50: 15000},
                                    {48: 5000, 49: 7000, 50: -3000}])
def test_head_rotation_order_axes_and_pivot(kin, values):
    m = motion(kin, values)
    a = {n: values.get(n, 0) * 1e-5 for n in (48, 49, 50)}
    # pitch positive = down: about +x; yaw positive = left: about +y; roll right: +z.
    R = Ry(a[49]) @ Rx(a[48]) @ Rz(a[50])
    np.testing.assert_allclose(m.head[:3, :3], R, atol=1e-14)
    c = kin.head_pivot
    np.testing.assert_allclose(m.head[:3, :3] @ c + m.head[:3, 3], c, atol=1e-12)


def test_head_rotation_senses(kin):
    gaze = np.array([0.0, 0.0, 1.0])
    top = np.array([0.0, 1.0, 0.0])
    assert (motion(kin, {48: 10000}).head[:3, :3] @ gaze)[1] < 0  # pitch: gaze goes down
    assert (motion(kin, {49: 10000}).head[:3, :3] @ gaze)[0] > 0  # yaw: gaze goes left
    assert (motion(kin, {50: 10000}).head[:3, :3] @ top)[0] < 0  # roll: top goes right


def test_eyeball_rotation_thrust_and_dilation(kin, model):
    u = hand_units(model)
    m = motion(kin, {23: 20000, 25: -10000, 27: 300, 29: 120})
    T = m.transforms["eye_l"]
    np.testing.assert_allclose(T[:3, :3], Ry(0.2) @ Rx(-0.1), atol=1e-14)
    pivot = kin.eyeballs["eyeball_l"].pivot
    np.testing.assert_allclose(T[:3, :3] @ pivot + T[:3, 3], pivot + [0, 0, 300 * u["ES"]],
                               atol=1e-12)
    assert m.pupil_dilation["eye_l"] == pytest.approx(120 * u["IRISD"])
    assert "eye_r" not in m.transforms
    gaze = T[:3, :3] @ [0, 0, 1]
    assert gaze[0] > 0 and gaze[1] > 0  # yaw left, negative pitch = up


def test_tongue_roll_raises_both_sides_about_the_axis(kin):
    theta = 250 * 1e-5 * 100  # a visible angle
    m = motion(kin, {47: 25000})
    origin, axis = kin.tongue_axis
    for fp_id in ("6.3", "6.4"):
        i = kin.index(fp_id)
        p = kin.positions[i]
        q = p + m.displacement[i]
        assert q[1] > p[1]
        r0, r1 = p - origin, q - origin
        # The part along the axis and the distance to the axis are kept.
        assert r0 @ axis == pytest.approx(r1 @ axis)
        perp0, perp1 = r0 - (r0 @ axis) * axis, r1 - (r1 @ axis) * axis
        assert np.linalg.norm(perp0) == pytest.approx(np.linalg.norm(perp1))
        angle = math.acos(perp0 @ perp1 / (np.linalg.norm(perp0) * np.linalg.norm(perp1)))
        assert angle == pytest.approx(theta)
    assert not np.delete(m.displacement, [kin.index("6.3"), kin.index("6.4")], 0).any()


def test_unsupported_faps_are_listed_and_ignored(model):
    fps = [fp for fp in model.feature_points.values() if fp.id not in ("7.1", "2.1", "10.1")]
    parts = [p for p in model.parts.values() if p.role not in ("eyeball_r", "teeth_lower",
                                                               "tongue")]
    fps = [fp for fp in fps if fp.part in {p.name for p in parts} or fp.part is None]
    k = kinematics(model.replace(parts=parts, feature_points=fps))
    for n in (48, 49, 50, 24, 26, 28, 30, 3, 14, 15, 65):
        assert n in k.unsupported and n not in k.supported
    assert "7.1" in k.unsupported[48]
    m = motion(k, {48: 1000, 65: 50, 4: 100})
    assert m.ignored == (48, 65)
    assert np.array_equal(m.head, np.eye(4))
    assert m.values[48] == 0 and m.values[4] == 100


def test_rotation_matrix_is_rodrigues():
    for axis, R in (((1, 0, 0), Rx), ((0, 1, 0), Ry), ((0, 0, 1), Rz)):
        np.testing.assert_allclose(rotation_matrix(axis, 0.7), R(0.7), atol=1e-15)


def test_motion_input_kinds_agree(kin):
    vals = np.zeros(69)
    vals[[3, 31]] = [120, -40]
    a = motion(kin, vals)
    b = motion(kin, {"open_jaw": 120, 31: -40})
    c = motion(kin, frame_from_values({3: 120, 31: -40}))
    for m in (b, c):
        np.testing.assert_array_equal(a.displacement, m.displacement)
    assert vals[3] == 120 and vals.flags.writeable  # the caller's array is untouched
    with pytest.raises(WorkbenchError):
        motion(kin, np.zeros(5))
    with pytest.raises(WorkbenchError):
        motion(kin, {1: 3})


# -- library and high-level FAPs -----------------------------------------------------


def read_library(name: str, kind: str) -> dict[int, dict[int, float]]:
    text = resources.files("workbench.mpeg4").joinpath("data", name).read_text("utf-8")
    rows = csv.DictReader(ln for ln in text.splitlines() if not ln.startswith("#"))
    out: dict[int, dict[int, float]] = {}
    for r in rows:
        out.setdefault(int(r[kind]), {})[int(r["fap"])] = float(r["value"])
    return out


VIS = read_library("viseme_faps.csv", "viseme")
EXP = read_library("expression_faps.csv", "expression")


def test_library_matches_its_csv_and_the_standard():
    M = mpeg4.viseme_matrix()
    assert M.shape == (15, 69) and not M.flags.writeable
    for v in range(15):
        assert mpeg4.viseme_faps(v) == VIS.get(v, {})
    for e in range(7):
        assert mpeg4.expression_faps(e) == EXP.get(e, {})
    assert not M[0].any() and not mpeg4.expression_matrix()[0].any()
    assert set(VIS) == set(range(1, 15)) and set(EXP) == set(range(1, 7))
    for table in (VIS, EXP):
        for faps in table.values():
            for f, value in faps.items():
                lo, hi = mpeg4.fap(f).iframe_range
                assert lo <= value <= hi
                assert mpeg4.fap(f).direction != "U" or value >= 0


def test_library_shapes_are_what_they_say():
    pp, aa = mpeg4.viseme_faps("PP"), mpeg4.viseme_faps("aa")
    assert pp[4] > 0 and pp[5] > 0  # lips pressed: upper down, lower up
    assert aa[3] >= 400 and aa[5] < 0 and aa[4] < 0  # jaw open, lips apart
    ou = mpeg4.viseme_faps("ou")
    assert ou[6] < 0 and ou[7] < 0 and ou[16] > 0  # rounded and protruded
    joy, anger = mpeg4.expression_faps("joy"), mpeg4.expression_faps("anger")
    assert joy[12] > 0 and joy[13] > 0 and joy[6] > 0 and joy[41] > 0
    assert anger[31] < 0 and anger[32] < 0 and anger[37] > 0 and anger[38] > 0
    surprise = mpeg4.expression_faps("surprise")
    assert all(surprise[f] > 0 for f in (31, 32, 33, 34)) and surprise[3] > 0


def test_viseme_blend_hand_computed():
    # aa: open_jaw 520; PP: open_jaw 20 (from the CSV).
    assert VIS[10][3] == 520 and VIS[1][3] == 20
    assert blend_visemes(10, 1, 63)[3] == pytest.approx(520)
    assert blend_visemes(10, 1, 0)[3] == pytest.approx(20)
    assert blend_visemes(10, 1, 31.5)[3] == pytest.approx(270)
    # FAP 16 (push_b_lip): 0 in aa, 40 in PP -> 21 of 63 of aa leaves 2/3 of PP.
    assert blend_visemes("aa", "PP", 21)[16] == pytest.approx(40 * 42 / 63)
    np.testing.assert_array_equal(blend_visemes(0, 0, 40), np.zeros(69))
    with pytest.raises(WorkbenchError):
        blend_visemes(10, 1, 64)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 14), st.integers(0, 14), st.floats(0, 63))
def test_viseme_blend_is_symmetric_and_convex(a, b, blend):
    x = blend_visemes(a, b, blend)
    np.testing.assert_allclose(x, blend_visemes(b, a, 63 - blend), atol=1e-9)
    M = mpeg4.viseme_matrix()
    lo, hi = np.minimum(M[a], M[b]), np.maximum(M[a], M[b])
    assert (x >= lo - 1e-9).all() and (x <= hi + 1e-9).all()


def test_expression_intensities_hand_computed():
    # joy lift_l_cheek 200 at 63; sadness close_t_l_eyelid 220, joy 60.
    assert EXP[1][41] == 200 and EXP[2][19] == 220 and EXP[1][19] == 60
    assert blend_expressions("joy", 21)[41] == pytest.approx(200 / 3)
    both = blend_expressions(1, 63, 2, 31.5)
    assert both[19] == pytest.approx(60 + 110)
    assert both[41] == pytest.approx(200)
    np.testing.assert_array_equal(blend_expressions(0, 63, 0, 63), np.zeros(69))


def test_frame_values_add_explicit_faps_on_top():
    f = frame_from_values({3: 100, 31: 25}, viseme=VisemeParam(10, 1, 63),
                          expression=ExpressionParam(6, 63))
    v = frame_values(f)
    assert v[3] == pytest.approx(100 + 520 + EXP[6][3])
    assert v[31] == pytest.approx(25 + EXP[6][31])
    assert v[0] == v[1] == v[2] == 0
    plain = frame_values(frame_from_values({3: 100}))
    assert plain[3] == 100 and plain.sum() == 100


def test_complete_lip_pairs_fills_the_unset_half():
    v = np.zeros(69)
    v[4], v[52], v[6], v[53], v[12] = 100.0, -50.0, 30.0, 40.0, 0.0
    out = complete_lip_pairs(v)
    want = v.copy()
    want[51] = 100.0  # inner given, outer 0
    want[5] = -50.0  # outer given, inner 0
    # 6/53 both given: unchanged; 12/59 both 0: unchanged
    np.testing.assert_array_equal(out, want)
    assert v[51] == 0.0  # a copy


@pytest.mark.parametrize("inner", range(4, 14))
def test_a_lip_fap_alone_moves_both_contours(model, kin, inner):
    units = hand_units(model)
    for n, other in ((inner, inner + 47), (inner + 47, inner)):
        f, g = mpeg4.fap(n), mpeg4.fap(other)
        assert (f.units, f.positive_motion) == (g.units, g.positive_motion)
        D = motion(kin, {n: 120.0}).displacement
        want = 120.0 * units[f.units] * np.array(AXES[f.positive_motion], dtype=float)
        np.testing.assert_allclose(D[kin.index(f.fp)], want, rtol=1e-12)
        np.testing.assert_allclose(D[kin.index(g.fp)], want, rtol=1e-12)
        off = kinematics(model, copy_lips=False)
        D = motion(off, {n: 120.0}).displacement
        assert not D[off.index(g.fp)].any()
