"""The state behind the web page (no browser): uploads, timeline, selection, picking, pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench import mpeg4
from workbench.animation.fap import ExpressionParam, FapStream, VisemeParam, frame_from_values
from workbench.animation.fapfile import write_fap
from workbench.app.workspace import Workspace
from workbench.errors import ParseError, WorkbenchError
from workbench.view.plugin import PluginParamError
from workbench.view.render import read_png


@pytest.fixture(scope="module")
def ws():
    w = Workspace("generic-a", size=(320, 240))
    yield w
    w.close()


def _fap_bytes(tmp_path, frames, name="seq.fap") -> bytes:
    return write_fap(tmp_path / name, FapStream("2.1", "seq", 10.0, len(frames)),
                     frames).read_bytes()


def test_timeline_applies_the_hold_rule_and_clamps(ws, tmp_path):
    frames = [frame_from_values({"open_jaw": 300}, number=0),
              frame_from_values({"raise_b_midlip": 50}, number=1),
              frame_from_values({"open_jaw": 100}, number=2)]
    tl = ws.load_fap("seq.fap", _fap_bytes(tmp_path, frames))
    assert (tl.name, tl.fps, len(tl.frames)) == ("seq.fap", 10.0, 3)
    # frame 1 does not send open_jaw: it keeps frame 0's value
    assert tl.frames[1].values[3] == 300 and tl.frames[1].values[5] == 50
    assert tl.frames[2].values[3] == 100 and tl.frames[2].values[5] == 50
    ws.set_frame(99)
    assert ws.frame_index == 2 and ws.session.frame is tl.frames[2]
    assert ws.step(1, wrap=True) == 0
    assert ws.step(-1) == 0  # clamped at the start


def test_malformed_upload_names_the_file_and_keeps_the_timeline(ws, tmp_path):
    good = ws.load_fap("good.fap", _fap_bytes(tmp_path, [frame_from_values({3: 10})]))
    with pytest.raises(ParseError, match=r"^broken\.fap:2: expected"):
        ws.load_fap("broken.fap", b"2.1 broken 25 2\n0 1 0\nnot numbers\n")
    with pytest.raises(WorkbenchError, match="empty"):
        ws.load_fap("empty.fap", b"")
    assert ws.timeline is good


#: FAPs the held-value test draws from: jaw, lips, head rotation (FAPU / AU).
_HELD_FAPS = (3, 4, 5, 48, 49)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from(_HELD_FAPS), st.integers(-300, 300),
                                max_size=3), min_size=1, max_size=5),
       st.data())
def test_sliders_show_the_held_values_of_the_current_frame(ws, tmp_path_factory, sent, data):
    from workbench.app.panels.faps import fap_controls

    tmp = tmp_path_factory.mktemp("held")
    frames = [frame_from_values(d, number=k) for k, d in enumerate(sent)]
    ws.load_fap("held.fap", _fap_bytes(tmp, frames))
    k = data.draw(st.integers(0, len(sent) - 1))
    ws.set_frame(k)
    # oracle: each FAP's last value sent up to frame k, by hand
    held: dict[int, float] = {}
    for d in sent[:k + 1]:
        held.update({n: float(v) for n, v in d.items()})
    faps, vis, expr = ws.shown_faps()
    assert faps == {n: v for n, v in held.items() if v != 0}
    assert vis is None and expr is None
    values, *_ = fap_controls(faps, vis, expr, (None, 0, 17, 0, 5))
    assert all(values[n] == held.get(n, 0.0) for n in values)
    assert fap_controls(faps, vis, expr, (None, 0, 17, 0, 5))[1:] == (0, 17, 0, 5)
    # the sliders' own values once a slider is moved
    ws.set_faps({3: 40.0})
    assert ws.shown_faps() == ({3: 40.0}, None, None)
    ws.reset_faps()


def test_fap_controls_show_the_first_viseme_and_expression():
    from workbench.app.panels.faps import fap_controls

    out = fap_controls({}, VisemeParam(4, 2, 30), ExpressionParam(3, 50, 1, 9),
                       (None, 0, 63, 0, 63))
    assert out[1:] == (4, 30, 3, 50)
    assert set(out[0]) == {f.number for f in mpeg4.faps() if f.number >= 3}


def test_slider_faps_leave_the_timeline_and_reset_is_neutral(ws):
    ws.set_faps({3: 400.0, 4: 0.0})
    assert not ws.use_timeline
    assert ws.faps == {3: 400.0}
    assert ws.session.frame.values[3] == 400 and not ws.session.frame.mask[4]
    with pytest.raises(WorkbenchError, match="high-level"):
        ws.set_faps({1: 3.0})
    assert ws.faps == {3: 400.0}  # unchanged by the failed call
    ws.reset_faps()
    assert ws.session.frame is None


def test_bad_plugin_parameter_names_it_and_keeps_the_plugin(ws):
    ws.set_plugin(None)
    with pytest.raises(PluginParamError, match="field"):
        ws.set_plugin("sibson-weights", {"field": "nonsense"})
    assert ws.plugin is None
    ws.set_plugin("sibson-weights", {"field": "sum", "cmap": ""})  # "" = default
    assert ws.params == {"field": "sum"}
    ws.set_plugin(None)


@settings(max_examples=25, deadline=None)
@given(st.tuples(*[st.floats(-2.0, 2.0)] * 3))
def test_nearest_feature_point_is_the_brute_force_minimum(ws, q):
    ws.reset_faps()
    model = ws.model
    q = np.array(q) * np.linalg.norm(model.bounds[1] - model.bounds[0])
    got = ws.nearest_feature_point(q)
    dist = {i: float(np.linalg.norm(model.position(i) - q)) for i in model.feature_points}
    assert dist[got] == min(dist.values())


def test_pick_at_a_feature_points_pixel_selects_it(ws):
    import vtk

    ws.reset_faps()
    ws.set_plugin(None)
    ws.draw()
    renderer = ws.plotter.renderer
    coord = vtk.vtkCoordinate()
    coord.SetCoordinateSystemToWorld()
    coord.SetValue(*ws.model.position("9.3"))  # nose tip, facing the front camera
    x, y = coord.GetComputedDoubleDisplayValue(renderer)
    assert ws.pick(x, y) == "9.3"
    assert ws.session.selected_fp == "9.3"
    assert ws.pick(1, 1) is None  # the background corner: nothing under it
    info = ws.fp_info("9.3")
    assert info["group"] == 9 and info["id"] == "9.3"


def test_screenshot_is_the_rendered_picture(ws, tmp_path):
    ws.set_plugin(None)
    ws.draw()
    path = ws.screenshot(tmp_path / "shot.png")
    img = read_png(path)
    assert img.shape == (240, 320, 3)
    assert (img.sum(axis=2) < 700).mean() > 0.05  # the face, not a blank window


# -- one browser per server (workbench.app.gate) --------------------------------


def test_gate_admits_one_browser_at_a_time():
    from workbench.app.gate import SessionGate

    g = SessionGate()
    assert g.admits("a") and g.admits("b")  # nobody connected yet
    assert g.connect("a")
    assert g.admits("a") and not g.admits("b")  # the owner may reload, others may not
    assert not g.connect("b")
    assert g.connect("a")  # a second tab of the same browser
    g.disconnect("b")  # never admitted: no effect
    g.disconnect("a")
    assert not g.admits("b")
    g.disconnect("a")
    assert g.owner is None and g.admits("b") and g.connect("b")


def test_gate_middleware_refuses_a_second_browser_until_the_first_leaves():
    import asyncio

    from aiohttp import CookieJar, WSMsgType, web
    from aiohttp.test_utils import TestClient, TestServer

    from workbench.app.gate import COOKIE, SessionGate, gate_middleware

    gate = SessionGate()

    async def index(request):
        return web.Response(text="<html>the workbench</html>", content_type="text/html")

    async def ws_handler(request):
        ws = web.WebSocketResponse()
        await ws.prepare(request)
        async for msg in ws:
            if msg.type == WSMsgType.TEXT:
                await ws.send_str(msg.data)
        return ws

    async def scenario():
        app = web.Application(middlewares=[gate_middleware(gate)])
        app.router.add_get("/index.html", index)
        app.router.add_get("/ws", ws_handler)
        server = TestServer(app)
        first = TestClient(server, cookie_jar=CookieJar(unsafe=True))
        second = TestClient(server, cookie_jar=CookieJar(unsafe=True))
        await first.start_server()
        try:
            r = await first.get("/index.html")
            assert r.status == 200 and "the workbench" in await r.text()
            assert COOKIE in {c.key for c in first.session.cookie_jar}
            ws = await first.ws_connect("/ws")
            await ws.send_str("ping")
            assert (await ws.receive_str()) == "ping"
            refused = await second.get("/index.html")
            text = await refused.text()
            assert refused.status == 503 and "facewb serve MODEL --port" in text
            assert "the workbench</html>" not in text
            assert (await first.get("/index.html")).status == 200  # the owner reloads
            r = await second.get("/ws", headers={"Upgrade": "websocket",
                                                 "Connection": "Upgrade"})
            assert r.status == 403
            await ws.close()
            for _ in range(200):  # the server side of the close is asynchronous
                if gate.owner is None:
                    break
                await asyncio.sleep(0.01)
            assert gate.owner is None
            r = await second.get("/index.html")
            assert r.status == 200 and "the workbench" in await r.text()
        finally:
            await first.close()
            await second.close()

    asyncio.run(scenario())


def test_fap_reader_warnings_reach_the_page_naming_the_upload(tmp_path):
    """A warning of the .fap reader (Greta's 69-token mask line) is kept with the timeline,
    naming the user's file, not the upload's temporary copy."""
    from workbench.animation.fap import FapStream, frame_from_values
    from workbench.animation.fapfile import write_fap

    path = write_fap(tmp_path / "w.fap", FapStream("2.1", "w", 25.0, 1),
                     [frame_from_values({"open_jaw": 100}, number=0)])
    lines = path.read_text(encoding="utf-8").splitlines()
    lines[1] += " 0"  # one mask token too many, as Greta writes
    w = Workspace("generic-a", size=(64, 48))
    w.build_rig()
    tl = w.load_fap("greta-like.fap", ("\n".join(lines) + "\n").encode())
    assert tl.warnings and all(m.startswith("greta-like.fap:2:") for m in tl.warnings), \
        tl.warnings
    assert not any("facewb-upload-" in m for m in tl.warnings)
    w.close()


def test_a_new_plotter_keeps_the_size_the_page_gave_the_window():
    # the page resizes the render window it shows; a plugin change (a new plotter) must not
    # go back to the start-up size, which the page would stretch (a squashed head)
    w = Workspace("generic-a", size=(320, 240))
    try:
        w.build_rig()
        w.draw()
        w.plotter.window_size = [400, 300]
        w.set_plugin("influence-regions", {"fp": "5.3"})
        assert w.draw() is True
        assert tuple(w.plotter.window_size) == (400, 300)
        w.set_plugin(None)
        assert w.draw() is True
        assert tuple(w.plotter.window_size) == (400, 300)
    finally:
        w.close()


def _textured_actors(pl) -> int:
    return sum(a.GetTexture() is not None for a in pl.renderer.actors.values()
               if hasattr(a, "GetTexture"))


def test_song_shows_its_textures_and_poses_through_the_split_meshes(third_party):
    """Issue 18: textures in the web view (on by default for a textured model). A textured
    part's mesh is split at its seams: a pose moves each point to its vertex's position."""
    from workbench.view.render import snapshot
    from workbench.view.textures import VERTEX_INDEX

    song = third_party("crystal_ttvs", "song.WRL")
    w = Workspace(str(song), size=(200, 200))
    try:
        assert w.has_textures and w.textures_shown
        w.build_rig()
        w.draw()
        split = {n: m for n, m in w._meshes.items() if VERTEX_INDEX in m.field_data}
        textured_parts = {n for n, p in w.model.parts.items() if p.textured}
        assert set(split) == textured_parts and _textured_actors(w.plotter) >= len(split)
        textured = snapshot(w.plotter)
        w.set_faps({3: 800.0})  # open_jaw: the quick path moves the meshes in place
        assert w.draw() is False
        posed = w._pose()
        moved = False
        for name, mesh in split.items():
            vid = np.asarray(mesh.field_data[VERTEX_INDEX])
            np.testing.assert_array_equal(mesh.points, posed[name][vid])
            moved |= not np.allclose(posed[name], w.model.parts[name].vertices)
        assert moved  # the jaw moved a textured part
        w.reset_faps()
        w.set_textures(False)  # the parts' colours: a new plotter, no split meshes
        assert w.draw() is True
        assert _textured_actors(w.plotter) == 0
        assert not any(VERTEX_INDEX in m.field_data for m in w._meshes.values())
        plain = snapshot(w.plotter)
        assert np.abs(plain.astype(int) - textured.astype(int)).max(axis=2).mean() > 5
    finally:
        w.close()


def test_an_imported_models_textures_outlive_the_upload(third_party, tmp_path):
    """The texture images of an upload stay readable after the import (they are drawn later,
    from the import's own folder, which the workspace removes when it closes)."""
    song = third_party("crystal_ttvs", "song.WRL")
    files = {p.name: p.read_bytes() for p in [song, *song.parent.glob("*.tga")]}
    w = Workspace("generic-a", size=(160, 160))
    try:
        assert not w.has_textures
        w.import_model(files, ("song.fdp", song.with_name("song.fdp").read_bytes()))
        paths = {p.texture for p in w.model.parts.values() if p.textured}
        assert paths and all(Path(t).is_file() for t in paths)
        w.draw()
        assert _textured_actors(w.plotter) >= 1
    finally:
        w.close()
    assert not any(Path(t).exists() for t in paths)


def test_the_selection_mark_moves_in_place_with_the_pose():
    """A slider step moves the mark of the selected point in place (the same actors), and
    the picture is the one a new plotter with a new mark draws."""
    from workbench.view.render import snapshot

    w = Workspace("generic-a", size=(240, 240))
    try:
        w.build_rig()
        w.select("2.1")  # the chin: open_jaw moves it
        w.draw()
        marks = list(w._label_actors)
        w.set_faps({3: 1000.0})
        assert w.draw() is False
        assert w._label_actors == marks
        moved = snapshot(w.plotter)
        w._meshes = None  # a new plotter (same camera), its mark made anew
        assert w.draw() is True
        fresh = snapshot(w.plotter)
        assert (np.abs(moved.astype(int) - fresh.astype(int)).max(axis=2) > 24).mean() < 1e-3
        w.select("3.5")  # another point: a new mark
        w.draw()
        assert w._label_fp == "3.5"
    finally:
        w.close()


def test_plugins_draw_plain_parts_textured_with_the_switch(third_party):
    """A plugin layer of a textured model draws its plain parts (the eyes...) with their
    images while the switch is on (Session.textures), in colours when it is off."""
    song = third_party("crystal_ttvs", "song.WRL")
    w = Workspace(str(song), size=(160, 160))
    try:
        w.build_rig()
        w.set_plugin("influence-regions", {"fp": "2.2"})
        w.draw()
        assert w.session.textures and _textured_actors(w.plotter) >= 1
        w.set_textures(False)
        assert w.draw() is True
        assert not w.session.textures and _textured_actors(w.plotter) == 0
    finally:
        w.close()
