"""The standard's feature-point location constraints: parse, check, derive.

Annex C ties some feature points to others ("2.6: x = (2.2.x + 2.4.x)/2",
"2.11: x between 8.7.x and 8.3.x", "11.3: further left than 4.3.x"). The
reference list of them is recalled, not sourced, and only partly confirmed by a
real model (SOURCES.md of the reference tables; 9.12-9.14 fail on Candide-3), so
a check here *reports* and never blocks: every constraint carries
``unverified`` and its ``evidence`` so callers can weigh a violation.

Grammar of a constraint (the ``constraint`` column of ``data/feature_points.csv``),
parsed once with a small hand-written parser (no ``eval``)::

    constraint  := clause ( "; " clause )*          all clauses must hold
    clause      := relation ( ", or " alternative )*  the relation, or any alternative
    alternative := relation | free text             free text cannot be checked on points
    relation    := AXIS " = " value
                 | AXIS " between " ref " and " ref
                 | "further " ("left" | "right") " than " ref
    value       := ref | "(" ref ( " + " ref )* ")/" INT
    ref         := ID "." AXIS                      e.g. 7.1.x

"further left than r" means x >= r (+x is the face's left), "further right"
x <= r. Coordinates are in model units, +x the face's left, +y up, +z out of
the face.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from workbench.errors import FeaturePointError, ParseError, WorkbenchError
from workbench.mpeg4.tables import (
    FEATURE_POINT_IDS,
    feature_point,
    feature_points,
    is_feature_point_id,
)

#: Default tolerance of :func:`check_constraints`, as a fraction of the face size.
#: Feature points sit on mesh vertices; on the coarse meshes this project handles
#: (MediaPipe canonical face, 468 vertices; Surrey reference face, 845) the median
#: edge is 3.0 % and 2.7 % of the bounding-box diagonal, so snapping a point to
#: the nearest vertex alone moves it by up to ~1.5 % of the face. 2 % accepts that
#: plus the small asymmetry of real faces, and still flags a point on the wrong
#: feature (a lip point off by a lip width is ~10 %).
DEFAULT_TOLERANCE = 0.02

#: Evidence values under which a constraint counts as corroborated by a real model.
CORROBORATED = frozenset({"candide", "candide-approx", "candide-alternative"})

_AXES = ("x", "y", "z")
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_ID = r"\d+\.\d+"
_REF = re.compile(rf"^({_ID})\.([xyz])$")
_MEAN = re.compile(rf"^\(\s*({_ID}\.[xyz](?:\s*\+\s*{_ID}\.[xyz])*)\s*\)\s*/\s*(\d+)$")
_EQUAL = re.compile(r"^([xyz])\s*=\s*(.+)$")
_BETWEEN = re.compile(rf"^([xyz])\s+between\s+({_ID}\.[xyz])\s+and\s+({_ID}\.[xyz])$")
_BEYOND = re.compile(rf"^further\s+(left|right)\s+than\s+({_ID}\.[xyz])$")
# A text that starts like a relation must parse as one; anything else is free text.
_RELATION_START = re.compile(r"^(?:[xyz]\s*(?:=|between\b)|further\b)")

# The centre of head rotation; when it is absent "7.1.x" falls back to the midline.
_HEAD_CENTRE = "7.1"


@dataclass(frozen=True)
class Ref:
    """One coordinate of a feature point: ``Ref("7.1", "x")`` is ``7.1.x``."""

    point: str
    axis: str

    def __str__(self) -> str:
        return f"{self.point}.{self.axis}"


@dataclass(frozen=True)
class Relation:
    """A checkable relation on one coordinate of the constrained point.

    Attributes
    ----------
    kind
        ``"equal"`` (coordinate = mean of ``refs``), ``"between"`` (between the
        two ``refs``, either order) or ``"beyond"`` (``sense * (c - ref) >= 0``).
    axis
        Coordinate of the constrained point: ``"x"``, ``"y"`` or ``"z"``.
    refs
        The coordinates the relation reads.
    sense
        For ``"beyond"``: +1 (further left: c >= ref) or -1 (further right);
        0 otherwise.
    text
        The relation as written.
    """

    kind: str
    axis: str
    refs: tuple[Ref, ...]
    sense: int
    text: str

    @property
    def points(self) -> tuple[str, ...]:
        """Feature points the relation reads, without repeats."""
        return tuple(dict.fromkeys(r.point for r in self.refs))

    def allowed(self, values: tuple[float, ...]) -> tuple[float, float]:
        """Allowed interval (lo, hi) of the coordinate given the refs' values."""
        if self.kind == "equal":
            m = sum(values) / len(values)
            return m, m
        if self.kind == "between":
            return min(values), max(values)
        return (values[0], np.inf) if self.sense > 0 else (-np.inf, values[0])


