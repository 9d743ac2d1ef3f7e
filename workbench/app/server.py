"""The web workbench: a trame page over one :class:`~workbench.app.workspace.Workspace`.

The picture is rendered on the server (VTK offscreen, EGL) and streamed to the
browser as images by trame-vtk's remote view; the page (trame-vuetify) holds
the model picker, the plugin panel, the FAP sliders, the ``.fap`` timeline,
the screenshot button and the selected feature point.

One trame server process has one state, so one browser at a time drives it:
a second browser gets a page saying the workbench is in use and how to start
another server (:mod:`workbench.app.gate`; see ``docs/web.md``). Rigs are
built in a worker thread while the page stays responsive.
"""

from __future__ import annotations

import asyncio
import os
import re
import tempfile
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

from workbench import mpeg4  # noqa: E402
from workbench.animation.fap import FIRST_LOW_LEVEL, ExpressionParam, VisemeParam  # noqa: E402
from workbench.app.gate import SessionGate, gate_middleware  # noqa: E402
from workbench.app.photo_panel import build_photo_panel  # noqa: E402
from workbench.app.workspace import RigNotReady, Workspace  # noqa: E402
from workbench.errors import WorkbenchError  # noqa: E402
from workbench.view.plugin import Param, available  # noqa: E402

#: Colour maps offered for ``cmap`` parameters (the plugin's default is added).
CMAPS = ("viridis", "magma_r", "Reds", "coolwarm", "RdBu_r", "plasma", "cividis", "turbo")

_server_count = 0


def param_key(plugin: str, param: str) -> str:
    """State variable of a plugin parameter widget (``p_sibson_weights__fp``)."""
    return "p_" + re.sub(r"\W", "_", plugin) + "__" + param


def fap_key(number: int) -> str:
    """State variable of a FAP slider."""
    return f"fap_{number}"


def _fap_label(f) -> str:
    unit = "AU" if f.is_rotation else f.units
    return f"{f.number} {f.name} ({unit})"


def fap_controls(
    faps: Mapping[int, float],
    viseme: VisemeParam | None,
    expression: ExpressionParam | None,
    now: tuple,
) -> tuple[dict[int, float], int, int, int, int]:
    """What the page's FAP controls show for a frame's values.

    Parameters
    ----------
    faps
        Low-level FAP values by number (FAPU, AU for rotations), zeros dropped.
    viseme, expression
        The FAP 1 / FAP 2 records or ``None``.
    now
        The controls' current ``(values, viseme, blend, expression, intensity)``:
        the blend (intensity) is kept when no viseme (expression) is shown, since
        it then means nothing.

    Returns
    -------
    (values, viseme, blend, expression, intensity)
        Every low-level slider's value (0 when not set), FAP 1's first viseme
        and its blend, FAP 2's first expression and its intensity (the page
        shows only those).
    """
    values = {f.number: float(faps.get(f.number, 0.0))
              for f in mpeg4.faps() if f.number >= FIRST_LOW_LEVEL}
    vis = viseme.select1 if viseme is not None else 0
    blend = viseme.blend if vis else int(now[2] or 0)
    expr = expression.select1 if expression is not None else 0
    intensity = expression.intensity1 if expr else int(now[4] or 0)
    return values, int(vis), int(blend), int(expr), int(intensity)


