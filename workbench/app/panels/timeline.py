"""The *Timeline* panel: a ``.fap`` file loaded, played, stepped and scrubbed.

Playback keeps wall-clock time: the frame due at the time elapsed since Play
is shown, so frames the server and page cannot take in time are skipped, never
queued. One picture is on its way to the page at a time; while it is, the next
frame is posed, rendered and encoded (the frame due when the page should have
shown the one on its way, :meth:`SceneView.expected_free`) and held, then sent
the moment the page shows the last one (:meth:`TimelinePanel._play`): a shown
frame costs the longer of the server's part and the page's, not their sum. The
page's frame number changes with the picture sent; a frame held at Pause is
dropped and the workspace goes back to the frame on screen, so Pause stops on
it. The bar under the frame slider draws the
file's FAP tracks (:func:`fap_tracks`). Space toggles play / pause when no
text field has focus (a page-wide key handler).
"""

from __future__ import annotations

import asyncio
import statistics
import time
from dataclasses import dataclass

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import FIRST_LOW_LEVEL, FapFrame
from workbench.app import keys
from workbench.app.panel import Panel, upload_content, upload_list
from workbench.app.scene import INTERACTIVE_SCALE, Picture
from workbench.app.workspace import RigNotReady
from workbench.errors import WorkbenchError

#: A frame made ahead is still sent when the clock has passed it by at most this many
#: frames (made again, it would be later still); older, it is dropped.
MAX_LATE_FRAMES = 1
#: Render the next frame while the page shows the last one (see the module's docstring).
RENDER_AHEAD = True
#: A frame is made for at most this many frames after the one due now.
MAX_AHEAD_FRAMES = 2
#: While playing, the page's frame number, slider, track cursor and FAP sliders follow
#: the pictures at most this often (s); at Pause they show the frame on screen. In headless
#: Chromium without a GPU each such update cost the page about 60 ms of CPU, twice a
#: picture's (docs/web.md, "Speed").
PAGE_UPDATE_S = 0.5

#: The state key of the last playback's frames, set at Pause (no widget shows it: tests and
#: scripts read it): ``{"fps", "first", "frames": [[tick, index, seconds since Play], ...]}``
#: for each frame sent, at most :data:`PLAY_LOG_LENGTH` (the first ones).
PLAY_LOG = "play_log"
PLAY_LOG_LENGTH = 2000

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


@dataclass(frozen=True)
class _Ahead:
    """A frame's picture made before it is sent: the tick (frames since Play) it is due at,
    the frame index, the picture, and :attr:`SceneView.generation` when it was made."""

    tick: int
    index: int
    picture: Picture
    generation: int


