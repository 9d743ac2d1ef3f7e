"""The *Calibrate from photos* panel of the web page (trame / vuetify3 widgets).

A thin adapter over :class:`workbench.app.photocal.PhotoCalibration`: the
panel is a dialog opened from the drawer. Each photo is an ``<img>`` with an
SVG overlay of the same pixel size (``viewBox`` = the image's width and
height), so a mouse position converts to image pixels by the ratio of the
drawn size to the image size. The overlay draws the model's outline and
projected feature points (the misfit), the calibrated model's outline after a
calibration, and one marker per 2D point. A marker is dragged with the mouse:
the browser moves it locally while the button is down and sends the final
position on release (one server round trip per drag); a click on a marker
selects it and shows its id and pixel coordinates (and a *delete* button). A
point the photo lacks is added by choosing its id in *add a point* (the
model's feature points the photo does not have) and clicking on the photo.

*Calibrate* runs :func:`workbench.app.photocal.run_calibration` in a worker
thread (the page stays live and shows its progress), then renders the model
before and after on the server (VTK stays on the event-loop thread). *Save*
writes the files into the directory typed above it (by default one the server
serves; a directory that does not exist or is not writable is refused before
anything is written), listed as download links; *Use* offers the calibrated
model in the page's model list (:meth:`Workspace.add_model`) and chooses it
there, so the page's own model handler makes it the primary model.
"""

from __future__ import annotations

import asyncio
import itertools
import tempfile
from pathlib import Path
from typing import Any

from workbench.app.photocal import (
    VIEWS,
    CalibrationResult,
    PhotoCalibration,
    check_output_dir,
    run_calibration,
)
from workbench.errors import WorkbenchError
from workbench.view.render import render_model

#: Pixel size of each before / after render.
RENDER_SIZE = (320, 320)
#: Where the panel's files are served (``/photocal/...``).
SERVE_KEY = "photocal"

_VIEW_TITLES = {"front": "Front photo", "side": "Side photo (the face's left side)"}


def _upload(value: Any) -> tuple[str, bytes] | None:
    """(name, bytes) of a VFileInput value (a file dict or a list of them)."""
    if not value:
        return None
    f = value[0] if isinstance(value, list) else value
    content = f.get("content")
    if isinstance(content, list):
        content = b"".join(content)
    return f.get("name", "upload"), content or b""


def _message(exc: Exception) -> str:
    return str(exc) if isinstance(exc, WorkbenchError) else (
        f"internal error: {type(exc).__name__}: {exc}")


def _report_lines(result: CalibrationResult) -> list[dict[str, str]]:
    """The calibration's key figures as label / value rows (formatted here, shown as is)."""
    s = result.summary()
    u = s["units"] if s["units"] != "unknown" else "model units"
    sources = ", ".join(f"{v} {k}" for k, v in s["sources"].items())
    rows = [
        ("targets", f"{s['targets']} ({sources})"),
        ("skin points on target", str(s["points"])),
        ("largest residual", f"{s['max_residual']:.3g} {u} ({s['max_relative_residual']:.2g} "
                             f"of the face size) at {s['worst_point']}"),
        ("y disagreement of the views", f"max {s['max_y_disagreement']:.3g} {u} "
                                        f"({s['max_relative_y_disagreement']:.2g} of the face "
                                        f"size) at {s['y_worst_point']}"),
        ("flipped triangles", str(s["flipped_faces"]) +
         (f" near {s['flipped_near']}" if s["flipped_near"] else "")),
        ("new degenerate / self-intersecting", f"{s['degenerate_faces']} / "
                                               f"{s['self_intersections']}"),
        ("global scale (similarity)", f"{s['similarity_scale']:.4g}"),
    ]
    rows += [("out of the standard's order", inv) for inv in s["order_inversions"]]
    return [{"label": k, "value": v} for k, v in rows]