def _build_param_widget(v3, plugin_name: str, p: Param) -> None:
    """One widget generated from a typed plugin parameter."""
    key = param_key(plugin_name, p.name)
    common = dict(label=p.name, hint=p.description, persistent_hint=True, density="compact",
                  classes="mb-2", id=key)
    if p.kind == "fp":
        v3.VSelect(v_model=(key, p.default), items=("fp_items", []), clearable=True,
                   placeholder="selected feature point", **common)
    elif p.kind == "choice":
        v3.VSelect(v_model=(key, p.default), items=(list(p.choices),), **common)
    elif p.kind == "cmap":
        cmaps = list(dict.fromkeys([p.default, *CMAPS]))
        v3.VSelect(v_model=(key, p.default), items=(cmaps,), **common)
    elif p.kind == "fap":
        items = [{"title": _fap_label(f), "value": f.number}
                 for f in mpeg4.faps() if f.number >= FIRST_LOW_LEVEL]
        v3.VSelect(v_model=(key, p.default), items=(items,), **common)
    elif p.kind == "bool":
        v3.VSwitch(v_model=(key, bool(p.default)), color="primary", **common)
    elif p.kind in ("int", "float"):
        bounded = p.minimum is not None and p.maximum is not None
        if bounded and p.kind == "int" and p.maximum - p.minimum <= 100:
            v3.VSlider(v_model=(key, p.default), min=p.minimum, max=p.maximum, step=1,
                       thumb_label=True, **common)
        else:
            extra = {}
            if p.minimum is not None:
                extra["min"] = p.minimum
            if p.maximum is not None:
                extra["max"] = p.maximum
            v3.VTextField(v_model=(key, p.default), type="number",
                          step=1 if p.kind == "int" else "any",
                          placeholder="default" if p.default is None else None,
                          **common, **extra)
    else:  # str, file
        v3.VTextField(v_model=(key, p.default), **common)


def _coerce(p: Param, value: Any) -> Any:
    """Widget value -> parameter value (number fields send text; empty means default)."""
    if value is None or value == "":
        return None
    if p.kind in ("int", "float") and isinstance(value, str):
        return p.parse(value)
    return value


