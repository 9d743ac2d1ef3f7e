"""The cleanup-report plugin: loops and changes of prepare.cleanup.clean, drawn on the model.

Oracles: the boundary of the generic faces found by brute force (edges with one
face, grouped by a union-find over their vertices), the feature points nearest
each loop, and a deliberately dirty copy of generic-a whose defects are known
because the test put them there: a duplicated face, a fin on an interior edge,
a second fan at a forehead vertex, a duplicated vertex and a removed vertex
that carries feature point 5.1 (which leaves a hole).
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest

from workbench.datasets import resolve_model
from workbench.model import FaceModel
from workbench.prepare.cleanup import clean
from workbench.view.plugin import Param, PluginParamError, load_plugin, resolve_params
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)
PLUGIN = "cleanup-report"


@pytest.fixture(scope="module")
def plugin():
    return load_plugin(PLUGIN)


def run(plugin, model: FaceModel, **params):
    session = Session.of(model)
    return plugin.compute(session, **resolve_params(plugin, params, session))


def elements(layer, name: str) -> list:
    """Datasets of the layer tagged ``name`` (field data "element")."""
    return [lm.dataset for lm in layer.meshes
            if "element" in lm.dataset.field_data
            and str(lm.dataset.field_data["element"][0]) == name]


def loop_meshes(layer) -> dict[str, np.ndarray]:
    """Loop label -> skin vertex indices, from the tubes of the layer."""
    return {str(lm.dataset.field_data["element"][0]): np.asarray(lm.dataset.field_data["vertices"])
            for lm in layer.meshes if "vertices" in lm.dataset.field_data}


def boundary_components(F: np.ndarray) -> list[set[int]]:
    """Brute force: edges used by one face, grouped into vertex-connected components."""
    count = Counter(tuple(sorted(e)) for f in F.tolist() for e in ((f[0], f[1]), (f[1], f[2]),
                                                                   (f[2], f[0])))
    boundary = [e for e, c in count.items() if c == 1]
    parent: dict[int, int] = {}

    def find(a: int) -> int:
        while parent.setdefault(a, a) != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in boundary:
        parent[find(a)] = find(b)
    groups: dict[int, set[int]] = {}
    for a, b in boundary:
        groups.setdefault(find(a), set()).update((a, b))
    return list(groups.values())


# -- clean models: loops only --------------------------------------------------------


@pytest.fixture(scope="module")
def generic_a():
    return resolve_model("generic-a")


@pytest.fixture(scope="module")
def generic_b():
    return resolve_model("generic-b")


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_clean_face_shows_its_loops_and_nothing_to_fix(plugin, name, request):
    model = request.getfixturevalue(name.replace("-", "_"))
    layer = run(plugin, model)
    assert layer.title.endswith("nothing to fix")
    assert any(n.startswith("nothing to fix") for n in layer.notes)
    for kind in ("removed faces", "repaired vertices", "re-bound points"):
        assert elements(layer, kind) == []
    assert all(row["parts"] == "-" for row in layer.table)
    assert all(row[k] == 0 for row in layer.table for k in row if k not in ("step", "parts"))

    loops = loop_meshes(layer)
    oracle = boundary_components(model.skin.faces)
    assert sorted(map(len, loops.values())) == sorted(map(len, oracle))
    assert sorted(frozenset(v.tolist()) for v in loops.values()) == sorted(map(frozenset, oracle))
    # named by the nearest feature point: 2.2 (inner upper lip), 3.1 / 3.2 (upper eyelids)
    V = model.skin.vertices

    def nearest_loop(fp: str) -> str:
        return min(loops, key=lambda k: np.linalg.norm(V[loops[k]] - model.position(fp),
                                                       axis=1).min())

    assert nearest_loop("2.2").startswith("mouth")
    assert nearest_loop("3.1").startswith("left eye")
    assert nearest_loop("3.2").startswith("right eye")
    border = [k for k in loops if k.startswith("border")]
    assert len(border) == 1 and len(loops[border[0]]) == max(map(len, oracle))
    for label, verts in loops.items():
        assert label.endswith(f"({len(verts)} edges)")
    # every loop has its own colour and a legend entry
    cats = layer.meshes[0].categories
    codes = {}
    for lm in layer.meshes:
        if "vertices" in lm.dataset.field_data:
            (code,) = set(lm.dataset.point_data["element"].tolist())
            codes[str(lm.dataset.field_data["element"][0])] = code
    assert len(set(codes.values())) == len(loops) == 4
    assert all(cats[c] == label for label, c in codes.items())


def test_tubes_run_along_their_loops(plugin, generic_a):
    layer = run(plugin, generic_a, show="loops")
    V = generic_a.skin.vertices
    radius = 0.004 * generic_a.size
    n = 0
    for lm in layer.meshes:
        if "vertices" not in lm.dataset.field_data:
            continue
        n += 1
        loop = V[np.asarray(lm.dataset.field_data["vertices"])]
        # a tube is rings of points at the radius around each loop vertex
        d = np.linalg.norm(lm.dataset.points[:, None] - loop[None], axis=2)
        on_ring = np.abs(d - radius) < 1e-6 * radius
        assert on_ring.any(axis=1).all()
        assert (on_ring.sum(axis=0) >= 10).all()
    assert n == 4


# -- a dirty copy of generic-a ---------------------------------------------------------


@dataclass
class Dirty:
    model: FaceModel
    removed_faces: np.ndarray  # (2, 3, 3) corners of the faces the clean-up must remove
    repaired: np.ndarray  # (2, 3) positions of the vertices it must repair
    hole_ring: set[int]  # input vertices around the removed vertex
    fp: str  # the feature point whose vertex was removed
    fp_old: np.ndarray
    fan: tuple[np.ndarray, ...]  # corners of the second fan (a separate triangle after the split)


def _nearest_free_vertex(V, target, taken):
    for v in np.argsort(np.linalg.norm(V - np.asarray(target), axis=1)):
        if int(v) not in taken:
            return int(v)
    raise AssertionError("no vertex")


def make_dirty(model: FaceModel) -> Dirty:
    skin = model.skin
    V, F = skin.vertices.copy(), skin.faces.copy()
    n = len(V)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    normal = np.zeros_like(V)
    for k in range(3):
        np.add.at(normal, F[:, k], fn)
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    taken = {int(fp.vertex) for fp in model.feature_points.values() if fp.part == skin.name}

    def faces_at(v):
        return np.flatnonzero((F == v).any(axis=1))

    # far apart on the forehead and the cheeks, away from the openings and each other
    v_fan = _nearest_free_vertex(V, (40, 110, 60), taken)
    v_dup = _nearest_free_vertex(V, (-40, 110, 60), taken)
    f_dup = int(faces_at(_nearest_free_vertex(V, (0, 130, 70), taken))[0])
    f_fin = int(faces_at(_nearest_free_vertex(V, (-45, 20, 60), taken))[0])
    fp = "5.1"
    v_fp = int(model.feature_point(fp).vertex)
    ring = set(F[faces_at(v_fp)].ravel().tolist()) - {v_fp}

    new_V = [V]
    new_F = [F]
    # a second fan at v_fan: one triangle sticking out along the normal
    t = np.cross(normal[v_fan], (0, 1, 0))
    a = V[v_fan] + 8 * normal[v_fan]
    b = V[v_fan] + 8 * normal[v_fan] + 6 * t / np.linalg.norm(t)
    new_V.append(np.array([a, b]))
    new_F.append(np.array([[v_fan, n, n + 1]]))
    # a fin on the first edge of f_fin, smaller than any face of the mesh
    p, q = F[f_fin, 0], F[f_fin, 1]
    c = 0.5 * (V[p] + V[q]) + 0.05 * np.linalg.norm(V[p] - V[q]) * normal[p]
    new_V.append(c[None])
    new_F.append(np.array([[q, p, n + 2]]))
    # a duplicate of f_dup
    new_F.append(F[[f_dup]])
    # a copy of v_dup used by one of its faces
    new_V.append(V[[v_dup]])
    g = int(faces_at(v_dup)[0])
    F[g][F[g] == v_dup] = n + 3
    Vd = np.concatenate(new_V)
    Fd = np.concatenate(new_F)
    # remove v_fp's faces: v_fp is then unreferenced, its feature point has to move
    Fd = Fd[~(Fd == v_fp).any(axis=1)]
    vc = skin.vertex_colors
    if vc is not None:  # the new vertices take the colour of the vertex they grow from
        vc = np.concatenate([vc, vc[[v_fan, v_fan, p, v_dup]]])
    dirty_skin = dataclasses.replace(skin, vertices=Vd, faces=Fd, vertex_colors=vc)
    dirty = model.with_part(dirty_skin).replace(name="generic-a-dirty")
    return Dirty(
        model=dirty,
        removed_faces=np.array([Vd[[q, p, n + 2]], V[F[f_dup]]]),
        repaired=np.array([V[v_fan], V[v_dup]]),
        hole_ring=ring,
        fp=fp,
        fp_old=V[v_fp].copy(),
        fan=(V[v_fan], a, b),
    )


@pytest.fixture(scope="module")
def dirty(generic_a):
    return make_dirty(generic_a)


@pytest.fixture(scope="module")
def dirty_layer(plugin, dirty):
    return run(plugin, dirty.model)


def _same_rows(a: np.ndarray, b: np.ndarray) -> bool:
    a = np.round(np.asarray(a, float).reshape(len(a), -1), 9)
    b = np.round(np.asarray(b, float).reshape(len(b), -1), 9)
    return a.shape == b.shape and sorted(map(tuple, a)) == sorted(map(tuple, b))


def test_dirty_model_shows_exactly_the_injected_defects(dirty, dirty_layer):
    layer = dirty_layer
    (tris,) = elements(layer, "removed faces")
    def canonical(tri):  # a face's corners in lexicographic order: the order is irrelevant
        return np.array(sorted(map(tuple, np.round(tri, 9))))

    got = np.array([canonical(t) for t in tris.points.reshape(-1, 3, 3)])
    assert _same_rows(got, np.array([canonical(t) for t in dirty.removed_faces]))
    assert tris.n_cells == 2
    (centres,) = elements(layer, "removed face centres")
    assert _same_rows(centres.points, dirty.removed_faces.mean(axis=1))
    (rep,) = elements(layer, "repaired vertices")
    assert _same_rows(rep.points, dirty.repaired)
    (reb,) = elements(layer, "re-bound points")
    # re-bound to the nearest vertex that survives (brute force over the input skin)
    V = dirty.model.skin.vertices
    used = np.unique(dirty.model.skin.faces)
    nearest = V[used[np.argmin(np.linalg.norm(V[used] - dirty.fp_old, axis=1))]]
    assert _same_rows(reb.points, nearest[None])
    (label,) = layer.labels
    assert list(label.texts) == [f"{dirty.fp} re-bound"]
    assert np.allclose(label.points, nearest[None])
    assert "2 faces removed, 2 vertices repaired, 1 point re-bound" in layer.title


def test_dirty_model_counts_per_step(dirty_layer):
    rows = {r["step"]: r for r in dirty_layer.table}
    nonzero = {(s, k): v for s, r in rows.items() for k, v in r.items()
               if k not in ("step", "parts") and v}
    assert nonzero == {
        ("merge_vertices", "vertices removed"): 1,  # the copy of v_dup
        ("duplicate_faces", "faces removed"): 1,
        ("non_manifold_edges", "faces removed"): 1,  # the fin
        ("non_manifold_vertices", "vertices added"): 1,  # v_fan split in two
        ("unreferenced_vertices", "vertices removed"): 2,  # v_fp and the fin's tip
    }
    assert rows["merge_vertices"]["parts"] == "skin"
    assert rows["null_faces"]["parts"] == "-"


def test_dirty_model_loops_include_the_new_hole_and_the_loose_fan(dirty, dirty_layer):
    loops = loop_meshes(dirty_layer)
    kinds = Counter(k.split(" (")[0] for k in loops)
    assert kinds == {"mouth": 1, "left eye": 1, "right eye": 1, "border": 1, "hole": 2}
    holes = sorted((v for k, v in loops.items() if k.startswith("hole")), key=len)
    # the loop vertices index the cleaned skin, which the clean-up renumbered: compare
    # positions (the clean-up never moves a vertex)
    cleaned, _ = clean(dirty.model)
    V, W = dirty.model.skin.vertices, cleaned.skin.vertices
    fan, hole = holes
    assert _same_rows(W[hole], V[sorted(dirty.hole_ring)])  # the removed vertex's one-ring
    assert _same_rows(W[fan], np.array(dirty.fan))  # the second fan, split off


def test_close_holes_fills_the_hole_but_not_the_openings(plugin, dirty):
    layer = run(plugin, dirty.model, close_holes=True)
    loops = loop_meshes(layer)
    kinds = Counter(k.split(" (")[0] for k in loops)
    # the one-ring hole is filled; the loose triangle's rim stays (a filling would cap
    # the whole piece); mouth and eyes stay open
    assert kinds == {"mouth": 1, "left eye": 1, "right eye": 1, "border": 1, "hole": 1,
                     "filled hole": 1}
    (filled,) = [v for k, v in loops.items() if k.startswith("filled hole")]
    assert len(filled) == len(dirty.hole_ring)
    rows = {r["step"]: r for r in layer.table}
    assert rows["close_holes"]["holes closed"] == 1
    assert rows["close_holes"]["faces added"] == len(dirty.hole_ring) - 2
    (patch,) = elements(layer, "filled faces")
    assert patch.n_cells == len(dirty.hole_ring) - 2
    assert "1 hole filled" in layer.title


def test_show_selects_loops_or_changes(plugin, dirty):
    loops_only = run(plugin, dirty.model, show="loops")
    assert loop_meshes(loops_only) and not elements(loops_only, "removed faces")
    assert not loops_only.labels
    changes_only = run(plugin, dirty.model, show="changes")
    assert not loop_meshes(changes_only) and elements(changes_only, "removed faces")
    labels = set(changes_only.meshes[0].categories.values())
    assert labels == {"skin", "removed face (2)", "repaired vertex (2)", "re-bound point (1)"}


def test_bad_parameters_name_the_parameter(plugin, generic_a):
    session = Session.of(generic_a)
    with pytest.raises(PluginParamError, match="max_hole_edges"):
        resolve_params(plugin, {"max_hole_edges": 2}, session)
    with pytest.raises(PluginParamError, match="max_hole_edges"):
        resolve_params(plugin, {"max_hole_edges": 4.5}, session)
    with pytest.raises(PluginParamError, match="show"):
        resolve_params(plugin, {"show": "everything"}, session)
    with pytest.raises(PluginParamError, match="close_holes"):
        {p.name: p for p in plugin.parameters}["close_holes"].parse("perhaps")
    with pytest.raises(PluginParamError, match="holes"):
        resolve_params(plugin, {"holes": True}, session)
    assert all(isinstance(p, Param) for p in plugin.parameters)


# -- pictures ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_renders_default(plugin, name, request, image_regression):
    model = request.getfixturevalue(name.replace("-", "_"))
    layer = run(plugin, model)
    image_regression(f"{PLUGIN}-{name}-default", layer_image(layer, [model], SIZE, "front"))


def test_renders_default_song(plugin, third_party, image_regression):
    from workbench.io import load_model

    model = load_model(third_party("crystal_ttvs", "song.WRL"))
    layer = run(plugin, model)
    image_regression(f"{PLUGIN}-song-default", layer_image(layer, [model], SIZE, "front"))


def test_renders_dirty(dirty, dirty_layer, image_regression):
    image_regression(f"{PLUGIN}-generic-a-dirty",
                     layer_image(dirty_layer, [dirty.model], SIZE, "front"))


def test_renders_dirty_closed(plugin, dirty, image_regression):
    layer = run(plugin, dirty.model, close_holes=True)
    image_regression(f"{PLUGIN}-generic-a-dirty-closed",
                     layer_image(layer, [dirty.model], SIZE, "front"))
