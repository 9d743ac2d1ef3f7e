"""fap-displacement: the driven point moves by value x FAPU; nothing else is invented."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench import mpeg4
from workbench.animation.fap import frame_from_values
from workbench.datasets import resolve_model
from workbench.io import load_model
from workbench.view.plugin import PluginParamError, load_plugin
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image
from workbench.view.session import Session

SIZE = (640, 480)


@pytest.fixture(scope="module")
def plugin():
    return load_plugin("fap-displacement")


def skin_arrays(layer):
    ds = layer.meshes[0].dataset
    return np.asarray(ds.point_data["displacement"]), np.asarray(ds.point_data["magnitude"])


# -- numbers -------------------------------------------------------------------------


@pytest.mark.parametrize(("fap", "value"), [(3, 512.0), ("stretch_l_cornerlip", 300.0),
                                            ("raise_b_midlip", -200.0), (19, 700.0)])
def test_driven_point_moves_by_value_times_fapu(plugin, session_a, model_a, fap, value):
    f = mpeg4.fap(fap)
    layer = run(plugin, session_a, fap=fap, value=value)
    D, _ = skin_arrays(layer)
    expected = value * model_a.fapu().unit(f.units) * np.asarray(f.translation)
    v = model_a.feature_points[f.fp].vertex
    np.testing.assert_allclose(D[v], expected, atol=1e-9 * model_a.size)
    row = next(r for r in layer.table if r["fp"] == f.fp)
    units = model_a.units
    assert row[f"displacement ({units})"] == pytest.approx(np.linalg.norm(expected), rel=1e-9)
    assert row["FAPU"] == f.units
    assert row["displacement (FAPU)"] == pytest.approx(abs(value), rel=1e-9)
    text = layer.labels[0].texts[0]
    assert text.startswith(f"FAP {f.number} {f.name} = {value:g} FAPU -> ")
    assert text.endswith(f"{np.linalg.norm(expected):.3g} {units}")


@pytest.fixture(scope="module")
def open_jaw(plugin, session_a, model_a):
    """value -> (chin displacement, skin displacements, magnitudes, MNS unit); a function,
    so that hypothesis does not print the model with every example."""
    v = model_a.feature_points["2.1"].vertex
    unit = model_a.fapu().unit("MNS")

    def at(value):
        D, mag = skin_arrays(run(plugin, session_a, value=value))
        return D[v], D, mag, unit

    return at


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 2000.0, allow_nan=False))
def test_open_jaw_is_linear_in_the_value(open_jaw, value):
    chin, D, mag, unit = open_jaw(value)
    np.testing.assert_allclose(chin, [0.0, -value * unit, 0.0], atol=1e-9 * unit * 1024)
    np.testing.assert_array_equal(mag, np.linalg.norm(D, axis=1))


@pytest.mark.parametrize(("fap", "value"), [(3, 512.0), (6, 400.0), (31, 300.0)])
def test_vertices_outside_the_regions_do_not_move(plugin, session_a, fap, value):
    rig = session_a.rig()
    layer = run(plugin, session_a, fap=fap, value=value)
    D, mag = skin_arrays(layer)
    m = rig.motion({fap: value})
    moved_fps = [k for k, d in zip(m.fp_ids, m.displacement, strict=True) if np.any(d != 0)]
    assert moved_fps
    region = np.zeros(len(D), dtype=bool)
    for k in moved_fps:
        region |= rig.region(k)
    assert (mag[~region] == 0).all()
    assert (mag[region] > 0).any()


def test_magnitude_is_pose_minus_neutral(plugin, session_a, model_a):
    rig = session_a.rig()
    _, mag = skin_arrays(run(plugin, session_a))
    neutral = model_a.skin.vertices
    posed = rig.pose({3: 512.0})[model_a.skin.name]
    np.testing.assert_array_equal(mag, np.linalg.norm(posed - neutral, axis=1))


def test_session_frame(plugin, model_a):
    frame = frame_from_values({"open_jaw": 300, "raise_l_cornerlip": 200, "head_yaw": 10000})
    session = Session(Session.of(model_a).models, frame)
    layer = run(plugin, session, use_session_frame=True)
    D, mag = skin_arrays(layer)
    posed = session.pose()
    np.testing.assert_allclose(D, posed[model_a.skin.name] - model_a.skin.vertices, atol=1e-12)
    np.testing.assert_allclose(mag, np.linalg.norm(D, axis=1), atol=1e-12)
    # a row per moved feature point: all of them, as the head turns
    moved = session.rig().deformed_model(frame)
    expected = {k: float(np.linalg.norm(moved.position(k) - model_a.position(k)))
                for k in model_a.feature_points}
    rows = {r["fp"]: r[f"displacement ({model_a.units})"] for r in layer.table}
    assert set(rows) == {k for k, d in expected.items() if d > 1e-9 * model_a.size}
    for k, d in rows.items():
        assert d == pytest.approx(expected[k], rel=1e-9, abs=1e-12)


def test_table_lists_exactly_the_moved_points(plugin, session_a, model_a):
    layer = run(plugin, session_a, fap="open_jaw", value=512.0)
    posed = session_a.rig().pose({3: 512.0})
    moved = set()
    for k, p in model_a.feature_points.items():
        if p.bound:
            delta = posed[p.part][p.vertex] - model_a.parts[p.part].vertices[p.vertex]
            if np.linalg.norm(delta) > 1e-9 * model_a.size:
                moved.add(k)
    assert {r["fp"] for r in layer.table} == moved
    assert {"2.1", "2.10", "2.11", "2.12"} <= moved  # the jaw moves as a whole


def test_arrows_sit_on_moved_vertices(plugin, session_a, model_a):
    layer = run(plugin, session_a)
    D, mag = skin_arrays(layer)
    arrows = next(lm for lm in layer.meshes if lm.vectors is not None)
    idx = np.asarray(arrows.dataset.point_data["skin vertex"])
    assert len(idx) > 5
    assert (mag[idx] > 0).all()
    np.testing.assert_array_equal(arrows.dataset.point_data["displacement"], D[idx])
    # tails a small lift off the posed vertex, arrows long enough to see
    posed = layer.meshes[0].dataset.points
    lift = np.linalg.norm(np.asarray(arrows.dataset.points) - np.asarray(posed)[idx], axis=1)
    assert lift.max() <= 0.01 * model_a.size
    assert arrows.arrow_scale * mag.max() == pytest.approx(0.05 * model_a.size)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 60), st.floats(0.05, 2.0), st.integers(0, 10_000))
def test_thin_points_keeps_the_largest_per_cube(n, spacing, seed):
    from facewb_plugins.displacement import thin_points

    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, size=(n, 3))
    w = rng.integers(0, 5, size=n).astype(float)  # ties happen
    keep = thin_points(P, w, spacing)
    cube = [tuple(c) for c in np.floor(P / spacing).astype(int)]
    cubes = {}
    for i, c in enumerate(cube):
        cubes.setdefault(c, []).append(i)
    assert len(keep) == len(cubes)
    for i in keep:
        members = cubes[cube[i]]
        best = max(w[j] for j in members)
        assert w[i] == best and i == min(j for j in members if w[j] == best)


# -- pictures --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_renders_default(plugin, name, image_regression):
    session = Session.of(resolve_model(name))
    layer = run(plugin, session)
    image_regression(f"fap-displacement-{name}-default",
                     layer_image(layer, session.models, SIZE, "three-quarter"))


@pytest.mark.shared
def test_renders_song(plugin, third_party, image_regression):
    session = Session.of(load_model(third_party("crystal_ttvs", "song.WRL")))
    kin = session.rig().kinematics
    if 3 in kin.unsupported:
        # song.WRL has no 9.15, so MNS is not measured; the FAPU its header declares
        # is not used by animation.motion (yet): the default FAP must say so, not draw zero.
        with pytest.raises(PluginParamError, match=r"parameter fap: FAP 3 open_jaw"):
            run(plugin, session)
        layer, variant = run(plugin, session, fap="stretch_l_cornerlip", value=400.0), "stretch"
    else:
        layer, variant = run(plugin, session), "default"
    image_regression(f"fap-displacement-song-{variant}",
                     layer_image(layer, session.models, SIZE, "three-quarter"))


# -- bad parameters ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"value": -10.0}, "value"),  # open_jaw is unidirectional
        ({"value": float("nan")}, "value"),
        ({"value": 1e9}, "value"),
        ({"value": "wide"}, "value"),
        ({"fap": 1}, "fap"),  # high-level: needs a frame record
        ({"use_session_frame": True}, "use_session_frame"),  # the session has no frame
        ({"spacing": 0.0}, "spacing"),
        ({"arrow_scale": -1.0}, "arrow_scale"),
        ({"cmap": "no-such-map"}, "cmap"),
        ({"faps": 3}, "faps"),
    ],
)
def test_bad_parameters(plugin, session_a, params, named):
    with pytest.raises(PluginParamError, match=rf"\b{named}\b"):
        run(plugin, session_a, **params)


@pytest.mark.parametrize("fap", [999, "no_such_fap"])
def test_unknown_fap_names_the_parameter(plugin, session_a, fap):
    with pytest.raises(PluginParamError, match=r"\bfap\b"):
        run(plugin, session_a, fap=fap)


@pytest.mark.shared
def test_unsupported_fap_names_the_parameter_and_the_reason(plugin, third_party):
    session = Session.of(load_model(third_party("crystal_ttvs", "song.WRL")))
    kin = session.rig().kinematics
    f = min(kin.unsupported)
    with pytest.raises(PluginParamError, match=rf"parameter fap: FAP {f} .*song"):
        run(plugin, session, fap=f, value=100.0)
