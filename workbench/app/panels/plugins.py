"""The *Plugin* panel: which plugin draws the view, and its parameters as widgets."""

from __future__ import annotations

from typing import Any

from workbench import mpeg4
from workbench.animation.fap import FIRST_LOW_LEVEL
from workbench.app import keys
from workbench.app.panel import Panel
from workbench.view.plugin import Param, available

#: Colour maps offered for ``cmap`` parameters (the plugin's default is added).
CMAPS = ("viridis", "magma_r", "Reds", "coolwarm", "RdBu_r", "plasma", "cividis", "turbo")


def fap_label(f) -> str:
    """A FAP's name in the page: ``3 open_jaw (MNS)`` (rotations in AU)."""
    unit = "AU" if f.is_rotation else f.units
    return f"{f.number} {f.name} ({unit})"


def coerce(p: Param, value: Any) -> Any:
    """Widget value -> parameter value (number fields send text; empty means default)."""
    if value is None or value == "":
        return None
    if p.kind in ("int", "float") and isinstance(value, str):
        return p.parse(value)
    return value


def build_param_widget(plugin_name: str, p: Param) -> None:
    """One widget generated from a typed plugin parameter."""
    from trame.widgets import vuetify3 as v3

    key = keys.param_key(plugin_name, p.name)
    common = dict(label=p.name, hint=p.description, persistent_hint=True, density="compact",
                  classes="mb-2", id=key)
    if p.kind == "fp":
        v3.VSelect(v_model=(key, p.default), items=(keys.FP_ITEMS, []), clearable=True,
                   placeholder="selected feature point", **common)
    elif p.kind == "choice":
        v3.VSelect(v_model=(key, p.default), items=(list(p.choices),), **common)
    elif p.kind == "cmap":
        cmaps = list(dict.fromkeys([p.default, *CMAPS]))
        v3.VSelect(v_model=(key, p.default), items=(cmaps,), **common)
    elif p.kind == "fap":
        items = [{"title": fap_label(f), "value": f.number}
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


class PluginPanel(Panel):
    """The plugin picker and, for the chosen plugin, one widget per parameter."""

    name = "plugin"
    title = "Plugin"
    icon = "mdi-puzzle-outline"
    side = "left"

    def __init__(self, app) -> None:
        super().__init__(app)
        self.entries = available()
        self.plugins = {e.name: p for e, p, _ in self.entries if p is not None}

    def bind(self) -> None:
        s = self.state
        s[keys.PLUGIN] = None
        s[keys.PLUGIN_ITEMS] = [{"title": "posed model (no plugin)", "value": None}] + [
            {"title": f"{p.title} ({e.name})" if p else f"{e.name} (failed to load)",
             "value": e.name, "props": {"disabled": p is None,
                                        "subtitle": err or p.description}}
            for e, p, err in self.entries
        ]
        s.change(keys.PLUGIN, *[keys.param_key(n, p.name) for n, pl in self.plugins.items()
                                for p in pl.parameters])(self.on_change)

    def params(self, name: str) -> dict[str, Any]:
        """The chosen plugin's parameters as its widgets show them (``None``: default)."""
        return {p.name: coerce(p, self.state[keys.param_key(name, p.name)])
                for p in self.plugins[name].parameters}

    def on_change(self, **_) -> None:
        name = self.state[keys.PLUGIN]
        if not name and not self.ws.plugin:
            return  # nothing to change: e.g. the app fell back after a plugin's error (kept)
        try:
            self.ws.set_plugin(name, self.params(name) if name else None)
        except Exception as exc:
            self.fail(exc)
            return
        self.app.clear_error()
        self.app.push()

    def selection_changed(self, fp_id: str | None) -> None:
        # the selection is the default of every plugin's feature-point parameter
        for n, pl in self.plugins.items():
            for p in pl.parameters:
                if p.kind == "fp":
                    self.state[keys.param_key(n, p.name)] = fp_id

    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        v3.VSelect(label="Plugin", v_model=(keys.PLUGIN,), items=(keys.PLUGIN_ITEMS,),
                   density="compact", id="plugin-select")
        for name, plugin in self.plugins.items():
            with html.Div(v_if=f"{keys.PLUGIN} === {name!r}", classes="mb-2",
                          id=f"params-{name}"):
                html.Div(plugin.description, classes="text-caption mb-2")
                for p in plugin.parameters:
                    build_param_widget(name, p)