def make_app(model_spec: str | None = None, port: int = 0, host: str = "127.0.0.1"):
    """Build the web workbench (not started).

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name (default: the default dataset).
    port, host
        Where :meth:`start` listens (``0``: a free port chosen by the OS).

    Returns
    -------
    trame_server.Server
        Call ``server.start()`` (or use :func:`serve`).
    """
    from trame.app import get_server
    from trame.ui.vuetify3 import SinglePageWithDrawerLayout
    from trame.widgets import html
    from trame.widgets import vtk as vtkw
    from trame.widgets import vuetify3 as v3

    global _server_count
    _server_count += 1
    server = get_server(f"facewb-{_server_count}", client_type="vue3")
    server.cli.set_defaults(port=port, host=host)
    state, ctrl = server.state, server.controller

    ws = Workspace(model_spec)
    ws.build_rig()
    ws.draw()
    shots = Path(tempfile.mkdtemp(prefix="facewb-shots-"))
    downloads = Path(tempfile.mkdtemp(prefix="facewb-downloads-"))
    server.enable_module({"serve": {"shots": str(shots), "downloads": str(downloads)}})
    gate = SessionGate()
    # before the web app starts: a second browser gets a refusal page (workbench.app.gate)
    ctrl.on_server_bind.add(lambda web: web.app.middlewares.append(gate_middleware(gate)))
    # one rig build at a time; a later request wins (Workspace.rig_job skips stale ones)
    rig_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="facewb-rig")

    entries = available()
    plugins = {e.name: p for e, p, _ in entries if p is not None}
    low_faps = [f for f in mpeg4.faps() if f.number >= FIRST_LOW_LEVEL]

    # -- state ---------------------------------------------------------------
    state.trame__title = "MPEG-4 face workbench"
    state.model = ws.model_spec
    state.model_items = ws.model_choices()
    state.second_model = None
    state.plugin = None
    state.plugin_items = [{"title": "posed model (no plugin)", "value": None}] + [
        {"title": f"{p.title} ({e.name})" if p else f"{e.name} (failed to load)",
         "value": e.name, "props": {"disabled": p is None, "subtitle": err or p.description}}
        for e, p, err in entries
    ]
    state.error = ""
    state.render_count = 0
    state.fp_items = sorted(ws.model.feature_points)
    state.selected_fp = ws.session.selected_fp
    state.fp_info = ws.fp_info(ws.session.selected_fp) if ws.session.selected_fp else None
    state.viseme = 0
    state.viseme_blend = 63
    state.expression = 0
    state.expression_intensity = 63
    for f in low_faps:
        state[fap_key(f.number)] = 0
    state.timeline_name = ""
    state.timeline_n = 0
    state.frame_index = 0
    state.frame_number = None
    state.playing = False
    state.fap_upload = None
    state.shot_url = ""
    state.shot_name = ""
    state.layer_notes = []
    state.mesh_upload = None
    state.points_upload = None
    state.cleanup = None
    state.rig_status = ""
    state.fp_edit = False
    state.edit_fp = ws.session.selected_fp
    state.edit_fp_items = [
        {"title": f"{p.id} {p.description}", "value": p.id} for p in mpeg4.feature_points()]
    state.constraint_title = ""
    state.constraint_lines = []
    state.undo_label = ""
    state.points_path = str(ws.default_points_path())
    state.points_url = ""
    state.points_name = ""
    state.points_saved = ""
    pending = {"faps": False}

    def fail(exc: Exception) -> None:
        state.error = str(exc) if isinstance(exc, WorkbenchError) else (
            f"internal error: {type(exc).__name__}: {exc}")

    def push() -> None:
        """Redraw and send the picture."""
        try:
            new = ws.draw()
        except Exception as exc:  # a plugin failing must not stop the page
            fail(exc)
            ws.plugin = None
            state.plugin = None
            new = ws.draw()
        if new:
            view.replace_view(ws.plotter.render_window)
        view.update()
        state.layer_notes = list(ws.layer.notes) if ws.layer is not None else []
        state.render_count += 1  # makes screenshot names unique

    def plugin_params(name: str) -> dict[str, Any]:
        out = {}
        for p in plugins[name].parameters:
            out[p.name] = _coerce(p, state[param_key(name, p.name)])
        return out

    # -- handlers ------------------------------------------------------------
    @state.change("model")
    def on_model(model, **_):
        if model == ws.model_spec or not model:
            return
        try:
            ws.load_model(model)
        except Exception as exc:
            fail(exc)
            state.model = ws.model_spec
            return
        state.error = ""
        state.points_path = str(ws.default_points_path())
        _model_changed()

    def _model_changed():
        """The primary model is new or edited: lists, cards, then the rig in the background."""
        _describe_model()
        _show_selection()
        _start_rig()
        push()  # at rest until the rig is there; the FAPs (kept) apply then

    def _describe_model():
        state.model = ws.model_spec
        state.model_items = ws.model_choices()
        state.fp_items = list(ws.model.feature_points)
        c = ws.cleanup
        state.cleanup = None if c is None else {**c.summary.as_dict(),
                                                "warnings": list(c.warnings)}
        report = ws.constraint_report()
        if not ws.model.feature_points:
            state.constraint_title = "no feature points: place them with Edit"
        elif report:
            state.constraint_title = (f"{len(report)} constraint clause"
                                      f"{'s' if len(report) != 1 else ''} violated "
                                      f"(tolerance {report.tol * report.scale:.3g} "
                                      f"{ws.model.units})")
        else:
            state.constraint_title = "location constraints: none violated"
        state.constraint_lines = ws.constraint_messages()
        state.undo_label = ws.undo_label or ""
        state.points_url = ""

    def _start_rig():
        job = ws.rig_job()
        if job is None:
            if not ws.rig_building:  # e.g. undo brought a built rig back
                state.rig_status = ""
            return
        target = ws.session
        state.rig_status = f"building the rig of {ws.model_spec}\u2026"

        async def run():
            loop = asyncio.get_running_loop()
            try:
                built, error = await loop.run_in_executor(rig_pool, job), None
            except Exception as exc:  # reported in the page: the model stays at rest
                built, error = target, exc
            with state:
                if not ws.rig_done(built, error):
                    if not ws.rig_building:
                        state.rig_status = ""
                    return  # a later model's build reports
                state.rig_status = ""
                if error is not None:
                    state.error = (f"{ws.model_spec}: no rig, so no FAPs or plugins that need "
                                   f"one: {ws.rig_error}")
                if pending["faps"] and error is None:
                    _apply_faps()
                else:
                    push()

        asyncio.ensure_future(run())

    @state.change("second_model")
    def on_second(second_model, **_):
        try:
            ws.set_second_model(second_model)
        except Exception as exc:
            fail(exc)
            state.second_model = ws.second_spec
            return
        push()

    def on_plugin_change(**_):
        name = state.plugin
        try:
            ws.set_plugin(name, plugin_params(name) if name else None)
        except Exception as exc:
            fail(exc)
            return
        state.error = ""
        push()

    state.change("plugin", *[param_key(n, p.name) for n, pl in plugins.items()
                             for p in pl.parameters])(on_plugin_change)

    def _apply_faps(**_) -> bool:
        """Apply the sliders (queued while the rig builds); whether the picture was sent."""
        values = {f.number: float(state[fap_key(f.number)] or 0) for f in low_faps}
        try:
            vis = (VisemeParam(int(state.viseme), 0, int(state.viseme_blend))
                   if state.viseme else None)
            expr = (ExpressionParam(int(state.expression), int(state.expression_intensity))
                    if state.expression else None)
            ws.set_faps(values, vis, expr)
        except RigNotReady:
            pending["faps"] = True  # applied when the rig is ready (the latest values)
            state.rig_status = f"building the rig of {ws.model_spec}\u2026 (FAPs wait for it)"
            return False
        except Exception as exc:
            fail(exc)
            return False
        pending["faps"] = False
        state.playing = False
        push()
        return True

    def _controls_show_current_frame() -> bool:
        """Whether the FAP controls show the frame on screen (e.g. the timeline's, which
        _show_frame put there): then a change of them is no edit."""
        values = {f.number: float(state[fap_key(f.number)] or 0) for f in low_faps}
        shown = (values, int(state.viseme or 0), int(state.viseme_blend or 0),
                 int(state.expression or 0), int(state.expression_intensity or 0))
        return fap_controls(*ws.shown_faps(), shown) == shown

    def on_fap_controls(**_):
        # the timeline moving the sliders must not switch the page back to the sliders
        if _controls_show_current_frame() and not pending["faps"]:
            return
        _apply_faps()

    state.change("viseme", "viseme_blend", "expression", "expression_intensity",
                 *[fap_key(f.number) for f in low_faps])(on_fap_controls)

    def reset_faps():
        with state:
            for f in low_faps:
                state[fap_key(f.number)] = 0
            state.viseme = 0
            state.expression = 0
        _apply_faps()

    @state.change("fap_upload")
    def on_upload(fap_upload, **_):
        if not fap_upload:
            return
        files = fap_upload if isinstance(fap_upload, list) else [fap_upload]
        f = files[0]
        content = f.get("content")
        if isinstance(content, list):
            content = b"".join(content)
        try:
            tl = ws.load_fap(f.get("name", "upload.fap"), content or b"")
        except Exception as exc:
            fail(exc)
            return
        state.error = ""
        state.timeline_name = f"{tl.name}: {len(tl.frames)} frames at {tl.fps:g} fps"
        state.timeline_n = len(tl.frames)
        _show_frame()

    def _show_frame():
        state.frame_index = ws.frame_index
        state.frame_number = ws.timeline.frames[ws.frame_index].number
        push()
        # the sliders show the frame's held values (on_fap_controls sees no edit in that)
        now = (None, state.viseme, state.viseme_blend, state.expression,
               state.expression_intensity)
        values, vis, blend, expr, intensity = fap_controls(*ws.shown_faps(), now)
        for n, v in values.items():
            if float(state[fap_key(n)] or 0) != v:
                state[fap_key(n)] = v
        state.viseme, state.viseme_blend = vis, blend
        state.expression, state.expression_intensity = expr, intensity

    @state.change("frame_index")
    def on_scrub(frame_index, **_):
        if ws.timeline is None or (ws.use_timeline and int(frame_index) == ws.frame_index):
            return
        try:
            ws.set_frame(int(frame_index))
        except WorkbenchError as exc:
            fail(exc)
            return
        _show_frame()

    def step(delta: int):
        try:
            ws.step(delta)
        except Exception as exc:  # RigNotReady too: the page says so
            fail(exc)
            return
        _show_frame()

    async def _play():
        tl = ws.timeline
        period = 1.0 / tl.fps
        while state.playing and ws.timeline is tl:
            t0 = time.monotonic()
            with state:
                try:
                    ws.step(1, wrap=True)
                except RigNotReady:
                    pass  # the playback waits for the rig
                except WorkbenchError as exc:
                    fail(exc)
                    state.playing = False
                    break
                else:
                    _show_frame()
            await asyncio.sleep(max(0.0, period - (time.monotonic() - t0)))

    def toggle_play():
        if ws.timeline is None:
            fail(WorkbenchError("no .fap file loaded: upload one first"))
            return
        state.playing = not state.playing
        if state.playing:
            asyncio.ensure_future(_play())

    def take_screenshot():
        name = f"facewb-{time.strftime('%Y%m%d-%H%M%S')}-{state.render_count}.png"
        try:
            ws.screenshot(shots / name)
        except Exception as exc:
            fail(exc)
            return
        state.shot_name = name
        state.shot_url = f"/shots/{name}"

    def _show_selection():
        fp = ws.session.selected_fp
        state.selected_fp = fp
        state.fp_info = ws.fp_info(fp) if fp else None
        if fp:
            state.edit_fp = fp
        for n, pl in plugins.items():
            for p in pl.parameters:
                if p.kind == "fp":
                    state[param_key(n, p.name)] = fp

    last_camera = {"pos": None}

    def on_click(event):
        # A drag that turned the camera also ends in a click: ignore it.
        cam = tuple(ws.plotter.camera.position)
        moved = last_camera["pos"] is not None and cam != last_camera["pos"]
        last_camera["pos"] = cam
        if moved or not event:
            return
        pos = event.get("position", {})
        size = event.get("size") or ws.plotter.window_size
        w, h = ws.plotter.window_size
        x = float(pos.get("x", 0)) * w / max(1, size[0])
        y = float(pos.get("y", 0)) * h / max(1, size[1])
        if state.fp_edit:
            with state:
                _edit_at(x, y)
            return
        try:
            fp = ws.pick(x, y)
        except Exception as exc:
            fail(exc)
            return
        if fp is None:
            return
        with state:
            _show_selection()
        push()

    def _edit_at(x: float, y: float):
        fp = state.edit_fp or ws.session.selected_fp
        if not fp:
            fail(WorkbenchError("choose the feature point to place first"))
            return
        try:
            moved = ws.move_point_to_pixel(fp, x, y)
        except Exception as exc:
            fail(exc)
            return
        if moved is None:
            return
        state.error = ""
        _model_changed()

    def _uploads(value) -> list[dict]:
        if not value:
            return []
        return value if isinstance(value, list) else [value]

    def _content(f: dict) -> bytes:
        content = f.get("content")
        if isinstance(content, list):
            content = b"".join(content)
        return content or b""

    def import_model():
        meshes = _uploads(state.mesh_upload)
        points = _uploads(state.points_upload)
        if not meshes:
            fail(WorkbenchError("choose a mesh file to import first"))
            return
        try:
            ws.import_model({f.get("name", ""): _content(f) for f in meshes},
                            (points[0].get("name", ""), _content(points[0])) if points else None)
        except Exception as exc:  # the previous model stays
            fail(exc)
            return
        state.error = ""
        state.points_path = str(ws.default_points_path())
        _model_changed()

    def clean_model():
        try:
            ws.clean()
        except Exception as exc:
            fail(exc)
            return
        state.error = ""
        _model_changed()

    def undo_edit():
        try:
            ws.undo()
        except Exception as exc:
            fail(exc)
            return
        state.error = ""
        _model_changed()

    def save_points():
        try:
            path = ws.save_points(state.points_path or None)
            copy = downloads / path.name
            ws.save_points(copy)  # the download: the same bytes
        except Exception as exc:
            fail(exc)
            return
        state.error = ""
        state.points_path = str(path)
        state.points_saved = f"saved {path}"
        state.points_name = path.name
        state.points_url = f"/downloads/{path.name}?v={state.render_count}"
        state.render_count += 1

    @state.change("fp_edit")
    def on_edit_toggle(fp_edit, **_):
        if fp_edit and ws.session.selected_fp:
            state.edit_fp = ws.session.selected_fp

    @state.change("edit_fp")
    def on_edit_fp(edit_fp, **_):
        if edit_fp and edit_fp in ws.model.feature_points \
                and edit_fp != ws.session.selected_fp:
            select_fp(edit_fp)

    def select_fp(fp_id):
        try:
            ws.select(fp_id)
        except Exception as exc:
            fail(exc)
            return
        with state:
            _show_selection()
        push()

    ctrl.reset_faps = reset_faps
    ctrl.step = step
    ctrl.toggle_play = toggle_play
    ctrl.screenshot = take_screenshot
    ctrl.select_fp = select_fp
    ctrl.import_model = import_model
    ctrl.clean_model = clean_model
    ctrl.undo_edit = undo_edit
    ctrl.save_points = save_points

    # -- layout --------------------------------------------------------------
    with SinglePageWithDrawerLayout(server, full_height=True) as layout:
        layout.title.set_text("MPEG-4 face workbench")
        with layout.toolbar:
            v3.VSpacer()
            v3.VBtn("Screenshot", prepend_icon="mdi-camera", click=ctrl.screenshot,
                    id="screenshot-btn", variant="tonal", classes="mr-2")
            html.A("download {{ shot_name }}", v_if="shot_url", href=("shot_url",),
                   download=("shot_name",), id="shot-link", classes="mr-4")
        with layout.drawer as drawer:
            drawer.width = 380
            with html.Div(classes="pa-3"):
                v3.VSelect(label="Model", v_model=("model",), items=("model_items",),
                           density="compact", id="model-select")
                v3.VSelect(label="Second model (comparison plugins)",
                           v_model=("second_model",), items=("model_items",), clearable=True,
                           density="compact", id="second-model-select")
                _build_import(v3, html, ctrl)
                server.photo_calibration = build_photo_panel(server, ws)
                v3.VSelect(label="Plugin", v_model=("plugin",), items=("plugin_items",),
                           density="compact", id="plugin-select")
                for name, plugin in plugins.items():
                    with html.Div(v_if=f"plugin === {name!r}", classes="mb-2",
                                  id=f"params-{name}"):
                        html.Div(plugin.description, classes="text-caption mb-2")
                        for p in plugin.parameters:
                            _build_param_widget(v3, name, p)
                _build_fap_panels(v3, html, ctrl)
                _build_timeline(v3, html, ctrl)
        with layout.content:
            with html.Div(style="position: relative; height: 100%; width: 100%;"):
                v3.VAlert(v_if="error", text=("error",), type="error", closable=True,
                          density="compact", id="error-message", classes="wb-overlay",
                          style="position: absolute; top: 8px; left: 8px; right: 8px; "
                                "z-index: 10;",
                          click_close="error = ''")
                with html.Div(v_if="rig_status", id="rig-status",
                              classes="wb-overlay d-flex align-center pa-2 bg-surface rounded",
                              style="position: absolute; bottom: 8px; right: 8px; z-index: 6; "
                                    "opacity: 0.92;"):
                    v3.VProgressCircular(indeterminate=True, size=18, width=2,
                                         color="primary", classes="mr-2")
                    html.Span("{{ rig_status }}", classes="text-body-2")
                with v3.VCard(id="fp-card", density="compact",
                              classes="wb-overlay",
                              style="position: absolute; bottom: 8px; left: 8px; z-index: 5; "
                                    "max-width: 360px; max-height: 75%; overflow-y: auto; "
                                    "opacity: 0.92;"):
                    v3.VCardTitle("Feature point {{ fp_info.id }}", v_if="fp_info",
                                  id="fp-title")
                    v3.VCardTitle("No feature point", v_else=True, id="fp-title-none")
                    v3.VCardText(
                        "group {{ fp_info.group }}: {{ fp_info.description }}"
                        "<br>moved by FAPs: {{ fp_info.faps }}", v_if="fp_info")
                    v3.VCardText(
                        "{{ layer_notes.join(' ') }}", v_if="layer_notes.length",
                        classes="text-caption")
                    _build_fp_editor(v3, html, ctrl)
                view = vtkw.VtkRemoteView(
                    ws.plotter.render_window,
                    ref="view",
                    interactive_ratio=1,
                    still_quality=95,
                    picking_modes=("['click']",),
                    click=(on_click, "[$event]"),
                    id="view",
                    style="width: 100%; height: 100%;",
                )
    ctrl.view_update = view.update
    _describe_model()
    server.workspace = ws  # for tests and scripts
    server.gate = gate
    return server


