"""The 3D view of the page: the workspace's render window streamed to the browser.

:class:`SceneView` wraps trame-vtk's remote view (the picture is rendered on
the server, VTK offscreen through EGL, and sent as JPEG images). It sends a
picture when the app asks (:meth:`push`), turns a browser click into render
window pixels for the app, and tells a click from the end of a camera drag.

A picture the app asks for is rendered, read back and JPEG-encoded at once,
on the event loop, and published on the workbench's own picture topic
(:meth:`SceneView.send_picture`, :data:`PICTURE_TOPIC`); the page draws it
into a canvas laid over trame-vtk's view (:data:`CANVAS_VIEW_JS`), which
still takes the mouse. trame-vtk's own path encodes in a thread and, finding
the JPEG not ready, re-checks 0.5 s later: that wait was most of the 0.6-0.8 s
a slider move took to show (issue 18). Its pushes for the view (camera drags,
wheel zooms, resizes) are routed through :meth:`SceneView.push` too, a drag's
as interactive pictures.

Flow control: the page tells the server which picture it has drawn (the
``picture_shown`` trigger, with the picture's number). While a picture is on
its way, a new request only marks the view out of date, and the latest state
is drawn when the page has taken the previous picture; so a page that cannot
keep up gets fewer pictures, never a queue of old ones (playback asks
:attr:`SceneView.busy` before showing the next frame). The server knows which
picture the page shows (:attr:`SceneView.shown_tag`).

A picture can also be made without sending it (:meth:`SceneView.make_picture`)
and published later (:meth:`SceneView.publish`): playback renders the next frame
while the page decodes and shows the previous one (``timeline.py``), so a shown
frame costs the longer of the server's and the page's parts, not their sum.
:attr:`SceneView.timing` keeps the last pictures' parts (ms: render, read-back,
JPEG, publish, and until the page showed it), logged at debug level.
"""

from __future__ import annotations

import asyncio
import logging
import statistics
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

#: JPEG quality of the pictures sent (0-100).
JPEG_QUALITY = 90
#: Pictures of slider moves and playback frames are rendered at this fraction of the view's
#: size (each side), for speed: rendering on the CPU (Mesa llvmpipe) costs by the pixel, and
#: on generic-b a half-size picture takes about 60 % of the CPU time of a full one.
INTERACTIVE_SCALE = 0.5
#: The full-size ("still") picture follows when no interactive one came for this long (s).
STILL_DELAY_S = 0.25
#: A picture not acknowledged by the page after this long (s) is taken as lost (the page
#: acknowledged pictures in 50-350 ms on the shared machine; a picture sent before the page
#: listened never is, and the next one waits this long).
ACK_TIMEOUT_S = 1.0

#: Pictures whose parts :attr:`SceneView.timing` keeps.
TIMING_WINDOW = 50

#: The wslink topic the pictures go out on (:meth:`SceneView.publish`), to the page's
#: canvas rather than trame-vtk's own image topic (see :data:`CANVAS_VIEW_JS`).
PICTURE_TOPIC = "facewb.view.picture"

