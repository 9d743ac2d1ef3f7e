"""The compare-models plugin: one FAP (or frame) on two models, measured in FAPU.

Oracles: the MPEG-4 definition of a low-level FAP (its feature point moves by
``value`` FAPU on every model: model independence), the FAP's axis for the
direction, and an independent area computation with VTK for the influence
regions (PyVista's cell extraction and ``area``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench import mpeg4
from workbench.animation.fap import frame_from_values
from workbench.datasets import resolve_model
from workbench.errors import WorkbenchError
from workbench.view.meshes import skin_mesh
from workbench.view.plugin import PluginParamError, load_plugin, resolve_params
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)
PLUGIN = "compare-models"
#: Low-level translation FAPs both generic faces show, with their FAPU.
FAPS = (3, 4, 5, 6, 12, 19, 31, 33, 35, 51, 53, 59)


@pytest.fixture(scope="module")
def plugin():
    return load_plugin(PLUGIN)


@pytest.fixture(scope="module")
def models():
    return resolve_model("generic-a"), resolve_model("generic-b")


@pytest.fixture(scope="module")
def session(models):
    """Both rigs built once for the module."""
    s = Session.of(*models)
    s.rig(0), s.rig(1)
    return s


def row(layer, fp):
    (r,) = [r for r in layer.table if r["fp"] == fp]
    return r


def test_needs_two_models(plugin, models):
    one = Session.of(models[0])
    with pytest.raises(WorkbenchError, match="two models"):
        run(plugin, one)


@pytest.mark.parametrize("number", FAPS)
def test_driven_point_moves_value_fapu_on_both_models(plugin, session, number):
    f = mpeg4.fap(number)
    value = 300.0 if f.direction == "B" else 200.0
    layer = run(plugin, session, fap=number, value=value)
    r = row(layer, f.fp)
    u = f.units
    assert r[f"motion A ({u})"] == pytest.approx(value, rel=1e-9)
    assert r[f"motion B ({u})"] == pytest.approx(value, rel=1e-9)
    assert r[f"difference ({u})"] <= 1e-9 * value


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(number=st.sampled_from(FAPS), value=st.floats(1.0, 1000.0))
def test_model_independence_for_any_value(plugin, session, number, value):
    f = mpeg4.fap(number)
    layer = run(plugin, session, fap=number, value=value)
    r = row(layer, f.fp)
    assert r[f"motion A ({f.units})"] == pytest.approx(value, rel=1e-9)
    assert r[f"difference ({f.units})"] <= 1e-9 * value


def test_motion_is_along_the_faps_axis(plugin, session, models):
    # the layer's posed skins, in the display frame of each viewport: the driven vertex
    # moved by value x FAPU along the FAP's direction (scaled by the display similarity
    # for B, which is recovered from the neutral bounding boxes)
    f = mpeg4.fap("raise_l_cornerlip")
    layer = run(plugin, session, fap=f.number, value=400.0)
    for k, m in enumerate(models):
        skin = next(lm.dataset for lm in layer.meshes if lm.viewport == k and lm.scalars)
        v = m.feature_point(f.fp).vertex
        a, b = models[0].bounds, m.bounds
        s = models[0].size / m.size
        t = 0.5 * (a[0] + a[1]) - s * 0.5 * (b[0] + b[1])
        moved = (skin.points[v] - t) / s - m.skin.vertices[v]
        unit = session.rig(k).kinematics.fapu.unit(f.units)
        assert np.allclose(moved, 400.0 * unit * np.array(f.translation), atol=1e-9 * m.size)


def test_region_area_matches_vtk(plugin, session, models):
    layer = run(plugin, session)  # open_jaw: 2.1, 2.10, 2.11, 2.12 move with the jaw
    checked = 0
    for r in layer.table:
        for k, m in enumerate(models):
            key = f"region {'AB'[k]} / skin"
            fp = m.feature_points[r["fp"]]
            if fp.part != m.skin.name:
                assert r[key] is None
                continue
            region = session.rig(k).region(r["fp"])
            mesh = skin_mesh(m)
            inside = mesh.extract_points(region, adjacent_cells=False)
            assert r[key] == pytest.approx(inside.area / mesh.area, rel=1e-9)
            assert 0 < r[key] < 1
            checked += 1
    assert checked == 8


def test_field_shares_one_range_and_reads_in_fapu(plugin, session, models):
    layer = run(plugin, session)  # open_jaw = 512 MNS
    fields = [lm for lm in layer.meshes if lm.scalars == "displacement"]
    assert [lm.viewport for lm in fields] == [0, 1]
    assert fields[0].clim == fields[1].clim
    assert [lm.show_scalar_bar for lm in fields] == [False, True]
    for k, (lm, m) in enumerate(zip(fields, models, strict=True)):
        d = lm.dataset.point_data["displacement"]
        # in MNS0: the chin point moves 512 MNS = 0.5 MNS0; nothing moves more
        assert d[m.feature_point("2.1").vertex] == pytest.approx(0.5, rel=1e-9)
        assert d.max() == pytest.approx(0.5, rel=1e-9)
        mm = run(plugin, session, units="model")
        d_mm = [x for x in mm.meshes if x.scalars == "displacement"][k].dataset.point_data[
            "displacement"]
        mns0 = session.rig(k).kinematics.fapu.base("MNS")
        assert np.allclose(d_mm, d * mns0, rtol=1e-12, atol=1e-12)
    assert fields[0].clim == pytest.approx((0.0, 0.5), rel=1e-9)


def test_second_model_is_drawn_in_the_first_ones_frame(plugin, session, models):
    layer = run(plugin, session, value=0.0)  # neutral faces
    a = next(lm.dataset for lm in layer.meshes if lm.viewport == 0 and lm.scalars)
    b = next(lm.dataset for lm in layer.meshes if lm.viewport == 1 and lm.scalars)
    used = [np.unique(m.skin.faces) for m in models]
    box = [np.array([d.points[u].min(axis=0), d.points[u].max(axis=0)]) for d, u in
           zip((a, b), used, strict=True)]
    assert np.allclose(box[0].mean(axis=0), box[1].mean(axis=0), atol=1e-9 * models[0].size)
    assert np.linalg.norm(box[1][1] - box[1][0]) == pytest.approx(models[0].size, rel=1e-12)
    assert np.array_equal(a.points, models[0].skin.vertices)
    assert layer.table == []  # nothing moves


def test_session_frame_is_applied_to_both(plugin, session):
    frame = frame_from_values({"open_jaw": 300, "raise_b_midlip": 100})
    framed = session.replace(frame=frame)
    layer = run(plugin, framed, use_session_frame=True, fapu="MNS")
    # 2.1 gets open_jaw, 2.3 raise_b_midlip (the jaw FAPs move 2.1, 2.10-2.12, not the
    # lip point: a feature point moves by its own FAPs only); both in MNS
    for key in ("motion A (MNS)", "motion B (MNS)"):
        assert row(layer, "2.1")[key] == pytest.approx(300, rel=1e-9)
        assert row(layer, "2.3")[key] == pytest.approx(100, rel=1e-9)
    assert layer.n_viewports == 2 and len(layer.titles) == 2
    # auto FAPU for a frame is ES: the motion in ES differs by the models' MNS0/ES0
    auto = run(plugin, framed, use_session_frame=True)
    for k, col in enumerate(("motion A (ES)", "motion B (ES)")):
        kin = session.rig(k).kinematics.fapu
        assert row(auto, "2.1")[col] == pytest.approx(
            300 * kin.unit("MNS") / kin.unit("ES"), rel=1e-9)


def test_bad_parameters_name_the_parameter(plugin, session):
    with pytest.raises(PluginParamError, match="value"):
        resolve_params(plugin, {"value": 2e6}, session)
    with pytest.raises(PluginParamError, match="units"):
        resolve_params(plugin, {"units": "inches"}, session)
    with pytest.raises(PluginParamError, match="fapu"):
        resolve_params(plugin, {"fapu": "XX"}, session)
    with pytest.raises(PluginParamError, match="cmap"):
        resolve_params(plugin, {"cmap": "no-such-map"}, session)
    with pytest.raises(PluginParamError, match="fap"):
        run(plugin, session, fap=1)  # high-level
    with pytest.raises(PluginParamError, match="value"):
        run(plugin, session, fap="open_jaw", value=-10.0)  # unidirectional
    with pytest.raises(PluginParamError, match="use_session_frame"):
        run(plugin, session, use_session_frame=True)  # neutral session


def test_unknown_fap_names_the_parameter(plugin, session):
    with pytest.raises(PluginParamError, match="fap"):
        resolve_params(plugin, {"fap": "no_such_fap"}, session)


# -- pictures ------------------------------------------------------------------------


def test_renders_default(plugin, session, image_regression):
    image = layer_image(run(plugin, session), session.models, SIZE, "front")
    image_regression(f"{PLUGIN}-generic-a-generic-b-default", image)


def test_renders_frame(plugin, session, image_regression):
    frame = frame_from_values({"stretch_l_cornerlip": 300, "stretch_r_cornerlip": 300,
                               "raise_l_cornerlip": 250, "raise_r_cornerlip": 250})
    framed = session.replace(frame=frame)
    layer = run(plugin, framed, use_session_frame=True)
    image = layer_image(layer, framed.models, SIZE, "three-quarter")
    image_regression(f"{PLUGIN}-generic-a-generic-b-smile", image)


def test_renders_song(plugin, models, third_party, image_regression):
    from workbench.io import load_model

    song = load_model(third_party("crystal_ttvs", "song.WRL"))
    s = Session.of(models[0], song)
    # MW: song.fdp has no 9.15, so the rig cannot measure MNS (open_jaw) on it
    layer = run(plugin, s, fap="stretch_l_cornerlip", value=300.0)
    image_regression(f"{PLUGIN}-generic-a-song-stretch",
                     layer_image(layer, s.models, SIZE, "front"))
