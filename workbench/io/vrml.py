"""VRML97 (``#VRML V2.0 utf8``) reader and writer for face models.

Reading
-------
:func:`read_vrml` has its own tokenizer and recursive-descent parser (no
``eval``, no VTK): VTK's importer renumbers vertices, while Xface ``.fdp``
files index each IndexedFaceSet's *raw* ``Coordinate`` points, so every
:class:`~workbench.model.Part` keeps its ``Coordinate.point`` list in file
order (with the enclosing transforms applied).

Understood nodes: ``Transform`` (translation, rotation, scale,
scaleOrientation, center), ``Group``, ``Anchor``, ``Collision``,
``Billboard`` (their ``children``), ``Switch`` (the chosen child), ``LOD``
(the first, most detailed level), ``Shape``, ``Appearance``, ``Material``
(``diffuseColor`` becomes ``Part.color``; absent means "not stated", ``None``),
``IndexedFaceSet``, ``Coordinate``, ``Color``, ``TextureCoordinate``,
``Normal``, ``ImageTexture`` and ``WorldInfo``. Every other node is skipped by balanced braces
and named in a provenance note, as are ``PROTO``/``EXTERNPROTO``
declarations and ``ROUTE`` statements. Billboards are read in their
authored pose (they rotate only at view time).

One part per IndexedFaceSet instance, named by the IndexedFaceSet's DEF name,
else the Shape's, else the nearest enclosing grouping node's, else
``shape_<n>`` (``n`` = the part's 0-based position); clashes get ``_2``,
``_3``... suffixes.

Polygons: ``coordIndex`` polygons of any size (``-1`` separated, the last
one may omit it) are triangulated. Repeated consecutive indices are merged
first; a polygon left with fewer than 3 distinct vertices is dropped (counted
in a note). Convex polygons (checked in the plane of their Newell normal,
whatever the ``convex`` field says) are split as a fan from their first
vertex; non-convex ones by ear clipping in that plane, which follows the
outline exactly for simple polygons (a self-intersecting polygon, which has
no valid triangulation, falls back to a fan and is counted in a note).
``ccw FALSE`` flips the winding, and so does a mirroring transform (negative
determinant), so that faces of every part wind counter-clockwise seen from
outside in model coordinates.

Colours: ``Color`` with ``colorPerVertex TRUE`` becomes ``Part.vertex_colors``
when it gives one consistent colour per coordinate; per-face colours are
parsed and checked for syntax but not kept (a note says so).

Textures: a ``TextureCoordinate`` with its ``texCoordIndex`` (or, when that is
empty, the ``coordIndex``) becomes ``Part.texcoords``, one (u, v) per triangle
corner, so seams survive triangulation; the first ``url`` of the Appearance's
``ImageTexture`` becomes ``Part.texture``, resolved against the file's folder.
A named image that does not exist is a :class:`UserWarning` naming the file,
the part and the image, and the part is read untextured.

Roles (``Part.role``) come from the words of the part's name (split at
non-letters and camelCase humps, lower-cased), or, when those give no role,
from the enclosing DEF names, nearest first:

- ``glasses``/``spectacles`` -> ``glasses``;
- ``eye``/``eyes``/``eyeball``/``pupil``/``iris``/``cornea`` (also glued to a
  side: ``lefteye``, ``eyel``...) -> ``eyeball_l`` with a word ``left``/``l``,
  ``eyeball_r`` with ``right``/``r``, else by the sign of the centroid's x
  (+x is the face's left). ``eyebrow``, ``eyelid``, ``eyelash`` are not eyes;
- ``teeth``/``tooth`` -> ``teeth_upper`` with ``upper``/``up``/``top``,
  ``teeth_lower`` with ``lower``/``low``/``bottom``/``bot``/``down``; teeth
  without such a word are split by centroid height when there are several
  (above the mean of the teeth centroids = upper), and a single one is
  ``teeth_upper`` (fixed to the skull, so jaw FAPs do not drag it);
- ``tongue`` -> ``tongue``; ``hair...``/``beard``/``moustache`` -> ``hair``;
- the skin is the largest part (most vertices) with a word ``head``,
  ``face`` or ``skin``, else the largest part that got no other role.

Units are ``"unknown"`` unless the file carries the workbench's metadata.

Writing and the metadata block
------------------------------
:func:`write_vrml` writes one ``DEF <name> Transform { children [ Shape {
appearance Appearance { material Material {...} } geometry DEF <name>
IndexedFaceSet {...} } ] }`` per part, floats formatted with :func:`repr`
(shortest string that reads back to the same double, so a round trip is
bit-identical) and a leading ``WorldInfo`` node::

    WorldInfo {
      title "song"
      info [
        "facewb-meta 1"
        "model name=song units=mm"
        "part def=song_head-FACES name=song_head-FACES role=skin pivot=0.0,1.5,2.25"
        "part def=eye_l name=eye.l role=eyeball_l pivot=33.8,20.0,9.5"
      ]
    }

Each entry is space-separated ``key=value`` words whose values are
percent-encoded (:func:`urllib.parse.quote` with nothing safe but letters,
digits and ``_.-~``), so the strings hold no quote, backslash, space or
``#``: VTK's VRML importer and other tools read the file as plain VRML97.
Pivots are ``repr`` floats (model units). The reader applies the block: part
names (a name that is not a valid VRML identifier is written under a
sanitised DEF name), roles, pivots, units and the model name come back
exactly. The model entry also carries the FAPU the model's source declared
(``fapu.ENS0=25.58 ...``, model units, back as ``FaceModel.declared_fapu``), a
part entry ``follows=skin|rigid`` when the part says how it moves, and a
``provenance source=... format=...`` entry with one ``note text=...`` entry
per note gives the model's provenance back as it was written (not "read
from this file"), so write/read/write is byte-identical. Texture coordinates
are written one per triangle corner (``texCoordIndex`` counting corners) and
the image as the ``ImageTexture`` url. Output is byte-deterministic.
Degenerate triangles (a repeated vertex) are written but dropped when read
back, as in any file.
Feature points are not written here (:func:`workbench.io.save_model` writes
them to ``NAME.fp.json`` beside the mesh).
"""

from __future__ import annotations

