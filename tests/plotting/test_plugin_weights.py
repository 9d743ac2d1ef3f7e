"""The sibson-weights plugin: the rig's weight field, the raw Sibson coordinate field, their
difference, and the partition-of-unity check field.

Oracles: the rig itself for the weight field (the layer must show exactly
``rig.weights(fp)``), the Lagrange property at the feature point's vertex, and
the analytic properties of Sibson coordinates for the coordinate and check
fields: they are 1 at their own site and 0 at the others, sum to one and
reproduce the query positions, computed here independently with
``sibson_coordinates`` on the rig's sites. That the check field uses the rig's
own sites is checked through the rig's operator: a feature point never moves a
vertex outside the support of its Sibson coordinate.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.datasets import resolve_model
from workbench.geometry.sibson import sibson_coordinates
from workbench.view.plugin import PluginParamError, load_plugin, resolve_params
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)
PLUGIN = "sibson-weights"


@pytest.fixture(scope="module")
def plugin():
    return load_plugin(PLUGIN)


@pytest.fixture(scope="module")
def sessions():
    """One session per generic model, so each rig is built once for the module."""
    return {name: Session.of(resolve_model(name)) for name in ("generic-a", "generic-b")}


def field(layer, name):
    lm = layer.meshes[0]
    assert lm.scalars == name
    return np.asarray(lm.dataset.point_data[name])


@pytest.mark.parametrize("fp", ["2.2", "8.4", "4.1", "5.2", "2.1"])
def test_weight_field_is_the_rigs_weight(plugin, sessions, fp):
    session = sessions["generic-a"]
    layer = run(plugin, session, fp=fp)
    w = field(layer, f"weight of {fp}")
    rig = session.rig()
    assert np.array_equal(w, rig.weights(fp))
    model = session.model
    v = model.feature_point(fp).vertex
    assert w[v] == pytest.approx(1.0 / sum(  # shared vertices split the unit row
        1 for p in model.feature_points.values() if p.part == model.skin.name and p.vertex == v))
    assert w.min() >= 0 and w.max() <= 1 + 1e-12
    assert layer.meshes[0].scalar_bar_title == f"rig weight of {fp}"
    assert np.allclose(layer.labels[0].points, model.position(fp)[None])
    assert f"{np.count_nonzero(w)} vertices move with {fp}" in layer.notes[0]


def test_weight_field_follows_the_selected_point(plugin, sessions):
    session = sessions["generic-a"].replace(selected_fp="3.1")
    layer = run(plugin, session)
    assert np.array_equal(field(layer, "weight of 3.1"), session.rig().weights("3.1"))


@pytest.mark.parametrize("fp", ["2.3", "5.1"])
def test_sibson_field_is_the_raw_coordinate_and_difference_the_rest(plugin, sessions, fp):
    session = sessions["generic-b"]
    model, rig = session.model, session.rig()
    V = model.skin.vertices
    v = model.feature_point(fp).vertex
    j = int(np.argmin(np.linalg.norm(rig.sites - V[v], axis=1)))  # the site at its vertex
    expected = sibson_coordinates(rig.sites, V).tocsc()[:, [j]].toarray().ravel()
    s = field(run(plugin, session, fp=fp, field="sibson"), f"Sibson coordinate of {fp}")
    np.testing.assert_allclose(s, expected, rtol=0, atol=1e-12)
    # Lagrange property: 1 at its own site, 0 at every other skin site's vertex
    assert s[v] == pytest.approx(1.0, abs=1e-12)
    others = {p.vertex for p in model.feature_points.values()
              if p.part == model.skin.name and p.vertex != v}
    assert np.abs(s[sorted(others)]).max() <= 1e-12
    d = field(run(plugin, session, fp=fp, field="difference"),
              f"rig weight - Sibson coordinate of {fp}")
    np.testing.assert_array_equal(d, rig.weights(fp) - s)


def test_difference_shows_what_the_issue_measured(plugin, sessions):
    # issue 14: on generic-b the rig weight of 2.3 exceeds its Sibson coordinate by 0.66
    layer = run(plugin, sessions["generic-b"], fp="2.3", field="difference")
    d = field(layer, "rig weight - Sibson coordinate of 2.3")
    assert d.max() == pytest.approx(0.659, abs=0.005)
    assert "max 0.659" in layer.notes[0]
    lm = layer.meshes[0]
    assert lm.cmap == "RdBu_r" and lm.clim == (-np.abs(d).max(), np.abs(d).max())


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_sum_field_is_one_on_every_skin_vertex(plugin, sessions, name):
    session = sessions[name]
    layer = run(plugin, session, field="sum")
    total = field(layer, "sum of weights")
    assert len(total) == session.model.skin.n_vertices
    assert np.abs(total - 1.0).max() <= 1e-12


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_check_field_uses_the_rigs_sites(sessions, name):
    session = sessions[name]
    model, rig = session.model, session.rig()
    sites = rig.sites
    V = model.skin.vertices
    S = sibson_coordinates(sites, V).tocsc()
    # linear precision: the coordinates reproduce the vertex positions
    assert np.abs(S @ sites - V).max() <= 1e-9 * model.size
    # one site per skin vertex carrying points, in ascending vertex order: the
    # weight of a moving point is zero wherever its Sibson coordinate is
    verts = sorted({fp.vertex for fp in model.feature_points.values()
                    if fp.part == model.skin.name})
    assert np.array_equal(sites[: len(verts)], V[verts])
    checked = 0
    for fp in model.feature_points.values():
        if fp.part != model.skin.name:
            continue
        w = rig.weights(fp.id)
        if not w.any():
            continue  # a point no FAP moves
        s = S[:, verts.index(fp.vertex)].toarray().ravel()
        assert not np.any((w > 0) & (s == 0)), fp.id
        checked += 1
    assert checked > 40


def test_bad_parameters_name_the_parameter(plugin, sessions):
    session = sessions["generic-a"]
    with pytest.raises(PluginParamError, match="field"):
        resolve_params(plugin, {"field": "total"}, session)
    with pytest.raises(PluginParamError, match="fp"):
        resolve_params(plugin, {"fp": "2.99"}, session)
    with pytest.raises(PluginParamError, match="cmap"):
        resolve_params(plugin, {"cmap": "no-such-map"}, session)
    with pytest.raises(PluginParamError, match="depth"):
        resolve_params(plugin, {"depth": 3}, session)
    none_selected = session.replace(selected_fp=None)
    with pytest.raises(PluginParamError, match="fp"):
        run(plugin, none_selected)


# -- pictures ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_renders_default(plugin, sessions, name, image_regression):
    session = sessions[name]
    image = layer_image(run(plugin, session), session.models, SIZE, "front")
    image_regression(f"{PLUGIN}-{name}-default", image)


def test_renders_sum(plugin, sessions, image_regression):
    session = sessions["generic-a"]
    image = layer_image(run(plugin, session, field="sum"), session.models, SIZE, "front")
    image_regression(f"{PLUGIN}-generic-a-sum", image)


def test_renders_default_song(plugin, third_party, image_regression):
    from workbench.io import load_model

    session = Session.of(load_model(third_party("crystal_ttvs", "song.WRL")))
    image = layer_image(run(plugin, session), session.models, SIZE, "front")
    image_regression(f"{PLUGIN}-song-default", image)


@pytest.mark.parametrize("what", ["point", "sibson", "difference"])
def test_renders_cheek_point(plugin, sessions, what, image_regression):
    # the gallery's picture: a region on open skin, with its smooth border; beside it the
    # raw coordinate reaching past the region, and where the rig differs from it
    session = sessions["generic-b"]
    layer = run(plugin, session, fp="5.1", field=what)
    image = layer_image(layer, session.models, SIZE, "three-quarter")
    image_regression(f"{PLUGIN}-generic-b-cheek" + ("" if what == "point" else f"-{what}"),
                     image)


def test_renders_lower_lip_difference(plugin, sessions, image_regression):
    session = sessions["generic-b"]
    layer = run(plugin, session, fp="2.3", field="difference")
    image_regression(f"{PLUGIN}-generic-b-2.3-difference",
                     layer_image(layer, session.models, SIZE, "front"))
