"""The generated generic heads: topology, feature points, accessories, reproducibility.

Each model is generated once per test session (:func:`generated`, about 1 s
for generic-a and 3 s for generic-b) and shared by the tests.
"""

from __future__ import annotations

import filecmp
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from facewb_datasets.facegen import VARIANTS
from facewb_datasets.facegen.build import make_head
from facewb_datasets.facegen.dataset import write_model
from facewb_datasets.facegen.head import (
    HeadShape,
    Superellipsoid,
    _exit_distance,
    direction_to_domain,
    domain_to_direction,
)
from facewb_datasets.facegen.landmarks import _subnasale
from facewb_datasets.facegen.openings import _assemble, offset_rings, stitch
from facewb_datasets.facegen.triangulate import points_in_polygon
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import ModelError
from workbench.geometry import topology

REPO = Path(__file__).resolve().parents[2]
NAMES = list(VARIANTS)
LIPS_IN = ["2.2", "2.3", "2.4", "2.5", "2.6", "2.7", "2.8", "2.9"]
ACCESSORIES = ("eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower", "tongue")


@cache
def generated(name):
    return make_head(name)


def model(name):
    return generated(name)[0]


def skin(name):
    return generated(name)[1]


def edges_of(F):
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return E


def boundary_loops(F):
    """Boundary loops as vertex lists, from edges used by one face only (brute force)."""
    E = np.sort(edges_of(F), axis=1)
    uniq, count = np.unique(E, axis=0, return_counts=True)
    bnd = uniq[count == 1]
    nbr = {}
    for a, b in bnd.tolist():
        nbr.setdefault(a, []).append(b)
        nbr.setdefault(b, []).append(a)
    assert all(len(v) == 2 for v in nbr.values()), "a boundary vertex with != 2 boundary edges"
    seen, loops = set(), []
    for start in nbr:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            nxt = [n for n in nbr[cur] if n != prev][0]
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(loop)
    return loops


# -- helpers against independent oracles ------------------------------------------


@settings(max_examples=50, deadline=None)
@given(st.floats(-20, 20), st.floats(-20, 20))
def test_domain_round_trip(u, v):
    w = np.array([[u, v]])
    d = domain_to_direction(w)
    assert np.isclose(np.linalg.norm(d), 1.0)
    assert np.allclose(direction_to_domain(d), w, atol=1e-9 * (1 + u * u + v * v))


def test_domain_is_conformal():
    # the Jacobian of the map to the sphere is a scaled rotation everywhere
    rng = np.random.default_rng(1)
    for w in rng.uniform(-6, 6, size=(20, 2)):
        h = 1e-6
        d0 = domain_to_direction(w[None])[0]
        du = (domain_to_direction((w + [h, 0])[None])[0] - d0) / h
        dv = (domain_to_direction((w + [0, h])[None])[0] - d0) / h
        assert np.isclose(du @ dv, 0, atol=1e-5 * (du @ du))
        assert np.isclose(du @ du, dv @ dv, rtol=1e-4)


@settings(max_examples=25, deadline=None)
@given(st.floats(2.0, 4.0), st.floats(-30, 30))
def test_superellipsoid_exit_against_bisection(n, pitch):
    body = Superellipsoid((1.0, 2.0, -3.0), (40.0, 55.0, 30.0), n, pitch=pitch)
    rng = np.random.default_rng(2)
    d = rng.normal(size=(30, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c = np.array([0.0, 0.0, 0.0])
    t = _exit_distance(body, c, d)
    cp, sp = np.cos(np.radians(pitch)), np.sin(np.radians(pitch))
    R = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])

    def inside(p):
        u = ((p - np.array(body.centre)) @ R.T) / np.array(body.axes)
        return (np.abs(u) ** n).sum(axis=1) <= 1

    lo, hi = np.zeros(len(d)), np.full(len(d), 500.0)
    for _ in range(80):
        mid = (lo + hi) / 2
        ins = inside(c + mid[:, None] * d)
        lo, hi = np.where(ins, mid, lo), np.where(ins, hi, mid)
    assert np.allclose(t, lo, atol=1e-6)


