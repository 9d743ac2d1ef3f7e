"""Test photos for the two-photo calibration (importable as ``photoshoot``: tests/conftest.py's
folder is on ``sys.path``).

:func:`render_photo` renders a model with an orthographic camera and returns the
exact pixel positions of its feature points, so that calibrating from the
photos has a known answer. It lives in :mod:`workbench.view.photoshoot` (which
``facewb photo-template`` also uses); rendering itself (view/render.py) does
not depend on calibration.
"""

from __future__ import annotations

from workbench.view.photoshoot import render_photo

__all__ = ["render_photo"]

