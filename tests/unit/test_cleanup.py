"""Tests of workbench.prepare.cleanup on face-like grids with known defects."""

from __future__ import annotations

import json

import numpy as np
import pytest

# the face-like grid is shared with the topology tests (same folder, on sys.path)
from grids import face_grid
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.errors import ModelError, WorkbenchError
from workbench.geometry import topology as T
from workbench.model import FaceModel, FeaturePoint, Part
from workbench.prepare.cleanup import OPENING_FEATURE_POINTS, STEPS, clean

pytest.importorskip("pymeshlab")

FREE = FeaturePoint("7.1", position=[0.0, 0.0, -40.0])


def at(V: np.ndarray, x: float, y: float) -> int:
    """Index of the grid vertex at (x, y) (the first one: originals before copies)."""
    hit = np.flatnonzero((np.abs(V[:, 0] - x) < 1e-9) & (np.abs(V[:, 1] - y) < 1e-9))
    assert len(hit), (x, y)
    return int(hit[0])


def faces_in(V, F, x0, x1, y0, y1) -> np.ndarray:
    C = V[F].mean(axis=1)
    return np.flatnonzero((C[:, 0] > x0) & (C[:, 0] < x1) & (C[:, 1] > y0) & (C[:, 1] < y1))


def model_of(V, F, fps: dict[str, int], extra=()) -> FaceModel:
    points = [FeaturePoint(k, "skin", v) for k, v in fps.items()] + [FREE, *extra]
    return FaceModel([Part("skin", V, F, role="skin")], points, name="grid", units="mm")


def reference(gap: float = 1.0, hole: bool = True, floating: bool = True):
    """The grid as it should come out of the clean-up: a small cheek hole, a loose piece."""
    V, F, info = face_grid(gap=gap)
    if hole:  # one quad out of the right cheek: a 4-edge hole
        F = np.delete(F, faces_in(V, F, 35, 40, -20, -15), axis=0)
    if floating:  # a 2 mm square in front of the nose
        n = len(V)
        V = np.vstack([V, [[0, 0, 90], [2, 0, 90], [2, 2, 90], [0, 2, 90]]])
        F = np.vstack([F, [[n, n + 1, n + 2], [n, n + 2, n + 3]]])
    return V, F, info


def dirty():
    """The reference with defects appended, and what the clean-up must report.

    Everything added goes after the reference's vertices and faces, so the
    clean-up must give back exactly the reference arrays.
    """
    V, F, info = reference()
    V, F = V.copy(), F.copy()
    n0, m0 = len(V), len(F)
    extra_points = []
    # duplicate vertices: a seam down the forehead (x = 0, y = 35..60); the
    # faces right of it use copies at the same positions
    seam = [at(V, 0, y) for y in range(35, 61, 5)]
    copies = {v: n0 + k for k, v in enumerate(seam)}
    V = np.vstack([V, V[seam]])
    for f in faces_in(V, F, 0, 10, 30, 65):
        F[f] = [copies.get(int(v), int(v)) for v in F[f]]
    extra_points.append(FeaturePoint("4.2", "skin", copies[at(V, 0, 45)]))
    # a duplicated face, reversed
    dup = faces_in(V, F, 15, 20, -55, -50)[0]
    F = np.vstack([F, F[dup][::-1]])
    # zero-area faces: a repeated index, and a sliver on an exact edge midpoint
    a, b = at(V, -20, 45), at(V, -15, 45)
    F = np.vstack([F, [[a, a, b]]])
    c, d = at(V, -50, -70), at(V, -45, -70)
    V = np.vstack([V, (V[c] + V[d]) / 2])
    F = np.vstack([F, [[c, len(V) - 1, d]]])
    # an unreferenced vertex carrying a feature point
    V = np.vstack([V, [[3.0, 66.0, 50.0]]])
    extra_points.append(FeaturePoint("11.1", "skin", len(V) - 1))
    # a non-manifold fan: a small fin on an interior cheek edge, with a point on its tip
    e0, e1 = at(V, -40, -10), at(V, -35, -10)
    V = np.vstack([V, (V[e0] + V[e1]) / 2 + [0.0, 0.5, 1.0]])
    F = np.vstack([F, [[e0, e1, len(V) - 1]]])
    extra_points.append(FeaturePoint("5.2", "skin", len(V) - 1))
    expected = {
        "merge_vertices": {"vertices_removed": len(seam), "faces_removed": 0},
        "duplicate_faces": {"faces_removed": 1},
        "null_faces": {"faces_removed": 2},
        "non_manifold_edges": {"faces_removed": 1},
        "non_manifold_vertices": {"vertices_added": 0},
        # the unreferenced vertex, the sliver's midpoint and the fin's tip
        "unreferenced_vertices": {"vertices_removed": 3},
    }
    removed_faces = np.stack([V[F[m0 + k]] for k in range(4)])
    return V, F, info, extra_points, expected, removed_faces, n0