class TimelinePanel(Panel):
    """Load a ``.fap`` file; play / pause, step and scrub its frames."""

    name = "timeline"
    title = "Timeline"
    icon = "mdi-filmstrip"
    side = "bottom"

    def __init__(self, app) -> None:
        super().__init__(app)
        self._playback = 0  # which Play the running loop belongs to (a later one ends it)
        self._ahead: _Ahead | None = None  # the next frame, made while the last is on its way
        self._shown = 0  # the frame whose picture was sent last
        self._page_updated = 0.0  # when playback last updated the page's frame number
        self._stats: dict | None = None  # the playback's counts, as of the last frame sent
        self._log: dict = {}  # PLAY_LOG of the running playback
        self._t0 = 0.0  # when it started (time.monotonic())
        self._made = 0  # frames it made (some dropped: made too late, or out of date)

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
        s[PLAY_LOG] = None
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
        self._playback += 1  # the running loop ends; a frame it made ahead is dropped
        self._ahead = None
        self.app.scene.hold_stills = False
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

    def show_frame(self, interactive: bool = False, send: bool = True) -> None:
        """Show the workspace's current frame: the picture, the labels, the sliders
        (``interactive``: scrubbing, stepping or playing, see :meth:`WorkbenchApp.push`;
        ``send=False``: the picture is sent already)."""
        ws = self.ws
        self.state[keys.FRAME_INDEX] = ws.frame_index
        self.state[keys.FRAME_NUMBER] = ws.timeline.frames[ws.frame_index].number
        if send:
            self.app.push(interactive)
        else:
            self.state[keys.RENDER_COUNT] += 1  # as WorkbenchApp.push does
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
        """Show the frame due by the wall clock until paused (or replaced).

        The next frame is made (posed, rendered, encoded) as soon as the last one is sent:
        the frame due when it can be shown (made, and the picture on its way shown), held
        until then, and sent when the page has shown the last one; made too late, it is
        dropped and the frame due then is made instead.
        """
        ws, s, scene = self.ws, self.state, self.app.scene
        tl = ws.timeline
        n, period = len(tl.frames), 1.0 / tl.fps
        first, t0 = ws.frame_index, time.monotonic()
        self._shown, self._ahead, self._stats = ws.frame_index, None, None
        self._log = {"fps": tl.fps, "first": first, "frames": []}
        self._t0, self._made = t0, 0
        last = 0  # the tick (frames since Play) of the last frame sent
        shown = skipped = 0
        scene.hold_stills = True  # a full-size picture only at Pause
        try:
            while s[keys.PLAYING] and ws.timeline is tl and self._playback == playback:
                now = time.monotonic()
                tick = int((now - t0) / period)
                ahead = self._ahead
                if ahead is not None and (ahead.generation != scene.generation
                                          or ahead.tick < tick - MAX_LATE_FRAMES):
                    ahead = self._ahead = None  # something else was drawn since, or too late
                try:
                    if ahead is None and not ws.draws_in_place:  # a plugin's layer: the usual way
                        target = (first + tick) % n
                        if not scene.busy and (target != self._shown or not ws.use_timeline):
                            ws.set_frame(target)
                            with s:
                                self.show_frame(interactive=True)
                            self._shown = target
                            skipped += max(0, tick - last - 1)
                            shown, last = shown + 1, tick
                            if len(self._log["frames"]) < PLAY_LOG_LENGTH:
                                self._log["frames"].append([tick, target, round(now - t0, 4)])
                    elif ahead is None and (RENDER_AHEAD or not scene.busy):
                        # due when it is made and the page has shown the picture on its way
                        made_at = now + self._make_estimate()
                        due = int((max(made_at, scene.expected_free()) - t0) / period)
                        due = max(last + 1, min(due, tick + MAX_AHEAD_FRAMES))
                        self._ahead = self._make(due, (first + due) % n)
                        if self._ahead is not None:
                            continue  # making it took time: look at the clock again
                    elif ahead is not None and not scene.busy and ahead.tick <= tick:
                        self._ahead = None
                        gap = max(0, ahead.tick - last - 1)  # frames skipped before it
                        stats = {"shown": shown + 1, "skipped": skipped + gap, "made": self._made,
                                 "fps": round((shown + 1) / max(time.monotonic() - t0, period), 1),
                                 "ms": scene.timing_summary()}
                        if self._send(ahead, stats):
                            shown, skipped, last = stats["shown"], stats["skipped"], ahead.tick
                            continue
                except RigNotReady:  # the playback waits for the rig
                    self._ahead = None
                    first, t0, last = ws.frame_index, time.monotonic(), 0
                    self._log, self._t0 = {"fps": tl.fps, "first": first, "frames": []}, t0
                except WorkbenchError as exc:
                    self.fail(exc)
                    s[keys.PLAYING] = False
                    s.flush()
                    break
                now = time.monotonic()
                if self._ahead is None:  # the next tick
                    wake = t0 + (int((now - t0) / period) + 1) * period
                elif scene.busy:  # until the page shows the last picture, or the held one is late
                    wake = t0 + (self._ahead.tick + MAX_LATE_FRAMES + 1) * period
                else:  # until the held frame is due
                    wake = t0 + self._ahead.tick * period
                if scene.busy:
                    await scene.until_free(wake - now)
                else:
                    await asyncio.sleep(max(0.001, wake - now))
        finally:  # not ended by Pause or a new file (they stop it): an error, the sliders
            if self._playback == playback:
                self._stop(tl)

    def _make_estimate(self) -> float:
        """How long making a frame's picture takes (s): the median of the last frames'."""
        made = [t["pose"] + t["render"] + t["grab"] + t["jpeg"]
                for t in self.app.scene.timing if "pose" in t]
        return statistics.median(made) / 1000 if made else 0.04

    def _make(self, tick: int, index: int) -> _Ahead | None:
        """Pose frame ``index`` and make its interactive picture, not sent (``None``: no
        page listens)."""
        ws, scene = self.ws, self.app.scene
        t0 = time.perf_counter()
        self._made += 1
        ws.set_frame(index)
        ws.draw()  # in place: the mesh points moved
        pose = 1000 * (time.perf_counter() - t0)
        picture = scene.make_picture(INTERACTIVE_SCALE, tag=index)
        if picture is None:
            return None
        picture.timing = {"pose": pose, **picture.timing}
        return _Ahead(tick, index, picture, scene.generation)

    def _send(self, ahead: _Ahead, stats: dict) -> bool:
        """Send a made frame; the page's frame number, slider, track cursor, FAP sliders
        and ``stats`` follow at most every :data:`PAGE_UPDATE_S` (and at Pause)."""
        if self.ws.frame_index != ahead.index:  # e.g. made again since: pose it back
            self.ws.set_frame(ahead.index)
            self.ws.draw()
        if not self.app.scene.publish_interactive(ahead.picture):
            return False
        self._shown, self._stats = ahead.index, stats
        now = time.monotonic()
        if len(self._log["frames"]) < PLAY_LOG_LENGTH:
            self._log["frames"].append([ahead.tick, ahead.index, round(now - self._t0, 4)])
        if now - self._page_updated >= PAGE_UPDATE_S:
            self._page_updated = now
            s = self.state
            with s:  # at once, while the workspace is on this frame (the sliders' handlers)
                s[keys.PLAY_STATS] = stats
                self.show_frame(interactive=True, send=False)
        return True

    def _stop(self, tl) -> None:
        """The playback of timeline ``tl`` ended: a frame made ahead is dropped, the workspace
        goes back to the frame on screen, whose full-size picture follows."""
        self._ahead = None
        self.app.scene.hold_stills = False
        ws = self.ws
        if ws.timeline is not tl or not ws.use_timeline:
            return  # a new file, or the sliders: they draw their own picture
        if ws.frame_index != self._shown:
            try:
                ws.set_frame(self._shown)
            except WorkbenchError:
                return
        with self.state:
            if self._stats is not None:
                self.state[keys.PLAY_STATS] = self._stats
            self.state[PLAY_LOG] = self._log
            self.show_frame()  # full size

    def toggle_play(self) -> None:
        if self.ws.timeline is None:
            self.fail(WorkbenchError("no .fap file loaded: upload one first"))
            return
        playing = not self.state[keys.PLAYING]
        self.state[keys.PLAYING] = playing
        self._playback += 1  # ends the running loop
        if playing:
            asyncio.ensure_future(self._play(self._playback))
        else:  # at once, not when the loop next wakes
            self._stop(self.ws.timeline)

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
