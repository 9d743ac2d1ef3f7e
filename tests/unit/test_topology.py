"""Tests of workbench.geometry.topology against analytic cases, brute force and MeshLab."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest
from grids import face_grid, grid
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.errors import ModelError
from workbench.geometry import topology as T

# -- mesh builders -----------------------------------------------------------


def torus_grid(n: int = 12, m: int = 8, R: float = 3.0, r: float = 1.0):
    """Closed torus: an n x m grid with both directions wrapped."""
    u, v = np.meshgrid(np.arange(n) * 2 * np.pi / n, np.arange(m) * 2 * np.pi / m, indexing="ij")
    V = np.c_[((R + r * np.cos(v)) * np.cos(u)).ravel(), ((R + r * np.cos(v)) * np.sin(u)).ravel(),
              (r * np.sin(v)).ravel()]
    F = []
    for i in range(n):
        for j in range(m):
            a, b = i * m + j, ((i + 1) % n) * m + j
            c, d = ((i + 1) % n) * m + (j + 1) % m, i * m + (j + 1) % m
            F += [[a, b, c], [a, c, d]]
    return V, np.array(F)


def cube():
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    F = [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
    return V, np.array(F)


def disc(n: int = 10):
    t = np.arange(n) * 2 * np.pi / n
    V = np.vstack([[0, 0, 0], np.c_[np.cos(t), np.sin(t), np.zeros(n)]])
    F = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    return V, F


def annulus(n: int = 12):
    t = np.arange(n) * 2 * np.pi / n
    V = np.vstack([np.c_[np.cos(t), np.sin(t), np.zeros(n)],
                   np.c_[2 * np.cos(t), 2 * np.sin(t), np.zeros(n)]])
    F = []
    for i in range(n):
        a, b, c, d = i, (i + 1) % n, n + (i + 1) % n, n + i
        F += [[a, d, c], [a, c, b]]
    return V, np.array(F)


def moebius(n: int = 12):
    F = []
    for i in range(n):
        a, b = 2 * i, 2 * i + 1
        if i < n - 1:
            c, d = 2 * i + 2, 2 * i + 3
        else:  # the half twist: the last strip joins the first one upside down
            c, d = 1, 0
        F += [[a, c, b], [b, c, d]]
    t = np.arange(n) * 2 * np.pi / n
    V = np.zeros((2 * n, 3))
    for i in range(n):
        for s, k in ((-0.3, 0), (0.3, 1)):
            w = s * np.cos(t[i] / 2)
            V[2 * i + k] = [(2 + w) * np.cos(t[i]), (2 + w) * np.sin(t[i]), s * np.sin(t[i] / 2)]
    return V, np.array(F)


# -- brute-force oracles -----------------------------------------------------


def brute_edge_counts(F) -> Counter:
    c: Counter = Counter()
    for f in np.asarray(F).tolist():
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            if a != b:
                c[(min(a, b), max(a, b))] += 1
    return c


def brute_fans(F, v: int) -> int:
    """Number of groups of faces at v joined through edges containing v."""
    faces = [tuple(f) for f in np.asarray(F).tolist() if v in f]
    parent = list(range(len(faces)))

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for i, j in itertools.combinations(range(len(faces)), 2):
        shared = set(faces[i]) & set(faces[j])
        if v in shared and len(shared) >= 2:
            parent[find(i)] = find(j)
    return len({find(i) for i in range(len(faces))})


def brute_components(F, n) -> int:
    adj = {v: set() for v in range(n)}
    for f in np.asarray(F).tolist():
        for a, b in itertools.combinations(f, 2):
            adj[a].add(b)
            adj[b].add(a)
    used = set(np.asarray(F).ravel().tolist())
    seen, count = set(), 0
    for s in sorted(used):
        if s in seen:
            continue
        count += 1
        stack = [s]
        while stack:
            x = stack.pop()
            if x not in seen:
                seen.add(x)
                stack.extend(adj[x] - seen)
    return count


def check_loops(F, loops, closed_expected=True):
    """Every loop edge is a boundary edge; closed loops use each exactly once."""
    counts = brute_edge_counts(F)
    boundary = {e for e, c in counts.items() if c == 1}
    used = Counter()
    for lp in loops:
        pairs = zip(lp, np.roll(lp, -1), strict=True) if closed_expected else zip(lp[:-1], lp[1:],
                                                                                  strict=True)
        for a, b in pairs:
            e = (min(a, b), max(a, b))
            assert e in boundary, f"loop edge {e} is not a boundary edge"
            used[e] += 1
    assert set(used) == boundary
    assert all(c == 1 for c in used.values())


# -- analytic cases ----------------------------------------------------------


def test_cube_is_a_closed_genus_0_surface():
    V, F = cube()
    r = T.measure(V, F)
    assert (r.n_vertices, r.n_faces, r.n_edges) == (8, 12, 18)
    assert T.euler_characteristic(F) == 2
    assert r.genus == (0,) and r.is_closed and r.oriented and r.is_manifold
    assert r.n_boundary_loops == 0 and T.boundary_loops(F) == []


def test_pyvista_sphere_has_genus_0():
    pv = pytest.importorskip("pyvista")
    s = pv.Sphere(theta_resolution=16, phi_resolution=12).triangulate().clean()
    F = s.faces.reshape(-1, 4)[:, 1:]
    assert T.genus(F).tolist() == [0]
    assert T.euler_characteristic(F) == 2


@pytest.mark.parametrize("n,m", [(12, 8), (5, 3)])
def test_torus_has_genus_1(n, m):
    V, F = torus_grid(n, m)
    r = T.measure(V, F)
    assert r.genus == (1,) and T.euler_characteristic(F) == 0
    assert r.is_closed and r.oriented


def test_torus_with_a_hole_keeps_genus_1():
    V, F = torus_grid(12, 8)
    F = F[2:]  # one quad out: a 4-edge hole
    r = T.measure(V, F)
    assert r.genus == (1,) and r.boundary_loop_lengths == (4,)


def test_two_spheres_are_two_components():
    V, F = cube()
    V2, F2 = torus_grid()
    F_all = np.vstack([F, F2 + len(V)])
    V_all = np.vstack([V, V2])
    labels = T.connected_components(F_all, len(V_all))
    assert labels[: len(V)].tolist() == [0] * len(V)
    assert labels[len(V):].tolist() == [1] * len(V2)
    assert T.measure(V_all, F_all).genus == (0, 1)
    assert T.face_components(F_all).tolist() == [0] * len(F) + [1] * len(F2)


def test_disc_has_one_ordered_loop():
    V, F = disc(10)
    loops = T.boundary_loops(F)
    assert len(loops) == 1
    # counter-clockwise faces: the rim runs 1, 2, ..., 10
    assert loops[0].tolist() == list(range(1, 11))
    assert T.genus(F).tolist() == [0]
    check_loops(F, loops)


def test_annulus_has_two_loops():
    V, F = annulus(12)
    r = T.measure(V, F)
    assert r.boundary_loop_lengths == (12, 12) and r.genus == (0,)
    assert T.euler_characteristic(F) == 0
    check_loops(F, T.boundary_loops(F))


def test_face_grid_has_outer_border_eyes_and_mouth():
    V, F, info = face_grid()
    r = T.measure(V, F)
    lengths = info["loop_lengths"]
    assert r.n_boundary_loops == 4
    assert sorted(r.boundary_loop_lengths) == sorted(lengths.values())
    assert r.genus == (0,) and r.oriented and r.is_manifold
    assert T.euler_characteristic(F) == 2 - 4
    loops = T.boundary_loops(F)
    check_loops(F, loops)
    as_sets = [sorted(lp.tolist()) for lp in loops]
    for name, verts in info["openings"].items():
        assert verts in as_sets, name
    # loops follow the face orientation: each (a, b) step is a directed boundary edge
    directed = {tuple(e) for e in T.boundary_edges(F).tolist()}
    for lp in loops:
        assert all((int(a), int(b)) in directed for a, b in zip(lp, np.roll(lp, -1), strict=True))


def test_face_grid_with_an_open_mouth_gap_has_the_same_topology():
    V0, F0, _ = face_grid(gap=0.0)
    V1, F1, _ = face_grid(gap=1.0)
    assert np.array_equal(F0, F1)
    assert T.measure(V0, F0) == T.measure(V1, F1)


def test_two_triangles_sharing_a_vertex_make_one_non_manifold_vertex():
    F = np.array([[0, 1, 2], [0, 3, 4]])
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]], float)
    r = T.measure(V, F)
    assert T.non_manifold_vertices(F).tolist() == [0]
    assert r.n_non_manifold_edges == 0 and r.n_components == 1
    assert r.genus == (-1,)  # undefined on a non-manifold surface
    assert T.face_components(F).tolist() == [0, 1]  # MeshLab's edge-joined notion
    # one rim around both triangles, through the pinch twice
    loops = T.boundary_loops(F)
    assert [lp.tolist() for lp in loops] == [[0, 1, 2, 0, 3, 4]]
    check_loops(F, loops)


def test_three_triangles_on_one_edge_make_one_non_manifold_edge():
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    assert T.non_manifold_edges(F).tolist() == [[0, 1]]
    assert T.non_manifold_vertices(F).tolist() == []
    assert T.genus(F).tolist() == [-1]
    loops = T.boundary_loops(F)
    # six boundary edges, three at each of vertices 0 and 1: the walk cannot
    # close and runs from the loose end at 1 to the loose end at 0
    assert [lp.tolist() for lp in loops] == [[1, 2, 0, 3, 1, 4, 0]]
    check_loops(F, loops, closed_expected=False)
    r = T.measure(np.random.default_rng(0).random((5, 3)), F)
    assert r.n_open_boundary_chains == 1 and r.n_non_manifold_edges == 1
    assert r.boundary_loop_lengths == (6,)


def test_pinch_between_two_holes_keeps_two_loops():
    # two diagonal quads removed from a grid touch at vertex (2, 2)
    V, F = grid(5, 5, skip={(1, 1), (2, 2)})
    pinch = 2 * 5 + 2
    loops = T.boundary_loops(F)
    inner = [lp for lp in loops if len(lp) == 4]
    assert len(inner) == 2
    assert all(list(lp).count(pinch) == 1 for lp in inner)
    assert T.non_manifold_vertices(F).tolist() == [pinch]
    check_loops(F, loops)


def test_moebius_strip_is_not_orientable():
    V, F = moebius(12)
    r = T.measure(V, F)
    assert not r.oriented
    assert r.n_boundary_loops == 1 and r.boundary_loop_lengths == (24,)
    assert T.euler_characteristic(F) == 0
    assert r.genus == (-1,)  # 2 - b - chi = 1 is odd


def test_reversed_face_breaks_orientation():
    V, F = cube()
    F = F.copy()
    F[3] = F[3][::-1]
    assert not T.is_consistently_oriented(F)


def test_degenerate_and_duplicate_faces():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 1, 3], [1, 1, 2], [2, 1, 0], [1, 4, 2], [4, 2, 1]])
    # face 1 is collinear, face 2 repeats vertex 1
    assert T.degenerate_faces(V, F).tolist() == [1, 2]
    # faces 3 (reversed) and 5 (rotated) repeat earlier vertex sets
    assert T.duplicate_faces(F).tolist() == [3, 5]
    # scale-free: the same mesh in micrometres or kilometres
    for s in (1e-6, 1e3):
        assert T.degenerate_faces(V * s, F).tolist() == [1, 2]


def test_nearly_collinear_face_at_model_scale():
    V = np.array([[0, 0, 0], [100, 0, 0], [50, 1e-10, 0], [0, 100, 0]], float)
    F = np.array([[0, 1, 2], [0, 1, 3]])
    assert T.degenerate_faces(V, F).tolist() == [0]
    assert T.degenerate_faces(V, F, eps=0).tolist() == []


def test_unreferenced_vertices():
    F = np.array([[0, 2, 3]])
    assert T.unreferenced_vertices(F, 6).tolist() == [1, 4, 5]
    assert T.connected_components(F, 6).tolist() == [0, -1, 0, 0, -1, -1]
    assert T.measure(np.zeros((6, 3)), F).n_unreferenced_vertices == 3


def test_flipped_faces_on_a_folded_grid():
    V0, F = grid(4, 4)
    V1 = V0.copy()
    centre = 1 * 4 + 1
    V1[centre, :2] = [-1.5, -1.5]  # pull vertex (1, 1) across its neighbours
    flipped = T.flipped_faces_against(V0, V1, F)
    # oracle: shoelace sign of each triangle in the plane
    def signed(V):
        P = V[F][:, :, :2]
        return (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) - (
            P[:, 2, 0] - P[:, 0, 0]) * (P[:, 1, 1] - P[:, 0, 1])
    expected = np.flatnonzero(np.sign(signed(V0)) * np.sign(signed(V1)) < 0)
    assert len(expected) > 0
    assert flipped.tolist() == expected.tolist()
    assert T.flipped_faces_against(V0, V0, F).tolist() == []


def test_bad_inputs_raise_model_errors():
    with pytest.raises(ModelError, match="face 1 refers to vertex"):
        T.measure(np.zeros((3, 3)), np.array([[0, 1, 2], [0, 1, 3]]))
    with pytest.raises(ModelError, match="triangle"):
        T.edges(np.array([[0, 1, 2, 3]]))
    with pytest.raises(ModelError, match="negative"):
        T.edges(np.array([[0, -1, 2]]))
    with pytest.raises(ModelError, match="both be"):
        T.flipped_faces_against(np.zeros((3, 3)), np.zeros((4, 3)), [[0, 1, 2]])


def test_report_as_dict_is_json_ready():
    import json

    V, F, _ = face_grid()
    d = T.measure(V, F).as_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["n_boundary_loops"] == 4 and isinstance(d["genus"], list)


def test_empty_mesh():
    r = T.measure(np.zeros((2, 3)), np.zeros((0, 3), int))
    assert r.n_faces == 0 and r.n_components == 0 and r.n_unreferenced_vertices == 2


# -- hypothesis against brute force ------------------------------------------

small_faces = st.integers(min_value=1, max_value=12).flatmap(
    lambda m: st.lists(
        st.lists(st.integers(0, 7), min_size=3, max_size=3, unique=True), min_size=m, max_size=m
    )
)


@settings(max_examples=150, deadline=None)
@given(small_faces)
def test_edge_measures_match_brute_force(faces):
    F = np.array(faces)
    counts = brute_edge_counts(F)
    E, c = T.edge_face_counts(F)
    assert {tuple(e): int(k) for e, k in zip(E.tolist(), c, strict=True)} == dict(counts)
    assert T.edges(F).tolist() == [list(e) for e in sorted(counts)]
    assert sorted(map(tuple, np.sort(T.boundary_edges(F), axis=1).tolist())) == sorted(
        e for e, k in counts.items() if k == 1)
    assert sorted(map(tuple, T.non_manifold_edges(F).tolist())) == sorted(
        e for e, k in counts.items() if k > 2)
    used = sorted(set(F.ravel().tolist()))
    assert T.non_manifold_vertices(F).tolist() == [v for v in used if brute_fans(F, v) > 1]
    labels = T.connected_components(F, 8)
    assert labels.max() + 1 == brute_components(F, 8)
    for f in F:  # a face never spans two components
        assert len(set(labels[f].tolist())) == 1
    # the loops walk every boundary edge exactly once, open chains included
    loops, closed = T._Topo(F).walk  # the walk with its per-loop "closed" flags
    assert [lp.tolist() for lp in loops] == [lp.tolist() for lp in T.boundary_loops(F)]
    walked: Counter = Counter()
    for lp, ok in zip(loops, closed, strict=True):
        steps = zip(lp, np.roll(lp, -1), strict=True) if ok else zip(lp[:-1], lp[1:], strict=True)
        walked.update((min(a, b), max(a, b)) for a, b in steps)
    assert dict(walked) == {e: 1 for e, k in counts.items() if k == 1}
    if T.non_manifold_edges(F).size == 0:
        assert all(closed)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_orientation_and_duplicates_on_a_shuffled_grid(data):
    V, F = grid(5, 4)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    # rotating the corners of faces keeps the orientation
    F = np.array([np.roll(f, rng.integers(3)) for f in F])
    assert T.is_consistently_oriented(F)
    flip = data.draw(st.lists(st.integers(0, len(F) - 1), max_size=4, unique=True))
    G = F.copy()
    G[flip] = G[flip][:, ::-1]
    # flipping a proper, non-empty subset of a connected grid breaks consistency
    assert T.is_consistently_oriented(G) == (len(flip) == 0)
    dup = data.draw(st.lists(st.integers(0, len(F) - 1), max_size=4))
    H = np.vstack([F, F[dup][:, ::-1]]) if dup else F
    assert T.duplicate_faces(H).tolist() == list(range(len(F), len(F) + len(dup)))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_flipped_faces_match_planar_orientation(seed):
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    P = rng.random((30, 2))
    F = Delaunay(P).simplices
    V0 = np.c_[P, np.zeros(len(P))]
    V1 = V0 + np.c_[rng.normal(0, 0.15, (len(P), 2)), np.zeros(len(P))]

    def shoelace(V):
        A, B, C = V[F][:, 0, :2], V[F][:, 1, :2], V[F][:, 2, :2]
        return (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (B[:, 1] - A[:, 1])

    s0, s1 = shoelace(V0), shoelace(V1)
    expected = np.flatnonzero(s0 * s1 < 0)
    assert T.flipped_faces_against(V0, V1, F).tolist() == expected.tolist()


# -- MeshLab as a second library ---------------------------------------------


def _pymeshlab_measures(V, F) -> dict:
    pml = pytest.importorskip("pymeshlab")
    ms = pml.MeshSet()
    ms.add_mesh(pml.Mesh(vertex_matrix=np.asarray(V, float), face_matrix=np.asarray(F, np.int32)))
    return ms.get_topological_measures()


def _random_shape(seed: int):
    """A pyvista shape, decimated or perturbed, with holes cut and maybe fins added."""
    pv = pytest.importorskip("pyvista")
    rng = np.random.default_rng(seed)
    kind = seed % 4
    if kind == 0:
        mesh = pv.Sphere(theta_resolution=int(rng.integers(10, 24)),
                         phi_resolution=int(rng.integers(8, 20)))
    elif kind == 1:
        mesh = pv.ParametricTorus(u_res=int(rng.integers(12, 30)), v_res=int(rng.integers(8, 16)))
    elif kind == 2:
        mesh = pv.Cylinder(resolution=int(rng.integers(8, 30)), capping=True)
    else:
        mesh = pv.Icosphere(nsub=int(rng.integers(1, 3)))
    mesh = mesh.triangulate().clean()
    if rng.random() < 0.5:
        mesh = mesh.decimate(float(rng.uniform(0.1, 0.5)))
    V = np.array(mesh.points, dtype=float)
    F = mesh.faces.reshape(-1, 4)[:, 1:].astype(np.int64)
    V += rng.normal(0, 0.002, V.shape)
    # cut holes: drop the faces whose centroid falls in a few random balls
    C = V[F].mean(axis=1)
    keep = np.ones(len(F), bool)
    for _ in range(int(rng.integers(0, 4))):
        centre = V[rng.integers(len(V))]
        keep &= np.linalg.norm(C - centre, axis=1) > rng.uniform(0.05, 0.35)
    F = F[keep]
    # fins: an extra triangle on an existing edge makes it non-manifold
    n_fins = int(rng.integers(0, 3)) if rng.random() < 0.3 else 0
    for _ in range(n_fins):
        a, b = F[rng.integers(len(F))][:2]
        V = np.vstack([V, V[a] + rng.normal(0, 0.05, 3)])
        F = np.vstack([F, [[a, b, len(V) - 1]]])
    return V, F


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_measures_agree_with_pymeshlab(seed):
    V, F = _random_shape(seed)
    if len(F) == 0:
        return
    ml = _pymeshlab_measures(V, F)
    r = T.measure(V, F)
    assert r.n_edges == ml["edges_number"]
    assert r.n_boundary_edges == ml["boundary_edges"]
    # MeshLab's count of non-manifold edges walks its face ring per edge and
    # sometimes counts one edge once per face; the faces on them are unambiguous
    nm = {tuple(e) for e in T.non_manifold_edges(F).tolist()}
    on_nm = sum(
        any((min(a, b), max(a, b)) in nm for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])))
        for f in F.tolist()
    )
    assert on_nm == ml["incident_faces_on_non_two_manifold_edges"]
    assert (r.n_non_manifold_edges > 0) == (ml["non_two_manifold_edges"] > 0)
    assert r.n_unreferenced_vertices == ml["unreferenced_vertices"]
    assert int(T.face_components(F).max()) + 1 == ml["connected_components_number"]
    if r.n_non_manifold_edges == 0:
        # MeshLab leaves the endpoints of non-manifold edges out of this count
        assert r.n_non_manifold_vertices == ml["non_two_manifold_vertices"]
    if ml["is_mesh_two_manifold"]:
        assert r.is_manifold
        assert r.n_boundary_loops == ml["number_holes"]
        assert r.total_genus == ml["genus"]
        assert r.n_components == ml["connected_components_number"]