def brute_nearest(V, p):
    d = [float(np.linalg.norm(v - p)) for v in V]
    k = int(np.argmin(d))
    return k, d[k]


def loop_through(F, v):
    for lp in T.boundary_loops(F):
        if v in lp:
            return lp
    return None


def assert_points_bound(before: FaceModel, after: FaceModel, report):
    """Each point sits on a vertex at its old position, or is rebound to the nearest one."""
    rebound = {r.id: r for r in report.rebound}
    skin = after.skin.vertices
    for fid, fp in before.feature_points.items():
        new = after.feature_point(fid)
        if not fp.bound:
            assert new.vertex is None and np.array_equal(new.position, fp.position)
            assert new.flags == fp.flags
            continue
        assert np.array_equal(new.position, skin[new.vertex])
        if fid in rebound:
            k, dist = brute_nearest(skin, fp.position)
            assert new.vertex == k and "rebound" in new.flags
            assert rebound[fid].new_vertex == k and rebound[fid].old_vertex == fp.vertex
            assert rebound[fid].distance == pytest.approx(dist, abs=1e-12)
        else:
            assert np.array_equal(new.position, fp.position), fid
            assert "rebound" not in new.flags


# -- the dirty grid ----------------------------------------------------------


def test_each_defect_is_counted_and_the_reference_comes_back():
    V, F, info, extra, expected, removed_faces, n0 = dirty()
    model = model_of(V, F, info["fps"], extra)
    out, rep = clean(model)
    part = rep.part("skin")
    for step, counts in expected.items():
        s = part.step(step)
        for key, value in counts.items():
            assert getattr(s, key) == value, (step, key)
    assert [s.step for s in part.steps] == [s for s in STEPS if s in expected]
    Vr, Fr, _ = reference()
    # exactly the reference arrays, bit for bit and in the same order
    assert np.array_equal(out.skin.vertices, Vr)
    assert np.array_equal(out.skin.faces, Fr)
    assert part.after == T.measure(Vr, Fr)
    assert part.after.oriented and part.after.is_manifold
    assert part.before.n_duplicate_faces == 1 and part.before.n_unreferenced_vertices == 1
    # the removed faces, by position
    got = {tuple(np.round(t, 9).ravel()) for t in part.removed_faces}
    assert got == {tuple(np.round(t, 9).ravel()) for t in removed_faces}
    # the merged seam vertices are the repaired ones
    assert len(part.repaired_vertices) == expected["merge_vertices"]["vertices_removed"]
    assert all(p[0] == 0 and 35 <= p[1] <= 60 for p in part.repaired_vertices)


