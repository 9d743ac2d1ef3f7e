"""The standard's tables: FAPs, FAP groups, feature points, FAPUs, visemes, expressions.

The facts live in package data (``workbench/mpeg4/data/*.csv``, the project's own
format; each file's header comment says where its facts come from and how
disagreements between sources were resolved). They are read once, on first use,
into frozen records; every lookup returns the same objects.

Lookups take a number or a name (case-insensitive) and raise a
:class:`~workbench.errors.WorkbenchError` (:class:`~workbench.errors.FeaturePointError`
for feature points) naming the closest valid keys when the key is unknown.

Coordinate frame for motion directions (the model convention): +x is the face's
left, +y up, +z out of the face (the gaze direction of the neutral face).
"""

from __future__ import annotations

import csv
import difflib
import functools
import io
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from importlib import resources
from typing import Any

from workbench.errors import FeaturePointError, ParseError, WorkbenchError

# -- feature-point ids (no file access: FaceModel validates every id through this) ------

#: Number of feature points in each feature-point group (groups 2..11).
FEATURE_POINT_GROUP_SIZES: dict[int, int] = {
    2: 14, 3: 14, 4: 6, 5: 4, 6: 4, 7: 1, 8: 10, 9: 15, 10: 10, 11: 6,
}

#: The 84 standard feature-point ids in the standard's order ("2.1" ... "11.6").
FEATURE_POINT_IDS: tuple[str, ...] = tuple(
    f"{g}.{i}" for g, n in FEATURE_POINT_GROUP_SIZES.items() for i in range(1, n + 1)
)

_ID_SET = frozenset(FEATURE_POINT_IDS)


def is_feature_point_id(id: str) -> bool:
    """Return whether ``id`` is one of the 84 standard feature-point ids.

    Parameters
    ----------
    id
        Candidate id such as ``"2.1"``. Exact spelling only: ``"2.01"``,
        ``" 2.1"`` or ``"2.1.x"`` are not ids; neither is anything but a ``str``.

    Returns
    -------
    bool
        ``True`` for 2.1-2.14, 3.1-3.14, 4.1-4.6, 5.1-5.4, 6.1-6.4, 7.1,
        8.1-8.10, 9.1-9.15, 10.1-10.10 and 11.1-11.6.
    """
    return isinstance(id, str) and id in _ID_SET


#: Unit vectors of the direction words used for a positive FAP value (model frame).
MOTION_VECTORS: dict[str, tuple[float, float, float]] = {
    "left": (1.0, 0.0, 0.0),
    "right": (-1.0, 0.0, 0.0),
    "up": (0.0, 1.0, 0.0),
    "down": (0.0, -1.0, 0.0),
    "forward": (0.0, 0.0, 1.0),
}

#: Angle unit of the rotational FAPs, radians (FAPU ``AU``).
AU_RADIANS = 1e-5
#: Distance FAPUs are their base distance divided by this.
FAPU_DIVISOR = 1024


_MOTION_OF_ROLE = {
    "moves": "translation", "rotates": "rotation", "scales": "scale", "high-level": "high-level",
}


def _cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    # "+ 0.0" turns -0.0 into 0.0 so that JSON output reads cleanly.
    return (
        a[1] * b[2] - a[2] * b[1] + 0.0,
        a[2] * b[0] - a[0] * b[2] + 0.0,
        a[0] * b[1] - a[1] * b[0] + 0.0,
    )


# -- records --------------------------------------------------------------------------


