"""The *Model* panel: the primary and second model, importing a model, its clean-up."""

from __future__ import annotations

from workbench.app import keys
from workbench.app.panel import Panel, upload_content, upload_list
from workbench.errors import WorkbenchError

#: The Import button: the names of the files in the two fields (File objects in the page).
IMPORT_JS = (f"{keys.IMPORT_REQUEST} = {{t: Date.now(), "
             f"mesh: [].concat({keys.MESH_UPLOAD} || []).map((f) => f.name), "
             f"points: [].concat({keys.POINTS_UPLOAD} || []).map((f) => f.name)}}")


def _names(value) -> list[str]:
    return sorted(f.get("name", "") for f in upload_list(value))


class ModelPanel(Panel):
    """Model pickers, the import of an uploaded mesh (+ feature points) and the clean-up card."""

    name = "model"
    title = "Model"
    icon = "mdi-face-man-outline"
    side = "left"

    def bind(self) -> None:
        s, ws = self.state, self.ws
        s[keys.MODEL] = ws.model_spec
        s[keys.MODEL_ITEMS] = ws.model_choices()
        s[keys.SECOND_MODEL] = None
        s[keys.MESH_UPLOAD] = None
        s[keys.POINTS_UPLOAD] = None
        s[keys.CLEANUP] = None
        s[keys.IMPORT_REQUEST] = None
        s[keys.TEXTURES] = ws.textures
        s[keys.HAS_TEXTURES] = ws.has_textures
        s.change(keys.MODEL)(self.on_model)
        s.change(keys.TEXTURES)(self.on_textures)
        s.change(keys.IMPORT_REQUEST, keys.MESH_UPLOAD, keys.POINTS_UPLOAD)(self.on_import)
        s.change(keys.SECOND_MODEL)(self.on_second)
        self.ctrl.import_model = self.import_model
        self.ctrl.clean_model = self.clean_model

    # -- handlers ------------------------------------------------------------
    def on_model(self, **_) -> None:
        model = self.state[keys.MODEL]
        if model == self.ws.model_spec or not model:
            return
        try:
            if model not in self.ws.model_choices():  # the page offers no other path to read
                raise WorkbenchError(f"{model}: not one of the models offered")
            self.ws.load_model(model)
        except Exception as exc:
            self.fail(exc)
            self.state[keys.MODEL] = self.ws.model_spec
            return
        self.app.clear_error()
        self.app.model_changed()

    def on_second(self, **_) -> None:
        try:
            second = self.state[keys.SECOND_MODEL]
            if second and second not in self.ws.model_choices():
                raise WorkbenchError(f"{second}: not one of the models offered")
            self.ws.set_second_model(second)
        except Exception as exc:
            self.fail(exc)
            self.state[keys.SECOND_MODEL] = self.ws.second_spec
            return
        self.app.push()

    def on_textures(self, **_) -> None:
        on = bool(self.state[keys.TEXTURES])
        if on != self.ws.textures:
            self.ws.set_textures(on)
            self.app.push()

    def on_import(self, **_) -> None:
        """The Import button was pressed: import once the server has the files it names.

        The page reads a chosen file and sends it when the connection is free, so a
        points file chosen while a big mesh is on its way can arrive after the press; the
        press names the files the fields hold, and the import waits for them (the
        fields' changes call here again).
        """
        request = self.state[keys.IMPORT_REQUEST]
        if not isinstance(request, dict):
            return
        s = self.state
        if (_names(s[keys.MESH_UPLOAD]) != sorted(request.get("mesh") or [])
                or _names(s[keys.POINTS_UPLOAD]) != sorted(request.get("points") or [])):
            return  # a field's files are still on their way
        s[keys.IMPORT_REQUEST] = None
        self.import_model()

    def import_model(self) -> None:
        meshes = upload_list(self.state[keys.MESH_UPLOAD])
        points = upload_list(self.state[keys.POINTS_UPLOAD])
        if not meshes:
            self.fail(WorkbenchError("choose a mesh file to import first"))
            return
        try:
            self.ws.import_model({f.get("name", ""): upload_content(f) for f in meshes},
                                 (points[0].get("name", ""), upload_content(points[0]))
                                 if points else None)
        except Exception as exc:  # the previous model stays
            self.fail(exc)
            return
        # imported: the fields are emptied, so a later import starts from none of these files
        self.state[keys.MESH_UPLOAD] = None
        self.state[keys.POINTS_UPLOAD] = None
        self.app.clear_error()
        self.app.model_changed()

    def clean_model(self) -> None:
        try:
            self.ws.clean()
        except Exception as exc:
            self.fail(exc)
            return
        self.app.clear_error()
        self.app.model_changed()

    def model_changed(self) -> None:
        ws, s = self.ws, self.state
        s[keys.MODEL] = ws.model_spec
        s[keys.MODEL_ITEMS] = ws.model_choices()
        s[keys.HAS_TEXTURES] = ws.has_textures
        c = ws.cleanup
        s[keys.CLEANUP] = None if c is None else {**c.summary.as_dict(),
                                                  "warnings": list(c.warnings)}

    # -- widgets ---------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        v3.VSelect(label="Model", v_model=(keys.MODEL,), items=(keys.MODEL_ITEMS,),
                   density="compact", id="model-select")
        v3.VSelect(label="Second model (comparison plugins)",
                   v_model=(keys.SECOND_MODEL,), items=(keys.MODEL_ITEMS,), clearable=True,
                   density="compact", id="second-model-select")
        v3.VSwitch(v_if=keys.HAS_TEXTURES, v_model=(keys.TEXTURES,),
                   label="Textures (the model's images)", color="primary",
                   density="compact", hide_details=True, id="textures-switch")
        html.Div("Import a model", classes="text-subtitle-1 mt-2")
        v3.VFileInput(label="Mesh (.wrl .obj .ply .stl .wfm) and files it uses",
                      v_model=(keys.MESH_UPLOAD,), multiple=True, density="compact",
                      show_size=True,
                      accept=".wrl,.vrml,.obj,.ply,.stl,.wfm,.vtx,.json,.fdp,.txt",
                      id="mesh-upload", hide_details=True, classes="mb-1")
        v3.VFileInput(label="Feature points (.fp.json, .fdp), optional",
                      v_model=(keys.POINTS_UPLOAD,), density="compact",
                      accept=".json,.fdp,.txt", id="points-upload", hide_details=True,
                      classes="mb-1")
        v3.VBtn("Import", click=IMPORT_JS, disabled=(f"!{keys.MESH_UPLOAD}",),
                size="small", variant="tonal", prepend_icon="mdi-upload", id="import-btn",
                classes="mb-2")
        c = keys.CLEANUP
        with v3.VCard(v_if=c, id="cleanup-card", variant="outlined", density="compact",
                      classes="mb-2"):
            html.Div(f"{{{{ {c}.title }}}}", classes="text-subtitle-2 pa-2 pb-0",
                     id="cleanup-title")
            with v3.VCardText(classes="pa-2"):
                with html.Table(v_if=f"{c}.rows.length", classes="text-caption",
                                id="cleanup-rows"):
                    with html.Tr(v_for=f"row in {c}.rows", key="row.label"):
                        html.Td("{{ row.label }}")
                        html.Td("{{ row.count }}", classes="text-right pl-4")
                html.Div("{{ note }}", v_for=f"note in {c}.notes", key="note",
                         classes="text-caption")
                html.Div("{{ w }}", v_for=f"w in {c}.warnings", key="w",
                         classes="text-caption text-warning")
            with v3.VCardActions():
                v3.VBtn("Clean", click=self.ctrl.clean_model, disabled=(f"!{c}.changed",),
                        color="primary", variant="tonal", size="small", id="clean-btn")
