"""Live FAP streams over WebSocket: send, receive, relay (the ``websockets`` package).

Each WebSocket message is one coded frame (binary, never text): a 12-byte header --
the sender's clock when it sent the frame (big-endian float64, Unix seconds) and the
message's sequence number (uint32) -- then the frame as
:meth:`workbench.coding.encode.Encoded.messages` codes it (an intra frame with its start
codes, the first also opening the stream; or one P frame). A receiver measures latency as
its clock minus the send time (meaningful on one machine) and counts dropped frames from
gaps in the sequence numbers and from P frames it could not decode (it joined mid-stream
or lost a frame: it waits for the next intra frame).

:class:`LiveReceiver` serves an endpoint in a background thread and keeps only the latest
decoded frame and the statistics, for a UI to poll. :class:`Relay` fans one sender out to
many watchers; each watcher has its own bounded queue and writer task, so a slow watcher
never delays the others: when its queue is full it loses the queued frames and resumes at
the next intra frame.
"""

from __future__ import annotations

import asyncio
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.animation.fap import (
    FAP_SLOTS,
    FIRST_LOW_LEVEL,
    ExpressionParam,
    FapFrame,
    VisemeParam,
)
from workbench.coding.bits import PREFIX, USER_DATA, start_code
from workbench.coding.decode import MessageDecoder, StreamError
from workbench.coding.encode import FRAME_TAG
from workbench.errors import WorkbenchError
from workbench.io.text import read_bytes

#: Message header: send time (s, float64) and sequence number (uint32), big-endian.
HEADER = struct.Struct(">dI")
#: Loopback only unless a caller asks for more.
DEFAULT_HOST = "127.0.0.1"
#: Path a sender uses on a relay; any other path watches.
SEND_PATH = "/send"
#: Frames whose latency a receiver remembers.
LATENCY_HISTORY = 1000


class LiveError(WorkbenchError):
    """A live stream cannot be set up (bad URL, port in use, nothing listening...)."""


def pack_message(payload: bytes, seq: int, sent: float | None = None) -> bytes:
    """Header + payload; ``sent`` defaults to now (``time.time()``)."""
    return HEADER.pack(time.time() if sent is None else sent, seq & 0xFFFFFFFF) + payload


def unpack_message(message: bytes) -> tuple[float, int, bytes]:
    """``(sent, seq, payload)`` of a message; :class:`StreamError` when it is too short."""
    if not isinstance(message, (bytes, bytearray)) or len(message) < HEADER.size:
        raise StreamError("<live>", 0, 0, f"a binary message of at least {HEADER.size} bytes",
                          repr(message)[:40])
    sent, seq = HEADER.unpack_from(message)
    return sent, seq, bytes(message[HEADER.size:])


def is_intra(payload: bytes) -> bool:
    """True for an intra-frame message (it starts with a start code; P frames never do)."""
    return payload.startswith(PREFIX)


# -- the frames to send -----------------------------------------------------------------


@dataclass(frozen=True)
class Prepared:
    """A stream cut into messages, with when to send each.

    Attributes
    ----------
    messages
        Payloads, one per frame.
    times
        Seconds after the start at which each is due (frame number / fps).
    fps, name
        Of the stream.
    """

    messages: tuple[bytes, ...]
    times: tuple[float, ...]
    fps: float
    name: str


def prepare(path: str | Path, quant: int = 4, intra_every: int = 25,
            fps: float | None = None) -> Prepared:
    """Messages for a ``.fap`` file (coded with ``quant`` and ``intra_every``) or a ``.fba``
    stream (decoded and coded again with its own fap_quant, which reproduces its values:
    they are already multiples of the step).
    """
    from workbench.animation.fap import FapSequence
    from workbench.animation.fapfile import read_fap
    from workbench.coding.decode import decode_file
    from workbench.coding.encode import EncodeOptions, encode

    path = Path(path)
    if path.suffix.lower() == ".fba":
        d = decode_file(path)
        quant = first_quant(read_bytes(path))
        seq = FapSequence(d.header(), d.frames)
    else:
        seq = read_fap(path)
    enc = encode(seq, EncodeOptions(quant=quant, intra_every=intra_every, fps=fps))
    t0 = enc.numbers[0] if len(enc.numbers) else 0
    return Prepared(tuple(enc.messages()), tuple(float(n - t0) / enc.fps for n in enc.numbers),
                    enc.fps, enc.name)


