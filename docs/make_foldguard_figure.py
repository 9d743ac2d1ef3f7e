"""Render ``docs/img/foldguard.png`` for docs/animation.md ("The fold guard").

generic-b under VREng ``S136_surp.fap`` frame 18 (the lower lip lowered 19 mm past the chin
boss, no jaw FAP; close-up on the chin) and with the left upper lid opened wide
(``close_t_l_eyelid`` = -512; close-up on the eye): the rig's own displacement
(``untangle=False``) and the picture's pose (the fold guard), flipped triangles in red, each
panel titled with its count.

Needs ``../shared`` for the .fap file. Run: ``.venv/bin/python docs/make_foldguard_figure.py``.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from workbench.animation.fapfile import read_fap
from workbench.animation.quality import motion_turns, pose_changes
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.view import render

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from make_contact_sheet import THIRD  # noqa: E402
from make_imported_heads import _mark_folds  # noqa: E402


def _close_up(pl, model, point: str, offset, distance: float) -> None:
    """Camera on feature point ``point`` from direction ``offset``, ``distance`` ES0 away."""
    centre = model.position(point)
    es = float(np.linalg.norm(model.position("3.5") - model.position("3.6")))
    pl.camera.focal_point = tuple(centre)
    pl.camera.position = tuple(centre + np.asarray(offset, float) * distance * es)
    pl.camera.up = (0.0, 1.0, 0.0)
    pl.camera.view_angle = 30.0
    pl.camera.clipping_range = (0.05 * es, 10 * es)


def main() -> int:
    path = THIRD / "vreng" / "S136_surp.fap"
    if not path.exists():
        print(f"needs {path} (absent)", file=sys.stderr)
        return 1
    model = resolve_model("generic-b", None)
    rig = build_rig(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the file's format remarks
        surprise = rig.motion(read_fap(path).values_held()[18])
    lid = rig.motion({"close_t_l_eyelid": -512})
    rows = [("VREng S136_surp frame 18", surprise, ("2.10", (0.45, -0.5, 1.0), 1.5)),
            ("close_t_l_eyelid = -512", lid, ("3.1", (0.3, 0.1, 1.0), 0.9))]
    pl = render.make_plotter((1200, 1120), shape=(2, 2))
    try:
        for r, (what, m, (point, offset, distance)) in enumerate(rows):
            turns = motion_turns(model, m)
            for c, (title, untangle) in enumerate((("the rig's own", False),
                                                   ("with the fold guard", True))):
                posed = rig.pose(m, untangle=untangle)
                pl.subplot(r, c)
                render.add_model(pl, model, vertices=posed)
                _mark_folds(pl, model, posed, [model.skin.name])
                n = sum(ch.flipped_triangles for ch in pose_changes(model, posed, turns).values())
                pl.add_text(f"{title}\ngeneric-b, {what}: {n} flipped triangles",
                            position="upper_left", font_size=10, color="black")
                _close_up(pl, model, point, offset, distance)
        out = render.write_png(render.snapshot(pl), HERE / "img" / "foldguard.png")
    finally:
        pl.close()
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
