"""Imported heads animate like the generic faces (issue 14): lids that do not fold, parts that
follow the skin, `pose --report`, and the reason a FAP does nothing."""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.animation.quality import pose_changes
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.io import load_model, save_model
from workbench.prepare.openings import eye_openings

LIDS = {  # FAP -> (eye, lid it moves)
    "close_t_l_eyelid": ("left", "upper"), "close_t_r_eyelid": ("right", "upper"),
    "close_b_l_eyelid": ("left", "lower"), "close_b_r_eyelid": ("right", "lower"),
}
CORNERS = ("3.7", "3.8", "3.11", "3.12")
SONG_LASHES = ("song_eyeblow_upper-FACES", "song_eyeblow_lower-FACES")


@lru_cache(maxsize=1)
def _song(wrl: str, fdp: str):
    m = load_model(wrl, fdp)
    return m, build_rig(m)


@lru_cache(maxsize=1)
def _cornerless(name: str):
    m = resolve_model(name)
    m = m.with_feature_points({k: v for k, v in m.feature_points.items() if k not in CORNERS})
    return m, build_rig(m)


@pytest.fixture
def song(third_party):
    return _song(str(third_party("crystal_ttvs", "song.WRL")),
                 str(third_party("crystal_ttvs", "song.fdp")))


def _check_lid(model, rig, fap: str, value: float, folds: bool = False) -> dict:
    eye, lid = LIDS[fap]
    op = eye_openings(model)[eye]
    other = op.lower if lid == "upper" else op.upper
    posed = rig.pose({fap: value}, untangle=False)  # the lid correction, not the guard
    changes = pose_changes(model, posed)
    skin = model.skin
    if not folds:
        assert {k: c.flipped_triangles for k, c in changes.items() if c.flipped_triangles} == {}
    moved = np.linalg.norm(posed[skin.name][other] - skin.vertices[other], axis=1)
    assert moved.max() == 0.0, f"{fap}: the other lid moved by {moved.max():.3g}"
    assert changes[skin.name].max_displacement > 0
    return changes


@pytest.mark.parametrize("value", [512, 1024, 2048])
@pytest.mark.parametrize("fap", list(LIDS))
def test_song_lids_close_without_folds_or_touching_the_other_lid(song, fap, value):
    """Half, fully (1024 IRISD: the margin reaches the other margin's height) and past
    shut: no triangle of any part turns over (song folded 7 + 1 lash triangles per upper
    lid and 2 per lower lid at 1024 before the lid weights' correction)."""
    m, rig = song
    assert {"3.7", "3.8", "3.11", "3.12"} <= set(rig.model.feature_points)  # derived
    _check_lid(m, rig, fap, value)


def test_song_lids_stop_where_they_meet(song):
    # past the opening, the margin stops at the other margin's height (lids_meet)
    m, rig = song
    for up, low, fap in (("3.1", "3.3", "close_t_l_eyelid"), ("3.2", "3.4", "close_t_r_eyelid")):
        shut = rig.deformed_model({fap: 4096})
        assert shut.position(up)[1] == pytest.approx(m.position(low)[1], abs=1e-9)
        both = rig.deformed_model({fap: 1024, fap.replace("_t_", "_b_"): 1024})
        assert both.position(up)[1] == pytest.approx(both.position(low)[1], abs=1e-9)
        mid = 0.5 * (m.position(up)[1] + m.position(low)[1])
        assert both.position(up)[1] == pytest.approx(mid, abs=1e-9)


@pytest.mark.parametrize("value", [512, 1024])
@pytest.mark.parametrize("fap", list(LIDS))
def test_lids_of_a_head_without_corner_points(fap, value):
    """generic-a with 3.7/3.8/3.11/3.12 removed lids as well as with them: the derived
    corners are the removed ones, so the pose is the same, the other lid stays, and no lid
    folds, half or fully shut. (Raising a lower lid by 512 folded 2 triangles on generic-a
    even with its own corners before the lid weights' correction.)"""
    m, rig = _cornerless("generic-a")
    changes = _check_lid(m, rig, fap, value)
    full = resolve_model("generic-a")
    want = pose_changes(full, build_rig(full).pose({fap: value}, untangle=False))
    assert changes == want


def test_song_eyelashes_move_with_their_lid(song):
    m, rig = song
    upper, lower = (m.parts[n] for n in SONG_LASHES)
    posed = rig.pose({"close_t_l_eyelid": 512})
    lid_drop = m.fapu().unit("IRISD") * 512  # 3.1 goes down by this much
    left = upper.vertices[:, 0] > 0
    d = posed[upper.name] - upper.vertices
    # the left upper lashes come down with the lid, the right ones stay
    assert d[left, 1].min() < -0.8 * lid_drop
    assert np.abs(d[~left]).max() == 0.0
    assert np.abs(posed[lower.name] - lower.vertices).max() < 0.05 * lid_drop
    # raising an eyebrow does not pull the lashes off the lid
    raised = rig.pose({"raise_l_i_eyebrow": 200}, untangle=False)
    assert pose_changes(m, raised)[upper.name].flipped_triangles == 0


