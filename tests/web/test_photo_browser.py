"""The *Calibrate from photos* panel in a real browser (headless Chromium through Playwright).

Photos of generic-b with their exact sidecars (``render_photo``) are uploaded
to a server on generic-a; a marker is dragged with the mouse (down / move /
up on the SVG overlay) and its pixel coordinates must change by the drag
converted to image pixels; deleted and added back with a click, it must come
back at the clicked pixel; Calibrate must show the report and the before /
after renders; Save must refuse a missing directory and then write into the
typed one and offer the files; Use must make the calibrated model
the page's model. Waits are on the page, never fixed sleeps (see
browsing.py); skipped without Chromium (conftest.py).
"""

from __future__ import annotations

import re
from urllib.parse import urljoin

import pytest
from browsing import (
    PAGE_TIMEOUT_MS,
    docs_screenshot,
    view_image,
    wait_for_change,
    wait_for_picture,
)

from workbench.datasets import resolve_model
from workbench.prepare.photos import read_photo_points, write_photo_points
from workbench.view.photoshoot import render_photo

#: Calibration plus four renders on a loaded 2-core machine; Use builds a rig.
CALIBRATE_TIMEOUT_MS = 120_000
#: The point that is dragged (both views see it; well away from the others).
DRAGGED = "9.3"


@pytest.fixture(scope="module")
def photo_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("photos")
    b = resolve_model("generic-b")
    for view in ("front", "side"):
        pp = render_photo(b, view, d / f"{view}.png", size=(600, 600))
        write_photo_points(pp, d / f"{view}.json")
    return d


@pytest.fixture(scope="module")
def page(browser, server_url):
    """One page for the module's tests, which run in order (load, drag, calibrate, use)."""
    context = browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
    pg = context.new_page()
    pg.set_default_timeout(PAGE_TIMEOUT_MS)
    pg.goto(server_url)
    wait_for_picture(pg)
    yield pg
    context.close()


def _centre(box):
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def _selected_uv(page, view: str) -> tuple[float, float]:
    text = page.locator(f"#photo-{view}-selected").inner_text()
    m = re.search(r"u (-?[\d.]+), v (-?[\d.]+) px", text)
    assert m, text
    return float(m.group(1)), float(m.group(2))


#: Pictures of the main view taken by one test and compared by a later one.
_seen: dict = {}


def test_photos_load_with_their_points(page, photo_files):
    _seen["before"] = view_image(page)
    page.locator("#photo-open").click()
    page.locator("#photo-panel").wait_for()
    for view in ("front", "side"):
        page.locator(f"#photo-{view}-upload").set_input_files(str(photo_files / f"{view}.png"))
        page.locator(f"#photo-{view}-svg circle").first.wait_for()
        page.locator(f"#photo-{view}-sidecar").set_input_files(str(photo_files / f"{view}.json"))
        page.locator(f"#photo-{view}-caption", has_text=f"points from {view}.json").wait_for()
        n = len(read_photo_points(photo_files / f"{view}.json").points)
        assert page.locator(f"#photo-{view}-svg circle[id^='photo-{view}-pt-']").count() == n
    # the sidecars carry the cameras: the model is drawn with them, and generic-a misfits
    caption = page.locator("#photo-front-caption").inner_text()
    assert "sidecar camera" in caption
    assert float(re.search(r"misfit up to ([\d.]+) px", caption).group(1)) > 1.0


def test_dragging_a_marker_moves_the_point(page, photo_files):
    u0, v0 = read_photo_points(photo_files / "front.json").points[DRAGGED]
    marker = page.locator(f"#photo-front-pt-{DRAGGED.replace('.', '_')}")
    svg = page.locator("#photo-front-svg").bounding_box()
    x, y = _centre(marker.bounding_box())
    dx, dy = 24.0, 12.0
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + dx / 2, y + dy / 2)
    page.mouse.move(x + dx, y + dy)
    page.mouse.up()
    page.locator("#photo-front-selected", has_text=f"selected {DRAGGED} (front)").wait_for()
    page.wait_for_function(
        "(was) => !document.querySelector('#photo-front-selected').innerText.includes(was)",
        arg=f"u {u0:.1f}, v {v0:.1f}")
    u, v = _selected_uv(page, "front")
    per_px = 600 / svg["width"]  # image pixels per screen pixel
    assert u - u0 == pytest.approx(dx * per_px, abs=1.5 * per_px)
    assert v - v0 == pytest.approx(dy * per_px, abs=1.5 * per_px)
    # the marker is drawn there (relative to the photo: the dialog may have scrolled)
    now = page.locator("#photo-front-svg").bounding_box()
    nx, ny = _centre(marker.bounding_box())
    assert (nx - now["x"] - (x - svg["x"]), ny - now["y"] - (y - svg["y"])) == pytest.approx(
        (dx, dy), abs=1.5)
    docs_screenshot(page, "photo-points")


