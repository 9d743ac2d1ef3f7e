"""VRML97 reader and writer on synthetic files (the real song.WRL is in test_song.py)."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from workbench.errors import ParseError
from workbench.io.roles import assign_roles
from workbench.io.text import META_TAG
from workbench.io.vrml import read_vrml, write_vrml
from workbench.model import FaceModel, Part

HEADER = "#VRML V2.0 utf8\n"


def _read(tmp_path, body: str, name: str = "t.wrl"):
    p = tmp_path / name
    p.write_text(HEADER + body)
    return read_vrml(p)


def _shape(points: str, index: str, extra: str = "", def_: str = "") -> str:
    d = f"DEF {def_} " if def_ else ""
    return (f"Shape {{ geometry {d}IndexedFaceSet {{ coord Coordinate {{ point [ {points} ] }} "
            f"coordIndex [ {index} ] {extra} }} }}")


# -- transforms --------------------------------------------------------------


def test_transform_fields_match_scipy_composition(tmp_path):
    t, c, s = np.array([1.0, -2, 0.5]), np.array([0.3, 0.2, -0.1]), np.array([2.0, 0.5, 1.5])
    r_axis, r_ang = np.array([1.0, 2, 3]) / math.sqrt(14), 0.7
    so_axis, so_ang = np.array([0.0, 1, 1]) / math.sqrt(2), -0.4
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.4, 0.9]])
    def f(a) -> str:
        return " ".join(repr(float(v)) for v in np.atleast_1d(a))

    body = (
        f"Transform {{ translation {f(t)} rotation {f(r_axis)} {f(r_ang)} scale {f(s)} "
        f"scaleOrientation {f(so_axis)} {f(so_ang)} center {f(c)} children [ "
        + _shape(", ".join(f(p) for p in pts), "0 1 2 -1 0 2 3 -1") + " ] }"
    )
    m = _read(tmp_path, body)
    # oracle: the VRML97 order P' = T C R SR S SR^-1 C^-1 P, step by step with scipy
    R = Rotation.from_rotvec(r_axis * r_ang)
    SR = Rotation.from_rotvec(so_axis * so_ang)
    q = pts - c
    q = SR.inv().apply(q) * s
    q = R.apply(SR.apply(q)) + c + t
    np.testing.assert_allclose(m.skin.vertices, q, rtol=0, atol=1e-12)


def test_nested_grouping_nodes_compose(tmp_path):
    body = ("Transform { translation 1 0 0 children [ Group { children [ Anchor { url \"x\" "
            "children [ Collision { children [ Billboard { children [ Transform { scale 2 3 4 "
            "children [ " + _shape("1 1 1, 2 1 1, 1 2 1", "0 1 2") + " ] } ] } ] } ] } ] } ] }")
    m = _read(tmp_path, body)
    np.testing.assert_array_equal(m.skin.vertices, [[3, 3, 4], [5, 3, 4], [3, 6, 4]])


def test_identity_transform_keeps_bits(tmp_path):
    body = "Transform { translation 0 0 0 scale 1 1 1 children [ " + _shape(
        "-0.0 0.1 1e-300, 0.3 -0.0 7, 1 2 3", "0 1 2") + " ] }"
    V = _read(tmp_path, body).skin.vertices
    want = np.array([[-0.0, 0.1, 1e-300], [0.3, -0.0, 7], [1, 2, 3]])
    assert V.tobytes() == want.tobytes()


def test_def_use_instances_become_separate_parts(tmp_path):
    body = ("DEF mesh Transform { children [ " + _shape("0 0 0, 1 0 0, 0 1 0", "0 1 2",
                                                          def_="tri") + " ] }\n"
            "Transform { translation 5 0 0 children [ USE mesh ] }\n"
            "Transform { translation 0 5 0 children USE tri }\n")
    body = body.replace("children USE tri", "children [ Shape { geometry USE tri } ]")
    m = _read(tmp_path, body)
    assert list(m.parts) == ["tri", "tri_2", "tri_3"]
    base = m.parts["tri"].vertices
    np.testing.assert_array_equal(m.parts["tri_2"].vertices, base + [5, 0, 0])
    np.testing.assert_array_equal(m.parts["tri_3"].vertices, base + [0, 5, 0])
    for p in m.parts.values():
        np.testing.assert_array_equal(p.faces, [[0, 1, 2]])


def test_switch_and_lod_pick_the_rendered_child(tmp_path):
    a = _shape("0 0 0, 1 0 0, 0 1 0", "0 1 2", def_="a")
    b = _shape("0 0 0, 2 0 0, 0 2 0", "0 1 2", def_="b")
    c = _shape("0 0 0, 3 0 0, 0 3 0", "0 1 2", def_="c")
    m = _read(tmp_path, f"Switch {{ whichChoice 1 choice [ {a} {b} ] }}\n"
                        f"Switch {{ choice [ {c} ] }}\n"
                        f"LOD {{ range [ 10 ] level [ {c} {a} ] }}\n")
    assert list(m.parts) == ["b", "c"]


# -- lexical details -----------------------------------------------------------


def test_comments_commas_strings_unknown_nodes_and_protos(tmp_path):
    body = """# a comment with { braces ] and "quotes"
