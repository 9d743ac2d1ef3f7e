"""The Live stream panel: which received frame the page shows (headless, with a hand-built
receiver and a real loopback stream) and a page that keeps up with a 25 fps stream (browser)."""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

from workbench.animation.fap import FapStream, frame_from_values
from workbench.app.streaming import LiveView, parse_port, stats_line
from workbench.errors import WorkbenchError

FPS = 25.0


class _Latest:
    """A receiver stand-in: ``latest()`` returns what the test put there."""

    def __init__(self) -> None:
        self.frame = None

    def latest(self):
        return self.frame


def _frames(n: int):
    return [frame_from_values({"open_jaw": 30.0 * (k % 10), "stretch_l_cornerlip": 4.0 * k,
                               "stretch_r_cornerlip": 4.0 * k}, number=k) for k in range(n)]


@pytest.fixture(scope="module")
def stream_file(tmp_path_factory):
    """A 2 s, 25 fps .fap file (the jaw opening and closing)."""
    from workbench.animation.fapfile import write_fap

    frames = _frames(50)
    path = tmp_path_factory.mktemp("stream") / "jaw.fap"
    write_fap(path, FapStream("2.1", "jaw", FPS, len(frames), 0), frames)
    return path


def test_parse_port():
    assert parse_port("") == 0 and parse_port(None) == 0 and parse_port(" 8765 ") == 8765
    for bad in ("x", "-1", "65536", "1.5"):
        with pytest.raises(WorkbenchError, match="0..65535"):
            parse_port(bad)


def test_live_view_shows_the_newest_frame_once_and_counts_the_skipped():
    rx = _Latest()
    view = LiveView(rx)
    assert view.poll(0) is None  # nothing received yet
    a, b, c, d = _frames(4)
    rx.frame = a
    assert view.poll(1) is a and view.poll(1) is None  # shown once
    rx.frame = c  # b and c arrived while a picture was drawn: b is skipped
    assert view.poll(3) is c
    assert (view.shown, view.skipped) == (2, 1)
    rx.frame = d
    assert view.poll(4) is d and (view.shown, view.skipped) == (3, 1)


def test_a_slow_page_skips_to_the_newest_frame_of_a_loopback_stream(stream_file):
    """A page that takes 1.5 frame periods per picture: it shows frames in order, never
    falls behind by more than what arrived during one picture, and ends on the last."""
    from workbench.coding.live import LiveReceiver, prepare, send_stream

    prepared = prepare(stream_file)
    with LiveReceiver() as rx:
        sender = threading.Thread(target=asyncio.run, args=(send_stream(rx.url, prepared),))
        view = LiveView(rx)
        numbers = []
        sender.start()
        deadline = time.monotonic() + 30  # bounded: a 2 s stream
        while time.monotonic() < deadline:
            stats = rx.stats()
            frame = view.poll(stats.frames_received)
            if frame is not None:
                numbers.append(frame.number)
                time.sleep(1.5 / FPS)  # drawing the picture
            elif not sender.is_alive() and stats.frames_received == len(prepared.messages):
                break
            else:
                time.sleep(0.005)
        sender.join(timeout=10)
        stats = rx.stats()
    assert stats.frames_received == 50 and stats.frames_dropped == 0
    assert numbers == sorted(set(numbers)) and numbers[-1] == 49  # in order, ends on the last
    assert view.shown + view.skipped == 50
    line = stats_line(stats, view)
    assert line["received"] == 50 and line["dropped"] == 0 and line["frame"] == 49
    assert line["shown"] == view.shown and line["kbit_s"] >= 0


# -- in the browser --------------------------------------------------------------------------


def _stats(page):
    return page.evaluate("window.trame.state.get('stream_stats')")


def test_the_page_keeps_up_with_a_25_fps_stream(page, stream_file):
    from browsing import docs_screenshot, poll, view_image, wait_for_change

    from workbench.coding.live import prepare, send_stream

    page.locator("#panel-stream-title").click()
    page.locator("#stream-listen").click()
    url = poll(page, lambda: page.evaluate("window.trame.state.get('stream_url')") or None,
               "the endpoint's URL")
    assert url.startswith("ws://127.0.0.1:")
    # when each frame number appears in the page (Unix ms, the sender's clock too)
    page.evaluate("""() => {
      window.__shown = {};
      const el = document.getElementById('stream-frame');
      new MutationObserver(() => { window.__shown[el.textContent.trim()] ??= Date.now(); })
        .observe(el, {childList: true, characterData: true, subtree: true});
    }""")
    before = view_image(page)
    prepared = prepare(stream_file)
    sent = {}

    def send() -> None:  # its own thread: Playwright's sync API holds this one's event loop
        sent.update(asyncio.run(send_stream(url, prepared)))

    sender = threading.Thread(target=send)
    t0 = time.time()
    sender.start()
    sender.join(timeout=60)
    # bounded: once the sender is done, the page catches up with the last frame
    poll(page, lambda: True if (_stats(page) or {}).get("frame") == 49 else None,
         "the last frame of the stream in the page", timeout_ms=20_000)
    st = _stats(page)
    assert st["received"] == 50 and st["dropped"] == 0
    shown_at = page.evaluate("window.__shown")
    lat = sorted(shown_at[str(k)] - 1e3 * (t0 + prepared.times[k])
                 for k in range(50) if str(k) in shown_at)
    print(f"\nlive stream: {sent['kbit_s']:.2f} kbit/s sent; page shows {st['shown']} of 50 "
          f"frames ({st['shown_fps']} frames/s), skipped {st['skipped']}, receive latency "
          f"mean {st['latency_ms_mean']} ms, picture drawn in {st['draw_ms']} ms; "
          f"send -> number shown in the page: median "
          f"{lat[len(lat) // 2]:.0f} ms, max {lat[-1]:.0f} ms over {len(lat)} frames")
    wait_for_change(page, before)  # the jaw moved
    page.locator("#stream-stats").scroll_into_view_if_needed()
    docs_screenshot(page, "stream")
    page.locator("#stream-stop").click()
    poll(page, lambda: True if page.locator("#stream-listen").count() else None,
         "the Listen button back")
