"""Marking parts: a part that rests on the skin follows it unless the user marks it rigid.

:mod:`workbench.animation.followers` carries every part of role ``other`` or ``hair`` that
rests on the skin along with it (song's eyelashes close with the lid). A stiff accessory
resting on the face (glasses on the nose, a helmet) should not: :func:`mark_rigid` sets
``Part.follows = "rigid"`` on the named parts, so that they move with the head only. The
flag is part of the model: the VRML and OBJ writers keep it, so ``facewb clean --rigid``
stores it for every later command; ``pose``/``animate``/``show --rigid`` apply it
to one run. Parts the FAPs move themselves (eyeballs, lower teeth, tongue: by role) keep
that motion; marking one says so in a warning.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Iterable

from workbench.errors import ModelError
from workbench.model import FaceModel

__all__ = ["FAP_ROLES", "mark_rigid"]

#: Roles of the parts the FAPs move themselves (gaze, jaw, tongue points).
FAP_ROLES = ("eyeball_l", "eyeball_r", "teeth_lower", "tongue")


def mark_rigid(model: FaceModel, names: Iterable[str]) -> FaceModel:
    """``model`` with the parts ``names`` marked rigid (``Part.follows = "rigid"``).

    Parameters
    ----------
    model
        The face.
    names
        Part names, as ``facewb info`` lists them.

    Returns
    -------
    FaceModel
        ``model`` itself when ``names`` is empty; otherwise a new model whose provenance
        notes the parts marked.

    Raises
    ------
    ModelError
        For a name the model has no part of, or the skin (the FAPs deform it).
    """
    names = list(dict.fromkeys(names))
    if not names:
        return model
    for name in names:
        if name not in model.parts:
            known = ", ".join(model.parts)
            raise ModelError(f"--rigid {name}: {model.name} has no part {name!r} "
                             f"(its parts: {known})")
        if model.parts[name].role == "skin":
            raise ModelError(f"--rigid {name}: the skin cannot be rigid (the FAPs deform it)")
    for name in names:
        role = model.parts[name].role
        if role in FAP_ROLES:
            warnings.warn(f"--rigid {name}: its role {role} is moved by FAPs, which it keeps; "
                          "rigid only stops a part following the skin", stacklevel=2)
        model = model.with_part(dataclasses.replace(model.parts[name], follows="rigid"))
    return dataclasses.replace(
        model, provenance=model.provenance.with_note("marked rigid: " + ", ".join(names)))
