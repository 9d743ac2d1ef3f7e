"""One browser per web workbench server: the gate that refuses a second one.

trame keeps one state per server process, so two browsers on one server
would drive the same workspace. The gate lets exactly one browser in: the
*owner*, told apart from others by a cookie (:data:`COOKIE`) the server sets
when it serves the page. While the owner is connected (its websocket is
open), any other browser asking for the page gets :func:`refusal_page`
instead, which says how to start another server; the owner keeps working and
may reload. When the owner's last websocket closes, the next browser to load
the page becomes the owner.

:class:`SessionGate` is the bookkeeping (pure, testable without a server);
:func:`gate_middleware` is the thin aiohttp adapter that applies it to the
page and websocket requests of the trame server.
"""

from __future__ import annotations

import html
import uuid

#: Cookie that identifies a browser to the gate.
COOKIE = "facewb_client"

#: Paths that serve the page (``/`` redirects to ``/index.html``).
PAGE_PATHS = ("/", "/index.html")


class SessionGate:
    """Which browser owns the workbench.

    A browser is a token (the cookie's value). The owner is the token whose
    websocket is open; with no websocket open there is no owner.
    """

    def __init__(self) -> None:
        self.owner: str | None = None
        self.connections = 0

    def admits(self, token: str) -> bool:
        """Whether the page may be served to ``token`` (no owner, or ``token`` is the owner)."""
        return self.owner is None or token == self.owner

    def connect(self, token: str) -> bool:
        """A websocket of ``token`` opens; ``False`` (refuse it) when another browser owns."""
        if not self.admits(token):
            return False
        self.owner = token
        self.connections += 1
        return True

    def disconnect(self, token: str) -> None:
        """A websocket admitted by :meth:`connect` closed; the last one frees the workbench."""
        if token != self.owner:
            return
        self.connections = max(0, self.connections - 1)
        if self.connections == 0:
            self.owner = None


def refusal_page(host: str, port: int | None) -> str:
    """The HTML a second browser gets: the workbench is in use, and how to start another.

    Parameters
    ----------
    host, port
        Where this server listens (the suggested new server takes the next port).
    """
    other = (port or 8080) + 1
    h = html.escape(host)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>MPEG-4 face workbench: in use</title>
<style>body {{ font-family: sans-serif; max-width: 40em; margin: 4em auto; line-height: 1.5; }}
code {{ background: #eee; padding: 0.1em 0.3em; }}</style></head>
<body id="workbench-in-use">
<h1>This workbench is in use</h1>
<p>Another browser is connected to this workbench server. A server holds one
workbench session (one model, one set of FAPs, one camera), so only one browser
at a time can drive it; the connected one keeps working undisturbed.</p>
<p>To work on your own, start another server on a free port and open it:</p>
<p><code>facewb serve MODEL --port {other}</code> (or
<code>python -m workbench.app MODEL --port {other}</code>), then
<a href="http://{h}:{other}/">http://{h}:{other}/</a>.</p>
<p>This page becomes the workbench once the other browser disconnects:
<a href="/">try again</a>.</p>
</body></html>
"""


def gate_middleware(gate: SessionGate):
    """An aiohttp middleware that applies ``gate`` to the page and websocket requests.

    A refused page request gets :func:`refusal_page` with status 503; a
    refused websocket upgrade (two pages loaded at the same instant) gets 403.
    Other requests (scripts, styles, downloads) pass.
    """
    from aiohttp import web

    @web.middleware
    async def middleware(request, handler):
        token = request.cookies.get(COOKIE)
        if request.headers.get("Upgrade", "").lower() == "websocket":
            token = token or uuid.uuid4().hex  # without the cookie: a stranger
            if not gate.connect(token):
                return web.Response(status=403, text="this workbench is in use by another "
                                    "browser; reload the page for how to start another")
            try:
                return await handler(request)
            finally:
                gate.disconnect(token)
        if request.path not in PAGE_PATHS:
            return await handler(request)
        new = token or uuid.uuid4().hex
        if not gate.admits(new):
            host, _, port = request.host.rpartition(":")
            return web.Response(status=503, text=refusal_page(
                host or request.host, int(port) if port.isdigit() else None),
                content_type="text/html", headers={"Retry-After": "5"})
        response = await handler(request)
        if token is None:
            response.set_cookie(COOKIE, new, path="/", httponly=True, samesite="Strict")
        return response

    return middleware
