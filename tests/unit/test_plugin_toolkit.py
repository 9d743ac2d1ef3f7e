"""The plugin toolkit (workbench.view.toolkit) and the plugin contract of every plugin.

Oracles: the rig itself (its hop depths, its sites, its linear precision), a
brute-force neighbourhood for the local edge length, and the signature of each
registered plugin's ``compute`` for its declared parameters.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from synthetic import blob_model

from workbench.animation.rig import build_rig
from workbench.geometry import regions
from workbench.view import toolkit
from workbench.view.plugin import PluginParamError, discover, load_plugin
from workbench.view.session import Session


@pytest.fixture(scope="module")
def model():
    return blob_model()


@pytest.fixture(scope="module")
def hops_rig(model):
    return build_rig(model, metric="hops")


def test_local_edge_length_is_the_brute_force_neighbourhood_mean(model):
    V, F = model.skin.vertices, model.skin.faces
    edge = regions.vertex_edge_length(V, F)
    verts = [0, 17, 400, len(V) - 1]
    for radius in (5.0, 20.0, 60.0):
        got = regions.local_edge_length(V, F, verts, radius)
        for v, g in zip(verts, got, strict=True):
            near = edge[(np.linalg.norm(V - V[v], axis=1) <= radius) & (edge > 0)]
            assert g == pytest.approx(near.mean(), rel=1e-12)


def test_local_hops_is_the_rigs_hop_depth(model, hops_rig):
    V, F = model.skin.vertices, model.skin.faces
    assert hops_rig.extents  # some points move, with depths in hops
    for fp, (depth, _) in hops_rig.extents.items():
        v = model.feature_points[fp].vertex
        assert toolkit.local_hops(V, F, v, hops_rig.depth) == depth, fp


def test_site_index_and_raw_sibson_field(model, hops_rig):
    V = model.skin.vertices
    S = toolkit.rig_sibson(hops_rig)
    assert toolkit.rig_sibson(hops_rig) is S  # once per rig
    # linear precision and partition of unity: the raw coordinates on the rig's sites
    assert np.abs(S @ hops_rig.sites - V).max() <= 1e-9 * model.size
    assert np.abs(np.asarray(S.sum(axis=1)).ravel() - 1).max() <= 1e-12
    for fp in model.feature_points.values():
        if fp.part != model.skin.name:
            continue
        j = toolkit.site_index(hops_rig, fp.id)
        nearest = int(np.argmin(np.linalg.norm(hops_rig.sites - V[fp.vertex], axis=1)))
        assert j == nearest
        s = toolkit.sibson_field(hops_rig, fp.id)
        assert s[fp.vertex] == pytest.approx(1.0)  # Lagrange property at its own site
        assert np.array_equal(s, S[:, [j]].toarray().ravel())
    with pytest.raises(PluginParamError, match="3.5.*not on the skin"):
        toolkit.site_index(hops_rig, "3.5")


def test_feature_point_lookup_and_units(model):
    session = Session.of(model, fp="3.5")
    assert toolkit.feature_point_arg(session, None) == "3.5"
    assert toolkit.feature_point_arg(session, "2.1") == "2.1"
    with pytest.raises(PluginParamError, match="fp: no feature point"):
        toolkit.feature_point_arg(session.replace(selected_fp=None), None)
    with pytest.raises(PluginParamError, match="on part 'eye_l'"):
        toolkit.skin_vertex(model, "3.5")
    with pytest.raises(PluginParamError, match="a free point"):
        toolkit.skin_vertex(model, "7.1")
    with pytest.raises(PluginParamError, match="no feature point 2.99"):
        toolkit.skin_vertex(model, "2.99")
    assert toolkit.unit_name(model) == "mm"
    unknown = model.replace(units="unknown")
    assert toolkit.unit_name(unknown) == "model units"
    assert toolkit.unit_name(unknown, short=True) == "units"


def test_accessory_meshes_colours_and_pose(model):
    (eye,) = toolkit.accessory_meshes(model)
    assert eye.color == toolkit.NEUTRAL_COLORS["eyeball_l"]
    moved = {p.name: p.vertices + 1.0 for p in model.parts.values()}
    (eye,) = toolkit.accessory_meshes(model, moved, color=(0.1, 0.2, 0.3))
    assert eye.color == (0.1, 0.2, 0.3)  # the part has no colour of its own
    np.testing.assert_array_equal(eye.dataset.points, moved["eye_l"])


@pytest.mark.parametrize("name", sorted(discover()))
def test_param_defaults_are_the_compute_defaults(name):
    """Each declared parameter is a keyword of ``compute`` with the same default, and
    ``compute`` takes no other keyword: calling it directly means what the CLI means."""
    plugin = load_plugin(name)
    sig = inspect.signature(plugin.compute)
    keywords = {k: p for k, p in sig.parameters.items() if k != "session"
                and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}
    declared = {p.name: p for p in plugin.parameters}
    assert set(keywords) == set(declared), name
    for key, param in declared.items():
        assert keywords[key].default == param.default, (name, key)


def test_fap_params_are_the_arguments_of_fap_request():
    params = toolkit.fap_params(4, 200.0)
    request = inspect.signature(toolkit.fap_request).parameters
    assert [p.name for p in params] == [k for k in request if k not in ("session", "models")]
    assert params[0].default == 4 and "lower_t_midlip" in params[0].description
    assert params[1].default == 200.0 and params[2].default is False


def test_fap_list_names_and_numbers_once_each_within_the_limit():
    from workbench.view.plugin import PluginParamError
    from workbench.view.toolkit import fap_list

    assert fap_list("3, open_jaw,4,,5", 3) == [3, 4, 5]
    for bad, why in (("viseme", "high-level"), ("3,4,5,6", "give 1 to 3"), ("", "give 1 to 3"),
                     ("no_such_fap", "parameter faps")):
        with pytest.raises(PluginParamError, match=why):
            fap_list(bad, 3)


def test_polylines_keep_each_track_as_one_line():
    from workbench.view.toolkit import polylines

    a, b = np.zeros((3, 3)), np.ones((2, 3))
    lines = polylines([a, b])
    assert lines.n_points == 5 and lines.n_lines == 2
    assert lines.lines.tolist() == [3, 0, 1, 2, 2, 3, 4]
    assert polylines([]).n_points == 0
