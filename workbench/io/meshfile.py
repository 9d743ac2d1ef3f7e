"""Wavefront OBJ, PLY and STL meshes.

Reading OBJ
-----------
:func:`read_obj` has its own parser because landmark indices published for
OBJ face models (MediaPipe, the Surrey Face Model) count the file's ``v``
lines, while VTK's OBJ reader may split a vertex per texture coordinate.
Vertex ``i`` of a single-part model is the ``(i+1)``-th ``v`` line, always.

- ``v x y z`` (also ``v x y z w``, ``w`` ignored, and ``v x y z r g b``, the
  common vertex-colour extension: colours in [0, 1], or 0-255 when any exceeds
  1, become :attr:`~workbench.model.Part.vertex_colors` when every vertex of
  the part has one).
- ``f`` with ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` references, positive
  (1-based, forward references allowed) or negative (relative: ``-1`` is the
  last ``v`` read so far). Polygons with more than three corners are split as
  a fan from their first corner (exact for the convex quads and polygons face
  meshes use; a note counts them). ``vt``/``vn`` references are checked
  against the number of ``vt``/``vn`` lines; ``vt`` ones are kept.
- ``o`` / ``g`` name the current group (the last ``g`` name after an ``o``,
  else the ``o`` name, else ``mesh``). Groups become separate parts only when
  no vertex is used by faces of two groups; a vertex that no face uses goes to
  the group that was current when it was declared. Otherwise the whole file is
  one part (named ``mesh``) in raw numbering, and a note names the groups
  that share vertices. Within a part, vertices keep their file order.
- Textures: a part whose every face corner has a ``vt`` gets them as
  ``Part.texcoords`` (one per triangle corner), and the ``map_Kd`` image of the
  ``usemtl`` material most of its faces use, from the ``mtllib`` files (resolved
  next to the OBJ), as ``Part.texture``. A missing library or image is a
  :class:`UserWarning` naming it, and the part is read untextured.
- ``s``, ``vn``, ``vp`` are read and dropped;
  ``l``/``p`` elements and other statements are dropped and counted in a note.
  A trailing ``\\`` continues a line.
- Part roles: a part named like a role of :data:`~workbench.model.PART_ROLES`
  gets that role; otherwise the role rules of :mod:`workbench.io.vrml`
  (names such as ``eye_l``, ``teeth_upper``, ``head``) apply, and the largest
  remaining part is the skin.

Malformed numbers, non-finite coordinates, indices out of range or zero, faces
with fewer than three corners: :class:`~workbench.errors.ParseError` with the
line; a file with no ``v`` line or no face: a ParseError naming the file.

Writing OBJ and the metadata comments
-------------------------------------
:func:`write_obj` writes one ``o NAME`` block per part (its ``v`` lines, then
its ``f`` lines, 1-based file-global indices), floats with :func:`repr` (the
shortest text that reads back as the same double), so a round trip through
:func:`read_obj` gives bit-identical vertices, the same faces, part names and
order. Comments carry what OBJ has no syntax for, in the form the VRML writer
uses (space-separated ``key=value`` words, values percent-encoded)::

    # facewb-meta 1
    # facewb-meta model name=song units=mm
    # facewb-meta part name=skin role=skin pivot=0.0,1.5,2.25 color=0.8,0.6,0.5

Other tools see plain comments. Feature points are not written here
(:func:`workbench.io.save_model` writes ``NAME.fp.json`` beside the mesh).

PLY and STL
-----------
Both have their own parsers (as strict as the OBJ one, and quiet: VTK's
readers log to the terminal and lose the line numbers), giving one part named
``mesh`` with role skin.

- PLY: ``ascii``, ``binary_little_endian`` or ``binary_big_endian`` 1.0; the
  header must start with ``ply``, have a ``format`` line and end with
  ``end_header``; every element's records must be in the body, nothing after
  them (ASCII records one per line, so errors give the line). Element
  ``vertex`` needs ``x y z``; ``red green blue`` become vertex colours
  (``uchar`` divided by 255). Element ``face`` needs the list
  ``vertex_indices`` (or ``vertex_index``) with indices in ``0..n-1``;
  faces are triangulated by :mod:`workbench.io.polygons` (convex
  polygons as fans from their first corner, non-convex ones by ear clipping
  in their plane, faces with fewer than 3 distinct vertices dropped; notes
  count them).
  Vertex order is the file's. Other elements and properties are read past
  and dropped.
- STL: binary when the size is exactly 84 + 50 bytes per triangle (the
  80-byte header may begin with ``solid``), else ASCII ``solid`` /
  ``facet normal`` / ``outer loop`` / 3 ``vertex`` / ``endloop`` /
  ``endfacet`` / ``endsolid`` (several solids allowed). Every triangle has
  its own corners, so exactly equal corner positions are merged (in order of
  first appearance) and a note says how many.

No vertex, no face, non-finite coordinates, a truncated body:
:class:`~workbench.errors.ParseError` naming the file (and the line in ASCII
files).
"""

from __future__ import annotations

import io
import math
import re
import struct
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from urllib.parse import quote, unquote

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import ModelError, ParseError, WorkbenchError
from workbench.io.polygons import PolyStats, triangulate
from workbench.io.roles import assign_roles
from workbench.io.text import (
    FLOAT,
    META_TAG,
    NONFINITE,
    NUMBER,
    read_bytes,
    read_text,
    shorten,
)
from workbench.model import PART_ROLES, FaceModel, Part, Provenance

__all__ = ["read_mesh", "read_obj", "write_obj"]

#: Comment tag of the workbench metadata lines in OBJ files.
_META_FORMAT = "1"
_DEFAULT_NAME = "mesh"
_IGNORED = frozenset({"vn", "vp", "s"})
# at most 19 digits (an int64): int() refuses texts over 4300 digits with a ValueError
_INT = re.compile(r"[+-]?\d{1,19}")
# unknown statement kinds named one by one in the notes; the rest are counted
_LISTED = 10
# NUMBER matches each number one way only: linear time on a bad line (see io/text.py).
_NUMBERS = re.compile(rf"(?:\s+{NUMBER})+\s*")


# -- OBJ: lexical level ------------------------------------------------------


def _statements(text: str) -> Iterator[tuple[int, str]]:
    """(1-based line, statement text) with ``\\`` continuations joined."""
    pending: list[str] = []
    start = 0
    for i, raw in enumerate(text.splitlines(), start=1):
        if not pending:
            start = i
        if raw.endswith("\\") and not raw.lstrip().startswith("#"):
            pending.append(raw[:-1])
            continue
        pending.append(raw)
        yield start, " ".join(pending)
        pending = []
    if pending:
        yield start, " ".join(pending)