def test_stitch_zipper():
    pa = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    pb = np.linspace(0, 2 * np.pi, 11, endpoint=False) + 0.1
    T = stitch(pa, pb)
    assert len(T) == 7 + 11
    # every ring edge appears exactly once, and each triangle has one ring edge
    ring_a = {tuple(sorted((i, (i + 1) % 7))) for i in range(7)}
    ring_b = {tuple(sorted((7 + j, 7 + (j + 1) % 11))) for j in range(11)}
    found = [tuple(sorted(e)) for e in edges_of(T).tolist()]
    for e in ring_a | ring_b:
        assert found.count(e) == 1


def test_points_in_polygon_square_and_circle():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    P = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, -0.1], [0.99, 0.99]])
    assert points_in_polygon(P, sq).tolist() == [True, False, False, True]
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circle = np.stack([np.cos(t), np.sin(t)], 1)
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1.2, 1.2, size=(500, 2))
    r = np.linalg.norm(Q, axis=1)
    sure = np.abs(r - 1) > 0.01
    assert (points_in_polygon(Q, circle)[sure] == (r < 1)[sure]).all()


def sphere(R):
    return HeadShape(centre=(0.0, 0.0, 0.0), bodies=(Superellipsoid((0, 0, 0), (R, R, R)),))


@settings(max_examples=25, deadline=None)
@given(st.floats(0.3, 1.5), st.floats(0.5, 15.0), st.integers(8, 40), st.floats(30, 120))
def test_offset_rings_on_a_sphere(r0, d, n, R):
    # a domain circle around the top of a sphere centred on the star centre: the
    # spokes are meridians, so ring points are exactly d mm of great circle away
    a = 2 * np.pi * np.arange(n) / n
    w0 = r0 * np.stack([np.cos(a), np.sin(a)], 1)
    dist = np.array([[0.5 * d] * n, [d] * n])
    W = offset_rings(sphere(R), w0, dist)
    polar0 = 2 * np.arctan(r0 / 2)
    for k in range(2):
        r = np.linalg.norm(W[k], axis=1)
        assert np.allclose(2 * np.arctan(r / 2) - polar0, dist[k] / R, rtol=1e-4, atol=1e-9)
        # on the spoke of its loop vertex: same direction from the origin
        assert np.allclose(W[k] / r[:, None], w0 / r0, atol=1e-9)


def test_offset_rings_either_sense_and_too_far():
    a = 2 * np.pi * np.arange(12) / 12
    w0 = 0.8 * np.stack([np.cos(a), np.sin(a)], 1)
    one = offset_rings(sphere(50.0), w0, np.full((1, 12), 3.0))
    other = offset_rings(sphere(50.0), w0[::-1], np.full((1, 12), 3.0))
    assert np.allclose(one[0], other[0][::-1])
    # a spoke cannot reach past the bottom of the sphere (the domain goes to infinity
    # there, but the skin along it is shorter than half the circumference)
    with pytest.raises(ModelError, match="spoke"):
        offset_rings(sphere(50.0), w0, np.full((1, 12), 200.0))


def test_crossing_rings_are_refused():
    a = 2 * np.pi * np.arange(8) / 8
    inner = np.stack([np.cos(a), np.sin(a)], 1)
    outer = 2 * inner
    outer[[2, 3]] = outer[[3, 2]]  # two spokes swapped: their quads fold over
    with pytest.raises(ModelError, match="cross"):
        _assemble([inner, outer], [a, a], [np.zeros(8)] * 2, [{}, {}])
    band = _assemble([inner, 2 * inner], [a, a], [np.zeros(8)] * 2, [{}, {}])
    assert len(band.faces) == 16


@settings(max_examples=30, deadline=None)
@given(st.floats(-8.0, 4.0), st.floats(100.0, 110.0), st.floats(2.0, 8.0))
def test_subnasale_is_the_corner_under_the_nose(y_corner, z_corner, round_mm):
    # a profile of two straight pieces (columella back from the tip, lip down to
    # its most forward point) with a rounded corner: 9.15 is at the corner, the
    # point farthest behind the tip-lip chord (brute force over the samples)
    y = np.linspace(30, -30, 1201)
    tip, lip = np.array([10.0, 120.0]), np.array([-18.0, 112.0])
    corner = np.array([y_corner, z_corner])
    z = np.where(y > y_corner, np.interp(y, [y_corner, tip[0]], [z_corner, tip[1]]),
                 np.interp(y, [lip[0], y_corner], [lip[1], z_corner]))
    z = z + round_mm * 0.1 * np.exp(-0.5 * ((y - y_corner) / round_mm) ** 2)
    P = np.stack([np.zeros_like(y), y, z], 1)
    i_tip, i_lip = int(np.argmin(np.abs(y - tip[0]))), int(np.argmin(np.abs(y - lip[0])))
    i = _subnasale(P, i_tip, i_lip)
    chord = np.interp(y, [y[i_lip], y[i_tip]], [z[i_lip], z[i_tip]])
    between = (y < y[i_tip]) & (y > y[i_lip])
    assert i == np.flatnonzero(between)[np.argmax((chord - z)[between])]
    assert abs(P[i, 1] - corner[0]) < 1.0
    assert _subnasale(P, i_lip, i_tip) == i  # either order