@dataclass(frozen=True)
class Fap:
    """One facial animation parameter (a row of the Annex C FAP table).

    Attributes
    ----------
    number
        FAP number, 1..68.
    name
        Annex name (spelling normalised, D8), e.g. ``"open_jaw"``.
    units
        FAPU of the value: ``"MNS"``, ``"MW"``, ``"ES"``, ``"ENS"``, ``"IRISD"``,
        ``"AU"`` (1e-5 rad), or ``"na"`` for the high-level FAPs 1 and 2.
    direction
        ``"U"`` (unidirectional: values >= 0), ``"B"`` (bidirectional) or ``"na"``.
    positive_motion
        Motion for a positive value: ``up``, ``down``, ``left``, ``right``,
        ``forward`` (also for rotations: which way the gaze or face turns),
        ``growing`` (pupil), ``concave upward`` (tongue roll), ``na``.
    group
        FAP group 1..10.
    fp
        The feature point the FAP acts on, or ``None`` where the Annex gives
        none (eyeballs 23-28, D3; head 48-50, D4; FAPs 1 and 2). For FAP 47
        (tongue roll, two points) it is the first of :attr:`points`.
    points
        All feature points the FAP acts on (two only for FAP 47: 6.3 and 6.4).
    role
        ``"moves"``, ``"rotates"``, ``"scales"`` or ``"high-level"``.
    anchor
        For FAPs without points: the rotation centre (3.5/3.6 for eyeball
        yaw/pitch, 7.1 for the head) or the eyeball centre that is moved
        (thrust 27/28); else ``None``.
    quant_step
        Quantisation step of the FAP coder.
    iframe_range, pframe_range
        (min, max) quantised values in intra and predicted frames.
    mirror
        Number of the same FAP on the other side of the face, or ``None``.
    bifs_field
        Field name in the BIFS ``FAP`` node (differs from ``name`` for 6, 7,
        10, 11, 53, 54; D7).
    note
        Why a value is what it is (the disagreement resolved), or ``""``.
    description
        What the FAP does.
    """

    number: int
    name: str
    units: str
    direction: str
    positive_motion: str
    group: int
    fp: str | None
    points: tuple[str, ...]
    role: str
    anchor: str | None
    quant_step: int
    iframe_range: tuple[int, int]
    pframe_range: tuple[int, int]
    mirror: int | None
    bifs_field: str
    note: str = ""
    description: str = ""

    @property
    def motion(self) -> str:
        """``"translation"``, ``"rotation"``, ``"scale"`` or ``"high-level"``."""
        return _MOTION_OF_ROLE[self.role]

    @property
    def is_rotation(self) -> bool:
        """True for the angle FAPs (units AU): eyeball yaw/pitch, tongue roll, head."""
        return self.role == "rotates"

    @property
    def translation(self) -> tuple[float, float, float] | None:
        """Unit vector (model frame) a positive value moves the point along.

        ``None`` for rotations, the pupil scale FAPs and the high-level FAPs.
        """
        if self.role != "moves":
            return None
        return MOTION_VECTORS[self.positive_motion]

    @property
    def rotation_axis(self) -> tuple[float, float, float] | None:
        """Axis (model frame) a positive value rotates about, right-handed.

        Derived from :attr:`positive_motion`: for yaw and pitch the gaze (+z)
        turns towards the named direction, for roll the top of the head (+y)
        does, so the axis is ``reference x direction`` (yaw: +y, pitch "down":
        +x, roll "right": +z). ``None`` for non-rotations and for the tongue
        roll, whose two borders turn in opposite senses.
        """
        if self.role != "rotates" or self.positive_motion not in MOTION_VECTORS:
            return None
        reference = (0.0, 1.0, 0.0) if self.name.endswith("_roll") else (0.0, 0.0, 1.0)
        return _cross(reference, MOTION_VECTORS[self.positive_motion])

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field plus ``motion``, ``translation``, ``rotation_axis``."""
        d = asdict(self)
        for k in ("points", "iframe_range", "pframe_range"):
            d[k] = list(d[k])
        t, r = self.translation, self.rotation_axis
        d["motion"] = self.motion
        d["translation"] = None if t is None else list(t)
        d["rotation_axis"] = None if r is None else list(r)
        return d


@dataclass(frozen=True)
class FapGroup:
    """A FAP group (the unit of the FAP masks): number 1..10, name, member FAP numbers."""

    number: int
    name: str
    faps: tuple[int, ...]

    def as_dict(self) -> dict[str, Any]:
        return {"number": self.number, "name": self.name, "faps": list(self.faps)}


@dataclass(frozen=True)
class FeaturePointInfo:
    """What the standard says about one feature point (not a model's position of it).

    Attributes
    ----------
    id
        ``"group.index"``, e.g. ``"2.1"``.
    group, index
        The two parts of the id as integers.
    side
        ``"L"`` (the face's left, +x), ``"R"`` (right, -x) or ``"M"`` (midline).
    mirror
        The same point on the other side of the face (``"2.4"`` <-> ``"2.5"``),
        ``None`` for midline points.
    description
        Where the point is.
    faps
        FAPs that move the point.
    related_faps
        FAPs that use the point without moving it (rotation centres, D3/D4).
    constraint
        The standard's location constraint as text (``""`` when none);
        :mod:`workbench.mpeg4.constraints` parses it.
    constraint_evidence
        How far a real model corroborates the constraint (see
        ``data/feature_points.csv``): ``candide``, ``candide-approx``,
        ``candide-alternative``, ``candide-y-only``, ``contradicted``,
        ``unchecked``, or ``""``.
    note
        Disagreements touching the point, or ``""``.
    """

    id: str
    group: int
    index: int
    side: str
    mirror: str | None
    description: str
    faps: tuple[int, ...]
    related_faps: tuple[int, ...]
    constraint: str
    constraint_evidence: str
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["faps"] = list(self.faps)
        d["related_faps"] = list(self.related_faps)
        return d


@dataclass(frozen=True)
class FapuDef:
    """Definition of one facial animation parameter unit.

    Attributes
    ----------
    name
        ``"IRISD"``, ``"ES"``, ``"ENS"``, ``"MNS"``, ``"MW"`` or ``"AU"``.
    base
        Base distance of the neutral face (``"IRISD0"``...), ``None`` for AU.
    formula
        How the base distance is measured (model frame), ``""`` for AU.
    points
        Feature points the formula reads.
    divisor
        1024 for the distance units (unit = base / 1024), ``None`` for AU.
    radians
        Size of the unit in radians (1e-5 for AU), ``None`` for distance units.
    description
        What the distance is.
    faps
        FAPs whose values are in this unit.
    """

    name: str
    base: str | None
    formula: str
    points: tuple[str, ...]
    divisor: int | None
    radians: float | None
    description: str
    faps: tuple[int, ...] = field(default=())

    @property
    def is_angle(self) -> bool:
        return self.radians is not None

    @property
    def definition(self) -> str:
        """``"MNS0 = 9.15.y - 2.2.y"``; the description for AU."""
        return f"{self.base} = {self.formula}" if self.base else self.description

    @property
    def unit_value(self) -> str:
        """The size of one unit in words: ``"MNS0/1024"`` or ``"1e-5 rad"``."""
        if self.base:
            return f"{self.base}/{self.divisor}"
        mantissa, exponent = f"{self.radians:e}".split("e")
        return f"{float(mantissa):g}e{int(exponent)} rad"

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["points"] = list(self.points)
        d["faps"] = list(self.faps)
        d["definition"] = self.definition
        d["unit_value"] = self.unit_value
        return d


@dataclass(frozen=True)
class Viseme:
    """A viseme (``viseme_select`` value of FAP 1): number 0..14 (0 = none/silence).

    ``sampa``/``ipa`` list the phonemes it stands for (empty for 0); ``examples``
    are words containing them.
    """

    number: int
    name: str
    sampa: tuple[str, ...]
    ipa: tuple[str, ...]
    examples: tuple[str, ...]
    note: str = ""

    @property
    def phonemes(self) -> tuple[str, ...]:
        """The phonemes in SAMPA, the notation the standard's viseme table uses."""
        return self.sampa

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("sampa", "ipa", "examples"):
            d[k] = list(d[k])
        d["phonemes"] = list(self.phonemes)
        return d


@dataclass(frozen=True)
class Expression:
    """A facial expression (``expression_select`` value of FAP 2): 0 = neutral, 1..6 primaries."""

    number: int
    name: str
    description: str

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


# -- reading the package data ---------------------------------------------------------

_DATA = "workbench/mpeg4/data/"


def _read(name: str, columns: tuple[str, ...]) -> list[tuple[int, dict[str, str]]]:
    """Rows of a package CSV (comment lines skipped) with their 1-based line numbers."""
    text = resources.files(__package__).joinpath("data", name).read_text(encoding="utf-8")
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), 1) if not ln.startswith("#")]
    reader = csv.reader(io.StringIO("\n".join(ln for _, ln in lines)))
    header = next(reader, None)
    if header is None or tuple(header) != columns:
        raise ParseError(_DATA + name, lines[0][0] if lines else None,
                         "header " + ",".join(columns), ",".join(header or []))
    out = []
    for i, row in enumerate(reader, 1):
        lineno = lines[i][0] if i < len(lines) else None
        if len(row) != len(columns):
            raise ParseError(_DATA + name, lineno, f"{len(columns)} fields", ",".join(row))
        out.append((lineno, dict(zip(columns, row, strict=True))))
    return out