@dataclass(frozen=True)
class Clause:
    """One ``;``-separated part of a constraint: a relation or its alternatives.

    ``relations`` are the checkable forms (any one holding satisfies the clause);
    ``descriptions`` are free-text alternatives ("or the nose bump") that
    feature points alone cannot check.
    """

    relations: tuple[Relation, ...]
    descriptions: tuple[str, ...]
    text: str

    @property
    def axis(self) -> str:
        return self.relations[0].axis


@dataclass(frozen=True)
class Constraint:
    """The location constraint of one feature point.

    Attributes
    ----------
    point
        The constrained feature point.
    text
        The constraint as written in the table.
    clauses
        Parsed clauses; all must hold.
    evidence
        How far a real model corroborates it (see ``data/feature_points.csv``).
    """

    point: str
    text: str
    clauses: tuple[Clause, ...]
    evidence: str = ""

    @property
    def unverified(self) -> bool:
        """True unless a real model's geometry corroborates the whole constraint.

        All constraints are recalled rather than sourced; ``False`` only means
        one model (visage Candide-3) satisfies it.
        """
        return self.evidence not in CORROBORATED

    @property
    def points(self) -> tuple[str, ...]:
        """Feature points any clause reads, without repeats."""
        return tuple(dict.fromkeys(
            p for c in self.clauses for r in c.relations for p in r.points
        ))


# -- parsing --------------------------------------------------------------------------


def _ref(text: str, where: str) -> Ref:
    m = _REF.match(text.strip())
    if not m or not is_feature_point_id(m.group(1)):
        raise ParseError(where, None, "a coordinate like 7.1.x", text)
    return Ref(m.group(1), m.group(2))


def _relation(text: str, where: str) -> Relation:
    t = text.strip()
    m = _BETWEEN.match(t)
    if m:
        return Relation("between", m.group(1), (_ref(m.group(2), where), _ref(m.group(3), where)),
                        0, t)
    m = _BEYOND.match(t)
    if m:
        return Relation("beyond", "x", (_ref(m.group(2), where),),
                        1 if m.group(1) == "left" else -1, t)
    m = _EQUAL.match(t)
    if m:
        value = m.group(2).strip()
        mean = _MEAN.match(value)
        if mean:
            refs = tuple(_ref(r, where) for r in mean.group(1).split("+"))
            if int(mean.group(2)) != len(refs):
                raise ParseError(where, None, f"a mean: divisor {len(refs)}", t)
            return Relation("equal", m.group(1), refs, 0, t)
        return Relation("equal", m.group(1), (_ref(value, where),), 0, t)
    raise ParseError(where, None, "a relation ('x = ...', 'x between ... and ...', "
                     "'further left/right than ...')", t)


def parse_constraint(text: str, point: str, evidence: str = "",
                     source: str = "feature_points.csv") -> Constraint:
    """Parse a constraint text (grammar in the module docstring).

    Parameters
    ----------
    text
        E.g. ``"x = (3.7.x + 3.11.x)/2"``.
    point
        The constrained feature point (for messages and the record).
    evidence
        Its corroboration (``Constraint.evidence``).
    source
        Named in the error message.

    Raises
    ------
    ParseError
        The text does not follow the grammar, or a clause has only free text.
    """
    where = f"{source} (constraint of {point})"
    clauses = []
    for part in text.split(";"):
        alternatives = [a.strip() for a in re.split(r",\s*or\s+", part.strip())]
        relations, descriptions = [], []
        for a in alternatives:
            if _RELATION_START.match(a):
                relations.append(_relation(a, where))
            elif relations:
                descriptions.append(a)
            else:
                raise ParseError(where, None, "a relation before any free-text alternative", a)
        clauses.append(Clause(tuple(relations), tuple(descriptions), part.strip()))
    return Constraint(point, text, tuple(clauses), evidence)