# -- the models -------------------------------------------------------------------


@pytest.mark.parametrize("name,lo,hi", [("generic-a", 2500, 4500), ("generic-b", 12000, 20000)])
def test_vertex_counts(name, lo, hi):
    assert lo <= model(name).skin.n_vertices <= hi


def test_models_differ():
    a, b = model("generic-a"), model("generic-b")
    assert set(a.feature_points) == set(b.feature_points)
    assert len(a.feature_points) == 83 and "11.5" not in a.feature_points
    assert a.skin.n_vertices * 3 < b.skin.n_vertices
    # different proportions: wider face, fuller lips
    assert np.ptp(b.skin.vertices[:, 0]) > np.ptp(a.skin.vertices[:, 0])
    lip = lambda m: m.position("8.1")[1] - m.position("8.2")[1]  # noqa: E731
    assert lip(b) > lip(a)


def test_unknown_model_is_refused(tmp_path):
    with pytest.raises(ModelError, match="generic-a"):
        make_head("generic-z")
    m = model("generic-a").replace(name="other")
    with pytest.raises(ModelError, match="not a generated model"):
        write_model(m, tmp_path)


@pytest.mark.parametrize("name", NAMES)
def test_openings_are_boundary_loops(name):
    m, s = model(name), skin(name)
    loops = boundary_loops(m.skin.faces)
    # the library's loops are the brute-force ones
    lib = topology.boundary_loops(m.skin.faces)
    assert sorted(map(sorted, loops)) == sorted(sorted(lp.tolist()) for lp in lib)
    assert len(loops) == 4  # mouth, two eyes, neck
    fp = m.feature_points
    sets = [set(lp) for lp in loops]

    def loop_with(ids):
        hits = [k for k, ls in enumerate(sets) if all(fp[i].vertex in ls for i in ids)]
        assert len(hits) == 1, ids
        return loops[hits[0]]

    mouth = loop_with(LIPS_IN)
    eye_l = loop_with(["3.1", "3.3", "3.7", "3.11"])
    eye_r = loop_with(["3.2", "3.4", "3.8", "3.12"])
    assert set(mouth) == set(s.mouth.tolist())
    assert set(eye_l) == set(s.eye_l.tolist()) and set(eye_r) == set(s.eye_r.tolist())
    neck = [lp for lp in loops if lp not in (mouth, eye_l, eye_r)][0]
    assert set(neck) == set(s.neck.tolist())
    for fid in LIPS_IN + ["3.1", "3.3", "3.7", "3.11", "3.2", "3.4", "3.8", "3.12"]:
        assert fp[fid].part == "skin"
    # the outer lip contour and the lid creases are not on a loop
    for fid in ("8.1", "8.3", "3.13", "3.9"):
        assert all(fp[fid].vertex not in ls for ls in sets)


@pytest.mark.parametrize("name", NAMES)
def test_no_edge_joins_upper_and_lower_lip(name):
    s = skin(name)
    E = edges_of(s.F)
    side = s.lip_side
    assert (side == 1).sum() > 3 and (side == -1).sum() > 3
    assert not ((side[E[:, 0]] * side[E[:, 1]]) == -1).any()
    # only the corners are shared: every inner-contour vertex is on one lip or a corner
    m = model(name)
    corners = {m.feature_point("2.4").vertex, m.feature_point("2.5").vertex}
    assert set(np.flatnonzero(side == 0)) & set(s.mouth.tolist()) == corners
    # the lips touch: upper and lower middle of the inner contour are close, not joined
    gap = np.linalg.norm(m.position("2.2") - m.position("2.3"))
    assert 0.0 < gap < 1.0