def first_quant(data: bytes) -> int:
    """fap_quant of a stream's first intra frame."""
    from workbench.coding.bits import PLANE_START, BitReader, split_segments, unpack_payload
    from workbench.coding.fba import read_intra_header

    for seg in split_segments(data)[1]:
        if seg.code == PLANE_START:
            bits, _, _ = unpack_payload(seg.payload)
            return read_intra_header(BitReader(bits))[0].fap_quant
    raise StreamError("<stream>", 0, 0, "an intra frame", "none")


async def send_stream(url: str, prepared: Prepared, realtime: bool = True,
                      speed: float = 1.0) -> dict[str, float]:
    """Send every message to ``url``, at the stream's pace when ``realtime``.

    Returns
    -------
    dict
        ``frames``, ``bytes`` (payloads and headers), ``seconds``, ``kbit_s``.
    """
    from websockets.asyncio.client import connect

    try:
        ws = await connect(url, max_size=None, compression=None)
    except (OSError, ValueError) as exc:  # websockets' InvalidURI is a ValueError
        raise LiveError(f"cannot connect to {url}: {exc}") from None
    n = 0
    start = time.monotonic()
    async with ws:
        for seq, (payload, due) in enumerate(zip(prepared.messages, prepared.times,
                                                 strict=True)):
            if realtime:
                wait = start + due / speed - time.monotonic()
                if wait > 0:
                    await asyncio.sleep(wait)
            msg = pack_message(payload, seq)
            await ws.send(msg)
            n += len(msg)
    seconds = time.monotonic() - start
    return {"frames": len(prepared.messages), "bytes": n, "seconds": seconds,
            "kbit_s": 8 * n / seconds / 1e3 if seconds > 0 else 0.0}


# -- receiving -------------------------------------------------------------------------------


def warm_up() -> None:
    """Code and decode a two-frame stream once, so that the numba kernels are loaded before
    the first live frame arrives (else its latency includes loading them, about a second)."""
    from workbench.animation.fap import FapSequence, FapStream, frame_from_values
    from workbench.coding.encode import encode

    frames = [frame_from_values({"open_jaw": 10.0 * i}, number=i) for i in range(2)]
    dec = MessageDecoder()
    for m in encode(FapSequence(FapStream("2.1", "warm-up", 25.0, 2, 0), frames)).messages():
        dec.feed(m)