#: The page's side of the view: each picture published on :data:`PICTURE_TOPIC` is decoded
#: off the main thread (``createImageBitmap``) and drawn, stretched to the view's size, into
#: a canvas laid over trame-vtk's view (which still takes the mouse: the canvas lets pointer
#: events through). Headless Chromium without a GPU spent 25 ms of CPU on each new picture
#: set as an ``<img>``'s source and stretched (the image is rastered again, tile by tile),
#: 9 ms drawn into a canvas (docs/web.md, "Speed"). Pictures are drawn in the order sent;
#: each is acknowledged with its number once drawn (the ``picture_shown`` trigger). For
#: scripts and tests, ``window.facewbView`` has the count of pictures drawn (``drawn``), the
#: last one's size in pixels (``size``) and ``listeners``, functions called with it after
#: each picture is drawn.
CANVAS_VIEW_JS = """
(() => {
  const canvas = () => document.getElementById('view-canvas');
  let chain = Promise.resolve(), last = null;
  const fit = (c) => {  // the canvas's pixels follow its size on the page
    const r = c.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * devicePixelRatio));
    const h = Math.max(1, Math.round(r.height * devicePixelRatio));
    if (c.width === w && c.height === h) return false;
    c.width = w; c.height = h;
    return true;
  };
  const paint = (c, bitmap) => c.getContext('2d').drawImage(bitmap, 0, 0, c.width, c.height);
  async function show(msg) {
    const data = msg.image instanceof Blob ? msg.image
      : new Blob([msg.image], {type: 'image/jpeg'});
    const bitmap = await createImageBitmap(data);
    const c = canvas();
    if (!c) { bitmap.close(); return; }
    fit(c);
    paint(c, bitmap);
    if (last) last.close();
    last = bitmap;
    const view = window.facewbView;
    view.drawn += 1;
    view.size = msg.size;
    trigger('picture_shown', [msg.number]);
    for (const f of view.listeners) f(view);
  }
  const session = window.trame.client.getConnection().getSession();
  // straight to the server: trame's trigger() counts each call as "busy", and the busy
  // flag's changes cost the page a state update and a redraw each
  const trigger = (name, args) => session.call('trame.trigger', [name, args, {}])
    .catch((e) => console.warn(name, e));
  window.facewbView = {drawn: 0, size: [0, 0], listeners: []};
  session.subscribe('PICTURE_TOPIC', (args) => {
    const msg = Array.isArray(args) ? args[0] : args;
    chain = chain.then(() => show(msg)).catch((e) => console.warn('view picture:', e));
  });
  const watch = () => {  // the canvas is on the page once Vue has drawn it
    const c = canvas();
    if (!c) { setTimeout(watch, 50); return; }
    fit(c);
    new ResizeObserver(() => {
      if (!fit(c)) return;
      if (last) paint(c, last);  // stretched until the picture of the new size comes
      trigger('view_resized', [c.width, c.height]);
    }).observe(c);
    trigger('view_listening', [c.width, c.height]);
  };
  watch();
})();
""".replace("PICTURE_TOPIC", PICTURE_TOPIC)

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    from workbench.app.server import WorkbenchApp


def click_pixel(event: dict[str, Any], window_size: tuple[int, int]) -> tuple[float, float]:
    """Render-window pixel (from the lower left) of a view click event.

    The browser reports the position in its canvas pixels (``event['size']``
    is the canvas size); the render window may differ in size.
    """
    pos = event.get("position", {})
    size = event.get("size") or window_size
    w, h = window_size
    return (float(pos.get("x", 0)) * w / max(1, size[0]),
            float(pos.get("y", 0)) * h / max(1, size[1]))


def encode_jpeg(image: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """JPEG bytes of an (h, w, 3 or 4) uint8 picture, top row first (the colour channels
    only), at ``quality`` (0-100).

    Pillow's encoder: 1.0 ms for a half-size picture of generic-b against vtkJPEGWriter's
    2.4 ms (2.6 against 6.4 ms at 620x540).
    """
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image[:, :, :3])).save(buf, "JPEG", quality=quality)
    return buf.getvalue()


#: The camera toolbar: (view, icon, tooltip); ``front`` is also the reset.
CAMERA_BUTTONS = (
    ("front", "mdi-restore", "reset the camera (front view)"),
    ("side", "mdi-axis-z-rotate-clockwise", "side view"),
    ("three-quarter", "mdi-rotate-3d-variant", "three-quarter view"),
)


@dataclass
class Picture:
    """A rendered, JPEG-encoded picture of the view (not sent yet).

    Attributes
    ----------
    data
        The JPEG bytes.
    size
        (width, height) in pixels.
    tag
        What the caller says it shows (playback: the frame index); see
        :attr:`SceneView.shown_tag`.
    timing
        How long its parts took (ms): ``render``, ``grab`` (read-back), ``jpeg``;
        :meth:`SceneView.publish` adds ``publish`` and, once the page shows it, ``shown``
        (from the publication).
    """

    data: bytes
    size: tuple[int, int]
    tag: Any = None
    timing: dict[str, float] = field(default_factory=dict)
    sent_at: float | None = None  # time.monotonic() at publication
    number: int = 0  # its place among the pictures sent (1, 2, ...), given at publication


