"""The real Crystal TTVS head: song.WRL (10 IndexedFaceSets) with its Xface song.fdp.

Counts come from an independent oracle (regular expressions over the file's
text) and from VTK's VRML importer; the feature points are checked against
the anatomy they name, which only holds if the .fdp indices are read in the
raw coordinate numbering.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np
import pytest

from workbench.io.vrml import read_vrml, write_vrml
from workbench.io.xface_fdp import read_fdp, read_fdp_file, write_fdp
from workbench.model import FaceModel

PART_NAMES = [
    "song_head-FACES", "song_eyeblow_upper-FACES", "song_eyeblow_lower-FACES",
    "song_throat-FACES", "song_eyeball_right-FACES", "song_eyeball_left-FACES",
    "song_hair3-FACES", "song_tongue-FACES", "song_teeth_upper-FACES", "song_teeth_lower-FACES",
]


@pytest.fixture
def song_wrl(third_party):
    return third_party("crystal_ttvs", "song.WRL")


@pytest.fixture
def song_fdp(third_party):
    return third_party("crystal_ttvs", "song.fdp")


@lru_cache(maxsize=2)
def _model(wrl: str, fdp: str | None = None) -> FaceModel:
    m = read_vrml(wrl)
    return m if fdp is None else m.with_feature_points(read_fdp(fdp, m))


@pytest.fixture
def song(song_wrl, song_fdp) -> FaceModel:
    return _model(str(song_wrl), str(song_fdp))


def _oracle_counts(text: str) -> dict[str, tuple[int, int, tuple[float, ...]]]:
    """Per IndexedFaceSet DEF: (coordinates, polygons, diffuseColor), by regex alone."""
    out = {}
    for block in re.split(r"\n(?=DEF \S+ Transform)", text)[1:]:
        name = re.search(r"geometry DEF (\S+) IndexedFaceSet", block).group(1)
        pts = re.search(r"coord DEF \S+ Coordinate \{ point \[([^\]]*)\]", block).group(1)
        idx = re.search(r"\bcoordIndex \[([^\]]*)\]", block).group(1)
        color = re.search(r"diffuseColor ([^\n]+)", block).group(1).split()
        n_numbers = len(re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", pts))
        out[name] = (n_numbers // 3, len(re.findall(r"-1\b", idx)),
                     tuple(float(c) for c in color))
    return out


def test_parts_with_raw_counts_from_the_text(song_wrl):
    m = _model(str(song_wrl))
    oracle = _oracle_counts(song_wrl.read_text())
    assert list(m.parts) == PART_NAMES == list(oracle)
    for name, (n_coords, n_polys, color) in oracle.items():
        p = m.parts[name]
        assert (p.n_vertices, p.n_faces, p.color) == (n_coords, n_polys, color)
    assert m.parts["song_head-FACES"].n_vertices == 2916
    assert m.units == "unknown" and m.name == "song"
    # every IndexedFaceSet names its .tga image next to the file and has texture coordinates
    for name, p in m.parts.items():
        assert p.textured and p.texcoords.shape == (p.n_faces, 3, 2), name
        assert (song_wrl.parent / p.texture).resolve() == (song_wrl.parent / p.texture)
    assert m.parts["song_head-FACES"].texture.endswith("front.tga")


def test_texture_coordinates_are_the_files_per_corner(song_wrl):
    """Oracle: the head's first polygons and their texCoordIndex read by regex."""
    head = _model(str(song_wrl)).parts["song_head-FACES"]
    text = song_wrl.read_text()
    block = text[text.index("song_head-FACES IndexedFaceSet"):]
    block = block[:block.index("song_eyeblow_upper")]
    uv_text = re.search(r"TextureCoordinate \{ point \[([^\]]*)\]", block).group(1)
    UV = np.array([float(w) for w in re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", uv_text)]).reshape(-1, 2)
    ci = [int(w) for w in re.search(r"\bcoordIndex \[([^\]]*)\]", block).group(1).split(",")
          if w.strip()][:40]
    ti = [int(w) for w in re.search(r"texCoordIndex \[([^\]]*)\]", block).group(1).split(",")
          if w.strip()][:40]
    # the file's polygons are triangles: face k is polygon k, corners in file order
    polys = [(c, t) for c, t in zip(ci, ti, strict=True) if c >= 0]
    for k in range(len(polys) // 3):
        corners = polys[3 * k:3 * k + 3]
        assert head.faces[k].tolist() == [c for c, _ in corners]
        np.testing.assert_array_equal(head.texcoords[k], UV[[t for _, t in corners]])


def test_first_and_last_head_coordinates_in_file_order(song_wrl):
    V = _model(str(song_wrl)).parts["song_head-FACES"].vertices
    text = song_wrl.read_text()
    block = text[text.index("song_head-COORD"):]
    first = [float(w) for w in re.search(r"point \[\s*([^,]*),", block).group(1).split()]
    last = [float(w) for w in block[:block.index("]")].rstrip(", \n").rsplit(",", 1)[1].split()]
    assert V[0].tolist() == first == [0.0, 42.12, 39.9]
    assert V[-1].tolist() == last


def test_roles(song_wrl):
    roles = {n: p.role for n, p in _model(str(song_wrl)).parts.items()}
    assert roles == {
        "song_head-FACES": "skin", "song_eyeblow_upper-FACES": "other",
        "song_eyeblow_lower-FACES": "other", "song_throat-FACES": "other",
        "song_eyeball_right-FACES": "eyeball_r", "song_eyeball_left-FACES": "eyeball_l",
        "song_hair3-FACES": "hair", "song_tongue-FACES": "tongue",
        "song_teeth_upper-FACES": "teeth_upper", "song_teeth_lower-FACES": "teeth_lower",
    }


@pytest.mark.slow
def test_same_triangles_as_vtk_importer(song_wrl):
    """VTK renumbers (17124 head points) but must see the same triangles in space."""
    pv = pytest.importorskip("pyvista")
    m = _model(str(song_wrl))
    mb = pv.read(song_wrl)
    assert mb.n_blocks == len(m.parts)
    for block, part in zip(mb, m.parts.values(), strict=True):
        ours = _canonical(part.vertices[part.faces])
        theirs = _canonical(block.points[block.regular_faces])
        assert ours == theirs, part.name


def _canonical(T: np.ndarray) -> list:
    """Triangles as float32 corners, each rotated to start at its smallest corner, sorted."""
    keys = []
    for t in np.asarray(T, np.float32).tolist():
        rows = [tuple(r) for r in t]
        k = rows.index(min(rows))
        keys.append(tuple(rows[k:] + rows[:k]))
    return sorted(keys)


def test_round_trip_bit_identical_and_deterministic(song_wrl, tmp_path):
    m = _model(str(song_wrl))
    write_vrml(m, tmp_path / "a.wrl")
    back = read_vrml(tmp_path / "a.wrl")
    write_vrml(back, tmp_path / "b.wrl")
    assert (tmp_path / "a.wrl").read_bytes() == (tmp_path / "b.wrl").read_bytes()
    assert list(back.parts) == list(m.parts)
    for name, p in m.parts.items():
        q = back.parts[name]
        assert p.vertices.tobytes() == q.vertices.tobytes()
        assert p.faces.tobytes() == q.faces.tobytes()
        assert p.pivot.tobytes() == q.pivot.tobytes()
        assert (p.role, p.color) == (q.role, q.color)
        assert p.texture == q.texture and p.texcoords.tobytes() == q.texcoords.tobytes()
    assert back.provenance == m.provenance


def test_clean_and_save_keep_declared_fapu_points_roles_and_textures(song_wrl, song_fdp,
                                                                    tmp_path):
    """Issue 14.1: `facewb clean` lost the FAPU song.fdp declares (39 FAPs did nothing)."""
    from workbench.io import load_model, save_model
    from workbench.prepare.cleanup import clean

    m = load_model(song_wrl, song_fdp)
    assert set(m.declared_fapu) == {"ES0", "IRISD0", "ENS0", "MNS0", "MW0"}
    cleaned, _ = clean(m)
    assert dict(cleaned.declared_fapu) == dict(m.declared_fapu)
    save_model(cleaned, tmp_path / "s.wrl")
    back = load_model(tmp_path / "s.wrl")
    assert dict(back.declared_fapu) == dict(m.declared_fapu)
    assert back.fapu().base_distances() == m.fapu().base_distances()
    assert list(back.feature_points) == list(m.feature_points)
    for k, fp in cleaned.feature_points.items():
        got = back.feature_points[k]
        assert (got.part, got.vertex, got.flags) == (fp.part, fp.vertex, fp.flags), k
        np.testing.assert_array_equal(got.position, fp.position)
    assert {n: p.role for n, p in back.parts.items()} == {n: p.role for n, p in m.parts.items()}
    assert back.provenance == cleaned.provenance
    assert any(n.startswith("cleaned (") for n in back.provenance.notes)
    for name, p in cleaned.parts.items():
        q = back.parts[name]
        assert q.texture == p.texture and np.array_equal(q.texcoords, p.texcoords), name
    # ...and the FAPs that need ENS/MNS move the face (open_jaw was the neutral face)
    from workbench.animation.motion import kinematics

    kin = kinematics(back)
    assert 3 in kin.supported and not kin.unsupported.keys() & {3, 4, 5, 31, 32, 61, 62}


# -- song.fdp on song.WRL -----------------------------------------------------

LEFT_RIGHT = [("2.4", "2.5"), ("2.6", "2.7"), ("2.8", "2.9"), ("3.1", "3.2"), ("3.3", "3.4"),
              ("3.5", "3.6"), ("4.1", "4.2"), ("4.3", "4.4"), ("4.5", "4.6"), ("5.1", "5.2"),
              ("5.3", "5.4"), ("8.3", "8.4"), ("8.5", "8.6"), ("8.7", "8.8"), ("9.1", "9.2"),
              ("10.1", "10.2"), ("10.3", "10.4")]
MIDLINE = ["2.1", "2.2", "2.3", "2.10", "8.1", "8.2", "9.3"]


def test_all_53_entries_bind_and_duplicates_go_to_the_skin(song, song_fdp):
    rec = read_fdp_file(song_fdp)
    assert len(rec.points) == len(re.findall(r"<fdp ", song_fdp.read_text())) == 53
    assert len(song.feature_points) == len(rec.ids) == 45
    for fp_id, fp in song.feature_points.items():
        parts = [p.affects for p in rec.entries(fp_id)]
        want = "song_head-FACES" if "song_head-FACES" in parts else parts[0]
        assert fp.part == want
    assert [p.affects for p in rec.entries("2.1")] == ["song_head-FACES", "song_teeth_lower-FACES"]
    assert song.feature_point("2.1").vertex == 23


def test_pupils_are_on_the_eyeballs_left_at_plus_x(song):
    l, r = song.feature_point("3.5"), song.feature_point("3.6")
    assert song.part(l.part).role == "eyeball_l" and song.part(r.part).role == "eyeball_r"
    assert l.position[0] > 10 and r.position[0] < -10
    for fp in (l, r):
        part = song.part(fp.part)
        # the pupil centre is the hub of the iris: its one-ring neighbours are equidistant
        F = part.faces
        ring = np.setdiff1d(np.unique(F[(F == fp.vertex).any(axis=1)]), [fp.vertex])
        d = np.linalg.norm(part.vertices[ring] - fp.position, axis=1)
        assert len(ring) >= 8 and d.std() < 0.01 * d.mean()
        # and it looks forward: in the frontmost tenth of the eyeball
        z = part.vertices[:, 2]
        assert fp.position[2] > z.max() - 0.1 * np.ptp(z)
    np.testing.assert_allclose(l.position * [-1, 1, 1], r.position, atol=0.05)


def test_pupils_between_their_eyelids(song):
    y = {k: v[1] for k, v in song.positions().items()}
    assert y["3.3"] < y["3.5"] < y["3.1"]
    assert y["3.4"] < y["3.6"] < y["3.2"]
    assert min(y["4.1"], y["4.3"], y["4.5"]) > y["3.1"]  # eyebrows above the eyes


def test_left_points_at_plus_x_right_at_minus_x(song):
    P = song.positions()
    for left, right in LEFT_RIGHT:
        assert P[left][0] > 0 > P[right][0], (left, right)
    assert P["8.3"][0] > P["8.4"][0]
    np.testing.assert_allclose(P["8.3"] * [-1, 1, 1], P["8.4"], atol=1e-9)
    assert P["8.3"][0] >= P["2.4"][0] > P["2.6"][0] > 0  # outer corner, inner corner, lip
    assert P["4.5"][0] > P["4.3"][0] > P["4.1"][0] > 0  # eyebrow outer, middle, inner


def test_midline_profile(song):
    P = song.positions()
    skin = song.skin.vertices
    for k in MIDLINE:
        assert P[k][0] == 0.0, k
        assert song.feature_point(k).part == "song_head-FACES"
    y = {k: P[k][1] for k in MIDLINE}
    # top to bottom: nose tip, outer upper lip, inner lips, outer lower lip, chin.
    # (This file puts 2.1 a little above 2.10; the standard calls 2.1 the lowest chin
    # point, but both are on the chin, well below the lips.)
    assert y["9.3"] > y["8.1"] > y["2.2"] > y["2.3"] > y["8.2"] > y["2.1"] > y["2.10"]
    # nose tip and chin are on the front of the profile: no skin vertex at their height
    # (+-1) is more than 1 unit in front of them (lip contours are not: the lips bulge
    # beyond their borders, and the inner contour lies behind the outer one)
    for k in ("9.3", "2.1", "2.10"):
        band = np.abs(skin[:, 1] - P[k][1]) < 1.0
        assert skin[band, 2].max() - P[k][2] < 1.0, k
    assert P["2.2"][2] < P["8.1"][2] and P["2.3"][2] < P["8.2"][2] + 2.0
    # the nose tip is (within 0.3% of the head's depth) the frontmost skin point
    depth = np.ptp(skin[:, 2])
    assert skin[:, 2].max() - P["9.3"][2] < 0.003 * depth
    assert P["9.3"][2] == max(v[2] for k, v in P.items())


def test_ears_tongue_teeth(song):
    P = song.positions()
    half_width = np.abs(song.skin.vertices[:, 0]).max()
    for k in ("10.1", "10.2", "10.3", "10.4"):
        assert abs(P[k][0]) > 0.9 * half_width and P[k][2] < 0, k
    assert P["10.1"][1] > P["10.3"][1] and P["10.2"][1] > P["10.4"][1]  # top above bottom
    tongue = song.parts_with_role("tongue")[0]
    for k in ("6.1", "6.2", "6.3", "6.4"):
        assert song.feature_point(k).part == tongue.name
    assert P["6.1"][2] == tongue.vertices[:, 2].max()  # the tip is the frontmost
    assert P["6.3"][0] > 0 > P["6.4"][0]


def test_write_fdp_with_template_reproduces_every_entry(song, song_fdp, tmp_path):
    rec = read_fdp_file(song_fdp)
    write_fdp(song, tmp_path / "a.fdp", template=rec)
    write_fdp(song, tmp_path / "b.fdp", template=rec)
    assert (tmp_path / "a.fdp").read_bytes() == (tmp_path / "b.fdp").read_bytes()
    back = read_fdp_file(tmp_path / "a.fdp")
    assert set(back.points) == set(rec.points) and len(back.points) == 53
    assert (back.fapu, back.translation, back.rotation, back.entities) == (
        rec.fapu, rec.translation, rec.rotation, rec.entities)
    rebound = read_fdp(tmp_path / "a.fdp", song)
    assert {k: (v.part, v.vertex) for k, v in rebound.items()} == {
        k: (v.part, v.vertex) for k, v in song.feature_points.items()}


def test_load_model_picks_up_the_fdp_beside_the_mesh(song_wrl, song):
    from workbench.io import load_model

    m = load_model(song_wrl)
    assert {k: (v.part, v.vertex) for k, v in m.feature_points.items()} == {
        k: (v.part, v.vertex) for k, v in song.feature_points.items()}