def _build_import(v3, html, ctrl) -> None:
    """Model import (mesh + optional feature points) and the clean-up card."""
    html.Div("Import a model", classes="text-subtitle-1 mt-2")
    v3.VFileInput(label="Mesh (.wrl .obj .ply .stl .wfm) and files it uses",
                  v_model=("mesh_upload",), multiple=True, density="compact", show_size=True,
                  accept=".wrl,.vrml,.obj,.ply,.stl,.wfm,.vtx,.json,.fdp,.txt",
                  id="mesh-upload", hide_details=True, classes="mb-1")
    v3.VFileInput(label="Feature points (.fp.json, .fdp), optional",
                  v_model=("points_upload",), density="compact", accept=".json,.fdp,.txt",
                  id="points-upload", hide_details=True, classes="mb-1")
    v3.VBtn("Import", click=ctrl.import_model, disabled=("!mesh_upload",), size="small",
            variant="tonal", prepend_icon="mdi-upload", id="import-btn", classes="mb-2")
    with v3.VCard(v_if="cleanup", id="cleanup-card", variant="outlined", density="compact",
                  classes="mb-2"):
        html.Div("{{ cleanup.title }}", classes="text-subtitle-2 pa-2 pb-0",
                 id="cleanup-title")
        with v3.VCardText(classes="pa-2"):
            with html.Table(v_if="cleanup.rows.length", classes="text-caption",
                            id="cleanup-rows"):
                with html.Tr(v_for="row in cleanup.rows", key="row.label"):
                    html.Td("{{ row.label }}")
                    html.Td("{{ row.count }}", classes="text-right pl-4")
            html.Div("{{ note }}", v_for="note in cleanup.notes", key="note",
                     classes="text-caption")
            html.Div("{{ w }}", v_for="w in cleanup.warnings", key="w",
                     classes="text-caption text-warning")
        with v3.VCardActions():
            v3.VBtn("Clean", click=ctrl.clean_model, disabled=("!cleanup.changed",),
                    color="primary", variant="tonal", size="small", id="clean-btn")


