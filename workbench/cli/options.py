"""Options shared by several commands that are not part of every command's core set."""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = ["NoUntangleOpt", "RigidOpt"]

#: ``--rigid PART`` (repeatable): a part resting on the skin moves with the head only.
RigidOpt = Annotated[
    list[str] | None,
    typer.Option("--rigid", metavar="PART",
                 help="Keep this part rigid (it moves with the head only) instead of following "
                      "the skin it rests on; repeatable. facewb clean --rigid stores it."),
]

#: ``--no-untangle``: the rig's own displacement, its folds left in (the fold guard,
#: :mod:`workbench.animation.foldguard`, is on by default). A flag: metavar "" as ``--json``.
NoUntangleOpt = Annotated[
    bool,
    typer.Option("--no-untangle", metavar="",
                 help="Leave the triangles a frame turns over as the rig made them (the fold "
                      "guard repairs them by default)."),
]