import bisect
import math
import re
import warnings
from collections import Counter
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from urllib.parse import quote, unquote

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import ParseError
from workbench.geometry.transforms import rotation_matrix
from workbench.io.polygons import PolyStats, triangulate
from workbench.io.roles import assign_roles
from workbench.io.text import FLOAT, META_TAG, NONFINITE, read_text
from workbench.model import FOLLOWS, PART_ROLES, FaceModel, Part, Provenance

__all__ = ["read_vrml", "write_vrml"]

#: First string of the WorldInfo ``info`` list that carries workbench metadata.
_META_FORMAT = 1
#: FAPU base distances the metadata may declare (``fapu.ENS0=...`` in the model entry).
_FAPU_NAMES = ("ES0", "IRISD0", "ENS0", "MNS0", "MW0")
_HEADER = "#VRML V2.0 utf8"

# -- lexical level -----------------------------------------------------------

# VRML97 whitespace is ASCII space, tab, CR, LF and the comma (not Unicode spaces)
_SKIP = re.compile(r"(?:[ \t\r\n,]+|#[^\n]*)*")
# a string (possibly unterminated), a bracket or brace, or a run of other characters
_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"?|[\[\]{}]|[^ \t\r\n,\[\]{}#"]+', re.S)
# bounded digits: int() refuses texts over 4300 digits with a ValueError
_INT = re.compile(r"[+-]?(?:0[xX][0-9a-fA-F]{1,16}|\d{1,19})")
_IDENT = re.compile(r"[^\x00-\x20\"'#,.\[\]\\{}+\-0-9\x7f][^\x00-\x20\"'#,.\[\]\\{}\x7f]*")
_BLOCK_STOP = re.compile(r'[\]\[#"{}]')
_BRACE_STOP = re.compile(r'[{}"#]')
_BRACKET_STOP = re.compile(r'[\[\]"#]')
_WORD_IN_BLOCK = re.compile(r"#[^\n]*|[^ \t\r\n,#]+")
_DEF_IN_TEXT = re.compile(r"\bDEF[ \t\r\n,]+([^ \t\r\n,\[\]{}#\"]+)")
_RESERVED = frozenset(
    "DEF USE ROUTE TO PROTO EXTERNPROTO IS NULL TRUE FALSE eventIn eventOut field "
    "exposedField".split()
)


class _Lexer:
    """Tokens of a VRML97 text with their positions; line numbers on demand."""

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.pos = 0
        self._nl = [m.start() for m in re.finditer("\n", text)]

    # -- positions ---------------------------------------------------------
    def line_of(self, pos: int) -> int:
        return bisect.bisect_right(self._nl, pos - 1) + 1 if pos > 0 else 1

    def eof_line(self) -> int:
        return self.line_of(max(0, len(self.text.rstrip()) - 1))

    def error(self, pos: int | None, expected: str, found: str | None) -> ParseError:
        line = self.eof_line() if pos is None or pos >= len(self.text) else self.line_of(pos)
        return ParseError(self.path, line, expected, found)

    # -- tokens ------------------------------------------------------------
    def _skip(self) -> None:
        self.pos = _SKIP.match(self.text, self.pos).end()

    def peek(self) -> tuple[str, int] | None:
        """Next token and its position without consuming it; ``None`` at end of file."""
        self._skip()
        m = _TOKEN.match(self.text, self.pos)
        if m is None:
            return None
        return m.group(), m.start()

    def next(self, expected: str) -> tuple[str, int]:
        tok = self.peek()
        if tok is None:
            raise self.error(None, expected, "end of file")
        value, pos = tok
        if value.startswith('"') and (len(value) < 2 or not value.endswith('"')
                                      or _ends_escaped(value)):
            raise self.error(pos, "a closing '\"' for the string", value.split("\n", 1)[0])
        self.pos = pos + len(value)
        return value, pos

    def expect(self, punct: str, expected: str) -> int:
        value, pos = self.next(expected)
        if value != punct:
            raise self.error(pos, expected, value)
        return pos

    # -- skipping ----------------------------------------------------------
    def _skip_string(self, pos: int) -> int:
        m = _TOKEN.match(self.text, pos)
        s = m.group()
        if len(s) < 2 or not s.endswith('"') or _ends_escaped(s):
            raise self.error(pos, "a closing '\"' for the string", s.split("\n", 1)[0])
        return m.end()

    def skip_balanced(self, open_pos: int, opener: str, what: str) -> int:
        """Skip from just after ``opener`` (at ``open_pos``) to its matching closer.

        Strings and comments are honoured. Returns the position after the closer.
        """
        closer = "}" if opener == "{" else "]"
        stop = _BRACE_STOP if opener == "{" else _BRACKET_STOP
        depth = 1
        i = open_pos + 1
        text = self.text
        while True:
            m = stop.search(text, i)
            if m is None:
                raise self.error(
                    None, f"'{closer}' closing {what} opened at line {self.line_of(open_pos)}",
                    "end of file")
            c = m.group()
            if c == '"':
                i = self._skip_string(m.start())
                continue
            if c == "#":
                j = text.find("\n", m.start())
                i = len(text) if j < 0 else j
                continue
            i = m.end()
            if c == opener:
                depth += 1
            else:
                depth -= 1
                if depth == 0:
                    self.pos = i
                    return i

    # -- number blocks -----------------------------------------------------
    def number_block(self, kind: str, what: str, width: int = 1) -> _NumBlock:
        """Read an MF number field: ``[ n n ... ]`` or one bare value of ``width`` numbers.

        ``kind`` is ``"float"`` or ``"int"``. Bulk-parsed; the slow, exact
        path runs only to report an error with its line.
        """
        self._skip()
        text = self.text
        if self.pos < len(text) and text[self.pos] == "[":
            open_pos = self.pos
            i = open_pos + 1
            has_comment = False
            while True:
                m = _BLOCK_STOP.search(text, i)
                if m is None:
                    raise self.error(
                        None, f"']' closing the {what} list opened at line "
                        f"{self.line_of(open_pos)}", "end of file")
                c = m.group()
                if c == "]":
                    break
                if c == "#":
                    has_comment = True
                    j = text.find("\n", m.start())
                    i = len(text) if j < 0 else j
                    continue
                raise self.error(
                    m.start(), f"a number or ']' closing the {what} list opened at line "
                    f"{self.line_of(open_pos)}", c)
            start, end = open_pos + 1, m.start()
            self.pos = m.end()
        else:
            start = end = -1
            for _ in range(width):
                tok = self.peek()
                if tok is None:
                    raise self.error(None, f"a value for {what}", "end of file")
                start = tok[1] if start < 0 else start
                end = self.pos = tok[1] + len(tok[0])
            has_comment = "#" in text[start:end]
        seg = text[start:end]
        if has_comment:
            seg = re.sub(r"#[^\n]*", " ", seg)
        tokens = seg.replace(",", " ").split()
        values = None
        if seg.isascii() and "_" not in seg:
            try:
                if kind == "float":
                    values = np.array(list(map(float, tokens)), dtype=np.float64)
                    if not np.isfinite(values).all():
                        values = None
                else:
                    values = np.array(list(map(int, tokens)), dtype=np.int64)
            except (ValueError, OverflowError):
                values = None
        block = _NumBlock(self, start, end, what)
        if values is None:
            values = block.parse_exactly(kind)
        block.values = values
        return block