def _drag_js(view: str) -> dict[str, str]:
    """The overlay's mouse handlers (Vue inline statements; image pixels from the mouse)."""
    ph = f"photo_{view}"
    at = f"{ph}.points[photo_drag.k]"
    rect = "$event.currentTarget.getBoundingClientRect()"

    def coord(axis: str, size: str, client: str, side: str, extent: str) -> str:
        raw = f"({client} - {rect}.{side}) * {ph}.{size} / {rect}.{extent}"
        return f"Math.round(100 * Math.min(Math.max({raw}, 0), {ph}.{size})) / 100"

    dragging = f"photo_drag && photo_drag.view === '{view}'"
    move = (f"{dragging} && ({at}.u = {coord('u', 'w', '$event.clientX', 'left', 'width')}, "
            f"{at}.v = {coord('v', 'h', '$event.clientY', 'top', 'height')})")
    release = (f"{dragging} && trigger('photocal_move', ['{view}', photo_drag.id, {at}.u, "
               f"{at}.v]); photo_drag = null")
    add = (f"{ph}_add && trigger('photocal_add', ['{view}', {ph}_add, "
           f"{coord('u', 'w', '$event.clientX', 'left', 'width')}, "
           f"{coord('v', 'h', '$event.clientY', 'top', 'height')}])")
    return {"move": move, "release": release, "add": add}


