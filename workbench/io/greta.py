"""Greta (C++ Greta, SEMAINE) head meshes and their feature-point files.

Mesh: ``*.vtx``, DETAILER text
------------------------------
The lines that matter are::

    mesh tri 9138 co 4631 vn 4631 tm 0
      tri 0 obj 1 eb -1 co 10 9 8 vn 10 9 8 tm -1 -1 -1
      coord 0 (-46.666672, 46.666729, 49.999939)
      vnormal 0 (-0.99439, -0.06961,  0.07964)

``co a b c`` of a ``tri`` line are 0-based indices into the ``coord`` list.
The header counts are checked against the lines (``vnormal`` lines are
counted, not kept; everything else - viewport, lighting, photometry - is
skipped). The result is one skin part named ``head`` whose vertex ``i`` is
``coord i``: the raw numbering that Greta's feature-point files use.

Coordinates no triangle uses are *kept where they are*, so that numbering
stays raw; a provenance note lists them. Greta's own head has eight: coords
0-7, a cube of side 100 around the head (DETAILER's bounding box). They
enlarge :attr:`~workbench.model.FaceModel.bounds` (the head itself is about
40 x 52 x 49 units); clean-up's removal of unreferenced vertices drops them.

Feature points: ``*_FDPs.txt``
------------------------------
A header ``#START`` / ``GROUP g n`` (n points in group g) / ``END``, then per
group a ``#GROUP g`` line and n lines ``x y z #v`` for points g.1 ... g.n.
Greta's reader (``FDPdata::ReadFaceFDPs``) takes vertex ``v``'s position and
ignores x y z, except for ``#-1``, which means "no vertex: the point is at
x y z". This module does the same and records the differences:

- ``#-1``: a free point at x y z.
- ``#v``: bound to vertex v of the model's skin. When x y z is not the
  vertex's position (beyond 1e-6 of the model size), the point gets the flag
  ``"snapped"`` and the distance goes into a provenance note of
  :func:`read_greta` (marked when larger than
  :data:`~workbench.io.points.SNAP_TOLERANCE` of the model size; Greta's own
  file has groups 8-10 with coordinates that belong to other lines, up to 35
  units off). No warning: the file format says the vertex wins.
  ``0 0 0`` is Greta's "not filled in": no flag for those.
- ``0 0 0 #v`` where v is already used by an earlier point of the file is a
  filler line (Greta's own head file lists vertex 2159, the nose tip, for all
  of 9.3 ... 9.15): the point is left undefined and a note says so, instead
  of putting twelve feature points on one vertex.
- Numbers may be separated by commas (group 6 of Greta's file); Greta's
  ``sscanf`` misreads those lines, this reader reads what the file says.

:func:`read_greta` looks for the feature-point file in the mesh's folder: the
only ``*FDPs.txt`` there, or the one whose name starts like the mesh's
(``greta_vertices.vtx`` -> ``greta_FDPs.txt``).
"""

from __future__ import annotations

import math
import re
from os import PathLike
from pathlib import Path

import numpy as np

from workbench.errors import FeaturePointError, ParseError
from workbench.io.points import SNAP_TOLERANCE
from workbench.io.text import NUMBER, read_bytes
from workbench.model import FaceModel, FeaturePoint, Part, Provenance, fp_sort_key
from workbench.mpeg4 import FEATURE_POINT_GROUP_SIZES

__all__ = ["read_greta", "read_greta_points", "find_greta_points"]

# NUMBER matches a number one way only and _SEP a separator one way only, so a
# bad line costs linear time, not a backtracking search over digit splits.
_NUM = NUMBER
_SEP = r"(?:\s*,\s*|\s+)"
# integers of at most 18 digits: int() refuses texts over 4300 digits
_HEADER = re.compile(r"mesh\s+tri\s+(\d{1,18})\s+co\s+(\d{1,18})(?:\s+vn\s+(\d{1,18}))?\b")
_TOK = r"\s*([^,()\s]+)\s*"
_COORD = re.compile(rf"coord\s+(\d{{1,18}})\s*\({_TOK},{_TOK},{_TOK}\)\s*$")
_TRI = re.compile(
    r"tri\s+(\d{1,18})\s+.*?\bco\s+(-?\d{1,18})\s+(-?\d{1,18})\s+(-?\d{1,18})\b")
