"""The workbench's own feature-point file, ``NAME.fp.json``.

Format (version 1)
------------------
A UTF-8 JSON document, one object::

    {
      "format": "facewb-feature-points",
      "model": "generic-a",
      "points": [
        {"flags": [], "id": "2.1", "part": "skin", "position": [0.0, -61.5, 12.25],
         "vertex": 123},
        {"flags": ["derived"], "id": "3.5", "part": null, "position": [31.0, 20.5, 9.0],
         "vertex": null},
        ...
      ],
      "source": "optional free text: where the points come from",
      "units": "mm",
      "version": 1
    }

Top-level keys
    ``format`` (required)
        Exactly ``"facewb-feature-points"``.
    ``version`` (required)
        Integer; this reader understands version 1 and refuses any other.
    ``model`` (required)
        Name of the model the points were made for (informational).
    ``units`` (required)
        Units of the positions: ``"mm"``, ``"cm"``, ``"m"`` or ``"unknown"``.
        When both the file and the model state units and they differ, the file
        is refused (free-point positions would be off by a scale factor).
    ``points`` (required)
        List of point objects (below). An id may appear once.
    ``source`` (optional)
        Free text: provenance of the points (a binding's references, a tool).
    ``fapu`` (optional)
        The FAPU base distances the model's source declared (an Xface
        ``.fdp`` header), ``{"ENS0": 25.58, ...}`` in the file's units; keys
        among ``ES0, IRISD0, ENS0, MNS0, MW0``, values finite and positive.
        :func:`workbench.io.load_model` gives them back as
        ``FaceModel.declared_fapu``, so a model written and read again keeps
        the FAPU its feature points alone cannot measure.

Point keys
    ``id`` (required)
        MPEG-4 feature-point id, ``"group.index"`` (one of the 84 standard ids).
    ``part``
        Name of a part of the model, or ``null``. Required for bound points.
    ``vertex``
        0-based vertex index in that part (a JSON integer), or ``null`` for a
        *free* point.
    ``position``
        ``[x, y, z]`` in the file's units. Required for free points (it *is* the
        point). For bound points it is informational: the reader takes the
        position from the vertex and compares; when the two differ by more than
        :data:`SNAP_TOLERANCE` times the model's size (bounding-box diagonal of
        the skin) the point gets the flag ``"snapped"`` and a
        :class:`UserWarning` names the file, line, point and distance.
    ``flags`` (optional, default ``[]``)
        List of strings carried with the point (``"rebound"``, ``"derived"``,
        ``"snapped"``...).
    ``note`` (optional)
        Free text about this point (why a vertex was chosen...). Not kept by the
        reader.

Any other key, at either level, is refused (a misspelt key must not be
silently ignored). Numbers must be finite: ``NaN``/``Infinity`` (which
Python's JSON accepts) are refused.

Writing
-------
:func:`write_points` produces deterministic bytes for a given model: keys
sorted, two-space indentation with one point per line, points in the
standard's order (2.1, 2.2, ..., 2.14, 3.1, ...), floats written with
:func:`repr` (the shortest text that reads back as the same double; ``-0.0`` is
written as ``0.0``), ASCII only, a final newline. The file is written
atomically. Bound points are written with their vertex position, so a
read-back never flags them.

Errors
------
Syntax errors (bad JSON, with line and column), a wrong ``format`` or
``version``, missing or mistyped keys, non-finite numbers:
:class:`~workbench.errors.ParseError` naming file and line. An id that is not
a feature point, a duplicate id, an unknown part, a vertex out of range:
:class:`~workbench.errors.FeaturePointError` naming file, line and point.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from json.decoder import scanstring
from os import PathLike
from pathlib import Path
from types import MappingProxyType

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import FeaturePointError, ParseError, WorkbenchError
from workbench.io.text import read_text
from workbench.model import FaceModel, FeaturePoint, fp_sort_key
from workbench.mpeg4 import is_feature_point_id

__all__ = [
    "FORMAT",
    "VERSION",
    "SNAP_TOLERANCE",
    "PointRecord",
    "PointsFile",
    "parse_points",
    "resolve_points",
    "read_points",
    "dumps_points",
    "write_points",
]

#: Value of the ``format`` key.
FORMAT = "facewb-feature-points"
#: The version this module reads and writes.
VERSION = 1
#: A bound point whose stated position is farther than this fraction of the
#: model size from its vertex is flagged ``"snapped"``.
SNAP_TOLERANCE = 1e-3

UNITS = ("mm", "cm", "m", "unknown")

_TOP_REQUIRED = ("format", "version", "model", "units", "points")
_TOP_KEYS = frozenset((*_TOP_REQUIRED, "source", "fapu"))
#: FAPU base distances a file may declare.
FAPU_NAMES = ("ES0", "IRISD0", "ENS0", "MNS0", "MW0")
_POINT_KEYS = frozenset(("id", "part", "vertex", "position", "flags", "note"))


@dataclass(frozen=True, eq=False)
class PointRecord:
    """One point of a feature-point file, as written (not yet checked against a model).

    Attributes
    ----------
    id
        Feature-point id.
    part, vertex
        Binding, ``None`` for a free point.
    position
        (3,) float64 in the file's units, or ``None``.
    flags
        Flags as listed.
    note
        The point's ``note`` text, or ``None``.
    line
        1-based line of the point's object in the file.
    """

    id: str
    part: str | None
    vertex: int | None
    position: np.ndarray | None
    flags: tuple[str, ...]
    note: str | None
    line: int


@dataclass(frozen=True, eq=False)
class PointsFile:
    """A parsed ``.fp.json`` file: header fields and point records.

    ``fapu`` holds the declared FAPU base distances (file units), empty when
    the file declares none.
    """

    path: str
    model: str
    units: str
    source: str | None
    points: tuple[PointRecord, ...]
    fapu: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))


# -- parsing -----------------------------------------------------------------

_WS = " \t\n\r"


class _DuplicateKey(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _no_duplicates(pairs: list[tuple[str, object]]) -> dict:
    out: dict = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(k)
        out[k] = v
    return out


class _Walker:
    """Parse the top-level object key by key so that each point keeps its line."""

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.decoder = json.JSONDecoder(object_pairs_hook=_no_duplicates)

    def line(self, pos: int) -> int:
        return self.text.count("\n", 0, pos) + 1

    def fail(self, pos: int, expected: str) -> ParseError:
        line = self.line(pos)
        col = pos - (self.text.rfind("\n", 0, pos) + 1) + 1
        found = self.text[pos:pos + 20].split("\n")[0] if pos < len(self.text) else "end of file"
        return ParseError(self.path, line, f"{expected} (column {col})", found)

    def skip(self, pos: int) -> int:
        while pos < len(self.text) and self.text[pos] in _WS:
            pos += 1
        return pos

    def value(self, pos: int):
        try:
            return self.decoder.raw_decode(self.text, pos)
        except json.JSONDecodeError as e:
            raise self.fail(e.pos, f"valid JSON: {e.msg}") from None
        except _DuplicateKey as e:
            raise ParseError(self.path, self.line(pos), "each key once in an object",
                             e.key) from None
        except ValueError:  # int() refuses a number of more than 4300 digits
            raise self.fail(pos, "valid JSON with numbers of at most 4300 digits") from None
        except RecursionError:
            raise self.fail(pos, "valid JSON nested less deeply") from None

    def expect(self, pos: int, char: str, what: str) -> int:
        pos = self.skip(pos)
        if pos >= len(self.text) or self.text[pos] != char:
            raise self.fail(pos, what)
        return pos + 1

    def top(self) -> tuple[dict, list[tuple[object, int]], dict[str, int]]:
        """(top-level dict, [(point value, line)], key -> line)."""
        top: dict = {}
        key_lines: dict[str, int] = {}
        points: list[tuple[object, int]] = []
        pos = self.expect(0, "{", "a JSON object '{' at the start of the file")
        pos = self.skip(pos)
        if pos < len(self.text) and self.text[pos] == "}":
            pos += 1
        else:
            while True:
                pos = self.skip(pos)
                if pos >= len(self.text) or self.text[pos] != '"':
                    raise self.fail(pos, "a quoted key")
                kpos = pos
                try:
                    key, pos = scanstring(self.text, pos + 1)
                except json.JSONDecodeError as e:
                    raise self.fail(e.pos, f"valid JSON: {e.msg}") from None
                if key in top:
                    raise ParseError(self.path, self.line(kpos), f"key {key!r} only once",
                                     key)
                key_lines[key] = self.line(kpos)
                pos = self.expect(pos, ":", "':' after a key")
                pos = self.skip(pos)
                if key == "points" and pos < len(self.text) and self.text[pos] == "[":
                    pos, points = self.array(pos + 1)
                    top[key] = [p for p, _ in points]
                else:
                    top[key], pos = self.value(pos)
                pos = self.skip(pos)
                if pos < len(self.text) and self.text[pos] == ",":
                    pos += 1
                    continue
                pos = self.expect(pos, "}", "',' or '}' in the top-level object")
                break
        pos = self.skip(pos)
        if pos != len(self.text):
            raise self.fail(pos, "end of file after the top-level object")
        return top, points, key_lines

    def array(self, pos: int) -> tuple[int, list[tuple[object, int]]]:
        items: list[tuple[object, int]] = []
        pos = self.skip(pos)
        if pos < len(self.text) and self.text[pos] == "]":
            return pos + 1, items
        while True:
            pos = self.skip(pos)
            start = pos
            value, pos = self.value(pos)
            items.append((value, self.line(start)))
            pos = self.skip(pos)
            if pos < len(self.text) and self.text[pos] == ",":
                pos += 1
                continue
            pos = self.expect(pos, "]", "',' or ']' in the points list")
            return pos, items


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _record(path: str, value, line: int) -> PointRecord:
    if not isinstance(value, dict):
        raise ParseError(path, line, "a point object {...}", json.dumps(value)[:40])
    fp_id = value.get("id")
    if not isinstance(fp_id, str):
        raise ParseError(path, line, "a string 'id' in the point", repr(fp_id))
    what = f"point {fp_id}"
    unknown = sorted(set(value) - _POINT_KEYS)
    if unknown:
        raise ParseError(path, line, f"only keys {sorted(_POINT_KEYS)} in {what}", unknown[0])
    part = value.get("part")
    if part is not None and not isinstance(part, str):
        raise ParseError(path, line, f"a string or null 'part' in {what}", repr(part))
    vertex = value.get("vertex")
    if vertex is not None and (not isinstance(vertex, int) or isinstance(vertex, bool)):
        raise ParseError(path, line, f"an integer or null 'vertex' in {what}", repr(vertex))
    pos = value.get("position")
    position = None
    if pos is not None:
        if not isinstance(pos, list) or len(pos) != 3:
            raise ParseError(path, line, f"'position' of 3 numbers in {what}", repr(pos))
        if not all(_finite(c) for c in pos):
            raise ParseError(path, line, f"3 finite numbers for 'position' of {what}",
                             repr(pos))
        position = np.array(pos, dtype=np.float64)
    flags = value.get("flags", [])
    if not isinstance(flags, list) or not all(isinstance(f, str) and f for f in flags):
        raise ParseError(path, line, f"'flags' as a list of non-empty strings in {what}",
                         repr(flags))
    note = value.get("note")
    if note is not None and not isinstance(note, str):
        raise ParseError(path, line, f"a string 'note' in {what}", repr(note))
    if vertex is None and position is None:
        raise ParseError(path, line, f"a 'position' for free {what} (its vertex is null)")
    if vertex is not None and part is None:
        raise ParseError(path, line, f"a 'part' for {what}, which is bound to vertex {vertex}")
    return PointRecord(fp_id, part, vertex, position, tuple(flags), note, line)


def parse_points(path: str | PathLike[str]) -> PointsFile:
    """Parse a feature-point file without looking at any model.

    Parameters
    ----------
    path
        The ``.fp.json`` file.

    Returns
    -------
    PointsFile
        Header fields and one :class:`PointRecord` per point, in file order.

    Raises
    ------
    ParseError
        Syntax errors, a wrong format/version, missing, unknown or mistyped
        keys, non-finite numbers (file and line named).
    FeaturePointError
        An id that is not an MPEG-4 feature point, or a repeated id.
    """
    path = Path(path)
    text = read_text(path)
    walker = _Walker(text, str(path))
    top, points, key_lines = walker.top()
    for key in _TOP_REQUIRED:
        if key not in top:
            raise ParseError(path, None, f"a top-level key {key!r}")
    unknown = sorted(set(top) - _TOP_KEYS)
    if unknown:
        raise ParseError(path, key_lines[unknown[0]], f"only top-level keys {sorted(_TOP_KEYS)}",
                         unknown[0])
    if top["format"] != FORMAT:
        raise ParseError(path, key_lines["format"], f"format {FORMAT!r}", repr(top["format"]))
    version = top["version"]
    if not isinstance(version, int) or isinstance(version, bool) or version != VERSION:
        raise ParseError(path, key_lines["version"], f"version {VERSION} (the version this "
                         "reader understands)", repr(version))
    for key in ("model", "units"):
        if not isinstance(top[key], str):
            raise ParseError(path, key_lines[key], f"a string {key!r}", repr(top[key]))
    if top["units"] not in UNITS:
        raise ParseError(path, key_lines["units"], f"units in {UNITS}", top["units"])
    source = top.get("source")
    if source is not None and not isinstance(source, str):
        raise ParseError(path, key_lines["source"], "a string 'source'", repr(source))
    fapu = _declared_fapu(path, top.get("fapu"), key_lines.get("fapu"))
    if not isinstance(top["points"], list):
        raise ParseError(path, key_lines["points"], "a list of points", repr(top["points"])[:40])
    records: list[PointRecord] = []
    seen: dict[str, int] = {}
    for value, line in points:
        rec = _record(str(path), value, line)
        if not is_feature_point_id(rec.id):
            raise FeaturePointError(
                f"{path}:{line}: feature point {rec.id!r} is not an MPEG-4 feature point id")
        if rec.id in seen:
            raise FeaturePointError(
                f"{path}:{line}: feature point {rec.id} is defined twice (first at line "
                f"{seen[rec.id]})")
        seen[rec.id] = line
        records.append(rec)
    return PointsFile(str(path), top["model"], top["units"], source, tuple(records),
                      MappingProxyType(fapu))


def _declared_fapu(path: Path, value, line: int | None) -> dict[str, float]:
    """The ``fapu`` object of a file: FAPU name -> finite positive distance."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ParseError(path, line, "an object {\"ES0\": ..., ...} for 'fapu'", repr(value)[:40])
    out: dict[str, float] = {}
    for k, v in value.items():
        if k not in FAPU_NAMES:
            raise ParseError(path, line, f"FAPU names in {list(FAPU_NAMES)} in 'fapu'", k)
        if not _finite(v) or v <= 0:
            raise ParseError(path, line, f"a finite positive distance for FAPU {k}", repr(v))
        out[k] = float(v)
    return out


