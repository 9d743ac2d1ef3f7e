"""PLY/STL reading: quiet, one clear error per bad file, polygons split exactly.

The bad files themselves are in the corpus (tests/data/bad/ply, stl, obj; their expected
messages are in test_bad_meshes.py). Here: no output of any kind while refusing them, the
``facewb`` exit code, and the readers against independent oracles (analytic areas,
VTK's reader and triangle filter, our own test writers in three encodings).
"""

from __future__ import annotations

import logging
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import ParseError
from workbench.io.meshfile import read_mesh

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"
_BAD_MESHES = sorted([*(BAD / "ply").iterdir(), *(BAD / "stl").iterdir(),
                      BAD / "obj" / "no_faces.obj"])


# -- test writers (independent of the reader) -------------------------------


def _ply(path: Path, fmt: str, V, faces, *, colors=None, vtype: str = "double",
         extras: bool = False) -> Path:
    """Write a PLY: vertices (x y z [nx ny nz] [red green blue]), faces (index lists
    [+ a flags byte]), and with ``extras`` an ignored 'edge' element."""
    V = np.asarray(V, dtype=np.float64)
    vprops = [(vtype, a) for a in "xyz"]
    if extras:
        vprops += [("float", "nx"), ("float", "ny"), ("float", "nz")]
    if colors is not None:
        vprops += [("uchar", "red"), ("uchar", "green"), ("uchar", "blue")]
    head = ["ply", f"format {fmt} 1.0", "comment written by the test", f"element vertex {len(V)}"]
    head += [f"property {t} {n}" for t, n in vprops]
    head += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    if extras:
        head += ["property uchar flags", "element edge 2", "property int vertex1",
                 "property int vertex2"]
    head.append("end_header")
    rows = []
    for i, v in enumerate(V):
        row = list(v) + ([0.0, 0.0, 1.0] if extras else [])
        rows.append(row + (list(colors[i]) if colors is not None else []))
    frows = [[len(f), *f] + ([7] if extras else []) for f in faces]
    erows = [[0, 1], [1, 2]] if extras else []
    if fmt == "ascii":
        def num(x, t):  # float properties as the float32 the binary files hold
            if t == "float":
                return repr(float(np.float32(x)))
            return repr(float(x)) if t == "double" else str(int(x))
        body = "".join(" ".join(num(x, t) for x, (t, _) in zip(r, vprops, strict=True)) + "\n"
                       for r in rows)
        body += "".join(" ".join(map(str, r)) + "\n" for r in frows + erows)
        path.write_text("\n".join(head) + "\n" + body)
        return path
    o = "<" if fmt == "binary_little_endian" else ">"
    code = {"double": "d", "float": "f", "uchar": "B"}
    out = bytearray(("\n".join(head) + "\n").encode())
    for r in rows:
        out += struct.pack(o + "".join(code[t] for t, _ in vprops), *r)
    for f in faces:
        out += struct.pack(f"{o}B{len(f)}i", len(f), *f)
        if extras:
            out += struct.pack("B", 7)
    for e in erows:
        out += struct.pack(o + "2i", *e)
    path.write_bytes(bytes(out))
    return path


_FORMATS = ["ascii", "binary_little_endian", "binary_big_endian"]


def _areas(V, F) -> np.ndarray:
    V, F = np.asarray(V), np.asarray(F)
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]),
                                axis=1)


def _shoelace(P2) -> float:
    x, y = np.asarray(P2).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _inside(q, P2) -> bool:
    """Brute-force ray casting: is the 2-D point q inside the polygon P2?"""
    c = False
    for (x1, y1), (x2, y2) in zip(P2, np.roll(P2, -1, axis=0), strict=True):
        if (y1 > q[1]) != (y2 > q[1]) and q[0] < x1 + (q[1] - y1) * (x2 - x1) / (y2 - y1):
            c = not c
    return c


def _vtk_area(path: Path) -> float:
    import pyvista as pv

    return float(pv.read(path).triangulate().compute_cell_sizes(length=False, volume=False)
                 ["Area"].sum())


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))  # a proper rotation


# -- refusing quietly ----------------------------------------------------------