def test_vertex_map_points_at_the_same_positions():
    V, F, info, extra, expected, _, n0 = dirty()
    out, rep = clean(model_of(V, F, info["fps"], extra))
    vmap = rep.part("skin").vertex_map
    assert vmap.shape == (len(V),)
    kept = vmap >= 0
    assert np.array_equal(out.skin.vertices[vmap[kept]], V[kept])
    assert int((~kept).sum()) == expected["unreferenced_vertices"]["vertices_removed"]
    assert np.array_equal(vmap[:n0], np.arange(n0))  # the reference vertices keep their index
    # the seam copies map onto the originals
    for y in range(35, 61, 5):
        copy = np.flatnonzero((V[:, 0] == 0) & (V[:, 1] == y))[1]
        assert vmap[copy] == at(V, 0, y)


def test_feature_points_stay_bound_or_are_rebound_to_the_nearest_vertex():
    V, F, info, extra, _, _, _ = dirty()
    model = model_of(V, F, info["fps"], extra)
    out, rep = clean(model)
    assert {r.id for r in rep.rebound} == {"11.1", "5.2"}
    assert_points_bound(model, out, rep)
    # the point on a seam copy follows the merge without moving
    assert out.feature_point("4.2").vertex == at(V, 0, 45)
    assert out.feature_point("4.2").flags == ()
    assert np.array_equal(out.position("7.1"), model.position("7.1"))
    assert out.feature_point("7.1").vertex is None


def test_openings_survive_with_their_feature_points():
    V, F, info, extra, _, _, _ = dirty()
    model = model_of(V, F, info["fps"], extra)
    for kwargs in ({}, {"close_holes": True, "max_hole_edges": 30}):
        out, rep = clean(model, **kwargs)
        Fn = out.skin.faces
        for fp_id in ("3.1", "3.3", "3.2", "3.4", "8.1", "8.2", "8.3", "8.4"):
            old_loop = loop_through(model.skin.faces, model.feature_point(fp_id).vertex)
            new_loop = loop_through(Fn, out.feature_point(fp_id).vertex)
            assert new_loop is not None, fp_id
            assert len(new_loop) == len(old_loop)
            # the same loop, vertex for vertex, by position
            assert sorted(map(tuple, out.skin.vertices[new_loop])) == sorted(
                map(tuple, model.skin.vertices[old_loop]))


def test_close_holes_and_drop_small_pieces():
    V, F, info, extra, _, _, _ = dirty()
    model = model_of(V, F, info["fps"], extra)
    out, rep = clean(model, close_holes=True, max_hole_edges=30, min_component_fraction=0.05)
    part = rep.part("skin")
    small = part.step("small_components")
    assert (small.vertices_removed, small.faces_removed) == (4, 2)
    holes = part.step("close_holes")
    # the cheek hole is filled; both eyes and the mouth (16, 16, 20 edges) are protected
    assert holes.holes_closed == 1 and holes.faces_added == 2
    assert holes.holes_protected == 3
    Vr, Fr, _ = reference(hole=False, floating=False)
    assert np.array_equal(out.skin.vertices, Vr)
    Fn = out.skin.faces
    hole_faces = faces_in(Vr, Fr, 35, 40, -20, -15)
    without = np.delete(Fr, hole_faces, axis=0)
    assert np.array_equal(Fn[: len(without)], without)
    assert sorted(set(Fn[len(without):].ravel())) == sorted(set(Fr[hole_faces].ravel()))
    after = part.after
    assert after.n_boundary_loops == 4 and after.n_components == 1
    assert after.oriented and after.genus == (0,)
    assert_points_bound(model, out, rep)


def test_a_hole_next_to_a_lip_point_stays_open():
    V, F, info = reference(hole=False, floating=False)
    corner = V[info["fps"]["8.3"]]  # left mouth corner
    # a one-quad hole one column beyond the corner: the corner is a vertex of a
    # face at the hole's rim, so the hole counts as touching the lips
    F = np.delete(F, faces_in(V, F, corner[0] + 5, corner[0] + 10, corner[1], corner[1] + 5),
                  axis=0)
    F = np.delete(F, faces_in(V, F, -40, -35, 20 - 60, 25 - 60), axis=0)  # and one on the cheek
    model = model_of(V, F, info["fps"])
    out, rep = clean(model, close_holes=True)
    holes = rep.part("skin").step("close_holes")
    assert holes.holes_closed == 1 and holes.holes_protected == 4  # eyes, mouth, that hole
    assert rep.part("skin").after.n_boundary_loops == 5


