"""What the page's *Live stream* panel does without the web: which received frame to show.

A :class:`~workbench.coding.live.LiveReceiver` decodes a live FAP stream in its own thread
and keeps only the newest frame. The panel polls it (:class:`LiveView`); a poll returns the
newest frame when it is one the page has not shown yet, so when drawing a picture takes
longer than a frame period the frames in between are skipped, never queued, and the face
shows the newest received frame (:attr:`LiveView.skipped` counts them). :func:`stats_line`
is what the page prints: the receiver's bit rate, latency and dropped frames.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from workbench.animation.fap import FapFrame
from workbench.coding.live import LiveStats
from workbench.errors import WorkbenchError


def parse_port(text: str | int | None) -> int:
    """A port to listen on, from the page's field (empty or ``0``: a free port).

    Raises
    ------
    WorkbenchError
        Not an integer in 0..65535.
    """
    raw = "" if text is None else str(text).strip()
    if not raw:
        return 0
    try:
        port = int(raw)
    except ValueError:
        raise WorkbenchError(f"port {raw!r}: give a number 0..65535 (0: any free port)") from None
    if not 0 <= port <= 65535:
        raise WorkbenchError(f"port {raw!r}: give a number 0..65535 (0: any free port)")
    return port


@dataclass
class LiveView:
    """The frames of a live receiver that the page shows.

    Parameters
    ----------
    receiver
        A started :class:`~workbench.coding.live.LiveReceiver` (anything with ``latest()``).

    Attributes
    ----------
    shown
        Frames handed out by :meth:`poll`.
    skipped
        Frames received but never shown (a newer one arrived before the page took them).
    started
        ``time.monotonic()`` of the first frame shown (``None`` before).
    draw_ms
        Time the page took to pose, draw and send the last picture (ms; set by the caller).
    """

    receiver: object
    shown: int = 0
    skipped: int = 0
    started: float | None = None
    draw_ms: float | None = None
    _last: FapFrame | None = field(default=None, repr=False)

    def poll(self, received: int | None = None) -> FapFrame | None:
        """The newest frame if the page has not shown it yet, else ``None``.

        Parameters
        ----------
        received
            The receiver's frame count now (:attr:`LiveStats.frames_received`), to count
            the frames skipped since the last one shown.
        """
        frame = self.receiver.latest()
        if frame is None or frame is self._last:
            return None
        self._last = frame
        self.shown += 1
        if received is not None:  # every frame received so far is shown or skipped
            self.skipped = max(0, int(received) - self.shown)
        if self.started is None:
            self.started = time.monotonic()
        return frame

    def shown_fps(self) -> float:
        """Frames shown per second since the first one (0 before two)."""
        if self.started is None or self.shown < 2:
            return 0.0
        return (self.shown - 1) / max(time.monotonic() - self.started, 1e-9)


def stats_line(stats: LiveStats, view: LiveView | None = None) -> dict:
    """The panel's figures, rounded for the page.

    Returns
    -------
    dict
        ``connected``, ``received``, ``dropped`` (lost on the way: sequence gaps and
        frames that could not be decoded), ``kbit_s`` (received bit rate over the
        receiver's window), ``latency_ms`` (receive minus send time of the newest frame;
        on one machine), ``latency_ms_mean``, ``frame`` (its number), ``name``, ``fps``
        (the stream's), and with ``view``: ``shown``, ``skipped``, ``shown_fps`` and
        ``draw_ms``.
    """
    def r1(x):
        return None if x is None else round(float(x), 1)

    out = {"connected": stats.connected, "received": stats.frames_received,
           "dropped": stats.frames_dropped, "kbit_s": round(stats.kbit_s, 2),
           "latency_ms": r1(stats.latency_ms), "latency_ms_mean": r1(stats.latency_ms_mean),
           "frame": stats.last_number, "name": stats.name, "fps": stats.fps}
    if view is not None:
        out.update(shown=view.shown, skipped=view.skipped, shown_fps=round(view.shown_fps(), 1),
                   draw_ms=r1(view.draw_ms))
    return out
