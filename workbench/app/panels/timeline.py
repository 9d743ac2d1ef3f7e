"""The *Timeline* panel: a ``.fap`` file loaded, played, stepped and scrubbed.

Playback keeps wall-clock time: at each tick the frame due at the time elapsed
since Play is shown (its picture rendered and sent before the next tick), so
frames the server and page cannot take in time are skipped, never queued, and
Pause stops on the frame on screen. The bar under the frame slider draws the
file's FAP tracks (:func:`fap_tracks`). Space toggles play / pause when no
text field has focus (a page-wide key handler).
"""

from __future__ import annotations

import asyncio
import time

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import FIRST_LOW_LEVEL, FapFrame
from workbench.app import keys
from workbench.app.panel import Panel, upload_content, upload_list
from workbench.app.workspace import RigNotReady
from workbench.errors import WorkbenchError

#: Most FAP tracks drawn under the timeline (the ones that move most).
MAX_TRACKS = 8
#: Track colours (one per drawn FAP, in order).
TRACK_COLOURS = ("#1565c0", "#c62828", "#2e7d32", "#ef6c00", "#6a1b9a", "#00838f", "#ad1457",
                 "#5d4037")

#: The page-wide shortcut: Space toggles play / pause unless a text field has focus.
SHORTCUTS_JS = """
document.addEventListener('keydown', (e) => {
  if (e.code !== 'Space' || e.repeat || e.ctrlKey || e.altKey || e.metaKey) return;
  const el = document.activeElement;
  const tag = el ? el.tagName : '';
  if (tag === 'INPUT' || tag === 'TEXTAREA' || tag === 'SELECT' || (el && el.isContentEditable))
    return;
  e.preventDefault();  // neither a click on a focused button nor a page scroll,
  e.stopPropagation();  // nor a key event for the view's interactor
  window.trame.trigger('toggle_play');
}, true);
"""


def fap_tracks(frames: tuple[FapFrame, ...], limit: int = MAX_TRACKS) -> list[dict]:
    """The low-level FAP tracks of a timeline as SVG polylines over ``0..n-1 x 0..1``.

    Parameters
    ----------
    frames
        The held frames (every frame carries each FAP sent so far).
    limit
        Most tracks returned: those with the largest range of values.

    Returns
    -------
    list of dict
        ``{"fap", "label", "colour", "points", "lo", "hi"}``: ``points`` is the
        SVG ``points`` attribute, x the frame index, y 0 at the track's largest
        value and 1 at its smallest (FAPU; AU for rotations); a constant track
        is drawn at mid height.
    """
    if not frames:
        return []
    values = np.array([f.values for f in frames])[:, FIRST_LOW_LEVEL:]
    span = values.max(axis=0) - values.min(axis=0)
    moving = [int(k) for k in np.argsort(-span, kind="stable") if span[k] > 0][:limit]
    tracks = []
    x = np.arange(len(frames))
    for colour, k in zip(TRACK_COLOURS, sorted(moving), strict=False):
        v = values[:, k]
        lo, hi = float(v.min()), float(v.max())
        y = (hi - v) / (hi - lo) if hi > lo else np.full_like(v, 0.5)
        f = mpeg4.fap(k + FIRST_LOW_LEVEL)
        tracks.append({"fap": f.number, "label": f"{f.number} {f.name}", "colour": colour,
                       "points": " ".join(f"{a},{b:.4f}" for a, b in zip(x, y, strict=True)),
                       "lo": lo, "hi": hi})
    return tracks


