"""Part roles from part names (eyeballs, teeth, tongue, hair, glasses, skin), for every reader.

A mesh file names its parts (VRML ``DEF`` names, OBJ groups); the rules here turn the names,
and where a name gives no side the part's position, into :data:`~workbench.model.PART_ROLES`.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["assign_roles"]


_EYE = re.compile(r"(left|right|l|r)?(eye|eyes|eyeball|eyeballs|pupil|iris|cornea)"
                  r"(left|right|l|r)?")
_TEETH = re.compile(r"(upper|lower|up|low|top|bottom|bot|down)?(teeth|tooth)"
                    r"(upper|lower|up|low|top|bottom|bot|down)?")
_HAIR = re.compile(r"hair\w*|beard|mustache|moustache")
_GLASSES = frozenset({"glasses", "spectacles", "eyeglasses", "sunglasses"})
_SKIN = frozenset({"head", "face", "skin"})
_LEFT, _RIGHT = frozenset({"left", "l"}), frozenset({"right", "r"})
_UP, _LOW = frozenset({"upper", "up", "top"}), frozenset({"lower", "low", "bottom", "bot", "down"})


def _name_words(name: str) -> list[str]:
    """Lower-case words of a name: split at non-letters and camelCase humps."""
    s = re.sub(r"([a-z])([A-Z])", r"\1 \2", name)
    return [w for w in re.split(r"[^A-Za-z]+", s.lower()) if w]


def _role_from_words(words: list[str]) -> str | None:
    """Role from name words; ``eye``/``teeth`` still need a side, ``skin?`` is a candidate."""
    if any(w in _GLASSES for w in words):
        return "glasses"
    for w in words:
        m = _EYE.fullmatch(w)
        if m:
            glued = m.group(1) or m.group(3)
            side = glued or next((x for x in words if x in _LEFT | _RIGHT), None)
            if side in _LEFT:
                return "eyeball_l"
            if side in _RIGHT:
                return "eyeball_r"
            return "eye"
    for w in words:
        m = _TEETH.fullmatch(w)
        if m:
            glued = m.group(1) or m.group(3)
            side = glued or next((x for x in words if x in _UP | _LOW), None)
            if side in _UP:
                return "teeth_upper"
            if side in _LOW:
                return "teeth_lower"
            return "teeth"
    if "tongue" in words:
        return "tongue"
    if any(_HAIR.fullmatch(w) for w in words):
        return "hair"
    if any(w in _SKIN for w in words):
        return "skin?"
    return None


def assign_roles(names: list[list[str]], vertices: list[np.ndarray]) -> list[str]:
    """Roles of parts from their name chains (own name first, then ancestors).

    Parameters
    ----------
    names
        Per part, the names to look at, most specific first.
    vertices
        Per part, its (n, 3) vertices in model units (for the x/y side rules).

    Returns
    -------
    list of str
        One of :data:`~workbench.model.PART_ROLES` per part; exactly one ``skin``.
    """
    raw: list[str | None] = []
    for chain in names:
        role = None
        for nm in chain:
            role = _role_from_words(_name_words(nm))
            if role is not None:
                break
        raw.append(role)
    cent = [V.mean(axis=0) for V in vertices]
    teeth = [i for i, r in enumerate(raw) if r == "teeth"]
    all_teeth = [i for i, r in enumerate(raw) if r in ("teeth", "teeth_upper", "teeth_lower")]
    mean_y = float(np.mean([cent[i][1] for i in all_teeth])) if all_teeth else 0.0
    roles: list[str] = []
    for i, r in enumerate(raw):
        if r == "eye":
            x = cent[i][0]
            r = "eyeball_l" if x > 0 else "eyeball_r" if x < 0 else "other"
        elif r == "teeth":
            if len(all_teeth) == 1 or len(teeth) == 0:
                r = "teeth_upper"
            else:
                r = "teeth_upper" if cent[i][1] >= mean_y else "teeth_lower"
        roles.append(r if r is not None else "other")
    cands = [i for i, r in enumerate(roles) if r == "skin?"]
    roles = ["other" if r == "skin?" else r for r in roles]
    if not cands:
        cands = [i for i, r in enumerate(roles) if r == "other"] or list(range(len(roles)))
    skin = max(cands, key=lambda i: (len(vertices[i]), -i))
    roles[skin] = "skin"
    return roles
