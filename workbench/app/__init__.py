"""The web workbench (trame): ``make_app`` builds it, ``serve`` runs it; see ``docs/web.md``."""

from __future__ import annotations

from workbench.app.server import make_app, serve

__all__ = ["make_app", "serve"]
