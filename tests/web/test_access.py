"""Who may use a web workbench and where it may write (workbench.app.access), without a browser:
the token policy, the token middleware on a small aiohttp app, and path confinement."""

from __future__ import annotations

import asyncio
import subprocess
import sys

import pytest

from workbench.app.access import (
    TOKEN_COOKIE,
    check_token_policy,
    confine,
    is_loopback,
    token_middleware,
)
from workbench.errors import WorkbenchError


def test_loopback_addresses():
    for host in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost"):
        assert is_loopback(host), host
    for host in ("0.0.0.0", "::", "192.168.1.5", "example.org", ""):
        assert not is_loopback(host), host


def test_token_policy_needs_a_token_beyond_loopback():
    assert len(check_token_policy("0.0.0.0", None, False)) >= 30  # a random one
    assert check_token_policy("0.0.0.0", None, False) != check_token_policy("0.0.0.0", None,
                                                                           False)
    assert check_token_policy("0.0.0.0", "given", False) == "given"
    assert check_token_policy("127.0.0.1", None, True) is None
    with pytest.raises(WorkbenchError, match="--no-token is refused for --host 0.0.0.0"):
        check_token_policy("0.0.0.0", None, True)
    with pytest.raises(WorkbenchError, match="exclude each other"):
        check_token_policy("127.0.0.1", "t", True)


def test_serve_refuses_no_token_beyond_loopback():
    run = subprocess.run([sys.executable, "-m", "workbench.app", "generic-a", "--host",
                          "0.0.0.0", "--no-token"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    assert "--no-token is refused for --host 0.0.0.0" in run.stderr


def test_token_middleware_refuses_without_the_token_and_keeps_a_cookie():
    from aiohttp import CookieJar, web
    from aiohttp.test_utils import TestClient, TestServer

    async def index(request):
        return web.Response(text="the workbench", content_type="text/html")

    async def scenario():
        app = web.Application(middlewares=[token_middleware("s3cret")])
        app.router.add_get("/index.html", index)
        app.router.add_get("/ws", index)
        client = TestClient(TestServer(app), cookie_jar=CookieJar(unsafe=True))
        await client.start_server()
        try:
            for url in ("/index.html", "/index.html?token=wrong", "/ws"):
                r = await client.get(url)
                text = await r.text()
                assert r.status == 403 and "needs its token" in text and "the workbench" \
                    not in text, url
            r = await client.get("/index.html", headers={"Authorization": "token s3cret"})
            assert r.status == 200
            r = await client.get("/index.html?token=s3cret")
            assert r.status == 200 and await r.text() == "the workbench"
            assert TOKEN_COOKIE in {c.key for c in client.session.cookie_jar}
            assert (await client.get("/ws")).status == 200  # the cookie carries it now
        finally:
            await client.close()

    asyncio.run(scenario())


def test_confine_keeps_paths_inside_the_work_folder(tmp_path):
    work = (tmp_path / "work").resolve()
    (work / "a").mkdir(parents=True)
    (work / "link").symlink_to(tmp_path)
    assert confine("a/x.fp.json", work) == work / "a" / "x.fp.json"
    assert confine(work / "a", work) == work / "a"
    assert confine(".", work) == work
    for bad in ("../x", "a/../../x", str(tmp_path / "x"), "/etc/passwd", "link/x",
                "/root/x"):
        with pytest.raises(WorkbenchError, match="inside the work folder"):
            confine(bad, work, "file")