def _int(value: str, file: str, line: int | None, what: str) -> int:
    try:
        return int(value)
    except ValueError:
        raise ParseError(_DATA + file, line, what, value) from None


def _opt_int(value: str, file: str, line: int | None, what: str) -> int | None:
    return None if value == "" else _int(value, file, line, what)


def _ints(value: str, file: str, line: int | None, what: str) -> tuple[int, ...]:
    return tuple(_int(v, file, line, what) for v in value.split("|")) if value else ()


def _strs(value: str) -> tuple[str, ...]:
    return tuple(value.split("|")) if value else ()


@functools.cache
def _fap_table() -> tuple[Fap, ...]:
    f = "faps.csv"
    cols = ("fap", "name", "fapu", "dir", "positive", "group", "points", "role", "anchor",
            "quant", "i_min", "i_max", "p_min", "p_max", "mirror", "bifs", "note", "description")
    faps = []
    for line, r in _read(f, cols):
        points = _strs(r["points"])
        for p in points:
            if not is_feature_point_id(p):
                raise ParseError(_DATA + f, line, "feature-point ids in 'points'", p)
        if r["role"] not in ("moves", "rotates", "scales", "high-level"):
            raise ParseError(_DATA + f, line, "role moves/rotates/scales/high-level", r["role"])
        if r["role"] == "moves" and r["positive"] not in MOTION_VECTORS:
            raise ParseError(_DATA + f, line, "a direction word for a translation",
                             r["positive"])
        faps.append(Fap(
            number=_int(r["fap"], f, line, "FAP number"),
            # D8: names are stored already normalised (no stray spaces, 'eyeball').
            name=r["name"],
            # D5: FAP 19 is IRISD in the data file (Xface's MNS is a bug there).
            units=r["fapu"],
            direction=r["dir"],
            positive_motion=r["positive"],
            group=_int(r["group"], f, line, "group number"),
            # D3/D4: the Annex gives no point for eyeball and head rotations; the
            # rotation centre is in 'anchor', not in 'fp'.
            fp=points[0] if points else None,
            points=points,
            role=r["role"],
            anchor=r["anchor"] or None,
            quant_step=_int(r["quant"], f, line, "quantisation step"),
            iframe_range=(_int(r["i_min"], f, line, "I-frame min"),
                          _int(r["i_max"], f, line, "I-frame max")),
            pframe_range=(_int(r["p_min"], f, line, "P-frame min"),
                          _int(r["p_max"], f, line, "P-frame max")),
            mirror=_opt_int(r["mirror"], f, line, "mirror FAP number"),
            bifs_field=r["bifs"],
            note=r["note"],
            description=r["description"],
        ))
    if [x.number for x in faps] != list(range(1, 69)):
        raise ParseError(_DATA + f, None, "FAPs 1..68 in order")
    return tuple(faps)


