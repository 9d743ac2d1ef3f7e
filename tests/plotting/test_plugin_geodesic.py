"""geodesic-regions: heat vs exact geodesics, flat grid = Euclidean, edge depth = BFS."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import bfs_hops

from workbench.datasets import resolve_model
from workbench.io import load_model
from workbench.model import FaceModel, FeaturePoint, Part
from workbench.view.plugin import PluginParamError, load_plugin
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)
#: Heat method vs exact geodesic on generic-a, over the vertices whose exact distance
#: is between a quarter and twice the radius (measured at the time of writing on 2.2,
#: 8.4, 4.1, 5.3, 9.3, 3.1: median 1.7-3.9 %, 95th percentile 3.6-10.9 %, largest
#: error 0.06-0.12 radius, IoU of the two regions 0.90-0.96; 2.2, on the lip slit, is
#: the worst).
HEAT_MEDIAN = 0.05
HEAT_P95 = 0.15
HEAT_MAX_OF_RADIUS = 0.15
HEAT_REGION_IOU = 0.85


@pytest.fixture(scope="module")
def plugin():
    return load_plugin("geodesic-regions")


def flat_model() -> FaceModel:
    """A flat, irregularly triangulated 100 x 80 mm sheet with lip-corner points (MW0)."""
    import pyvista as pv

    sheet = pv.Plane(i_size=100, j_size=80, i_resolution=25, j_resolution=20).triangulate()
    rng = np.random.default_rng(7)
    V = np.asarray(sheet.points, dtype=np.float64)
    inner = (np.abs(V[:, 0]) < 49) & (np.abs(V[:, 1]) < 39)
    V[inner, :2] += rng.uniform(-1.0, 1.0, size=(int(inner.sum()), 2))  # irregular, still flat
    F = np.asarray(sheet.faces).reshape(-1, 4)[:, 1:]

    def near(x, y):
        return int(np.argmin(np.linalg.norm(V[:, :2] - (x, y), axis=1)))

    fps = [FeaturePoint("2.2", "skin", near(0, 0)), FeaturePoint("2.4", "skin", near(20, 0)),
           FeaturePoint("8.3", "skin", near(28, 4)), FeaturePoint("8.4", "skin", near(-28, 4))]
    return FaceModel([Part("skin", V, F, role="skin")], fps, name="flat", units="mm")


@pytest.fixture(scope="module")
def flat():
    m = flat_model()
    return m, Session.of(m, depth=30.0, margin=5.0)


def field(layer, name):
    return np.asarray(layer.meshes[0].dataset.point_data[name])



# -- numbers -------------------------------------------------------------------------


@pytest.mark.parametrize("fp", ["2.2", "5.3", "3.1"])
def test_heat_is_close_to_exact(plugin, session_a, fp):
    heat = run(plugin, session_a, fp=fp)
    exact = run(plugin, session_a, fp=fp, method="exact")
    h, e = field(heat, "geodesic distance"), field(exact, "geodesic distance")
    radius = session_a.rig().depth
    sel = (e >= radius / 4) & (e <= 2 * radius)
    rel = np.abs(h - e)[sel] / e[sel]
    assert np.median(rel) <= HEAT_MEDIAN
    assert np.percentile(rel, 95) <= HEAT_P95
    assert np.abs(h - e)[e <= 2 * radius].max() <= HEAT_MAX_OF_RADIUS * radius
    hr, er = h <= radius, e <= radius
    assert (hr & er).sum() / (hr | er).sum() >= HEAT_REGION_IOU


@pytest.fixture(scope="module")
def flat_field(plugin, flat):
    """(fp, method) -> (geodesic field, Euclidean distance); a function keeps hypothesis'
    example reports short."""
    model, session = flat

    def at(fp, method):
        layer = run(plugin, session, fp=fp, method=method)
        V = model.skin.vertices
        return field(layer, "geodesic distance"), np.linalg.norm(
            V - V[model.feature_points[fp].vertex], axis=1)

    return at


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["2.2", "2.4", "8.3", "8.4"]))
def test_flat_exact_geodesic_is_euclidean(flat_field, fp):
    d, euclid = flat_field(fp, "exact")
    np.testing.assert_allclose(d, euclid, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("fp", ["2.2", "8.4"])
def test_flat_heat_geodesic_is_nearly_euclidean(flat_field, fp):
    d, euclid = flat_field(fp, "heat")
    far = euclid > 5.0
    rel = np.abs(d - euclid)[far] / euclid[far]
    assert np.median(rel) < 0.05 and np.percentile(rel, 95) < 0.10


@pytest.mark.parametrize("fp", ["2.2", "8.4", "4.1"])
def test_edge_depth_is_breadth_first_search(plugin, session_a, model_a, fp):
    layer = run(plugin, session_a, fp=fp, field="edge-depth", depth=7)
    skin = model_a.skin
    hops = bfs_hops(skin.faces, skin.n_vertices, model_a.feature_points[fp].vertex)
    np.testing.assert_array_equal(field(layer, "edge depth"), hops)
    np.testing.assert_array_equal(field(layer, "region").astype(bool), hops <= 7)
    row = next(r for r in layer.table if r["region"] == "edge depth")
    assert row["vertices"] == int((hops <= 7).sum())


def test_regions_and_table(plugin, session_a, model_a):
    rig = session_a.rig()
    layer = run(plugin, session_a, fp="5.3", radius=40.0)
    d = field(layer, "geodesic distance")
    region = field(layer, "region").astype(bool)
    np.testing.assert_array_equal(region, d <= 40.0)
    np.testing.assert_array_equal(field(layer, "rig region").astype(bool), rig.region("5.3"))
    rows = {r["region"]: r for r in layer.table}
    assert rows["geodesic"]["vertices"] == int(region.sum())
    assert rows["geodesic"]["in rig region"] == int((region & rig.region("5.3")).sum())
    assert rows["rig influence"]["vertices"] == int(rig.region("5.3").sum())
    union = int((region | rig.region("5.3")).sum())
    assert rows["geodesic"]["overlap (IoU)"] == pytest.approx(
        rows["geodesic"]["in rig region"] / union)


def test_default_radius_is_the_rigs_depth(plugin, session_a, model_a):
    layer = run(plugin, session_a)
    radius = session_a.rig().depth
    np.testing.assert_array_equal(field(layer, "region").astype(bool),
                                  field(layer, "geodesic distance") <= radius)
    assert f"{radius:.3g} {model_a.units}" in layer.title


def test_region_border_line_is_at_the_radius(plugin, session_a, model_a):
    """The thick black line is the iso-line at the radius, lifted a little off the skin."""
    from scipy.spatial import cKDTree

    from workbench.geometry.regions import vertex_edge_length

    layer = run(plugin, session_a, fp="5.3", radius=40.0)
    border = next(lm for lm in layer.meshes if lm.line_width == 4.0 and lm.color == (0, 0, 0))
    lines = border.dataset
    assert lines.n_points > 10 and lines.n_lines > 10
    np.testing.assert_allclose(lines.point_data["f"], 40.0, rtol=1e-9)
    V, F = model_a.skin.vertices, model_a.skin.faces
    near = cKDTree(V).query(np.asarray(lines.points))[0]
    assert near.max() < 2 * vertex_edge_length(V, F).max()
    # the line encloses the feature point: its points surround 5.3's vertex
    centre = V[model_a.feature_points["5.3"].vertex]
    assert np.linalg.norm(np.asarray(lines.points).mean(axis=0) - centre) < 40.0


# -- pictures --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_renders_default(plugin, name, image_regression):
    session = Session.of(resolve_model(name))
    layer = run(plugin, session)
    image_regression(f"geodesic-regions-{name}-default",
                     layer_image(layer, session.models, SIZE, "front"))


def test_renders_edge_depth(plugin, session_a, image_regression):
    layer = run(plugin, session_a, field="edge-depth")
    image_regression("geodesic-regions-generic-a-edge-depth",
                     layer_image(layer, session_a.models, SIZE, "front"))


@pytest.mark.shared
def test_renders_default_song(plugin, third_party, image_regression):
    """song.WRL's skin has zero-area faces, on which libigl fails: they are left out."""
    session = Session.of(load_model(third_party("crystal_ttvs", "song.WRL")))
    layer = run(plugin, session)
    d = field(layer, "geodesic distance")
    assert np.isfinite(d).mean() > 0.99
    image_regression("geodesic-regions-song-default",
                     layer_image(layer, session.models, SIZE, "front"))


# -- bad parameters ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"fp": "3.5"}, "fp"),
        ({"fp": "7.1"}, "fp"),
        ({"fp": "12.1"}, "fp"),
        ({"field": "euclidean"}, "field"),
        ({"method": "fast"}, "method"),
        ({"radius": -5.0}, "radius"),
        ({"radius": 0.0}, "radius"),
        ({"depth": 0}, "depth"),
        ({"depth": 2.5}, "depth"),
        ({"cmap": "no-such-map"}, "cmap"),
        ({"sources": 3}, "sources"),
    ],
)
def test_bad_parameters(plugin, session_a, params, named):
    with pytest.raises(PluginParamError, match=rf"\b{named}\b"):
        run(plugin, session_a, **params)