def _build_photo(v3, html, element, view: str) -> None:
    """One photo column: uploads, the photo with its SVG overlay, the selected point."""
    ph = f"photo_{view}"
    html.Div(_VIEW_TITLES[view], classes="text-subtitle-1")
    with html.Div():
        v3.VFileInput(label="photo (PNG / JPEG)", v_model=(f"{ph}_upload", None),
                      accept="image/png,image/jpeg", density="compact", hide_details=True,
                      id=f"photo-{view}-upload", classes="mb-1")
        v3.VFileInput(label="points (.json, optional)", v_model=(f"{ph}_sidecar_upload", None),
                      accept=".json,application/json", density="compact", hide_details=True,
                      id=f"photo-{view}-sidecar")
    with html.Div(v_if=ph, classes="text-caption my-1", id=f"photo-{view}-caption"):
        caption = ("{{ P.name }} ({{ P.w }}x{{ P.h }} px), points from "
                   "{{ P.sidecar || 'the model' }}; model drawn with the {{ P.camera }} "
                   "camera, misfit up to {{ P.max_misfit }} px")
        html.Span(caption.replace("P.", f"{ph}."))
        v3.VBtn("reset points", size="x-small", variant="text", classes="ml-1",
                click=f"trigger('photocal_reset', ['{view}'])", id=f"photo-{view}-reset")
    with html.Div(v_if=ph, classes="d-flex align-center"):
        v3.VAutocomplete(label="add a point", v_model=(f"{ph}_add", None),
                         items=(f"{ph}.addable",), clearable=True, density="compact",
                         hide_details=True, id=f"photo-{view}-add", classes="mb-1")
    html.Div("click on the photo to place {{ " + f"{ph}_add" + " }}", v_if=f"{ph} && {ph}_add",
             classes="text-caption", id=f"photo-{view}-add-hint")
    js = _drag_js(view)
    with html.Div(v_if=ph, style="position: relative; width: 100%; user-select: none;",
                  id=f"photo-{view}"):
        html.Img(src=(f"{ph}.url",), draggable="false", style="width: 100%; display: block;",
                 id=f"photo-{view}-img")
        with element("svg", raw_attrs=[
                f':viewBox="\'0 0 \' + {ph}.w + \' \' + {ph}.h"',
                'preserveAspectRatio="none"',
                f'@mousemove="{js["move"]}"',
                f'@mouseup="{js["release"]}"',
                f'@mouseleave="{js["release"]}"',
                f'@click.self="{js["add"]}"',
                f'id="photo-{view}-svg"',
                'style="position: absolute; left: 0; top: 0; width: 100%; height: 100%; '
                'cursor: crosshair;"']):
            element("path", raw_attrs=[f':d="{ph}.outline"', 'fill="none"', 'stroke="#1565c0"',
                                       'stroke-width="1.2"', 'vector-effect="non-scaling-stroke"',
                                       'opacity="0.8"', 'pointer-events="none"'])
            element("path", raw_attrs=[f':d="{ph}.calibrated"', 'fill="none"',
                                       'stroke="#2e7d32"', 'stroke-width="1.2"',
                                       'vector-effect="non-scaling-stroke"',
                                       'pointer-events="none"'])
            element("path", raw_attrs=[f':d="{ph}.misfit"', 'fill="none"', 'stroke="#ef6c00"',
                                       'stroke-width="1.5"', 'vector-effect="non-scaling-stroke"',
                                       'pointer-events="none"'])
            element("circle", raw_attrs=[
                f'v-for="p in {ph}.model"', ':key="\'m\' + p.id"', ':cx="p.u"', ':cy="p.v"',
                f':r="{ph}.r * 0.45"', 'fill="#1565c0"', 'style="pointer-events: none;"'])
            element("circle", raw_attrs=[
                f'v-for="(p, k) in {ph}.points"', ':key="p.id"', ':cx="p.u"', ':cy="p.v"',
                f':r="{ph}.r"', ':id="\'photo-' + view + '-pt-\' + p.id.replace(\'.\', \'_\')"',
                ':fill="photo_sel && photo_sel.view === \'' + view + '\' && photo_sel.id === p.id'
                ' ? \'#d50000\' : \'rgba(255, 235, 59, 0.85)\'"',
                'stroke="#212121"', 'stroke-width="1"', 'vector-effect="non-scaling-stroke"',
                'style="cursor: grab;"',
                f'@mousedown.stop.prevent="photo_drag = {{view: \'{view}\', id: p.id, k: k}}"'])
            sel = f"photo_sel && photo_sel.view === '{view}' && {ph}.points.find(q => q.id === " \
                  "photo_sel.id)"
            element("text", "{{ photo_sel.id }}", raw_attrs=[
                f'v-if="{sel}"',
                f':x="{sel}.u + 1.6 * {ph}.r"', f':y="{sel}.v - 1.6 * {ph}.r"',
                f':font-size="3 * {ph}.r"', 'fill="#d50000"', 'stroke="white"',
                'stroke-width="0.6"', 'font-weight="bold"', 'style="pointer-events: none;"'])
    with html.Div(v_if=f"photo_sel && photo_sel.view === '{view}'",
                  classes="d-flex align-center mt-1"):
        html.Span("{{ photo_sel_info }}", classes="text-body-2", id=f"photo-{view}-selected")
        v3.VBtn("delete", size="x-small", variant="text", color="error", classes="ml-1",
                prepend_icon="mdi-delete", id=f"photo-{view}-delete",
                click=f"trigger('photocal_delete', ['{view}', photo_sel.id])")