def test_close_holes_skips_loops_over_the_size_limit():
    V, F, info = reference(floating=False)
    model = model_of(V, F, info["fps"])
    out, rep = clean(model, close_holes=True, max_hole_edges=3)
    assert out is model and not rep.changed
    assert rep.part("skin").step("close_holes").holes_closed == 0


def test_without_lip_points_a_large_limit_closes_the_mouth():
    # the protection comes from the feature points: without them the mouth is just a hole
    V, F, info = reference(hole=False, floating=False)
    fps = {k: v for k, v in info["fps"].items() if k not in OPENING_FEATURE_POINTS}
    out, rep = clean(model_of(V, F, fps), close_holes=True, max_hole_edges=30)
    holes = rep.part("skin").step("close_holes")
    assert holes.holes_closed == 3 and holes.holes_protected == 0
    assert rep.part("skin").after.n_boundary_loops == 1


def test_coincident_lips_are_not_merged_when_the_lip_points_are_bound():
    V, F, info = reference(gap=0.0, hole=False, floating=False)
    model = model_of(V, F, info["fps"])
    out, rep = clean(model)
    assert out is model and not rep.changed
    assert loop_through(F, info["fps"]["8.1"]) is not None
    # the same mesh without points: the slit is a seam of duplicate vertices and zips shut
    bare = FaceModel([Part("skin", V, F, role="skin")])
    zipped, rep2 = clean(bare)
    n_lip = len(info["openings"]["mouth"]) // 2 - 1
    assert rep2.part("skin").step("merge_vertices").vertices_removed == n_lip
    assert rep2.part("skin").after.n_boundary_loops == 3


def test_merge_tolerance_rebinds_points_that_move():
    V, F, info = reference(hole=False, floating=False)
    V = V.copy()
    n = len(V)
    v = at(V, 20, 50)
    # a near-copy 0.01 mm away that the faces above-right use
    V = np.vstack([V, V[v] + [0.01, 0.0, 0.0]])
    F = F.copy()
    for f in faces_in(V, F, 20, 25, 50, 55):
        F[f] = [n if x == v else x for x in F[f]]
    model = model_of(V, F, info["fps"], [FeaturePoint("4.4", "skin", n)])
    exact, rep0 = clean(model)
    assert rep0.part("skin").step("merge_vertices").vertices_removed == 0
    out, rep = clean(model, merge_tol=0.02)
    assert rep.part("skin").step("merge_vertices").vertices_removed == 1
    assert out.feature_point("4.4").vertex == v and "rebound" in out.feature_point("4.4").flags
    (r,) = rep.rebound
    assert r.id == "4.4" and r.distance == pytest.approx(0.01)
    assert rep.part("skin").after.n_boundary_loops == 4


def test_merge_tolerance_counts_only_the_near_copies():
    V, F, info = reference(hole=False, floating=False)
    rng = np.random.default_rng(7)
    tol = 0.05
    # interior vertices: a crack next to an opening would join it, and two
    # vertices of one opening are never merged
    rim = V[np.unique(np.concatenate(T.boundary_loops(F)))]
    inner = [v for v in range(len(V)) if np.linalg.norm(rim - V[v], axis=1).min() > 6]
    picks = rng.choice(inner, 12, replace=False)
    dist = np.where(np.arange(12) % 3 == 0, 3 * tol, rng.uniform(0.1, 0.9, 12) * tol)
    dirs = rng.normal(size=(12, 3))
    near = V[picks] + dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * dist[:, None]
    V2 = np.vstack([V, near])
    F2 = F.copy()
    for k, v in enumerate(picks):  # one face of each picked vertex moves to its copy
        f = np.flatnonzero((F2 == v).any(axis=1))[0]
        F2[f][F2[f] == v] = len(V) + k
    out, rep = clean(model_of(V2, F2, info["fps"]), merge_tol=tol)
    # the copies 3 tol away stay (and leave a crack); those within tol merge
    merged = rep.part("skin").step("merge_vertices").vertices_removed
    assert merged == int((dist <= tol).sum())
    vmap = rep.part("skin").vertex_map
    for k, v in enumerate(picks):
        assert (vmap[len(V) + k] == vmap[v]) == (dist[k] <= tol)


