"""Shared test fixtures.

Tests that need the third-party files and the reference tables in
``../shared`` (next to the repository) use the ``shared`` fixture, which skips
with a clear reason when that folder is absent. ``FACEWB_SHARED`` overrides the
location.
"""

from __future__ import annotations

import pytest
from sharedpaths import shared_path


@pytest.fixture(scope="session", autouse=True)
def _rig_cache(tmp_path_factory):
    """Rigs built by the tests are cached in a temporary folder, never in the user's cache
    (``workbench.animation.rigcache``); a test may still point FACEWB_CACHE_DIR elsewhere."""
    import os

    os.environ.setdefault("FACEWB_CACHE_DIR", str(tmp_path_factory.mktemp("rig-cache")))


@pytest.fixture
def shared():
    """Callable fixture: ``shared("data", "third_party", "x.fap")`` -> Path or skip."""
    return shared_path


@pytest.fixture
def third_party():
    """Callable fixture for ``../shared/data/third_party/<...>``."""
    return lambda *parts: shared_path("data", "third_party", *parts)
