"""Who may use a web workbench server, and where it may read and write files.

Served beyond loopback (``facewb serve --host 0.0.0.0``), anyone who reaches
the port could drive the server. As Jupyter does, the server then requires a
random token (:func:`new_token`): the start-up URL carries it as ``?token=…``;
the first page load with it sets a cookie (:data:`TOKEN_COOKIE`) that the
page's later requests (scripts, the websocket, downloads) carry. A request
with neither gets :func:`token_refusal_page` with HTTP 403
(:func:`token_middleware`). ``--no-token`` is accepted only on loopback
(:func:`check_token_policy`).

Files the page names (saved feature points, the photo calibration's output
folder) must resolve inside the work folder (``--workdir``):
:func:`confine` refuses a path that escapes it (``..``, a symlink, an
absolute path elsewhere) with a :class:`~workbench.errors.WorkbenchError`
the page shows.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from pathlib import Path

from workbench.errors import WorkbenchError

#: Cookie holding the token after the first page load.
TOKEN_COOKIE = "facewb_token"
#: Query parameter of the start-up URL.
TOKEN_PARAM = "token"


def new_token() -> str:
    """A fresh random token (URL-safe, 192 bits)."""
    return secrets.token_urlsafe(24)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) is reachable only from this machine."""
    if host in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_token_policy(host: str, token: str | None, no_token: bool) -> str | None:
    """The token a server on ``host`` requires (``None``: none), or why the options are refused.

    Parameters
    ----------
    host
        The address the server listens on.
    token
        A token given by the user (``None``: a random one when needed).
    no_token
        ``--no-token``: serve without a token, accepted on loopback only.

    Raises
    ------
    WorkbenchError
        ``--no-token`` beyond loopback, or with a token given.
    """
    if no_token:
        if token:
            raise WorkbenchError("--no-token and --token exclude each other")
        if not is_loopback(host):
            raise WorkbenchError(f"--no-token is refused for --host {host}: beyond loopback "
                                 "anyone who reaches the port could drive the server; keep "
                                 "the token (printed in the start-up URL)")
        return None
    return token or new_token()


def token_refusal_page() -> str:
    """The HTML of a request without the right token (HTTP 403)."""
    return """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>MPEG-4 face workbench: token needed</title>
<style>body { font-family: sans-serif; max-width: 40em; margin: 4em auto; line-height: 1.5; }
code { background: #eee; padding: 0.1em 0.3em; }</style></head>
<body id="workbench-token-refused">
<h1>This workbench needs its token</h1>
<p>The server was started with a token, and this request did not carry it (or
carried a wrong one). Open the URL the server printed when it started, the one
ending in <code>?token=…</code>; the token is kept in a cookie after that.</p>
<p>Whoever started the server can find the URL in its terminal output or in its
log file.</p>
</body></html>
"""


def token_middleware(token: str):
    """An aiohttp middleware refusing (403) every request without ``token``.

    The token is accepted from the ``token`` query parameter (then set as the
    :data:`TOKEN_COOKIE` cookie), the cookie, or an ``Authorization: token
    …`` header; compared in constant time.
    """
    from aiohttp import web

    def matches(value: str | None) -> bool:
        return bool(value) and hmac.compare_digest(value.encode(), token.encode())

    @web.middleware
    async def middleware(request, handler):
        given = request.query.get(TOKEN_PARAM)
        header = request.headers.get("Authorization", "")
        from_header = header[6:].strip() if header.lower().startswith("token ") else None
        if not (matches(given) or matches(request.cookies.get(TOKEN_COOKIE))
                or matches(from_header)):
            return web.Response(status=403, text=token_refusal_page(),
                                content_type="text/html")
        response = await handler(request)
        if matches(given):
            response.set_cookie(TOKEN_COOKIE, token, path="/", httponly=True,
                                samesite="Strict")
        return response

    return middleware


def confine(path: str | Path, workdir: Path, what: str = "path") -> Path:
    """``path`` resolved (relative to ``workdir``), refused when it is outside ``workdir``.

    Parameters
    ----------
    path
        What the page gave (``~`` is not expanded: it names the server user's home).
    workdir
        The work folder (resolved).
    what
        What the path is for, for the message.

    Raises
    ------
    WorkbenchError
        The resolved path (symlinks followed) is not ``workdir`` or inside it.
    """
    p = Path(path)
    resolved = (p if p.is_absolute() else workdir / p).resolve()
    root = workdir.resolve()
    if resolved != root and root not in resolved.parents:
        raise WorkbenchError(f"{path}: refused: the {what} must be inside the work folder "
                             f"{root} (facewb serve --workdir)")
    return resolved