def test_vertex_colours_follow_their_vertices():
    V, F, info, extra, _, _, _ = dirty()
    colours = (V - V.min(axis=0)) / np.ptp(V, axis=0)
    part = Part("skin", V, F, role="skin", vertex_colors=colours, pivot=[1.0, 2.0, 3.0])
    model = FaceModel([part], [FeaturePoint(k, "skin", v) for k, v in info["fps"].items()])
    out, rep = clean(model)
    vmap = rep.part("skin").vertex_map
    kept = vmap >= 0
    assert np.array_equal(out.skin.vertex_colors[vmap[kept]], colours[kept])
    assert out.skin.pivot.tolist() == [1.0, 2.0, 3.0]


def test_point_set_part_and_empty_results():
    V, F, info = reference(hole=False, floating=False)
    dots = Part("markers", np.eye(3), np.zeros((0, 3), int), role="other")
    model = FaceModel([Part("skin", V, F, role="skin"), dots])
    out, rep = clean(model)
    assert out is model and rep.part("markers").steps == ()
    flat = Part("sliver", np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), [[0, 1, 2]])
    with pytest.raises(ModelError, match="'sliver'.*null_faces left no mesh"):
        clean(FaceModel([Part("skin", V, F, role="skin"), flat]))


def test_non_manifold_vertex_is_split_and_the_piece_can_be_dropped():
    V, F, info = reference(hole=False, floating=False)
    v = info["fps"]["9.3"]  # nose tip
    n = len(V)
    V = np.vstack([V, V[v] + [[3, 0, 4], [0, 3, 4]]])
    F = np.vstack([F, [[v, n, n + 1]]])
    model = model_of(V, F, info["fps"])
    assert T.non_manifold_vertices(F).tolist() == [v]
    out, rep = clean(model)
    s = rep.part("skin").step("non_manifold_vertices")
    assert s.vertices_added == 1
    assert rep.part("skin").after.is_manifold and rep.part("skin").after.n_components == 2
    assert_points_bound(model, out, rep)
    # the copy on the surface (most faces) keeps the vertex and the point;
    # the loose triangle gets the new copy
    assert out.feature_point("9.3").vertex == v
    assert np.array_equal(out.skin.faces[:-1], F[:-1])
    assert out.skin.faces[-1].tolist() == [n + 2, n, n + 1]
    assert np.array_equal(out.skin.vertices[n + 2], V[v])
    assert np.array_equal(rep.part("skin").repaired_vertices, V[[v]])
    out2, rep2 = clean(model, min_component_fraction=0.01)
    assert rep2.part("skin").step("small_components").vertices_removed == 3
    assert np.array_equal(out2.skin.vertices, V[:n]) and np.array_equal(out2.skin.faces, F[:-1])


# -- clean models pass through -----------------------------------------------


