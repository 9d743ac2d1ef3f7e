"""The standard's neutral face, checked on any model: gaze, lids, lips, teeth, tongue.

MPEG-4 defines FAPs as displacements from a neutral face (ISO/IEC 14496-2 C.1.1): gaze
along +z, the eyelids tangent to the iris, the lips in contact along the mouth line, the
teeth touching, the tongue flat with its tip touching the boundary between upper and lower
teeth. A model that is not neutral animates wrongly in a way the FAPs cannot fix (an
open mouth cannot be closed by ``open_jaw`` = 0). :func:`neutral_report` checks each rule
on the model's feature points and eyeballs and says, per rule, whether it holds, how far
off it is, or that the model lacks what the check needs.

Tolerances: distances within :data:`TOLERANCE` of the face size (the skin's bounding-box
diagonal) hold; the gaze within :data:`GAZE_TOLERANCE` radians of +z. The lids are tangent
to the iris when the pupil lies midway between the lid margins (3.1/3.3, 3.2/3.4) to within
:data:`LID_TOLERANCE` of IRISD0 (IRISD0 is measured between the lids, so this is the rule
the points can show).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.model import FaceModel

__all__ = ["TOLERANCE", "GAZE_TOLERANCE", "LID_TOLERANCE", "NeutralCheck", "neutral_report"]

#: Distances up to this fraction of the face size count as touching / in place.
TOLERANCE = 0.004
#: Largest angle between a gaze and +z that counts as straight ahead, radians (3 degrees).
GAZE_TOLERANCE = np.radians(3.0)
#: Largest offset of a pupil from midway between its lids, as a fraction of IRISD0.
LID_TOLERANCE = 0.1


@dataclass(frozen=True)
class NeutralCheck:
    """One rule of the neutral face on one model.

    Attributes
    ----------
    rule
        ``"gaze along +z"``, ``"lids tangent to the iris"``, ``"lips touching"``,
        ``"teeth closed"`` or ``"tongue tip between the teeth"``.
    status
        ``"holds"``, ``"off"`` or ``"not checkable"``.
    detail
        What was measured (model units, degrees), or what is missing.
    """

    rule: str
    status: str
    detail: str

    def as_dict(self) -> dict:
        return {"rule": self.rule, "status": self.status, "detail": self.detail}


def _missing(rule: str, ids: list[str]) -> NeutralCheck:
    return NeutralCheck(rule, "not checkable", "needs feature point(s) " + ", ".join(ids))


def _gaze(model: FaceModel) -> NeutralCheck:
    rule = "gaze along +z"
    parts, angles = [], []
    for role, pupil, side in (("eyeball_l", "3.5", "left"), ("eyeball_r", "3.6", "right")):
        eyes = model.parts_with_role(role)
        if not eyes or pupil not in model.feature_points:
            continue
        centre = max(eyes, key=lambda p: p.n_vertices).pivot
        d = model.position(pupil) - centre
        if not np.linalg.norm(d) > 0:
            continue
        a = float(np.arccos(np.clip(d[2] / np.linalg.norm(d), -1, 1)))
        parts.append(f"{side} {np.degrees(a):.1f} deg from +z")
        angles.append(a)
    if not angles:
        return NeutralCheck(rule, "not checkable",
                            "needs an eyeball part with its pupil point (3.5/3.6)")
    ok = max(angles) <= GAZE_TOLERANCE
    return NeutralCheck(rule, "holds" if ok else "off", "; ".join(parts))


def _lids(model: FaceModel) -> NeutralCheck:
    rule = "lids tangent to the iris"
    P = model.feature_points
    irisd = model.fapu().base_distances().get("IRISD0")
    rows, offs = [], []
    for up, low, pupil, side in (("3.1", "3.3", "3.5", "left"), ("3.2", "3.4", "3.6", "right")):
        if not {up, low, pupil} <= P.keys():
            continue
        yu, yl, yp = (model.position(k)[1] for k in (up, low, pupil))
        mid = 0.5 * (yu + yl)
        rows.append(f"{side}: pupil {yp - mid:+.3g} from midway between {up} and {low} "
                    f"(lids {yu - yl:.3g} apart)")
        offs.append(abs(yp - mid))
    if not rows:
        return _missing(rule, ["3.1", "3.3", "3.5 (or 3.2, 3.4, 3.6)"])
    if not irisd:
        return NeutralCheck(rule, "not checkable", "needs IRISD0; " + "; ".join(rows))
    ok = max(offs) <= LID_TOLERANCE * irisd
    return NeutralCheck(rule, "holds" if ok else "off", "; ".join(rows))


def _gap(model: FaceModel, rule: str, a: str, b: str, what: str) -> NeutralCheck:
    if not {a, b} <= model.feature_points.keys():
        return _missing(rule, [k for k in (a, b) if k not in model.feature_points])
    d = float(np.linalg.norm(model.position(a) - model.position(b)))
    ok = d <= TOLERANCE * model.size
    return NeutralCheck(rule, "holds" if ok else "off",
                        f"{what} {a} and {b} are {d:.3g} {_units(model)} apart")


def _teeth(model: FaceModel) -> NeutralCheck:
    """Closed teeth: the upper incisal edge 9.10 no higher above the lower one 9.11 than
    the tolerance (in a bite the upper incisors overlap the lower ones in front)."""
    rule = "teeth closed"
    if not {"9.10", "9.11"} <= model.feature_points.keys():
        return _missing(rule, [k for k in ("9.10", "9.11") if k not in model.feature_points])
    d = model.position("9.10") - model.position("9.11")
    gap = float(d[1])
    ok = gap <= TOLERANCE * model.size
    return NeutralCheck(rule, "holds" if ok else "off",
                        f"upper incisal edge 9.10 is {gap:+.3g} {_units(model)} above the lower "
                        f"one 9.11 and {float(d[2]):+.3g} in front of it")


def _units(model: FaceModel) -> str:
    return "model units" if model.units == "unknown" else model.units


def _tongue(model: FaceModel) -> NeutralCheck:
    rule = "tongue tip between the teeth"
    need = ["6.1", "9.11"]
    if not set(need) <= model.feature_points.keys():
        return _missing(rule, [k for k in need if k not in model.feature_points])
    tip, edge = model.position("6.1"), model.position("9.11")
    d = tip - edge
    behind, below = -float(d[2]), -float(d[1])
    ok = float(np.linalg.norm(d)) <= TOLERANCE * model.size
    u = _units(model)
    fore = f"{behind:.3g} {u} behind" if behind >= 0 else f"{-behind:.3g} {u} in front of"
    vert = f"{below:.3g} below" if below >= 0 else f"{-below:.3g} above"
    return NeutralCheck(rule, "holds" if ok else "off",
                        f"6.1 is {fore} and {vert} the lower incisal edge 9.11")


def neutral_report(model: FaceModel) -> list[NeutralCheck]:
    """Each rule of the neutral face on ``model``, in the standard's order.

    Parameters
    ----------
    model
        The face (feature points in model units; eyeball parts with pivots for the gaze).

    Returns
    -------
    list of NeutralCheck
    """
    return [
        _gaze(model),
        _lids(model),
        _gap(model, "lips touching", "2.2", "2.3", "inner lip midpoints"),
        _teeth(model),
        _tongue(model),
    ]
