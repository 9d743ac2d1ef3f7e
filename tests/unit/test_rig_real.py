"""The rig on the real models with real .fap files (issue 5).

- Crystal TTVS "emotions" frame 4 (cheeks lowered by 241 ENS with the lip corners):
  no crease on the cheeks (the cell border of 5.3/5.4 against the lip points used to
  cut a Sibson weight near 0.5 over 5 mm);
- VREng "surprise" frame 13 brow FAPs (31-38, 249-410 ENS): no skin triangle turns
  over on generic-a and generic-b;
- model independence on generic-a, generic-b and song.WRL: a FAP moves each feature
  point by the same amount in FAPU on every model, and a vertex that carries two
  feature points (song: 2.4 and 8.3, 2.5 and 8.4) moves by the mean of their motions.

The generic faces are embedded datasets; the .fap files and song.WRL come from
``../shared`` through the ``third_party`` fixture (skipped when absent).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from workbench import mpeg4
from workbench.animation.motion import kinematics, motion
from workbench.animation.rig import build_rig
from workbench.geometry.topology import flipped_faces_against

# Building the rigs of generic-b and song takes seconds (Sibson passes, edge distances).
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def generic():
    from workbench.datasets import resolve_model

    return {name: build_rig(resolve_model(name)) for name in ("generic-a", "generic-b")}


@pytest.fixture(scope="module")
def song_rig():
    # the module-scoped twin of the third_party fixture (same skip when ../shared is absent)
    from sharedpaths import shared_path

    from workbench.io import load_model

    return build_rig(load_model(shared_path("data", "third_party", "crystal_ttvs", "song.WRL")))


def held_frame(path, k: int) -> np.ndarray:
    from workbench.animation.fapfile import read_fap

    return read_fap(path).values_held()[k]


def dihedral_growth(rig, posed: np.ndarray):
    """(edge vertex pairs, growth in degrees of the angle between the two faces' normals)."""
    F = rig.model.skin.faces
    V0 = rig.model.skin.vertices
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fid = np.tile(np.arange(len(F)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, fid = key[order], fid[order]
    same = (key[1:] == key[:-1]).all(axis=1)
    a, b, pairs = fid[:-1][same], fid[1:][same], key[:-1][same]

    def normals(V):
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]

    def angle(V):
        n = normals(V)
        return np.degrees(np.arccos(np.clip((n[a] * n[b]).sum(axis=1), -1.0, 1.0)))

    return pairs, angle(posed) - angle(V0)


def test_crystal_emotions_frame_4_leaves_the_cheeks_smooth(third_party, generic, song_rig):
    """The cheek edges (nearest feature point 5.1-5.4) bend by more than 20 degrees on
    at most 10 edges per model; the rule with moving points as competitors bent 56
    (generic-a), 283 (generic-b) and 43 (song) of them — the crease lines."""
    values = held_frame(third_party("crystal_ttvs", "7_basic_emotion.fap"), 4)
    assert values[41] == values[42] == pytest.approx(-241.132)
    for rig in (*generic.values(), song_rig):
        m = rig.model
        posed = rig.pose(values, head=False, untangle=False)[m.skin.name]
        pairs, growth = dihedral_growth(rig, posed)
        names = list(m.feature_points)
        _, near = cKDTree([m.position(k) for k in names]).query(
            m.skin.vertices[pairs].mean(axis=1))
        cheek = np.isin(np.asarray(names)[near], ["5.1", "5.2", "5.3", "5.4"])
        assert cheek.sum() > 100, m.name
        assert (growth[cheek] > 20).sum() <= 10, (m.name, int((growth[cheek] > 20).sum()))


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_a_strong_brow_raise_turns_no_triangle_over(third_party, generic, scale):
    """VREng surprise frame 13's brows (raise 249-410 ENS, squeeze 107/125 ENS): no
    skin triangle of generic-a or generic-b flips (20 flipped on generic-b while the
    brows' cells were bounded by the other moving points)."""
    values = held_frame(third_party("vreng", "surp.fap"), 13)
    brows = np.zeros_like(values)
    brows[31:39] = scale * values[31:39]
    assert brows[31:37].min() >= scale * 249
    for rig in generic.values():
        skin = rig.model.skin
        posed = rig.pose(brows, head=False, untangle=False)[skin.name]
        v43 = rig.model.feature_point("4.3").vertex
        assert posed[v43, 1] > skin.vertices[v43, 1]
        flipped = flipped_faces_against(skin.vertices, posed, skin.faces)
        assert len(flipped) == 0, (rig.model.name, len(flipped))


def translation_faps(rigs):
    """Translation FAPs every rig supports, with the feature point each moves."""
    out = []
    for f in mpeg4.faps()[2:]:
        if f.role != "moves" or f.fp is None:
            continue
        if all(f.number in r.kinematics.supported and f.fp in r.kinematics.fp_ids
               for r in rigs):
            out.append(f)
    return out


def test_model_independence_on_generic_a_generic_b_and_song(generic, song_rig):
    """One FAP at a time (lip pairs not completed, so each FAP acts alone): every skin
    feature point's displacement, divided by the FAP's unit on that model, is the same
    on the three models (to 1e-9 FAPU), and each skin vertex carrying feature points
    moves by the mean of their displacements — exactly the displacement where it
    carries one point; song's lip corners (2.4 with 8.3, 2.5 with 8.4 on one vertex)
    move by half of it when the FAP moves one of the two."""
    rigs = [*generic.values(), song_rig]
    faps = translation_faps(rigs)
    assert len(faps) >= 40
    shared_seen = 0
    for f in faps:
        value = 120.0
        in_fapu = []
        for rig in rigs:
            m = rig.model
            k = kinematics(m, copy_lips=False)
            mo = motion(k, {f.number: value})
            D = mo.displacement
            unit = k.fapu.unit(f.units)
            in_fapu.append({p: D[k.index(p)] / unit for p in k.fp_ids})
            posed = rig.pose(mo, head=False, untangle=False)[m.skin.name]
            by_vertex: dict[int, list[str]] = {}
            for fp in m.feature_points.values():
                if fp.bound and fp.part == m.skin.name:
                    by_vertex.setdefault(int(fp.vertex), []).append(fp.id)
            for v, ids in by_vertex.items():
                want = np.mean([D[k.index(p)] for p in ids], axis=0)
                np.testing.assert_allclose(posed[v] - m.skin.vertices[v], want,
                                           rtol=1e-12, atol=1e-12, err_msg=f"{m.name} {ids}")
                if len(ids) > 1 and f.fp in ids:
                    shared_seen += 1
                    np.testing.assert_allclose(posed[v] - m.skin.vertices[v],
                                               D[k.index(f.fp)] / len(ids), rtol=1e-12)
        for p in in_fapu[0]:
            if all(p in d for d in in_fapu):
                for d in in_fapu[1:]:
                    np.testing.assert_allclose(d[p], in_fapu[0][p], atol=1e-9,
                                               err_msg=f"FAP {f.number} point {p}")
    # song's two shared vertices, each reached by its inner and its outer FAPs
    assert shared_seen >= 4


def test_song_lip_corners_move_by_the_mean_of_their_two_points(song_rig):
    """stretch_l_cornerlip (6, inner 2.4) +100 MW units and stretch_l_cornerlip_o (53,
    outer 8.3) -100 on song, where 2.4 and 8.3 share a vertex: the vertex stays in x
    (the mean of +100 and -100), and +100 / +300 moves it by +200."""
    m, k = song_rig.model, song_rig.kinematics
    v = m.feature_point("2.4").vertex
    assert m.feature_point("8.3").vertex == v
    assert any("2.4, 8.3 share skin vertex" in n for n in song_rig.notes)
    mw = k.fapu.unit("MW")
    for a, b, want in ((100, -100, 0.0), (100, 300, 200.0)):
        posed = song_rig.pose({6: a, 53: b}, head=False, untangle=False)[m.skin.name]
        d = posed[v] - m.skin.vertices[v]
        np.testing.assert_allclose(d, [want * mw, 0, 0], atol=1e-12)


def test_open_jaw_barely_moves_the_red_lower_lip(generic):
    """The documented cost of the corner-only cells (docs/animation.md, section 2): the
    chin points are Sibson neighbours of the bulging red lower lip, so open_jaw alone
    moves it by less than 0.3 of 2.1's motion (at most 0.26 on generic-b, 0.02 on
    generic-a) and by less than 0.05 on average; the lower-lip points do not move."""
    from test_rig import red_lower_lip

    for rig in generic.values():
        m = rig.model
        U = rig.pose({3: 400}, head=False, untangle=False)[m.skin.name] - m.skin.vertices
        d21 = U[m.feature_point("2.1").vertex, 1]
        assert d21 < 0
        rows = red_lower_lip(rig)
        share = U[rows, 1] / d21
        assert share.max() < 0.3 and share.mean() < 0.05, (m.name, share.max(), share.mean())
        for fp in ("2.3", "8.2", "2.8", "8.7"):
            assert not U[m.feature_point(fp).vertex].any(), (m.name, fp)


def test_candide3_rigs_with_its_closed_mouth(third_party):
    """CANDIDE-3 puts 2.2/2.3, 2.6/2.8 and 2.7/2.9 on coincident vertices (its mouth is a
    closed slit); the rig sets their sites apart and each lip FAP moves its own point."""
    from workbench.io import load_model

    m = load_model(third_party("candide3", "candide3.wfm"))
    rig = build_rig(m)
    assert any("coincident vertices" in n for n in rig.notes)
    V0 = m.skin.vertices
    mns = rig.kinematics.fapu.MNS0 / 1024
    # raise_b_midlip down: the lower lip only
    d = rig.pose({5: -300}, untangle=False)[m.skin.name] - V0
    np.testing.assert_allclose(d[m.feature_point("2.3").vertex], [0, -300 * mns, 0],
                               atol=1e-12 * m.size)
    assert not d[m.feature_point("2.2").vertex].any()
