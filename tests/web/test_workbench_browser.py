"""Issue 18 in a real browser: playback on the wall clock, slider latency, the layout's
toolbar and panels, shortcuts, and the bugs it lists (headless Chromium through Playwright).

The server runs on generic-b opened with Xface's ``joy.fap`` (``facewb serve MODEL --fap
FILE``). Pictures are counted in the page: a listener of the view's canvas
(``window.facewbView``) notes the time of every picture it draws. The timing test *prints*
slider -> picture latency and playback frames/s measured that way (no timed assertion:
the machine is shared). Waits are on the page (browsing.py); skipped without Chromium or
the Xface file.
"""

from __future__ import annotations

import os
import statistics

import numpy as np
import pytest
from browsing import (
    PAGE_TIMEOUT_MS,
    choose,
    docs_screenshot,
    image_difference,
    open_page,
    poll,
    view_image,
    wait_for_change,
    wait_for_picture,
)
from conftest import start_server
from sharedpaths import shared_path

from workbench.app.scene import STILL_DELAY_S
from workbench.app.server import MIN_VIEW_SHARE

#: Records the time of every new picture the view's canvas draws (performance.now(), ms)
#: and, by its width against the view's, the ones sent smaller than the view, the
#: interactive ones (``window.__small``).
WATCH_PICTURES_JS = """() => {
  window.__pictures = [];
  window.__small = [];
  const width = () => document.querySelector('#view-canvas').getBoundingClientRect().width;
  window.facewbView.listeners.push((view) => {
    const t = performance.now();
    window.__pictures.push(t);
    if (view.size[0] < width() - 1) window.__small.push(t);
  });
}"""


@pytest.fixture(scope="module")
def joy():
    return shared_path("data", "third_party", "xface", "joy.fap")


@pytest.fixture(scope="module")
def server_url(browser, workdir, joy, tmp_path_factory):
    """generic-b with joy.fap on the timeline."""
    log = tmp_path_factory.mktemp("server") / "server.log"
    yield from (url for url, _ in start_server(
        ["generic-b", "--fap", str(joy), "--no-token", "--workdir", str(workdir)], log))


@pytest.fixture(scope="module")
def page(browser, server_url):
    """One page for the module's tests (they run in order)."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    pg.set_default_timeout(PAGE_TIMEOUT_MS)
    pg.goto(server_url)
    wait_for_picture(pg)
    pg.evaluate(WATCH_PICTURES_JS)
    yield pg
    context.close()


def _pictures(page) -> list[float]:
    return page.evaluate("window.__pictures")


def _now(page) -> float:
    return page.evaluate("performance.now()")


def _frame(page) -> int:
    text = page.locator("#frame-label").inner_text()  # "frame 12 / 108 (number 11)"
    return int(text.split()[1])


def _unfocus(page) -> None:
    """Nothing focused: Space is the page's shortcut then."""
    page.evaluate("document.activeElement && document.activeElement.blur()")


def test_serve_fap_opens_the_file_at_frame_0_with_its_tracks(page):
    assert "joy.fap: 108 frames at 25 fps" in page.locator("#timeline-name").inner_text()
    assert page.locator("#frame-label").inner_text().startswith("frame 1 / 108 (number 0)")
    tracks = page.locator("#timeline-tracks-svg polyline")
    assert tracks.count() >= 3  # the FAPs joy.fap moves most
    assert page.locator("#timeline-cursor").get_attribute("x1") == "0"
    docs_screenshot(page, "workbench")


def _play_for(page, seconds_ms: int) -> dict:
    """Space, ``seconds_ms`` of playback, Space; returns what the page saw: ``start`` (index
    of the first picture after Play in ``window.__pictures``), ``t0`` (Play pressed),
    ``t_press`` (Pause pressed), ``t_pause`` (the page shows it paused), ``paused_at`` (the
    frame label then)."""
    _unfocus(page)
    start, t0 = len(_pictures(page)), _now(page)
    page.keyboard.press("Space")
    page.locator("#play-btn .mdi-pause").wait_for()
    page.wait_for_function("(n) => window.__pictures.length > n + 3", arg=start)
    page.wait_for_timeout(seconds_ms)  # a stretch of playback to count pictures over
    _unfocus(page)
    t_press = _now(page)
    page.keyboard.press("Space")
    page.locator("#play-btn .mdi-play").wait_for()
    t_pause = _now(page)  # the page knows it paused
    return {"start": start, "t0": t0, "t_press": t_press, "t_pause": t_pause,
            "paused_at": _frame(page)}