def _float(path: Path, line: int, tok: str, what: str) -> float:
    if FLOAT.fullmatch(tok):  # (float() alone would accept "1_0", "nan", " 1")
        x = float(tok)
        if math.isfinite(x):
            return x
        raise ParseError(path, line, f"a finite number in {what}", tok)
    if NONFINITE.fullmatch(tok):
        raise ParseError(path, line, f"a finite number in {what}", tok)
    raise ParseError(path, line, f"a number in {what}", tok)


# -- OBJ: parsing ------------------------------------------------------------


@dataclass
class _Obj:
    vertices: list[tuple[float, float, float]] = field(default_factory=list)
    colors: list[tuple[float, float, float] | None] = field(default_factory=list)
    vertex_group: list[int] = field(default_factory=list)
    faces: list[tuple[int, int, int]] = field(default_factory=list)  # raw, 0-based
    face_group: list[int] = field(default_factory=list)
    # forward references (index, kind, token, line), checked once every line is read
    refs: list[tuple[int, int, str, int]] = field(default_factory=list)
    n_vt: int = 0
    n_vn: int = 0
    groups: list[str] = field(default_factory=list)
    current: int = 0
    explicit: set[int] = field(default_factory=set)
    polygons: int = 0
    ignored: dict[str, int] = field(default_factory=dict)
    meta_model: dict[str, str] = field(default_factory=dict)
    meta_model_line: int | None = None
    meta_parts: list[tuple[dict[str, str], int]] = field(default_factory=list)
    # texture: vt lines, per-triangle vt indices (-1: none) and material, mtllib names
    uvs: list[tuple[float, float]] = field(default_factory=list)
    face_vt: list[tuple[int, int, int]] = field(default_factory=list)
    face_mtl: list[int] = field(default_factory=list)
    materials: list[str] = field(default_factory=lambda: [""])
    mtl_current: int = 0
    mtllibs: list[tuple[str, int]] = field(default_factory=list)


def _meta(path: Path, line: int, body: str, obj: _Obj, seen_header: bool) -> bool:
    """Parse a ``facewb-meta`` comment body; returns whether the header was seen."""
    words = body.split()
    if words == [META_TAG, _META_FORMAT]:
        return True
    if len(words) == 2 and words[0] == META_TAG:
        raise ParseError(path, line, f"'{META_TAG} {_META_FORMAT}'", body)
    if not seen_header:
        raise ParseError(path, line, f"'# {META_TAG} {_META_FORMAT}' before metadata entries",
                         body)
    kind = words[1] if len(words) > 1 else ""
    fields: dict[str, str] = {}
    for pair in words[2:]:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise ParseError(path, line, f"{META_TAG} entries of key=value words", pair)
        fields[key] = unquote(value)
    if kind == "model":
        obj.meta_model.update(fields)
        obj.meta_model_line = line
    elif kind == "part":
        if "name" not in fields:
            raise ParseError(path, line, f"name=... in a {META_TAG} part entry", body)
        obj.meta_parts.append((fields, line))
    else:
        raise ParseError(path, line, f"a {META_TAG} entry 'model' or 'part'", kind or body)
    return seen_header


_KINDS = ("v", "vt", "vn")


def _face(path: Path, line: int, toks: list[str], obj: _Obj) -> None:
    if len(toks) < 3:
        raise ParseError(path, line, "at least 3 vertex references after 'f'",
                         " ".join(toks) or "end of line")
    counts = (len(obj.vertices), obj.n_vt, obj.n_vn)
    corners: list[int] = []
    tcs: list[int] = []
    for tok in toks:
        if tok.isascii() and tok.isdigit() and len(tok) < 19:  # fast path: a plain index
            i = int(tok)
            if i == 0:
                raise ParseError(path, line, "a non-zero index (OBJ counts from 1)", tok)
            if i > counts[0]:  # a forward reference, checked once all lines are read
                obj.refs.append((i, 0, tok, line))
            corners.append(i - 1)
            tcs.append(-1)
            continue
        parts = tok.split("/")
        if len(parts) > 3 or not parts[0]:
            raise ParseError(path, line, "a face corner v, v/vt, v//vn or v/vt/vn", tok)
        for k, p in enumerate(parts):
            if k > 0 and p == "":
                continue
            if not _INT.fullmatch(p):
                raise ParseError(path, line, "an integer index in a face corner", tok)
            i = int(p)
            if i == 0:
                raise ParseError(path, line, "a non-zero index (OBJ counts from 1)", tok)
            if i < 0:
                if -i > counts[k]:
                    raise ParseError(path, line, f"a relative {_KINDS[k]} index within the "
                                     f"{counts[k]} {_KINDS[k]} lines read so far", tok)
                i = counts[k] + i + 1
            elif i > counts[k]:
                obj.refs.append((i, k, tok, line))
            if k == 0:
                corners.append(i - 1)
            elif k == 1:
                tcs.append(i - 1)
        if len(tcs) < len(corners):
            tcs.append(-1)
    if len(corners) > 3:
        obj.polygons += 1
    c0, g = corners[0], obj.current
    for j in range(1, len(corners) - 1):
        obj.faces.append((c0, corners[j], corners[j + 1]))
        obj.face_group.append(g)
        obj.face_vt.append((tcs[0], tcs[j], tcs[j + 1]))
        obj.face_mtl.append(obj.mtl_current)


