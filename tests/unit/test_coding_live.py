"""Live FAP streams on loopback: every frame delivered in order; a slow watcher of a relay
does not hold back a fast one. Only 127.0.0.1, bounded waits."""

from __future__ import annotations

import asyncio
import socket
import time

import numpy as np
import pytest
from test_coding_stream import synthetic

from workbench.animation.fap import FapSequence
from workbench.animation.fapfile import read_fap, write_fap
from workbench.coding.decode import MessageDecoder, StreamError, decode
from workbench.coding.encode import EncodeOptions, encode
from workbench.coding.live import (
    SEND_PATH,
    LiveReceiver,
    Prepared,
    Relay,
    pack_message,
    prepare,
    record_to_fap,
    send_stream,
    unpack_message,
)

TIMEOUT = 60.0


def long_sequence(n: int, seed: int = 5) -> FapSequence:
    """``n`` frames of all 66 low-level FAPs drifting at random: large P frames, so that a
    stalled watcher's socket buffers fill."""
    from workbench.animation.fap import FapFrame, FapStream

    rng = np.random.default_rng(seed)
    x = np.zeros((n, 69))
    x[:, 3:] = np.cumsum(rng.integers(-40, 41, size=(n, 66)), axis=0)
    mask = np.zeros(69, dtype=bool)
    mask[3:] = True
    frames = [FapFrame(i, x[i], mask) for i in range(n)]
    return FapSequence(FapStream("2.1", "drift", 25.0, n, 0), frames)


def prepared_of(seq, intra_every=25, quant=4):
    enc = encode(seq, EncodeOptions(quant=quant, intra_every=intra_every))
    return enc, Prepared(tuple(enc.messages()), tuple(i / 25 for i in range(enc.n_frames)),
                         25.0, enc.name)


def test_message_header_round_trip():
    msg = pack_message(b"abc", 7, 12.5)
    assert unpack_message(msg) == (12.5, 7, b"abc")
    with pytest.raises(StreamError):
        unpack_message(b"short")
    with pytest.raises(StreamError, match="intra frame before P frames"):
        enc = encode(synthetic(5))
        MessageDecoder().feed(enc.messages()[int(np.flatnonzero(~enc.intra)[0])])


def test_receiver_gets_every_frame_in_order(tmp_path):
    seq = synthetic()
    enc, prep = prepared_of(seq)
    with LiveReceiver(record=True) as rx:
        out = asyncio.run(send_stream(rx.url, prep, realtime=True, speed=10.0))
        assert rx.wait_frames(len(seq), TIMEOUT)
        st = rx.stats()
    assert out["frames"] == len(seq)
    assert rx.recorded() == decode(enc.data).frames
    assert st.frames_received == len(seq) and st.frames_dropped == 0
    assert st.latency_ms is not None and 0 <= st.latency_ms < 5000
    assert st.name == "synthetic" and st.fps == 25
    assert rx.latest().number == seq.frames[-1].number
    path = tmp_path / "rec.fap"
    assert record_to_fap(rx, path) == len(seq)
    assert len(read_fap(path)) == len(seq)


def test_prepare_fap_and_fba_files(tmp_path):
    src = write_fap(tmp_path / "a.fap", synthetic().header, synthetic().frames)
    p = prepare(src, quant=4, intra_every=25)
    fba = tmp_path / "a.fba"
    fba.write_bytes(encode(read_fap(src), EncodeOptions(quant=4, intra_every=25)).data)
    q = prepare(fba)
    assert p.messages == q.messages  # the .fba's values re-code to the same stream
    assert p.times[1] == 1 / 25 and p.fps == 25


async def _watch(url, n, sock=None, done=None, start=None):
    """Collect (seq, payload) until ``n`` messages or 2 s of silence; sets ``done`` when
    finished; reads nothing before ``start`` is set (a watcher that stalls)."""
    from websockets.asyncio.client import connect

    got = []
    async with connect(url, max_size=None, max_queue=1, sock=sock) as ws:
        if start is not None:
            await asyncio.wait_for(start.wait(), timeout=TIMEOUT)
        deadline = time.monotonic() + TIMEOUT
        while len(got) < n and time.monotonic() < deadline:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=2.0 if start else TIMEOUT)
            except TimeoutError:
                break
            _, seq, payload = unpack_message(msg)
            got.append((seq, payload))
    if done is not None:
        done.set()
    return got


def test_relay_slow_watcher_does_not_block_fast_one():
    seq = long_sequence(1000)
    enc, prep = prepared_of(seq, intra_every=50, quant=0)
    clean = decode(enc.data).frames
    with Relay(queue_size=16) as relay:
        url = f"ws://127.0.0.1:{relay.port}"

        async def scenario():
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a slow link
            s.connect(("127.0.0.1", relay.port))
            fast_done = asyncio.Event()
            # The stalled watcher reads only once the fast one has everything: were the
            # relay to wait for it, the fast one could not finish (bounded by TIMEOUT).
            fast = asyncio.create_task(_watch(url + "/watch", len(seq), done=fast_done))
            slow = asyncio.create_task(_watch(url + "/watch", len(seq), sock=s,
                                              start=fast_done))
            await asyncio.sleep(0.5)  # both connected
            await send_stream(url + SEND_PATH, prep, realtime=False)
            return await fast, await slow

        fast_got, slow_got = asyncio.run(scenario())
        stats = relay.watcher_stats()
    # the fast watcher: every frame, in order, decoding to the clean frames
    assert [s for s, _ in fast_got] == list(range(len(seq)))
    dec = MessageDecoder()
    assert [f for _, p in fast_got for f in dec.feed(p).frames] == clean
    # the stalled one may have lost frames (kernel buffers absorb a lot on loopback; the
    # overflow rule is tested below) but what it decodes is right
    assert len(stats) == 2
    dec = MessageDecoder()
    ok = 0
    expected = None
    for s, p in slow_got:
        if expected is not None and s != expected:
            dec.reset()
        expected = s + 1
        try:
            frames = dec.feed(p).frames
        except StreamError:
            continue
        assert frames == [clean[s]]
        ok += 1
    assert ok > 0


def test_relay_overflow_drops_to_the_next_intra_frame():
    from workbench.coding.live import _Watcher

    enc = encode(long_sequence(40), EncodeOptions(quant=4, intra_every=10))
    msgs = [pack_message(m, i, 0.0) for i, m in enumerate(enc.messages())]
    relay = Relay(queue_size=3)

    async def run():
        w = _Watcher(None, 3)
        relay._watchers.add(w)  # a watcher whose writer never drains its queue
        for m in msgs[:12]:
            relay.fan_out(m)
        return w

    w = asyncio.run(run())
    intra = np.flatnonzero(enc.intra).tolist()
    queued = [unpack_message(w.queue.get_nowait())[1] for _ in range(w.queue.qsize())]
    # frames 0, 1, 2 filled the queue; frame 3 overflowed it: dropped with the queue,
    # then P frames skipped until the intra frame at 10, which starts a fresh queue
    assert intra == [0, 10, 20, 30]
    assert queued == [10, 11]
    assert w.dropped == 10