def _ends_escaped(s: str) -> bool:
    """Whether the final quote of ``s`` is escaped by an odd run of backslashes."""
    n = 0
    i = len(s) - 2
    while i > 0 and s[i] == "\\":
        n += 1
        i -= 1
    return n % 2 == 1


def _int(w: str) -> int:
    """Value of a VRML integer token (decimal or 0x hexadecimal, optional sign)."""
    digits = w.lstrip("+-")
    v = int(digits, 16) if digits[:2].lower() == "0x" else int(digits)
    return -v if w.startswith("-") else v


def _unescape(s: str) -> str:
    return re.sub(r"\\(.)", r"\1", s[1:-1], flags=re.S)


@dataclass
class _NumBlock:
    """A parsed MF number field and where its text lies (for error lines)."""

    lexer: _Lexer
    start: int
    end: int
    what: str
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def _words(self):
        for m in _WORD_IN_BLOCK.finditer(self.lexer.text, self.start, self.end):
            if not m.group().startswith("#"):
                yield m

    def parse_exactly(self, kind: str) -> np.ndarray:
        out: list = []
        for m in self._words():
            w = m.group()
            if kind == "float":
                if not FLOAT.fullmatch(w):
                    finite = NONFINITE.fullmatch(w) is not None
                    raise self.lexer.error(
                        m.start(), f"a {'finite ' if finite else ''}number in {self.what}", w)
                v = float(w)
                if not math.isfinite(v):
                    raise self.lexer.error(m.start(), f"a finite number in {self.what}", w)
            else:
                if not _INT.fullmatch(w):
                    raise self.lexer.error(m.start(), f"an integer in {self.what}", w)
                v = _int(w)
                if not -(2**31) <= v < 2**31:
                    raise self.lexer.error(m.start(), f"a 32-bit integer in {self.what}", w)
            out.append(v)
        return np.array(out, dtype=np.float64 if kind == "float" else np.int64)

    def line_of_item(self, k: int) -> int:
        """Line of the ``k``-th number (0-based) of the block."""
        for i, m in enumerate(self._words()):
            if i == k:
                return self.lexer.line_of(m.start())
        return self.lexer.line_of(self.end)

    @property
    def line(self) -> int:
        return self.lexer.line_of(self.start)

    def vectors(self, width: int) -> np.ndarray:
        n = len(self.values)
        if n % width:
            raise self.lexer.error(
                self.end, f"a multiple of {width} numbers in {self.what}", f"{n} numbers")
        return self.values.reshape(-1, width)


# -- syntax level ------------------------------------------------------------

# field kinds
_SFNODE, _MFNODE, _SFBOOL, _SFSTRING, _MFSTRING, _SFINT = (
    "SFNode", "MFNode", "SFBool", "SFString", "MFString", "SFInt32")
_BBOX = {"bboxCenter": ("sf", 3), "bboxSize": ("sf", 3)}
_GROUPING = {"children": _MFNODE, **_BBOX}
_SCHEMA: dict[str, dict[str, object]] = {
    "Transform": {
        **_GROUPING, "translation": ("sf", 3), "rotation": ("sf", 4), "scale": ("sf", 3),
        "scaleOrientation": ("sf", 4), "center": ("sf", 3),
    },
    "Group": dict(_GROUPING),
    "Anchor": {**_GROUPING, "description": _SFSTRING, "parameter": _MFSTRING,
               "url": _MFSTRING},
    "Collision": {**_GROUPING, "collide": _SFBOOL, "proxy": _SFNODE},
    "Billboard": {**_GROUPING, "axisOfRotation": ("sf", 3)},
    "Switch": {"choice": _MFNODE, "whichChoice": _SFINT},
    "LOD": {"level": _MFNODE, "center": ("sf", 3), "range": ("mf", 1)},
    "Shape": {"appearance": _SFNODE, "geometry": _SFNODE},
    "Appearance": {"material": _SFNODE, "texture": _SFNODE, "textureTransform": _SFNODE},
    "Material": {
        "ambientIntensity": ("sf", 1), "diffuseColor": ("sf", 3), "emissiveColor": ("sf", 3),
        "shininess": ("sf", 1), "specularColor": ("sf", 3), "transparency": ("sf", 1),
    },
    "IndexedFaceSet": {
        "color": _SFNODE, "coord": _SFNODE, "normal": _SFNODE, "texCoord": _SFNODE,
        "ccw": _SFBOOL, "colorIndex": ("mfi", 1), "colorPerVertex": _SFBOOL,
        "convex": _SFBOOL, "coordIndex": ("mfi", 1), "creaseAngle": ("sf", 1),
        "normalIndex": ("mfi", 1), "normalPerVertex": _SFBOOL, "solid": _SFBOOL,
        "texCoordIndex": ("mfi", 1),
    },
    "Coordinate": {"point": ("mf", 3)},
    "Color": {"color": ("mf", 3)},
    "TextureCoordinate": {"point": ("mf", 2)},
    "Normal": {"vector": ("mf", 3)},
    "ImageTexture": {"url": _MFSTRING, "repeatS": _SFBOOL, "repeatT": _SFBOOL},
    "WorldInfo": {"info": _MFSTRING, "title": _SFSTRING},
}
_CHILD_FIELDS = {"Switch": "choice", "LOD": "level"}