def _build_fp_editor(v3, html, ctrl) -> None:
    """The feature-point card's editor: Edit toggle, point to place, undo, constraints, save."""
    with v3.VCardText(classes="pt-0"):
        v3.VSwitch(v_model=("fp_edit",), label="Edit: a click moves the point",
                   color="primary", density="compact", hide_details=True, id="fp-edit")
        with html.Div(v_if="fp_edit", id="fp-editor"):
            v3.VAutocomplete(label="point to place", v_model=("edit_fp",),
                             items=("edit_fp_items",), density="compact", hide_details=True,
                             id="edit-fp-select", classes="mb-1")
            v3.VBtn("Undo {{ undo_label }}", click=ctrl.undo_edit, disabled=("!undo_label",),
                    size="small", variant="tonal", prepend_icon="mdi-undo", id="undo-btn",
                    classes="mb-1")
            html.Div("{{ constraint_title }}", classes="text-caption font-weight-bold",
                     id="constraint-title")
            html.Div("{{ line }}", v_for="line in constraint_lines", key="line",
                     classes="text-caption constraint-line")
            v3.VTextField(label="save points to (.fp.json on the server)",
                          v_model=("points_path",), density="compact", hide_details=True,
                          id="points-path", classes="mt-2 mb-1")
            with html.Div(classes="d-flex align-center"):
                v3.VBtn("Save points", click=ctrl.save_points, size="small", variant="tonal",
                        prepend_icon="mdi-content-save", id="save-points-btn")
                html.A("download {{ points_name }}", v_if="points_url", href=("points_url",),
                       download=("points_name",), id="points-link", classes="ml-2")
            html.Div("{{ points_saved }}", v_if="points_url", classes="text-caption",
                     id="points-saved")