@functools.cache
def _group_table() -> tuple[FapGroup, ...]:
    members: dict[int, list[int]] = {}
    for x in _fap_table():
        members.setdefault(x.group, []).append(x.number)
    return tuple(
        FapGroup(_int(r["group"], "fap_groups.csv", line, "group number"), r["name"],
                 tuple(members.get(int(r["group"]), ())))
        for line, r in _read("fap_groups.csv", ("group", "name"))
    )


@functools.cache
def _feature_point_table() -> tuple[FeaturePointInfo, ...]:
    f = "feature_points.csv"
    cols = ("id", "group", "index", "side", "mirror", "moved_by", "related", "constraint",
            "evidence", "note", "description")
    out = []
    for line, r in _read(f, cols):
        if not is_feature_point_id(r["id"]):
            raise ParseError(_DATA + f, line, "a standard feature-point id", r["id"])
        if r["side"] not in ("L", "R", "M"):
            raise ParseError(_DATA + f, line, "side L, R or M", r["side"])
        if (r["mirror"] == "") != (r["side"] == "M") or (
                r["mirror"] and not is_feature_point_id(r["mirror"])):
            raise ParseError(_DATA + f, line, "a mirror id for L/R points, none for M",
                             r["mirror"])
        out.append(FeaturePointInfo(
            id=r["id"],
            group=_int(r["group"], f, line, "group"),
            index=_int(r["index"], f, line, "index"),
            side=r["side"],
            mirror=r["mirror"] or None,
            description=r["description"],
            faps=_ints(r["moved_by"], f, line, "FAP numbers"),
            related_faps=_ints(r["related"], f, line, "FAP numbers"),
            constraint=r["constraint"],
            constraint_evidence=r["evidence"],
            note=r["note"],
        ))
    if tuple(p.id for p in out) != FEATURE_POINT_IDS:
        raise ParseError(_DATA + f, None, "the 84 feature points in the standard's order")
    return tuple(out)