_FDP_LINE = re.compile(rf"({_NUM}){_SEP}({_NUM}){_SEP}({_NUM})\s*#\s*(-?\d{{1,18}})\s*$")
_PART = "head"
# a stated position within this fraction of the model size counts as on the vertex
_SAME = 1e-6


def _lines(path: Path) -> list[str]:
    return read_bytes(path).decode("latin-1").splitlines()


# -- mesh --------------------------------------------------------------------


def _parse_vtx(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    header: tuple[int, int, int | None, int] | None = None
    coords: dict[int, tuple[float, float, float]] = {}
    coord_line: dict[int, int] = {}
    tris: dict[int, tuple[int, int, int]] = {}
    tri_line: dict[int, int] = {}
    n_normals = 0
    for ln, raw in enumerate(_lines(path), start=1):
        s = raw.strip()
        word = s.split(" ", 1)[0]
        if word == "mesh":
            m = _HEADER.match(s)
            if not m:
                raise ParseError(path, ln, "'mesh tri N co M vn K'", s)
            header = (int(m.group(1)), int(m.group(2)),
                      None if m.group(3) is None else int(m.group(3)), ln)
        elif word == "coord":
            m = _COORD.match(s)
            if not m:
                raise ParseError(path, ln, "'coord i (x, y, z)' with three numbers", s)
            i = int(m.group(1))
            toks = [m.group(k) for k in (2, 3, 4)]
            bad = next((t for t in toks if not re.fullmatch(_NUM, t)), None)
            if bad is not None:
                finite = re.fullmatch(r"[+-]?(?:nan|inf|infinity)", bad, re.I) is None
                raise ParseError(path, ln, "a number" if finite else "a finite number", bad)
            xyz = tuple(float(t) for t in toks)
            if not all(math.isfinite(c) for c in xyz):  # overflow such as 1e999
                raise ParseError(path, ln, "a finite number", s)
            if i in coords:
                raise ParseError(path, ln, f"coord {i} once (first at line {coord_line[i]})", s)
            coords[i], coord_line[i] = xyz, ln
        elif word == "tri":
            m = _TRI.match(s)
            if not m:
                raise ParseError(path, ln, "'tri i ... co a b c ...'", s)
            i = int(m.group(1))
            if i in tris:
                raise ParseError(path, ln, f"tri {i} once (first at line {tri_line[i]})", s)
            tris[i] = (int(m.group(2)), int(m.group(3)), int(m.group(4)))
            tri_line[i] = ln
        elif word == "vnormal":
            n_normals += 1
    if header is None:
        raise ParseError(path, None, "a 'mesh tri N co M' line (Greta DETAILER .vtx)")
    n_tri, n_co, n_vn, hline = header
    if len(coords) != n_co or sorted(coords) != list(range(n_co)):
        missing = next((i for i in range(n_co) if i not in coords), None)
        raise ParseError(path, hline, f"coords 0..{n_co - 1} as the header says",
                         f"{len(coords)} coord lines" + ("" if missing is None
                                                         else f", coord {missing} missing"))
    if len(tris) != n_tri or sorted(tris) != list(range(n_tri)):
        raise ParseError(path, hline, f"tris 0..{n_tri - 1} as the header says",
                         f"{len(tris)} tri lines")
    if n_vn is not None and n_normals != n_vn:
        raise ParseError(path, hline, f"{n_vn} vnormal lines as the header says",
                         str(n_normals))
    for i in range(n_tri):
        bad = [v for v in tris[i] if not 0 <= v < n_co]
        if bad:
            raise ParseError(path, tri_line[i], f"coord indices in 0..{n_co - 1}", str(bad[0]))
    V = np.array([coords[i] for i in range(n_co)], dtype=np.float64)
    F = np.array([tris[i] for i in range(n_tri)], dtype=np.int64).reshape(-1, 3)
    notes: list[str] = []
    used = np.zeros(n_co, dtype=bool)
    used[F.ravel()] = True
    unused = np.flatnonzero(~used)
    if len(unused):
        shown = ", ".join(map(str, unused[:12])) + (" ..." if len(unused) > 12 else "")
        notes.append(f"{len(unused)} coords used by no triangle kept in place to keep the raw "
                     f"numbering: {shown}")
    return V, F, notes


def find_greta_points(mesh_path: str | PathLike[str]) -> Path | None:
    """The Greta feature-point file beside a ``.vtx`` mesh, or ``None``.

    The only ``*FDPs.txt`` (any case) in the folder, else the one whose name
    starts with the part of the mesh's name before its first ``_``.
    """
    mesh_path = Path(mesh_path)
    cands = sorted(p for p in mesh_path.parent.iterdir()
                   if p.is_file() and p.name.lower().endswith("fdps.txt"))
    if len(cands) == 1:
        return cands[0]
    prefix = mesh_path.stem.split("_", 1)[0].lower()
    named = [p for p in cands if p.name.lower().startswith(prefix)]
    return named[0] if len(named) == 1 else None


def read_greta(path: str | PathLike[str]) -> FaceModel:
    """Read a Greta DETAILER ``.vtx`` head and, if present, its feature points.

    Parameters
    ----------
    path
        The ``.vtx`` file.

    Returns
    -------
    FaceModel
        One skin part ``head`` in raw coord numbering (units unknown: Greta
        units), with the feature points of the ``*FDPs.txt`` found beside it
        (:func:`find_greta_points`); notes record unused coords and every
        point whose stated position was off its vertex.

    Raises
    ------
    ParseError
        Malformed lines, counts that contradict the header, indices out of
        range (file and line named); also from the feature-point file.
    FeaturePointError
        From the feature-point file (see :func:`read_greta_points`).
    """
    path = Path(path)
    V, F, notes = _parse_vtx(path)
    model = FaceModel([Part(_PART, V, F, role="skin")], {}, name=path.stem,
                      provenance=Provenance(str(path), "greta-vtx", tuple(notes)))
    fdp = find_greta_points(path)
    if fdp is None:
        return model.replace(provenance=model.provenance.with_note(
            "no *FDPs.txt beside the mesh: no feature points"))
    points, fnotes = _greta_points(fdp, model)
    prov = model.provenance.with_note(f"feature points from {fdp.name}")
    for n in fnotes:
        prov = prov.with_note(n)
    return model.replace(feature_points=points, provenance=prov)


# -- feature points ----------------------------------------------------------


def _greta_points(path: Path, model: FaceModel) -> tuple[dict[str, FeaturePoint], list[str]]:
    lines = _lines(path)
    sizes: dict[int, int] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "#START":
        if lines[i].strip():
            raise ParseError(path, i + 1, "'#START' opening the group sizes", lines[i].strip())
        i += 1
    if i == len(lines):
        raise ParseError(path, len(lines) or None, "'#START' opening the group sizes",
                         "end of file")
    i += 1
    while i < len(lines) and lines[i].strip() != "END":
        s = lines[i].strip()
        m = re.fullmatch(r"GROUP\s+(\d{1,18})\s+(\d{1,18})", s)
        if not m:
            raise ParseError(path, i + 1, "'GROUP g n' or 'END'", s or "an empty line")
        g, n = int(m.group(1)), int(m.group(2))
        if g not in FEATURE_POINT_GROUP_SIZES:
            raise FeaturePointError(f"{path}:{i + 1}: feature-point group {g} does not exist "
                                    "(groups 2-11)")
        if n > FEATURE_POINT_GROUP_SIZES[g]:
            raise FeaturePointError(
                f"{path}:{i + 1}: group {g} has {FEATURE_POINT_GROUP_SIZES[g]} feature points, "
                f"the file says {n}")
        if g in sizes:
            raise ParseError(path, i + 1, f"group {g} once in the header", s)
        sizes[g] = n
        i += 1
    if i == len(lines):
        raise ParseError(path, len(lines), "'END' closing the group sizes", "end of file")
    i += 1

    skin = model.skin
    size = model.size
    tol = SNAP_TOLERANCE * size
    out: dict[str, FeaturePoint] = {}
    notes: list[str] = []
    used: dict[int, str] = {}
    fillers: list[str] = []
    snapped: list[str] = []
    group: int | None = None
    count = 0
    done: set[int] = set()

    def close(ln: int) -> None:
        if group is not None and count != sizes[group]:
            raise ParseError(path, ln, f"{sizes[group]} point lines in #GROUP {group} as the "
                             "header says", f"{count}")

    while i < len(lines):
        s = lines[i].strip()
        ln = i + 1
        i += 1
        if not s:
            continue
        m = re.fullmatch(r"#\s*GROUP\s+(\d{1,18})", s)
        if m:
            close(ln)
            group, count = int(m.group(1)), 0
            if group not in sizes:
                raise ParseError(path, ln, "a group listed in the header", s)
            if group in done:
                raise ParseError(path, ln, f"#GROUP {group} once", s)
            done.add(group)
            continue
        if group is None:
            raise ParseError(path, ln, "'#GROUP g' before point lines", s)
        m = _FDP_LINE.fullmatch(s)
        if not m:
            raise ParseError(path, ln, "a point line 'x y z #vertex'", s)
        count += 1
        if count > sizes[group]:
            raise ParseError(path, ln, f"{sizes[group]} point lines in #GROUP {group} as the "
                             "header says", s)
        fp_id = f"{group}.{count}"
        xyz = np.array([float(m.group(k)) for k in (1, 2, 3)])
        if not np.isfinite(xyz).all():
            raise ParseError(path, ln, f"finite coordinates for feature point {fp_id}", s)
        v = int(m.group(4))
        if v == -1:
            out[fp_id] = FeaturePoint(fp_id, None, None, xyz)
            continue
        if not 0 <= v < skin.n_vertices:
            raise FeaturePointError(
                f"{path}:{ln}: feature point {fp_id} is bound to vertex {v}, but part "
                f"{skin.name!r} has {skin.n_vertices} vertices (0..{skin.n_vertices - 1})")
        unset = not xyz.any()
        if unset and v in used:
            fillers.append(fp_id)
            continue
        used.setdefault(v, fp_id)
        flags: tuple[str, ...] = ()
        if not unset:
            d = float(np.linalg.norm(xyz - skin.vertices[v]))
            if d > _SAME * size:
                flags = ("snapped",)
                snapped.append(f"{fp_id} {d:.3g}" + (" (!)" if d > tol else ""))
        out[fp_id] = FeaturePoint(fp_id, skin.name, v, skin.vertices[v], flags)
    close(len(lines))
    absent = sorted(g for g in sizes if sizes[g] and g not in done)
    if absent:
        raise ParseError(path, None, f"a #GROUP block for each group of the header "
                         f"(missing: {', '.join(map(str, absent))})")
    if fillers:
        notes.append(f"{path.name}: {', '.join(fillers)} left undefined: '0 0 0' lines "
                     "repeating a vertex already used by an earlier point")
    if snapped:
        notes.append(f"{path.name}: stated positions off their vertex, vertex used (distance "
                     f"in model units; (!) = more than {SNAP_TOLERANCE:g} of the model size): "
                     + "; ".join(snapped))
    return {k: out[k] for k in sorted(out, key=fp_sort_key)}, notes


def read_greta_points(path: str | PathLike[str], model: FaceModel) -> dict[str, FeaturePoint]:
    """Read a Greta ``*_FDPs.txt`` file against a model (rules in the module docstring).

    Parameters
    ----------
    path
        The feature-point file.
    model
        The model (normally from :func:`read_greta`); points bind to its skin.

    Returns
    -------
    dict
        Feature-point id -> :class:`~workbench.model.FeaturePoint` in the
        standard's order (model units).

    Raises
    ------
    ParseError
        Malformed lines, block sizes that contradict the header (file and line).
    FeaturePointError
        A group or point the standard does not have, a vertex out of range.
    """
    return _greta_points(Path(path), model)[0]