def _state(page, key: str):
    return page.evaluate("(k) => window.trame.state.get(k)", key)


def test_playback_keeps_wall_clock_time_and_pause_stops_on_the_frame_shown(page):
    """Space plays at the file's 25 fps by the clock (frames skipped, not queued); Space
    again pauses, and at most the picture already on its way arrives after that."""
    run = _play_for(page, 2000)
    t0, t_pause, paused_at = run["t0"], run["t_pause"], run["paused_at"]
    played = [t for t in _pictures(page)[run["start"]:] if t <= t_pause]
    elapsed_s = (t_pause - t0) / 1000
    page.wait_for_timeout(1000)  # anything still queued would arrive now
    late = [t for t in _pictures(page) if t > t_pause]
    # frames are sent as smaller interactive pictures; after Pause the full-size picture of
    # the frame shown follows (not another frame), and at most the frame on its way
    small = page.evaluate("window.__small")
    late_frames = [t for t in small if t > t_pause]
    after_press = [t for t in small if t > run["t_press"]]
    assert _frame(page) == paused_at  # the label stays on the frame shown
    assert len(late_frames) <= 1, f"{len(late_frames)} frames arrived after Pause"
    assert len(late) <= 2, f"{len(late)} pictures arrived after Pause"
    # wall clock: the frame reached is the time played at 25 fps (the file wraps), however
    # few were shown; up to a second off for the round trips of Play and Pause
    behind = (25 * elapsed_s - (paused_at - 1)) % 108
    assert min(behind, 108 - behind) <= 25, (paused_at, elapsed_s)
    fps = len(played) / elapsed_s
    stats = _state(page, "play_stats")
    print(f"\nplayback: {fps:.1f} frames/s shown in the page at 25 fps ({len(played)} "
          f"pictures in {elapsed_s:.2f} s), {len(after_press)} frames after the Pause key, "
          f"{len(late_frames)} after the page showed Pause; server medians (ms) "
          f"{stats['ms']}; load average {os.getloadavg()[0]:.2f}")


def test_playback_sends_frames_in_order_on_the_clock_and_the_page_gets_each(page):
    """The server's log of the frames it sent (``play_log``, set at Pause): each is the
    frame due by the clock when it was sent (at most one frame late: frames are skipped,
    none queued), in order, each a frame later than the last; the page received a picture
    for each, and no other (the full-size one after Pause aside)."""
    from workbench.app.panels.timeline import MAX_LATE_FRAMES

    run = _play_for(page, 1500)
    page.wait_for_timeout(1000)  # the last frame's picture and the full-size one
    log = _state(page, "play_log")
    frames, period, first = log["frames"], 1 / log["fps"], log["first"]
    assert len(frames) >= 3, frames
    ticks = [f[0] for f in frames]
    assert ticks == sorted(set(ticks)), ticks  # in order, none twice
    for tick, index, sent_s in frames:
        assert index == (first + tick) % 108
        # never before its time (a small margin for rounding) and never queued behind
        assert tick * period - 0.001 <= sent_s < (tick + MAX_LATE_FRAMES + 1) * period, (
            tick, sent_s)
    small = [t for t in page.evaluate("window.__small") if t > run["t0"]]
    assert len(small) == len(frames), (len(small), len(frames))
    # the page's frame is the last frame sent
    assert run["paused_at"] == frames[-1][1] + 1 == _frame(page)


def test_after_pause_the_picture_is_the_frame_the_page_says(page):
    """Paused, the view shows the frame its label names: the same picture as that frame
    drawn again (step back and forward), and closer to it than to the frame before."""
    run = _play_for(page, 1200)
    paused_at = run["paused_at"]
    page.wait_for_timeout(1000)
    shown = wait_for_picture(page)  # the full-size picture of the paused frame
    assert _frame(page) == paused_at

    def step(button: str) -> np.ndarray:
        n = len(_pictures(page))
        page.locator(button).click()
        # the step's interactive picture, then its full-size one
        page.wait_for_function("(n) => window.__pictures.length >= n + 2", arg=n)
        return wait_for_picture(page)

    before = step("#step-back")
    assert _frame(page) == paused_at - 1
    again = step("#step-forward")
    assert _frame(page) == paused_at

    def differing(a, b) -> float:  # pixels that differ by more than JPEG noise
        return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 8).mean())

    assert differing(shown, again) < 0.002, differing(shown, again)
    assert differing(shown, again) <= differing(shown, before)


