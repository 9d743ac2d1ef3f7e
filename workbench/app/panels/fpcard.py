"""The *Feature point* panel: the selected point, picking it in the view, editing placements."""

from __future__ import annotations

from workbench import mpeg4
from workbench.app import keys
from workbench.app.panel import Panel
from workbench.errors import WorkbenchError


class FeaturePointPanel(Panel):
    """What the selected feature point is; Edit moves points with a click, undo, save."""

    name = "feature-point"
    title = "Feature point"
    icon = "mdi-target"
    side = "right"

    def __init__(self, app) -> None:
        super().__init__(app)
        self._spec: str | None = None  # the model the save path was set for

    def bind(self) -> None:
        s, ws = self.state, self.ws
        fp = ws.session.selected_fp
        s[keys.FP_ITEMS] = sorted(ws.model.feature_points)
        s[keys.SELECTED_FP] = fp
        s[keys.FP_INFO] = ws.fp_info(fp) if fp else None
        s[keys.FP_EDIT] = False
        s[keys.EDIT_FP] = fp
        s[keys.EDIT_FP_ITEMS] = [{"title": f"{p.id} {p.description}", "value": p.id}
                                 for p in mpeg4.feature_points()]
        s[keys.CONSTRAINT_TITLE] = ""
        s[keys.CONSTRAINT_LINES] = []
        s[keys.UNDO_LABEL] = ""
        s[keys.POINTS_PATH] = str(ws.default_points_path())
        s[keys.POINTS_URL] = ""
        s[keys.POINTS_NAME] = ""
        s[keys.POINTS_SAVED] = ""
        self._spec = ws.model_spec
        s.change(keys.FP_EDIT)(self.on_edit_toggle)
        s.change(keys.EDIT_FP)(self.on_edit_fp)
        self.ctrl.select_fp = self.select
        self.ctrl.undo_edit = self.undo
        self.ctrl.save_points = self.save_points

    # -- app events ------------------------------------------------------------
    def model_changed(self) -> None:
        ws, s = self.ws, self.state
        s[keys.FP_ITEMS] = list(ws.model.feature_points)
        if ws.model_spec != self._spec:  # a new model saves next to itself
            s[keys.POINTS_PATH] = str(ws.default_points_path())
            self._spec = ws.model_spec
        report = ws.constraint_report()
        if not ws.model.feature_points:
            s[keys.CONSTRAINT_TITLE] = "no feature points: place them with Edit"
        elif report:
            n = len(report)
            s[keys.CONSTRAINT_TITLE] = (f"{n} constraint clause{'s' if n != 1 else ''} "
                                        f"violated (tolerance {report.tol * report.scale:.3g} "
                                        f"{ws.model.units})")
        else:
            s[keys.CONSTRAINT_TITLE] = "location constraints: none violated"
        s[keys.CONSTRAINT_LINES] = ws.constraint_messages()
        s[keys.UNDO_LABEL] = ws.undo_label or ""
        s[keys.POINTS_URL] = ""

    def selection_changed(self, fp_id: str | None) -> None:
        s = self.state
        s[keys.SELECTED_FP] = fp_id
        s[keys.FP_INFO] = self.ws.fp_info(fp_id) if fp_id else None
        if fp_id:
            s[keys.EDIT_FP] = fp_id

    def view_clicked(self, x: float, y: float) -> bool:
        """A click on the view at render-window pixel (x, y): select or place a point."""
        if self.state[keys.FP_EDIT]:
            with self.state:
                self._edit_at(x, y)
            return True
        try:
            fp = self.ws.pick(x, y)
        except Exception as exc:
            self.fail(exc)
            return True
        if fp is None:
            return True
        with self.state:
            self.app.selection_changed()
        self.app.push()
        return True

    # -- handlers ----------------------------------------------------------------
    def _edit_at(self, x: float, y: float) -> None:
        fp = self.state[keys.EDIT_FP] or self.ws.session.selected_fp
        if not fp:
            self.fail(WorkbenchError("choose the feature point to place first"))
            return
        try:
            moved = self.ws.move_point_to_pixel(fp, x, y)
        except Exception as exc:
            self.fail(exc)
            return
        if moved is None:
            return
        self.app.clear_error()
        self.app.model_changed()

    def on_edit_toggle(self, **_) -> None:
        if self.state[keys.FP_EDIT] and self.ws.session.selected_fp:
            self.state[keys.EDIT_FP] = self.ws.session.selected_fp

    def on_edit_fp(self, **_) -> None:
        fp = self.state[keys.EDIT_FP]
        if fp and fp in self.ws.model.feature_points and fp != self.ws.session.selected_fp:
            self.select(fp)

    def select(self, fp_id: str) -> None:
        try:
            self.ws.select(fp_id)
        except Exception as exc:
            self.fail(exc)
            return
        with self.state:
            self.app.selection_changed()
        self.app.push()

    def undo(self) -> None:
        try:
            self.ws.undo()
        except Exception as exc:
            self.fail(exc)
            return
        self.app.clear_error()
        self.app.model_changed()

    def save_points(self, path: str | None = None) -> None:
        """Save to ``path`` as the page's field shows it (sent with the click: the field's
        own update may still be on its way), else the field's state."""
        s = self.state
        if path is not None:
            s[keys.POINTS_PATH] = path
        try:
            # the download link gets the same bytes
            path = self.ws.save_points(s[keys.POINTS_PATH] or None, copy_to=self.app.downloads)
        except Exception as exc:
            self.fail(exc)
            return
        self.app.clear_error()
        s[keys.POINTS_PATH] = str(path)
        s[keys.POINTS_SAVED] = f"saved {path}"
        s[keys.POINTS_NAME] = path.name
        s[keys.POINTS_URL] = f"/downloads/{path.name}?v={s[keys.RENDER_COUNT]}"
        s[keys.RENDER_COUNT] += 1

    # -- widgets -------------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        info = keys.FP_INFO
        with v3.VCard(id="fp-card", density="compact", variant="flat"):
            v3.VCardTitle(f"Feature point {{{{ {info}.id }}}}", v_if=info, id="fp-title",
                          classes="px-0")
            v3.VCardTitle("No feature point", v_else=True, id="fp-title-none", classes="px-0")
            v3.VCardText(f"group {{{{ {info}.group }}}}: {{{{ {info}.description }}}}"
                         f"<br>moved by FAPs: {{{{ {info}.faps }}}}", v_if=info,
                         classes="px-0")
            v3.VCardText(f"{{{{ {keys.LAYER_NOTES}.join(' ') }}}}",
                         v_if=f"{keys.LAYER_NOTES}.length", classes="text-caption px-0")
            self._editor_ui(v3, html)

    def _editor_ui(self, v3, html) -> None:
        """Edit toggle, point to place, undo, constraints, save."""
        with v3.VCardText(classes="pt-0 px-0"):
            v3.VSwitch(v_model=(keys.FP_EDIT,), label="Edit: a click moves the point",
                       color="primary", density="compact", hide_details=True, id="fp-edit")
            with html.Div(v_if=keys.FP_EDIT, id="fp-editor"):
                v3.VAutocomplete(label="point to place", v_model=(keys.EDIT_FP,),
                                 items=(keys.EDIT_FP_ITEMS,), density="compact",
                                 hide_details=True, id="edit-fp-select", classes="mb-1")
                v3.VBtn(f"Undo {{{{ {keys.UNDO_LABEL} }}}}", click=self.ctrl.undo_edit,
                        disabled=(f"!{keys.UNDO_LABEL}",), size="small", variant="tonal",
                        prepend_icon="mdi-undo", id="undo-btn", classes="mb-1")
                html.Div(f"{{{{ {keys.CONSTRAINT_TITLE} }}}}",
                         classes="text-caption font-weight-bold", id="constraint-title")
                html.Div("{{ line }}", v_for=f"line in {keys.CONSTRAINT_LINES}", key="line",
                         classes="text-caption constraint-line")
                v3.VTextField(label="save points to (.fp.json in the work folder)",
                              v_model=(keys.POINTS_PATH,), density="compact",
                              hide_details=True, id="points-path", classes="mt-2 mb-1")
                with html.Div(classes="d-flex align-center"):
                    v3.VBtn("Save points", click=(self.ctrl.save_points, f"[{keys.POINTS_PATH}]"),
                            size="small",
                            variant="tonal", prepend_icon="mdi-content-save",
                            id="save-points-btn")
                    html.A(f"download {{{{ {keys.POINTS_NAME} }}}}", v_if=keys.POINTS_URL,
                           href=(keys.POINTS_URL,), download=(keys.POINTS_NAME,),
                           id="points-link", classes="ml-2")
                html.Div(f"{{{{ {keys.POINTS_SAVED} }}}}", v_if=keys.POINTS_URL,
                         classes="text-caption", id="points-saved")