def _parse_obj(path: Path) -> _Obj:
    obj = _Obj(groups=[_DEFAULT_NAME])
    index = {_DEFAULT_NAME: 0}
    o_name = g_name = ""
    seen_header = False

    def set_group() -> None:
        name = g_name or o_name or _DEFAULT_NAME
        if name not in index:  # a name seen before is the same group again
            index[name] = len(obj.groups)
            obj.groups.append(name)
        obj.current = index[name]
        obj.explicit.add(obj.current)

    for line, stmt in _statements(read_text(path, latin1_fallback=True)):
        s = stmt.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            if body.split(" ", 1)[0] == META_TAG:
                seen_header = _meta(path, line, body, obj, seen_header)
            continue
        toks = s.split()
        kw, args = toks[0], toks[1:]
        if kw == "v":
            if len(args) not in (3, 4, 6):
                raise ParseError(path, line, "3, 4 or 6 numbers after 'v'", s)
            if _NUMBERS.fullmatch(s, 1):  # one regex for the line; per token only on error
                nums = [float(t) for t in args]
                if not all(map(math.isfinite, nums)):
                    nums = [_float(path, line, t, "a vertex") for t in args]
            else:
                nums = [_float(path, line, t, "a vertex") for t in args]
            obj.vertices.append((nums[0], nums[1], nums[2]))
            obj.colors.append((nums[3], nums[4], nums[5]) if len(nums) == 6 else None)
            obj.vertex_group.append(obj.current)
        elif kw == "f":
            _face(path, line, args, obj)
        elif kw == "o":  # the rest of the line, inner spacing kept (names may hold spaces)
            o_name, g_name = s[1:].strip(), ""
            set_group()
        elif kw == "g":
            g_name = s[1:].strip()
            set_group()
        elif kw == "vt":
            obj.n_vt += 1
            uv = [_float(path, line, t, "a texture coordinate") for t in args[:2]]
            if not uv:
                raise ParseError(path, line, "1 to 3 numbers after 'vt'", s)
            obj.uvs.append((uv[0], uv[1] if len(uv) > 1 else 0.0))
        elif kw == "usemtl":
            name = s[6:].strip()
            if name not in obj.materials:
                obj.materials.append(name)
            obj.mtl_current = obj.materials.index(name)
        elif kw == "mtllib":
            obj.mtllibs.extend((name, line) for name in args)
        elif kw == "vn":
            obj.n_vn += 1
        elif kw in _IGNORED:
            continue
        else:
            obj.ignored[kw] = obj.ignored.get(kw, 0) + 1
    n = len(obj.vertices)
    counts = (n, obj.n_vt, obj.n_vn)
    for i, k, tok, line in obj.refs:
        if i > counts[k]:
            kind = ("v", "vt", "vn")[k]
            raise ParseError(path, line, f"a {kind} index in 1..{counts[k]} (the file has "
                             f"{counts[k]} '{kind}' lines)", tok)
    if n == 0:
        raise ParseError(path, None, "at least one 'v' line")
    if not obj.faces:
        raise ParseError(path, None, "at least one face ('f' line)", f"{n} vertices and no faces")
    return obj


# -- OBJ: parts --------------------------------------------------------------


def _colors(rows: list[tuple[float, float, float] | None], name: str,
            notes: list[str]) -> np.ndarray | None:
    if all(c is None for c in rows):
        return None
    if any(c is None for c in rows):
        notes.append(f"{name}: only some vertices have colours; colours ignored")
        return None
    return _color_scale(np.array(rows, dtype=np.float64), name, notes)


def _color_scale(C: np.ndarray, name: str, notes: list[str]) -> np.ndarray | None:
    """(n, 3) colours in [0, 1]: as given, or divided by 255 when any exceeds 1."""
    if not np.isfinite(C).all():
        notes.append(f"{name}: non-finite vertex colours; colours ignored")
        return None
    if C.max() > 1.0:
        notes.append(f"{name}: vertex colours above 1 read as 0-255 and divided by 255")
        C = C / 255.0
    if C.min() < 0.0 or C.max() > 1.0:
        notes.append(f"{name}: vertex colours outside [0, 1]; colours ignored")
        return None
    return C


def _roles(names: list[str], verts: list[np.ndarray]) -> list[str]:

    exact = [n if n in PART_ROLES else None for n in names]
    roles = assign_roles([[n] for n in names], verts)
    if any(exact):
        roles = [e if e is not None else ("other" if r == "skin" else r)
                 for e, r in zip(exact, roles, strict=True)]
        if "skin" not in roles:
            others = [i for i, r in enumerate(roles) if r == "other"]
            if others:
                roles[max(others, key=lambda i: (len(verts[i]), -i))] = "skin"
    return roles


def _meta_float3(path: Path, line: int, text: str, what: str) -> np.ndarray:
    words = text.split(",")
    if len(words) != 3 or not all(FLOAT.fullmatch(w) for w in words):
        raise ParseError(path, line, f"{what} as 3 numbers x,y,z", text)
    v = np.array([float(w) for w in words])
    if not np.isfinite(v).all():
        raise ParseError(path, line, f"{what} as 3 finite numbers", text)
    return v


def _mtl_images(path: Path, obj: _Obj, notes: list[str]) -> dict[str, str | None]:
    """Material name -> its ``map_Kd`` image path (resolved), from the ``mtllib`` files.

    A library or image that does not exist is a :class:`UserWarning` naming it (and the
    OBJ line); such a material maps to ``None``.
    """
    images: dict[str, str | None] = {}
    for lib, line in obj.mtllibs:
        mtl = path.parent / lib
        if not mtl.is_file():
            msg = f"{path}:{line}: material library {lib!r} does not exist (looked for {mtl})"
            warnings.warn(msg, UserWarning, stacklevel=4)
            notes.append(msg)
            continue
        current = None
        for k, raw in enumerate(read_text(mtl, latin1_fallback=True).split("\n"), start=1):
            words = raw.split()
            if not words:
                continue
            if words[0] == "newmtl":
                current = raw.strip()[6:].strip()
                images.setdefault(current, None)
            elif words[0].lower() == "map_kd" and current is not None and len(words) > 1:
                image = mtl.parent / words[-1]  # options (-s, -o ...) come before the file
                if image.is_file():
                    images[current] = str(image.resolve())
                else:
                    msg = (f"{mtl}:{k}: material {current!r} names the texture image "
                           f"{words[-1]!r}, which does not exist (looked for {image}); "
                           "drawn untextured")
                    warnings.warn(msg, UserWarning, stacklevel=4)
                    notes.append(msg)
    return images


def _part_texture(obj: _Obj, faces: np.ndarray, images: dict[str, str | None], name: str,
                  notes: list[str]) -> tuple[np.ndarray | None, str | None]:
    """Per-corner texture coordinates of a part's faces and its image (the ``map_Kd`` of
    the material most of its faces use); ``(None, None)`` unless every corner has a vt."""
    if not obj.uvs or len(faces) == 0:
        return None, None
    FV = np.asarray(obj.face_vt, np.int64)[faces]
    if (FV < 0).any():
        if (FV >= 0).any():
            notes.append(f"{name}: only some face corners have texture coordinates; "
                         "texture ignored")
        return None, None
    texcoords = np.asarray(obj.uvs, np.float64)[FV]
    mats = np.asarray(obj.face_mtl, np.int64)[faces]
    used = np.bincount(mats, minlength=len(obj.materials))
    main = obj.materials[int(np.argmax(used))]
    if (used > 0).sum() > 1:
        notes.append(f"{name}: faces use {(used > 0).sum()} materials; the image of "
                     f"{main!r} (most faces) is drawn on all")
    return texcoords, images.get(main)


