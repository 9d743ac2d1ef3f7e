"""The web workbench in a real browser (headless Chromium through Playwright).

Every check waits on the page itself: the picture is compared before and
after an action by polling screenshots of the view until it changes (or a
generous timeout fails the test), and texts are awaited with Playwright's
auto-waiting locators (the helpers are in browsing.py; the ``page`` fixture is
conftest.py's). Skipped when Chromium is absent (see conftest.py).
"""

from __future__ import annotations

import io
from urllib.parse import urljoin

from browsing import (
    PAGE_TIMEOUT_MS,
    assert_picture_fits_view,
    choose,
    docs_screenshot,
    goto_workbench,
    image_difference,
    open_page,
    show_posed_model,
    view_image,
    wait_for_change,
    wait_for_picture,
)

from workbench.animation.fap import FapStream, frame_from_values
from workbench.animation.fapfile import write_fap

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
    assert_picture_fits_view(page)
    choose(page, "plugin-select", "(sibson-weights)")
    after = wait_for_change(page, before, min_fraction=0.05)
    page.locator("#params-sibson-weights").wait_for()
    # the layer's new render window has the view's size: the page does not stretch it
    assert_picture_fits_view(page)
    docs_screenshot(page, "plugin")
    # a generated parameter widget drives the plugin
    choose(page, "p_sibson_weights__field", "sum")
    after = wait_for_change(page, after)
    assert_picture_fits_view(page)
    choose(page, "plugin-select", "posed model")
    back = wait_for_change(page, after)
    assert_picture_fits_view(page)
    assert image_difference(back, before) < 0.002  # the same picture as before the plugin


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


def _slider_value(page, fap: int) -> str:
    return page.locator(f".v-slider:has(#fap-slider-{fap}) .v-slider-thumb").get_attribute(
        "aria-valuenow")


def _wait_for_slider(page, fap: int, value: int) -> None:
    page.wait_for_function(
        "([sel, v]) => document.querySelector(sel).getAttribute('aria-valuenow') === v",
        arg=[f".v-slider:has(#fap-slider-{fap}) .v-slider-thumb", str(value)])


def test_sliders_show_the_timelines_held_values(page, tmp_path):
    show_posed_model(page)
    # frame 1 sets head_pitch and head_yaw, frame 2 only head_yaw: head_pitch is held
    frames = [frame_from_values({"head_pitch": 600, "head_yaw": 0}, number=0),
              frame_from_values({"head_yaw": 900}, number=1)]
    path = write_fap(tmp_path / "nod.fap", FapStream("2.1", "nod", 25.0, 2), frames)
    page.locator("#fap-group-7 .v-expansion-panel-title").click()
    page.locator("#fap-upload").set_input_files(str(path))
    page.locator("#timeline-name", has_text="nod.fap").wait_for()
    _wait_for_slider(page, 48, 600)
    assert _slider_value(page, 49) == "0"
    first = view_image(page)
    page.locator("#step-forward").click()
    page.wait_for_function(
        "document.querySelector('#frame-label').innerText.includes('frame 2 / 2')")
    _wait_for_slider(page, 49, 900)
    assert _slider_value(page, 48) == "600"  # held from frame 1
    turned = wait_for_change(page, first)
    page.locator("#frame-label").scroll_into_view_if_needed()
    docs_screenshot(page, "timeline-sliders")
    # moving a slider edits from the shown values (back to the sliders' frame) ...
    thumb = page.locator(".v-slider:has(#fap-slider-49) .v-slider-thumb")
    thumb.focus()
    thumb.press("Home")  # rotations reach past the coded range (issue 18 item 11)
    _wait_for_slider(page, 49, -78540)
    wait_for_change(page, turned)
    assert _slider_value(page, 48) == "600"
    # ... and stepping shows the timeline's frame again, sliders included
    page.locator("#step-forward").click()
    _wait_for_slider(page, 49, 900)
    page.locator("#reset-faps").click()
    _wait_for_slider(page, 48, 0)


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


def test_a_page_load_and_a_select_menu_log_no_errors(browser, server_url):
    """Issue 18 item 10: no console error on a page load (no "ResizeObserver loop", which a
    select menu as wide as the page set off, and no 405 for the trame client's launcher
    request), nor when the plugin menu opens and a plugin is chosen."""
    errors: list[str] = []
    with open_page(browser, server_url, (1280, 800), errors) as pg:
        assert not errors, errors
        before = show_posed_model(pg)
        choose(pg, "plugin-select", "(sibson-weights)")
        after = wait_for_change(pg, before, min_fraction=0.05)
        choose(pg, "plugin-select", "posed model")
        wait_for_change(pg, after)
        assert not errors, errors
