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


def test_posing_ahead_keeps_order_and_raises_errors_in_place():
    # the frames posed in a second thread arrive in order; a failing frame raises at its place
    assert list(render._ahead(iter(range(50)), depth=2)) == list(range(50))

    def failing():
        yield from range(3)
        raise WorkbenchError("frame 3: broken")

    got = []
    with pytest.raises(WorkbenchError, match="frame 3"):
        for item in render._ahead(failing()):
            got.append(item)
    assert got == [0, 1, 2]


def test_posing_ahead_stops_when_the_reader_stops():
    import threading

    produced = []

    def frames():
        for k in range(1000):
            produced.append(k)
            yield k

    ahead = render._ahead(frames(), depth=2)
    assert [next(ahead) for _ in range(5)] == [0, 1, 2, 3, 4]
    ahead.close()  # the reader stops (an error or a stop signal on its side does the same)
    assert not any(t.name == "frame-poser" for t in threading.enumerate())
    assert len(produced) <= 5 + 2 + 2  # read, queued, and one on its way at most


def test_animated_frames_are_the_poses_in_order(rig, tmp_path):
    # each PNG frame equals a still of its own pose: posing ahead never shuffles or skips
    frames = [frame_from_values({"open_jaw": v}, number=k) for k, v in enumerate((0, 600, 200))]
    out = render.animate(rig, frames, tmp_path / "f", size=(96, 72), progress=False,
                         antialias="msaa")
    for k, frame in enumerate(frames):
        still = render.model_image(rig.model, (96, 72), vertices=rig.pose(frame))
        assert np.array_equal(render.read_png(out / f"frame_{k:05d}.png"), still)


def test_snapshot_reads_the_last_render(rig):
    # read straight from the window, the picture equals PyVista's screenshot of each render
    # (the back buffer would still hold the one before)
    from workbench.view.textures import set_part_points

    pl = render.make_plotter(SIZE)
    try:
        meshes = render.add_model(pl, rig.model)
        render.set_view(pl, rig.model)
        first = render.snapshot(pl)
        for value in (600, 200):
            posed = rig.pose(frame_from_values({"open_jaw": value}))
            for name, mesh in meshes.items():
                set_part_points(mesh, posed[name])
            pl.render()
            now = render.snapshot(pl)
            assert np.array_equal(now, np.asarray(pl.screenshot(return_img=True))[..., :3])
            assert not np.array_equal(now, first)
    finally:
        pl.close()