class SceneView:
    """The page's view of :attr:`Workspace.plotter` (element id ``view``).

    Parameters
    ----------
    app
        The page; its workspace holds the plotter drawn here.
    """

    def __init__(self, app: WorkbenchApp) -> None:
        self.app = app
        self.widget = None
        self._press_camera: tuple | None = None  # the camera when a button went down
        self._watched = None  # the interactor watched for presses
        #: pictures sent by :meth:`send_picture` and :meth:`publish`
        self.pictures = 0
        self._in_flight: deque[Picture] = deque()  # sent, not shown yet (oldest first)
        #: the tag of the picture the page shows last (see :class:`Picture`)
        self.shown_tag: Any = None
        #: the last pictures shown, oldest first (their :attr:`Picture.timing`)
        self.timing: deque[dict[str, float]] = deque(maxlen=TIMING_WINDOW)
        #: counts the pushes (:meth:`push`): a picture made ahead is out of date when it
        #: changed since
        self.generation = 0
        self._free = asyncio.Event()  # set when nothing is on its way
        self._free.set()
        #: no full-size picture after interactive ones while set (playback sends it at Pause)
        self.hold_stills = False
        self._stale = False  # the view changed while a picture was on its way
        self._retry = None  # the timer of _retry_now
        self._stale_interactive = False  # ... only by interactive changes
        self._still = None  # the timer of the still picture after interactive ones
        self._patched = None  # the image delivery whose pushes go through push()

    def ui(self) -> None:
        """Add the camera toolbar and the view widget (inside the page's main area)."""
        from trame.widgets import client, html
        from trame.widgets import vtk as vtkw
        from trame.widgets import vuetify3 as v3

        self.app.server.trigger("camera")(self.set_camera)
        self.app.server.trigger("picture_shown")(self.picture_shown)
        self.app.server.trigger("view_listening")(self.view_listening)
        self.app.server.trigger("view_resized")(self.view_resized)
        with html.Div(id="camera-toolbar", classes="wb-overlay d-flex bg-surface rounded",
                      style="position: absolute; top: 8px; right: 8px; z-index: 7; "
                            "opacity: 0.9;"):
            for view, icon, title in CAMERA_BUTTONS:
                v3.VBtn(icon=icon, size="small", variant="text", title=title,
                        id=f"camera-{view}", click=f"trigger('camera', ['{view}'])")

        self.widget = vtkw.VtkRemoteView(
            self.app.ws.plotter.render_window,
            ref="view",
            interactive_ratio=1,
            still_quality=95,
            picking_modes=("['click']",),
            click=(self.on_click, "[$event]"),
            id="view",
            style="width: 100%; height: 100%;",
        )
        html.Canvas(id="view-canvas", style="position: absolute; left: 0; top: 0; "
                    "width: 100%; height: 100%; pointer-events: none; z-index: 1;")
        client.Script(CANVAS_VIEW_JS)
        self.app.ctrl.view_update = self.widget.update
        self._watch_presses()

    def view_listening(self, width: int = 0, height: int = 0) -> None:
        """The page's canvas (``width`` x ``height`` pixels) listens for pictures: send it
        the current one (full size)."""
        self._in_flight.clear()  # sent before it listened: never shown
        self._free.set()
        self._stale = False
        self._set_size(width, height)
        self.push(False)

    def view_resized(self, width: int, height: int) -> None:
        """The page's view is now ``width`` x ``height`` pixels: draw the picture at that size.

        The page says so itself: trame-vtk's client sends the view's size only while its
        own image stream gets pictures, which now go to the canvas."""
        if self._set_size(width, height):
            self.push(False)

    def _set_size(self, width, height) -> bool:
        """Give the render window the page's view size; whether it changed."""
        try:
            size = [int(width), int(height)]
        except (TypeError, ValueError):
            return False
        rw = self.app.ws.plotter.render_window
        if min(size) <= 10 or list(rw.GetSize()[:2]) == size:
            return False
        rw.SetSize(*size)
        delivery = self._delivery()
        if delivery is not None:  # trame-vtk's own pushes (camera drags) keep this size
            view = delivery.tracking_views.get(str(delivery.get_global_id(rw)))
            if view is not None:
                view["originalSize"] = size
        return True

    def _delivery(self):
        """trame-vtk's image delivery protocol (``None`` before a browser connected)."""
        from trame_vtk.modules.vtk.protocols import vtkWebPublishImageDelivery

        protocol = self.app.server.protocol
        if protocol is None:
            return None
        delivery = next((p for p in protocol.getLinkProtocols()
                         if isinstance(p, vtkWebPublishImageDelivery)), None)
        if delivery is not None and delivery is not self._patched:
            self._take_over(delivery)
        return delivery

    def _take_over(self, delivery) -> None:
        """Route trame-vtk's own picture pushes (camera drags, wheel zooms, resizes) for this
        view through :meth:`push`: flow-controlled like the app's own pictures, and, while
        the mouse drives the camera, interactive ones (smaller, the coarse twins, the
        full-size picture once the camera rests). Pushed at once, each of a drag's mouse
        events drew a full-size picture, and the server fell 2 s behind the mouse; its
        threaded encoder could also publish an older picture after a newer one (a click's
        label drawn, then the picture from the mouse-up before it)."""
        own = delivery.push_render

        def push_render(v_id, ignore_animation=False, stale_count=0):
            rw = self.app.ws.plotter.render_window
            if str(v_id) == str(delivery.get_global_id(rw)):
                size = delivery.tracking_views.get(v_id, {}).get("originalSize")
                if size and size[0] > 10 and size[1] > 10 and list(rw.GetSize()) != list(size):
                    rw.SetSize(int(size[0]), int(size[1]))  # the page's view size
                # between a press and its release (trame-vtk's "animation" of the view)
                self.push(False, interactive=bool(delivery.views_in_animations))
                return None
            return own(v_id, ignore_animation, stale_count)

        delivery.push_render = push_render
        self._patched = delivery

    def send_picture(self, scale: float = 1.0, tag: Any = None) -> bool:
        """Render, encode and publish the picture now; ``False`` when no page listens.

        ``scale`` < 1 renders it smaller (each side), the page stretching it over the
        view (an interactive picture); the window keeps the view's size. ``tag``: see
        :class:`Picture`.
        """
        picture = self.make_picture(scale, tag)
        return picture is not None and self.publish(picture)

    def make_picture(self, scale: float = 1.0, tag: Any = None) -> Picture | None:
        """Render and encode the view's picture without sending it (``None``: no page).

        Parameters
        ----------
        scale
            Fraction of the view's size (each side) to render at.
        tag
            What it shows, for :attr:`shown_tag`.
        """
        from workbench.view.render import window_pixels

        if self._delivery() is None:
            return None
        rw = self.app.ws.plotter.render_window
        t0 = time.perf_counter()
        full = tuple(rw.GetSize()[:2])
        small = tuple(max(16, round(n * scale)) for n in full)
        if scale < 1.0:
            rw.SetSize(*small)
        try:
            with self.app.ws.drawn_coarse(scale < 1.0):  # interactive: the coarse twins
                rw.Render()
            t1 = time.perf_counter()
            pixels = window_pixels(rw)
        finally:
            if scale < 1.0:
                rw.SetSize(*full)  # picking and the page's size sync see the view's size
        t2 = time.perf_counter()
        data = encode_jpeg(pixels)
        t3 = time.perf_counter()
        return Picture(data, small, tag, {"render": 1000 * (t1 - t0), "grab": 1000 * (t2 - t1),
                                          "jpeg": 1000 * (t3 - t2)})

    def publish(self, picture: Picture) -> bool:
        """Send a picture made by :meth:`make_picture` to the page (``False``: no page)."""
        delivery = self._delivery()
        if delivery is None:
            return False
        t0 = time.perf_counter()
        self.pictures += 1
        picture.number = self.pictures
        delivery.publish(PICTURE_TOPIC, {
            "image": delivery.addAttachment(picture.data), "size": list(picture.size),
            "number": picture.number})
        picture.timing["publish"] = 1000 * (time.perf_counter() - t0)
        picture.sent_at = time.monotonic()
        self._in_flight.append(picture)
        self._free.clear()
        return True

    def push(self, new: bool, interactive: bool = False) -> None:
        """Send the current picture (``new``: the plotter was replaced).

        ``interactive`` (a slider move, a playback frame): a smaller picture now
        (:data:`INTERACTIVE_SCALE`), the full-size one once such changes pause for
        :data:`STILL_DELAY_S`.
        """
        if self.widget is None:
            return
        self.generation += 1
        if new:  # the page switches to the new render window through trame-vtk
            self._cancel_still()
            self._in_flight.clear()  # pictures of the old window: the page drops them
            self._free.set()
            self._stale = False
            self.widget.replace_view(self.app.ws.plotter.render_window)
            self._watch_presses()
            return
        if self.busy:  # drawn when the page has taken the picture on its way
            self._stale_interactive = interactive and (self._stale_interactive
                                                       or not self._stale)
            self._stale = True
            self._retry_later()
            return
        self._send(interactive)

    def _retry_later(self) -> None:
        """Send the out-of-date picture once the pictures on their way are taken as lost, if
        the page never acknowledges them (no acknowledgement would send it)."""
        if self._retry is not None or not self._in_flight:
            return
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            return
        wait = self._in_flight[0].sent_at + ACK_TIMEOUT_S - time.monotonic()
        self._retry = loop.call_later(max(0.0, wait) + 0.01, self._retry_now)

    def _retry_now(self) -> None:
        self._retry = None
        if self.busy:
            self._retry_later()
        elif self._stale:
            self._stale = False
            self._send(self._stale_interactive)

    def _send(self, interactive: bool) -> None:
        self._cancel_still()
        if not self.send_picture(INTERACTIVE_SCALE if interactive else 1.0):
            self.widget.update()
            return
        if interactive:
            self._still_later()

    def publish_interactive(self, picture: Picture) -> bool:
        """Publish an interactive picture made by :meth:`make_picture` (a playback frame):
        the full-size picture follows when none comes for :data:`STILL_DELAY_S`."""
        self._cancel_still()
        if not self.publish(picture):
            return False
        self._still_later()
        return True

    def _still_later(self) -> None:
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # no event loop (a script): nothing would send it later
            return
        self._still = loop.call_later(STILL_DELAY_S, self._send_still)

    def _cancel_still(self) -> None:
        if self._still is not None:
            self._still.cancel()
            self._still = None

    def _send_still(self) -> None:
        self._still = None
        if not self.hold_stills:
            self.push(False)

    @property
    def busy(self) -> bool:
        """Whether a picture is on its way to the page (sent, not shown yet)."""
        now = time.monotonic()
        while self._in_flight and now - self._in_flight[0].sent_at > ACK_TIMEOUT_S:
            self._in_flight.popleft()  # lost (the page went away): do not wait for ever
        if not self._in_flight:
            self._free.set()
        return bool(self._in_flight)

    def expected_free(self) -> float:
        """When (``time.monotonic()``) the page should have shown the pictures on their way:
        the last one's publication plus the median time pictures took to be shown."""
        if not self._in_flight:
            return time.monotonic()
        shown = [t["shown"] for t in self.timing if "shown" in t]
        return self._in_flight[-1].sent_at + (statistics.median(shown) / 1000 if shown else 0.0)

    async def until_free(self, timeout: float) -> None:
        """Wait until no picture is on its way, at most ``timeout`` seconds."""
        if self.busy:
            try:
                await asyncio.wait_for(self._free.wait(), max(0.0, timeout))
            except TimeoutError:
                pass

    def picture_shown(self, number: int | None = None) -> None:
        """The page drew picture ``number`` (see :attr:`Picture.number`): it and the pictures
        sent before it are off their way; send the latest state if it changed meanwhile."""
        now = time.monotonic()
        try:
            number = int(number)
        except (TypeError, ValueError):  # not one of ours: the oldest on its way
            number = self._in_flight[0].number if self._in_flight else 0
        while self._in_flight and self._in_flight[0].number <= number:
            picture = self._in_flight.popleft()
            if picture.number < number:
                continue  # replaced before the page drew it (or never reached it)
            picture.timing["shown"] = 1000 * (now - picture.sent_at)
            self.shown_tag = picture.tag
            self.timing.append(picture.timing)
            log.debug("picture %s shown: %s", picture.tag, " ".join(
                f"{k} {v:.1f}" for k, v in picture.timing.items()))
        if self._in_flight:
            return
        self._free.set()
        if self._stale:
            self._stale = False
            self._send(self._stale_interactive)

    def timing_summary(self) -> dict[str, float]:
        """The median of each part of :attr:`timing` (ms, rounded to 0.1)."""
        parts: dict[str, list[float]] = {}
        for t in self.timing:
            for k, v in t.items():
                parts.setdefault(k, []).append(v)
        return {k: round(statistics.median(v), 1) for k, v in parts.items()}

    def _watch_presses(self) -> None:
        """Note the camera when a mouse button goes down in the current render window (the
        page's mouse events drive the server's interactor)."""
        interactor = self.app.ws.plotter.render_window.GetInteractor()
        if interactor is None or interactor is self._watched:
            return
        self._watched = interactor
        # the interactor style would draw a full-size picture on every mouse event of a
        # drag; the pictures the page gets are drawn by push() (see _take_over)
        interactor.EnableRenderOff()
        for event in ("LeftButtonPressEvent", "RightButtonPressEvent",
                      "MiddleButtonPressEvent"):
            interactor.AddObserver(event, self._on_press, 1.0)

    def _on_press(self, *_) -> None:
        self._press_camera = self._camera()

    def _camera(self) -> tuple:
        cam = self.app.ws.plotter.camera
        return (*cam.position, *cam.focal_point, *cam.up, cam.view_angle)

    def set_camera(self, view: str) -> None:
        """A camera preset from the toolbar."""
        try:
            self.app.ws.set_camera(view)
        except Exception as exc:
            self.app.fail(exc)
            return
        self.push(False)

    def on_click(self, event: dict | None) -> None:
        """A click on the view: passed to the app as render-window pixels, unless it ended
        a drag that turned the camera (the camera differs from when the button went down;
        a wheel zoom or a camera reset before the press does not count)."""
        moved = self._press_camera is not None and self._camera() != self._press_camera
        self._press_camera = None
        if moved or not event:
            return
        ws = self.app.ws
        x, y = click_pixel(event, ws.plotter.window_size)
        self.app.view_clicked(x, y)