@functools.cache
def _constraints() -> dict[str, Constraint]:
    return {
        fp.id: parse_constraint(fp.constraint, fp.id, fp.constraint_evidence)
        for fp in feature_points()
        if fp.constraint
    }


def all_constraints() -> tuple[Constraint, ...]:
    """All constraints of the standard's table, in feature-point order (parsed once)."""
    return tuple(_constraints().values())


def constraint(fp_id: str) -> Constraint | None:
    """The constraint of one feature point, ``None`` when it has none.

    Raises
    ------
    FeaturePointError
        ``fp_id`` is not a standard feature-point id.
    """
    if not is_feature_point_id(fp_id):
        raise FeaturePointError(f"unknown feature point {fp_id!r}")
    return _constraints().get(fp_id)


# -- checking -------------------------------------------------------------------------


@dataclass(frozen=True)
class ConstraintViolation:
    """A clause of a constraint that a face breaks by more than the tolerance.

    Attributes
    ----------
    point
        The feature point that breaks it.
    constraint
        The whole constraint text; ``clause`` the part that fails.
    axis
        Coordinate concerned (``"x"``, ``"y"``, ``"z"``).
    value
        The point's coordinate, model units.
    allowed
        Allowed interval (lo, hi) of it, model units (lo == hi for ``=``).
    residual
        ``value`` minus the nearest allowed value, model units (signed: > 0
        means too far towards +axis).
    relative
        ``residual / scale`` (fraction of the face size).
    unverified, evidence
        From the :class:`Constraint`: weigh an unverified violation lightly.
    note
        How a reference was obtained when not directly (the 7.1 midline fallback).
    """

    point: str
    constraint: str
    clause: str
    axis: str
    value: float
    allowed: tuple[float, float]
    residual: float
    relative: float
    unverified: bool
    evidence: str
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["allowed"] = [None if not np.isfinite(v) else v for v in self.allowed]
        return d


@dataclass(frozen=True)
class NotCheckable:
    """A clause that could not be decided: points it reads are missing, or it fails
    its checkable form but has a free-text alternative."""

    point: str
    constraint: str
    clause: str
    reason: str
    missing: tuple[str, ...] = ()
    unverified: bool = True

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["missing"] = list(self.missing)
        return d


class ConstraintReport(list[ConstraintViolation]):
    """Result of :func:`check_constraints`: the list of violations, plus

    Attributes
    ----------
    unchecked
        The "not checkable" clauses (:class:`NotCheckable`): referenced points
        missing, or only a free-text alternative could save them; never
        violations.
    satisfied
        ``(point, clause text)`` of the clauses that hold.
    scale, tol
        The face size and relative tolerance used (threshold ``tol * scale``).
    """

    def __init__(self, violations: list[ConstraintViolation],
                 unchecked: list[NotCheckable],
                 satisfied: list[tuple[str, str]], scale: float, tol: float) -> None:
        super().__init__(violations)
        self.unchecked = unchecked
        self.satisfied = satisfied
        self.scale = scale
        self.tol = tol

    @property
    def violations(self) -> list[ConstraintViolation]:
        """The violations as a plain list (the report itself is that list)."""
        return list(self)

    def as_dict(self) -> dict[str, Any]:
        return {
            "scale": self.scale,
            "tol": self.tol,
            "violations": [v.as_dict() for v in self],
            "unchecked": [n.as_dict() for n in self.unchecked],
            "satisfied": [list(s) for s in self.satisfied],
        }


