"""Animation frames drawn on a second core: a renderer in a worker process.

Mesa's llvmpipe rasterises on several threads, but much of a frame is serial (the
normals, the vertex buffers, the driver's set-up, the read-back), so one renderer leaves
a core idle for a good part of each frame. :class:`FrameWorker` runs a second, identical
renderer in a child process (``python -m workbench.view.renderpool``: a fresh
interpreter, so it inherits no GL or thread state, and it never re-runs the caller's
script as :mod:`multiprocessing`'s spawn would). The caller renders frames itself and
gives one to the worker whenever the worker can take it; both draw with
:func:`workbench.view.render.frame_scene`, so the frames are the same in any mix. The
caller poses every frame (a fraction of a millisecond) and sends the positions, so a bad
frame fails in the caller as it would without a worker.

The worker starts in the background while the caller renders, so a short animation never
waits for it; if it fails, the frames it held come back to the caller to draw.

Messages both ways are pickles, each preceded by its length (8 bytes, little-endian),
over the child's stdin and stdout.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import subprocess
import sys
from typing import IO, Any

import numpy as np

#: Frames the worker may hold at once (one drawing, one waiting: it never idles).
DEPTH = 2


def _send(stream: IO[bytes], obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(len(data).to_bytes(8, "little") + data)
    stream.flush()


def _read_exactly(stream: IO[bytes], n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        chunk = stream.read(n - got)
        if not chunk:
            raise EOFError("the other end closed the pipe")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _receive(stream: IO[bytes]) -> Any:
    n = int.from_bytes(_read_exactly(stream, 8), "little")
    return pickle.loads(_read_exactly(stream, n))


class FrameWorker:
    """A second renderer in a child process.

    Parameters
    ----------
    model
        The :class:`workbench.model.FaceModel` drawn (sent to the worker once).
    scene
        Keyword arguments of :func:`workbench.view.render.frame_scene` (size, view,
        antialias).
    """

    def __init__(self, model, scene: dict[str, Any]) -> None:
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "workbench.view.renderpool"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            bufsize=0, start_new_session=True)  # Ctrl-C is the caller's to handle
        self._ready = False
        self._dead = False
        self.held: dict[int, dict[str, np.ndarray]] = {}  # frame number -> its pose
        try:
            _send(self._proc.stdin, (model, scene))
        except OSError:
            self._dead = True

    @property
    def dead(self) -> bool:
        """Whether the worker has stopped (it takes no more frames)."""
        return self._dead

    def can_take(self) -> bool:
        """Whether the worker is up and holds fewer than :data:`DEPTH` frames."""
        if not self._ready and not self._dead and self._readable():
            self._take(self._next())
        return self._ready and not self._dead and len(self.held) < DEPTH

    def submit(self, k: int, posed: dict[str, np.ndarray]) -> None:
        """Give the worker frame number ``k``: vertex positions by part name."""
        self.held[k] = posed
        try:
            _send(self._proc.stdin, (k, posed))
        except OSError:
            self._dead = True

    def collect(self, block: bool = False) -> dict[int, np.ndarray]:
        """Images the worker has finished, by frame number (waits for one if ``block``)."""
        done: dict[int, np.ndarray] = {}
        while self.held and not self._dead and (self._readable() or (block and not done)):
            msg = self._next()
            if msg is not None and msg[0] == "image":
                self.held.pop(msg[1], None)
                done[msg[1]] = msg[2]
            else:
                self._take(msg)
        return done

    def orphans(self) -> dict[int, dict[str, np.ndarray]]:
        """Poses a stopped worker still held (for the caller to draw)."""
        if not self._dead:
            return {}
        held, self.held = self.held, {}
        return held

    def close(self) -> None:
        """Stop the worker and reap it."""
        try:
            _send(self._proc.stdin, None)
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._proc.stdout.close()
        self._dead = True

    def _readable(self) -> bool:
        return bool(select.select([self._proc.stdout], [], [], 0)[0])

    def _next(self):
        try:
            return _receive(self._proc.stdout)
        except (EOFError, OSError, pickle.UnpicklingError):
            return None

    def _take(self, msg) -> None:
        if msg is not None and msg[0] == "ready":
            self._ready = True
        else:  # it failed (or died): the caller draws on alone
            self._dead = True


def serve(stdin: IO[bytes], stdout: IO[bytes]) -> None:
    """The worker's loop: draw each pose it is given, send the image back.

    A thread reads the poses as they come: while this loop waits to write an image
    (the caller reads them between its own frames) the caller may be writing the next
    pose, and neither pipe may then stay full.
    """
    import queue
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    inbox: queue.Queue = queue.Queue()

    def read() -> None:
        try:
            while (msg := _receive(stdin)) is not None:
                inbox.put(msg)
        except (EOFError, OSError, pickle.UnpicklingError):
            pass  # the caller went away
        inbox.put(None)

    plotter = None
    try:
        model, scene = _receive(stdin)
        threading.Thread(target=read, name="poses", daemon=True).start()
        from workbench.view.render import frame_scene

        plotter, draw = frame_scene(model, **scene)
        _send(stdout, ("ready",))
        while (msg := inbox.get()) is not None:
            k, posed = msg
            _send(stdout, ("image", k, draw(posed)))
    except (EOFError, BrokenPipeError):
        pass  # the caller went away
    except Exception as exc:  # the caller draws this frame and the rest itself
        try:
            _send(stdout, ("failed", f"{type(exc).__name__}: {exc}"))
        except OSError:
            pass
    finally:
        if plotter is not None:
            plotter.close()


if __name__ == "__main__":
    # stdout carries the images: anything else printed there would corrupt them
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb", buffering=0)
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    serve(sys.stdin.buffer, out)