@pytest.mark.parametrize("name", NAMES)
def test_skin_is_clean(name):
    m = model(name)
    V, F = m.skin.vertices, m.skin.faces
    # manifold, consistently oriented: every directed edge once, interior edges twice
    E = edges_of(F)
    directed = np.unique(E, axis=0)
    assert len(directed) == len(E), "a directed edge used twice: inconsistent orientation"
    und, count = np.unique(np.sort(E, axis=1), axis=0, return_counts=True)
    assert count.max() <= 2
    # no degenerate faces
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    area = 0.5 * np.linalg.norm(n, axis=1)
    assert area.min() > 1e-4
    # outward: the head is star-shaped around its centre
    c = np.asarray(VARIANTS[name].shape.centre)
    radial = V[F].mean(axis=1) - c
    assert (np.einsum("ij,ij->i", n, radial) > 0).all()


@pytest.mark.parametrize("name", NAMES)
def test_topology_measures(name):
    m = model(name)
    r = topology.measure(m.skin.vertices, m.skin.faces)
    assert r.is_manifold and r.oriented
    assert r.n_boundary_loops == 4 and r.n_open_boundary_chains == 0
    assert r.n_components == 1 and r.genus == (0,)
    assert r.n_degenerate_faces == 0 and r.n_duplicate_faces == 0
    assert r.n_unreferenced_vertices == 0
    assert len(topology.non_manifold_edges(m.skin.faces)) == 0
    assert len(topology.degenerate_faces(m.skin.vertices, m.skin.faces)) == 0
    for name_ in ACCESSORIES:
        part = m.part(name_)
        a = topology.measure(part.vertices, part.faces)
        assert a.is_manifold and a.oriented and a.is_closed, name_
        assert a.n_components == 1 and a.genus == (0,) and a.n_degenerate_faces == 0, name_
        # outward: positive enclosed volume (divergence theorem)
        T = part.vertices[part.faces]
        assert np.einsum("ij,ij->i", T[:, 0], np.cross(T[:, 1], T[:, 2])).sum() > 0, name_


def test_cleanup_leaves_the_models_alone():
    from workbench.prepare.cleanup import clean

    for name in NAMES:
        m = model(name)
        cleaned, report = clean(m)
        assert cleaned is m
        assert not report.changed


def test_parts_do_not_intersect():
    # all parts in one mesh: MeshLab's self-intersection test then also finds a
    # part poking through another (an eyeball through a lid, teeth through a lip)
    import pymeshlab

    for name in NAMES:
        m = model(name)
        V, F, off = [], [], 0
        for part in m.parts.values():
            V.append(part.vertices)
            F.append(part.faces + off)
            off += part.n_vertices
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.concatenate(V),
                                   face_matrix=np.concatenate(F)))
        ms.compute_selection_by_self_intersections_per_face()
        assert ms.current_mesh().selected_face_number() == 0, name


@pytest.mark.parametrize("name", NAMES)
def test_skin_manifold_and_self_intersections_pymeshlab(name):
    import pymeshlab

    m = model(name)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=m.skin.vertices, face_matrix=m.skin.faces))
    topo = ms.get_topological_measures()
    assert topo["non_two_manifold_edges"] == 0
    assert topo["non_two_manifold_vertices"] == 0
    assert topo["boundary_edges"] > 0
    assert topo["number_holes"] == 4
    ms.compute_selection_by_self_intersections_per_face()
    assert ms.current_mesh().selected_face_number() == 0


@pytest.mark.parametrize("name", NAMES)
def test_constraints_hold(name):
    from workbench.mpeg4 import check_constraints

    m = model(name)
    report = check_constraints(m.positions(), scale=m.size)
    assert list(report) == []
    assert report.unchecked == []
    assert len(report.satisfied) > 50


@pytest.mark.parametrize("name", NAMES)
def test_constraints_hold_exactly(name):
    # the points are placed onto their constraints by construction: at a
    # tolerance of 1e-9 of the face size (a few tenths of a micrometre) all hold
    from workbench.mpeg4 import check_constraints

    m = model(name)
    report = check_constraints(m.positions(), scale=m.size, tol=1e-9)
    assert [(v.point, v.clause, v.residual) for v in report] == []
    assert [(u.point, u.reason) for u in report.unchecked] == []