@dataclass(eq=False)
class _Node:
    type: str
    name: str | None
    pos: int
    fields: dict = field(default_factory=dict)
    field_pos: dict = field(default_factory=dict)


class _Parser:
    def __init__(self, lexer: _Lexer) -> None:
        self.lx = lexer
        self.defs: dict[str, _Node | None] = {}
        self.skipped_defs: set[str] = set()
        self.skipped: Counter[str] = Counter()
        self.notes: list[str] = []
        self.roots: list[_Node] = []

    def parse_scene(self) -> list[_Node]:
        lx = self.lx
        while True:
            tok = lx.peek()
            if tok is None:
                return self.roots
            word, pos = tok
            if word == "ROUTE":
                for expected in ("ROUTE", "a source node.event", "TO", "a target node.event"):
                    w, p = lx.next(expected)
                    if expected == "TO" and w != "TO":
                        raise lx.error(p, "TO in ROUTE", w)
                self.skipped["ROUTE"] += 1
                continue
            if word in ("PROTO", "EXTERNPROTO"):
                self._skip_proto(word)
                continue
            node = self.node_statement("a node, PROTO, ROUTE or end of file")
            if node is not None:
                self.roots.append(node)

    def _skip_proto(self, word: str) -> None:
        lx = self.lx
        lx.next(word)
        name, p = lx.next(f"a {word} name")
        if not _IDENT.fullmatch(name):
            raise lx.error(p, f"a {word} name", name)
        open_pos = lx.expect("[", f"'[' opening the {word} {name} interface")
        lx.skip_balanced(open_pos, "[", f"the {word} {name} interface")
        if word == "PROTO":
            open_pos = lx.expect("{", f"'{{' opening the PROTO {name} body")
            lx.skip_balanced(open_pos, "{", f"the PROTO {name} body")
        else:
            self._skip_value(f"the EXTERNPROTO {name} url")
        self.skipped[f"{word} {name}"] += 1

    def node_statement(self, expected: str) -> _Node | None:
        """``DEF name Node {...}`` | ``USE name`` | ``Node {...}``; ``None`` if skipped."""
        lx = self.lx
        word, pos = lx.next(expected)
        if word == "USE":
            name, p = lx.next("a DEF name after USE")
            if name in self.defs:
                return self.defs[name]
            if name in self.skipped_defs:
                return None
            raise lx.error(p, "a name DEFined earlier in the file after USE", name)
        name = None
        if word == "DEF":
            name, p = lx.next("a name after DEF")
            if not _IDENT.fullmatch(name) or name in _RESERVED:
                raise lx.error(p, "a valid VRML name after DEF", name)
            word, pos = lx.next(f"a node type after DEF {name}")
        if not _IDENT.fullmatch(word) or word in _RESERVED:
            raise lx.error(pos, expected, word)
        open_pos = lx.expect("{", f"'{{' after the node type {word}")
        schema = _SCHEMA.get(word)
        if schema is None:
            end = lx.skip_balanced(open_pos, "{", f"the {word} node")
            self.skipped[word] += 1
            self.skipped_defs.update(_DEF_IN_TEXT.findall(lx.text, open_pos, end))
            if name is not None:
                self.skipped_defs.add(name)
                self.defs.pop(name, None)
            return None
        node = _Node(word, name, pos)
        while True:
            fname, fpos = lx.next(f"a field of {word} or '}}' closing the {word} node opened "
                                  f"at line {lx.line_of(pos)}")
            if fname == "}":
                break
            kind = schema.get(fname)
            if kind is None:
                if not _IDENT.fullmatch(fname) or fname in _RESERVED:
                    raise lx.error(fpos, f"a field name of {word} or '}}'", fname)
                self._skip_value(f"field {fname} of {word}")
                self.skipped[f"{word}.{fname}"] += 1
                continue
            node.fields[fname] = self._field_value(kind, f"{word} {fname}")
            node.field_pos[fname] = fpos
        if name is not None:
            # registered only now, so a node cannot USE itself
            self.defs[name] = node
            self.skipped_defs.discard(name)
        return node

    def _field_value(self, kind, what: str):
        lx = self.lx
        if kind == _SFNODE:
            tok = lx.peek()
            if tok is not None and tok[0] == "NULL":
                lx.next("NULL")
                return None
            return self.node_statement(f"a node or NULL for {what}")
        if kind == _MFNODE:
            tok = lx.peek()
            if tok is not None and tok[0] == "[":
                open_pos = lx.expect("[", "'['")
                nodes = []
                while True:
                    tok = lx.peek()
                    if tok is None:
                        raise lx.error(None, f"']' closing the {what} list opened at line "
                                       f"{lx.line_of(open_pos)}", "end of file")
                    if tok[0] == "]":
                        lx.next("']'")
                        return nodes
                    n = self.node_statement(f"a node or ']' in {what}")
                    if n is not None:
                        nodes.append(n)
            n = self.node_statement(f"a node or '[' for {what}")
            return [] if n is None else [n]
        if kind == _SFBOOL:
            w, p = lx.next(f"TRUE or FALSE for {what}")
            if w not in ("TRUE", "FALSE"):
                raise lx.error(p, f"TRUE or FALSE for {what}", w)
            return w == "TRUE"
        if kind == _SFSTRING:
            w, p = lx.next(f"a string for {what}")
            if not w.startswith('"'):
                raise lx.error(p, f"a quoted string for {what}", w)
            return _unescape(w)
        if kind == _MFSTRING:
            tok = lx.peek()
            if tok is not None and tok[0] == "[":
                open_pos = lx.expect("[", "'['")
                out = []
                while True:
                    w, p = lx.next(f"a string or ']' closing the {what} list opened at line "
                                   f"{lx.line_of(open_pos)}")
                    if w == "]":
                        return out
                    if not w.startswith('"'):
                        raise lx.error(p, f"a quoted string in {what}", w)
                    out.append(_unescape(w))
            return [self._field_value(_SFSTRING, what)]
        if kind == _SFINT:
            w, p = lx.next(f"an integer for {what}")
            if not _INT.fullmatch(w):
                raise lx.error(p, f"an integer for {what}", w)
            return _int(w)
        tag, width = kind
        if tag == "sf":
            vals = []
            for _ in range(width):
                w, p = lx.next(f"{width} numbers for {what}")
                if not FLOAT.fullmatch(w):
                    finite = NONFINITE.fullmatch(w) is not None
                    raise lx.error(p, f"a {'finite ' if finite else ''}number for {what}", w)
                v = float(w)
                if not math.isfinite(v):
                    raise lx.error(p, f"a finite number for {what}", w)
                vals.append(v)
            return np.array(vals)
        block = lx.number_block("int" if tag == "mfi" else "float", what, width)
        if tag == "mf" and width > 1:
            block.vectors(width)
        return block

    def _skip_value(self, what: str) -> None:
        """Skip the value of a field whose type is unknown (generic VRML value forms)."""
        lx = self.lx
        tok = lx.peek()
        if tok is None:
            raise lx.error(None, f"a value for {what}", "end of file")
        w, p = tok
        if w == "[":
            lx.next("'['")
            lx.skip_balanced(p, "[", f"the {what} list")
            return
        if w in ("NULL",):
            lx.next("NULL")
            return
        if w in ("DEF", "USE"):
            self.node_statement(f"a node for {what}")
            return
        save = lx.pos
        lx.pos = p + len(w)
        nxt = lx.peek()
        lx.pos = save
        if _IDENT.fullmatch(w) and w not in _RESERVED and nxt is not None and nxt[0] == "{":
            self.node_statement(f"a node for {what}")
            return
        count = 0
        while True:
            tok = lx.peek()
            if tok is None:
                break
            w, p = tok
            if w.startswith('"') or w in ("TRUE", "FALSE") or FLOAT.fullmatch(w) or \
                    _INT.fullmatch(w):
                lx.next(f"a value for {what}")
                count += 1
                continue
            break
        if count == 0:
            raise lx.error(p, f"a value for {what}", w)