def _build_results(v3, html, ctrl) -> None:
    """The actions, the progress, the report's key figures, before / after and downloads."""
    html.Div("Calibration", classes="text-subtitle-1")
    with html.Div(classes="d-flex align-center flex-wrap"):
        v3.VBtn("Calibrate", click=ctrl.photocal_calibrate, color="primary",
                loading=("photo_busy",), disabled=("!photo_front || !photo_side",),
                id="photo-calibrate", classes="mr-2 mb-1")
        v3.VTextField(label="save into (a directory on the server)",
                      v_model=("photo_save_dir",), density="compact", hide_details=True,
                      id="photo-save-dir", classes="mb-1", style="min-width: 100%;")
        v3.VBtn("Save", click=ctrl.photocal_save, variant="tonal",
                disabled=("!photo_report.length || photo_stale || photo_busy",),
                id="photo-save", classes="mr-2 mb-1")
        v3.VBtn("Use", click=ctrl.photocal_use, variant="tonal",
                disabled=("!photo_report.length || photo_stale || photo_busy",),
                id="photo-use", classes="mb-1")
    html.Div("{{ photo_progress_text }}", classes="text-caption", id="photo-progress-text")
    v3.VProgressLinear(v_if="photo_busy", model_value=("photo_progress",), color="primary",
                       height=6, classes="mt-1", id="photo-progress")
    v3.VAlert(v_if="photo_stale && photo_report.length", type="warning", density="compact",
              classes="mt-2", id="photo-stale",
              text="The points changed since this calibration: calibrate again to save or "
                   "use it.")
    with html.Div(v_if="photo_report.length", classes="mt-2", id="photo-report"):
        with v3.VTable(density="compact", classes="text-caption"):
            with html.Tbody():
                with html.Tr(v_for="row in photo_report", key="row.label"):
                    html.Td("{{ row.label }}", style="height: auto; padding: 2px 6px;")
                    html.Td("{{ row.value }}", style="height: auto; padding: 2px 6px;")
        with html.Div(classes="d-flex flex-wrap mt-2", id="photo-renders"):
            with html.Figure(v_for="r in photo_renders", key="r.url", classes="mb-1",
                             style="width: 50%;"):
                html.Img(src=("r.url",), style="width: 100%; display: block;",
                         classes="photo-render")
                html.Figcaption("{{ r.title }}", classes="text-caption")
    with html.Div(v_if="photo_saved.length", classes="mt-2", id="photo-saved"):
        html.Div("saved in {{ photo_saved_dir }} on the server:", classes="text-caption",
                 id="photo-saved-dir")
        with html.Div(classes="d-flex flex-column"):
            html.A("{{ f.name }}", v_for="f in photo_saved", key="f.url", href=("f.url",),
                   download=("f.name",), classes="photo-download text-caption")