@pytest.mark.parametrize("name", NAMES)
def test_exact_halfway_and_midline_points(name):
    m = model(name)
    p = m.positions()
    assert abs(p["2.6"][0] - (p["2.2"][0] + p["2.4"][0]) / 2) < 1e-5
    assert abs(p["8.7"][0] - (p["8.3"][0] + p["8.2"][0]) / 2) < 1e-5
    for mid in ("3.1", "3.3", "3.9", "3.13"):
        assert abs(p[mid][0] - (p["3.7"][0] + p["3.11"][0]) / 2) < 1e-5, mid
    for mid in ("3.2", "3.4", "3.10", "3.14"):
        assert abs(p[mid][0] - (p["3.8"][0] + p["3.12"][0]) / 2) < 1e-5, mid
    assert abs(p["5.1"][1] - p["8.3"][1]) < 1e-5
    for fid in ("2.1", "2.2", "2.3", "2.10", "8.1", "8.2", "9.3", "9.12", "9.15", "11.1",
                "11.4", "11.6", "6.1", "6.2", "9.8", "9.9", "9.10", "9.11"):
        assert abs(p[fid][0]) < 1e-6, fid
    assert "11.5" not in p and not m.feature_point("7.1").bound
    assert np.array_equal(m.position("7.1"), [0.0, 0.0, 0.0])
    # left and right are mirror images
    from workbench.mpeg4 import feature_point

    for fid in p:
        mirror = feature_point(fid).mirror
        if mirror and feature_point(fid).side == "L":
            assert np.allclose(p[fid] * [-1, 1, 1], p[mirror], atol=1e-6), fid


@pytest.mark.parametrize("name", NAMES)
def test_fapu_plausible(name):
    from workbench.mpeg4 import measure_fapu

    f = measure_fapu(model(name).positions())
    assert 60 <= f.ES0 <= 70
    assert 10 <= f.IRISD0 <= 12
    assert 40 <= f.ENS0 <= 50
    assert 15 <= f.MNS0 <= 22
    assert 45 <= f.MW0 <= 55


def ray_hits(mesh, origin, points):
    """Distance from origin to the first skin hit along each ray through points (inf: none)."""
    out = []
    for p in points:
        d = (p - origin) / np.linalg.norm(p - origin)
        hit, _ = mesh.ray_trace(origin, origin + 400 * d, first_point=True)
        out.append(np.linalg.norm(np.asarray(hit) - origin) if len(hit) else np.inf)
    return np.array(out)


@pytest.mark.parametrize("name", NAMES)
def test_accessories_inside_the_head(name):
    from workbench.view.render import part_to_polydata

    m = model(name)
    c = np.asarray(VARIANTS[name].shape.centre)
    mesh = part_to_polydata(m.skin)
    rng = np.random.default_rng(4)
    for pname in ACCESSORIES:
        V = m.part(pname).vertices
        pick = V[rng.choice(len(V), size=min(len(V), 120), replace=False)]
        dist = ray_hits(mesh, c, pick)
        r = np.linalg.norm(pick - c, axis=1)
        if pname.startswith("eyeball"):
            # seen from the head centre, each eyeball point is behind the skin unless
            # its ray leaves through the eye opening
            behind = dist > r
            assert behind.mean() > 0.5
            through = ~behind
            ez = m.part(pname).pivot[2]
            assert (pick[through, 2] > ez).all()
        else:
            assert (dist > r).all(), pname


@pytest.mark.parametrize("name", NAMES)
def test_hairline_runs_along_edges(name):
    # the seam vertices lie on the hairline, take the halfway colour, and
    # consecutive ones (by azimuth) are joined by edges, so the colour edge
    # follows the mesh instead of cutting triangles into a staircase
    from facewb_datasets.facegen.colours import hairline_height

    m = model(name)
    V, F = m.skin.vertices, m.skin.faces
    on = np.flatnonzero(np.abs(V[:, 1] - hairline_height(m.positions(), V)) < 1e-6)
    assert len(on) > 40
    col = VARIANTS[name].colours
    half = 0.5 * (np.asarray(col.skin) + np.asarray(col.hair))
    assert np.allclose(m.skin.vertex_colors[on], half, atol=1e-9)
    seq = on[np.argsort(np.arctan2(V[on, 0], V[on, 2]))]
    edges = {tuple(e) for e in np.sort(edges_of(F), axis=1).tolist()}
    pairs = zip(seq, np.roll(seq, -1), strict=True)
    joined = [tuple(sorted((int(a), int(b)))) in edges for a, b in pairs]
    assert np.mean(joined) > 0.9


