"""Frames drawn by a second renderer in a worker process (``workbench.view.renderpool``).

Oracle: the same poses drawn by the caller's own renderer, one by one. The worker's images
must be identical, wherever each frame was drawn, and a worker that dies hands its frames
back to be drawn by the caller.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.fap import frame_from_values
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.view import render
from workbench.view.renderpool import FrameWorker

SCENE = dict(size=(160, 120), view="front", antialias="none")


@pytest.fixture(scope="module")
def poses():
    rig = build_rig(resolve_model("generic-a"))
    frames = [frame_from_values({"open_jaw": 60.0 * k, "raise_l_cornerlip": 25.0 * k})
              for k in range(12)]
    return rig.model, [rig.pose(f) for f in frames]


def _alone(model, poses):
    pl, draw = render.frame_scene(model, **SCENE)
    try:
        return [draw(p) for p in poses]
    finally:
        pl.close()


def _wait_until_ready(worker):
    import time

    for _ in range(600):
        if worker.can_take() or worker.dead:
            return
        time.sleep(0.05)


def test_worker_frames_equal_the_callers(poses):
    model, posed = poses
    expected = _alone(model, posed)
    pl, draw = render.frame_scene(model, **SCENE)
    worker = FrameWorker(model, SCENE)
    try:
        _wait_until_ready(worker)
        assert not worker.dead
        images = list(render.draw_all(iter(posed), draw, worker))
    finally:
        worker.close()
        pl.close()
    assert len(images) == len(expected)
    for got, want in zip(images, expected, strict=True):
        assert np.array_equal(got, want)


def test_a_dead_worker_hands_its_frames_back(poses):
    model, posed = poses
    expected = _alone(model, posed)
    pl, draw = render.frame_scene(model, **SCENE)
    worker = FrameWorker(model, SCENE)
    held = []

    def dying():
        for k, p in enumerate(posed):
            if k >= 2 and worker.held and not held:  # it dies holding frames it was given
                held.extend(worker.held)
                worker._proc.kill()
                worker._proc.wait()
            yield p

    try:
        _wait_until_ready(worker)
        images = list(render.draw_all(dying(), draw, worker))
    finally:
        worker.close()
        pl.close()
    assert held  # it did hold frames when it died
    assert len(images) == len(expected)
    for got, want in zip(images, expected, strict=True):
        assert np.array_equal(got, want)
