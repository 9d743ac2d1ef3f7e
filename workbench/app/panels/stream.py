"""The *Live stream* panel: the page receives a live FAP stream and the face follows it.

Listen opens a WebSocket endpoint on loopback (:class:`~workbench.coding.live.LiveReceiver`,
decoding in its own thread) and prints the command that streams into it
(``facewb stream send FILE --to ws://127.0.0.1:PORT/``). A poll loop on the page's event
loop shows the newest received frame at each tick (:class:`~workbench.app.streaming.LiveView`:
frames that arrive while a picture is drawn are skipped, never queued) and the figures: the
received bit rate, the latency (receive minus send time, one machine), dropped frames
(lost on the way) and frames skipped by the page.
"""

from __future__ import annotations

import asyncio
import time

from workbench.app import keys
from workbench.app.panel import Panel
from workbench.app.speaking import frame_faps
from workbench.app.streaming import LiveView, parse_port, stats_line
from workbench.app.workspace import RigNotReady
from workbench.errors import WorkbenchError

#: The panel's state variables.
PORT, LISTENING, URL = "stream_port", "stream_listening", "stream_url"
STATS, BUSY = "stream_stats", "stream_busy"
#: Poll period (s): twice a 25 fps stream's rate, so a frame waits at most half a period.
POLL_S = 0.02
#: How often the figures are sent to the page (s).
STATS_S = 0.25
#: Where the receiver listens: loopback only (the stream carries no token).
HOST = "127.0.0.1"


class StreamPanel(Panel):
    """Listen for a live FAP stream and animate the face with it."""

    name = "stream"
    title = "Live stream"
    icon = "mdi-access-point-network"
    side = "left"
    open = False

    def __init__(self, app) -> None:
        super().__init__(app)
        self.receiver = None
        self.view: LiveView | None = None
        self._session = 0  # which Listen the running poll loop belongs to

    def bind(self) -> None:
        s = self.state
        s[PORT] = "0"
        s[LISTENING] = False
        s[BUSY] = False
        s[URL] = ""
        s[STATS] = None
        self.ctrl.stream_listen = self.listen
        self.ctrl.stream_stop = self.stop

    # -- handlers ----------------------------------------------------------------------
    def listen(self) -> None:
        """Open the endpoint (in a worker thread: the decoder's first load takes a second)."""
        asyncio.ensure_future(self._listen())

    async def _listen(self) -> None:
        from workbench.coding.live import LiveReceiver

        s = self.state
        try:
            port = parse_port(s[PORT])
        except WorkbenchError as exc:
            self.fail(exc)
            return
        self.stop()
        with s:
            s[BUSY] = True
        rx = LiveReceiver(HOST, port)
        try:
            await asyncio.get_running_loop().run_in_executor(None, rx.start)
        except Exception as exc:  # port in use, ...: one line in the page
            with s:
                s[BUSY] = False
                self.fail(exc)
            return
        self.receiver, self.view = rx, LiveView(rx)
        self._session += 1
        with s:
            s[BUSY] = False
            s[LISTENING] = True
            s[URL] = rx.url
            s[STATS] = stats_line(rx.stats(), self.view)
            s[keys.PLAYING] = False  # the timeline's playback would fight over the face
            self.app.clear_error()
        asyncio.ensure_future(self._follow(self._session))

    def stop(self) -> None:
        """Close the endpoint (the face keeps the last frame shown)."""
        rx, self.receiver = self.receiver, None
        self._session += 1
        if rx is not None:
            rx.stop()
        self.state[LISTENING] = False

    async def _follow(self, session: int) -> None:
        """Show the newest frame at each tick while this Listen lasts."""
        s = self.state
        last_stats = 0.0
        while self._session == session and self.receiver is not None:
            stats = self.receiver.stats()
            frame = self.view.poll(stats.frames_received)
            now = time.monotonic()
            if frame is not None or now - last_stats >= STATS_S:
                with s:
                    if frame is not None:
                        t = time.perf_counter()
                        self.show(frame)
                        self.view.draw_ms = 1e3 * (time.perf_counter() - t)
                    s[STATS] = stats_line(stats, self.view)
                last_stats = now
            await asyncio.sleep(POLL_S)

    def show(self, frame) -> None:
        """Pose the face with a received frame and send the picture."""
        try:
            self.ws.set_faps(frame_faps(frame), frame.viseme, frame.expression)
        except RigNotReady:  # the page's indicator says so; a later frame is shown then
            return
        except WorkbenchError as exc:
            self.fail(exc)
            return
        self.app.push(interactive=True)  # a played frame: see WorkbenchApp.push
        self.app.frame_changed()

    # -- widgets --------------------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        st = STATS
        with html.Div(classes="d-flex align-center"):
            v3.VTextField(v_model=(PORT,), label="Port (0: any free one)", density="compact",
                          hide_details=True, disabled=(LISTENING,), id="stream-port",
                          classes="mr-2")
            v3.VBtn("Listen", v_if=f"!{LISTENING}", prepend_icon="mdi-access-point",
                    click=self.ctrl.stream_listen, loading=(BUSY,), variant="tonal",
                    id="stream-listen")
            v3.VBtn("Stop", v_else=True, prepend_icon="mdi-stop", click=self.ctrl.stream_stop,
                    variant="tonal", id="stream-stop")
        with html.Div(v_if=LISTENING, classes="text-caption mt-2", id="stream-url"):
            html.Div("Send a stream here:")
            html.Code(f"facewb stream send FILE --to {{{{ {URL} }}}}",
                      style="word-break: break-all;")
        with html.Div(v_if=st, classes="text-caption mt-2", id="stream-stats"):
            html.Div(f"{{{{ {st}.connected ? 'sender connected' : 'no sender' }}}}"
                     f"{{{{ {st}.name ? ' · ' + {st}.name : '' }}}}"
                     f"{{{{ {st}.fps ? ' at ' + {st}.fps + ' fps' : '' }}}}",
                     id="stream-sender")
            html.Div(f"{{{{ {st}.kbit_s }}}} kbit/s · latency {{{{ {st}.latency_ms ?? '–' }}}} ms "
                     f"(mean {{{{ {st}.latency_ms_mean ?? '–' }}}})", id="stream-rate")
            html.Div(f"received <span id='stream-received'>{{{{ {st}.received }}}}</span>, "
                     f"dropped <span id='stream-dropped'>{{{{ {st}.dropped }}}}</span>, "
                     f"shown <span id='stream-shown'>{{{{ {st}.shown }}}}</span> "
                     f"({{{{ {st}.shown_fps }}}} frames/s), skipped "
                     f"<span id='stream-skipped'>{{{{ {st}.skipped }}}}</span>")
            html.Div(f"frame <span id='stream-frame'>{{{{ {st}.frame ?? '–' }}}}</span>"
                     f" · picture drawn and sent in {{{{ {st}.draw_ms ?? '–' }}}} ms")
