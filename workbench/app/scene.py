"""The 3D view of the page: the workspace's render window streamed to the browser.

:class:`SceneView` wraps trame-vtk's remote view (the picture is rendered on
the server, VTK offscreen through EGL, and sent as JPEG images). It sends a
picture when the app asks (:meth:`push`), turns a browser click into render
window pixels for the app, and tells a click from the end of a camera drag.

A picture the app asks for is rendered, read back and JPEG-encoded at once,
on the event loop, and published on the remote view's image topic
(:meth:`SceneView.send_picture`). trame-vtk's own path encodes in a thread
and, finding the JPEG not ready, re-checks 0.5 s later: that wait was most of
the 0.6-0.8 s a slider move took to show (issue 18). Camera drags and resizes
still go through trame-vtk's path.

Flow control: the page tells the server when it shows a picture (a script
watching the view's ``<img>``, the ``picture_shown`` trigger). While a picture
is on its way, a new request only marks the view out of date, and the latest
state is drawn when the page has taken the previous picture; so a page that
cannot keep up gets fewer pictures, never a queue of old ones (playback asks
:attr:`SceneView.busy` before showing the next frame).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

#: JPEG quality of the pictures sent (0-100).
JPEG_QUALITY = 90
#: Pictures of slider moves and playback frames are rendered at this fraction of the view's
#: size (each side), for speed: rendering on the CPU (Mesa llvmpipe) costs by the pixel, and
#: on generic-b a half-size picture takes about 60 % of the CPU time of a full one.
INTERACTIVE_SCALE = 0.5
#: The full-size ("still") picture follows when no interactive one came for this long (s).
STILL_DELAY_S = 0.25
#: A picture not acknowledged by the page after this long (s) is taken as lost.
ACK_TIMEOUT_S = 2.0

#: The page tells the server each time the view shows a new picture.
PICTURE_ACK_JS = """
new MutationObserver((changes) => {
  if (changes.some((c) => c.target.closest && c.target.closest('#view')))
    window.trame.trigger('picture_shown');
}).observe(document.body, {attributes: true, attributeFilter: ['src'], subtree: true});
"""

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


#: The camera toolbar: (view, icon, tooltip); ``front`` is also the reset.
CAMERA_BUTTONS = (
    ("front", "mdi-restore", "reset the camera (front view)"),
    ("side", "mdi-axis-z-rotate-clockwise", "side view"),
    ("three-quarter", "mdi-rotate-3d-variant", "three-quarter view"),
)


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
        #: pictures sent by :meth:`send_picture`
        self.pictures = 0
        self._sent_at: float | None = None  # when the picture on its way was sent
        self._stale = False  # the view changed while a picture was on its way
        self._stale_interactive = False  # ... only by interactive changes
        self._still = None  # the timer of the still picture after interactive ones
        self._patched = None  # the image delivery whose pushes go through send_picture

    def ui(self) -> None:
        """Add the camera toolbar and the view widget (inside the page's main area)."""
        from trame.widgets import client, html
        from trame.widgets import vtk as vtkw
        from trame.widgets import vuetify3 as v3

        self.app.server.trigger("camera")(self.set_camera)
        self.app.server.trigger("picture_shown")(self.picture_shown)
        client.Script(PICTURE_ACK_JS)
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
        self.app.ctrl.view_update = self.widget.update
        self._watch_presses()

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
        """Route trame-vtk's own picture pushes (camera drags, resizes, mouse events) for this
        view through :meth:`send_picture`: its threaded encoder could otherwise publish an
        older picture after a newer one (a click's label drawn, then the picture from the
        mouse-up before it)."""
        own = delivery.push_render

        def push_render(v_id, ignore_animation=False, stale_count=0):
            rw = self.app.ws.plotter.render_window
            if str(v_id) == str(delivery.get_global_id(rw)):
                size = delivery.tracking_views.get(v_id, {}).get("originalSize")
                if size and size[0] > 10 and size[1] > 10 and list(rw.GetSize()) != list(size):
                    rw.SetSize(int(size[0]), int(size[1]))  # the page's view size
                self.send_picture()
                return None
            return own(v_id, ignore_animation, stale_count)

        delivery.push_render = push_render
        self._patched = delivery

    def send_picture(self, scale: float = 1.0) -> bool:
        """Render, encode and publish the picture now; ``False`` when no page listens.

        ``scale`` < 1 renders it smaller (each side), the page stretching it over the
        view (an interactive picture); the window keeps the view's size.
        """
        from vtkmodules.vtkIOImage import vtkJPEGWriter
        from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

        delivery = self._delivery()
        if delivery is None:
            return False
        rw = self.app.ws.plotter.render_window
        view_id = str(delivery.get_global_id(rw))
        t0 = time.perf_counter()
        full = tuple(rw.GetSize()[:2])
        small = tuple(max(16, round(n * scale)) for n in full)
        if scale < 1.0:
            rw.SetSize(*small)
        try:
            rw.Render()
            grab = vtkWindowToImageFilter()
            grab.SetInput(rw)
            grab.ReadFrontBufferOff()
            grab.ShouldRerenderOff()  # just rendered
            grab.Update()
        finally:
            if scale < 1.0:
                rw.SetSize(*full)  # picking and the page's size sync see the view's size
        writer = vtkJPEGWriter()
        writer.SetInputConnection(grab.GetOutputPort())
        writer.WriteToMemoryOn()
        writer.SetQuality(JPEG_QUALITY)
        writer.Write()
        data = memoryview(writer.GetResult()).tobytes()
        size = list(small)
        self.pictures += 1
        self._sent_at = time.monotonic()
        delivery.publish("viewport.image.push.subscription", {
            "image": delivery.addAttachment(data), "format": "jpeg", "id": view_id,
            "global_id": view_id, "stale": False, "mtime": self.pictures, "size": size,
            "memsize": len(data), "localTime": 0,
            "workTime": round(1000 * (time.perf_counter() - t0))})
        return True

    def push(self, new: bool, interactive: bool = False) -> None:
        """Send the current picture (``new``: the plotter was replaced).

        ``interactive`` (a slider move, a playback frame): a smaller picture now
        (:data:`INTERACTIVE_SCALE`), the full-size one once such changes pause for
        :data:`STILL_DELAY_S`.
        """
        if self.widget is None:
            return
        if new:  # the page switches to the new render window through trame-vtk
            self._cancel_still()
            self.widget.replace_view(self.app.ws.plotter.render_window)
            self._watch_presses()
            return
        if self.busy:  # drawn when the page has taken the picture on its way
            self._stale_interactive = interactive and (self._stale_interactive
                                                       or not self._stale)
            self._stale = True
            return
        self._send(interactive)

    def _send(self, interactive: bool) -> None:
        self._cancel_still()
        if not self.send_picture(INTERACTIVE_SCALE if interactive else 1.0):
            self.widget.update()
            return
        if interactive:
            import asyncio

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
        self.push(False)

    @property
    def busy(self) -> bool:
        """Whether a picture is on its way to the page (sent, not shown yet)."""
        if self._sent_at is not None and time.monotonic() - self._sent_at > ACK_TIMEOUT_S:
            self._sent_at = None  # lost (the page went away): do not wait for ever
        return self._sent_at is not None

    def picture_shown(self) -> None:
        """The page shows a new picture: send the latest state if it changed meanwhile."""
        self._sent_at = None
        if self._stale:
            self._stale = False
            self._send(self._stale_interactive)

    def _watch_presses(self) -> None:
        """Note the camera when a mouse button goes down in the current render window (the
        page's mouse events drive the server's interactor)."""
        interactor = self.app.ws.plotter.render_window.GetInteractor()
        if interactor is None or interactor is self._watched:
            return
        self._watched = interactor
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