def build_photo_panel(server, ws) -> PhotoCalibration:
    """Build the photo calibration panel and register its handlers.

    Call inside the page's drawer: it adds the *Calibrate from photos* button
    there and the panel as a dialog.

    Parameters
    ----------
    server
        The trame server of the page.
    ws
        Its :class:`~workbench.app.workspace.Workspace` (the current model is
        the prior of the calibration).

    The panel shows its own errors (the page's message line is behind the
    dialog); *Use* sets the page's ``model``, whose handler switches to the
    model and builds its rig.

    Returns
    -------
    PhotoCalibration
        The panel's state (for tests and scripts).
    """
    from trame.widgets import html
    from trame.widgets import vuetify3 as v3
    from trame_client.widgets.core import HtmlElement

    state, ctrl = server.state, server.controller
    pc = PhotoCalibration()
    out_dir = Path(tempfile.mkdtemp(prefix="facewb-photocal-"))
    server.enable_module({"serve": {SERVE_KEY: str(out_dir)}})
    serial = itertools.count(1)
    urls: dict[str, str] = {}
    # Save once per calibration and directory
    saved: dict[str, Any] = {"result": None, "model": None, "dir": None}

    state.photo_open = False
    state.photo_error = ""
    state.photo_sel = None
    state.photo_sel_info = ""
    state.photo_drag = None
    state.photo_busy = False
    state.photo_progress = 0
    state.photo_progress_text = ""
    state.photo_report = []
    state.photo_stale = False
    state.photo_renders = []
    state.photo_saved = []
    state.photo_saved_dir = ""
    state.photo_save_dir = str(out_dir)
    for view in VIEWS:
        state[f"photo_{view}"] = None
        state[f"photo_{view}_add"] = None

    def panel_fail(exc: Exception) -> None:
        state.photo_error = _message(exc)

    def refresh(*views: str) -> None:
        for view in views or VIEWS:
            if view in pc.photos:
                state[f"photo_{view}"] = {**pc.overlay(view, ws.model), "url": urls[view]}
        state.photo_stale = pc.stale

    def show_selection(view: str, fp_id: str) -> None:
        u, v = pc.photos[view].points[fp_id]
        state.photo_sel = {"view": view, "id": fp_id}
        state.photo_sel_info = f"selected {fp_id} ({view}): u {u:.1f}, v {v:.1f} px"

    def publish(view: str) -> None:
        """Serve the loaded photo under a new name (no stale browser cache)."""
        photo = pc.photos[view]
        name = f"{view}-{next(serial)}.{photo.extension}"
        (out_dir / name).write_bytes(photo.data)
        urls[view] = f"/{SERVE_KEY}/{name}"

    def make_photo_handler(view: str):
        def on_photo(**_):
            up = _upload(state[f"photo_{view}_upload"])
            if up is None:
                return
            try:
                pc.load_photo(view, up[0], up[1], ws.model)
            except Exception as exc:
                panel_fail(exc)
                return
            state.photo_error = ""
            publish(view)
            if state.photo_sel and state.photo_sel.get("view") == view:
                state.photo_sel = None
            refresh(view)
        return on_photo

    def make_sidecar_handler(view: str):
        def on_sidecar(**_):
            up = _upload(state[f"photo_{view}_sidecar_upload"])
            if up is None:
                return
            try:
                pc.load_sidecar(view, up[0], up[1])
            except Exception as exc:
                panel_fail(exc)
                return
            state.photo_error = ""
            refresh(view)
        return on_sidecar

    for view in VIEWS:
        state.change(f"photo_{view}_upload")(make_photo_handler(view))
        state.change(f"photo_{view}_sidecar_upload")(make_sidecar_handler(view))

    @state.change("photo_open")
    def on_open(photo_open, **_):
        if photo_open:  # the page's model may have changed meanwhile
            refresh()

    @server.trigger("photocal_move")
    def on_move(view, fp_id, u, v):
        try:
            pc.move_point(view, fp_id, u, v)
        except Exception as exc:
            panel_fail(exc)
            refresh(view)  # puts the marker back
            return
        show_selection(view, fp_id)
        refresh(view)

    @server.trigger("photocal_add")
    def on_add(view, fp_id, u, v):
        try:
            pc.add_point(view, fp_id, u, v, ws.model)
        except Exception as exc:
            panel_fail(exc)
            return
        state.photo_error = ""
        state[f"photo_{view}_add"] = None
        show_selection(view, fp_id)
        refresh(view)

    @server.trigger("photocal_delete")
    def on_delete(view, fp_id):
        try:
            pc.delete_point(view, fp_id)
        except Exception as exc:
            panel_fail(exc)
            return
        state.photo_error = ""
        state.photo_sel = None
        refresh(view)

    @server.trigger("photocal_reset")
    def on_reset(view):
        try:
            pc.reset_points(view, ws.model)
        except Exception as exc:
            panel_fail(exc)
            return
        state.photo_sel = None
        refresh(view)

    def set_progress(fraction: float, text: str) -> None:
        with state:
            state.photo_progress = round(100 * fraction)
            state.photo_progress_text = text

    async def calibrate_async(front, side, model) -> None:
        loop = asyncio.get_running_loop()

        def progress(fraction: float, text: str) -> None:  # called in the worker thread
            loop.call_soon_threadsafe(set_progress, 0.8 * fraction, text)

        try:
            result = await loop.run_in_executor(None, run_calibration, front, side, model,
                                                progress)
            set_progress(0.85, "rendering before / after")
            await asyncio.sleep(0)  # let the progress reach the page
            n = next(serial)
            renders = []
            for view in VIEWS:  # before and after side by side, one row per view
                for title, m in (("before", result.prior), ("after", result.model)):
                    name = f"render-{n}-{title}-{view}.png"
                    render_model(m, out_dir / name, RENDER_SIZE, view)
                    label = m.name if title == "before" else "calibrated"
                    renders.append({"title": f"{title}: {label} ({view})",
                                    "url": f"/{SERVE_KEY}/{name}"})
        except Exception as exc:
            with state:
                panel_fail(exc)
                state.photo_busy = False
            return
        with state:
            pc.set_result(result)
            state.photo_report = _report_lines(result)
            state.photo_renders = renders
            state.photo_saved = []
            state.photo_saved_dir = ""
            state.photo_busy = False
            state.photo_progress_text = (
                f"calibrated {model.name} from {front.image} and {side.image}")
            state.photo_error = ""
            refresh()

    def calibrate():
        if state.photo_busy:
            return
        try:
            front, side = pc.snapshot()
        except Exception as exc:
            panel_fail(exc)
            return
        state.photo_error = ""
        state.photo_busy = True
        set_progress(0.0, "starting")
        asyncio.ensure_future(calibrate_async(front, side, ws.model))

    def save_files() -> Path | None:
        """Write the files once per calibration and directory; returns the model's path.

        Into the typed directory (checked first: nothing is written when it is
        refused); the default is a fresh subdirectory of the served one, and
        for any other directory a copy goes there too, for the download links.
        """
        try:
            target = check_output_dir(state.photo_save_dir)
        except Exception as exc:
            panel_fail(exc)
            return None
        if (pc.result is not None and saved["result"] is pc.result and not pc.stale
                and saved["dir"] == target):
            return saved["model"]
        sub = f"saved-{next(serial)}"
        served = out_dir / sub
        try:
            pc.check_saveable()  # before anything is written
            served.mkdir()
            copies = pc.save(served)
            written = copies if target == out_dir else pc.save(target)
        except Exception as exc:
            panel_fail(exc)
            return None
        saved.update(result=pc.result, model=written[0], dir=target)
        state.photo_error = ""
        state.photo_saved_dir = str(written[0].parent)
        state.photo_saved = [{"name": p.name, "url": f"/{SERVE_KEY}/{sub}/{p.name}"}
                             for p in copies]
        return written[0]

    def save() -> None:  # a trigger's result goes to the browser: return nothing
        save_files()

    def use() -> None:
        result = pc.result
        if result is None or pc.stale:
            panel_fail(WorkbenchError("calibrate first" if result is None else
                                      "the points changed since the last calibration: "
                                      "calibrate again"))
            return
        spec = ws.add_model(f"{result.prior.name} (calibrated from photos)", result.model)
        state.model_items = ws.model_choices()
        state.photo_open = False
        state.model = spec  # the page's model handler makes it the primary model

    ctrl.photocal_calibrate = calibrate
    ctrl.photocal_save = save
    ctrl.photocal_use = use

    # -- layout --------------------------------------------------------------
    v3.VBtn("Calibrate from photos", prepend_icon="mdi-camera-account", block=True,
            variant="tonal", classes="my-2", click="photo_open = true", id="photo-open")
    with v3.VDialog(v_model=("photo_open",), max_width=1240, scrollable=True,
                    id="photo-dialog"):
        with v3.VCard(id="photo-panel"):
            with v3.VCardTitle(classes="d-flex align-center"):
                html.Span("Calibrate the current model from two photos")
                v3.VSpacer()
                v3.VBtn(icon="mdi-close", variant="text", size="small",
                        click="photo_open = false", id="photo-close")
            with v3.VCardText():
                v3.VAlert(v_if="photo_error", text=("photo_error",), type="error",
                          density="compact", closable=True, click_close="photo_error = ''",
                          id="photo-error", classes="mb-2")
                html.Div(
                    "Drag the yellow markers onto the feature points of each photo (a click "
                    "selects one). Blue: the model's outline and feature points, orange: "
                    "their misfit, green: the calibrated model.", classes="text-caption mb-2")
                with v3.VRow(dense=True):
                    for view in VIEWS:
                        with v3.VCol(cols=4):
                            _build_photo(v3, html, HtmlElement, view)
                    with v3.VCol(cols=4):
                        _build_results(v3, html, ctrl)
    return pc