def _build_obj(path: Path, obj: _Obj) -> FaceModel:
    notes: list[str] = []
    V = np.array(obj.vertices, dtype=np.float64)
    F = np.array(obj.faces, dtype=np.int64).reshape(-1, 3)
    fg = np.array(obj.face_group, dtype=np.int64)
    vg = np.array(obj.vertex_group, dtype=np.int64)
    G = len(obj.groups)
    owner = np.full(len(V), -1, dtype=np.int64)
    shared: set[int] = set()
    for g in range(G):
        used = np.unique(F[fg == g]) if len(F) else np.zeros(0, np.int64)
        clash = owner[used]
        for other in np.unique(clash[(clash >= 0) & (clash != g)]):
            shared.update((int(other), g))
        owner[used] = np.where(owner[used] < 0, g, owner[used])
    unref = owner < 0
    owner[unref] = vg[unref]
    groups = [g for g in range(G) if (owner == g).any() or (fg == g).any()]
    names_of = {g: obj.groups[g] for g in range(G)}

    specs: list[tuple[str, np.ndarray, np.ndarray]] = []  # name, vertex ids, faces (raw)
    if shared or len(groups) <= 1:
        if shared:
            notes.append("groups " + ", ".join(sorted(repr(names_of[g]) for g in shared))
                         + " share vertices: read as one part in raw vertex numbering")
        named = {names_of[g] for g in groups}
        name = named.pop() if len(named) == 1 and not shared else _DEFAULT_NAME
        specs.append((name, np.arange(len(V)), F))
        face_sets = [np.arange(len(F))]
    else:
        face_sets = []
        for g in groups:
            ids = np.flatnonzero(owner == g)
            faces = F[fg == g]
            if g not in obj.explicit and len(faces) == 0:
                notes.append(f"{len(ids)} vertices declared before any group and used by no "
                             "face were dropped")
                continue
            specs.append((names_of[g], ids, faces))
            face_sets.append(np.flatnonzero(fg == g))
        notes.append(f"{len(specs)} parts from the file's o/g groups (no shared vertices); "
                     "vertices numbered in file order within each part")
    n_unused = int(np.count_nonzero(unref))
    if n_unused:
        notes.append(f"{n_unused} vertices are used by no face (kept)")
    if obj.polygons:
        notes.append(f"{obj.polygons} polygons with more than 3 corners split as fans")
    kinds = sorted(obj.ignored.items())
    for kw, c in kinds[:_LISTED]:  # the file's text, shortened: a line may be megabytes
        notes.append(f"{c} {shorten(kw)!r} statement(s) ignored")
    if len(kinds) > _LISTED:
        rest = sum(c for _, c in kinds[_LISTED:])
        notes.append(f"{rest} statement(s) of {len(kinds) - _LISTED} other unknown kinds ignored")

    meta = {f["name"]: (f, line) for f, line in obj.meta_parts}
    names = [s[0] for s in specs]
    for mname, (_f, line) in meta.items():
        if mname not in names:
            raise ParseError(path, line, f"{META_TAG} parts naming parts of the file", mname)
    verts = [V[ids] for _, ids, _ in specs]
    roles = _roles(names, verts)
    stated = [meta[n][0].get("role") if n in meta else None for n in names]
    for i, r in enumerate(stated):
        if r is not None and r not in PART_ROLES:
            raise ParseError(path, meta[names[i]][1], f"a part role in {PART_ROLES}", r)
    if "skin" in stated:  # the metadata's skin wins over the name rules'
        roles = ["other" if r == "skin" else r for r in roles]
    roles = [r if s is None else s for r, s in zip(roles, stated, strict=True)]
    if roles.count("skin") > 1:
        raise ParseError(path, None, "at most one part with role skin in the metadata",
                         ", ".join(n for n, r in zip(names, roles, strict=True) if r == "skin"))
    parts: list[Part] = []
    images = _mtl_images(path, obj, notes)
    for k, ((name, ids, faces), role, Vp) in enumerate(zip(specs, roles, verts, strict=True)):
        texcoords, texture = _part_texture(obj, face_sets[k], images, name, notes)
        local = np.full(len(V), -1, dtype=np.int64)
        local[ids] = np.arange(len(ids))
        Fp = local[faces]
        colors = _colors([obj.colors[i] for i in ids], name, notes)
        pivot = color = None
        if name in meta:
            f, line = meta[name]
            if "pivot" in f:
                pivot = _meta_float3(path, line, f["pivot"], "pivot")
            if "color" in f:
                color = tuple(_meta_float3(path, line, f["color"], "color"))
            if f.get("texture") and texcoords is not None:  # written by write_obj
                texture = f["texture"]
            follows = f.get("follows") or None
        else:
            follows = None
        try:
            parts.append(Part(name, Vp, Fp, role=role, pivot=pivot, color=color,
                              vertex_colors=colors, texcoords=texcoords, texture=texture,
                              follows=follows))
        except ModelError as e:
            raise ParseError(path, None, "a consistent part", str(e)) from None
    units = obj.meta_model.get("units", "unknown")
    if units not in ("mm", "cm", "m", "unknown"):
        raise ParseError(path, obj.meta_model_line, "model units mm, cm, m or unknown in the "
                         "metadata", units)
    name = obj.meta_model.get("name", path.stem)
    return FaceModel(parts, {}, name=name, units=units,
                     provenance=Provenance(str(path), "obj", tuple(notes)))


def read_obj(path: str | PathLike[str]) -> FaceModel:
    """Read a Wavefront OBJ file (rules in the module docstring).

    Parameters
    ----------
    path
        The ``.obj`` file.

    Returns
    -------
    FaceModel
        Parts in model units (whatever the file uses; ``units`` is
        ``"unknown"`` unless the workbench metadata says), no feature points.

    Raises
    ------
    ParseError
        Malformed or out-of-range content, with the line.
    """
    path = Path(path)
    return _build_obj(path, _parse_obj(path))


# -- PLY / STL: common -------------------------------------------------------


def _read_bytes(path: Path) -> bytes:
    return read_bytes(path)  # a regular file only: /dev/zero would never end


def _mesh_model(path: Path, fmt: str, V: np.ndarray, F: np.ndarray,
                colors: np.ndarray | None, notes: list[str]) -> FaceModel:
    try:
        part = Part(_DEFAULT_NAME, V, F, role="skin", vertex_colors=colors)
    except ModelError as e:  # checked above; this names the file if a check was missed
        raise ParseError(path, None, "a consistent mesh", str(e)) from None
    return FaceModel([part], {}, name=path.stem,
                     provenance=Provenance(str(path), fmt, tuple(notes)))


# -- PLY ---------------------------------------------------------------------

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_PLY_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_PLY_STRUCT = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I",
               "f4": "f", "f8": "d"}
_PLY_FACE_LISTS = ("vertex_indices", "vertex_index")
_PLY_PROPERTY = ("'property TYPE NAME' or 'property list LENGTH_TYPE TYPE NAME' (types char, "
                 "uchar, short, ushort, int, uint, float, double)")
_PLY_NOT_NUMBER = re.compile(r"[^\s0-9.eE+-]")


