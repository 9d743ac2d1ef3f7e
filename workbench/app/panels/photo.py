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

It is a :class:`~workbench.app.panel.Panel` (:class:`PhotoPanel`).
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

from workbench.app import keys
from workbench.app.access import confine
from workbench.app.panel import Panel, error_message, upload_content, upload_list
from workbench.app.photocal import (
    LANDMARKS,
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
    files = upload_list(value)
    if not files:
        return None
    return files[0].get("name", "upload"), upload_content(files[0])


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
        v3.VBtn("fit the rest to the dragged points", size="x-small", variant="text",
                classes="ml-1", click=f"trigger('photocal_fit', ['{view}'])",
                id=f"photo-{view}-fit",
                title="drag a few landmarks first: " + ", ".join(LANDMARKS[view]))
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
        v3.VTextField(label="save into (a folder in the work folder)",
                      v_model=("photo_save_dir",), density="compact", hide_details=True,
                      id="photo-save-dir", classes="mb-1", style="min-width: 100%;")
        v3.VBtn("Save", click=(ctrl.photocal_save, "[photo_save_dir]"), variant="tonal",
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


def _for_view(handler, view: str):
    """A state-change callback calling ``handler(view)``."""
    def on_change(**_):
        handler(view)
    return on_change


class PhotoPanel(Panel):
    """Calibrate the primary model from a front and a side photo (a dialog).

    The panel shows its own errors (the page's message line is behind the
    dialog); *Use* sets the page's ``model``, whose handler switches to the
    model and builds its rig. :attr:`pc` holds the panel's state (for tests
    and scripts).
    """

    name = "photos"
    title = "Calibrate from photos"
    icon = "mdi-camera-account"
    side = "left"

    def __init__(self, app) -> None:
        super().__init__(app)
        self.pc = PhotoCalibration()
        self.out_dir = Path(tempfile.mkdtemp(prefix="facewb-photocal-", dir=app.temp_dir))
        self.server.enable_module({"serve": {SERVE_KEY: str(self.out_dir)}})
        self._serial = itertools.count(1)
        self._urls: dict[str, str] = {}
        # Save writes once per calibration and directory
        self._saved_result: CalibrationResult | None = None
        self._saved_model: Path | None = None
        self._saved_dir: Path | None = None

    def bind(self) -> None:
        s = self.state
        s[keys.PHOTO_OPEN] = False
        s[keys.PHOTO_ERROR] = ""
        s[keys.PHOTO_SEL] = None
        s[keys.PHOTO_SEL_INFO] = ""
        s[keys.PHOTO_DRAG] = None
        s[keys.PHOTO_BUSY] = False
        s[keys.PHOTO_PROGRESS] = 0
        s[keys.PHOTO_PROGRESS_TEXT] = ""
        s[keys.PHOTO_REPORT] = []
        s[keys.PHOTO_STALE] = False
        s[keys.PHOTO_RENDERS] = []
        s[keys.PHOTO_SAVED] = []
        s[keys.PHOTO_SAVED_DIR] = ""
        s[keys.PHOTO_SAVE_DIR] = str(self.out_dir)
        for view in VIEWS:
            s[keys.photo_key(view)] = None
            s[keys.photo_key(view, "add")] = None
            s.change(keys.photo_key(view, "upload"))(_for_view(self.on_photo, view))
            s.change(keys.photo_key(view, "sidecar_upload"))(_for_view(self.on_sidecar, view))
        s.change(keys.PHOTO_OPEN)(self.on_open)
        self.server.trigger("photocal_move")(self.on_move)
        self.server.trigger("photocal_add")(self.on_add)
        self.server.trigger("photocal_delete")(self.on_delete)
        self.server.trigger("photocal_reset")(self.on_reset)
        self.server.trigger("photocal_fit")(self.on_fit)
        self.ctrl.photocal_calibrate = self.calibrate
        self.ctrl.photocal_save = self.save
        self.ctrl.photocal_use = self.use

    # -- what the page shows ---------------------------------------------------
    def fail(self, exc: BaseException) -> None:
        self.state[keys.PHOTO_ERROR] = error_message(exc)

    def refresh(self, *views: str) -> None:
        """Send the overlays of ``views`` (default both) and whether the result is stale."""
        for view in views or VIEWS:
            if view in self.pc.photos:
                self.state[keys.photo_key(view)] = {**self.pc.overlay(view, self.ws.model),
                                                    "url": self._urls[view]}
        self.state[keys.PHOTO_STALE] = self.pc.stale

    def _show_selection(self, view: str, fp_id: str) -> None:
        u, v = self.pc.photos[view].points[fp_id]
        self.state[keys.PHOTO_SEL] = {"view": view, "id": fp_id}
        self.state[keys.PHOTO_SEL_INFO] = f"selected {fp_id} ({view}): u {u:.1f}, v {v:.1f} px"

    def _publish(self, view: str) -> None:
        """Serve the loaded photo under a new name (no stale browser cache)."""
        photo = self.pc.photos[view]
        name = f"{view}-{next(self._serial)}.{photo.extension}"
        (self.out_dir / name).write_bytes(photo.data)
        self._urls[view] = f"/{SERVE_KEY}/{name}"

    # -- handlers ----------------------------------------------------------------
    def on_photo(self, view: str) -> None:
        try:
            up = _upload(self.state[keys.photo_key(view, "upload")])
            if up is None:
                return
            self.pc.load_photo(view, up[0], up[1], self.ws.model)
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self._publish(view)
        sel = self.state[keys.PHOTO_SEL]
        if sel and sel.get("view") == view:
            self.state[keys.PHOTO_SEL] = None
        self.refresh(view)

    def on_sidecar(self, view: str) -> None:
        try:
            up = _upload(self.state[keys.photo_key(view, "sidecar_upload")])
            if up is None:
                return
            self.pc.load_sidecar(view, up[0], up[1])
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self.refresh(view)

    def on_open(self, **_) -> None:
        if self.state[keys.PHOTO_OPEN]:  # the page's model may have changed meanwhile
            self.refresh()

    def on_move(self, view: str, fp_id: str, u: float, v: float) -> None:
        try:
            self.pc.move_point(view, fp_id, u, v)
        except Exception as exc:
            self.fail(exc)
            self.refresh(view)  # puts the marker back
            return
        self._show_selection(view, fp_id)
        self.refresh(view)

    def on_add(self, view: str, fp_id: str, u: float, v: float) -> None:
        try:
            self.pc.add_point(view, fp_id, u, v, self.ws.model)
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self.state[keys.photo_key(view, "add")] = None
        self._show_selection(view, fp_id)
        self.refresh(view)

    def on_delete(self, view: str, fp_id: str) -> None:
        try:
            self.pc.delete_point(view, fp_id)
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self.state[keys.PHOTO_SEL] = None
        self.refresh(view)

    def on_reset(self, view: str) -> None:
        try:
            self.pc.reset_points(view, self.ws.model)
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_SEL] = None
        self.refresh(view)

    def on_fit(self, view: str) -> None:
        """Place the points not dragged yet from the dragged landmarks (a camera fit)."""
        try:
            self.pc.fit_to_landmarks(view, self.ws.model)
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self.refresh(view)

    def _set_progress(self, fraction: float, text: str) -> None:
        with self.state:
            self.state[keys.PHOTO_PROGRESS] = round(100 * fraction)
            self.state[keys.PHOTO_PROGRESS_TEXT] = text

    def _render_before_after(self, result: CalibrationResult) -> list[dict[str, str]]:
        """Before and after side by side, one row per view (rendered on this thread: VTK)."""
        n = next(self._serial)
        renders = []
        for view in VIEWS:
            for title, m in (("before", result.prior), ("after", result.model)):
                name = f"render-{n}-{title}-{view}.png"
                render_model(m, self.out_dir / name, RENDER_SIZE, view)
                label = m.name if title == "before" else "calibrated"
                renders.append({"title": f"{title}: {label} ({view})",
                                "url": f"/{SERVE_KEY}/{name}"})
        return renders

    async def _calibrate(self, front, side, model) -> None:
        loop = asyncio.get_running_loop()

        def progress(fraction: float, text: str) -> None:  # called in the worker thread
            loop.call_soon_threadsafe(self._set_progress, 0.8 * fraction, text)

        s = self.state
        try:
            result = await loop.run_in_executor(None, run_calibration, front, side, model,
                                                progress)
            self._set_progress(0.85, "rendering before / after")
            await asyncio.sleep(0)  # let the progress reach the page
            renders = self._render_before_after(result)
        except Exception as exc:
            with s:
                self.fail(exc)
                s[keys.PHOTO_BUSY] = False
            return
        with s:
            self.pc.set_result(result)
            s[keys.PHOTO_REPORT] = _report_lines(result)
            s[keys.PHOTO_RENDERS] = renders
            s[keys.PHOTO_SAVED] = []
            s[keys.PHOTO_SAVED_DIR] = ""
            s[keys.PHOTO_BUSY] = False
            s[keys.PHOTO_PROGRESS_TEXT] = (
                f"calibrated {model.name} from {front.image} and {side.image}")
            s[keys.PHOTO_ERROR] = ""
            self.refresh()

    def calibrate(self) -> None:
        if self.state[keys.PHOTO_BUSY]:
            return
        try:
            front, side = self.pc.snapshot()
        except Exception as exc:
            self.fail(exc)
            return
        self.state[keys.PHOTO_ERROR] = ""
        self.state[keys.PHOTO_BUSY] = True
        self._set_progress(0.0, "starting")
        asyncio.ensure_future(self._calibrate(front, side, self.ws.model))

    def save_files(self) -> Path | None:
        """Write the files once per calibration and directory; returns the model's path.

        Into the typed directory (checked first: nothing is written when it is
        refused); the default is a fresh subdirectory of the served one, and
        for any other directory a copy goes there too, for the download links.
        """
        pc, s = self.pc, self.state
        try:
            target = check_output_dir(s[keys.PHOTO_SAVE_DIR])
            if target != self.out_dir:  # the served folder is the server's own
                target = confine(target, self.ws.workdir, "output folder")
        except Exception as exc:
            self.fail(exc)
            return None
        if (pc.result is not None and self._saved_result is pc.result and not pc.stale
                and self._saved_dir == target):
            return self._saved_model
        sub = f"saved-{next(self._serial)}"
        served = self.out_dir / sub
        try:
            pc.check_saveable()  # before anything is written
            served.mkdir()
            copies = pc.save(served)
            written = copies if target == self.out_dir else pc.save(target)
        except Exception as exc:
            self.fail(exc)
            return None
        self._saved_result, self._saved_model, self._saved_dir = pc.result, written[0], target
        s[keys.PHOTO_ERROR] = ""
        s[keys.PHOTO_SAVED_DIR] = str(written[0].parent)
        s[keys.PHOTO_SAVED] = [{"name": p.name, "url": f"/{SERVE_KEY}/{sub}/{p.name}"}
                               for p in copies]
        return written[0]

    def save(self, directory: str | None = None) -> None:
        """Save into ``directory`` as the page's field shows it (sent with the click), else
        the field's state. A trigger's result goes to the browser: return nothing."""
        if directory is not None:
            self.state[keys.PHOTO_SAVE_DIR] = directory
        self.save_files()

    def use(self) -> None:
        result = self.pc.result
        if result is None or self.pc.stale:
            self.fail(WorkbenchError("calibrate first" if result is None else
                                     "the points changed since the last calibration: "
                                     "calibrate again"))
            return
        spec = self.ws.add_model(f"{result.prior.name} (calibrated from photos)", result.model)
        self.state[keys.MODEL_ITEMS] = self.ws.model_choices()
        self.state[keys.PHOTO_OPEN] = False
        self.state[keys.MODEL] = spec  # the page's model handler makes it the primary model

    # -- widgets -------------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3
        from trame_client.widgets.core import HtmlElement

        v3.VBtn("Calibrate from photos", prepend_icon="mdi-camera-account", block=True,
                variant="tonal", classes="my-2", click=f"{keys.PHOTO_OPEN} = true",
                id="photo-open")
        with v3.VDialog(v_model=(keys.PHOTO_OPEN,), max_width=1240, scrollable=True,
                        id="photo-dialog"):
            with v3.VCard(id="photo-panel"):
                with v3.VCardTitle(classes="d-flex align-center"):
                    html.Span("Calibrate the current model from two photos")
                    v3.VSpacer()
                    v3.VBtn(icon="mdi-close", variant="text", size="small",
                            click=f"{keys.PHOTO_OPEN} = false", id="photo-close")
                with v3.VCardText():
                    v3.VAlert(v_if=keys.PHOTO_ERROR, text=(keys.PHOTO_ERROR,), type="error",
                              density="compact", closable=True,
                              click_close=f"{keys.PHOTO_ERROR} = ''", id="photo-error",
                              classes="mb-2")
                    html.Div(
                        "Drag the yellow markers onto the feature points of each photo (a "
                        "click selects one). Blue: the model's outline and feature points, "
                        "orange: their misfit, green: the calibrated model.",
                        classes="text-caption mb-2")
                    with v3.VRow(dense=True):
                        for view in VIEWS:
                            with v3.VCol(cols=4):
                                _build_photo(v3, html, HtmlElement, view)
                        with v3.VCol(cols=4):
                            _build_results(v3, html, self.ctrl)