def resolve_points(
    doc: PointsFile,
    model: FaceModel,
    parts: Mapping[str, str] | None = None,
    tolerance: float = SNAP_TOLERANCE,
) -> dict[str, FeaturePoint]:
    """Bind a parsed file's points to a model.

    Parameters
    ----------
    doc
        From :func:`parse_points`.
    model
        The model whose parts the points name.
    parts
        Optional renaming of the file's part names to the model's (used for
        packaged bindings, whose part names are those of the reader that made
        them).
    tolerance
        Fraction of ``model.size`` beyond which a bound point's stated position
        counts as off its vertex.

    Returns
    -------
    dict
        Feature-point id -> :class:`~workbench.model.FeaturePoint` in the
        standard's order. Bound points carry their vertex's position.

    Raises
    ------
    FeaturePointError
        A part the model lacks, a vertex out of range, units that contradict
        the model's (file, line and point named).
    """
    if doc.units != model.units and "unknown" not in (doc.units, model.units):
        raise FeaturePointError(
            f"{doc.path}: positions are in {doc.units} but model {model.name!r} is in "
            f"{model.units}")
    parts = parts or {}
    tol = tolerance * model.size
    out: dict[str, FeaturePoint] = {}
    for rec in doc.points:
        where = f"{doc.path}:{rec.line}: feature point {rec.id}"
        part = parts.get(rec.part, rec.part) if rec.part is not None else None
        if part is not None and part not in model.parts:
            raise FeaturePointError(
                f"{where} names part {rec.part!r}, which model {model.name!r} does not have "
                f"(parts: {', '.join(model.parts)})")
        flags = rec.flags
        if rec.vertex is None:
            out[rec.id] = FeaturePoint(rec.id, part, None, rec.position, flags)
            continue
        n = model.parts[part].n_vertices
        if not 0 <= rec.vertex < n:
            raise FeaturePointError(
                f"{where} is bound to vertex {rec.vertex} of part {part!r}, which has {n} "
                f"vertices (0..{n - 1})")
        vpos = model.parts[part].vertices[rec.vertex]
        if rec.position is not None:
            d = float(np.linalg.norm(rec.position - vpos))
            if d > tol:
                if "snapped" not in flags:
                    flags = (*flags, "snapped")
                warnings.warn(
                    f"{where}: stated position is {d:.6g} {model.units} from vertex "
                    f"{rec.vertex} of part {part!r} (tolerance {tol:.3g}); using the vertex",
                    UserWarning, stacklevel=3)
        out[rec.id] = FeaturePoint(rec.id, part, rec.vertex, vpos, flags)
    return {k: out[k] for k in sorted(out, key=fp_sort_key)}