def test_clean_model_is_returned_unchanged():
    pv = pytest.importorskip("pyvista")
    V, F, info = reference(hole=False, floating=False)
    ball = pv.Sphere(radius=12, center=(30, 20, 40)).triangulate().clean()
    eye = Part("eye_l", np.array(ball.points, float), ball.faces.reshape(-1, 4)[:, 1:],
               role="eyeball_l", color=(1, 1, 1))
    model = FaceModel(
        [Part("skin", V, F, role="skin"), eye],
        [FeaturePoint(k, "skin", v) for k, v in info["fps"].items()]
        + [FREE, FeaturePoint("3.5", "eye_l", 0)],
        name="generic",
    )
    for kwargs in ({}, {"close_holes": True}, {"merge_tol": 1e-6},
                   {"min_component_fraction": 0.1}):
        out, rep = clean(model, **kwargs)
        assert out is model, kwargs
        assert not rep.changed and rep.rebound == ()
        for p in rep.parts:
            assert all(not s.changed for s in p.steps)
            assert p.after == p.before
            assert np.array_equal(p.vertex_map, np.arange(len(p.vertex_map)))
            assert p.removed_faces.shape == (0, 3, 3) and p.repaired_vertices.shape == (0, 3)


def test_real_face_meshes_pass_unchanged(third_party):
    for rel in (("mediapipe", "canonical_face_model.obj"), ("eos_sfm", "sfm_reference.obj")):
        path = third_party(*rel)
        V, F = [], []
        for line in path.read_text(errors="replace").splitlines():
            t = line.split()
            if t and t[0] == "v":
                V.append([float(x) for x in t[1:4]])
            elif t and t[0] == "f":
                idx = [int(x.split("/")[0]) - 1 for x in t[1:]]
                F += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
        model = FaceModel([Part("skin", np.array(V), np.array(F), role="skin")])
        out, rep = clean(model)
        assert out is model and not rep.changed, rel


# -- the report --------------------------------------------------------------


def test_report_json_round_trip(tmp_path):
    V, F, info, extra, expected, _, _ = dirty()
    # the loose square's rim is a 4-edge loop too, but filling it would cap the piece
    out, rep = clean(model_of(V, F, info["fps"], extra), close_holes=True)
    path = tmp_path / "cleanup.json"
    rep.to_json(path)
    d = json.loads(path.read_text())
    assert d == json.loads(json.dumps(rep.as_dict()))
    assert [p.name for p in tmp_path.iterdir()] == ["cleanup.json"]  # no temp file left
    (part,) = d["parts"]
    assert part["part"] == "skin" and part["changed"]
    steps = {s["step"]: s for s in part["steps"]}
    assert steps["duplicate_faces"]["faces_removed"] == 1
    assert steps["close_holes"]["holes_closed"] == 1
    assert part["vertex_map"]["vertices_removed"] == 3
    assert len(part["removed_faces"]) == 4
    assert {r["id"] for r in d["rebound"]} == {"11.1", "5.2"}
    assert d["options"]["close_holes"] is True
    assert "cleaned" in out.provenance.notes[-1]


def test_bad_options_are_refused():
    V, F, info = reference(hole=False, floating=False)
    model = model_of(V, F, info["fps"])
    for kwargs, msg in (({"merge_tol": -1.0}, "merge_tol"), ({"merge_tol": float("nan")},
                        "merge_tol"), ({"max_hole_edges": 2}, "max_hole_edges"),
                        ({"min_component_fraction": 1.5}, "min_component_fraction")):
        with pytest.raises(WorkbenchError, match=msg):
            clean(model, **kwargs)


def test_opening_feature_points_are_the_lips_and_eyelids():
    assert len(OPENING_FEATURE_POINTS) == 14 + 10 + 12
    assert {"2.1", "2.14", "8.1", "8.10", "3.1", "3.4", "3.7", "3.14"} <= OPENING_FEATURE_POINTS
    assert not {"3.5", "3.6", "9.3", "4.1"} & OPENING_FEATURE_POINTS


