"""Helpers the browser tests share: opening the workbench and waiting on the page.

Every wait is on the page itself: the picture is compared before and after an
action by polling screenshots of the view until it changes (or a generous
timeout fails the test), and texts are awaited with Playwright's auto-waiting
locators. Never a fixed sleep. Imported by bare name (``from browsing import
...``): pytest puts this folder on ``sys.path`` for its test modules and its
conftest.py.
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]

#: Waits on the page (a render round trip, or a rig build, on a loaded 2-core machine). Generous:
#: a passing wait returns as soon as the page is ready, only a failing one waits this long.
PAGE_TIMEOUT_MS = 60_000


def workbench_page(browser, url: str, size: tuple[int, int] = (1280, 800),
                   errors: list[str] | None = None):
    """Generator behind the ``page`` fixtures: a fresh page on the workbench at ``url`` in a
    new browser context of ``size``, with the first picture drawn; the context closes
    afterwards. ``errors``, if given, collects the page's errors from before its load
    (:func:`record_errors`)."""
    context = browser.new_context(viewport={"width": size[0], "height": size[1]},
                                  accept_downloads=True)
    try:
        pg = context.new_page()
        pg.set_default_timeout(PAGE_TIMEOUT_MS)
        if errors is not None:
            record_errors(pg, into=errors)
        goto_workbench(pg, url)
        wait_for_picture(pg)
        yield pg
    finally:
        context.close()


#: ``with open_page(browser, url, size, errors) as pg:`` - :func:`workbench_page` as a block.
open_page = contextlib.contextmanager(workbench_page)


def view_image(page) -> np.ndarray:
    """The view as the browser shows it: (h, w, 3) uint8."""
    from PIL import Image

    # the overlays (messages, feature-point card) are hidden: only the picture counts
    png = page.locator("#view").screenshot(style=".wb-overlay { visibility: hidden; }")
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def poll(page, condition, what: str, timeout_ms: int = PAGE_TIMEOUT_MS):
    """Call ``condition()`` until it returns something other than ``None``; return that."""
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

    poll(page, admitted, "the workbench to be free (the previous browser to disconnect)")


def record_errors(page, into: list[str] | None = None) -> list[str]:
    """Start recording what a page must not produce: console errors, uncaught exceptions and
    HTTP errors; returns the list it fills (``into``, or a new one). The "in use" refusal
    (503) while the previous test's browser still counts as connected is not counted
    (goto_workbench tries again)."""
    errors: list[str] = [] if into is None else into

    def console(m) -> None:
        if m.type == "error" and "status of 503" not in m.text:
            errors.append(m.text)

    def response(r) -> None:
        if r.status >= 400 and r.status != 503:
            errors.append(f"{r.status} {r.request.method} {r.url}")

    page.on("console", console)
    page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
    page.on("response", response)
    return errors


def wait_for_picture(page) -> np.ndarray:
    """Wait until the view shows a rendered face (not the white loading canvas), at the
    view's size, settled; returns it."""
    page.wait_for_function("window.facewbView && window.facewbView.drawn > 0")

    seen = []

    def drawn_and_settled():
        # the side panels slide in as the page loads and the view resizes under them: wait
        # until the picture has the view's size and two in a row agree, or a later change
        # is taken for an action's
        img = view_image(page)
        coloured = (img.astype(int).sum(axis=2) < 600).mean()
        (pw, ph), (vw, vh) = picture_and_view_size(page)
        fits = abs(pw - vw) <= 1 and abs(ph - vh) <= 1
        settled = bool(seen) and image_difference(img, seen[-1]) == 0.0
        seen.append(img)
        return img if coloured > 0.05 and fits and settled else None

    return poll(page, drawn_and_settled, "the first rendered picture")


def image_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than a little (JPEG/PNG noise)."""
    if a.shape != b.shape:
        return 1.0
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 24).mean())


def wait_for_change(page, before: np.ndarray, min_fraction: float = 0.002) -> np.ndarray:
    """Wait until the view differs from ``before`` in at least ``min_fraction`` of its pixels,
    in a picture of the view's size (after a slider move or a playback frame the smaller
    interactive picture comes first, the full-size one a moment later)."""
    def changed():
        img = view_image(page)
        (pw, ph), (vw, vh) = picture_and_view_size(page)
        fits = abs(pw - vw) <= 1 and abs(ph - vh) <= 1
        return img if fits and image_difference(img, before) >= min_fraction else None

    return poll(page, changed, "the picture to change")


def picture_and_view_size(page) -> tuple[tuple[int, int], tuple[int, int]]:
    """The pixel size of the picture the view shows (the last one its canvas drew) and the
    view element's size in device pixels: they differ when the picture is stretched into
    the view."""
    sizes = page.evaluate("""() => {
      const box = document.querySelector('#view').getBoundingClientRect();
      const dpr = window.devicePixelRatio || 1;
      return [window.facewbView.size,
              [Math.round(box.width * dpr), Math.round(box.height * dpr)]];
    }""")
    return tuple(sizes[0]), tuple(sizes[1])


def assert_picture_fits_view(page) -> None:
    """The shown picture has the view's own size (within a pixel of rounding), so the page
    does not stretch it."""
    (pw, ph), (vw, vh) = picture_and_view_size(page)
    assert abs(pw - vw) <= 1 and abs(ph - vh) <= 1, (
        f"picture {pw}x{ph} shown in a {vw}x{vh} view (stretched)")


def content_aspect(img: np.ndarray) -> float:
    """Width over height of the box round what is drawn (the pixels that are not the white
    background; the view's 2-pixel edge left out)."""
    inner = img[2:-2, 2:-2].astype(int)
    ys, xs = np.nonzero(inner.sum(axis=2) < 720)
    return (xs.max() - xs.min() + 1) / (ys.max() - ys.min() + 1)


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