@dataclass(frozen=True)
class LiveStats:
    """What a receiver has seen.

    Attributes
    ----------
    connected
        A sender is connected now.
    frames_received
        Frames decoded.
    frames_dropped
        Frames lost: sequence-number gaps plus messages that could not be decoded.
    bytes_received
        Message bytes (headers included).
    kbit_s
        Received bit rate over the last ``window`` seconds.
    latency_ms, latency_ms_mean
        Receive time minus send time of the last frame, and the mean over all frames (ms).
    last_number
        Frame number of the latest frame (``None`` before the first).
    name, fps
        Of the stream.
    """

    connected: bool
    frames_received: int
    frames_dropped: int
    bytes_received: int
    kbit_s: float
    latency_ms: float | None
    latency_ms_mean: float | None
    last_number: int | None
    name: str
    fps: float | None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class _Loop:
    """An asyncio event loop in a daemon thread, running one server."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.server = None

    def start(self, make_server) -> None:
        self.thread.start()
        fut = asyncio.run_coroutine_threadsafe(make_server(), self.loop)
        try:
            self.server = fut.result(timeout=10)
        except OSError as exc:
            self.stop()
            raise LiveError(f"cannot listen: {exc.strerror or exc}") from None
        except LiveError:
            self.stop()
            raise

    def serve(self, handler, host: str, port: int) -> None:
        """Start a WebSocket server (binary messages of any size, no compression)."""
        from websockets.asyncio.server import serve

        async def make():
            return await serve(handler, host, port, max_size=None, compression=None,
                               close_timeout=1)

        self.start(make)

    @property
    def port(self) -> int:
        return int(next(iter(self.server.sockets)).getsockname()[1])

    def stop(self, before=None) -> None:
        """Close the server (``before()`` runs first, in the loop) and end the thread."""
        async def close() -> None:
            if before is not None:
                before()
            if self.server is not None:
                self.server.close()
                await self.server.wait_closed()

        if self.thread.is_alive():
            try:
                asyncio.run_coroutine_threadsafe(close(), self.loop).result(timeout=30)
            finally:
                self.loop.call_soon_threadsafe(self.loop.stop)
                self.thread.join(timeout=10)


class LiveReceiver:
    """Receive one live FAP stream on a WebSocket endpoint; keep the latest frame.

    Parameters
    ----------
    host, port
        Where to listen (loopback by default; port 0 picks a free one, see :attr:`port`).
    record
        Keep every decoded frame (:meth:`recorded`), e.g. to write a ``.fap`` file.
    window
        Seconds over which :attr:`LiveStats.kbit_s` is measured.

    Use ``with LiveReceiver() as rx:`` (or :meth:`start` / :meth:`stop`); from any thread,
    :meth:`latest` gives the newest frame after the hold rule and :meth:`stats` the
    figures. Every path is accepted; one sender at a time is decoded (a new connection
    restarts the decoder).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = 0, record: bool = False,
                 window: float = 2.0) -> None:
        self.host = host
        self._port = port
        self.record = record
        self.window = window
        self._lock = threading.Lock()
        self._loop = _Loop()
        self._frames: list[FapFrame] = []
        self._latest: FapFrame | None = None
        self._held = np.zeros(FAP_SLOTS)
        self._vis: VisemeParam | None = None
        self._exp: ExpressionParam | None = None
        self._received = 0
        self._dropped = 0
        self._bytes = 0
        self._recent: deque[tuple[float, int]] = deque()
        self._latency: float | None = None
        self._latency_sum = 0.0
        self._latencies: deque[float] = deque(maxlen=LATENCY_HISTORY)
        self._connected = 0
        self._name = ""
        self._fps: float | None = None
        self._new = threading.Condition(self._lock)

    # lifecycle
    def start(self) -> LiveReceiver:
        """Listen (returns once the port is bound and the decoder is warm)."""
        warm_up()
        self._loop.serve(self._handler, self.host, self._port)
        return self

    def watch(self, url: str) -> LiveReceiver:
        """Instead of listening, connect to ``url`` (a relay's watcher path) and receive
        from there (returns once connected)."""
        from websockets.asyncio.client import connect

        warm_up()
        self._url = url

        async def make():
            try:
                ws = await connect(url, max_size=None, compression=None)
            except (OSError, ValueError) as exc:
                raise LiveError(f"cannot connect to {url}: {exc}") from None
            self._client = asyncio.ensure_future(self._handler(ws))

        self._loop.start(make)
        return self

    def stop(self) -> None:
        """Close the endpoint (or the connection) and its connections."""
        def cancel() -> None:
            if getattr(self, "_client", None) is not None:
                self._client.cancel()

        self._loop.stop(cancel)

    def __enter__(self) -> LiveReceiver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def port(self) -> int:
        """The port listened on."""
        return self._loop.port

    @property
    def url(self) -> str:
        """``ws://host:port/`` of the endpoint (or the URL watched)."""
        return getattr(self, "_url", None) or f"ws://{self.host}:{self.port}/"

    # what a UI polls
    def latest(self) -> FapFrame | None:
        """The newest frame, every FAP filled in by the hold rule (``None`` before any)."""
        with self._lock:
            return self._latest

    def recorded(self) -> list[FapFrame]:
        """Every decoded frame as sent (``record=True``)."""
        with self._lock:
            return list(self._frames)

    def stats(self) -> LiveStats:
        """The counters now (thread-safe)."""
        with self._lock:
            now = time.monotonic()
            while self._recent and self._recent[0][0] < now - self.window:
                self._recent.popleft()
            bits = 8 * sum(b for _, b in self._recent)
            mean = self._latency_sum / self._received if self._received else None
            return LiveStats(self._connected > 0, self._received, self._dropped, self._bytes,
                             bits / self.window / 1e3, self._latency, mean,
                             None if self._latest is None else self._latest.number,
                             self._name, self._fps)

    def latencies(self) -> list[float]:
        """Latency of each of the last :data:`LATENCY_HISTORY` frames, ms (receive time minus
        send time, both this machine's clock on loopback)."""
        with self._lock:
            return list(self._latencies)

    def wait_frames(self, n: int, timeout: float) -> bool:
        """Block until ``n`` frames were received or ``timeout`` seconds passed."""
        deadline = time.monotonic() + timeout
        with self._new:
            while self._received < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._new.wait(left)
            return True

    # the server side
    async def _handler(self, ws) -> None:
        decoder = MessageDecoder(self.url)
        expected: int | None = None
        with self._lock:
            self._connected += 1
        try:
            async for message in ws:
                got = time.time()
                try:
                    sent, seq, payload = unpack_message(message)
                except StreamError:
                    with self._lock:
                        self._dropped += 1
                    continue
                gap = 0 if expected is None else (seq - expected) & 0xFFFFFFFF
                expected = (seq + 1) & 0xFFFFFFFF
                if gap:
                    decoder.reset()  # a lost P frame breaks the prediction
                try:
                    d = decoder.feed(payload)
                except StreamError:
                    with self._lock:
                        self._dropped += gap + 1
                    continue
                self._accept(d, got, sent, gap, len(message))
        finally:
            with self._lock:
                self._connected -= 1

    def _accept(self, d, got: float, sent: float, gap: int, size: int) -> None:
        frames = d.frames
        with self._new:
            self._dropped += gap
            self._bytes += size
            self._recent.append((time.monotonic(), size))
            self._name, self._fps = d.name, d.fps
            for f in frames:
                low = f.mask.copy()
                low[:FIRST_LOW_LEVEL] = False
                self._held[low] = f.values[low]
                self._vis = f.viseme or self._vis
                self._exp = f.expression or self._exp
                mask = np.zeros(FAP_SLOTS, dtype=bool)
                mask[FIRST_LOW_LEVEL:] = True
                mask[1], mask[2] = self._vis is not None, self._exp is not None
                self._latest = FapFrame(f.number, self._held, mask, self._vis, self._exp)
                self._received += 1
                self._latency = 1e3 * (got - sent)
                self._latency_sum += self._latency
                self._latencies.append(self._latency)
                if self.record:
                    self._frames.append(f)
            self._new.notify_all()