# -- scene level -------------------------------------------------------------


def _rotation_matrix(r: np.ndarray) -> np.ndarray | None:
    """3x3 matrix of a VRML axis-angle rotation (radians); ``None`` if not a rotation."""
    axis, angle = r[:3], float(r[3])
    norm = float(np.linalg.norm(axis))
    if angle == 0.0:
        return np.eye(3)
    if norm == 0.0:
        return None
    return rotation_matrix(axis, angle)


def _transform_matrix(node: _Node, lx: _Lexer) -> np.ndarray:
    """4x4 matrix of a Transform: T * C * R * SR * S * SR^-1 * C^-1 (VRML97 6.52)."""
    f = node.fields

    def rot(name: str) -> np.ndarray:
        if name not in f:
            return np.eye(3)
        R = _rotation_matrix(f[name])
        if R is None:
            raise lx.error(node.field_pos[name], f"a non-zero rotation axis in Transform {name}",
                           " ".join(repr(float(v)) for v in f[name]))
        return R

    t = f.get("translation", np.zeros(3))
    c = f.get("center", np.zeros(3))
    s = f.get("scale", np.ones(3))
    R, SR = rot("rotation"), rot("scaleOrientation")
    L = R @ SR @ np.diag(s) @ SR.T
    M = np.eye(4)
    M[:3, :3] = L
    M[:3, 3] = t + c - L @ c
    return M


@dataclass
class _Instance:
    ifs: _Node
    shape: _Node
    matrix: np.ndarray
    ancestors: tuple[str, ...]  # DEF names of enclosing grouping nodes, nearest first


def _collect(nodes, M, ancestors, out, lx, odd) -> None:
    for node in nodes:
        if node is None:
            continue
        t = node.type
        if t in ("Transform", "Group", "Anchor", "Collision", "Billboard", "Switch", "LOD"):
            M2 = M @ _transform_matrix(node, lx) if t == "Transform" else M
            anc = ((node.name,) if node.name else ()) + ancestors
            if t == "Switch":
                choice = node.fields.get("choice", [])
                k = node.fields.get("whichChoice", -1)
                children = [choice[k]] if 0 <= k < len(choice) else []
            elif t == "LOD":
                children = node.fields.get("level", [])[:1]
            else:
                children = node.fields.get("children", [])
            _collect(children, M2, anc, out, lx, odd)
        elif t == "Shape":
            geom = node.fields.get("geometry")
            if geom is not None and geom.type == "IndexedFaceSet":
                out.append(_Instance(geom, node, M, ancestors))
            elif geom is not None:
                odd[f"Shape geometry {geom.type}"] += 1


# -- building parts ----------------------------------------------------------


def _unique(name: str, taken: set[str]) -> str:
    if name not in taken:
        return name
    k = 2
    while f"{name}_{k}" in taken:
        k += 1
    return f"{name}_{k}"


@dataclass
class _RawPart:
    name: str
    chain: list[str]
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple[float, float, float] | None
    vertex_colors: np.ndarray | None
    texcoords: np.ndarray | None = None
    texture: str | None = None
    follows: str | None = None


