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
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

#: JPEG quality of the pictures sent (0-100).
JPEG_QUALITY = 90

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
        self._last_camera: tuple | None = None
        #: pictures sent by :meth:`send_picture`
        self.pictures = 0

    def ui(self) -> None:
        """Add the view widget (inside the page's main area)."""
        from trame.widgets import vtk as vtkw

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

    def _delivery(self):
        """trame-vtk's image delivery protocol (``None`` before a browser connected)."""
        from trame_vtk.modules.vtk.protocols import vtkWebPublishImageDelivery

        protocol = self.app.server.protocol
        if protocol is None:
            return None
        return next((p for p in protocol.getLinkProtocols()
                     if isinstance(p, vtkWebPublishImageDelivery)), None)

    def send_picture(self) -> bool:
        """Render, encode and publish the picture now; ``False`` when no page listens."""
        from vtkmodules.vtkIOImage import vtkJPEGWriter
        from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

        delivery = self._delivery()
        if delivery is None:
            return False
        rw = self.app.ws.plotter.render_window
        view_id = str(delivery.get_global_id(rw))
        t0 = time.perf_counter()
        rw.Render()
        grab = vtkWindowToImageFilter()
        grab.SetInput(rw)
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()  # just rendered
        grab.Update()
        writer = vtkJPEGWriter()
        writer.SetInputConnection(grab.GetOutputPort())
        writer.WriteToMemoryOn()
        writer.SetQuality(JPEG_QUALITY)
        writer.Write()
        data = memoryview(writer.GetResult()).tobytes()
        size = list(rw.GetSize()[:2])
        self.pictures += 1
        delivery.publish("viewport.image.push.subscription", {
            "image": delivery.addAttachment(data), "format": "jpeg", "id": view_id,
            "global_id": view_id, "stale": False, "mtime": self.pictures, "size": size,
            "memsize": len(data), "localTime": 0,
            "workTime": round(1000 * (time.perf_counter() - t0))})
        return True

    def push(self, new: bool) -> None:
        """Send the current picture (``new``: the plotter was replaced)."""
        if self.widget is None:
            return
        if new:  # the page switches to the new render window through trame-vtk
            self.widget.replace_view(self.app.ws.plotter.render_window)
        if not self.send_picture():
            self.widget.update()

    def on_click(self, event: dict | None) -> None:
        """A click on the view: passed to the app as render-window pixels, unless it ended
        a drag that turned the camera."""
        ws = self.app.ws
        cam = tuple(ws.plotter.camera.position)
        moved = self._last_camera is not None and cam != self._last_camera
        self._last_camera = cam
        if moved or not event:
            return
        x, y = click_pixel(event, ws.plotter.window_size)
        self.app.view_clicked(x, y)