# -- relay ------------------------------------------------------------------------------------


class _Watcher:
    def __init__(self, ws, size: int) -> None:
        self.ws = ws
        self.queue: asyncio.Queue[bytes | None] = asyncio.Queue(maxsize=size)
        self.waiting = True  # for an intra frame
        self.sent = 0
        self.dropped = 0


class Relay:
    """Fan one sender (path ``/send``) out to any number of watchers (any other path).

    Parameters
    ----------
    host, port
        Where to listen (loopback by default; 0 picks a free port).
    queue_size
        Messages buffered per watcher; a watcher whose queue is full loses them and resumes
        at the next intra frame (no head-of-line blocking: the sender's loop never waits
        for a watcher).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = 0, queue_size: int = 32) -> None:
        self.host = host
        self._port = port
        self.queue_size = queue_size
        self._loop = _Loop()
        self._watchers: set[_Watcher] = set()
        self._opening = b""  # object start code and name, given to watchers that join late
        self.forwarded = 0

    def start(self) -> Relay:
        """Listen (returns once the port is bound)."""
        self._loop.serve(self._handler, self.host, self._port)
        return self

    def stop(self) -> None:
        """Close the relay: every watcher's writer ends, then the server."""
        def release() -> None:
            for w in list(self._watchers):
                while not w.queue.empty():
                    w.queue.get_nowait()
                w.queue.put_nowait(None)

        self._loop.stop(release)

    def __enter__(self) -> Relay:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def port(self) -> int:
        return self._loop.port

    def watcher_stats(self) -> list[dict[str, int]]:
        """Per watcher: messages sent to it and dropped for it."""
        return [{"sent": w.sent, "dropped": w.dropped} for w in list(self._watchers)]

    async def _handler(self, ws) -> None:
        if ws.request.path.rstrip("/") == SEND_PATH:
            await self._from_sender(ws)
        else:
            await self._to_watcher(ws)

    async def _from_sender(self, ws) -> None:
        async for message in ws:
            self.fan_out(message)
            # let the writers run: a sender faster than real time must not fill the queues
            # of watchers that keep up
            await asyncio.sleep(0)

    def fan_out(self, message: bytes) -> None:
        """Queue one sender message for every watcher, never waiting for any.

        A watcher waiting for an intra frame (new, or after an overflow) skips P frames; one
        whose queue is full loses what is queued and, unless this message is an intra frame,
        waits for the next one (its receiver sees the gap in sequence numbers).
        """
        try:
            sent, seq, payload = unpack_message(message)
        except StreamError:
            return
        if payload.startswith(start_code(0xBA)):
            cut = payload.find(start_code(USER_DATA) + FRAME_TAG)
            self._opening = payload[:cut] if cut > 0 else b""
        intra = is_intra(payload)
        for w in list(self._watchers):
            if w.waiting and not intra:
                w.dropped += 1
                continue
            out = message
            if w.waiting:
                w.waiting = False
                if not payload.startswith(start_code(0xBA)):
                    out = pack_message(self._opening + payload, seq, sent)
            if w.queue.full():
                w.dropped += w.queue.qsize() + (0 if intra else 1)
                while not w.queue.empty():
                    w.queue.get_nowait()
                if not intra:
                    w.waiting = True
                    continue
            w.queue.put_nowait(out)
        self.forwarded += 1

    async def _to_watcher(self, ws) -> None:
        w = _Watcher(ws, self.queue_size)
        self._watchers.add(w)
        try:
            while True:
                msg = await w.queue.get()
                if msg is None:  # the relay closes
                    return
                await ws.send(msg)
                w.sent += 1
        except Exception:  # noqa: BLE001 - a watcher that goes away ends its writer only
            return
        finally:
            self._watchers.discard(w)


def run_forever(server: LiveReceiver | Relay, until: float | None = None,
                poll: float = 0.5, report=None) -> None:
    """Keep a started receiver or relay running (Ctrl-C, or ``until`` seconds), calling
    ``report()`` every ``poll`` seconds."""
    end = None if until is None else time.monotonic() + until
    try:
        while end is None or time.monotonic() < end:
            time.sleep(poll)
            if report is not None:
                report()
    except KeyboardInterrupt:
        pass


def record_to_fap(rx: LiveReceiver, path: str | Path) -> int:
    """Write what a recording receiver got to a ``.fap`` file; returns the frame count."""
    from workbench.animation.fap import FapStream
    from workbench.animation.fapfile import write_fap

    frames = rx.recorded()
    st = rx.stats()
    if not frames:
        raise LiveError("no frame was received: nothing to write")
    write_fap(path, FapStream("2.1", st.name or "live", st.fps or 25.0, len(frames),
                              frames[0].number), frames)
    return len(frames)


__all__ = ["HEADER", "LiveError", "LiveReceiver", "LiveStats", "Prepared", "Relay",
           "pack_message", "prepare", "record_to_fap", "run_forever", "send_stream",
           "unpack_message"]