# -- random dirt -------------------------------------------------------------


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_random_dirt_leaves_a_clean_mesh_with_points_bound(seed):
    rng = np.random.default_rng(seed)
    V, F, info = reference(floating=False)
    V, F = V.copy(), F.copy()
    n0 = len(V)
    # duplicate a few vertices for random faces, duplicate and degenerate some faces,
    # append loose vertices and fins
    for v in rng.choice(n0, 5, replace=False):
        V = np.vstack([V, V[v]])
        users = np.flatnonzero((F == v).any(axis=1))
        for f in rng.choice(users, max(1, len(users) // 2), replace=False):
            F[f][F[f] == v] = len(V) - 1
    F = np.vstack([F, F[rng.choice(len(F), 3)][:, ::-1]])
    F = np.vstack([F, [[f[0], f[0], f[1]] for f in F[rng.choice(len(F), 2)]]])
    V = np.vstack([V, rng.normal(0, 30, (3, 3))])
    for f in rng.choice(len(F), 2):
        V = np.vstack([V, V[F[f]].mean(axis=0) + [0, 0, 0.7]])
        F = np.vstack([F, [[F[f][0], F[f][1], len(V) - 1]]])
    ids = [i for i in ("4.1", "4.2", "4.3", "4.4", "5.1", "5.2", "5.3", "5.4")]
    extra = [FeaturePoint(i, "skin", int(v)) for i, v in zip(ids, rng.choice(len(V), 8),
                                                             strict=True)]
    model = model_of(V, F, info["fps"], extra)
    out, rep = clean(model, close_holes=bool(seed % 2))
    after = T.measure(out.skin.vertices, out.skin.faces)
    assert after == rep.part("skin").after
    # (a fin on a boundary edge is a manifold flap and stays, misoriented: no
    # step re-orients faces)
    assert after.is_manifold and after.n_unreferenced_vertices == 0
    assert after.n_duplicate_faces == 0 and after.n_degenerate_faces == 0
    assert_points_bound(model, out, rep)
    vmap = rep.part("skin").vertex_map
    kept = vmap >= 0
    assert np.array_equal(out.skin.vertices[vmap[kept]], V[kept])
    # the eye and mouth openings are all still there
    for fp_id in ("3.1", "3.2", "8.1", "8.2"):
        assert loop_through(out.skin.faces, out.feature_point(fp_id).vertex) is not None


# -- everything else the model knows survives (issue 14) -----------------------


@pytest.mark.parametrize("close_holes", [False, True])
def test_texture_coordinates_follow_their_corners(close_holes):
    """Oracle: each corner's (u, v) is a planar projection of its vertex, so after any
    merge, removal, split or filling every face must still map its corners that way."""
    V, F, info, extra, *_ = dirty()
    uv = lambda X: X[..., :2] / 100.0  # noqa: E731
    m = model_of(V, F, {}, extra)
    skin = m.skin
    textured = Part("skin", skin.vertices, skin.faces, role="skin",
                    texcoords=uv(skin.vertices[skin.faces]), texture="/x/face.png")
    m = m.with_part(textured).replace(declared_fapu={"ENS0": 25.5, "MNS0": 14.0})
    out, rep = clean(m, close_holes=close_holes)
    assert rep.changed
    p = out.skin
    assert p.texture == "/x/face.png" and p.texcoords.shape == (p.n_faces, 3, 2)
    np.testing.assert_allclose(p.texcoords, uv(p.vertices[p.faces]), atol=1e-12)
    assert dict(out.declared_fapu) == {"ENS0": 25.5, "MNS0": 14.0}
    assert out.units == m.units and out.name == m.name
    assert out.provenance.notes[:len(m.provenance.notes)] == m.provenance.notes


def test_part_fields_that_say_how_it_moves_survive():
    V, F, _ = reference(hole=False, floating=False)
    lash = Part("lash", V[:40] + [0, 0, 1], F[:10], role="other", follows="rigid")
    dup = np.vstack([V, V[:1]])
    m = FaceModel([Part("skin", dup, F, role="skin"), lash], name="g", units="mm")
    out, rep = clean(m)
    assert rep.changed and out.parts["lash"].follows == "rigid"