def test_slider_to_picture_latency(page):
    """Each one-unit step of a FAP slider (keyboard) until the page shows its picture (the
    interactive one; the full-size one follows when the slider rests)."""
    page.locator("#fap-group-2 .v-expansion-panel-title").click()
    thumb = page.locator(".v-slider:has(#fap-slider-3) .v-slider-thumb")
    thumb.focus()
    latencies, still = [], []
    t_start = _now(page)
    for _ in range(10):
        wait_for_picture(page)  # one move at a time: the last one's full-size picture is in
        n, t0 = len(_pictures(page)), _now(page)
        thumb.press("ArrowRight")
        page.wait_for_function("(n) => window.__pictures.length > n", arg=n)
        latencies.append(_pictures(page)[n] - t0)
        page.wait_for_function("(n) => window.__pictures.length > n + 1", arg=n)
        still.append(_pictures(page)[n + 1] - t0)
    wait_for_picture(page)
    # each step's first picture was the smaller interactive one, then the full-size one came
    small = [t for t in page.evaluate("window.__small") if t > t_start]
    assert len(small) == len(latencies), (len(small), len(latencies))
    print(f"\nslider -> picture on generic-b: median {statistics.median(latencies):.0f} ms, "
          f"min {min(latencies):.0f}, max {max(latencies):.0f} ms over {len(latencies)} "
          f"steps (full-size picture after {statistics.median(still):.0f} ms, "
          f"{1000 * STILL_DELAY_S:.0f} ms of it waiting for the slider to rest); "
          f"load average {os.getloadavg()[0]:.2f}")
    page.locator("#reset-faps").click()


def test_loading_a_file_during_playback_shows_play(page, joy):
    _unfocus(page)
    page.keyboard.press("Space")
    page.locator("#play-btn .mdi-pause").wait_for()
    page.locator("#fap-upload").set_input_files(str(joy))
    page.locator("#play-btn .mdi-play").wait_for()
    page.locator("#frame-label", has_text="frame 1 / 108").wait_for()


def test_space_in_a_text_field_types_a_space(page):
    field = page.locator("#points-path") if page.locator("#points-path").count() else None
    if field is None:  # the editor is closed: the second-model field takes text too
        page.locator("#fp-edit").check()
        field = page.locator("#points-path")
    field.fill("a")
    field.press("Space")
    assert field.input_value() == "a "
    assert page.locator("#play-btn .mdi-play").count() == 1  # not playing
    page.locator("#fp-edit").uncheck()


def test_camera_toolbar_and_the_first_click_after_it(page):
    """A preset turns the view; the click right after it selects (no drag is assumed)."""
    page.locator("#step-back").click()  # frame 108 -> the face as the file ends
    before = wait_for_change(page, view_image(page), min_fraction=0.0)
    page.locator("#camera-side").click()
    side = wait_for_change(page, before, min_fraction=0.05)
    page.locator("#camera-front").click()
    wait_for_change(page, side, min_fraction=0.05)
    was = page.locator("#fp-title").inner_text()
    box = page.locator("#view").bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] * 0.72)  # chin
    page.wait_for_function(
        "(was) => document.querySelector('#fp-title').innerText !== was", arg=was)