def _points(positions: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Standard feature points of ``positions`` as (3,) float arrays (others ignored)."""
    out = {}
    for fp_id, p in positions.items():
        if not is_feature_point_id(fp_id):
            continue
        try:
            a = np.asarray(p, dtype=np.float64)
        except (TypeError, ValueError):
            a = np.empty(0)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise FeaturePointError(
                f"feature point {fp_id}: position must be 3 finite numbers, got {p!r}"
            )
        out[fp_id] = a
    return out


def _midline_x(pts: Mapping[str, np.ndarray], exclude: str) -> tuple[float, str] | None:
    """Estimate of 7.1.x (the midline) when 7.1 itself is absent.

    Median x of the present midline (side M) points other than ``exclude``;
    without any, the median of the midpoints of present left/right mirror
    pairs. The median keeps one misplaced midline point from shifting the
    midline for every other point.
    """
    mids = [pts[i][0] for i in pts if i != exclude and feature_point(i).side == "M"]
    if mids:
        note = f"7.1 absent: midline x = median of {len(mids)} midline point(s)"
        return float(np.median(mids)), note
    pairs = [(pts[a][0] + pts[b][0]) / 2 for a, b in _mirror_pairs() if a in pts and b in pts]
    if pairs:
        note = f"7.1 absent: midline x = median of {len(pairs)} left/right pair midpoint(s)"
        return float(np.median(pairs)), note
    return None


@functools.cache
def _mirror_pairs() -> tuple[tuple[str, str], ...]:
    """(left, right) feature-point pairs."""
    return tuple((p.id, p.mirror) for p in feature_points() if p.side == "L")


def check_constraints(positions: Mapping[str, np.ndarray], scale: float,
                      tol: float = DEFAULT_TOLERANCE) -> ConstraintReport:
    """Check a face's feature points against the standard's location constraints.

    Parameters
    ----------
    positions
        Feature-point id -> (3,) position in model units (+x the face's
        left). Ids that are not standard are ignored.
    scale
        Face size in model units (e.g. ``FaceModel.size``, the skin's
        bounding-box diagonal); residuals are also reported relative to it.
    tol
        Tolerance as a fraction of ``scale``: a clause is violated when its
        residual exceeds ``tol * scale``. Default :data:`DEFAULT_TOLERANCE`
        (0.02; see there for why).

    Returns
    -------
    ConstraintReport
        A list of :class:`ConstraintViolation` (one per failing clause, in
        feature-point order) with ``unchecked`` (the not-checkable clauses)
        and ``satisfied`` alongside. Constraints of absent points are not reported at all.

    Notes
    -----
    - A clause missing a referenced point goes to ``unchecked``, except
      ``7.1.x``: when 7.1 (inside the head, often not placed) is absent, the
      midline stands in: the median x of the other present midline (side M)
      points, or without any the median midpoint of present left/right
      mirror pairs; the violation's ``note`` says so. (A median, so that one
      misplaced midline point does not shift the midline for all the others.)
    - A clause whose checkable form fails but which offers a free-text
      alternative ("or the nose bump") goes to ``unchecked``: the points
      alone cannot tell whether the alternative holds.
    - Nothing is raised for a bad face: violations are reports.

    Raises
    ------
    WorkbenchError
        ``scale`` or ``tol`` not a positive finite number.
    FeaturePointError
        A position that is not three finite numbers.
    """
    if not (np.isfinite(scale) and scale > 0):
        raise WorkbenchError(f"constraint check: face scale must be positive, got {scale!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise WorkbenchError(f"constraint check: tolerance must be >= 0, got {tol!r}")
    pts = _points(positions)
    threshold = tol * scale
    violations: list[ConstraintViolation] = []
    skipped: list[NotCheckable] = []
    satisfied: list[tuple[str, str]] = []

    for c in all_constraints():
        if c.point not in pts:
            continue
        for clause in c.clauses:
            outcome = _check_clause(c, clause, pts, threshold)
            if outcome is None:
                satisfied.append((c.point, clause.text))
            elif isinstance(outcome, NotCheckable):
                skipped.append(outcome)
            else:
                rel, value, allowed, residual, note = outcome
                if clause.descriptions:
                    skipped.append(NotCheckable(
                        c.point, c.text, clause.text,
                        f"'{rel.text}' is off by {residual:.6g}; the "
                        f"alternative '{'; '.join(clause.descriptions)}' needs the mesh",
                        (), c.unverified))
                    continue
                violations.append(ConstraintViolation(
                    c.point, c.text, clause.text, rel.axis, value, allowed, residual,
                    residual / scale, c.unverified, c.evidence, note))
    return ConstraintReport(violations, skipped, satisfied, float(scale), float(tol))


def _check_clause(
    c: Constraint, clause: Clause, pts: Mapping[str, np.ndarray], threshold: float
) -> NotCheckable | tuple[Relation, float, tuple[float, float], float, str] | None:
    """``None`` if the clause holds, a :class:`NotCheckable`, or the failing
    relation closest to holding as ``(relation, value, allowed, residual, note)``."""
    best = None
    missing: list[str] = []
    for rel in clause.relations:
        values, notes, absent = [], [], []
        for r in rel.refs:
            if r.point in pts:
                values.append(float(pts[r.point][_AXIS_INDEX[r.axis]]))
            elif r.point == _HEAD_CENTRE and r.axis == "x":
                mid = _midline_x(pts, exclude=c.point)
                if mid is None:
                    absent.append(r.point)
                else:
                    values.append(mid[0])
                    notes.append(mid[1])
            else:
                absent.append(r.point)
        if absent:
            missing += absent
            continue
        value = float(pts[c.point][_AXIS_INDEX[rel.axis]])
        lo, hi = rel.allowed(tuple(values))
        residual = value - min(max(value, lo), hi)
        if abs(residual) <= threshold:
            return None
        if best is None or abs(residual) < abs(best[3]):
            best = (rel, value, (lo, hi), residual, "; ".join(notes))
    if best is None:
        absent = tuple(dict.fromkeys(missing))
        return NotCheckable(c.point, c.text, clause.text,
                            "missing feature point(s) " + ", ".join(absent), absent,
                            c.unverified)
    return best


# -- deriving missing points ----------------------------------------------------------

_HALFWAY = re.compile(rf"halfway between ({_ID}) and ({_ID})$")


@functools.cache
def derivable_points() -> dict[str, dict[str, tuple[str, ...]]]:
    """Points the standard fully determines from others, and how.

    Returns
    -------
    dict
        id -> axis -> ids whose mean gives that coordinate. A point is listed
        when its definition ("halfway between A and B": the midpoint of A and
        B, all three coordinates) together with the equality clauses of its
        constraint fixes x, y and z. With the current tables these are the
        lip contour midpoints 2.6-2.9 and 8.5-8.8; their constraint
        ``x = (A.x + B.x)/2`` agrees with the midpoint. Points with only some
        coordinates fixed (3.1: x only; 11.5: x and z) are not derivable.
    """
    out: dict[str, dict[str, tuple[str, ...]]] = {}
    for fp in feature_points():
        axes: dict[str, tuple[str, ...]] = {}
        m = _HALFWAY.search(fp.description)
        if m:
            axes = {a: (m.group(1), m.group(2)) for a in _AXES}
        con = _constraints().get(fp.id)
        if con is not None:
            for clause in con.clauses:
                rel = clause.relations[0]
                if (len(clause.relations) == 1 and not clause.descriptions
                        and rel.kind == "equal" and rel.axis not in axes
                        and all(r.axis == rel.axis for r in rel.refs)):
                    axes[rel.axis] = tuple(r.point for r in rel.refs)
        if set(axes) == set(_AXES):
            out[fp.id] = axes
    return out


def derive_missing(positions: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Positions of absent feature points that present ones fully determine.

    Parameters
    ----------
    positions
        Feature-point id -> (3,) position in model units.

    Returns
    -------
    dict
        id -> (3,) float64 position for the points of :func:`derivable_points`
        that are absent from ``positions`` and whose sources are present (or
        derivable themselves; derivation repeats until nothing new follows).
        Present points are never returned or changed. Callers should flag the
        points they add as derived: they are the standard's idealisation
        (e.g. the chord midpoint of a lip contour), not a measurement.

    Raises
    ------
    FeaturePointError
        A position that is not three finite numbers.
    """
    known = _points(positions)
    derived: dict[str, np.ndarray] = {}
    rules = derivable_points()
    progress = True
    while progress:
        progress = False
        for fp_id in FEATURE_POINT_IDS:
            if fp_id in known or fp_id not in rules:
                continue
            axes = rules[fp_id]
            if all(p in known for ids in axes.values() for p in ids):
                derived[fp_id] = np.array([
                    np.mean([known[p][_AXIS_INDEX[a]] for p in axes[a]]) for a in _AXES
                ])
                known[fp_id] = derived[fp_id]
                progress = True
    return derived