def test_a_point_is_deleted_and_added_back_with_a_click(page, photo_files):
    """Delete the selected (dragged) point, then add it back where it was: choose its id
    under *add a point* and click on the photo; the click's image pixels become the point."""
    marker = page.locator(f"#photo-front-pt-{DRAGGED.replace('.', '_')}")
    svg = page.locator("#photo-front-svg")
    x, y = _centre(marker.bounding_box())
    box = svg.bounding_box()
    rx, ry = x - box["x"], y - box["y"]  # the hint line below moves the photo down
    u0, v0 = _selected_uv(page, "front")
    n = page.locator("#photo-front-svg circle[id^='photo-front-pt-']").count()
    page.locator("#photo-front-delete").click()
    marker.wait_for(state="detached")
    assert page.locator("#photo-front-svg circle[id^='photo-front-pt-']").count() == n - 1
    field = page.locator(".v-autocomplete:has(#photo-front-add) input")
    field.click()
    field.press_sequentially(DRAGGED)
    page.locator(".v-overlay--active .v-list-item",
                 has_text=re.compile(rf"^\s*{re.escape(DRAGGED)}\s*$")).first.click()
    page.locator("#photo-front-add-hint", has_text=f"place {DRAGGED}").wait_for()
    page.wait_for_function("!document.querySelector('.v-menu.v-overlay--active')")
    docs_screenshot(page, "photo-add")
    box = svg.bounding_box()
    page.mouse.click(box["x"] + rx, box["y"] + ry)
    marker.wait_for()
    page.locator("#photo-front-selected", has_text=f"selected {DRAGGED} (front)").wait_for()
    assert page.locator("#photo-front-svg circle[id^='photo-front-pt-']").count() == n
    per_px = 600 / box["width"]
    u, v = _selected_uv(page, "front")
    assert (u, v) == pytest.approx((u0, v0), abs=1.5 * per_px)
    page.locator("#photo-front-add-hint").wait_for(state="detached")  # placed: mode ends


def test_calibrate_shows_the_report_and_save_offers_the_files(page, workdir):
    tmp_path = workdir / "photocal"  # saves go inside the server's work folder
    tmp_path.mkdir()
    page.locator("#photo-calibrate").click()
    report = page.locator("#photo-report")
    report.wait_for(timeout=CALIBRATE_TIMEOUT_MS)
    text = report.inner_text()
    for key in ("largest residual", "y disagreement of the views", "flipped triangles"):
        assert key in text
    page.wait_for_function(
        "document.querySelectorAll('#photo-renders img').length === 4 && "
        "[...document.querySelectorAll('#photo-renders img')].every(i => i.naturalWidth > 0)",
        timeout=CALIBRATE_TIMEOUT_MS)
    # the calibrated model's outline is drawn over both photos
    assert page.locator("#photo-front-svg path").nth(1).get_attribute("d")
    docs_screenshot(page, "photo-calibrated")
    # a directory that does not exist is refused in the panel, and nothing is written
    missing = tmp_path / "missing"
    page.locator("#photo-save-dir").fill(str(missing))
    page.locator("#photo-save").click()
    page.locator("#photo-error", has_text=f"{missing}: no such directory").wait_for()
    assert not missing.exists() and not page.locator("#photo-saved").is_visible()
    page.locator("#photo-save-dir").fill(str(tmp_path))
    page.locator("#photo-save").click()
    links = page.locator("#photo-saved a.photo-download")
    links.first.wait_for()
    names = links.all_inner_texts()
    assert "generic-a-photocal.wrl" in names and "generic-a-photocal-front.json" in names
    assert page.locator("#photo-saved-dir").inner_text().startswith(f"saved in {tmp_path} ")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    wrl = links.filter(has_text="generic-a-photocal.wrl")
    response = page.request.get(urljoin(page.url, wrl.get_attribute("href")))
    assert response.ok and response.body() == (tmp_path / "generic-a-photocal.wrl").read_bytes()


def test_use_makes_the_calibrated_model_the_pages_model(page):
    page.locator("#photo-use").click()
    page.locator("#photo-panel").wait_for(state="hidden")
    page.locator(".v-select:has(#model-select)", has_text="calibrated from photos").wait_for(
        timeout=CALIBRATE_TIMEOUT_MS)
    wait_for_change(page, _seen["before"], min_fraction=0.01)
