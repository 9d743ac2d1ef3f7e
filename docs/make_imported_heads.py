"""Render the pictures of docs/animation.md's "Imported heads" section (issue 14).

- ``docs/img/heads-lids.png``: song.WRL's left upper lid closed half way
  (``close_t_l_eyelid`` = 512), close-up on the eye, before the fix (the rig without the
  eye corners song.fdp lacks) and after it (corners derived from the eye openings, lashes
  carried by the skin), flipped triangles in red.
- ``docs/img/heads-lids-shut.png``: the same lid fully shut (``close_t_l_eyelid`` = 1024),
  before the lid weights' correction (``workbench.animation.lids``) and after it.
- ``docs/img/heads-textured.png``: song untextured and textured, neutral and smiling.

The lid pictures show the rig's own displacement (``untangle=False``): the fold guard
(``workbench.animation.foldguard``) would repair the "before" folds in the frame.

Needs ``../shared`` (song is third-party and never copied into the repository).
Run: ``.venv/bin/python docs/make_imported_heads.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from unittest import mock

import numpy as np
import pyvista as pv

from workbench.animation import rig as rig_module
from workbench.animation.quality import pose_changes
from workbench.geometry.topology import flipped_faces_against
from workbench.io import load_model
from workbench.view import render

HERE = Path(__file__).resolve().parent
THIRD = HERE.parents[1] / "shared" / "data" / "third_party"
LID = {"close_t_l_eyelid": 512}
LASHES = ("song_eyeblow_upper-FACES", "song_eyeblow_lower-FACES")


def _eye_camera(pl: pv.Plotter, model) -> None:
    """Close-up on the left eye, slightly from the side and above."""
    centre = 0.5 * (model.position("3.1") + model.position("3.3"))
    es = float(np.linalg.norm(model.position("3.5") - model.position("3.6")))
    pl.camera.focal_point = tuple(centre)
    pl.camera.position = tuple(centre + np.array([0.35, 0.15, 1.0]) * 1.3 * es)
    pl.camera.up = (0.0, 1.0, 0.0)
    pl.camera.view_angle = 30.0
    pl.camera.clipping_range = (0.05 * es, 10 * es)


def lid_figure(model) -> Path:
    """Before / after pictures of the lid fix on song."""
    # the rig as it was: no corners, lashes left behind, no lid weights' correction (the
    # patches must hold while posing too: Rig.pose looks these up when it runs)
    with mock.patch.object(rig_module, "with_eye_corners", lambda m: m), \
            mock.patch.object(rig_module, "carry_followers", lambda m, out, h: out), \
            mock.patch.object(rig_module, "correct_lids", _uncorrected):
        before = rig_module.build_rig(model).pose(LID, untangle=False)
    after = rig_module.build_rig(model).pose(LID, untangle=False)
    return _before_after(model, [("before: no eye corners, lashes stay", before),
                                 ("after: corners from the eye opening", after)],
                         [model.skin.name], "close_t_l_eyelid = 512", "heads-lids.png")


def _before_after(model, panels, marked, what: str, name: str) -> Path:
    """Two poses of song's left eye side by side, folds of the ``marked`` parts in red,
    each titled with its flipped-triangle count; written as ``img/NAME``."""
    pl = render.make_plotter((1200, 560), shape=(1, 2))
    try:
        for c, (title, posed) in enumerate(panels):
            pl.subplot(0, c)
            render.add_model(pl, model, vertices=posed, textures=True)
            _mark_folds(pl, model, posed, marked)
            n = sum(ch.flipped_triangles for ch in pose_changes(model, posed).values())
            pl.add_text(f"{title}\nsong, {what}: {n} flipped triangles",
                        position="upper_left", font_size=10, color="black")
            _eye_camera(pl, model)
        return render.write_png(render.snapshot(pl), HERE / "img" / name)
    finally:
        pl.close()


def _uncorrected(rig, posed, displacement, head=None, corrections=None):
    """Stands in for ``rig.correct_lids`` in the "before" pictures: no weight correction."""
    return posed


def _mark_folds(pl, model, posed, names) -> None:
    """Draw the triangles of the parts ``names`` that ``posed`` turns over, in red."""
    for name in names:
        part = model.parts[name]
        flipped = flipped_faces_against(part.vertices, posed[name], part.faces)
        if len(flipped):
            cells = np.hstack([np.full((len(flipped), 1), 3), part.faces[flipped]])
            bad = pv.PolyData(posed[name] + 0.0, cells.ravel())
            pl.add_mesh(bad, color="red", show_edges=True, line_width=1.5)


def shut_lid_figure(model) -> Path:
    """Before / after pictures of the fully shut lid on song (the lid weights' correction)."""
    shut = {"close_t_l_eyelid": 1024}
    rig = rig_module.build_rig(model)
    with mock.patch.object(rig_module, "correct_lids", _uncorrected):
        before = rig.pose(shut, untangle=False)
    after = rig.pose(shut, untangle=False)
    return _before_after(model, [("before: the rig's lid weights", before),
                                 ("after: lid weights kept monotone", after)],
                         [model.skin.name, *LASHES], "close_t_l_eyelid = 1024",
                         "heads-lids-shut.png")


def texture_figure(model) -> Path:
    """song without and with its .tga textures, neutral and in the library's joy."""
    from workbench.animation.fap import ExpressionParam, frame_from_values

    rig = rig_module.build_rig(model)
    joy = rig.pose(frame_from_values({"expression": ExpressionParam(1, 63)}))
    pl = render.make_plotter((1200, 400), shape=(1, 4))
    try:
        cells = [("untextured", None, False), ("textured", None, True),
                 ("untextured, joy", joy, False), ("textured, joy", joy, True)]
        for c, (title, posed, textured) in enumerate(cells):
            pl.subplot(0, c)
            render.add_model(pl, model, vertices=posed, textures=textured)
            render.set_view(pl, model, "front", zoom=1.6)
            pl.add_text(title, position="upper_left", font_size=10, color="black")
        return render.write_png(render.snapshot(pl), HERE / "img" / "heads-textured.png")
    finally:
        pl.close()


def main() -> int:
    if not THIRD.exists():
        print(f"needs {THIRD} (absent)", file=sys.stderr)
        return 1
    song = load_model(THIRD / "crystal_ttvs" / "song.WRL", THIRD / "crystal_ttvs" / "song.fdp")
    for path in (lid_figure(song), shut_lid_figure(song), texture_figure(song)):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