def _build_part(inst: _Instance, n: int, lx: _Lexer, notes: list[str],
                taken: set[str]) -> _RawPart | None:
    ifs, f = inst.ifs, inst.ifs.fields
    label = ifs.name or inst.shape.name or (inst.ancestors[0] if inst.ancestors else None)
    name = _unique(label or f"shape_{n}", taken)
    coord = f.get("coord")
    cidx = f.get("coordIndex")
    idx = cidx.values if cidx is not None else np.zeros(0, np.int64)
    if coord is None or coord.type != "Coordinate":
        if coord is None and len(idx):
            raise lx.error(ifs.pos, f"a coord Coordinate node in IndexedFaceSet {name}",
                           "coordIndex without coordinates")
        notes.append(f"IndexedFaceSet {name} skipped: it has no Coordinate node")
        return None
    pts = coord.fields.get("point")
    V = pts.vectors(3) if pts is not None else np.zeros((0, 3))
    if len(V) == 0:
        notes.append(f"IndexedFaceSet {name} skipped: its Coordinate has no points")
        return None
    bad = np.flatnonzero((idx < -1) | (idx >= len(V)))
    if len(bad):
        k = int(bad[0])
        raise ParseError(lx.path, cidx.line_of_item(k),
                         f"coordIndex in 0..{len(V) - 1} or -1 (IndexedFaceSet {name} has "
                         f"{len(V)} coordinates)", str(int(idx[k])))
    M = inst.matrix
    if not np.array_equal(M, np.eye(4)):
        V = V @ M[:3, :3].T + M[:3, 3]
    stats = PolyStats()
    uv = _texture_indices(ifs, idx, name, notes)
    if uv is None:
        F = triangulate(idx, V, stats)
        TC = None
    else:
        F, TC = _triangulate_textured(idx, uv[0], V, stats)
        TC = uv[1][TC]
    flip = (not f.get("ccw", True)) != (np.linalg.det(M[:3, :3]) < 0)
    if flip and len(F):
        F = F[:, [0, 2, 1]]
        TC = None if TC is None else TC[:, [0, 2, 1]]
    if stats.degenerate:
        notes.append(f"{name}: dropped {stats.degenerate} degenerate polygon(s) "
                     "(fewer than 3 distinct vertices)")
    if stats.fanned or stats.clipped:
        msg = (f"{name}: triangulated {stats.fanned} convex polygon(s) as fans and "
               f"{stats.clipped} non-convex one(s) by ear clipping")
        if stats.self_intersecting:
            msg += f" ({stats.self_intersecting} self-intersecting, fanned)"
        notes.append(msg)
    color = None
    app = inst.shape.fields.get("appearance")
    mat = app.fields.get("material") if app is not None and app.type == "Appearance" else None
    if mat is not None and mat.type == "Material" and "diffuseColor" in mat.fields:
        color = tuple(float(c) for c in mat.fields["diffuseColor"])
    vcol = _vertex_colors(ifs, idx, len(V), name, notes)
    image = _image_url(app, name, lx, notes)
    if TC is not None and image is None:
        notes.append(f"{name}: texture coordinates without an ImageTexture url, kept")
    chain = [nm for nm in (ifs.name, inst.shape.name, *inst.ancestors) if nm]
    return _RawPart(name, chain or [name], V, F, color, vcol, TC, image)


def _texture_indices(ifs: _Node, idx: np.ndarray, name: str, notes: list[str]
                     ) -> tuple[np.ndarray, np.ndarray] | None:
    """(texCoordIndex aligned with coordIndex, (k, 2) coordinates), or ``None`` without UVs.

    An empty ``texCoordIndex`` means the ``coordIndex`` indices (VRML97 6.23).
    """
    f = ifs.fields
    tc = f.get("texCoord")
    if tc is None or tc.type != "TextureCoordinate" or "point" not in tc.fields:
        return None
    UV = tc.fields["point"].vectors(2)
    tix = f.get("texCoordIndex")
    ti = idx if tix is None or len(tix.values) == 0 else tix.values
    if len(ti) == len(idx) + 1 and ti[-1] == -1 and (len(idx) == 0 or idx[-1] != -1):
        ti = ti[:-1]
    if len(ti) != len(idx) or np.any((ti == -1) != (idx == -1)):
        notes.append(f"{name}: texCoordIndex does not match coordIndex, texture ignored")
        return None
    used = ti[ti >= 0]
    if used.size and (used.min() < 0 or used.max() >= len(UV)):
        notes.append(f"{name}: texCoordIndex refers past the {len(UV)} texture coordinates, "
                     "texture ignored")
        return None
    return ti, UV