@pytest.mark.parametrize("name", NAMES)
def test_eyeballs_stay_behind_the_lids(name):
    # the skin keeps its distance from each eyeball's centre: no skin point is
    # inside the eyeball sphere, so the eyeball cannot poke through the lids
    import igl

    m = model(name)
    eye = VARIANTS[name].shape.eye
    for part in ("eyeball_l", "eyeball_r"):
        c = m.part(part).pivot
        d2, _, _ = igl.point_mesh_squared_distance(c[None, :], m.skin.vertices,
                                                   m.skin.faces.astype(np.int64))
        assert np.sqrt(d2[0]) > eye.radius + 0.3, part
        # every eyeball vertex is within the radius (an oracle for the sphere itself)
        assert np.allclose(np.linalg.norm(m.part(part).vertices - c, axis=1), eye.radius)


@pytest.mark.parametrize("name", NAMES)
def test_accessory_placement(name):
    m = model(name)
    p = m.positions()
    eye = VARIANTS[name].shape.eye
    for fid, part in (("3.5", "eyeball_l"), ("3.6", "eyeball_r")):
        piv = m.part(part).pivot
        assert m.feature_point(fid).part == part
        assert np.isclose(np.linalg.norm(p[fid] - piv), eye.radius, atol=1e-9)
        assert np.allclose(p[fid][:2], piv[:2]) and p[fid][2] > piv[2]  # iris faces +z
    # lids tangent to the iris; pupil diameter IRISD0 / 3
    irisd = p["3.1"][1] - p["3.3"][1]
    assert np.isclose(irisd, 2 * eye.iris_radius, atol=1e-6)
    ball = m.part("eyeball_l")
    dark = ball.vertex_colors.sum(axis=1) < 0.3
    r_pupil = np.linalg.norm(ball.vertices[dark][:, :2] - ball.pivot[:2], axis=1).max()
    assert abs(2 * r_pupil - irisd / 3) < 0.2  # the last dark ring sits 0.3 deg inside
    # teeth behind the lips, between the mouth corners, and closed
    lip_z = min(p[i][2] for i in ("2.2", "2.3", "8.1", "8.2"))
    for t in ("teeth_upper", "teeth_lower"):
        T = m.part(t).vertices
        assert T[:, 2].max() < lip_z
        assert np.abs(T[:, 0]).max() < abs(p["2.4"][0]) + 3
    assert 0 < p["9.10"][1] - p["9.11"][1] < 0.5
    # the closed teeth are at the height of the lip line
    assert p["9.3"][1] > p["9.10"][1] > p["2.3"][1] - 3
    # the neutral tongue tip touches the boundary between the teeth (ISO/IEC 14496-2 C.1.1):
    # on the midline at the height of the bite, TONGUE_CLEARANCE behind the back of the lower
    # incisal edge (the top-back vertex of the arch's midline section, oracle by hand: the
    # section's sixth vertex), inside the mouth
    from facewb_datasets.facegen.build import TONGUE_CLEARANCE

    from workbench.prepare.neutral import TOLERANCE

    lower = m.part("teeth_lower").vertices
    back_of_edge = lower[m.feature_point("9.11").vertex + 5]
    assert np.isclose(back_of_edge[1], p["9.11"][1]) and back_of_edge[2] < p["9.11"][2] - 1
    assert p["6.1"][0] == 0.0
    assert np.isclose(p["6.1"][1], 0.5 * (p["9.10"][1] + p["9.11"][1]))
    assert np.isclose(p["6.1"][2], back_of_edge[2] - TONGUE_CLEARANCE)
    assert np.linalg.norm(p["6.1"] - p["9.11"]) <= TOLERANCE * m.size
    assert np.isclose(p["6.3"][2], p["6.2"][2]) and np.isclose(p["6.4"][2], p["6.2"][2])
    # the tongue keeps clear of the teeth (both ways: vertices to the other's triangles)
    import igl

    tongue = m.part("tongue")
    for t in ("teeth_lower", "teeth_upper"):
        T = m.part(t)
        d1, _, _ = igl.point_mesh_squared_distance(tongue.vertices, T.vertices, T.faces)
        d2, _, _ = igl.point_mesh_squared_distance(T.vertices, tongue.vertices, tongue.faces)
        assert min(d1.min(), d2.min()) > 0.1**2, t
    for fid in ("6.1", "6.2", "6.3", "6.4"):
        assert m.feature_point(fid).part == "tongue"
    for fid, part in (("9.8", "teeth_upper"), ("9.10", "teeth_upper"), ("9.9", "teeth_lower"),
                      ("9.11", "teeth_lower")):
        assert m.feature_point(fid).part == part