def test_a_camera_drag_follows_the_mouse_without_a_queue(page):
    """A 1.5 s drag turns the view with interactive pictures (smaller than the view, drawn
    as the page takes them); after the release at most the picture on its way, the one of
    the last mouse moves (sent while it was) and the full-size one of the final camera
    arrive, one more for the rest delay at worst (each mouse event drawn at full size had
    left the server seconds behind, 30-40 pictures after the release); the drag selects
    nothing. Prints the pictures/s during the drag."""
    page.locator("#camera-front").click()
    before = wait_for_picture(page)
    was = page.locator("#fp-title").inner_text()
    box = page.locator("#view").bounding_box()
    x0, y = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.5
    n, t0 = len(_pictures(page)), _now(page)
    page.mouse.move(x0, y)
    page.mouse.down()
    steps = 45
    for i in range(steps):
        page.mouse.move(x0 + box["width"] * 0.4 * (i + 1) / steps, y)
        page.wait_for_timeout(33)  # a hand's pace: about 30 mouse events a second
    t_up = _now(page)
    page.mouse.up()
    page.wait_for_timeout(1000)  # anything still queued would arrive now
    after = wait_for_picture(page)  # full size, settled
    assert image_difference(after, before) > 0.05  # turned
    pictures = _pictures(page)[n:]
    during = [t for t in pictures if t <= t_up]
    late = [t for t in pictures if t > t_up]
    small = [t for t in page.evaluate("window.__small") if t0 < t <= t_up]
    # interactive pictures (a full-size one only where the stream paused for the rest delay)
    assert len(during) >= 5 and len(small) >= 0.8 * len(during), (len(during), len(small))
    assert len(late) <= 4, f"{len(late)} pictures arrived after the release"
    assert page.locator("#fp-title").inner_text() == was
    print(f"\ncamera drag on generic-b: {len(during) / ((t_up - t0) / 1000):.1f} pictures/s "
          f"during the drag, {len(late)} after the release; load average "
          f"{os.getloadavg()[0]:.2f}")
    page.locator("#camera-front").click()
    wait_for_change(page, after, min_fraction=0.05)


def test_the_label_follows_the_selection(page):
    """Clicking another point moves the 3D label there (the quick redraw path too)."""
    shown = view_image(page)
    box = page.locator("#view").bounding_box()
    was = page.locator("#fp-title").inner_text()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] * 0.42)  # nose
    page.wait_for_function(
        "(was) => document.querySelector('#fp-title').innerText !== was", arg=was)
    after = wait_for_change(page, shown, min_fraction=0.0005)  # a small label box
    assert image_difference(after, shown) < 0.05  # only the label moved


def test_a_plugin_error_stays_and_points_at_the_page(page):
    choose(page, "plugin-select", "(compare-models)")
    error = page.locator("#error-message")
    error.wait_for()
    page.wait_for_timeout(1500)  # the fallback to the posed model must not wipe it
    assert error.is_visible()
    assert "Second model field" in error.inner_text()
    page.locator("#error-message .v-alert__close button").click()


def test_side_panels_collapse_and_the_view_widens(page):
    width = page.locator("#view").bounding_box()["width"]
    page.locator("#left-toggle").click()
    page.locator("#right-toggle").click()
    page.wait_for_function(
        "(w) => document.querySelector('#view').getBoundingClientRect().width > w + 400",
        arg=width)
    wait_for_picture(page)
    docs_screenshot(page, "collapsed")
    page.locator("#left-toggle").click()
    page.locator("#right-toggle").click()
    page.wait_for_function(
        "(w) => document.querySelector('#view').getBoundingClientRect().width < w + 10",
        arg=width)


def test_a_page_load_logs_no_errors(browser, server_url, page):
    """Issue 18 item 10: no console error on a page load (the trame client's launcher request
    is answered: no 405; no "ResizeObserver loop"); checked at 800x600 on a second page after
    the module's one left (test_browser.py checks 1280x800 and a select menu)."""
    page.context.close()
    errors: list[str] = []
    with open_page(browser, server_url, (800, 600), errors) as pg:
        assert not errors, errors

        # a narrow window starts with the right panel folded: the view keeps its share
        def right_x():
            box = pg.locator("#right-panel").bounding_box()
            return 800 if box is None else box["x"]

        poll(pg, lambda: True if right_x() >= 800 else None, "the right panel to fold")
        poll(pg, lambda: True if pg.locator("#view").bounding_box()["width"]
             >= MIN_VIEW_SHARE * 800 else None, "the view to take the room")
        assert pg.locator("#left-panel").bounding_box()["x"] == 0  # the left one stays
        pg.locator("#right-toggle").click()  # and the user opens it again
        poll(pg, lambda: True if right_x() < 800 else None, "the right panel to open")