@dataclass
class _PlyProperty:
    name: str
    dtype: str  # numpy type code of the value(s)
    length: str | None  # numpy type code of a list's length; None for a scalar
    line: int
    type: str  # the value type as the header names it


@dataclass
class _PlyElement:
    name: str
    count: int
    line: int
    props: list[_PlyProperty] = field(default_factory=list)


@dataclass
class _PlyBody:
    """One element's records: scalar columns, lists as (lengths, values), record lines."""

    scalars: dict[str, np.ndarray]
    lists: dict[str, tuple[np.ndarray, np.ndarray]]
    lines: np.ndarray | None  # 1-based line of each record; ASCII only


def _ply_header(path: Path, data: bytes) -> tuple[str, list[_PlyElement], int, int]:
    """(format, elements, byte offset of the body, number of header lines)."""
    if not data:
        raise ParseError(path, None, "a PLY file ('ply' on the first line)", "an empty file")
    fmt: str | None = None
    elements: list[_PlyElement] = []
    pos = line = 0
    while True:
        if pos >= len(data):
            raise ParseError(path, line, "'end_header' closing the PLY header", "end of file")
        end = data.find(b"\n", pos)
        end = len(data) if end < 0 else end
        text = data[pos:end].rstrip(b"\r").decode("utf-8", "replace")
        pos, line = end + 1, line + 1
        words = text.split()
        if line == 1:
            if text.strip() != "ply":
                raise ParseError(path, 1, "'ply' on the first line (a PLY file)",
                                 text.strip()[:40] or "an empty line")
            continue
        if not words or words[0] in ("comment", "obj_info"):
            continue
        kw = words[0]
        if kw == "format":
            if fmt is not None:
                raise ParseError(path, line, "one 'format' line", text)
            if len(words) != 3 or words[1] not in _PLY_FORMATS:
                raise ParseError(path, line, "'format ascii|binary_little_endian|"
                                 "binary_big_endian 1.0'", text)
            if words[2] not in ("1.0", "1"):
                raise ParseError(path, line, "PLY format version 1.0", words[2])
            fmt = words[1]
        elif kw == "element":
            if fmt is None:
                raise ParseError(path, line, "the 'format' line before the elements", text)
            if len(words) != 3 or not (words[2].isascii() and words[2].isdigit()
                                       and len(words[2]) < 19):
                raise ParseError(path, line, "'element NAME COUNT' with a count of 0 or more",
                                 text)
            if any(e.name == words[1] for e in elements):
                raise ParseError(path, line, f"element {words[1]!r} declared once", text)
            elements.append(_PlyElement(words[1], int(words[2]), line))
        elif kw == "property":
            if not elements:
                raise ParseError(path, line, "an 'element' line before its properties", text)
            if len(words) == 3 and words[1] in _PLY_TYPES:
                prop = _PlyProperty(words[2], _PLY_TYPES[words[1]], None, line, words[1])
            elif (len(words) == 5 and words[1] == "list" and words[2] in _PLY_TYPES
                  and words[3] in _PLY_TYPES):
                if _PLY_TYPES[words[2]][0] == "f":
                    raise ParseError(path, line, "an integer type for a list length", words[2])
                prop = _PlyProperty(words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]], line,
                                    words[3])
            else:
                raise ParseError(path, line, _PLY_PROPERTY, text)
            e = elements[-1]
            if any(p.name == prop.name for p in e.props):
                raise ParseError(path, line, f"each property of element {e.name!r} once",
                                 prop.name)
            e.props.append(prop)
        elif kw == "end_header":
            if fmt is None:
                raise ParseError(path, line, "a 'format' line before 'end_header'", text)
            return fmt, elements, pos, line
        else:
            raise ParseError(path, line, "a PLY header line (format, comment, obj_info, "
                             "element, property or end_header)", text)


def _ply_short(path: Path, e: _PlyElement, got: str) -> ParseError:
    return ParseError(path, e.line, f"{e.count} {e.name!r} records as this line says", got)


def _ply_numbers(tokens: list[str], dtype: str) -> tuple[np.ndarray | None, int]:
    """ASCII tokens as numbers of PLY type ``dtype``, or (None, index of the first bad one)."""
    integer = dtype[0] != "f"
    kind = np.int64 if integer else np.float64
    if tokens and not _PLY_NOT_NUMBER.search(" ".join(tokens)):
        try:
            return np.array(tokens).astype(kind), -1
        except (ValueError, OverflowError):
            pass
    for j, t in enumerate(tokens):  # the slow path finds the culprit (or allows nan/inf)
        if integer:
            if not (_INT.fullmatch(t) and abs(int(t)) < 2**63):
                return None, j
        elif not (FLOAT.fullmatch(t) or NONFINITE.fullmatch(t)):
            return None, j
    return np.array(tokens, dtype=kind), -1


