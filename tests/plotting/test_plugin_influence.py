"""influence-regions: edge-depth, natural-neighbour and influence regions against oracles."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import bfs_hops, neighbours

from workbench.datasets import resolve_model
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates_bruteforce
from workbench.io import load_model
from workbench.view.plugin import PluginParamError, load_plugin
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)
#: Slit-corner points (rig.JUNCTIONS): their border margin is never capped.
CORNERS = ("2.4", "2.5", "8.3", "8.4")


@pytest.fixture(scope="module")
def plugin():
    return load_plugin("influence-regions")


@pytest.fixture(scope="module")
def session_open(model_a):
    """A hop-count rig without the cell rule: cut border, unbounded margin."""
    return Session.of(model_a, metric="hops", border="cut", margin=1e6)


def arrays(layer):
    fd = layer.meshes[0].dataset.field_data
    out = {k: np.asarray(fd[k]) for k in fd.keys()}
    for k in ("edge-depth region", "natural-neighbour region", "influence region"):
        out[k] = out[k].astype(bool)
    return out




def dijkstra_lengths(V, F, source):
    """Shortest path lengths along edges with a binary heap."""
    nb = neighbours(F, len(V))
    dist = np.full(len(V), np.inf)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for w in nb[u]:
            nd = d + float(np.linalg.norm(V[u] - V[w]))
            if nd < dist[w]:
                dist[w] = nd
                heapq.heappush(heap, (nd, w))
    return dist


# -- numbers -------------------------------------------------------------------------


@pytest.mark.parametrize("fp", ["2.2", "8.4", "4.1"])
def test_edge_depth_region_is_breadth_first_search(plugin, session_open, model_a, fp):
    rig = session_open.rig()
    depth = rig.extents[fp][0]  # hops, the rig's own for this point
    out = arrays(run(plugin, session_open, fp=fp))
    hops = bfs_hops(model_a.skin.faces, model_a.skin.n_vertices, model_a.feature_points[fp].vertex)
    np.testing.assert_array_equal(out["edge-depth region"], hops < depth)
    near = hops < depth
    np.testing.assert_array_equal(out["surface distance"][near], hops[near])
    assert out["edge-depth region"].sum() > 10


@pytest.mark.parametrize("fp", ["2.2", "3.1"])
def test_edge_length_region_is_dijkstra(plugin, session_a, model_a, fp):
    rig = session_a.rig()
    depth = rig.extents[fp][0]  # model units (the default "length" metric)
    out = arrays(run(plugin, session_a, fp=fp))
    V, F = model_a.skin.vertices, model_a.skin.faces
    dist = dijkstra_lengths(V, F, model_a.feature_points[fp].vertex)
    clear = np.abs(dist - depth) > 1e-9 * model_a.size  # no rounding ties at the border
    np.testing.assert_array_equal(out["edge-depth region"][clear], (dist < depth)[clear])
    np.testing.assert_allclose(out["surface distance"][dist < depth], dist[dist < depth],
                               rtol=1e-12, atol=1e-9)


def test_depth_parameter_is_in_the_rig_metric(plugin, session_open, model_a):
    hops = bfs_hops(model_a.skin.faces, model_a.skin.n_vertices,
                    model_a.feature_points["2.2"].vertex)
    out = arrays(run(plugin, session_open, fp="2.2", depth=3.0))
    np.testing.assert_array_equal(out["edge-depth region"], hops < 3)


def test_natural_neighbour_region_is_direct_sibson(plugin, session_a, model_a):
    """Sibson coordinates from explicit Voronoi volumes, with the rig's sites
    (skin feature points, free points, enclosing cage), on both sides of the border."""
    fp = "2.2"
    out = arrays(run(plugin, session_a, fp=fp))
    nn = out["natural-neighbour region"]
    skin = model_a.skin
    V = skin.vertices
    fps = model_a.feature_points.values()
    verts = sorted({int(p.vertex) for p in fps if p.bound and p.part == skin.name})
    free = [p.position for p in fps if not p.bound]
    sites = np.vstack([V[verts], *([np.array(free)] if free else [])])
    sites = np.vstack([sites, enclosing_cage(np.vstack([V, sites]), margin=0.25)])
    j = verts.index(int(model_a.feature_points[fp].vertex))
    # vertices on each side of the region's border
    F = skin.faces
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    cross = e[nn[e[:, 0]] != nn[e[:, 1]]]
    inner = np.unique(cross[nn[cross]])[:12]
    outer = np.unique(cross[~nn[cross]])[:12]
    assert len(inner) and len(outer)
    for q in np.concatenate([inner, outer]):
        lam = sibson_coordinates_bruteforce(sites, V[q])[j]
        assert (lam > 1e-12) == nn[q], (q, lam)


@pytest.mark.parametrize("fp", ["2.2", "8.1", "2.4", "3.1", "5.3"])
def test_influence_region_is_the_rigs_within_both(plugin, session_a, fp):
    rig = session_a.rig()
    layer = run(plugin, session_a, fp=fp)
    out = arrays(layer)
    ed, nn, inf = out["edge-depth region"], out["natural-neighbour region"], out["influence region"]
    np.testing.assert_array_equal(inf, rig.region(fp))
    # the rig's third rule (the cell) only removes vertices: region within both
    assert not (inf & ~(ed & nn)).any()
    assert inf.sum() > 0
    cat = out["category"]
    np.testing.assert_array_equal(cat[inf], 4)
    np.testing.assert_array_equal(cat[~inf], (ed.astype(int) + 2 * nn.astype(int))[~inf])
    # what is drawn: each dual cell has the category of its vertex
    ds = layer.meshes[0].dataset
    np.testing.assert_array_equal(ds.cell_data["region"], cat[ds.cell_data["vertex"]])
    counts = {row["category"]: row["vertices"] for row in layer.table}
    assert sum(counts.values()) == len(cat)


def test_upper_lip_point_is_cut_from_the_lower_lip(plugin, session_a, model_a):
    """2.2's edge depth and natural neighbours reach the lower lip; the rig's region does not."""
    out = arrays(run(plugin, session_a, fp="2.2"))
    y = model_a.skin.vertices[:, 1]
    below = y < model_a.position("2.3")[1] - 0.2 * (model_a.position("2.3")[1]
                                                    - model_a.position("8.2")[1])
    both = out["edge-depth region"] & out["natural-neighbour region"]
    assert (both & below).any()
    assert not (out["influence region"] & below).any()


@pytest.mark.parametrize("fp", CORNERS)
def test_without_the_cell_rule_the_region_is_the_intersection(plugin, session_open, fp):
    out = arrays(run(plugin, session_open, fp=fp))
    both = out["edge-depth region"] & out["natural-neighbour region"]
    np.testing.assert_array_equal(out["influence region"], both)
    np.testing.assert_array_equal(out["influence region"], session_open.rig().region(fp))


def test_partition_owner_is_the_largest_weight(plugin, session_a, model_a):
    layer = run(plugin, session_a, mode="partition")
    rig = session_a.rig()
    ids = rig.kinematics.fp_ids
    dense = np.column_stack([rig.weights(i) for i in ids])
    owner = np.asarray(layer.meshes[0].dataset.field_data["owner"])
    moved = dense.max(axis=1) > 0
    np.testing.assert_array_equal(owner >= 0, moved)
    np.testing.assert_array_equal(dense[moved, owner[moved]], dense[moved].max(axis=1))
    # neighbouring patches have different colours
    ds = layer.meshes[0].dataset
    colour = np.zeros(len(owner), dtype=int)
    colour[ds.cell_data["vertex"]] = ds.cell_data["patch colour"]
    F = model_a.skin.faces
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    a, b = owner[e[:, 0]], owner[e[:, 1]]
    touch = (a >= 0) & (b >= 0) & (a != b)
    assert touch.any()
    assert (colour[e[touch, 0]] != colour[e[touch, 1]]).all()
    np.testing.assert_array_equal(colour == 0, ~moved)
    assert sorted(layer.labels[0].texts) == sorted({ids[k] for k in owner[moved]})
    rows = {r["fp"]: r["vertices owned"] for r in layer.table}
    assert sum(rows.values()) == int(moved.sum())


# -- helpers, on varying inputs ------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_vertex_cells_tile_each_triangle(seed):
    from facewb_plugins.influence import vertex_cells

    rng = np.random.default_rng(seed)
    V = rng.normal(size=(12, 3))
    F = np.array([rng.choice(12, 3, replace=False) for _ in range(int(rng.integers(1, 15)))])
    mesh, owner = vertex_cells(V, F)
    np.testing.assert_array_equal(np.asarray(mesh.points)[:12], V)
    m = len(F)
    np.testing.assert_array_equal(owner, F.T.ravel())
    # each corner quad is a third of its triangle (the barycentric dual cell), same side up
    quads = np.asarray(mesh.faces).reshape(-1, 5)[:, 1:]
    assert len(quads) == 3 * m
    P = np.asarray(mesh.points)
    q = 0.5 * np.cross(P[quads[:, 2]] - P[quads[:, 0]], P[quads[:, 3]] - P[quads[:, 1]])
    t = 0.5 * np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    np.testing.assert_allclose(q, np.tile(t / 3, (3, 1)), rtol=1e-9, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 25), st.integers(0, 10_000))
def test_greedy_colouring_separates_neighbours(n, seed):
    import scipy.sparse as sp
    from facewb_plugins.influence import greedy_colouring

    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.3, random_state=rng, format="csr")
    A = ((A + A.T) > 0).astype(float)
    A.setdiag(0)
    A.eliminate_zeros()
    max_degree = int(np.asarray(A.sum(axis=1)).max(initial=0))
    colour = greedy_colouring(A, max_degree + 1)
    rows, cols = A.nonzero()
    assert (colour[rows] != colour[cols]).all()
    assert colour.min() >= 0 and colour.max() <= max_degree


# -- pictures --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_renders_default(plugin, name, image_regression):
    session = Session.of(resolve_model(name))
    layer = run(plugin, session)
    image_regression(f"influence-regions-{name}-default",
                     layer_image(layer, session.models, SIZE, "front"))


def test_renders_partition(plugin, session_a, image_regression):
    layer = run(plugin, session_a, mode="partition")
    image_regression("influence-regions-generic-a-partition",
                     layer_image(layer, session_a.models, SIZE, "front"))


@pytest.mark.shared
def test_renders_default_song(plugin, third_party, image_regression):
    session = Session.of(load_model(third_party("crystal_ttvs", "song.WRL")))
    layer = run(plugin, session)
    image_regression("influence-regions-song-default",
                     layer_image(layer, session.models, SIZE, "front"))


# -- bad parameters ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"fp": "99.9"}, "fp"),
        ({"fp": "3.5"}, "fp"),  # on the eyeball: no skin region
        ({"fp": "absent"}, "fp"),  # a standard point the model does not define
        ({"fp": "7.1"}, "fp"),  # a free point: not on the skin
        ({"depth": -1.0}, "depth"),
        ({"depth": 0.0}, "depth"),
        ({"depth": "far"}, "depth"),
        ({"mode": "everything"}, "mode"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_parameters(plugin, session_a, model_a, params, named):
    if params.get("fp") == "absent":
        from workbench.mpeg4 import FEATURE_POINT_IDS

        params = {"fp": next(i for i in FEATURE_POINT_IDS if i not in model_a.feature_points)}
    with pytest.raises(PluginParamError, match=rf"\b{named}\b"):
        run(plugin, session_a, **params)

