"""The fold guard (workbench.animation.foldguard, issue 14 item 8).

Oracles: flipped triangles are counted independently of the guard's compiled pass, by
:func:`workbench.geometry.topology.flipped_faces_against` on the positions (and for a
turned head, against the neutral turned the same way); a pose that folds nothing must come
back bit for bit; the feature points' vertices must keep the rig's positions exactly (the
rig moves each by exactly its FAP's displacement, tests/unit/test_rig.py); a head turn
commutes with the repair; the inner brows that ``brows_meet`` stops are checked against
the closed form of where they stop.
"""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest
from synthetic import blob_model, grid_strip

from workbench.animation.fapfile import read_fap
from workbench.animation.foldguard import RINGS, PartGuard, guard_pose, part_guard
from workbench.animation.motion import BROWS_MEET
from workbench.animation.quality import motion_turns, pose_changes
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.geometry.regions import vertex_adjacency
from workbench.geometry.topology import flipped_faces_against

#: Opening the left upper lid wide: the rig folds 15 skin triangles of generic-b.
OPEN_LID = {"close_t_l_eyelid": -512}


@pytest.fixture(scope="module")
def generic_b():
    return build_rig(resolve_model("generic-b", None))


def _skin_flips(rig, posed) -> int:
    skin = rig.model.skin
    return len(flipped_faces_against(skin.vertices, posed[skin.name], skin.faces))


def _grid_fold(push: float = 2.5):
    """A flat 15 x 15 grid under an affine map, its centre vertex pushed ``push`` cells
    along x past its neighbours; the corners and two off-centre vertices pinned."""
    V, F = grid_strip(15, 15)
    A = np.array([[1.2, 0.1, 0.0], [-0.1, 0.8, 0.0], [0.05, 0.02, 1.0]])
    P = V @ A.T + [2.0, 1.0, 0.5]
    centre = 7 * 15 + 7
    P[centre, 0] += push * 1.2
    pinned = np.zeros(len(V), bool)
    pinned[[0, 14, 210, 224, 3 * 15 + 3, 11 * 15 + 11]] = True
    return V, F, P, pinned, centre


def test_the_compiled_count_is_the_topology_count():
    V, F = grid_strip(12, 9)
    rng = np.random.default_rng(3)
    P = V + rng.normal(scale=0.45, size=V.shape)
    g = PartGuard.of("grid", V, F, np.zeros(len(V), bool))
    want = flipped_faces_against(V, P, F)
    assert len(want) > 0
    np.testing.assert_array_equal(np.sort(g.flipped(P)), want)
    # a turned part is compared with its neutral turned the same way
    c, s = np.cos(2.0), np.sin(2.0)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    np.testing.assert_array_equal(np.sort(g.flipped(P @ R.T, R)),
                                  flipped_faces_against(V @ R.T, P @ R.T, F))


def test_a_pushed_vertex_is_unfolded_near_where_it_was_and_nothing_else_moves():
    V, F, P, pinned, centre = _grid_fold()
    before = flipped_faces_against(V, P, F)
    assert len(before) > 0
    g = PartGuard.of("grid", V, F, pinned)
    out, rep = g.repair(P)
    assert rep.flipped_before == len(before) and rep.flipped_after == 0 and rep.converged
    assert len(flipped_faces_against(V, out, F)) == 0
    np.testing.assert_array_equal(out[pinned], P[pinned])
    # only vertices near the fold move, and by no more than the push
    near = np.zeros(len(V), bool)
    near[F[before].ravel()] = True
    A = vertex_adjacency(F, len(V))
    for _ in range(max(RINGS)):
        near |= (A @ near.astype(float)) > 0
    np.testing.assert_array_equal(out[~near], P[~near])
    change = np.linalg.norm(out - P, axis=1)
    assert rep.moved == int((change > 0).sum()) > 0
    assert rep.max_change == pytest.approx(change.max()) and change.max() <= 2.5 * 1.2


def test_a_fold_the_pins_force_is_reported_not_hidden():
    # a flipped triangle whose three corners are pinned cannot turn back
    V, F, P, pinned, centre = _grid_fold()
    t = flipped_faces_against(V, P, F)[0]
    pinned[F[t]] = True
    out, rep = PartGuard.of("grid", V, F, pinned).repair(P)
    assert rep.flipped_after > 0 and not rep.converged
    assert t in flipped_faces_against(V, out, F)
    assert rep.flipped_after == len(flipped_faces_against(V, out, F))
    np.testing.assert_array_equal(out[pinned], P[pinned])


@pytest.mark.parametrize("faps", [{"open_jaw": 200, "raise_l_cornerlip": 100},
                                  {"raise_l_i_eyebrow": 150, "head_yaw": 20000}])
