"""Screenshot regression fixture.

``image_regression(name, image)`` compares an (h, w, 3) image with
``tests/plotting/baselines/<name>.png`` (workbench.view.regression.check_image);
a failure writes ``<name>.new.png`` and ``<name>.diff.png`` into
``tests/plotting/_failed/`` for review. ``make baselines`` (pytest
``--reset-baselines``) rewrites the baselines on purpose.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from workbench.view.regression import DEFAULT_TOLERANCE, check_image

HERE = Path(__file__).parent
BASELINES = HERE / "baselines"
FAILED = HERE / "_failed"


@pytest.fixture(scope="session")
def model_a():
    """generic-a, shared by the plugin tests (models are read-only)."""
    from workbench.datasets import resolve_model

    return resolve_model("generic-a")


@pytest.fixture(scope="session")
def session_a(model_a):
    """A session on generic-a with the default rig (path length along edges, smooth border),
    built once for all plugin tests."""
    from workbench.view.session import Session

    return Session.of(model_a)


@pytest.fixture
def image_regression(request):
    reset = request.config.getoption("--reset-baselines")

    def check(name: str, image, tolerance: float = DEFAULT_TOLERANCE):
        result = check_image(image, BASELINES / f"{name}.png", name=name, tolerance=tolerance,
                             failed_dir=FAILED, reset=reset)
        assert result.passed, result.message()
        return result

    return check
