"""The web workbench in a real browser (headless Chromium through Playwright).

Every check waits on the page itself: the picture is compared before and
after an action by polling screenshots of the view until it changes (or a
generous timeout fails the test), and texts are awaited with Playwright's
auto-waiting locators. Skipped when Chromium is absent (see conftest.py).
"""

from __future__ import annotations

import io
import os
import time
from pathlib import Path
from urllib.parse import urljoin

import numpy as np
import pytest

from workbench.fap import FapStream, frame_from_values
from workbench.fapfile import write_fap

REPO = Path(__file__).resolve().parents[2]

#: Waits on the page (a render round trip on a loaded 2-core machine).
PAGE_TIMEOUT_MS = 30_000


def workbench_page(browser, url: str):
    """Generator behind the ``page`` fixtures (here and in conftest.py): a fresh page on
    the workbench at ``url`` in a new browser context, with the first picture drawn."""
    context = browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
    pg = context.new_page()
    pg.set_default_timeout(PAGE_TIMEOUT_MS)
    goto_workbench(pg, url)
    wait_for_picture(pg)
    yield pg
    context.close()


@pytest.fixture
def page(browser, server_url):
    """A fresh page on the workbench, with the first picture drawn."""
    yield from workbench_page(browser, server_url)


# -- helpers -----------------------------------------------------------------


def view_image(page) -> np.ndarray:
    """The view as the browser shows it: (h, w, 3) uint8."""
    from PIL import Image

    # the overlays (messages, feature-point card) are hidden: only the picture counts
    png = page.locator("#view").screenshot(style=".wb-overlay { visibility: hidden; }")
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _poll(page, condition, what: str, timeout_ms: int = PAGE_TIMEOUT_MS):
    deadline = time.monotonic() + timeout_ms / 1000
    while True:
        result = condition()
        if result is not None:
            return result
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_ms} ms waiting for {what}")
        page.wait_for_timeout(150)


def goto_workbench(page, url: str) -> None:
    """Open the workbench page, waiting while the server still counts the previous test's
    browser as connected (it then answers with the "in use" page, status 503)."""
    def admitted():
        response = page.goto(url)
        return True if response is not None and response.status != 503 else None

    _poll(page, admitted, "the workbench to be free (the previous browser to disconnect)")


def wait_for_picture(page) -> np.ndarray:
    """Wait until the view shows a rendered face (not the white loading canvas)."""
    page.wait_for_selector("#view img", state="attached")

    def drawn():
        img = view_image(page)
        coloured = (img.astype(int).sum(axis=2) < 600).mean()
        return img if coloured > 0.05 else None

    return _poll(page, drawn, "the first rendered picture")


