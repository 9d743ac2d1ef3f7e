"""A workbench served beyond loopback (``--host 0.0.0.0``) in a real browser: its start-up URL
carries a token, a request without it is refused (HTTP 403, a page saying why), and a save
outside ``--workdir`` is refused in the page. Skipped without Chromium (conftest.py)."""

from __future__ import annotations

import re
import urllib.error
import urllib.request

import pytest
from browsing import PAGE_TIMEOUT_MS, wait_for_picture
from conftest import start_server


@pytest.fixture(scope="module")
def shared_server(browser, workdir, tmp_path_factory):
    """(base URL on loopback, the printed URL with its token, the server's output file)."""
    log = tmp_path_factory.mktemp("server") / "server.log"
    for base, _proc in start_server(
            ["generic-a", "--host", "0.0.0.0", "--workdir", str(workdir)], log):
        m = _wait_for_url(log)
        yield base, f"{base}?token={m.group(1)}", log


def _wait_for_url(log):
    import time

    deadline = time.monotonic() + PAGE_TIMEOUT_MS / 1000
    while True:
        m = re.search(r"http://\S+:\d+/\?token=([\w-]+)", log.read_text())
        if m or time.monotonic() > deadline:
            assert m, f"no URL with ?token= printed:\n{log.read_text()}"
            return m
        time.sleep(0.2)  # polling the server's output file, not synchronising the test


def test_without_the_token_the_page_is_refused(browser, shared_server):
    base, _, _ = shared_server
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(base, timeout=30)
    assert refused.value.code == 403
    context = browser.new_context()
    try:
        page = context.new_page()
        response = page.goto(base + "?token=wrong")
        assert response.status == 403
        assert "This workbench needs its token" in page.inner_text("#workbench-token-refused")
    finally:
        context.close()


def test_with_the_token_it_works_and_saves_stay_in_the_work_folder(browser, shared_server,
                                                                    workdir, tmp_path):
    _, url, _ = shared_server
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        page.set_default_timeout(PAGE_TIMEOUT_MS)
        assert page.goto(url).status == 200
        wait_for_picture(page)  # scripts and the websocket got in with the cookie
        page.locator("#fp-edit").check()
        outside = tmp_path / "escape.fp.json"
        page.locator("#points-path").fill(str(outside))
        page.locator("#save-points-btn").click()
        error = page.locator("#error-message")
        error.wait_for()
        assert "inside the work folder" in error.inner_text()
        assert not outside.exists()
        page.locator("#points-path").fill("inside.fp.json")
        page.locator("#save-points-btn").click()
        page.locator("#points-saved", has_text=f"saved {workdir / 'inside.fp.json'}").wait_for()
        assert (workdir / "inside.fp.json").is_file()
    finally:
        context.close()
