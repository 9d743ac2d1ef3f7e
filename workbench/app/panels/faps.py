"""The *FAPs* panel: one slider per low-level FAP, grouped as the standard groups them."""

from __future__ import annotations

from collections.abc import Mapping

from workbench import mpeg4
from workbench.animation.fap import FIRST_LOW_LEVEL, ExpressionParam, VisemeParam
from workbench.app import keys
from workbench.app.panel import Panel
from workbench.app.panels.plugins import fap_label
from workbench.app.workspace import RigNotReady

#: Rotation sliders reach at least this far (AU = 1e-5 rad; 78540 AU = pi/4): the coded
#: I-frame range of the head rotations is only +-1860 AU (about 1 degree) while real files
#: turn the head by tens of thousands of AU (Xface/Greta files: up to 56298).
ROTATION_REACH_AU = 78540

_HIGH_LEVEL = (keys.VISEME, keys.VISEME_BLEND, keys.EXPRESSION, keys.EXPRESSION_INTENSITY)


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


def slider_range(f) -> tuple[int, int]:
    """A FAP slider's (min, max): the coded I-frame range, wider for rotations
    (:data:`ROTATION_REACH_AU`), so values real files use can be set."""
    lo, hi = f.iframe_range
    if f.is_rotation and lo < 0:
        return min(lo, -ROTATION_REACH_AU), max(hi, ROTATION_REACH_AU)
    return lo, hi


class FapPanel(Panel):
    """FAP sliders (FAP 1 / 2 as pickers); edits wait for the rig while it is built."""

    name = "faps"
    title = "FAPs"
    icon = "mdi-tune-vertical"
    side = "right"

    def __init__(self, app) -> None:
        super().__init__(app)
        self.low_faps = [f for f in mpeg4.faps() if f.number >= FIRST_LOW_LEVEL]
        #: slider values set while the rig was being built, applied once it is ready
        self.pending = False

    def bind(self) -> None:
        s = self.state
        s[keys.VISEME] = 0
        s[keys.VISEME_BLEND] = 63
        s[keys.EXPRESSION] = 0
        s[keys.EXPRESSION_INTENSITY] = 63
        for f in self.low_faps:
            s[keys.fap_key(f.number)] = 0
        s.change(*_HIGH_LEVEL, *[keys.fap_key(f.number) for f in self.low_faps])(
            self.on_controls)
        self.ctrl.reset_faps = self.reset

    # -- what the controls show --------------------------------------------------
    def _values(self) -> dict[int, float]:
        return {f.number: float(self.state[keys.fap_key(f.number)] or 0) for f in self.low_faps}

    def _shown(self) -> tuple:
        s = self.state
        return (self._values(), int(s[keys.VISEME] or 0), int(s[keys.VISEME_BLEND] or 0),
                int(s[keys.EXPRESSION] or 0), int(s[keys.EXPRESSION_INTENSITY] or 0))

    def show_current_frame(self) -> bool:
        """Whether the controls show the frame on screen (e.g. the timeline's, which
        :meth:`frame_changed` put there): then a change of them is no edit."""
        shown = self._shown()
        return fap_controls(*self.ws.shown_faps(), shown) == shown

    # -- handlers ------------------------------------------------------------------
    def on_controls(self, **_) -> None:
        # the timeline moving the sliders must not switch the page back to the sliders
        if self.show_current_frame() and not self.pending:
            return
        self.apply()

    def apply(self) -> bool:
        """Apply the sliders (queued while the rig builds); whether the picture was sent."""
        s = self.state
        try:
            vis = (VisemeParam(int(s[keys.VISEME]), 0, int(s[keys.VISEME_BLEND]))
                   if s[keys.VISEME] else None)
            expr = (ExpressionParam(int(s[keys.EXPRESSION]), int(s[keys.EXPRESSION_INTENSITY]))
                    if s[keys.EXPRESSION] else None)
            self.ws.set_faps(self._values(), vis, expr)
        except RigNotReady:
            self.pending = True  # applied when the rig is ready (the latest values)
            s[keys.RIG_STATUS] = (f"building the rig of {self.ws.model_spec}\u2026 "
                                  "(FAPs wait for it)")
            return False
        except Exception as exc:
            self.fail(exc)
            return False
        self.pending = False
        s[keys.PLAYING] = False
        self.app.push(interactive=True)
        return True

    def rig_ready(self) -> bool:
        """The rig is built: apply what waited for it; whether the picture was sent."""
        return self.pending and self.apply()

    def reset(self) -> None:
        with self.state:
            for f in self.low_faps:
                self.state[keys.fap_key(f.number)] = 0
            self.state[keys.VISEME] = 0
            self.state[keys.EXPRESSION] = 0
        self.apply()

    def frame_changed(self) -> None:
        """The timeline shows a frame: the sliders show its held values (no edit)."""
        s = self.state
        now = (None, s[keys.VISEME], s[keys.VISEME_BLEND], s[keys.EXPRESSION],
               s[keys.EXPRESSION_INTENSITY])
        values, vis, blend, expr, intensity = fap_controls(*self.ws.shown_faps(), now)
        for n, v in values.items():
            if float(s[keys.fap_key(n)] or 0) != v:
                s[keys.fap_key(n)] = v
        s[keys.VISEME], s[keys.VISEME_BLEND] = vis, blend
        s[keys.EXPRESSION], s[keys.EXPRESSION_INTENSITY] = expr, intensity

    # -- widgets ---------------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        with html.Div(classes="d-flex align-center"):
            v3.VSpacer()
            v3.VBtn("Reset", click=self.ctrl.reset_faps, size="small", variant="tonal",
                    id="reset-faps")
        with v3.VExpansionPanels(multiple=True, variant="accordion", id="fap-panels"):
            for g in mpeg4.fap_groups():
                with v3.VExpansionPanel(id=f"fap-group-{g.number}"):
                    v3.VExpansionPanelTitle(f"{g.number}. {g.name}")
                    with v3.VExpansionPanelText():
                        if g.number == 1:
                            self._high_level_ui()
                        else:
                            for n in g.faps:
                                self._slider_ui(mpeg4.fap(n))

    @staticmethod
    def _high_level_ui() -> None:
        from trame.widgets import vuetify3 as v3

        visemes = [{"title": f"{v.number} {v.name}", "value": v.number}
                   for v in mpeg4.visemes()]
        exprs = [{"title": f"{e.number} {e.name}", "value": e.number}
                 for e in mpeg4.expressions()]
        v3.VSelect(label="FAP 1 viseme", v_model=(keys.VISEME,), items=(visemes,),
                   density="compact", id="viseme-select")
        v3.VSlider(label="blend", v_model=(keys.VISEME_BLEND,), min=0, max=63, step=1,
                   thumb_label=True, density="compact", hide_details=True)
        v3.VSelect(label="FAP 2 expression", v_model=(keys.EXPRESSION,), items=(exprs,),
                   density="compact", id="expression-select")
        v3.VSlider(label="intensity", v_model=(keys.EXPRESSION_INTENSITY,), min=0, max=63,
                   step=1, thumb_label=True, density="compact", hide_details=True)

    @staticmethod
    def _slider_ui(f) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        lo, hi = slider_range(f)
        coded = f.iframe_range
        note = f" \u2014 coded range {coded[0]}..{coded[1]}" if (lo, hi) != coded else ""
        html.Div(fap_label(f) + note, classes="text-caption", title=f.description)
        v3.VSlider(v_model=(keys.fap_key(f.number),), min=lo, max=hi, step=1,
                   thumb_label=True, density="compact", hide_details=True,
                   id=f"fap-slider-{f.number}")