def test_a_pose_that_folds_nothing_comes_back_bit_for_bit(generic_b, faps):
    raw = generic_b.pose(faps, untangle=False)
    assert sum(c.flipped_triangles for c in pose_changes(generic_b.model, raw).values()) == 0
    guarded = generic_b.pose(faps)
    assert set(guarded) == set(raw)
    for name in raw:
        np.testing.assert_array_equal(guarded[name], raw[name])
    same, reports = guard_pose(generic_b, raw, {})
    assert same is raw and reports == {}


def test_blob_pose_that_folds_nothing_is_untouched():
    rig = build_rig(blob_model())
    faps = {f: 40.0 for f in rig.kinematics.supported if 3 <= f <= 60}
    raw = rig.pose(faps, untangle=False)
    assert _skin_flips(rig, raw) == 0
    guarded = rig.pose(faps)
    for name in raw:
        np.testing.assert_array_equal(guarded[name], raw[name])


def test_opening_a_lid_wide_flips_nothing_and_the_points_keep_their_motion(generic_b):
    m = generic_b.model
    raw = generic_b.pose(OPEN_LID, untangle=False)
    guarded = generic_b.pose(OPEN_LID)
    assert _skin_flips(generic_b, raw) == 15  # docs/animation.md: the rig's own
    assert _skin_flips(generic_b, guarded) == 0
    for fp in m.feature_points.values():  # every FAP still moves its point exactly
        if fp.bound:
            np.testing.assert_array_equal(guarded[fp.part][fp.vertex], raw[fp.part][fp.vertex])
    # the other lid and everything far from the fold keep the rig's positions
    skin = m.skin.name
    moved = np.linalg.norm(guarded[skin] - raw[skin], axis=1) > 0
    assert 0 < moved.sum() < 200
    assert np.all(m.skin.vertices[moved, 0] > 0)  # the left eye only (+x is the left)


def test_a_turned_head_is_repaired_as_the_unturned_one(generic_b):
    faps = {**OPEN_LID, "head_yaw": 60000, "head_pitch": -30000}
    m = generic_b.motion(faps)
    turned = generic_b.pose(m)
    flat = generic_b.pose(m, head=False)
    H = m.head
    for name, V in flat.items():
        np.testing.assert_allclose(turned[name], V @ H[:3, :3].T + H[:3, 3], atol=1e-9)
    assert pose_changes(generic_b.model, turned)[generic_b.model.skin.name] \
        .flipped_triangles == 0


def test_the_report_compares_with_the_neutral_turned_as_the_frame_turned_it(generic_b):
    """Below the report's 10-degree tolerance the best-fit turn is not taken out, and a
    triangle near edge-on counted as flipped; with the motion's own turn it is not."""
    m = generic_b.motion({**OPEN_LID, "head_yaw": 16000})  # 9.2 degrees
    posed = generic_b.pose(m)
    turns = motion_turns(generic_b.model, m)
    skin = generic_b.model.skin
    R = m.head[:3, :3]
    np.testing.assert_array_equal(turns[skin.name], R)
    want = len(flipped_faces_against(skin.vertices @ R.T, posed[skin.name], skin.faces))
    assert pose_changes(generic_b.model, posed, turns)[skin.name].flipped_triangles == want == 0


def test_untangle_off_by_argument_or_by_the_rig(generic_b):
    raw = generic_b.pose(OPEN_LID, untangle=False)
    off = dataclasses.replace(generic_b, untangle=False)
    np.testing.assert_array_equal(off.pose(OPEN_LID)[generic_b.model.skin.name],
                                  raw[generic_b.model.skin.name])
    on = off.pose(OPEN_LID, untangle=True)
    assert _skin_flips(generic_b, on) == 0
    assert part_guard(generic_b, "teeth_upper") is None  # rigid parts are not guarded


def test_the_brows_stop_short_of_each_other():
    rig = build_rig(resolve_model("generic-b", None))
    kin = rig.kinematics
    i, j = kin.index("4.1"), kin.index("4.2")
    g = kin.positions[i, 0] - kin.positions[j, 0]
    es = kin.fapu.unit("ES")
    # asked: 4.1 by 300 ES and 4.2 by 200 ES towards each other, more than BROWS_MEET g
    D = rig.motion({"squeeze_l_eyebrow": 300, "squeeze_r_eyebrow": 200}).displacement
    a, b = 300 * es, 200 * es
    assert a + b > BROWS_MEET * g
    t = BROWS_MEET * g / (a + b)
    assert D[i, 0] == pytest.approx(-a * t, rel=1e-12)
    assert D[j, 0] == pytest.approx(b * t, rel=1e-12)
    # asking less moves them by exactly their values
    D = rig.motion({"squeeze_l_eyebrow": 100, "squeeze_r_eyebrow": 100}).displacement
    assert D[i, 0] == pytest.approx(-100 * es, rel=1e-12)
    assert D[j, 0] == pytest.approx(100 * es, rel=1e-12)