def test_pose_report_and_what_is_missing(song, tmp_path):
    from workbench.cli import app

    m, _ = song
    runner = CliRunner()
    report = tmp_path / "r.json"
    res = runner.invoke(app, ["pose", m.provenance.source, "--points",
                              _fdp(m),
                              "--fap", "open_jaw=400", "--size", "160x120",
                              "-o", str(tmp_path / "p.png"), "--report", str(report)])
    assert res.exit_code == 0, res.output
    d = json.loads(report.read_text())
    assert set(d["parts"]) == set(m.parts)
    jaw = d["parts"]["song_teeth_lower-FACES"]
    assert jaw["moved_vertices"] == m.parts["song_teeth_lower-FACES"].n_vertices
    assert jaw["flipped_triangles"] == 0 and jaw["max_displacement"] > 0
    assert d["parts"]["song_teeth_upper-FACES"]["moved_vertices"] == 0
    # the same head written without its declared FAPU: open_jaw's unit is what is missing
    bare = m.replace(declared_fapu={})
    save_model(bare, tmp_path / "bare.wrl")
    res = runner.invoke(app, ["pose", str(tmp_path / "bare.wrl"), "--fap", "open_jaw=400",
                              "--size", "160x120", "-o", str(tmp_path / "q.png")])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    assert "FAP 3 (open_jaw) has no effect" in text and "its unit MNS cannot be measured" in text
    assert "feature point is missing" not in text


def _fdp(m) -> str:
    from pathlib import Path

    return str(Path(m.provenance.source).with_suffix(".fdp"))


def test_obj_texture_from_vt_and_mtl_map_kd(tmp_path):
    """Oracle: a hand-written OBJ quad with a material library and an image."""
    from PIL import Image

    from workbench.io.meshfile import read_obj

    Image.new("RGB", (4, 4), (200, 30, 30)).save(tmp_path / "skin.png")
    (tmp_path / "m.mtl").write_text("newmtl skinmat\nKd 1 1 1\nmap_Kd -s 1 1 1 skin.png\n")
    (tmp_path / "m.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl skinmat\nf 1/1 2/2 3/3 4/4\n")
    p = read_obj(tmp_path / "m.obj").skin
    assert p.texture == str((tmp_path / "skin.png").resolve())
    np.testing.assert_array_equal(p.faces, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(p.texcoords, [[[0, 0], [1, 0], [1, 1]],
                                                [[0, 0], [1, 1], [0, 1]]])
    (tmp_path / "m.mtl").write_text("newmtl skinmat\nmap_Kd gone.tga\n")
    with pytest.warns(UserWarning, match=r"m\.mtl:2: material 'skinmat' names the texture "
                                         r"image 'gone\.tga', which does not exist"):
        p = read_obj(tmp_path / "m.obj").skin
    assert p.texture is None and p.texcoords is not None


def test_calibration_keeps_textures():
    from workbench.model import Part
    from workbench.prepare.calibrate import calibrate

    m = resolve_model("generic-a")
    skin = m.skin
    uv = skin.vertices[skin.faces][..., :2] / 200.0 + 0.5
    textured = Part(skin.name, skin.vertices, skin.faces, role="skin", pivot=skin.pivot,
                    texcoords=uv, texture="/x/face.png")
    m = m.with_part(textured)
    targets = {k: p * 1.05 for k, p in m.positions().items() if m.feature_points[k].bound}
    out, _ = calibrate(m, targets)
    assert out.skin.texture == "/x/face.png"
    np.testing.assert_array_equal(out.skin.texcoords, uv)


@pytest.mark.parametrize("head", [("greta_cpp", "greta_vertices.vtx"),
                                  ("candide3", "candide3.wfm"),
                                  ("mediapipe", "canonical_face_model.obj"),
                                  ("eos_sfm", "sfm_reference.obj")])
def test_every_readable_head_poses_and_plays_a_real_fap(third_party, head):
    """Each head plays Xface joy (its most active frame) and moves its mouth corners."""
    import warnings

    from workbench.animation.fapfile import read_fap

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # MediaPipe names a missing .mtl
        m = load_model(third_party(*head))
    rig = build_rig(m)
    held = read_fap(third_party("xface", "joy.fap")).values_held()
    frame = held[int(np.argmax(np.abs(held[:, 3:]).sum(axis=1)))]
    posed = rig.pose(frame)
    assert all(np.isfinite(v).all() for v in posed.values())
    d = np.linalg.norm(posed[m.skin.name] - m.skin.vertices, axis=1)
    assert d.max() > 0.01 * m.size


def test_obj_round_trip_keeps_textures_and_follows(song, tmp_path):
    import dataclasses

    from workbench.io.meshfile import read_obj, write_obj

    m, _ = song
    lash = dataclasses.replace(m.parts[SONG_LASHES[0]], follows="rigid")
    m = m.with_part(lash)
    write_obj(m, tmp_path / "s.obj")
    back = read_obj(tmp_path / "s.obj")
    for name, p in m.parts.items():
        q = back.parts[name]
        assert q.texture == p.texture and q.follows == p.follows, name
        np.testing.assert_array_equal(q.texcoords, p.texcoords)
        np.testing.assert_array_equal(q.faces, p.faces)