PROTO Foo [ field SFFloat x 1 ] { Group { } }
EXTERNPROTO Bar [ field SFFloat y ] [ "urn:bar" ]
Script { url "javascript: function f() { return '}'; } \\" {" }
NavigationInfo { type [ "EXAMINE", "ANY" ] }
DEF head Transform { children [
  Shape {
    appearance Appearance { material Material { diffuseColor 0.5,0.25,1 } # inline comment
      texture ImageTexture { url "we{ird}.png" } }
    geometry IndexedFaceSet {
      madeUpField 1 2 3 anotherOne "s" TRUE
      coord Coordinate { point [ 0 0 0, # first
                                 1,0,0, 0 1 0 # ] not the end
                                 ,,, ] }
      coordIndex [ 0, 0x1, 2, -1 ]
    }
  }
] }
ROUTE head.translation TO head.set_translation
"""
    with pytest.warns(UserWarning, match=r"names the texture image 'we\{ird\}.png'"):
        m = _read(tmp_path, body)  # ImageTexture is read now (issue 14); its image is absent
    p = m.parts["head"]
    np.testing.assert_array_equal(p.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(p.faces, [[0, 1, 2]])
    assert p.color == (0.5, 0.25, 1.0)
    skipped = m.provenance.notes[0]
    for what in ("PROTO Foo x1", "EXTERNPROTO Bar x1", "Script x1", "NavigationInfo x1",
                 "IndexedFaceSet.madeUpField x1",
                 "IndexedFaceSet.anotherOne x1", "ROUTE x1"):
        assert what in skipped


def test_use_of_a_def_inside_a_skipped_node_is_skipped_too(tmp_path):
    body = ("Inline { url \"x.wrl\" }\nSwitchLike { child DEF hidden Shape { } }\n"
            "Transform { children [ USE hidden " + _shape("0 0 0, 1 0 0, 0 1 0", "0 1 2",
                                                           def_="f") + " ] }")
    m = _read(tmp_path, body)
    assert list(m.parts) == ["f"]


def test_gzip_compressed_file(tmp_path):
    p = tmp_path / "z.wrl"
    p.write_bytes(gzip.compress((HEADER + _shape("0 0 0, 1 0 0, 0 1 0", "0 1 2")).encode()))
    assert read_vrml(p).skin.n_faces == 1


def test_single_bare_value_mf_fields(tmp_path):
    # a second shape with a face: a file whose shapes have no face at all is refused
    m = _read(tmp_path, "Shape { geometry IndexedFaceSet { coord Coordinate { point 1 2 3 } "
                        "coordIndex 0 } } " + _shape("0 0 0, 9 0 0, 0 9 0", "0 1 2"))
    bare = m.parts["shape_0"]
    np.testing.assert_array_equal(bare.vertices, [[1, 2, 3]])
    assert bare.n_faces == 0


# -- polygons ----------------------------------------------------------------


def _signed_area(P2: np.ndarray) -> float:
    x, y = P2[:, 0], P2[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _tri_areas(V2: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = V2[F[:, 0]], V2[F[:, 1]], V2[F[:, 2]]
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def test_convex_polygons_are_fans_in_file_order(tmp_path):
    pts = "0 0 0, 1 0 0, 2 1 0, 1 2 0, 0 1 0, 5 5 0, 6 5 0, 6 6 0, 5 6 0"
    m = _read(tmp_path, _shape(pts, "0 1 2 3 4 -1 5 6 7 -1 5 7 8"))
    np.testing.assert_array_equal(m.skin.faces, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 6, 7],
                                                 [5, 7, 8]])


def test_nonconvex_polygon_is_ear_clipped_exactly(tmp_path):
    # an L: the fan from vertex 0 would cover the notch
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    pts = ", ".join(f"{x} {y} 0" for x, y in L)
    m = _read(tmp_path, _shape(pts, "1 2 3 4 5 0"))  # start at a corner whose fan would fail
    F = m.skin.faces
    assert len(F) == 4
    areas = _tri_areas(L, F)
    assert (areas > 0).all()  # same winding as the polygon, no overlap
    assert math.isclose(areas.sum(), _signed_area(L))
    assert any("1 non-convex one(s) by ear clipping" in n for n in m.provenance.notes)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.2, 1.0), min_size=4, max_size=14),
       st.floats(0, 2 * math.pi), st.floats(-3, 3), st.floats(-3, 3))
def test_star_shaped_polygons_triangulate_to_their_area(radii, phase, tilt_a, tilt_b):
    """Ear clipping of any simple (star-shaped) polygon, in a tilted plane."""
    import tempfile
    from pathlib import Path

    n = len(radii)
    ang = phase + np.arange(n) * 2 * math.pi / n
    P2 = np.c_[np.cos(ang) * radii, np.sin(ang) * radii]
    # embed in the plane z = tilt_a*x + tilt_b*y (Newell projection must undo it)
    P3 = np.c_[P2, tilt_a * P2[:, 0] + tilt_b * P2[:, 1]]
    body = _shape(", ".join(" ".join(repr(float(v)) for v in p) for p in P3),
                  " ".join(map(str, range(n))))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.wrl"
        p.write_text(HEADER + body)
        F = read_vrml(p).skin.faces
    assert len(F) == n - 2
    areas = _tri_areas(P2, F)
    assert (areas > -1e-12).all()
    assert math.isclose(areas.sum(), _signed_area(P2), rel_tol=1e-9, abs_tol=1e-12)
    # every polygon edge is a triangle edge (the outline is followed exactly)
    edges = {tuple(sorted(e)) for f in F.tolist() for e in ((f[0], f[1]), (f[1], f[2]),
                                                            (f[2], f[0]))}
    assert all(tuple(sorted((i, (i + 1) % n))) in edges for i in range(n))


def test_degenerate_polygons_dropped_and_counted(tmp_path):
    m = _read(tmp_path, _shape("0 0 0, 1 0 0, 0 1 0, 1 1 0",
                               "0 0 1 -1 0 1 -1 2 2 2 -1 -1 0 1 1 2 -1 3 -1 1 3 2 1 -1"))
    np.testing.assert_array_equal(m.skin.faces, [[0, 1, 2], [1, 3, 2]])
    assert any("dropped 4 degenerate polygon(s)" in n for n in m.provenance.notes)


def test_ccw_false_and_mirror_transforms_flip_winding(tmp_path):
    tri = "0 0 0, 1 0 0, 0 1 0"
    plain = _read(tmp_path, _shape(tri, "0 1 2"), "a.wrl").skin.faces
    flipped = _read(tmp_path, _shape(tri, "0 1 2", "ccw FALSE"), "b.wrl").skin.faces
    mirrored = _read(tmp_path, "Transform { scale -1 1 1 children [ " + _shape(tri, "0 1 2")
                     + " ] }", "c.wrl").skin.faces
    both = _read(tmp_path, "Transform { scale -1 1 1 children [ "
                 + _shape(tri, "0 1 2", "ccw FALSE") + " ] }", "d.wrl").skin.faces
    np.testing.assert_array_equal(plain, [[0, 1, 2]])
    np.testing.assert_array_equal(flipped, [[0, 2, 1]])
    np.testing.assert_array_equal(mirrored, [[0, 2, 1]])
    np.testing.assert_array_equal(both, [[0, 1, 2]])


# -- names, roles, colours ---------------------------------------------------


def test_part_names_follow_def_shape_parent_then_ordinal(tmp_path):
    tri = "0 0 0, 1 0 0, 0 1 0"
    body = (_shape(tri, "0 1 2", def_="own") + "\n"
            + "DEF shp " + _shape(tri, "0 1 2") + "\n"
            + "DEF parent Transform { children [ " + _shape(tri, "0 1 2") + " "
            + _shape(tri, "0 1 2") + " ] }\n"
            + _shape(tri, "0 1 2") + "\n"
            + _shape(tri, "0 1 2", def_="own") + "\n")
    m = _read(tmp_path, body)
    assert list(m.parts) == ["own", "shp", "parent", "parent_2", "shape_4", "own_2"]


@pytest.mark.parametrize(
    ("names", "centroids", "roles"),
    [
        (["Head", "LeftEye", "eye_r", "UpperTeeth", "teeth_low", "Tongue", "Glasses",
          "hair3", "eyebrow_left"],
         None,
         ["skin", "eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower", "tongue", "glasses",
          "hair", "other"]),
        # no side word: eyes by the sign of x (+x is the face's left), teeth by height
        (["face", "eyeball", "eyeball", "teeth", "teeth"],
         [(0, 0, 0), (3, 1, 1), (-3, 1, 1), (0, -1, 1), (0, -2, 1)],
         ["skin", "eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower"]),
        (["skin_patch", "teeth"], None, ["skin", "teeth_upper"]),
        # no skin word: the biggest part without another role
        (["mesh_small", "hair", "mesh_big"], None, ["other", "hair", "skin"]),
        (["head", "eyeL", "reye", "eyes_right", "lefteyeball"], [(0, 0, 0)] + [(-1, 0, 0)] * 4,
         ["skin", "eyeball_l", "eyeball_r", "eyeball_r", "eyeball_l"]),
    ],
)
def test_role_rules(names, centroids, roles):
    sizes = {"mesh_big": 50, "hair": 80, "mesh_small": 5}
    verts = []
    for i, nm in enumerate(names):
        c = np.array(centroids[i] if centroids else (0, 0, 0), float)
        n = sizes.get(nm, 10 if i == 0 else 4)
        verts.append(c + np.linspace(-1, 1, 3 * n).reshape(n, 3) * [1, 1, 0])
    assert assign_roles([[n] for n in names], verts) == roles


def test_roles_fall_back_to_enclosing_names(tmp_path):
    tri = "0 0 0, 1 0 0, 0 1 0"
    body = ("DEF Head Group { children [ DEF LeftEye Transform { children [ "
            + _shape("1 0 0, 2 0 0, 1 1 0", "0 1 2", def_="mesh1") + " ] } "
            + _shape("0 0 0, 1 0 0, 0 1 0, 1 1 0", "0 1 2", def_="mesh2") + " ] }\n"
            + _shape(tri, "0 1 2", def_="mesh3"))
    m = _read(tmp_path, body)
    assert {n: p.role for n, p in m.parts.items()} == {
        "mesh1": "eyeball_l", "mesh2": "skin", "mesh3": "other"}


def test_colours_material_and_per_vertex(tmp_path):
    tri = "0 0 0, 1 0 0, 0 1 0"
    body = (
        "Shape { appearance Appearance { material Material { diffuseColor 1 0.5 0 } } "
        "geometry DEF a IndexedFaceSet { coord Coordinate { point [ " + tri + " ] } "
        "color Color { color [ 1 0 0, 0 1 0, 0 0 1 ] } coordIndex [ 0 1 2 ] } }\n"
        "Shape { appearance Appearance { material Material { } } geometry DEF b IndexedFaceSet "
        "{ coord Coordinate { point [ " + tri + " ] } color Color { color [ 1 0 0, 0 1 0 ] } "
        "colorIndex [ 1 0 1 -1 ] coordIndex [ 0 1 2 -1 ] } }\n"
        "Shape { geometry DEF c IndexedFaceSet { coord Coordinate { point [ " + tri + " ] } "
        "colorPerVertex FALSE color Color { color [ 1 1 0 ] } coordIndex [ 0 1 2 ] "
        "texCoord TextureCoordinate { point [ 0 0, 1 0, 0 1 ] } texCoordIndex [ 0 1 2 ] } }\n"
    )
    m = _read(tmp_path, body)
    a, b, c = m.parts["a"], m.parts["b"], m.parts["c"]
    assert a.color == (1.0, 0.5, 0.0)
    np.testing.assert_array_equal(a.vertex_colors, np.eye(3))
    assert b.color is None
    np.testing.assert_array_equal(b.vertex_colors, [[0, 1, 0], [1, 0, 0], [0, 1, 0]])
    assert c.color is None and c.vertex_colors is None
    notes = " | ".join(m.provenance.notes)
    assert "c: per-face colours ignored" in notes
    np.testing.assert_array_equal(c.texcoords, [[[0, 0], [1, 0], [0, 1]]])  # kept (issue 14)
    assert c.texture is None and "texture coordinates without an ImageTexture url" in notes


# -- writer ------------------------------------------------------------------


def _synthetic_model() -> FaceModel:
    rng = np.random.default_rng(7)
    ball = rng.normal(size=(30, 3))
    ball /= np.linalg.norm(ball, axis=1, keepdims=True)
    tri = np.array([[0, 1, 2], [0, 2, 3], [1, 3, 2]])
    parts = [
        Part("skin mesh", rng.normal(size=(40, 3)) * 50,
             [rng.choice(40, 3, replace=False) for _ in range(60)],
             role="skin", color=(1.0, 0.8039, 0.651)),
        Part("eye.l", ball * 12 + [33.8, 20, 10], tri, role="eyeball_l",
             pivot=[33.8, 20.000000000000004, 9.5],
             vertex_colors=rng.random((30, 3))),
        Part("eye.r", ball * 12 + [-33.8, 20, 10], tri, role="eyeball_r",
             pivot=[-33.8, 20, 9.5]),
        Part('3"teeth"', rng.normal(size=(4, 3)) * 1e-7, tri, role="teeth_upper",
             color=(0.1, 0.2, 0.30000000000000004)),
        Part("DEF", np.array([[-0.0, 1e300, -1e-300], [5e-324, 2.5, 3], [1, 1, 1]]),
             [[0, 1, 2]], role="tongue"),
        Part("eye_r", np.ones((3, 3)) + np.eye(3), [[0, 2, 1]], role="other"),
    ]
    return FaceModel(parts, name='gen "a"', units="mm")


def _assert_same(a: FaceModel, b: FaceModel) -> None:
    assert list(a.parts) == list(b.parts)
    assert (a.name, a.units) == (b.name, b.units)
    for name, p in a.parts.items():
        q = b.parts[name]
        assert p.vertices.tobytes() == q.vertices.tobytes()
        assert p.faces.tobytes() == q.faces.tobytes()
        assert p.pivot.tobytes() == q.pivot.tobytes()
        assert (p.role, p.color) == (q.role, q.color)
        if p.vertex_colors is None:
            assert q.vertex_colors is None
        else:
            assert p.vertex_colors.tobytes() == q.vertex_colors.tobytes()


def test_write_read_round_trip_is_bit_identical(tmp_path):
    m = _synthetic_model()
    write_vrml(m, tmp_path / "m.wrl")
    back = read_vrml(tmp_path / "m.wrl")
    _assert_same(m, back)
    assert back.provenance == m.provenance  # the model's history survives (issue 14)
    plain = _read(tmp_path, _shape("0 0 0, 1 0 0, 0 1 0", "0 1 2"), "plain.wrl")
    assert plain.provenance.format == "vrml97"  # a file without the metadata: read from it


def test_writer_is_byte_deterministic(tmp_path):
    m = _synthetic_model()
    write_vrml(m, tmp_path / "a.wrl")
    write_vrml(m, tmp_path / "b.wrl")
    write_vrml(read_vrml(tmp_path / "a.wrl"), tmp_path / "c.wrl")
    a = (tmp_path / "a.wrl").read_bytes()
    assert a == (tmp_path / "b.wrl").read_bytes() == (tmp_path / "c.wrl").read_bytes()
    assert a.startswith(b"#VRML V2.0 utf8\n")
    assert f'"{META_TAG} 1"'.encode() in a
    assert not list(tmp_path.glob(".*.part"))  # no temporary left behind


# any double a mean over 20 vertices cannot overflow (the default pivot is the centroid)
finite = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, width=64)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(finite, finite, finite), min_size=3, max_size=20),
       st.sampled_from(["skin", "other"]), st.text(min_size=1, max_size=12))
def test_round_trip_of_arbitrary_doubles_and_names(points, role, name):
    import tempfile
    from pathlib import Path

    V = np.array(points)
    n = len(V)
    F = np.array([[i, (i + 1) % n, (i + 2) % n] for i in range(n)])
    m = FaceModel([Part(name, V, F, role=role), Part(name + "x", V[:3] * 0.5, [[0, 1, 2]])],
                  name=name)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "h.wrl"
        write_vrml(m, p)
        _assert_same(m, read_vrml(p))


# VTK's importer reports its own colour array one entry too long for the part with a
# Color node; the geometry, which is what is compared, is unaffected.
@pytest.mark.filterwarnings("ignore:PolyData mesh is not valid")
def test_pyvista_reads_the_written_file(tmp_path):
    """An independent VRML reader (VTK's importer) sees the same triangles."""
    pv = pytest.importorskip("pyvista")
    m = _synthetic_model()
    m = m.replace(parts=[p for n, p in m.parts.items() if n not in ("DEF",)])  # huge coords
    write_vrml(m, tmp_path / "m.wrl")
    mb = pv.read(tmp_path / "m.wrl")
    ours = sorted(_tri_keys(p.vertices[p.faces]) for p in m.parts.values())
    theirs = sorted(_tri_keys(b.points[b.regular_faces]) for b in mb if b is not None)
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs, strict=True):
        assert a == b


def _tri_keys(T: np.ndarray) -> list:
    """Triangles as float32 corner triples, rotated to start at the smallest corner."""
    T = np.asarray(T, np.float32)
    keys = []
    for t in T:
        rows = [tuple(r) for r in t.tolist()]
        k = rows.index(min(rows))
        keys.append(tuple(rows[k:] + rows[:k]))
    return sorted(keys)


def test_failed_write_leaves_the_previous_file(tmp_path, monkeypatch):
    """Writing is atomic: an error while formatting leaves the old file and no temporary."""
    import workbench.io.vrml as vrml

    target = tmp_path / "keep.wrl"
    target.write_text("old")

    def disk_full(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(vrml, "_rows", disk_full)
    with pytest.raises(OSError, match="disk full"):
        vrml.write_vrml(_synthetic_model(), target)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.wrl"]


def test_reader_rejects_meta_with_bad_role(tmp_path):
    m = FaceModel([Part("a", np.eye(3), [[0, 1, 2]])])
    write_vrml(m, tmp_path / "m.wrl")
    text = (tmp_path / "m.wrl").read_text().replace("role=skin", "role=nose")
    (tmp_path / "m.wrl").write_text(text)
    with pytest.raises(ParseError, match=r"m\.wrl:5: expected a part role"):
        read_vrml(tmp_path / "m.wrl")