@functools.cache
def _fapu_table() -> tuple[FapuDef, ...]:
    f = "fapu.csv"
    cols = ("name", "base", "formula", "points", "divisor", "radians", "description")
    users: dict[str, list[int]] = {}
    for x in _fap_table():
        users.setdefault(x.units, []).append(x.number)
    out = []
    for line, r in _read(f, cols):
        try:
            radians = float(r["radians"]) if r["radians"] else None
        except ValueError:
            raise ParseError(_DATA + f, line, "an angle in radians", r["radians"]) from None
        out.append(FapuDef(
            name=r["name"],
            base=r["base"] or None,
            formula=r["formula"],
            points=_strs(r["points"]),
            divisor=_opt_int(r["divisor"], f, line, "divisor"),
            radians=radians,
            description=r["description"],
            faps=tuple(users.get(r["name"], ())),
        ))
    return tuple(out)


@functools.cache
def _viseme_table() -> tuple[Viseme, ...]:
    f = "visemes.csv"
    cols = ("viseme", "name", "sampa", "ipa", "examples", "note")
    return tuple(
        Viseme(_int(r["viseme"], f, line, "viseme number"), r["name"], _strs(r["sampa"]),
               _strs(r["ipa"]), _strs(r["examples"]), r["note"])
        for line, r in _read(f, cols)
    )


@functools.cache
def _expression_table() -> tuple[Expression, ...]:
    f = "expressions.csv"
    return tuple(
        Expression(_int(r["expression"], f, line, "expression number"), r["name"],
                   r["description"])
        for line, r in _read(f, ("expression", "name", "description"))
    )


# -- lookups --------------------------------------------------------------------------


def _unknown(kind: str, key: object, names: Iterable[str], numbers: str,
             error: type[WorkbenchError] = WorkbenchError) -> WorkbenchError:
    """The error for an unknown key, suggesting the closest names."""
    msg = f"unknown {kind} {key!r}"
    if isinstance(key, str):
        close = difflib.get_close_matches(key.lower(), list(names), n=3, cutoff=0.6)
        if close:
            msg += "; did you mean " + ", ".join(close) + "?"
    return error(f"{msg} (valid: {numbers} or a name)" if numbers else msg)


