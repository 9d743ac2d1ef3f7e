"""CANDIDE-3 wireframe models (``.wfm``, J. Ahlberg, Linköping University).

Format
------
Sections start with a comment line naming them; ``#`` lines elsewhere are
comments, blank lines are skipped::

    # VERTEX LIST:
    113                      <- count, then one "x y z" line per vertex
    # FACE LIST:
    184                      <- count, then one "a b c" line (0-based) per triangle
    # ANIMATION UNITS LIST:
    65                       <- count, then per unit: its comment lines (name,
    # AUV0  Upper lip raiser    and for MPEG-4 FAP units "FAP n name" and the
    10                          FAPU), a count k and k lines "vertex dx dy dz"
    7 0.0 0.086957 0.021739
    ...
    # SHAPE UNITS LIST:      <- same layout as the animation units
    # ANIMATION PARAMETERS:  <- count, then "unit value" lines
    # SHAPE PARAMETERS:      <- same
    # TEXTURE:               <- count, then lines (not interpreted)
    # GLOBAL MOTION:         <- three lines: rotation, scale, translation
    # END OF FILE

Only the vertex and face lists are required. Other CANDIDE-3 writers (model
editors, trackers that save a fitted model) differ after the unit lists:
their parameter sections list the ``unit value`` lines without a count line,
and texture coordinates come as ``u v`` lines without a count, under
``# TEXTURE:`` or ``# TEXTURE COORDINATES:``; both are read (a missing count
is taken to end at the next section heading). A section heading this reader
does not know (``# SOME NAME:`` in capitals) is skipped up to the next
heading, with a note naming it and its line. Unit displacements are in model
units per unit of the parameter (CANDIDE coordinates are normalised: the face
is about 2 units tall, so :attr:`~workbench.model.FaceModel.units` is
``"unknown"``). Texture entries are skipped, not interpreted.

:func:`read_wfm` returns the mesh: one skin part ``candide`` whose vertex
``i`` is the ``i``-th vertex line (the numbering the units and CANDIDE's
feature-point tables use). Vertices that no face uses are kept (CANDIDE-3.1.6
has nine, 4, 35-39 and 41-43, which Ahlberg's vertex list marks "not used");
a provenance note lists them. The feature points come from the packaged
binding (:func:`workbench.io.known.known_points`), not from the file.
:func:`read_wfm_units` returns the animation and shape units as data
(:class:`CandideUnits`); applying them is the rig's business.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from workbench.errors import ParseError, WorkbenchError
from workbench.io.text import FLOAT, NONFINITE, read_bytes
from workbench.model import FaceModel, Part, Provenance

__all__ = ["CandideUnit", "CandideUnits", "read_wfm", "read_wfm_units"]

_SECTIONS = {
    "VERTEX LIST:": "vertices",
    "FACE LIST:": "faces",
    "ANIMATION UNITS LIST:": "animation_units",
    "SHAPE UNITS LIST:": "shape_units",
    "ANIMATION PARAMETERS:": "animation_parameters",
    "SHAPE PARAMETERS:": "shape_parameters",
    "TEXTURE:": "texture",
    "GLOBAL MOTION:": "global_motion",
    "END OF FILE": "end",
    # other writers' names of the same sections
    "TEXTURE COORDINATES:": "texture",
    "TEXTURE COORDS:": "texture",
    "TEXCOORDS:": "texture",
}
# a section heading this reader does not know: "# SOME NAME:" in capitals
_HEADING = re.compile(r"[A-Z][A-Z0-9 _()/-]*:")
_FAP = re.compile(r"FAP\s*(\d{1,18})\b")
_FAPUS = frozenset({"MNS", "MW", "ENS", "ES", "IRISD", "AU"})
_PART = "candide"


@dataclass(frozen=True, eq=False)
class CandideUnit:
    """One animation or shape unit: a displacement per listed vertex.

    Attributes
    ----------
    name
        Its first comment line, e.g. ``"AUV0   Upper lip raiser (AU10)"``,
        ``"FAP 3 open_jaw"``, ``"Head height"``.
    vertices
        (k,) int64 vertex indices.
    displacements
        (k, 3) float64: motion of each listed vertex per unit of the
        parameter, model units (for FAP units a direction, to be scaled by
        the FAP value in its FAPU).
    fap
        FAP number for MPEG-4 FAP units, else ``None``.
    fapu
        FAPU named in the unit's comments (``"MNS"``...), else ``None``.
    comments
        All comment lines of the unit.
    line
        1-based line of the unit's count.
    """

    name: str
    vertices: np.ndarray
    displacements: np.ndarray
    fap: int | None = None
    fapu: str | None = None
    comments: tuple[str, ...] = ()
    line: int = 0

    def __post_init__(self) -> None:
        for attr in ("vertices", "displacements"):
            a = np.array(getattr(self, attr), copy=True)
            a.setflags(write=False)
            object.__setattr__(self, attr, a)

    def dense(self, n_vertices: int) -> np.ndarray:
        """(n_vertices, 3) displacement field (zero for unlisted vertices; repeats add)."""
        D = np.zeros((n_vertices, 3))
        np.add.at(D, self.vertices, self.displacements)
        return D


@dataclass(frozen=True, eq=False)
class CandideUnits:
    """The animation and shape units of a CANDIDE file.

    Attributes
    ----------
    animation_units, shape_units
        In file order.
    animation_parameters, shape_parameters
        ``(unit index, value)`` pairs stored in the file (usually none).
    global_motion
        (3, 3): rotation, scale and translation rows as stored, or ``None``.
    n_vertices
        Vertex count of the model the units index.
    texture_coordinates
        (k, 2) ``u v`` rows of a texture section written without a count
        (other writers); empty when the file has none or Ahlberg's counted
        layout (which is not interpreted).
    """

    animation_units: tuple[CandideUnit, ...]
    shape_units: tuple[CandideUnit, ...]
    animation_parameters: tuple[tuple[int, float], ...] = ()
    shape_parameters: tuple[tuple[int, float], ...] = ()
    global_motion: np.ndarray | None = None
    n_vertices: int = 0
    texture_coordinates: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @property
    def animation_unit_names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.animation_units)

    @property
    def shape_unit_names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.shape_units)

    def unit(self, name: str) -> CandideUnit:
        """The animation or shape unit whose name is ``name`` (or starts with ``name + ' '``)."""
        for u in (*self.animation_units, *self.shape_units):
            if u.name == name or u.name.startswith(name + " "):
                return u
        raise WorkbenchError(f"no CANDIDE unit named {name!r}")

    def fap_unit(self, fap: int) -> CandideUnit | None:
        """The animation unit implementing MPEG-4 FAP ``fap``, or ``None``."""
        return next((u for u in self.animation_units if u.fap == fap), None)


@dataclass
class _Wfm:
    V: np.ndarray
    F: np.ndarray
    units: CandideUnits
    header: str
    notes: list[str]


class _Lines:
    def __init__(self, path: Path) -> None:
        data = read_bytes(path)
        # the header's author line is not valid UTF-8 in some copies; only ASCII matters
        self.lines = data.decode("utf-8", errors="replace").splitlines()
        self.path = path
        self.i = 0

    def error(self, expected: str, found: str | None = None, line: int | None = None):
        ln = self.i if line is None else line
        return ParseError(self.path, ln if ln else None, expected, found)

    def next_data(self, what: str, comments: list[str] | None = None) -> tuple[list[str], int]:
        """Tokens of the next non-blank, non-comment line (comments collected)."""
        while self.i < len(self.lines):
            s = self.lines[self.i].strip()
            self.i += 1
            if not s:
                continue
            if s.startswith("#"):
                body = s[1:].strip()
                if body.upper() in _SECTIONS:
                    raise self.error(what, s)
                if comments is not None:
                    comments.append(body)
                continue
            return s.split(), self.i
        raise ParseError(self.path, len(self.lines) or None, what, "end of file")

    def peek_data(self) -> list[str] | None:
        """Tokens of the next data line, not consumed; ``None`` at a section heading or the end."""
        for raw in self.lines[self.i:]:
            s = raw.strip()
            if s.startswith("#") and _is_heading(s[1:].strip()):
                return None
            if s and not s.startswith("#"):
                return s.split()
        return None

    def rows_to_section(self) -> list[tuple[list[str], int]]:
        """(tokens, line) of every data line up to the next section heading (not consumed)."""
        rows = []
        while self.i < len(self.lines):
            s = self.lines[self.i].strip()
            if s.startswith("#") and _is_heading(s[1:].strip()):
                break
            self.i += 1
            if s and not s.startswith("#"):
                rows.append((s.split(), self.i))
        return rows


def _is_heading(body: str) -> bool:
    return body.upper() in _SECTIONS or _HEADING.fullmatch(body) is not None


def _is_count(toks: list[str] | None) -> bool:
    return toks is not None and len(toks) == 1 and re.fullmatch(r"\d{1,18}", toks[0]) is not None


def _count(lx: _Lines, what: str) -> int:
    toks, _ = lx.next_data(f"the number of {what}")
    if len(toks) != 1 or not re.fullmatch(r"\d{1,18}", toks[0]):
        raise lx.error(f"the number of {what}", " ".join(toks))
    return int(toks[0])


def _floats(lx: _Lines, toks: list[str], what: str, line: int | None = None) -> list[float]:
    out = []
    for t in toks:
        if not FLOAT.fullmatch(t):  # float() alone would take "1_0" and "nan"
            what_number = "a finite number" if NONFINITE.fullmatch(t) else "a number"
            raise lx.error(f"{what_number} in {what}", t, line)
        x = float(t)
        if not math.isfinite(x):
            raise lx.error(f"a finite number in {what}", t, line)
        out.append(x)
    return out


def _int(lx: _Lines, tok: str, what: str, n: int) -> int:
    if not re.fullmatch(r"\d{1,18}", tok):
        raise lx.error(f"a vertex index in {what}", tok)
    v = int(tok)
    if v >= n:
        raise lx.error(f"a vertex index in 0..{n - 1} in {what}", tok)
    return v


def _units(lx: _Lines, n_vertices: int, kind: str) -> tuple[CandideUnit, ...]:
    total = _count(lx, kind)
    units = []
    for k in range(total):
        comments: list[str] = []
        toks, line = lx.next_data(f"unit {k + 1} of {total} in the {kind}", comments)
        if len(toks) != 1 or not re.fullmatch(r"\d{1,18}", toks[0]):
            raise lx.error(f"the vertex count of {kind[:-1]} {k + 1}", " ".join(toks))
        name = comments[0] if comments else f"{kind[:-1]} {k}"
        count = int(toks[0])
        verts, disp = [], []
        for _ in range(count):
            row, _ln = lx.next_data(f"a 'vertex dx dy dz' line of {name!r}")
            if len(row) != 4:
                raise lx.error(f"'vertex dx dy dz' in {name!r}", " ".join(row))
            verts.append(_int(lx, row[0], repr(name), n_vertices))
            disp.append(_floats(lx, row[1:], repr(name)))
        m = _FAP.match(name)
        fapu = next((c for c in comments[1:] if c in _FAPUS), None)
        units.append(CandideUnit(name, np.array(verts, dtype=np.int64),
                                 np.array(disp, dtype=np.float64).reshape(-1, 3),
                                 int(m.group(1)) if m else None, fapu, tuple(comments), line))
    return tuple(units)


def _parameters(lx: _Lines, kind: str) -> tuple[tuple[int, float], ...]:
    if _is_count(lx.peek_data()):  # Ahlberg: a count, then that many lines
        total = _count(lx, kind)
        rows = [lx.next_data(f"a 'unit value' line of the {kind}") for _ in range(total)]
    else:  # other writers: the lines up to the next section
        rows = lx.rows_to_section()
    out = []
    for row, ln in rows:
        if len(row) != 2 or not re.fullmatch(r"\d{1,18}", row[0]):
            raise lx.error(f"'unit value' in the {kind}", " ".join(row), ln)
        out.append((int(row[0]), _floats(lx, row[1:], kind, ln)[0]))
    return tuple(out)


def _texture(lx: _Lines) -> tuple[np.ndarray, str]:
    """Texture coordinates of an uncounted section, and a note on what was read."""
    if _is_count(lx.peek_data()):  # Ahlberg's counted layout: not interpreted
        n = _count(lx, "texture entries")
        lx.rows_to_section()
        return np.zeros((0, 2)), f"texture section of {n} entries skipped (not interpreted)"
    rows = []
    for row, ln in lx.rows_to_section():
        if len(row) != 2:
            raise lx.error("'u v' texture coordinates", " ".join(row), ln)
        rows.append(_floats(lx, row, "the texture coordinates", ln))
    uv = np.array(rows, dtype=np.float64).reshape(-1, 2)
    return uv, f"{len(uv)} texture coordinates read (not used for rendering)"


def _header(lines: list[str]) -> str:
    """The first comment before the first section heading (not a heading itself), or ""."""
    for raw in lines:
        s = raw.strip()
        if not s.startswith("#"):
            continue
        body = s[1:].strip()
        if _is_heading(body):
            return ""
        if body:
            return body
    return ""


def _parse(path: Path) -> _Wfm:
    lx = _Lines(path)
    header = _header(lx.lines)
    notes: list[str] = [f"CANDIDE header: {header}"] if header else []
    uv = np.zeros((0, 2))
    seen: dict[str, int] = {}
    V = F = None
    au: tuple[CandideUnit, ...] = ()
    su: tuple[CandideUnit, ...] = ()
    ap: tuple[tuple[int, float], ...] = ()
    sp: tuple[tuple[int, float], ...] = ()
    gm = None
    skipping = False
    while lx.i < len(lx.lines):
        s = lx.lines[lx.i].strip()
        lx.i += 1
        if not s:
            continue
        section = _SECTIONS.get(s[1:].strip().upper()) if s.startswith("#") else None
        if section is None:
            if s.startswith("#") and _HEADING.fullmatch(s[1:].strip()):
                notes.append(f"line {lx.i}: section {s[1:].strip()!r} is not a CANDIDE "
                             "section this reader knows: skipped")
                skipping = True
                continue
            if skipping or s.startswith("#"):
                continue
            raise lx.error("a section line such as '# VERTEX LIST:'", s)
        skipping = False
        if section in seen:
            raise lx.error(f"'{s}' once (first at line {seen[section]})", s)
        seen[section] = lx.i
        if section == "end":
            break
        if section in ("animation_units", "shape_units") and V is None:
            raise lx.error("the vertex list before the units", s)
        if section == "vertices":
            n = _count(lx, "vertices")
            rows = []
            for k in range(n):
                toks, _ = lx.next_data(f"vertex {k} of {n}")
                if len(toks) != 3:
                    raise lx.error("'x y z' in the vertex list", " ".join(toks))
                rows.append(_floats(lx, toks, "the vertex list"))
            V = np.array(rows, dtype=np.float64).reshape(-1, 3)
        elif section == "faces":
            if V is None:
                raise lx.error("the vertex list before the face list", s)
            m = _count(lx, "faces")
            rows = []
            for k in range(m):
                toks, _ = lx.next_data(f"face {k} of {m}")
                if len(toks) != 3:
                    raise lx.error("'a b c' (a triangle) in the face list", " ".join(toks))
                rows.append([_int(lx, t, "the face list", len(V)) for t in toks])
            F = np.array(rows, dtype=np.int64).reshape(-1, 3)
        elif section == "animation_units":
            au = _units(lx, len(V), "animation units")
        elif section == "shape_units":
            su = _units(lx, len(V), "shape units")
        elif section == "animation_parameters":
            ap = _parameters(lx, "animation parameters")
        elif section == "shape_parameters":
            sp = _parameters(lx, "shape parameters")
        elif section == "texture":
            uv, note = _texture(lx)
            notes.append(note)
        elif section == "global_motion":
            rows = []
            for what in ("rotation", "scale", "translation"):
                toks, _ = lx.next_data(f"the global {what}")
                if len(toks) != 3:
                    raise lx.error(f"3 numbers for the global {what}", " ".join(toks))
                rows.append(_floats(lx, toks, f"the global {what}"))
            gm = np.array(rows)
    if V is None or len(V) == 0:
        raise ParseError(path, None, "a '# VERTEX LIST:' section with vertices")
    if F is None:
        raise ParseError(path, None, "a '# FACE LIST:' section")
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    if not used.all():
        notes.append("vertices used by no face kept (raw numbering): "
                     + ", ".join(map(str, np.flatnonzero(~used))))
    notes.append(f"{len(au)} animation units and {len(su)} shape units in the file "
                 "(read_wfm_units)")
    units = CandideUnits(au, su, ap, sp, gm, len(V), uv)
    return _Wfm(V, F, units, header, notes)


def read_wfm(path: str | PathLike[str]) -> FaceModel:
    """Read a CANDIDE ``.wfm`` wireframe as a face model.

    Parameters
    ----------
    path
        The ``.wfm`` file.

    Returns
    -------
    FaceModel
        One skin part ``candide`` in the file's vertex numbering, units
        ``"unknown"`` (CANDIDE's normalised coordinates), no feature points
        (see :func:`workbench.io.known.known_points`).

    Raises
    ------
    ParseError
        Malformed lines, counts that the data do not fill, indices out of
        range, non-finite numbers (file and line named).
    """
    path = Path(path)
    w = _parse(path)
    return FaceModel([Part(_PART, w.V, w.F, role="skin")], {}, name=path.stem,
                     provenance=Provenance(str(path), "candide-wfm", tuple(w.notes)))


def read_wfm_units(path: str | PathLike[str]) -> CandideUnits:
    """Read the animation and shape units of a CANDIDE ``.wfm`` file.

    Parameters
    ----------
    path
        The ``.wfm`` file.

    Returns
    -------
    CandideUnits
        Units in file order with vertex indices into :func:`read_wfm`'s part
        and displacements in model units per unit parameter.

    Raises
    ------
    ParseError
        As :func:`read_wfm`.
    """
    return _parse(Path(path)).units
