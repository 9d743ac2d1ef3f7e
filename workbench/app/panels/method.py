"""The *Method* panel: choose the deformation method that rigs the posed model.

The methods are the registry's (:mod:`workbench.methods`, what ``facewb methods`` lists);
Apply makes the choice the session's ``rig_options`` and rebuilds the primary model's rig
in the background (as a model switch does), so the FAPs, the timeline and the plugins show
the face under the chosen method. A method that cannot rig the model (``direct`` without
per-vertex FAP units) says why in the page and the model stays at rest until another is
chosen.
"""

from __future__ import annotations

from workbench.app.methodchoice import (
    describe_choice,
    method_items,
    param_fields,
    rig_options,
    use_rig_options,
)
from workbench.app.panel import Panel

#: The panel's state variables.
METHOD, ITEMS, PARAMS = "method_name", "method_items", "method_params"
DESCRIPTION, IN_USE = "method_description", "method_in_use"


class MethodPanel(Panel):
    """Pick a deformation method and its parameters for the posed model's rig."""

    name = "method"
    title = "Deformation method"
    icon = "mdi-vector-triangle"
    side = "left"
    open = False

    def bind(self) -> None:
        from workbench.methods import DEFAULT_METHOD, describe

        self.rows = {r["name"]: r for r in describe()}
        s = self.state
        s[ITEMS] = method_items(list(self.rows.values()))
        s[METHOD] = DEFAULT_METHOD
        s[PARAMS] = param_fields(self.rows.get(DEFAULT_METHOD, {}))
        s[DESCRIPTION] = self.rows.get(DEFAULT_METHOD, {}).get("description", "")
        s[IN_USE] = describe_choice(self.ws.session.rig_options)
        s.change(METHOD)(self.on_method)
        self.ctrl.method_apply = self.apply

    def on_method(self, **_) -> None:
        """Another method picked: its parameters at their defaults (applied on Apply)."""
        row = self.rows.get(self.state[METHOD], {})
        self.state[PARAMS] = param_fields(row)
        self.state[DESCRIPTION] = row.get("error") or row.get("description", "")

    def apply(self) -> None:
        """Rig the primary model with the chosen method (built in the background)."""
        ws = self.ws
        try:
            options = rig_options(self.state[METHOD], self.state[PARAMS])
        except Exception as exc:  # a bad parameter is one line; the rig stays as it was
            self.fail(exc)
            return
        if not use_rig_options(ws, options):
            return
        self.app.clear_error()
        self.app.model_changed()

    def model_changed(self) -> None:
        self.state[IN_USE] = describe_choice(self.ws.session.rig_options)

    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        # a field of a list item: the page tells the server the list changed
        edit = f"p.value = $event; flushState('{PARAMS}')"
        v3.VSelect(v_model=(METHOD,), items=(ITEMS,), label="Method", density="compact",
                   hide_details=True, id="method-select", classes="mb-1")
        html.Div(f"{{{{ {DESCRIPTION} }}}}", classes="text-caption mb-2", id="method-description")
        with html.Div(v_for=f"(p, i) in {PARAMS}", key="p.name"):
            v3.VSelect(v_if="p.kind === 'choice'", model_value=("p.value",), update_modelValue=edit,
                       items=("p.choices",),
                       label=("p.name",), hint=("p.help",), persistent_hint=True,
                       density="compact", classes="mb-2")
            v3.VTextField(v_else=True, model_value=("p.value",), update_modelValue=edit,
                          label=("p.name",), hint=("p.help",),
                          persistent_hint=True, density="compact", classes="mb-2",
                          id=("`method-param-${p.name}`",))
        v3.VBtn("Apply", prepend_icon="mdi-check", click=self.ctrl.method_apply, block=True,
                variant="tonal", id="method-apply")
        html.Div(f"rig: {{{{ {IN_USE} }}}}", classes="text-caption mt-1", id="method-in-use")