def _ply_table(e: _PlyElement, chunk: list[tuple[int, str]],
               lines: np.ndarray) -> _PlyBody | None:
    """Fast path: the element as one numeric table (plain numbers, the same list lengths in
    every record, integers where the type says); None when it is not, and the token by
    token reader then finds the problem and its line."""
    if not chunk:
        return None
    block = "\n".join(s for _, s in chunk)
    if _PLY_NOT_NUMBER.search(block):
        return None
    try:
        A = np.loadtxt(io.StringIO(block), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    body = _PlyBody({}, {}, lines)
    j = 0
    for p in e.props:
        if j >= A.shape[1]:
            return None
        if p.length is None:
            col = A[:, j]
            j += 1
        else:
            c = A[0, j]
            if not (c >= 0 and c == int(c) and (A[:, j] == c).all()):
                return None
            c = int(c)
            col = A[:, j + 1:j + 1 + c].ravel()
            j += 1 + c
        if p.dtype[0] != "f":
            if not (np.abs(col) < 2**53).all() or (col != np.round(col)).any():
                return None
            col = col.astype(np.int64)
        if p.length is None:
            body.scalars[p.name] = col
        else:
            body.lists[p.name] = (np.full(len(A), c, dtype=np.int64), col)
    return body if j == A.shape[1] else None


def _ply_ascii_element(path: Path, e: _PlyElement, chunk: list[tuple[int, str]]) -> _PlyBody:
    lines = np.array([ln for ln, _ in chunk], dtype=np.int64)
    fast = _ply_table(e, chunk, lines)
    if fast is not None:
        return fast
    rows = [s.split() for _, s in chunk]
    what = {p.name: f"property {p.name!r} of element {e.name!r}" for p in e.props}
    scal_tok: dict[str, list[str]] = {p.name: [] for p in e.props if p.length is None}
    list_tok: dict[str, list[str]] = {p.name: [] for p in e.props if p.length is not None}
    lens: dict[str, list[int]] = {p.name: [] for p in e.props if p.length is not None}
    if not list_tok:  # a table of scalars: the width check alone, then columns at once
        width = len(e.props)
        for (ln, s), t in zip(chunk, rows, strict=True):
            if len(t) != width:
                raise ParseError(path, ln, f"{width} values in a {e.name!r} record ("
                                 + " ".join(p.name for p in e.props) + ")", s.strip())
        for i, p in enumerate(e.props):
            scal_tok[p.name] = [t[i] for t in rows]
    else:
        for (ln, _), t in zip(chunk, rows, strict=True):
            i = 0
            for p in e.props:
                if i >= len(t):
                    raise ParseError(path, ln, f"a value for {what[p.name]}", "end of line")
                if p.length is None:
                    scal_tok[p.name].append(t[i])
                    i += 1
                    continue
                if not (t[i].isascii() and t[i].isdigit() and len(t[i]) < 19):
                    raise ParseError(path, ln, f"the length of list {what[p.name]} (an "
                                     "integer, 0 or more)", t[i])
                c = int(t[i])
                if i + 1 + c > len(t):
                    raise ParseError(path, ln, f"{c} values in list {what[p.name]} as its "
                                     "length says", f"{len(t) - i - 1}")
                lens[p.name].append(c)
                list_tok[p.name].extend(t[i + 1:i + 1 + c])
                i += 1 + c
            if i != len(t):
                raise ParseError(path, ln, f"the end of the {e.name!r} record after its "
                                 "properties", " ".join(t[i:]))
    body = _PlyBody({}, {}, lines)
    for p in e.props:
        a_number = "a number" if p.dtype[0] == "f" else "an integer"
        if p.length is None:
            arr, bad = _ply_numbers(scal_tok[p.name], p.dtype)
            if arr is None:
                raise ParseError(path, int(lines[bad]), f"{a_number} for {what[p.name]}",
                                 scal_tok[p.name][bad])
            body.scalars[p.name] = arr
        else:
            L = np.array(lens[p.name], dtype=np.int64)
            arr, bad = _ply_numbers(list_tok[p.name], p.dtype)
            if arr is None:
                k = int(np.searchsorted(np.cumsum(L), bad, side="right"))
                raise ParseError(path, int(lines[k]), f"{a_number} in list {what[p.name]}",
                                 list_tok[p.name][bad])
            body.lists[p.name] = (L, arr)
    return body


def _ply_ascii(path: Path, body: bytes, first_line: int,
               elements: list[_PlyElement]) -> dict[str, _PlyBody]:
    # records are read one per line, as every PLY writer puts them
    text = body.decode("utf-8", "replace")  # anything not ASCII fails as a number, with its line
    rows = [(i, s) for i, s in enumerate(text.split("\n"), start=first_line) if s.strip()]
    out: dict[str, _PlyBody] = {}
    k = 0
    for e in elements:
        chunk = rows[k:k + e.count]
        if len(chunk) < e.count:
            raise _ply_short(path, e, f"{len(chunk)} before the end of the file")
        k += e.count
        out[e.name] = _ply_ascii_element(path, e, chunk)
    if k < len(rows):
        ln, s = rows[k]
        raise ParseError(path, ln, "the end of the file after the records the header declares",
                         s.strip())
    return out


def _ply_binary_element(path: Path, data: bytes, offset: int, order: str,
                        e: _PlyElement) -> tuple[_PlyBody, int]:
    body = _PlyBody({}, {}, None)
    # Fast path: one structured read, with list lengths taken from the first record
    # (all 3 in a triangle mesh); used only when every record has those lengths.
    fields: list[tuple] = []
    pos = offset
    for p in e.props:
        size = np.dtype(p.dtype).itemsize
        if p.length is None:
            fields.append((p.name, order + p.dtype))
            pos += size
            continue
        ldt = np.dtype(order + p.length)
        if pos + ldt.itemsize > len(data):
            raise _ply_short(path, e, "the end of the file inside them")
        c = max(int(np.frombuffer(data, ldt, 1, pos)[0]), 0)
        fields += [("#" + p.name, ldt), (p.name, order + p.dtype, (c,))]
        pos += ldt.itemsize + c * size
    dt = np.dtype(fields)
    end = offset + e.count * dt.itemsize
    if e.count == 0 or end <= len(data):
        rec = np.frombuffer(data, dt, e.count, offset)
        lists = [p for p in e.props if p.length is not None]
        if all((rec["#" + p.name] == dt[p.name].shape[0]).all() for p in lists):
            for p in e.props:
                if p.length is None:
                    body.scalars[p.name] = rec[p.name].astype(p.dtype)
                else:
                    L = np.full(e.count, dt[p.name].shape[0], dtype=np.int64)
                    body.lists[p.name] = (L, rec[p.name].reshape(-1).astype(p.dtype))
            return body, end
    # lists of varying lengths: record by record
    scal: dict[str, list] = {p.name: [] for p in e.props if p.length is None}
    vals: dict[str, list] = {p.name: [] for p in e.props if p.length is not None}
    lens: dict[str, list[int]] = {p.name: [] for p in e.props if p.length is not None}
    pos = offset
    try:
        for k in range(e.count):
            for p in e.props:
                code = order + _PLY_STRUCT[p.dtype]
                if p.length is None:
                    scal[p.name].append(struct.unpack_from(code, data, pos)[0])
                    pos += struct.calcsize(code)
                    continue
                lcode = order + _PLY_STRUCT[p.length]
                (c,) = struct.unpack_from(lcode, data, pos)
                if c < 0:
                    raise ParseError(path, None, f"a list length of 0 or more in {e.name!r} "
                                     f"record {k}, property {p.name!r}", str(c))
                pos += struct.calcsize(lcode)
                vals[p.name].extend(struct.unpack_from(f"{order}{c}{_PLY_STRUCT[p.dtype]}",
                                                       data, pos))
                pos += c * struct.calcsize(code)
                lens[p.name].append(c)
    except struct.error:
        raise _ply_short(path, e, "the end of the file inside them") from None
    for p in e.props:
        if p.length is None:
            body.scalars[p.name] = np.array(scal[p.name], dtype=p.dtype)
        else:
            body.lists[p.name] = (np.array(lens[p.name], dtype=np.int64),
                                  np.array(vals[p.name], dtype=p.dtype))
    return body, pos


def _ply_binary(path: Path, data: bytes, offset: int, order: str,
                elements: list[_PlyElement]) -> dict[str, _PlyBody]:
    out: dict[str, _PlyBody] = {}
    for e in elements:
        out[e.name], offset = _ply_binary_element(path, data, offset, order, e)
    if offset != len(data):
        raise ParseError(path, None, "the end of the file after the records the header declares",
                         f"{len(data) - offset} more bytes")
    return out


def _ply_triangles(V: np.ndarray, lengths: np.ndarray, idx: np.ndarray,
                   notes: list[str]) -> np.ndarray:
    """Triangles of the PLY faces (validated index lists), by the VRML reader's polygon rules."""

    stats = PolyStats()
    # as a VRML coordIndex: each polygon followed by -1
    F = triangulate(np.insert(idx, np.cumsum(lengths), -1), V, stats)
    if stats.degenerate:
        notes.append(f"dropped {stats.degenerate} degenerate face(s) (fewer than 3 distinct "
                     "vertices)")
    if stats.fanned or stats.clipped:
        msg = (f"triangulated {stats.fanned} convex polygon(s) as fans and {stats.clipped} "
               "non-convex one(s) by ear clipping")
        if stats.self_intersecting:
            msg += f" ({stats.self_intersecting} self-intersecting, fanned)"
        notes.append(msg)
    return F


def _read_ply(path: Path) -> FaceModel:
    data = _read_bytes(path)
    fmt, elements, offset, n_header = _ply_header(path, data)
    by_name = {e.name: e for e in elements}
    ve = by_name.get("vertex")
    if ve is None:
        raise ParseError(path, None, "an 'element vertex' line in the PLY header")
    scalar = {p.name: p for p in ve.props if p.length is None}
    missing = [a for a in "xyz" if a not in scalar]
    if missing:
        raise ParseError(path, ve.line, "properties x, y and z of element 'vertex'",
                         "no " + ", ".join(missing))
    fe = by_name.get("face")
    fprop = None
    if fe is not None:
        fprop = next((p for p in fe.props if p.length is not None and p.name in _PLY_FACE_LISTS),
                     None)
        if fprop is None:
            raise ParseError(path, fe.line, "a list property 'vertex_indices' in element 'face'")
        if fprop.dtype[0] == "f":
            raise ParseError(path, fprop.line, "an integer type for the face's vertex indices",
                             fprop.type)
    if fmt == "ascii":
        body = _ply_ascii(path, data[offset:], n_header + 1, elements)
    else:
        body = _ply_binary(path, data, offset, _PLY_FORMATS[fmt], elements)
    if ve.count == 0:
        raise ParseError(path, ve.line, "at least one vertex", "element vertex 0")
    vb = body["vertex"]
    V = np.column_stack([vb.scalars[a] for a in "xyz"]).astype(np.float64)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ParseError(path, None if vb.lines is None else int(vb.lines[k]),
                         f"finite x, y, z coordinates of vertex {k}",
                         " ".join(str(c) for c in V[k]))
    if fe is None or fe.count == 0:
        raise ParseError(path, None if fe is None else fe.line, "at least one face",
                         f"{len(V)} vertices and no faces")
    fb = body["face"]
    L, idx = fb.lists[fprop.name]
    idx = idx.astype(np.int64)

    def face_line(k: int) -> int | None:
        return None if fb.lines is None else int(fb.lines[k])

    few = np.flatnonzero(L < 3)
    if few.size:
        k = int(few[0])
        raise ParseError(path, face_line(k), f"at least 3 vertex indices in face {k}",
                         str(int(L[k])))
    out = np.flatnonzero((idx < 0) | (idx >= len(V)))
    if out.size:
        k = int(np.searchsorted(np.cumsum(L), out[0], side="right"))
        raise ParseError(path, face_line(k), f"vertex indices in 0..{len(V) - 1} in face {k} "
                         f"(the file has {len(V)} vertices)", str(int(idx[out[0]])))
    notes: list[str] = []
    F = _ply_triangles(V, L, idx, notes)
    if len(F) == 0:
        raise ParseError(path, fe.line, "at least one face with 3 distinct vertices",
                         f"{fe.count} degenerate faces")
    colors = None
    if all(c in scalar for c in ("red", "green", "blue")):
        C = np.column_stack([vb.scalars[c] for c in ("red", "green", "blue")]).astype(np.float64)
        if scalar["red"].dtype == "u1":
            colors = C / 255.0
        else:
            colors = _color_scale(C, _DEFAULT_NAME, notes)
    others = [f"{e.name} x{e.count}" for e in elements if e.name not in ("vertex", "face")]
    if others:
        notes.append("PLY elements ignored: " + ", ".join(others))
    return _mesh_model(path, "ply", V, F, colors, notes)


# -- STL ---------------------------------------------------------------------

_STL_EXPECT = {
    "file": "'solid NAME' or the end of the file",
    "solid": "'facet normal nx ny nz' or 'endsolid'",
    "facet": "'outer loop'",
    "loop": "'vertex x y z' or 'endloop'",
    "endloop": "'endfacet'",
}


# the 21 words of one facet; None where a number goes
_STL_FACET = ("facet", "normal", None, None, None, "outer", "loop",
              *(("vertex", None, None, None) * 3), "endloop", "endfacet")
_STL_WORDS = [k for k, w in enumerate(_STL_FACET) if w is not None]
_STL_VERTEX = [k for k, w in enumerate(_STL_FACET) if w is None and k > 4]


def _stl_ascii_table(text: str) -> np.ndarray | None:
    """Fast path: one solid of facets in lower-case words with plain numbers; None when
    it is not (the line by line reader then finds the problem and its line)."""
    head, _, rest = text.partition("\n")
    rest = rest.rstrip()
    cut = rest.rfind("\n") + 1
    if head.split()[:1] != ["solid"] or rest[cut:].split()[:1] != ["endsolid"]:
        return None
    words = rest[:cut].split()
    n = len(_STL_FACET)
    if not words or len(words) % n:
        return None
    if any(set(words[k::n]) != {_STL_FACET[k]} for k in _STL_WORDS):
        return None
    cols = [words[k::n] for k in _STL_VERTEX]
    if any(_PLY_NOT_NUMBER.search(" ".join(c)) for c in cols):
        return None
    try:
        return np.column_stack([np.array(c, dtype=np.float64) for c in cols]).reshape(-1, 3, 3)
    except ValueError:
        return None


def _stl_ascii(path: Path, data: bytes) -> np.ndarray:
    """(m, 3, 3) triangle corners of an ASCII STL (several solids allowed)."""
    fast = _stl_ascii_table(data.decode("utf-8", "replace"))
    if fast is not None:
        return fast
    corners: list[tuple[float, ...]] = []
    state, opened, n_loop, last = "file", 0, 0, 0
    for line, raw in enumerate(data.decode("utf-8", "replace").split("\n"), start=1):
        t = raw.split()
        if not t:
            continue
        last = line
        kw = t[0].lower()
        if state == "loop" and kw == "vertex":
            if len(t) != 4:
                raise ParseError(path, line, "'vertex x y z' (3 numbers)", raw.strip())
            corners.append(tuple(_float(path, line, s, "an STL vertex") for s in t[1:]))
            n_loop += 1
        elif state == "solid" and kw == "facet" and len(t) >= 2 and t[1].lower() == "normal":
            state = "facet"
        elif state == "facet" and kw == "outer" and len(t) == 2 and t[1].lower() == "loop":
            state, n_loop = "loop", 0
        elif state == "loop" and kw == "endloop":
            if n_loop != 3:
                raise ParseError(path, line, "3 vertices in a facet (a triangle)",
                                 f"{n_loop} vertices")
            state = "endloop"
        elif state == "endloop" and kw == "endfacet":
            state = "solid"
        elif state == "file" and kw == "solid":
            state, opened = "solid", line
        elif state == "solid" and kw == "endsolid":
            state = "file"
        else:
            raise ParseError(path, line, _STL_EXPECT[state], raw.strip())
    if state != "file":
        raise ParseError(path, last, f"'endsolid' closing the solid opened at line {opened}",
                         "end of file")
    return np.array(corners, dtype=np.float64).reshape(-1, 3, 3)


def _read_stl(path: Path) -> FaceModel:
    data = _read_bytes(path)
    n = int.from_bytes(data[80:84], "little") if len(data) >= 84 else -1
    if n >= 0 and len(data) == 84 + 50 * n:  # binary (its 80-byte header may say "solid")
        rec = np.frombuffer(data, np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)),
                                            ("attr", "<u2")]), n, 84)
        T = rec["v"].astype(np.float64)
        bad = ~np.isfinite(T).all(axis=(1, 2))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ParseError(path, None, f"finite vertex coordinates in triangle {k}",
                             " ".join(str(c) for c in T[k].ravel()))
    elif data[:1024].lstrip()[:5].lower() == b"solid" and b"\0" not in data:
        T = _stl_ascii(path, data)
    else:
        found = "an empty file" if not data else f"{len(data)} bytes"
        if n >= 0:
            found += f", not 84 + 50 x {n}"
        raise ParseError(path, None, "an ASCII STL ('solid' first) or a binary STL (84 bytes "
                         "and 50 per triangle)", found)
    if len(T) == 0:
        raise ParseError(path, None, "at least one triangle", "no faces")
    V = T.reshape(-1, 3)
    # every triangle has its own corners: merge equal ones, in order of first appearance
    _, first, inverse = np.unique(V, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    F = rank[inverse.reshape(-1)].reshape(-1, 3)
    notes = [f"STL triangle corners with equal coordinates merged: {len(V)} corners -> "
             f"{len(order)} vertices"]
    return _mesh_model(path, "stl", V[first[order]], F, None, notes)


def read_mesh(path: str | PathLike[str]) -> FaceModel:
    """Read an OBJ, PLY or STL mesh by its extension.

    Parameters
    ----------
    path
        ``.obj``, ``.ply`` or ``.stl`` (each with its own parser, raw vertex
        numbering; STL corners merged).

    Returns
    -------
    FaceModel
        Without feature points; units ``"unknown"`` unless an OBJ carries the
        workbench metadata.

    Raises
    ------
    ParseError
        A malformed file, a mesh without faces, non-finite coordinates, face
        indices out of range; with the line where the format has lines.
    WorkbenchError
        A missing file, or an extension other than these three.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".obj":
        return read_obj(path)
    if ext == ".ply":
        return _read_ply(path)
    if ext == ".stl":
        return _read_stl(path)
    raise WorkbenchError(f"{path}: not an .obj, .ply or .stl file")


# -- writing -----------------------------------------------------------------


def _enc(s: str) -> str:
    return quote(s, safe="")


def _f(x: float) -> str:
    return repr(float(x))


def write_obj(model: FaceModel, path: str | PathLike[str]) -> None:
    """Write a model as OBJ, one ``o`` block per part, atomically.

    Parameters
    ----------
    model
        Parts are written in order; vertices with :func:`repr` floats (model
        units), vertex colours as ``v x y z r g b``, texture coordinates as one
        ``vt`` per triangle corner (faces ``v/vt``), roles, pivots, colours,
        texture image paths, ``follows``, the model name and units in
        ``facewb-meta`` comments.
    path
        Destination ``.obj``.

    Notes
    -----
    Output is byte-deterministic and :func:`read_obj` reads it back exactly
    (names, order, vertices bit for bit, faces, roles, pivots, colours,
    units). Feature points are not part of the OBJ.
    """
    for p in model.parts.values():
        if not p.name or p.name != p.name.strip() or any(c in p.name for c in "\r\n\0"):
            raise ModelError(f"part name {p.name!r} cannot be written as an OBJ group name")
    lines = [
        "# Wavefront OBJ written by mpeg4-face-workbench",
        f"# {META_TAG} {_META_FORMAT}",
        f"# {META_TAG} model name={_enc(model.name)} units={_enc(model.units)}",
    ]
    for p in model.parts.values():
        entry = f"# {META_TAG} part name={_enc(p.name)} role={p.role} pivot=" + ",".join(
            _f(c) for c in p.pivot)
        if p.color is not None:
            entry += " color=" + ",".join(_f(c) for c in p.color)
        if p.texture is not None:
            entry += f" texture={_enc(p.texture)}"
        if p.follows is not None:
            entry += f" follows={p.follows}"
        lines.append(entry)
    base = 1
    base_vt = 1
    for p in model.parts.values():
        lines.append(f"o {p.name}")
        if p.vertex_colors is not None:
            lines.extend(f"v {_f(a)} {_f(b)} {_f(c)} {_f(r)} {_f(g)} {_f(bl)}"
                         for (a, b, c), (r, g, bl) in zip(p.vertices.tolist(),
                                                          p.vertex_colors.tolist(),
                                                          strict=True))
        else:
            lines.extend(f"v {_f(a)} {_f(b)} {_f(c)}" for a, b, c in p.vertices.tolist())
        if p.texcoords is None:
            lines.extend(f"f {a + base} {b + base} {c + base}" for a, b, c in p.faces.tolist())
        else:  # one vt per triangle corner, in face order (exact, seams kept)
            lines.extend(f"vt {_f(u)} {_f(v)}" for u, v in p.texcoords.reshape(-1, 2).tolist())
            lines.extend(
                f"f {a + base}/{3 * k + base_vt} {b + base}/{3 * k + 1 + base_vt} "
                f"{c + base}/{3 * k + 2 + base_vt}" for k, (a, b, c) in enumerate(p.faces.tolist()))
            base_vt += 3 * p.n_faces
        base += p.n_vertices
    with atomic_write(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
