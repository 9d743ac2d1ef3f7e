"""FAP values -> motion: feature-point displacements and rigid part transforms.

Pure arithmetic on the standard's tables (:mod:`workbench.mpeg4`) and a model's
neutral feature points; the rig (:mod:`workbench.animation.rig`) turns a :class:`Motion` into
vertex positions. Coordinates are model units in the model frame: +x the face's
left, +y up, +z out of the face. Angles are radians; FAP values are in FAPU (AU =
1e-5 rad for the angle FAPs).

What each FAP does here
-----------------------
Translations (FAPs 3-22, 31-46, 51-68)
    A positive value moves the FAP's feature point (bound to the skin or the
    tongue: the parts that deform) along ``Fap.translation``
    by ``value * fap_unit_size(fap, fapu)`` model units. Several FAPs on one
    point add (2.1 gets open_jaw 3, thrust_jaw 14 and shift_jaw 15; 2.4 gets
    6 and 12). Inner-lip FAPs (group 2) move the inner contour 2.x, outer-lip
    FAPs (group 8) the outer contour 8.x. Lip pairs: FAP n (4..13) and n + 47
    (51..60) move the same point of the inner and the outer contour the same
    way in the same FAPU; when a frame gives one of a pair and leaves the other
    at 0, the 0 takes the other's value (:func:`complete_lip_pairs`, Xface's
    rule, XF-FAP ``adjustFAPs``), so a stream that drives one contour (VREng
    sends only 51-60) moves the whole lip instead of stretching it between a
    moving and a still contour. ``kinematics(..., copy_lips=False)`` turns it
    off. Eyelids 19-22 move 3.1-3.4 vertically in IRISD; a lid margin never passes the
    other lid's margin: when a frame asks for more than the opening between them (above
    1024 IRISD for one lid alone on a neutral face whose IRISD0 is the opening), both stop
    where they meet, each having moved at its own pace (:func:`lids_meet`). The inner
    brows 4.1/4.2 squeezed towards each other (37, 38) stop likewise at
    :data:`BROWS_MEET` of the way to the middle between them (:func:`brows_meet`): the
    skin between two brows cannot shrink to nothing, nor can they pass each other.
Jaw (3, 14, 15)
    They move 2.1 and, by the same amount, the other skin points on the jaw
    bone: 2.10 (chin boss; FAP 18 adds on top), 2.11 and 2.12 (chin corners),
    so that the chin moves as a whole instead of folding round a chin boss
    held in place. The jaw angles 2.13/2.14 lie near the hinge and stay. The
    jaw FAPs also translate the parts that ride on the jaw (roles
    ``teeth_lower`` and ``tongue``) by exactly the displacement of 2.1. A
    translation, not a rotation about a hinge: the standard defines these FAPs
    as displacements of the chin point, so a translation reproduces them
    exactly for every part on every model, whereas a hinge would need a pivot
    the standard does not define (2.13/2.14 are the jaw angles, not the
    condyles), would move the teeth less than the chin, and would push 2.1 off
    its vertical by a model-dependent amount.
Eyeballs (23-30)
    Every part of role ``eyeball_l`` (``eyeball_r``) turns rigidly about the
    pivot of the largest such part (the eyeball centre; the table's anchor 3.5 /
    3.6 is the pupil, which moves with it). Yaw (23/24) turns about
    ``Fap.rotation_axis`` = +y, pitch (25/26) about +x, composed as
    ``R = R_yaw @ R_pitch`` (pitch first, then yaw: yaw is the gaze azimuth,
    pitch its elevation). Thrust (27/28) then translates the eyeball along +z
    by ``value * ES``. Dilation (29/30) is reported as a change of the pupil
    diameter in model units (``value * IRISD``; the neutral pupil is IRISD0/3
    across) and applied by the rig.
Tongue (43-47)
    6.1 (tip) moves by 43/44/45, 6.2 (body) by 46. Tongue roll (47, AU, >= 0)
    turns the side points 6.3 and 6.4 about the tongue's long axis (through 6.2
    along 6.2 -> 6.1; +z through the midpoint of 6.3 and 6.4 when those are
    absent), each in the sense that raises it: the U shape of "concave upward".
Head (48-50)
    The whole model turns rigidly about 7.1: ``R = R_yaw @ R_pitch @ R_roll``
    (roll first, then pitch, then yaw, the order of a neck whose outermost
    joint turns), axes from ``Fap.rotation_axis`` (pitch +x, yaw +y, roll +z,
    right-handed), applied after everything else.
High level (1, 2)
    A viseme or expression is a row of low-level values from the workbench's
    library (:mod:`workbench.mpeg4.library`). ``viseme_blend`` b mixes the two
    selected visemes as ``b/63 * select1 + (1 - b/63) * select2`` (63: only
    select1, 0: only select2; SOURCES.md D11, visage reading); each expression
    is scaled by its intensity / 63 and the two are added. The frame's explicit
    low-level values are added on top of the viseme and the expression (so a
    stream can refine a library shape), and the sum drives the face. Held
    frames (:func:`workbench.animation.fap.iter_held`, the hold rule) carry FAPs that a
    frame does not set; this module takes each frame as given.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import (
    FAP_SLOTS,
    FIRST_LOW_LEVEL,
    MAX_LEVEL,
    ExpressionParam,
    FapFrame,
    VisemeParam,
)
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry.transforms import rotation_matrix
from workbench.model import FaceModel

__all__ = [
    "EyeballSpec",
    "Kinematics",
    "Motion",
    "blend_expressions",
    "blend_visemes",
    "complete_lip_pairs",
    "frame_values",
    "kinematics",
    "brows_meet",
    "lids_meet",
    "motion",
    "rotation_matrix",
    "rigid_transform",
]

#: FAPs that move the jaw and the parts riding on it.
JAW_FAPS = (3, 14, 15)
#: Skin points on the jaw bone that the jaw FAPs move with 2.1 (chin point, chin boss,
#: chin corners; the jaw angles 2.13/2.14 lie near the hinge and stay).
JAW_POINTS = ("2.1", "2.10", "2.11", "2.12")
#: Eyeball FAPs of each side: yaw, pitch, thrust, dilate.
EYE_FAPS = {"eyeball_l": (23, 25, 27, 29), "eyeball_r": (24, 26, 28, 30)}
#: Head rotation FAPs: pitch, yaw, roll.
HEAD_FAPS = (48, 49, 50)
TONGUE_ROLL = 47
#: (upper, lower) lid margin points of each eye: they stop where they meet
#: (:func:`lids_meet`).
LID_PAIRS = (("3.1", "3.3"), ("3.2", "3.4"))
#: The inner brow points (left, right) that the squeezes 37/38 move towards each other,
#: and the fraction of the way to the middle between them where they stop
#: (:func:`brows_meet`; Crystal TTVS ``interpolation_emot.fap`` asks for 1.45 of it on
#: generic-b, VREng ``jag.fap`` 0.76).
BROW_PAIR = ("4.1", "4.2")
BROWS_MEET = 0.85
#: Part roles whose vertices the rig deforms (the others move rigidly).
DEFORMABLE_ROLES = ("skin", "tongue")
#: Part roles that follow the jaw rigidly.
JAW_ROLES = ("teeth_lower", "tongue")
#: (inner-lip FAP, outer-lip FAP) pairs: same point of the contour, same FAPU and sense.
LIP_PAIRS = tuple((n, n + 47) for n in range(4, 14))


def complete_lip_pairs(values: np.ndarray) -> np.ndarray:
    """Fill the unset half of each inner/outer lip FAP pair from the other half.

    Parameters
    ----------
    values
        (69,) FAP values (FAPU), index = FAP number.

    Returns
    -------
    numpy.ndarray
        A copy where, for each pair (n, n + 47) with n in 4..13, a 0 beside a
        non-zero value takes that value (Xface's ``adjustFAPs`` rule); pairs
        with both values set, or both 0, are unchanged.
    """
    out = np.array(values, dtype=np.float64)
    for inner, outer in LIP_PAIRS:
        if out[inner] == 0.0:
            out[inner] = out[outer]
        elif out[outer] == 0.0:
            out[outer] = out[inner]
    return out


@functools.cache
def _direction(n: int) -> np.ndarray:
    """Unit vector of a translation FAP's positive motion (read-only)."""
    d = np.asarray(mpeg4.fap(n).translation, dtype=np.float64)
    d.setflags(write=False)
    return d


@functools.cache
def _axis(n: int) -> tuple[float, float, float]:
    """Rotation axis of an angle FAP."""
    return mpeg4.fap(n).rotation_axis


def rigid_transform(
    R: np.ndarray | None = None, pivot: np.ndarray | None = None, t: np.ndarray | None = None
) -> np.ndarray:
    """4x4 matrix of ``x -> R (x - pivot) + pivot + t`` (identity parts when None)."""
    M = np.eye(4)
    if R is not None:
        M[:3, :3] = R
        if pivot is not None:
            M[:3, 3] = pivot - M[:3, :3] @ pivot
    if t is not None:
        M[:3, 3] += t
    return M


@dataclass(frozen=True)
class EyeballSpec:
    """The eyeball of one side: the parts that turn, their centre, the neutral gaze.

    Attributes
    ----------
    role
        ``"eyeball_l"`` or ``"eyeball_r"``.
    parts
        Names of the parts with that role (all turn together).
    pivot
        (3,) centre of rotation, model units (pivot of the largest such part).
    gaze
        (3,) unit vector from the pivot towards the pupil centre (3.5 / 3.6 when
        the model has it, else +z).
    """

    role: str
    parts: tuple[str, ...]
    pivot: np.ndarray
    gaze: np.ndarray


@dataclass(frozen=True, eq=False)
class Kinematics:
    """What FAP arithmetic needs to know about one model (built by :func:`kinematics`).

    Attributes
    ----------
    fp_ids
        The model's K feature points, in the model's (standard) order.
    positions
        (K, 3) neutral positions, model units.
    fapu
        The model's FAPUs.
    basis
        (69, K, 3): displacement of each feature point per unit of each
        translation FAP (model units per FAPU); zero rows for the other FAPs and
        for FAPs the model cannot show. ``D = values @ basis`` (over axis 0).
    unit
        (69,) size of one unit of each FAP on this model (model units or
        radians per FAPU), 0 where unmeasured or high-level.
    supported
        FAP numbers (3..68) the model can show.
    unsupported
        FAP number -> why the model cannot show it.
    eyeballs
        Role -> :class:`EyeballSpec` for the eyeballs the model has.
    jaw_parts
        Names of the parts that follow the jaw.
    head_pivot
        (3,) position of 7.1, or ``None`` (head FAPs unsupported).
    tongue_axis
        (origin (3,), unit direction (3,)) of the tongue's long axis, or ``None``.
    copy_lips
        :func:`motion` completes the inner/outer lip pairs
        (:func:`complete_lip_pairs`) before moving anything.
    """

    fp_ids: tuple[str, ...]
    positions: np.ndarray
    fapu: mpeg4.Fapu
    basis: np.ndarray
    unit: np.ndarray
    supported: frozenset[int]
    unsupported: Mapping[int, str]
    eyeballs: Mapping[str, EyeballSpec]
    jaw_parts: tuple[str, ...]
    head_pivot: np.ndarray | None
    tongue_axis: tuple[np.ndarray, np.ndarray] | None
    copy_lips: bool = True
    _index: Mapping[str, int] = field(repr=False, default_factory=dict)

    def index(self, fp_id: str) -> int:
        """Row of a feature point in :attr:`positions` and in a motion's displacement."""
        try:
            return self._index[fp_id]
        except KeyError:
            raise FeaturePointError(f"the model does not define feature point {fp_id}") from None


def kinematics(model: FaceModel, fapu: mpeg4.Fapu | None = None, copy_lips: bool = True
               ) -> Kinematics:
    """Precompute the FAP arithmetic of a model.

    Parameters
    ----------
    model
        The neutral face (feature points, parts with roles and pivots).
    fapu
        Its FAPUs; measured from the feature points when ``None``.
    copy_lips
        Complete the inner/outer lip FAP pairs in :func:`motion` (see the module
        docstring); ``False`` moves each contour only by its own FAPs.

    Returns
    -------
    Kinematics
        FAPs the model lacks points, parts or FAPUs for are listed in
        ``unsupported`` with the reason; their values are ignored by :func:`motion`.
    """
    fp_ids = tuple(model.feature_points)
    index = {k: i for i, k in enumerate(fp_ids)}
    P = np.array([model.position(k) for k in fp_ids]).reshape(-1, 3)
    positions = {k: P[i] for k, i in index.items()}
    fapu = model.fapu() if fapu is None else fapu  # declared FAPU fills unmeasurable ones
    K = len(fp_ids)
    basis = np.zeros((FAP_SLOTS, K, 3))
    unit = np.zeros(FAP_SLOTS)
    unsupported: dict[int, str] = {}

    for f in mpeg4.faps()[FIRST_LOW_LEVEL - 1:]:
        try:
            unit[f.number] = mpeg4.fap_unit_size(f, fapu)
        except FeaturePointError as exc:
            unsupported[f.number] = str(exc)

    eyeballs: dict[str, EyeballSpec] = {}
    for role, pupil in (("eyeball_l", "3.5"), ("eyeball_r", "3.6")):
        parts = model.parts_with_role(role)
        if not parts:
            continue
        pivot = np.array(max(parts, key=lambda p: p.n_vertices).pivot, dtype=np.float64)
        gaze = np.array([0.0, 0.0, 1.0])
        if pupil in positions and np.linalg.norm(positions[pupil] - pivot) > 0:
            gaze = (positions[pupil] - pivot) / np.linalg.norm(positions[pupil] - pivot)
        eyeballs[role] = EyeballSpec(role, tuple(p.name for p in parts), pivot, gaze)
    jaw_parts = tuple(p.name for p in model.parts.values() if p.role in JAW_ROLES)
    head_pivot = positions.get("7.1")
    tongue_axis = None
    if "6.2" in positions and "6.1" in positions and not np.allclose(
            positions["6.1"], positions["6.2"]):
        d = positions["6.1"] - positions["6.2"]
        tongue_axis = (positions["6.2"].copy(), d / np.linalg.norm(d))
    elif "6.3" in positions and "6.4" in positions:
        tongue_axis = (0.5 * (positions["6.3"] + positions["6.4"]), np.array([0.0, 0.0, 1.0]))

    for f in mpeg4.faps()[FIRST_LOW_LEVEL - 1:]:
        n = f.number
        if n in unsupported:
            continue
        if f.translation is not None and f.fp is not None:
            if f.fp not in index:
                if n in JAW_FAPS and jaw_parts:
                    continue  # the jaw parts still move
                unsupported[n] = f"the model has no feature point {f.fp}"
                continue
            fp = model.feature_point(f.fp)
            role = model.parts[fp.part].role if fp.part is not None else None
            if role not in DEFORMABLE_ROLES:
                where = "is a free point" if role is None else f"is bound to a {role} part"
                unsupported[n] = f"feature point {f.fp} {where}, which FAPs cannot deform"
                continue
            basis[n, index[f.fp]] = np.asarray(f.translation) * unit[n]
            if n in JAW_FAPS:
                for k in JAW_POINTS[1:]:
                    fpk = model.feature_points.get(k)
                    if fpk is not None and fpk.part is not None and model.parts[
                            fpk.part].role in DEFORMABLE_ROLES:
                        basis[n, index[k]] = basis[n, index[f.fp]]
        elif n in JAW_FAPS:
            pass
        elif any(n in v for v in EYE_FAPS.values()):
            role = next(r for r, v in EYE_FAPS.items() if n in v)
            if role not in eyeballs:
                unsupported[n] = f"the model has no part of role {role}"
        elif n in HEAD_FAPS:
            if head_pivot is None:
                unsupported[n] = "the model has no feature point 7.1 (centre of head rotation)"
        elif n == TONGUE_ROLL:
            if tongue_axis is None or not ({"6.3", "6.4"} & index.keys()):
                unsupported[n] = "the model has no tongue side points 6.3/6.4 and axis"
        else:  # pragma: no cover - every FAP 3..68 is one of the kinds above
            unsupported[n] = "no motion rule"
    basis.setflags(write=False)
    unit.setflags(write=False)
    P.setflags(write=False)
    supported = frozenset(range(FIRST_LOW_LEVEL, FAP_SLOTS)) - unsupported.keys()
    return Kinematics(
        fp_ids=fp_ids, positions=P, fapu=fapu, basis=basis, unit=unit,
        supported=supported, unsupported=MappingProxyType(dict(sorted(unsupported.items()))),
        eyeballs=MappingProxyType(eyeballs), jaw_parts=jaw_parts,
        head_pivot=None if head_pivot is None else head_pivot.copy(),
        tongue_axis=tongue_axis, copy_lips=bool(copy_lips), _index=MappingProxyType(index),
    )


# -- high-level FAPs -------------------------------------------------------------------


def _level(value: float, what: str) -> float:
    v = float(value)
    if not 0.0 <= v <= MAX_LEVEL:
        raise WorkbenchError(f"{what} must be in 0..{MAX_LEVEL}, got {value!r}")
    return v


def blend_visemes(select1: int | str, select2: int | str = 0, blend: float = MAX_LEVEL
                  ) -> np.ndarray:
    """Low-level values of FAP 1: a blend of two visemes of the library.

    Parameters
    ----------
    select1, select2
        Viseme numbers 0..14 or names.
    blend
        0..63 (a float is accepted for interpolation): ``blend / 63`` of
        ``select1`` plus ``1 - blend / 63`` of ``select2``.

    Returns
    -------
    numpy.ndarray
        (69,) FAP values (FAPU / AU), index = FAP number.
    """
    w = _level(blend, "viseme_blend") / MAX_LEVEL
    table = mpeg4.viseme_matrix()
    return w * table[mpeg4.viseme(select1).number] + (1.0 - w) * table[
        mpeg4.viseme(select2).number]


def blend_expressions(select1: int | str, intensity1: float = MAX_LEVEL,
                      select2: int | str = 0, intensity2: float = 0) -> np.ndarray:
    """Low-level values of FAP 2: two library expressions scaled by their intensities.

    Parameters
    ----------
    select1, select2
        Expression numbers 0..6 or names.
    intensity1, intensity2
        0..63: each expression contributes ``intensity / 63`` of its full values.

    Returns
    -------
    numpy.ndarray
        (69,) FAP values (FAPU / AU), index = FAP number.
    """
    table = mpeg4.expression_matrix()
    a = _level(intensity1, "expression_intensity1") / MAX_LEVEL
    b = _level(intensity2, "expression_intensity2") / MAX_LEVEL
    return a * table[mpeg4.expression(select1).number] + b * table[
        mpeg4.expression(select2).number]


def frame_values(frame: FapFrame) -> np.ndarray:
    """The low-level values that drive the face for one frame.

    Returns
    -------
    numpy.ndarray
        (69,) float64 = viseme blend (FAP 1) + expressions (FAP 2) + the frame's
        own low-level values; FAPU / AU, index = FAP number, slots 0-2 zero.
    """
    out = np.array(frame.values, dtype=np.float64)
    v: VisemeParam | None = frame.viseme
    if v is not None:
        out += blend_visemes(v.select1, v.select2, v.blend)
    e: ExpressionParam | None = frame.expression
    if e is not None:
        out += blend_expressions(e.select1, e.intensity1, e.select2, e.intensity2)
    out[:FIRST_LOW_LEVEL] = 0.0
    return out


# -- motion ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Motion:
    """What one frame of FAP values asks of a model.

    Attributes
    ----------
    fp_ids
        Feature-point ids, the rows of :attr:`displacement`.
    displacement
        (K, 3) displacement of each feature point asked by the translation FAPs
        and tongue roll, model units, in the head frame (before :attr:`head`).
    transforms
        Part name -> 4x4 rigid transform in the head frame (eyeballs, the parts
        on the jaw). Parts not listed do not move before the head rotation.
    head
        4x4 rigid rotation of the whole model about 7.1, applied last.
    pupil_dilation
        Eyeball part name -> change of the pupil diameter, model units.
    values
        (69,) the low-level FAP values this motion was computed from (lip pairs
        completed when the kinematics copy lips).
    ignored
        FAP numbers with a non-zero value that the model cannot show.
    """

    fp_ids: tuple[str, ...]
    displacement: np.ndarray
    transforms: Mapping[str, np.ndarray]
    head: np.ndarray
    pupil_dilation: Mapping[str, float]
    values: np.ndarray
    ignored: tuple[int, ...] = ()


def _values(x: FapFrame | np.ndarray | Mapping[int | str, float]) -> np.ndarray:
    if isinstance(x, FapFrame):
        return frame_values(x)
    if isinstance(x, Mapping):
        out = np.zeros(FAP_SLOTS)
        for key, value in x.items():
            n = mpeg4.fap(key).number
            if n < FIRST_LOW_LEVEL:
                raise WorkbenchError(f"FAP {n} is high-level: give a FapFrame with its record")
            out[n] += float(value)
        return out
    v = np.asarray(x, dtype=np.float64)
    if v.shape != (FAP_SLOTS,):
        raise WorkbenchError(f"FAP values must have shape ({FAP_SLOTS},), got {v.shape}")
    return v


def lids_meet(kin: Kinematics, D: np.ndarray) -> None:
    """Stop the lid margins of each eye where they meet (in place).

    With ``g`` the neutral height of 3.1 above 3.3 (3.2 above 3.4), ``a`` the upper
    margin's travel down and ``b`` the lower margin's travel up in ``D``: when
    ``a + b > g`` the two would cross, and each vertical travel is scaled by
    ``g / (a + b)``, so that both stop at the same height, where two margins moving at
    their own constant pace meet. Other components and points are left alone.

    Parameters
    ----------
    kin
        The model's kinematics.
    D
        (K, 3) feature-point displacements, model units; changed in place.
    """
    for up, low in LID_PAIRS:
        i, j = kin._index.get(up), kin._index.get(low)
        if i is None or j is None:
            continue
        g = float(kin.positions[i, 1] - kin.positions[j, 1])
        a, b = -float(D[i, 1]), float(D[j, 1])
        if g > 0 and a + b > g:
            t = g / (a + b)
            D[i, 1] = -a * t
            D[j, 1] = b * t


def brows_meet(kin: Kinematics, D: np.ndarray) -> None:
    """Stop the inner brows squeezed towards each other at :data:`BROWS_MEET` of the way
    to the middle between them (in place).

    With ``g`` the neutral horizontal distance of 4.1 from 4.2 and ``a``, ``b`` their
    travels towards each other in ``D``: when ``a + b > BROWS_MEET g`` both horizontal
    travels are scaled by ``BROWS_MEET g / (a + b)`` (each keeps its own pace, as the lid
    margins do in :func:`lids_meet`). Other components and points are left alone.

    Parameters
    ----------
    kin
        The model's kinematics.
    D
        (K, 3) feature-point displacements, model units; changed in place.
    """
    i, j = kin._index.get(BROW_PAIR[0]), kin._index.get(BROW_PAIR[1])
    if i is None or j is None:
        return
    g = float(kin.positions[i, 0] - kin.positions[j, 0])
    s = 1.0 if g > 0 else -1.0  # +x is the face's left: 4.1 lies on the + side
    g, a, b = abs(g), -s * float(D[i, 0]), s * float(D[j, 0])
    if g > 0 and a + b > BROWS_MEET * g:
        t = BROWS_MEET * g / (a + b)
        D[i, 0] *= t
        D[j, 0] *= t


def motion(kin: Kinematics, values: FapFrame | np.ndarray | Mapping[int | str, float]
           ) -> Motion:
    """Turn FAP values into a :class:`Motion` of a model.

    Parameters
    ----------
    kin
        The model's :class:`Kinematics`.
    values
        A :class:`~workbench.animation.fap.FapFrame` (high-level FAPs expanded with
        :func:`frame_values`), a (69,) array indexed by FAP number, or a mapping
        ``{FAP number or name: value}`` of low-level FAPs; FAPU / AU.

    Returns
    -------
    Motion
    """
    v = np.array(_values(values), dtype=np.float64)  # private copy: it is frozen below
    if kin.copy_lips:
        v = complete_lip_pairs(v)
    if not np.isfinite(v).all():
        raise WorkbenchError(f"FAP {int(np.flatnonzero(~np.isfinite(v))[0])} is not finite")
    active = v != 0.0
    active[:FIRST_LOW_LEVEL] = False
    ignored = tuple(int(n) for n in np.flatnonzero(active) if int(n) in kin.unsupported)
    if ignored:
        v[list(ignored)] = 0.0
    u = kin.unit
    D = np.tensordot(v, kin.basis, axes=1) if active.any() else np.zeros_like(kin.positions)
    transforms: dict[str, np.ndarray] = {}
    pupil: dict[str, float] = {}

    if kin.jaw_parts and (v[3] or v[14] or v[15]):
        t = np.zeros(3)
        for n in JAW_FAPS:
            t += v[n] * u[n] * _direction(n)
        T = rigid_transform(t=t)
        for name in kin.jaw_parts:
            transforms[name] = T

    for role, (yaw, pitch, thrust, dilate) in EYE_FAPS.items():
        eye = kin.eyeballs.get(role)
        if eye is None or not (v[yaw] or v[pitch] or v[thrust] or v[dilate]):
            continue
        R = rotation_matrix(_axis(yaw), v[yaw] * u[yaw]) @ rotation_matrix(
            _axis(pitch), v[pitch] * u[pitch])
        t = v[thrust] * u[thrust] * _direction(thrust)
        M = rigid_transform(R, eye.pivot, t)
        for name in eye.parts:
            transforms[name] = M
            if v[dilate]:
                pupil[name] = float(v[dilate] * u[dilate])

    if v[TONGUE_ROLL] and kin.tongue_axis is not None:
        origin, axis = kin.tongue_axis
        theta = v[TONGUE_ROLL] * u[TONGUE_ROLL]
        for fp_id in ("6.3", "6.4"):
            if fp_id not in kin._index:
                continue
            i = kin._index[fp_id]
            r = kin.positions[i] - origin
            # Turn in the sense that raises the point (+y): the U of "concave upward".
            sense = 1.0 if np.cross(axis, r)[1] >= 0 else -1.0
            D[i] += rotation_matrix(axis, sense * theta) @ r - r

    head = np.eye(4)
    if kin.head_pivot is not None and (v[48] or v[49] or v[50]):
        R = np.eye(3)
        for n in (49, 48, 50):  # R_yaw @ R_pitch @ R_roll
            if v[n]:
                R = R @ rotation_matrix(_axis(n), v[n] * u[n])
        head = rigid_transform(R, kin.head_pivot)

    if v[19] or v[20] or v[21] or v[22]:
        lids_meet(kin, D)
    if v[37] or v[38]:
        brows_meet(kin, D)
    D.setflags(write=False)
    v.setflags(write=False)
    return Motion(
        fp_ids=kin.fp_ids, displacement=D, transforms=MappingProxyType(transforms), head=head,
        pupil_dilation=MappingProxyType(pupil), values=v, ignored=ignored,
    )