def test_pose_report_counts_the_repaired_triangles(tmp_path):
    from typer.testing import CliRunner

    from workbench.cli import app

    runner = CliRunner()

    def report(*extra):
        r = tmp_path / "r.json"
        res = runner.invoke(app, ["pose", "generic-b", "--fap", "close_t_l_eyelid=-512",
                                  "--size", "80x60", "-o", str(tmp_path / "p.png"),
                                  "--report", str(r), *extra])
        assert res.exit_code == 0, res.output
        return json.loads(r.read_text())["parts"]

    on, off = report(), report("--no-untangle")
    keys = {"flipped_triangles", "moved_vertices", "max_displacement", "repaired_triangles"}
    assert all(set(p) == keys for p in [*on.values(), *off.values()])
    assert off["skin"]["flipped_triangles"] == 15 and off["skin"]["repaired_triangles"] == 0
    assert on["skin"]["flipped_triangles"] == 0 and on["skin"]["repaired_triangles"] == 15
    assert all(p["repaired_triangles"] == 0 for n, p in on.items() if n != "skin")


#: The worst frames of docs/animation.md on generic-b: (file, frame, the rig's own count,
#: each part against its neutral turned as the frame turns it, as ``pose --report``).
WORST = [("vreng/S136_surp.fap", 18, 130), ("vreng/S100_surp.fap", 13, 100),
         ("semaine/example2.fap", 23, 49), ("vreng/anger.fap", 16, 42),
         ("vreng/jag.fap", 68, 51), ("vreng/jag.fap", 46, 49), ("vreng/jag.fap", 100, 8),
         ("crystal_ttvs/interpolation_emot.fap", 31, 64), ("vreng/S100_joy.fap", 10, 36),
         ("crystal_ttvs/7_basic_emotion.fap", 5, 49), ("crystal_ttvs/7_basic_emotion.fap", 0, 11)]


@pytest.mark.parametrize(("name", "frame", "raw_count"), WORST)
def test_the_worst_real_frames_flip_nothing_on_generic_b(generic_b, third_party, name, frame,
                                                         raw_count):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the files' own format remarks
        values = read_fap(third_party(*name.split("/"))).values_held()[frame]
    m = generic_b.motion(values)
    turns = motion_turns(generic_b.model, m)
    count = lambda posed: sum(c.flipped_triangles  # noqa: E731
                              for c in pose_changes(generic_b.model, posed, turns).values())
    raw = generic_b.pose(m, untangle=False)
    assert count(raw) == raw_count
    guarded = generic_b.pose(m)
    assert count(guarded) == 0
    for fp in generic_b.model.feature_points.values():
        if fp.bound:
            np.testing.assert_array_equal(guarded[fp.part][fp.vertex], raw[fp.part][fp.vertex])


def test_animate_and_show_take_no_untangle(tmp_path, monkeypatch):
    """The flag reaches the rig the renderer poses with (``Rig.untangle``), and the
    plugins' session."""
    from typer.testing import CliRunner

    from workbench.animation.fap import FapStream, frame_from_values
    from workbench.animation.fapfile import write_fap
    from workbench.api import Workbench
    from workbench.cli import app
    from workbench.view import render

    fap = tmp_path / "open.fap"
    write_fap(fap, FapStream("2.1", "open", 10.0, 2),
              [frame_from_values(OPEN_LID, number=k) for k in range(2)])
    seen = []

    def fake_animate(rig, frames, output, **kwargs):
        seen.append((rig.untangle, [_skin_flips(rig, rig.pose(f)) for f in frames]))

    monkeypatch.setattr(render, "animate", fake_animate)
    runner = CliRunner()
    for extra in ([], ["--no-untangle"]):
        res = runner.invoke(app, ["animate", "generic-b", str(fap), "-o", str(tmp_path / "v"),
                                  *extra])
        assert res.exit_code == 0, res.output
    assert seen == [(True, [0, 0]), (False, [15, 15])]
    wb = Workbench("generic-b", faps=OPEN_LID, untangle=False)
    assert wb.session.rig().untangle is False
    assert _skin_flips(wb.session.rig(), wb.session.pose()) == 15
    res = runner.invoke(app, ["show", "generic-b", "--plugin", "fap-displacement", "--fap",
                              "close_t_l_eyelid=-512", "--size", "80x60", "--no-untangle",
                              "-o", str(tmp_path / "s.png")])
    assert res.exit_code == 0, res.output
