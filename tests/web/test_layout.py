"""Side panels a narrow window starts with folded (issue 18: the layout gets out of the view's
way). Oracle: the widths worked out by hand from the panels' widths and the view's share."""

from __future__ import annotations

import pytest

from workbench.app.server import LEFT_WIDTH, MIN_VIEW_SHARE, RIGHT_WIDTH, panels_that_fit


@pytest.mark.parametrize(("width", "expected"), [
    (1280, (True, True)),   # 620 px of view >= 576
    (1100, (True, False)),  # both: 440 < 495; left only: 760
    (800, (True, False)),   # both: 140; left only: 460 >= 360
    (600, (False, False)),  # left only: 260 < 270
])
def test_panels_that_fit(width, expected):
    assert panels_that_fit(width) == expected
    left, right = expected
    view = width - LEFT_WIDTH * left - RIGHT_WIDTH * right
    assert view >= MIN_VIEW_SHARE * width
