"""Fixtures for the browser tests: a web workbench server and a headless Chromium page.

The server runs in a subprocess (``python -m workbench.app``) on a free
loopback port, once per test module. Chromium is Debian's ``/usr/bin/chromium``
(``FACEWB_CHROMIUM`` overrides it), driven by Playwright's sync API; the tests
skip with the reason when it or Playwright is absent. Playwright never
downloads a browser here.

The helpers that wait on the page are in ``browsing.py`` (a helper module,
imported by bare name); the ``page`` fixture here (a fresh page with the first
picture drawn) is its ``workbench_page``, for every browser test module.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path(os.environ.get("FACEWB_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
]
#: Generous: the server builds the model's rig (seconds) before it listens.
SERVER_START_TIMEOUT_S = 300.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def sync_playwright():
    if not CHROMIUM.exists():
        pytest.skip(f"needs Chromium at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("needs the playwright package")
    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(sync_playwright):
    b = sync_playwright.chromium.launch(
        executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS
    )
    yield b
    b.close()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """The work folder of this module's server (saves from the page go inside it)."""
    return tmp_path_factory.mktemp("work").resolve()


def start_server(args: list[str], log: Path, url: str | None = None,
                 env: dict[str, str] | None = None):
    """Start ``python -m workbench.app ARGS --port P`` and wait until ``url`` (default the
    page on loopback) answers; yields (url, process); stopped afterwards. ``env``: more
    environment variables for the server."""
    port = _free_port()
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", **(env or {}))
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "workbench.app", *args, "--port", str(port)],
            cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT,
        )
    base = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + SERVER_START_TIMEOUT_S
    try:
        while True:
            if proc.poll() is not None:
                pytest.fail(f"the server exited with {proc.returncode}:\n{log.read_text()}")
            try:
                with urllib.request.urlopen(url or base, timeout=2):
                    break
            except urllib.error.HTTPError:
                break  # it answers (a refusal is an answer)
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                if time.monotonic() > deadline:
                    pytest.fail(f"the server did not answer within {SERVER_START_TIMEOUT_S} s")
                time.sleep(0.25)  # polling for the port, not synchronising the test
        yield base, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def server_url(browser, workdir, tmp_path_factory):
    """URL of a web workbench on generic-a (started after the browser check, so it skips first)."""
    log = tmp_path_factory.mktemp("server") / "server.log"
    args = ["generic-a", "--no-token", "--workdir", str(workdir),
            "--log", str(log.with_suffix(".wb.log"))]
    yield from (url for url, _ in start_server(args, log))


@pytest.fixture
def page(browser, server_url):
    """A fresh page on this module's workbench, with the first picture drawn."""
    from browsing import workbench_page

    yield from workbench_page(browser, server_url)