def read_points(path: str | PathLike[str], model: FaceModel) -> dict[str, FeaturePoint]:
    """Read a ``.fp.json`` feature-point file against a model.

    Parameters
    ----------
    path
        The file (format in this module's docstring).
    model
        The model whose parts and vertices the points name.

    Returns
    -------
    dict
        Feature-point id -> :class:`~workbench.model.FeaturePoint`, in the
        standard's order; positions in model units.

    Raises
    ------
    ParseError, FeaturePointError
        See the module docstring; messages name file, line and point.
    """
    return resolve_points(parse_points(path), model)


# -- writing -----------------------------------------------------------------


def _num(x: float) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise WorkbenchError(f"cannot write the non-finite number {x!r}")
    return x + 0.0  # turns -0.0 into 0.0 so equal models give equal bytes


def _point_dict(fp: FeaturePoint, note: str | None) -> dict:
    d = {
        "flags": list(dict.fromkeys(fp.flags)),
        "id": fp.id,
        "part": fp.part,
        "position": [_num(c) for c in np.asarray(fp.position, dtype=np.float64)],
        "vertex": None if fp.vertex is None else int(fp.vertex),
    }
    if note is not None:
        d["note"] = str(note)
    return d


def dumps_points(
    model: FaceModel, *, source: str | None = None, notes: Mapping[str, str] | None = None
) -> str:
    """The text :func:`write_points` writes (same arguments, no file)."""
    notes = dict(notes or {})
    stray = sorted(set(notes) - set(model.feature_points), key=fp_sort_key)
    if stray:
        raise FeaturePointError(f"notes for feature points the model lacks: {', '.join(stray)}")
    if model.units not in UNITS:
        raise WorkbenchError(f"model {model.name!r}: units {model.units!r} not in {UNITS}")
    ids = sorted(model.feature_points, key=fp_sort_key)
    rows = [json.dumps(_point_dict(model.feature_points[i], notes.get(i)), sort_keys=True,
                       allow_nan=False) for i in ids]
    head = {"format": FORMAT, "model": str(model.name), "units": model.units,
            "version": VERSION}
    if model.declared_fapu:
        head["fapu"] = {k: _num(v) for k, v in sorted(model.declared_fapu.items())}
    if source is not None:
        head["source"] = str(source)
    lines = ["{"]
    for key in sorted((*head, "points")):
        if key == "points":
            if rows:
                lines.append('  "points": [')
                lines.extend(f"    {r}," for r in rows[:-1])
                lines.append(f"    {rows[-1]}")
                lines.append("  ],")
            else:
                lines.append('  "points": [],')
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(head[key])},")
    lines[-1] = lines[-1].rstrip(",")
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_points(
    model: FaceModel,
    path: str | PathLike[str],
    *,
    source: str | None = None,
    notes: Mapping[str, str] | None = None,
) -> None:
    """Write a model's feature points to a ``.fp.json`` file, atomically.

    Parameters
    ----------
    model
        Its ``feature_points`` are written (positions in model units).
    path
        Destination.
    source
        Optional ``source`` text (provenance of the points).
    notes
        Optional per-point ``note`` texts, id -> text.

    Notes
    -----
    The bytes depend only on the arguments (see the module docstring), so
    regenerating a dataset gives an identical file.
    """
    text = dumps_points(model, source=source, notes=notes)
    with atomic_write(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write(text)