def _lookup(table: tuple, key: int | str, kind: str, numbers: str):
    """Find a record by ``number`` (int or digit string) or by name (case-insensitive)."""
    if isinstance(key, str) and key.strip().isdigit():
        key = int(key)
    if isinstance(key, int) and not isinstance(key, bool):
        for rec in table:
            if rec.number == key:
                return rec
    elif isinstance(key, str):
        k = key.strip().lower()
        for rec in table:
            if rec.name.lower() == k:
                return rec
    raise _unknown(kind, key, (r.name.lower() for r in table), numbers)


def fap(key: int | str) -> Fap:
    """Look a FAP up by number (1..68) or Annex name.

    Parameters
    ----------
    key
        ``3``, ``"3"`` or ``"open_jaw"`` (case-insensitive).

    Returns
    -------
    Fap

    Raises
    ------
    WorkbenchError
        Unknown number or name (the message suggests the nearest names).
    """
    return _lookup(_fap_table(), key, "FAP", "1..68")


def faps() -> tuple[Fap, ...]:
    """All 68 FAPs in number order."""
    return _fap_table()


def fap_group(number: int) -> FapGroup:
    """FAP group by number (1..10).

    Raises
    ------
    WorkbenchError
        Unknown group number.
    """
    for g in _group_table():
        if g.number == number and not isinstance(number, bool):
            return g
    raise WorkbenchError(f"unknown FAP group {number!r} (valid: 1..10)")


def fap_groups() -> tuple[FapGroup, ...]:
    """The 10 FAP groups in order."""
    return _group_table()


def feature_point(fp_id: str) -> FeaturePointInfo:
    """The standard's description of a feature point.

    Parameters
    ----------
    fp_id
        ``"group.index"``, e.g. ``"2.1"``.

    Raises
    ------
    FeaturePointError
        Not one of the 84 ids (the message suggests near ids).
    """
    if is_feature_point_id(fp_id):
        return _feature_point_table()[FEATURE_POINT_IDS.index(fp_id)]
    raise _unknown("feature point", fp_id, FEATURE_POINT_IDS, "", FeaturePointError)


def feature_points() -> tuple[FeaturePointInfo, ...]:
    """All 84 feature points in the standard's order."""
    return _feature_point_table()


def fapu_def(name: str) -> FapuDef:
    """Definition of a FAPU by name (``"MNS"``; also the base name ``"MNS0"``; any case).

    Raises
    ------
    WorkbenchError
        Unknown FAPU name.
    """
    if isinstance(name, str):
        k = name.strip().upper()
        for d in _fapu_table():
            if k in (d.name, d.base):
                return d
    raise _unknown("FAPU", name, (d.name.lower() for d in _fapu_table()), "")


def fapu_defs() -> tuple[FapuDef, ...]:
    """The six FAPUs: IRISD, ES, ENS, MNS, MW, AU."""
    return _fapu_table()


def viseme(key: int | str) -> Viseme:
    """Viseme by number (0..14) or name (``"PP"``, case-insensitive).

    Raises
    ------
    WorkbenchError
        Unknown number or name.
    """
    return _lookup(_viseme_table(), key, "viseme", "0..14")


def visemes() -> tuple[Viseme, ...]:
    """The 15 visemes, 0..14."""
    return _viseme_table()


def expression(key: int | str) -> Expression:
    """Expression by number (0..6) or name (``"joy"``, case-insensitive).

    Raises
    ------
    WorkbenchError
        Unknown number or name.
    """
    return _lookup(_expression_table(), key, "expression", "0..6")


def expressions() -> tuple[Expression, ...]:
    """The 7 expressions: 0 neutral, then joy, sadness, anger, fear, disgust, surprise."""
    return _expression_table()