@pytest.mark.parametrize("path", _BAD_MESHES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_bad_mesh_is_refused_without_any_output(path, capfd, caplog):
    caplog.set_level(logging.DEBUG)
    with pytest.raises(ParseError) as ei:
        read_mesh(path)
    out, err = capfd.readouterr()  # file-descriptor level: VTK's C++ logging would land here
    assert out == "" and err == ""
    assert caplog.records == []
    msg = str(ei.value)
    assert msg.startswith(f"{path}:") and "\n" not in msg
    assert ei.value.__cause__ is None


@pytest.mark.parametrize("rel", ["ply/empty.ply", "ply/truncated.ply", "stl/empty.stl",
                                 "stl/garbage.stl", "ply/face_out_of_range.ply",
                                 "obj/no_faces.obj"])
def test_facewb_info_on_a_bad_mesh_is_one_line_exit_2(rel):
    path = BAD / rel
    env = dict(os.environ, COLUMNS="200", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    res = subprocess.run([sys.executable, "-m", "workbench.cli", "info", str(path)],
                         capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 2, res.stderr
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"facewb: error: {path}:"), lines[0]
    assert not any(w in res.stderr for w in ("Traceback", "ERROR", "vtk", "Warning"))


def test_face_index_error_names_file_and_line():
    # the reviewer's case: '3 0 1 7' with 3 vertices (was "part 'mesh': face 0 refers ...")
    path = BAD / "ply" / "face_out_of_range.ply"
    with pytest.raises(ParseError) as ei:
        read_mesh(path)
    assert str(ei.value) == (f"{path}:14: expected vertex indices in 0..2 in face 0 (the file "
                             "has 3 vertices), found '7'")
    assert path.read_text().splitlines()[13] == "3 0 1 7"


# -- polygons --------------------------------------------------------------------


def test_quad_is_two_triangles_with_the_quad_area(tmp_path):
    R = _rotation(1)
    P2 = np.array([[0, 0], [3, 0], [3.5, 2], [0.5, 2]], dtype=float)  # a parallelogram, area 6
    V = np.c_[P2, np.zeros(4)] @ R.T + [1, 2, 3]
    for fmt in _FORMATS:
        p = _ply(tmp_path / f"quad-{fmt}.ply", fmt, V, [[0, 1, 2, 3]])
        m = read_mesh(p)
        F = m.skin.faces
        assert F.shape == (2, 3) and set(F.ravel()) == {0, 1, 2, 3}
        assert math.isclose(_areas(m.skin.vertices, F).sum(), 6.0, rel_tol=1e-12)
        # VTK keeps float32 points: its area agrees to float precision
        assert math.isclose(_areas(m.skin.vertices, F).sum(), _vtk_area(p), rel_tol=1e-6)
        n = np.cross(V[1] - V[0], V[3] - V[0])
        tn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        assert (tn @ n > 0).all()  # same orientation as the quad
        assert ("triangulated 1 convex polygon(s) as fans and 0 non-convex one(s) by ear "
                "clipping") in m.provenance.notes


def test_concave_quad_starting_at_a_convex_corner_is_ear_clipped(tmp_path):
    # B, C, D, A of the dart A(0,0) B(4,0) C(1,1) D(0,4): the fan from B would use the
    # outside diagonal B-D (triangles of areas 4 and 8 folded over each other).
    P2 = np.array([[4, 0], [1, 1], [0, 4], [0, 0]], dtype=float)
    assert _shoelace(P2) == 4.0
    V = np.c_[P2, np.zeros(4)]
    p = _ply(tmp_path / "dart.ply", "ascii", V, [[0, 1, 2, 3]])
    m = read_mesh(p)
    assert math.isclose(_areas(m.skin.vertices, m.skin.faces).sum(), 4.0, rel_tol=1e-12)
    assert math.isclose(_vtk_area(p), 4.0, rel_tol=1e-6)  # VTK's triangle filter agrees
    assert any("and 1 non-convex one(s) by ear clipping" in n for n in m.provenance.notes)


@pytest.mark.parametrize("n", [5, 6, 9])
def test_regular_polygon_area(tmp_path, n):
    t = 2 * np.pi * np.arange(n) / n
    V = np.c_[2 * np.cos(t), 2 * np.sin(t), np.zeros(n)] @ _rotation(n).T
    m = read_mesh(_ply(tmp_path / "ngon.ply", "binary_little_endian", V, [list(range(n))]))
    assert m.skin.n_faces == n - 2
    assert math.isclose(_areas(m.skin.vertices, m.skin.faces).sum(),
                        n / 2 * 4 * math.sin(2 * math.pi / n), rel_tol=1e-12)


@st.composite
def _star_polygon(draw):
    n = draw(st.integers(4, 10))
    gaps = np.array(draw(st.lists(st.floats(0.15, 1.0), min_size=n, max_size=n)))
    t = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
    r = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    P2 = np.c_[r * np.cos(t), r * np.sin(t)]
    shift = draw(st.integers(0, n - 1))  # any corner first, reflex ones included
    return np.roll(P2, shift, axis=0), draw(st.integers(0, 1000))


@settings(max_examples=60, deadline=None)
@given(_star_polygon())
def test_star_polygons_are_split_exactly(tmp_path_factory, case):
    # oracle: the polygon's own area (shoelace) and a ray-casting inside test
    P2, seed = case
    n = len(P2)
    R = _rotation(seed)
    V = np.c_[P2, np.zeros(n)] @ R.T
    p = _ply(tmp_path_factory.mktemp("star") / "star.ply", "ascii", V, [list(range(n))])
    m = read_mesh(p)
    F = m.skin.faces
    assert F.shape == (n - 2, 3)
    assert math.isclose(_areas(V, F).sum(), _shoelace(P2), rel_tol=1e-9)
    tn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    assert (tn @ R[:, 2] > 0).all()  # no triangle folded over
    for c in P2[F].mean(axis=1):
        assert _inside(c, P2)


# -- encodings --------------------------------------------------------------------


@st.composite
def _mesh(draw):
    n = draw(st.integers(3, 15))
    V = draw(st.lists(st.tuples(*[st.floats(-1e3, 1e3, allow_nan=False)] * 3),
                      min_size=n, max_size=n))
    faces = draw(st.lists(st.lists(st.integers(0, n - 1), min_size=3, max_size=3, unique=True),
                          min_size=1, max_size=12))
    return np.array(V), faces


@settings(max_examples=40, deadline=None)
@given(_mesh(), st.booleans())
def test_three_encodings_read_the_same_exact_mesh(tmp_path_factory, mesh, extras):
    V, faces = mesh
    d = tmp_path_factory.mktemp("enc")
    colors = np.arange(3 * len(V)).reshape(-1, 3) % 256
    for fmt in _FORMATS:
        m = read_mesh(_ply(d / f"{fmt}.ply", fmt, V, faces, colors=colors, extras=extras))
        assert m.skin.vertices.tobytes() == V.tobytes()  # doubles, bit for bit
        assert m.skin.faces.tolist() == faces
        assert np.array_equal(m.skin.vertex_colors, colors / 255.0)
        assert m.provenance.format == "ply"


def test_mixed_polygons_in_binary_match_ascii_and_vtk(tmp_path):
    # lists of varying length take the record-by-record path of the binary reader
    import pyvista as pv

    # a 3 x 2 grid (area 6) as quads, triangles and a hexagon with two flat corners (6, 10),
    # whose fan from corner 5 would start with a zero-area triangle
    grid = np.array([[x, y, 0.0] for y in range(3) for x in range(4)]) @ _rotation(7).T
    faces = [[0, 1, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7, 6], [4, 5, 9, 8],
             [5, 6, 7, 11, 10, 9]]
    got = {}
    for fmt in _FORMATS:
        p = _ply(tmp_path / f"{fmt}.ply", fmt, grid, faces, vtype="float", extras=True)
        got[fmt] = read_mesh(p)
    a = got["ascii"]
    for m in got.values():
        assert np.array_equal(m.skin.vertices, a.skin.vertices)
        assert np.array_equal(m.skin.faces, a.skin.faces)
    assert a.skin.n_faces == sum(len(f) - 2 for f in faces)
    A = _areas(a.skin.vertices, a.skin.faces)
    assert A.min() > 0.4 and math.isclose(A.sum(), 6.0, rel_tol=1e-6)
    ref = pv.read(tmp_path / "binary_big_endian.ply")
    assert np.allclose(a.skin.vertices, ref.points)
    assert math.isclose(A.sum(), _vtk_area(tmp_path / "ascii.ply"), rel_tol=1e-6)
    assert any("edge x2" in n for n in a.provenance.notes)


def test_degenerate_faces_dropped_with_a_note(tmp_path):
    V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    p = _ply(tmp_path / "d.ply", "ascii", V, [[0, 1, 2], [1, 1, 3], [1, 3, 3, 2, 2]])
    m = read_mesh(p)
    assert m.skin.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    assert "dropped 1 degenerate face(s) (fewer than 3 distinct vertices)" in m.provenance.notes


def test_float_colours_kept(tmp_path):
    p = tmp_path / "c.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                 "property double z\nproperty float red\nproperty float green\n"
                 "property float blue\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0 0.5 0.25 1\n1 0 0 0 0 0\n0 1 0 1 1 1\n3 0 1 2\n")
    m = read_mesh(p)
    assert m.skin.vertex_colors.tolist() == [[0.5, 0.25, 1], [0, 0, 0], [1, 1, 1]]


# -- STL ----------------------------------------------------------------------------


def _binary_stl(tris, header: bytes) -> bytes:
    out = header.ljust(80, b" ") + struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<12fH", 0, 0, 1, *np.ravel(t), 0)
    return out


def test_binary_stl_with_a_solid_header_is_binary(tmp_path):
    tris = [[(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(1, 0, 0), (1, 1, 0), (0, 1, 0)]]
    p = tmp_path / "cad.stl"
    p.write_bytes(_binary_stl(tris, b"solid part exported by a CAD tool"))
    m = read_mesh(p)
    assert m.skin.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    assert m.skin.faces.tolist() == [[0, 1, 2], [1, 3, 2]]


def test_ascii_stl_with_two_solids_matches_vtk(tmp_path):
    import pyvista as pv

    facet = ("facet normal 0 0 1\nouter loop\nvertex {} {} 0\nvertex {} {} 0\nvertex {} {} 0\n"
             "endloop\nendfacet\n")
    text = ("solid a\n" + facet.format(0, 0, 1, 0, 0, 1) + "endsolid a\n"
            "SOLID b\n  " + facet.format(1, 0, 1, 1, 0, 1).upper() + "ENDSOLID b\n")
    p = tmp_path / "two.stl"
    p.write_text(text)
    m = read_mesh(p)
    assert m.skin.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    assert m.skin.n_vertices == 4
    q = tmp_path / "one.stl"  # VTK reads one solid; compare on that
    q.write_text("solid a\n" + facet.format(0, 0, 1, 0, 0, 1) + facet.format(1, 0, 1, 1, 0, 1)
                 + "endsolid a\n")
    ref = pv.read(q)
    assert math.isclose(_areas(m.skin.vertices, m.skin.faces).sum(),
                        float(ref.compute_cell_sizes()["Area"].sum()), rel_tol=1e-12)


# -- fast paths agree with the token by token readers -------------------------------


def test_ascii_ply_table_path_matches_token_path(tmp_path):
    import pyvista as pv

    s = pv.Sphere(theta_resolution=12, phi_resolution=9)
    V, F = np.asarray(s.points, dtype=float), np.asarray(s.faces).reshape(-1, 4)[:, 1:]
    fast = _ply(tmp_path / "fast.ply", "ascii", V, F.tolist(), extras=True)
    lines = fast.read_text().splitlines()
    k = lines.index("end_header") + 1
    lines[k] = lines[k].replace(" 0.0 0.0 1.0", " nan 0.0 1.0")  # a NaN normal: not a table
    slow = tmp_path / "slow.ply"
    slow.write_text("\n".join(lines) + "\n")
    a, b = read_mesh(fast), read_mesh(slow)
    assert a.skin.vertices.tobytes() == b.skin.vertices.tobytes() == V.tobytes()
    assert a.skin.faces.tolist() == b.skin.faces.tolist() == F.tolist()


def test_ascii_stl_table_path_matches_line_path(tmp_path):
    import pyvista as pv

    fast = tmp_path / "fast.stl"
    pv.Sphere(theta_resolution=12, phi_resolution=9).save(fast, binary=False)
    slow = tmp_path / "slow.stl"  # upper-case keywords: read line by line
    slow.write_text(fast.read_text().upper())
    a, b = read_mesh(fast), read_mesh(slow)
    assert a.skin.vertices.tobytes() == b.skin.vertices.tobytes()
    assert a.skin.faces.tolist() == b.skin.faces.tolist()
    assert a.skin.n_faces == 12 * 7 * 2