def _build_fap_panels(v3, html, ctrl) -> None:
    """FAP sliders, one expansion panel per FAP group (FAP 1 / 2 as pickers)."""
    with html.Div(classes="d-flex align-center mt-2"):
        html.Div("FAPs", classes="text-subtitle-1")
        v3.VSpacer()
        v3.VBtn("Reset", click=ctrl.reset_faps, size="small", variant="tonal",
                id="reset-faps")
    with v3.VExpansionPanels(multiple=True, variant="accordion", id="fap-panels"):
        for g in mpeg4.fap_groups():
            with v3.VExpansionPanel(id=f"fap-group-{g.number}"):
                v3.VExpansionPanelTitle(f"{g.number}. {g.name}")
                with v3.VExpansionPanelText():
                    if g.number == 1:
                        visemes = [{"title": f"{v.number} {v.name}", "value": v.number}
                                   for v in mpeg4.visemes()]
                        exprs = [{"title": f"{e.number} {e.name}", "value": e.number}
                                 for e in mpeg4.expressions()]
                        v3.VSelect(label="FAP 1 viseme", v_model=("viseme",),
                                   items=(visemes,), density="compact", id="viseme-select")
                        v3.VSlider(label="blend", v_model=("viseme_blend",), min=0, max=63,
                                   step=1, thumb_label=True, density="compact",
                                   hide_details=True)
                        v3.VSelect(label="FAP 2 expression", v_model=("expression",),
                                   items=(exprs,), density="compact", id="expression-select")
                        v3.VSlider(label="intensity", v_model=("expression_intensity",),
                                   min=0, max=63, step=1, thumb_label=True, density="compact",
                                   hide_details=True)
                        continue
                    for n in g.faps:
                        f = mpeg4.fap(n)
                        lo, hi = f.iframe_range
                        html.Div(_fap_label(f), classes="text-caption", title=f.description)
                        v3.VSlider(v_model=(fap_key(n),), min=lo, max=hi, step=1,
                                   thumb_label=True, density="compact", hide_details=True,
                                   id=f"fap-slider-{n}")