def _triangulate_textured(idx: np.ndarray, ti: np.ndarray, V: np.ndarray, stats: PolyStats
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Triangles and their corners' texture-coordinate indices.

    Each distinct (coordinate, texture coordinate) pair is triangulated as a
    vertex of its own, so every triangle corner knows both; triangles that
    come out with a repeated coordinate (a polygon whose corners repeat a
    point with different texture coordinates) are dropped like any
    degenerate polygon.
    """
    corner = idx >= 0
    pairs = np.stack([idx[corner], ti[corner]], axis=1)
    uniq, inv = np.unique(pairs, axis=0, return_inverse=True)
    pseudo = np.full(len(idx), -1, np.int64)
    pseudo[corner] = inv.reshape(-1)
    T = triangulate(pseudo, V[uniq[:, 0]], stats)
    F, TC = uniq[T, 0], uniq[T, 1]
    ok = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])
    stats.degenerate += int((~ok).sum())
    return F[ok], TC[ok]


def _image_url(app: _Node | None, name: str, lx: _Lexer, notes: list[str]) -> str | None:
    """The image an Appearance's ImageTexture names, resolved against the file's folder.

    A named image that does not exist is warned about (file, part and image
    named) and dropped.
    """
    tex = app.fields.get("texture") if app is not None and app.type == "Appearance" else None
    if tex is None or tex.type != "ImageTexture" or not tex.fields.get("url"):
        return None
    url = tex.fields["url"][0]
    local = url.removeprefix("file://")
    target = Path(lx.path).parent / local
    if not target.is_file():
        msg = (f"{lx.path}: part {name} names the texture image {url!r}, which does not exist "
               f"(looked for {target}); the part is drawn untextured")
        warnings.warn(msg, UserWarning, stacklevel=4)
        notes.append(msg)
        return None
    return str(target.resolve())


def _vertex_colors(ifs: _Node, idx: np.ndarray, n: int, name: str,
                   notes: list[str]) -> np.ndarray | None:
    f = ifs.fields
    col = f.get("color")
    if col is None or col.type != "Color" or "color" not in col.fields:
        return None
    C = col.fields["color"].vectors(3)
    if not f.get("colorPerVertex", True):
        notes.append(f"{name}: per-face colours ignored (Part keeps per-vertex colours only)")
        return None
    cix = f.get("colorIndex")
    if cix is None or len(cix.values) == 0:
        if len(C) >= n:
            return C[:n].copy()
        notes.append(f"{name}: {len(C)} colours for {n} coordinates, colours ignored")
        return None
    ci = cix.values
    if len(ci) != len(idx) or np.any((ci == -1) != (idx == -1)):
        notes.append(f"{name}: colorIndex does not match coordIndex, colours ignored")
        return None
    keep = idx >= 0
    if ci[keep].size and (ci[keep].min() < 0 or ci[keep].max() >= len(C)):
        notes.append(f"{name}: colorIndex out of range, colours ignored")
        return None
    out = np.full((n, 3), np.nan)
    out[idx[keep]] = C[ci[keep]]
    again = C[ci[keep]]
    if not np.array_equal(out[idx[keep]], again) or np.isnan(out).any():
        notes.append(f"{name}: colours are not one per coordinate, ignored")
        return None
    return out


# -- metadata ----------------------------------------------------------------


def _find_meta(roots: list[_Node], lx: _Lexer) -> tuple[dict, int] | None:
    """The workbench metadata of a WorldInfo: ``{"model": {...}, "parts": [{...}]}``."""
    for node in roots:
        if node is None or node.type != "WorldInfo":
            continue
        info = node.fields.get("info", [])
        if not info or not info[0].startswith(META_TAG):
            continue
        if info[0] != f"{META_TAG} {_META_FORMAT}":
            raise lx.error(node.pos, f"'{META_TAG} {_META_FORMAT}' in WorldInfo info", info[0])
        meta: dict = {"model": {}, "parts": [], "provenance": {}, "notes": []}
        for entry in info[1:]:
            kind, *pairs = entry.split(" ")
            fields = {}
            for pair in pairs:
                key, eq, value = pair.partition("=")
                if not eq or not key:
                    raise lx.error(node.pos, f"{META_TAG} entries of key=value words", entry)
                fields[key] = unquote(value)
            if kind == "model":
                meta["model"].update(fields)
            elif kind == "part":
                meta["parts"].append(fields)
            elif kind == "provenance":
                meta["provenance"].update(fields)
            elif kind == "note":
                meta["notes"].append(fields.get("text", ""))
            else:
                raise lx.error(node.pos, f"a {META_TAG} entry starting 'model', 'part', "
                               "'provenance' or 'note'", entry)
        return meta, node.pos
    return None


def _declared_fapu(meta: dict, meta_pos: int, lx: _Lexer) -> dict[str, float]:
    """``fapu.NAME=value`` words of the metadata's model entry (model units)."""
    out = {}
    for key, value in meta["model"].items():
        if not key.startswith("fapu."):
            continue
        name = key.removeprefix("fapu.")
        if name not in _FAPU_NAMES:
            raise lx.error(meta_pos, f"a FAPU name in {_FAPU_NAMES}", name)
        if not FLOAT.fullmatch(value) or not 0 < float(value) < math.inf:
            raise lx.error(meta_pos, f"a finite positive distance for FAPU {name}", value)
        out[name] = float(value)
    return out


def _apply_meta(meta: dict, meta_pos: int, raws: list[_RawPart], roles: list[str],
                lx: _Lexer) -> tuple[list[str], list[str], list[np.ndarray | None]]:
    by_def = {r.name: i for i, r in enumerate(raws)}
    names = [r.name for r in raws]
    pivots: list[np.ndarray | None] = [None] * len(raws)
    roles = list(roles)
    for e in meta["parts"]:
        d = e.get("def")
        if d not in by_def:
            raise lx.error(meta_pos, f"{META_TAG} parts naming IndexedFaceSets of the file",
                           str(d))
        i = by_def[d]
        role = e.get("role", roles[i])
        if role not in PART_ROLES:
            raise lx.error(meta_pos, f"a part role in {PART_ROLES}", role)
        roles[i] = role
        names[i] = e.get("name", names[i])
        follows = e.get("follows") or None
        if follows not in FOLLOWS:
            raise lx.error(meta_pos, f"follows in {FOLLOWS[1:]} for part {d}", str(follows))
        raws[i].follows = follows
        if "pivot" in e:
            words = e["pivot"].split(",")
            if len(words) != 3 or not all(FLOAT.fullmatch(w) for w in words):
                raise lx.error(meta_pos, f"a pivot of 3 numbers x,y,z for part {d}", e["pivot"])
            pivot = np.array([float(w) for w in words])
            if not np.isfinite(pivot).all():
                raise lx.error(meta_pos, f"a finite pivot for part {d}", e["pivot"])
            pivots[i] = pivot
    return names, roles, pivots


# -- public API --------------------------------------------------------------


def read_vrml(path: str | PathLike[str]) -> FaceModel:
    """Read a VRML97 file into a face model, one part per IndexedFaceSet.

    Parameters
    ----------
    path
        ``.wrl`` file (``#VRML V2.0 utf8``; gzip-compressed files are accepted).

    Returns
    -------
    FaceModel
        Parts in file order; ``Part.vertices`` are each IndexedFaceSet's
        ``Coordinate`` points in file order with the enclosing transforms
        applied (model units, ``units="unknown"`` unless the workbench
        metadata says otherwise), faces triangulated. Provenance notes list
        skipped nodes, dropped polygons, triangulation and role choices.

    Raises
    ------
    ParseError
        Missing header, truncated file, unbalanced braces or brackets, bad or
        non-finite numbers, ``coordIndex`` out of range, ``USE`` of an
        undefined name, no IndexedFaceSet at all or none with a face; the
        message names the file and line.
    """
    path = Path(path)
    text = read_text(path, gzipped=True)
    first = text.split("\n", 1)[0]
    if not first.startswith(_HEADER):
        raise ParseError(path, 1, f"the VRML97 header {_HEADER!r}", first.strip() or "nothing")
    lx = _Lexer(text, str(path))
    lx.pos = len(first)
    parser = _Parser(lx)
    roots = parser.parse_scene()
    notes = parser.notes
    if parser.skipped:
        notes.insert(0, "skipped: " + ", ".join(
            f"{k} x{v}" for k, v in sorted(parser.skipped.items())))
    instances: list[_Instance] = []
    odd: Counter[str] = Counter()
    _collect(roots, np.eye(4), (), instances, lx, odd)
    if odd:
        notes.append("skipped: " + ", ".join(f"{k} x{v}" for k, v in sorted(odd.items())))
    raws: list[_RawPart] = []
    taken: set[str] = set()
    for inst in instances:
        raw = _build_part(inst, len(raws), lx, notes, taken)
        if raw is not None:
            taken.add(raw.name)
            raws.append(raw)
    if not raws:
        raise ParseError(path, None, "at least one IndexedFaceSet with coordinates",
                         "none" if not instances else "only empty ones")
    if not any(len(r.faces) for r in raws):
        raise ParseError(path, None, "at least one face in the IndexedFaceSets' coordIndex",
                         f"{sum(len(r.vertices) for r in raws)} points and no faces")
    roles = assign_roles([r.chain for r in raws], [r.vertices for r in raws])
    found = _find_meta(roots, lx)
    units = "unknown"
    model_name = path.name.split(".")[0]
    pivots: list[np.ndarray | None] = [None] * len(raws)
    names = [r.name for r in raws]
    declared: dict[str, float] = {}
    provenance = None
    if found is not None:
        meta, meta_pos = found
        names, roles, pivots = _apply_meta(meta, meta_pos, raws, roles, lx)
        units = meta["model"].get("units", units)
        model_name = meta["model"].get("name", model_name)
        declared = _declared_fapu(meta, meta_pos, lx)
        notes.append(f"names, roles and pivots from the {META_TAG} WorldInfo")
        if meta["provenance"] or meta["notes"]:
            # the model's own history, kept exactly so that write/read/write is byte-identical
            provenance = Provenance(meta["provenance"].get("source", ""),
                                    meta["provenance"].get("format", ""), tuple(meta["notes"]))
    else:
        notes.append("roles from names: " + ", ".join(
            f"{r.name}={role}" for r, role in zip(raws, roles, strict=True)))
    parts = [
        Part(nm, r.vertices, r.faces, role=role, pivot=pv, color=r.color,
             vertex_colors=r.vertex_colors, texcoords=r.texcoords, texture=r.texture,
             follows=r.follows)
        for nm, r, role, pv in zip(names, raws, roles, pivots, strict=True)
    ]
    return FaceModel(parts, name=model_name, units=units, declared_fapu=declared,
                     provenance=provenance or Provenance(str(path), "vrml97", tuple(notes)))


def _vrml_name(name: str, taken: set[str]) -> str:
    """A valid, unused VRML DEF name for a part name."""
    s = "".join("_" if c in "\"'#,.[]\\{}" or c.isspace() or not c.isprintable() else c
                for c in name)
    if not s or s[0] in "+-0123456789" or s in _RESERVED:
        s = "_" + s
    return _unique(s, taken)


def _pct(s: str) -> str:
    """Percent-encode all but letters, digits and ``_.-~``: no quote, space or '#' remains."""
    return quote(s, safe="")


def _vrml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _rows(A: np.ndarray, fmt, sep: str = ",\n", indent: str = "") -> str:
    return sep.join(indent + " ".join(fmt(v) for v in row) for row in A.tolist())


def write_vrml(model: FaceModel, path: str | PathLike[str]) -> None:
    """Write a face model as VRML97, atomically and byte-deterministically.

    Parameters
    ----------
    model
        The model; every part becomes one Transform/Shape/IndexedFaceSet
        (triangles, ``ccw TRUE``), its colour a Material ``diffuseColor``
        (no colour: an empty Material), its vertex colours a ``Color`` node.
    path
        Destination ``.wrl``.

    Notes
    -----
    Floats are written with :func:`repr`, so :func:`read_vrml` gives back
    bit-identical arrays. Names, roles, pivots, units and the model name are
    kept in the leading ``WorldInfo`` (see the module docstring). Feature
    points are not written here.
    """
    taken: set[str] = set()
    defs = []
    for p in model.parts.values():
        d = _vrml_name(p.name, taken)
        taken.add(d)
        defs.append(d)
    fapu = "".join(f" fapu.{k}={float(v)!r}" for k, v in sorted(model.declared_fapu.items()))
    info = [f"{META_TAG} {_META_FORMAT}",
            f"model name={_pct(model.name)} units={_pct(model.units)}{fapu}"]
    info += [
        f"part def={_pct(d)} name={_pct(p.name)} role={_pct(p.role)} "
        f"pivot={','.join(repr(v) for v in p.pivot.tolist())}"
        + ("" if p.follows is None else f" follows={p.follows}")
        for d, p in zip(defs, model.parts.values(), strict=True)
    ]
    prov = model.provenance
    info.append(f"provenance source={_pct(prov.source)} format={_pct(prov.format)}")
    info += [f"note text={_pct(n)}" for n in prov.notes]
    title = re.sub(r'["\\\x00-\x1f]', "_", model.name)
    out = [
        _HEADER,
        "# Written by mpeg4-face-workbench. WorldInfo info: after the tag, one",
        "# 'model' and one 'part' entry per IndexedFaceSet DEF, key=value words",
        "# with percent-encoded values (names, roles, pivots, FAPU...); then provenance.",
        "WorldInfo {",
        f"  title {_vrml_string(title)}",
        "  info [",
        *(f"    {_vrml_string(x)}" for x in info),
        "  ]",
        "}",
    ]
    for d, p in zip(defs, model.parts.values(), strict=True):
        mat = ("material Material { }" if p.color is None else
               "material Material { diffuseColor " + " ".join(repr(float(c)) for c in p.color)
               + " }")
        if p.texture is not None:
            mat += f" texture ImageTexture {{ url {_vrml_string(p.texture)} }}"
        out += [
            f"DEF {d} Transform {{",
            "  children [",
            "    Shape {",
            f"      appearance Appearance {{ {mat} }}",
            f"      geometry DEF {d} IndexedFaceSet {{",
            "        ccw TRUE",
            "        solid FALSE",
            "        coord Coordinate { point [",
            _rows(p.vertices, repr, indent="          "),
            "        ] }",
        ]
        if p.vertex_colors is not None:
            out += [
                "        colorPerVertex TRUE",
                "        color Color { color [",
                _rows(p.vertex_colors, repr, indent="          "),
                "        ] }",
            ]
        faces = "\n".join(f"          {a} {b} {c} -1" for a, b, c in p.faces.tolist())
        out += ["        coordIndex ["] + ([faces] if faces else []) + ["        ]"]
        if p.texcoords is not None:
            # one texture coordinate per corner, in face order: exact and seam-proof
            k = 3 * p.n_faces
            corners = "\n".join(f"          {3 * i} {3 * i + 1} {3 * i + 2} -1"
                                for i in range(p.n_faces))
            out += [
                "        texCoord TextureCoordinate { point [",
                _rows(p.texcoords.reshape(k, 2), repr, indent="          "),
                "        ] }",
                "        texCoordIndex [",
                *([corners] if corners else []),
                "        ]",
            ]
        out += [
            "      }",
            "    }",
            "  ]",
            "}",
        ]
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")