def image_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than a little (JPEG/PNG noise)."""
    if a.shape != b.shape:
        return 1.0
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 24).mean())


def wait_for_change(page, before: np.ndarray, min_fraction: float = 0.002) -> np.ndarray:
    """Wait until the view differs from ``before`` in at least ``min_fraction`` of its pixels."""
    def changed():
        img = view_image(page)
        return img if image_difference(img, before) >= min_fraction else None

    return _poll(page, changed, "the picture to change")


def docs_screenshot(page, name: str) -> None:
    """Save the page as docs/img/web-<name>.png when FACEWB_DOCS_SCREENSHOTS=1."""
    if os.environ.get("FACEWB_DOCS_SCREENSHOTS") != "1":
        return
    from workbench.atomic import atomic_write

    png = page.screenshot()
    with atomic_write(REPO / "docs" / "img" / f"web-{name}.png", "wb", encoding=None) as fh:
        fh.write(png)


def choose(page, select_id: str, option_text: str) -> None:
    """Pick an item of a v-select by the text of its option."""
    page.locator(f".v-select:has(#{select_id}) .v-field").click()
    page.locator(".v-overlay--active .v-list-item", has_text=option_text).first.click()


def show_posed_model(page) -> np.ndarray:
    """Make sure no plugin is shown (the tests share one server); returns the picture."""
    before = view_image(page)
    if "posed model" not in page.locator(".v-select:has(#plugin-select)").inner_text():
        choose(page, "plugin-select", "posed model")
        return wait_for_change(page, before)
    return before


# -- tests -------------------------------------------------------------------


def test_page_loads_with_picture_and_panels(page):
    img = view_image(page)
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert page.locator("#fap-panels .v-expansion-panel").count() == 10
    assert page.locator("#fp-title").inner_text().startswith("Feature point ")
    docs_screenshot(page, "overview")


def test_fap_slider_deforms_the_model(page):
    before = show_posed_model(page)
    page.locator("#fap-group-2 .v-expansion-panel-title").click()
    thumb = page.locator(".v-slider:has(#fap-slider-3) .v-slider-thumb")
    thumb.focus()
    thumb.press("End")  # open_jaw to the top of its I-frame range
    page.wait_for_function(
        "document.querySelector('.v-slider:has(#fap-slider-3) .v-slider-thumb')"
        ".getAttribute('aria-valuenow') === '1080'")
    after = wait_for_change(page, before, min_fraction=0.01)
    docs_screenshot(page, "faps")
    page.locator("#reset-faps").click()
    wait_for_change(page, after)


def test_plugin_changes_the_view(page):
    before = show_posed_model(page)
    choose(page, "plugin-select", "(sibson-weights)")
    after = wait_for_change(page, before, min_fraction=0.05)
    page.locator("#params-sibson-weights").wait_for()
    docs_screenshot(page, "plugin")
    # a generated parameter widget drives the plugin
    choose(page, "p_sibson_weights__field", "sum")
    wait_for_change(page, after)
    choose(page, "plugin-select", "posed model")
    wait_for_change(page, after)


def test_fap_timeline_loads_and_steps(page, tmp_path):
    before = show_posed_model(page)
    frames = [frame_from_values({"open_jaw": v}, number=k)
              for k, v in enumerate((0, 500, 1000))]
    path = write_fap(tmp_path / "jaw.fap", FapStream("2.1", "jaw", 25.0, 3), frames)
    page.locator("#fap-upload").set_input_files(str(path))
    label = page.locator("#frame-label")
    label.wait_for()
    assert "frame 1 / 3" in label.inner_text()
    assert "jaw.fap: 3 frames at 25 fps" in page.locator("#timeline-name").inner_text()
    first = view_image(page)
    page.locator("#step-forward").click()
    page.wait_for_function(
        "document.querySelector('#frame-label').innerText.includes('frame 2 / 3')")
    second = wait_for_change(page, first)
    assert image_difference(second, before) > 0.002
    docs_screenshot(page, "timeline")
    # play runs through the frames (wrapping) until paused
    page.locator("#play-btn").click()
    page.wait_for_function(
        "document.querySelector('#frame-label').innerText.includes('frame 1 / 3')")
    page.locator("#play-btn").click()
    page.locator("#play-btn .mdi-play").wait_for()
    # scrubbing: the frame slider's End key jumps to the last frame
    thumb = page.locator(".v-slider:has(#frame-slider) .v-slider-thumb")
    thumb.focus()
    thumb.press("End")
    page.wait_for_function(
        "document.querySelector('#frame-label').innerText.includes('frame 3 / 3')")


def test_malformed_fap_shows_an_error_and_keeps_the_timeline(page, tmp_path):
    good = tmp_path / "good.fap"
    write_fap(good, FapStream("2.1", "good", 25.0, 2),
              [frame_from_values({"open_jaw": v}, number=k) for k, v in enumerate((0, 300))])
    page.locator("#fap-upload").set_input_files(str(good))
    page.locator("#timeline-name", has_text="good.fap").wait_for()
    bad = tmp_path / "broken.fap"
    bad.write_text("2.1 broken 25 2\n0 1 0\nnot numbers\n", encoding="utf-8")
    page.locator("#fap-upload").set_input_files(str(bad))
    error = page.locator("#error-message")
    error.wait_for()
    assert error.inner_text().startswith("broken.fap:2: expected")
    docs_screenshot(page, "error")
    # the server keeps running and keeps what was loaded
    assert "good.fap" in page.locator("#timeline-name").inner_text()
    page.locator("#step-forward").click()
    page.wait_for_function(
        "document.querySelector('#frame-label').innerText.includes('frame 2 / 2')")


def test_click_selects_the_nearest_feature_point(page):
    show_posed_model(page)
    title = page.locator("#fp-title")
    was = title.inner_text()
    box = page.locator("#view").bounding_box()
    # the nose tip sits near the middle of the default front view
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] * 0.55)
    page.wait_for_function(
        "(was) => document.querySelector('#fp-title').innerText !== was", arg=was)
    fp = title.inner_text().removeprefix("Feature point ").strip()
    from workbench import mpeg4

    assert mpeg4.is_feature_point_id(fp)
    # the selection becomes the default of the plugins' fp parameter
    choose(page, "plugin-select", "(influence-regions)")
    page.locator("#params-influence-regions").wait_for()
    field = page.locator(".v-select:has(#p_influence_regions__fp)")
    assert fp in field.inner_text()
    choose(page, "plugin-select", "posed model")


def test_screenshot_button_offers_a_png(page):
    page.locator("#screenshot-btn").click()
    link = page.locator("#shot-link")
    link.wait_for()
    href = link.get_attribute("href")
    response = page.request.get(urljoin(page.url, href))
    assert response.ok
    from PIL import Image

    img = Image.open(io.BytesIO(response.body()))
    assert img.format == "PNG" and img.size[0] > 100
    with page.expect_download() as download:
        link.click()
    assert download.value.suggested_filename.endswith(".png")


def test_a_second_browser_is_refused_while_the_first_keeps_working(browser, server_url, page):
    other = browser.new_context(viewport={"width": 900, "height": 500})
    try:
        second = other.new_page()
        second.set_default_timeout(PAGE_TIMEOUT_MS)
        response = second.goto(server_url)
        assert response.status == 503
        second.locator("#workbench-in-use").wait_for()
        text = second.inner_text("body")
        assert "This workbench is in use" in text and "facewb serve MODEL --port" in text
        docs_screenshot(second, "in-use")
        # the first browser keeps working: a FAP slider still deforms its model
        before = show_posed_model(page)
        page.locator("#fap-group-2 .v-expansion-panel-title").click()
        thumb = page.locator(".v-slider:has(#fap-slider-3) .v-slider-thumb")
        thumb.focus()
        thumb.press("End")
        after = wait_for_change(page, before, min_fraction=0.01)
        page.locator("#reset-faps").click()
        wait_for_change(page, after)
        # once it leaves, the second browser gets the workbench
        page.context.close()
        goto_workbench(second, server_url)
        wait_for_picture(second)
        assert second.locator("#fap-panels .v-expansion-panel").count() == 10
    finally:
        other.close()