def _build_timeline(v3, html, ctrl) -> None:
    """The ``.fap`` timeline: upload, play / pause, step, scrub."""
    html.Div(".fap timeline", classes="text-subtitle-1 mt-4")
    v3.VFileInput(label="Load a .fap file", v_model=("fap_upload",), accept=".fap",
                  density="compact", show_size=True, id="fap-upload")
    html.Div("{{ timeline_name }}", v_if="timeline_n", classes="text-caption",
             id="timeline-name")
    with html.Div(classes="d-flex align-center", v_if="timeline_n"):
        v3.VBtn(icon="mdi-step-backward", click=(ctrl.step, "[-1]"), size="small",
                variant="text", id="step-back")
        v3.VBtn(icon=("playing ? 'mdi-pause' : 'mdi-play'",), click=ctrl.toggle_play,
                size="small", variant="text", id="play-btn")
        v3.VBtn(icon="mdi-step-forward", click=(ctrl.step, "[1]"), size="small",
                variant="text", id="step-forward")
        html.Div("frame {{ frame_index + 1 }} / {{ timeline_n }} (number {{ frame_number }})",
                 classes="text-caption ml-2", id="frame-label")
    v3.VSlider(v_if="timeline_n", v_model=("frame_index",), min=0, max=("timeline_n - 1",),
               step=1, density="compact", hide_details=True, id="frame-slider")


def serve(model_spec: str | None = None, port: int = 8080, host: str = "127.0.0.1") -> None:
    """Start the web workbench and block until it is stopped (Ctrl-C).

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name.
    port, host
        Where to listen; open ``http://host:port/`` in a browser.
    """
    server = make_app(model_spec, port, host)
    server.start(port=port, host=host, open_browser=False, show_connection_info=True)
