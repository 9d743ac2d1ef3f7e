"""Animation frames (``render.animate``): what each anti-aliasing choice draws.

Oracles: a still of the same pose (``render.model_image``, the stills' multisampling) for
``"msaa"``; the un-smoothed frame for ``"fxaa"``, which may only change pixels at colour edges.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.fap import frame_from_values
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.errors import WorkbenchError
from workbench.view import render

SIZE = (192, 144)


@pytest.fixture(scope="module")
def rig():
    return build_rig(resolve_model("generic-a"))


def _frame0(rig, tmp_path, antialias: str) -> np.ndarray:
    frames = [frame_from_values({"open_jaw": 500, "raise_l_cornerlip": 150})]
    out = render.animate(rig, frames, tmp_path / antialias, size=SIZE, progress=False,
                         antialias=antialias)
    return render.read_png(out / "frame_00000.png")


def test_msaa_frames_are_the_stills(rig, tmp_path):
    posed = rig.pose(frame_from_values({"open_jaw": 500, "raise_l_cornerlip": 150}))
    still = render.model_image(rig.model, SIZE, vertices=posed)
    assert np.array_equal(_frame0(rig, tmp_path, "msaa"), still)


def test_fxaa_changes_only_edge_pixels(rig, tmp_path):
    plain = _frame0(rig, tmp_path, "none").astype(int)
    smooth = _frame0(rig, tmp_path, "fxaa").astype(int)
    changed = np.abs(plain - smooth).max(axis=2) > 2
    assert changed.sum() > 50
    # an edge: a 4-neighbour differs in colour in the un-smoothed frame; FXAA blends along
    # edges, so a changed pixel lies within two pixels of one
    edge = np.zeros(plain.shape[:2], bool)
    dy = np.abs(np.diff(plain, axis=0)).max(axis=2) > 12
    dx = np.abs(np.diff(plain, axis=1)).max(axis=2) > 12
    edge[1:] |= dy
    edge[:-1] |= dy
    edge[:, 1:] |= dx
    edge[:, :-1] |= dx
    near = edge.copy()
    for _ in range(2):
        near = near | np.roll(near, 1, 0) | np.roll(near, -1, 0) | np.roll(near, 1, 1) | np.roll(
            near, -1, 1)
    assert not (changed & ~near).any()


def test_unknown_antialiasing_is_refused(rig, tmp_path):
    with pytest.raises(WorkbenchError, match="antialias 'ssaa'"):
        render.animate(rig, [], tmp_path / "x", progress=False, antialias="ssaa")