# -- the committed datasets -----------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_committed_dataset_is_the_generated_one(name, tmp_path):
    # the files this session's generation writes are byte for byte the committed ones
    folder = REPO / "datasets" / name
    if not (folder / f"{name}.wrl").exists():
        pytest.fail(f"{folder}: the committed dataset is missing")
    write_model(model(name), tmp_path)
    for f in (f"{name}.wrl", f"{name}.fp.json", "README.md"):
        if not filecmp.cmp(tmp_path / f, folder / f, shallow=False):
            # another CPU's BLAS kernels may change the last bits of a float: the same
            # text, with every number equal to 1e-12 of its size, is the same dataset
            _assert_same_text_and_numbers(tmp_path / f, folder / f)
    for view in ("front", "side", "three-quarter"):
        assert (folder / f"{view}.png").stat().st_size > 10_000, view


_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def _assert_same_text_and_numbers(made: Path, committed: Path) -> None:
    a, b = made.read_text(encoding="utf-8"), committed.read_text(encoding="utf-8")
    assert _NUMBER.split(a) == _NUMBER.split(b), f"{committed.name}: the text differs"
    x = np.array([float(s) for s in _NUMBER.findall(a)])
    y = np.array([float(s) for s in _NUMBER.findall(b)])
    assert x.shape == y.shape, committed.name
    np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-9, err_msg=committed.name)


def test_regeneration_from_scratch(tmp_path):
    # a fresh generation through the command line (write_dataset), independent of the
    # cached models
    from facewb_datasets.facegen.__main__ import main

    assert main(["--out", str(tmp_path), "generic-a"]) == 0
    folder = REPO / "datasets" / "generic-a"
    for f in ("generic-a.wrl", "generic-a.fp.json", "README.md"):
        if not filecmp.cmp(tmp_path / "generic-a" / f, folder / f, shallow=False):
            _assert_same_text_and_numbers(tmp_path / "generic-a" / f, folder / f)


@pytest.mark.parametrize("name", NAMES)
def test_committed_files_load_back(name):
    from workbench.io import load_model

    m = model(name)
    back = load_model(REPO / "datasets" / name / f"{name}.wrl")
    assert set(back.parts) == set(m.parts)
    for part in m.parts.values():
        other = back.part(part.name)
        assert np.array_equal(other.faces, part.faces), part.name
        assert np.allclose(other.vertices, part.vertices, atol=1e-4), part.name
    assert set(back.feature_points) == set(m.feature_points)
    for fid, fp in m.feature_points.items():
        assert back.feature_point(fid).part == fp.part, fid
        assert np.allclose(back.position(fid), m.position(fid), atol=1e-4), fid


@pytest.mark.parametrize("name", NAMES)
def test_model_card(name):
    from workbench.datasets import list_datasets
    from workbench.mpeg4 import measure_fapu

    m = model(name)
    card = (REPO / "datasets" / name / "README.md").read_text(encoding="utf-8")
    lines = [ln for ln in card.splitlines() if ln.strip()]
    # the one-line description the CLI lists
    first = next(ln for ln in lines if not ln.startswith("#"))
    info = {d.name: d for d in list_datasets()}
    if name in info:  # the installed datasets package is this repository's datasets/
        assert info[name].description == first
    assert len(first) < 200 and VARIANTS[name].description in first
    assert f"{m.skin.n_vertices} skin vertices" in first
    for part in m.parts.values():
        assert f"| {part.name} | {part.role} | {part.n_vertices} | {part.n_faces} |" in lines
    f = measure_fapu(m.positions())
    row = f"| {f.ES0:.2f} | {f.IRISD0:.2f} | {f.ENS0:.2f} | {f.MNS0:.2f} | {f.MW0:.2f} |"
    assert row in lines
    for view in ("front", "side", "three-quarter"):
        assert f"![{view}]({view}.png)" in lines