class TimelinePanel(Panel):
    """Load a ``.fap`` file; play / pause, step and scrub its frames."""

    name = "timeline"
    title = "Timeline"
    icon = "mdi-filmstrip"
    side = "bottom"

    def __init__(self, app) -> None:
        super().__init__(app)
        self._playback = 0  # which Play the running loop belongs to (a later one ends it)

    def bind(self) -> None:
        s = self.state
        s[keys.FAP_UPLOAD] = None
        s[keys.TIMELINE_NAME] = ""
        s[keys.TIMELINE_N] = 0
        s[keys.TIMELINE_TRACKS] = []
        s[keys.FRAME_INDEX] = 0
        s[keys.FRAME_NUMBER] = None
        s[keys.PLAYING] = False
        s[keys.PLAY_STATS] = None
        s.change(keys.FAP_UPLOAD)(self.on_upload)
        s.change(keys.FRAME_INDEX)(self.on_scrub)
        self.ctrl.step = self.step
        self.ctrl.toggle_play = self.toggle_play
        self.server.trigger("toggle_play")(self.toggle_play)
        if self.app.fap_path is not None:  # facewb serve MODEL --fap FILE: frame 0 shown
            self.load(self.app.fap_path.name, self.app.fap_path.read_bytes())
            self.ws.draw()  # the page's first picture
            s[keys.FRAME_NUMBER] = self.ws.timeline.frames[0].number
            self.app.frame_changed()

    def load(self, name: str, data: bytes) -> None:
        """Load a ``.fap`` file's bytes onto the timeline at frame 0 (playback stops)."""
        tl = self.ws.load_fap(name, data)
        s = self.state
        s[keys.PLAYING] = False
        s[keys.TIMELINE_NAME] = f"{tl.name}: {len(tl.frames)} frames at {tl.fps:g} fps"
        s[keys.TIMELINE_N] = len(tl.frames)
        s[keys.TIMELINE_TRACKS] = fap_tracks(tl.frames)
        s[keys.PLAY_STATS] = None
        s[keys.WARNINGS] = list(tl.warnings)  # the reader's, naming the user's file

    # -- handlers ------------------------------------------------------------
    def on_upload(self, **_) -> None:
        files = upload_list(self.state[keys.FAP_UPLOAD])
        if not files:
            return
        f = files[0]
        try:
            self.load(f.get("name", "upload.fap"), upload_content(f))
        except Exception as exc:
            self.fail(exc)
            return
        self.app.clear_error()
        self.show_frame()

    def show_frame(self, interactive: bool = False) -> None:
        """Show the workspace's current frame: the picture, the labels, the sliders
        (``interactive``: scrubbing, stepping or playing; see :meth:`WorkbenchApp.push`)."""
        ws = self.ws
        self.state[keys.FRAME_INDEX] = ws.frame_index
        self.state[keys.FRAME_NUMBER] = ws.timeline.frames[ws.frame_index].number
        self.app.push(interactive)
        self.app.frame_changed()

    def on_scrub(self, **_) -> None:
        index = int(self.state[keys.FRAME_INDEX] or 0)
        ws = self.ws
        if ws.timeline is None or (ws.use_timeline and index == ws.frame_index):
            return
        try:
            ws.set_frame(index)
        except WorkbenchError as exc:
            self.fail(exc)
            return
        self.show_frame(interactive=True)

    def step(self, delta: int) -> None:
        try:
            self.ws.step(delta)
        except Exception as exc:  # RigNotReady too: the page says so
            self.fail(exc)
            return
        self.show_frame(interactive=True)

    async def _play(self, playback: int) -> None:
        """Show the frame due by the wall clock at each tick until paused (or replaced)."""
        ws, s = self.ws, self.state
        tl = ws.timeline
        n, period = len(tl.frames), 1.0 / tl.fps
        first, t0 = ws.frame_index, time.monotonic()
        shown = skipped = 0
        while s[keys.PLAYING] and ws.timeline is tl and self._playback == playback:
            due = int((time.monotonic() - t0) / period)  # frames since Play
            target = (first + due) % n
            if self.app.scene.busy:  # the page has not shown the last frame yet: skip
                pass
            elif target != ws.frame_index or not ws.use_timeline:
                behind = (target - ws.frame_index) % n
                with s:
                    try:
                        ws.set_frame(target)
                    except RigNotReady:  # the playback waits for the rig
                        first, t0 = ws.frame_index, time.monotonic()
                    except WorkbenchError as exc:
                        self.fail(exc)
                        s[keys.PLAYING] = False
                        break
                    else:
                        self.show_frame(interactive=True)  # sent before the next tick
                        shown += 1
                        skipped += max(0, behind - 1)
                        elapsed = time.monotonic() - t0
                        s[keys.PLAY_STATS] = {"shown": shown, "skipped": skipped,
                                              "fps": round(shown / max(elapsed, period), 1)}
            next_due = t0 + (int((time.monotonic() - t0) / period) + 1) * period
            # while a picture is on its way, look again soon: the page may take it any time
            wait = 0.005 if self.app.scene.busy else next_due - time.monotonic()
            await asyncio.sleep(max(0.001, wait))

    def toggle_play(self) -> None:
        if self.ws.timeline is None:
            self.fail(WorkbenchError("no .fap file loaded: upload one first"))
            return
        playing = not self.state[keys.PLAYING]
        self.state[keys.PLAYING] = playing
        self._playback += 1
        if playing:
            asyncio.ensure_future(self._play(self._playback))

    # -- widgets ---------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import client, html
        from trame.widgets import vuetify3 as v3

        client.Script(SHORTCUTS_JS)
        n, i = keys.TIMELINE_N, keys.FRAME_INDEX
        with html.Div(classes="d-flex align-center flex-wrap"):  # narrow pages: two rows
            v3.VFileInput(label="Load a .fap file", v_model=(keys.FAP_UPLOAD,), accept=".fap",
                          density="compact", show_size=True, hide_details=True,
                          id="fap-upload", style="min-width: 220px; max-width: 320px;",
                          classes="mr-2")
            with html.Div(classes="d-flex align-center", v_if=n):
                v3.VBtn(icon="mdi-step-backward", click=(self.ctrl.step, "[-1]"),
                        size="small", variant="text", id="step-back")
                v3.VBtn(icon=(f"{keys.PLAYING} ? 'mdi-pause' : 'mdi-play'",),
                        click=self.ctrl.toggle_play, size="small", variant="text",
                        id="play-btn", title="play / pause (Space)")
                v3.VBtn(icon="mdi-step-forward", click=(self.ctrl.step, "[1]"),
                        size="small", variant="text", id="step-forward")
                html.Div(f"frame {{{{ {i} + 1 }}}} / {{{{ {n} }}}} "
                         f"(number {{{{ {keys.FRAME_NUMBER} }}}})",
                         classes="text-caption ml-2", id="frame-label")
            html.Div(f"{{{{ {keys.TIMELINE_NAME} }}}}", v_if=n,
                     classes="text-caption ml-4 text-medium-emphasis", id="timeline-name")
            html.Div(f"shown {{{{ {keys.PLAY_STATS}.shown }}}} frames, skipped "
                     f"{{{{ {keys.PLAY_STATS}.skipped }}}} ({{{{ {keys.PLAY_STATS}.fps }}}} "
                     "frames/s)", v_if=keys.PLAY_STATS,
                     classes="text-caption ml-4 text-medium-emphasis", id="play-stats")
        v3.VSlider(v_if=n, v_model=(i,), min=0, max=(f"{n} - 1",), step=1,
                   density="compact", hide_details=True, id="frame-slider")
        self._tracks_ui(html)

    @staticmethod
    def _tracks_ui(html) -> None:
        """The file's FAP tracks under the slider, the shown frame marked."""
        from trame_client.widgets.core import HtmlElement as element

        n, tracks = keys.TIMELINE_N, keys.TIMELINE_TRACKS
        with html.Div(v_if=f"{n} > 1 && {tracks}.length", id="timeline-tracks",
                      classes="d-flex align-start", style="margin: 0 10px;"):
            with element("svg", raw_attrs=[
                    f':viewBox="\'0 -0.05 \' + ({n} - 1) + \' 1.1\'"',
                    'preserveAspectRatio="none"', 'id="timeline-tracks-svg"',
                    'style="width: 100%; height: 64px; background: #fafafa;"']):
                element("polyline", raw_attrs=[
                    f'v-for="t in {tracks}"', ':key="t.fap"', ':points="t.points"',
                    'fill="none"', ':stroke="t.colour"', 'stroke-width="1.5"',
                    'vector-effect="non-scaling-stroke"'])
                element("line", raw_attrs=[
                    f':x1="{keys.FRAME_INDEX}"', f':x2="{keys.FRAME_INDEX}"', 'y1="-0.05"',
                    'y2="1.05"', 'stroke="#212121"', 'stroke-width="1.5"',
                    'vector-effect="non-scaling-stroke"', 'id="timeline-cursor"'])
        with html.Div(v_if=f"{tracks}.length", classes="d-flex flex-wrap",
                      style="margin: 0 10px;"):
            html.Span("{{ t.label }}", v_for=f"t in {tracks}", key="t.fap",
                      classes="text-caption mr-3", style=("{color: t.colour}",))
