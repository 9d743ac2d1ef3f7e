"""Xface ``.fdp`` (XML ``<xfdp>``) feature-point files: reader and writer.

Xface (FBK-irst) stores a model's MPEG-4 feature definition points next to
its VRML meshes::

    <xfdp>
      <head>
        <file version="0.2"/>  <model fdpcount="51"/>
        <fapu ES0="35.3" IRISD0="5.66" ENS0="25.6" MNS0="13.9" MW0="24.9"/>
        <translation x="0" y="0" z="-2500"/>
        <rotation axis_x="0" axis_y="0" axis_z="0" axis_angle="0"/>
      </head>
      <source>
        <entity alias="Rest" category="Expression">
          <mesh file="song.WRL" format="WRL"/>
          <bind item="LeftEye" submesh="..." pivotX=".." pivotY=".." pivotZ=".."/>
        </entity>
      </source>
      <fdp name="2.2" index="18" affects="song_head-FACES">
        <indices>18 174 ...</indices>
        <influence weight="0.25" fap="3" type="RaisedCosInfluenceWaveY"/>
      </fdp>
    </xfdp>

``index`` is a vertex of the IndexedFaceSet named by ``affects`` in its raw
``Coordinate`` numbering (what :func:`workbench.io.vrml.read_vrml` keeps);
``<indices>`` is the region the point's FAPs deform; the ``fap`` attribute
is **0-based** (``fap="3"`` is FAP 4). The FAPU values are raw distances in
model units as written (Xface divides them by 1024 to get the FAPU).

One feature point may appear several times, once per mesh its FAPs move
(song.fdp lists 2.1 on the head and on the lower teeth). :func:`read_fdp`
binds each id to its entry on the model's skin when there is one, else to
its first entry; :func:`read_fdp_file` keeps every entry.

Element line numbers come from expat (the parser under
:mod:`xml.etree.ElementTree`), so every error names the file and line.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from types import MappingProxyType
from typing import NamedTuple
from xml.etree import ElementTree as ET
from xml.parsers import expat
from xml.sax.saxutils import escape

from workbench.atomic import atomic_write
from workbench.errors import FeaturePointError, ParseError
from workbench.io.text import read_bytes
from workbench.model import FaceModel, FeaturePoint, fp_sort_key
from workbench.mpeg4 import is_feature_point_id

__all__ = [
    "FAPU_NAMES",
    "FdpBind",
    "FdpEntity",
    "FdpInfluence",
    "FdpPoint",
    "XfaceFdp",
    "read_fdp",
    "read_fdp_file",
    "write_fdp",
    "write_fdp_file",
]

#: The FAPU distances of an Xface head, in the order Xface writes them.
FAPU_NAMES: tuple[str, ...] = ("ES0", "IRISD0", "ENS0", "MNS0", "MW0")

#: Highest FAP number (FAPs 1..68).
_N_FAPS = 68


class FdpInfluence(NamedTuple):
    """One FAP a feature point drives, with Xface's deformation function.

    ``fap`` is the 1-based FAP number (the file's attribute plus one),
    ``type`` the influence function name (``RaisedCosInfluenceSph``...),
    ``weight`` its weight as written.
    """

    fap: int
    type: str
    weight: float


@dataclass(frozen=True)
class FdpPoint:
    """One ``<fdp>`` entry: a feature point on one mesh.

    Parameters
    ----------
    id
        Feature-point id (``"2.1"``).
    index
        Vertex index in the raw coordinate numbering of ``affects``.
    affects
        Name of the mesh (VRML IndexedFaceSet DEF name).
    indices
        Vertex indices of the region the point's FAPs deform.
    influences
        FAPs the point drives.
    line
        Line of the element in its file (``None`` for records built in code);
        not part of equality.
    """

    id: str
    index: int
    affects: str
    indices: tuple[int, ...] = ()
    influences: tuple[FdpInfluence, ...] = ()
    line: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class FdpBind:
    """A ``<bind>``: which submesh plays an Xface item (``LeftEye``...), with its pivot."""

    item: str
    submesh: str
    pivot: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class FdpEntity:
    """A ``<source><entity>``: the rest mesh or a morph target, by alias."""

    alias: str
    category: str
    meshes: tuple[tuple[str, str], ...] = ()  # (file, format)
    binds: tuple[FdpBind, ...] = ()


@dataclass(frozen=True)
class XfaceFdp:
    """Everything an Xface ``.fdp`` file says.

    Parameters
    ----------
    source
        The file read (``""`` for records built in code); not part of equality.
    version
        ``<file version>``, as written.
    fapu
        ``<fapu>`` attributes: raw distances in model units (ES0, IRISD0,
        ENS0, MNS0, MW0), as written; divide by 1024 for the FAPU.
    translation
        ``<translation>`` x, y, z (model units) of the whole face.
    rotation
        ``<rotation>`` axis_x, axis_y, axis_z, axis_angle, as written.
    entities
        ``<source>`` entities (rest mesh, morph targets).
    points
        Every ``<fdp>`` entry in file order (ids may repeat across meshes).
    declared_count
        ``<model fdpcount>`` as written (it need not match ``len(points)``:
        song.fdp says 51 and has 53); not part of equality.
    """

    source: str = field(default="", compare=False)
    version: str | None = None
    fapu: Mapping[str, float] = field(default_factory=dict)
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    entities: tuple[FdpEntity, ...] = ()
    points: tuple[FdpPoint, ...] = ()
    declared_count: int | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "fapu", MappingProxyType(dict(self.fapu)))

    def entries(self, fp_id: str) -> list[FdpPoint]:
        """All entries of one feature point, in file order."""
        return [p for p in self.points if p.id == fp_id]

    @property
    def ids(self) -> list[str]:
        """Distinct feature-point ids, in the standard's order."""
        return sorted({p.id for p in self.points}, key=fp_sort_key)


# -- XML with line numbers ---------------------------------------------------


class _Doc:
    """An ElementTree document whose elements know their line."""

    def __init__(self, path: Path) -> None:
        self.path = path
        data = read_bytes(path)
        builder = ET.TreeBuilder()
        self.lines: dict[ET.Element, int] = {}
        parser = expat.ParserCreate()

        def start(tag, attrs):
            self.lines[builder.start(tag, attrs)] = parser.CurrentLineNumber

        parser.StartElementHandler = start
        parser.EndElementHandler = builder.end
        parser.CharacterDataHandler = builder.data
        parser.buffer_text = True
        try:
            parser.Parse(data, True)
        except expat.ExpatError as e:
            raise ParseError(path, e.lineno, "well-formed XML",
                             expat.ErrorString(e.code)) from None
        self.root = builder.close()

    def line(self, el: ET.Element) -> int | None:
        return self.lines.get(el)

    def error(self, el: ET.Element, expected: str, found: str | None) -> ParseError:
        return ParseError(self.path, self.line(el), expected, found)

    def attr(self, el: ET.Element, name: str, default: str | None = None) -> str:
        v = el.get(name, default)
        if v is None:
            raise self.error(el, f"attribute {name}= on <{el.tag}>", None)
        return v

    def number(self, el: ET.Element, name: str, default: float | None = None) -> float:
        raw = el.get(name)
        if raw is None:
            if default is None:
                raise self.error(el, f"attribute {name}= on <{el.tag}>", None)
            return default
        try:
            v = float(raw)
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            raise self.error(el, f"a finite number in {name}= of <{el.tag}>", raw)
        return v

    def integer(self, el: ET.Element, name: str, what: str) -> int:
        raw = self.attr(el, name)
        s = raw.strip()
        if not (s.isascii() and s.isdigit() and len(s) < 19):  # int() refuses 4300+ digits
            raise self.error(el, f"{what} (a non-negative integer) in {name}= of <{el.tag}>", raw)
        return int(s)


# -- reading -----------------------------------------------------------------


def _read_point(doc: _Doc, el: ET.Element) -> FdpPoint:
    name = doc.attr(el, "name").strip()
    if not is_feature_point_id(name):
        raise doc.error(el, "an MPEG-4 feature point id (2.1 ... 11.6) in name= of <fdp>", name)
    index = doc.integer(el, "index", "a vertex index")
    affects = doc.attr(el, "affects").strip()
    if not affects:
        raise doc.error(el, "a mesh name in affects= of <fdp>", "an empty string")
    indices: list[int] = []
    influences: list[FdpInfluence] = []
    for child in el:
        if child.tag == "indices":
            words = (child.text or "").split()
            for w in words:
                if not (w.isascii() and w.isdigit() and len(w) < 19):
                    raise doc.error(child, f"vertex indices in <indices> of feature point {name}",
                                    w)
            indices += [int(w) for w in words]
        elif child.tag == "influence":
            fap0 = doc.integer(child, "fap", "a 0-based FAP number")
            if fap0 + 1 > _N_FAPS:
                raise doc.error(child, f"a 0-based FAP number 0..{_N_FAPS - 1} in fap=",
                                child.get("fap"))
            kind = doc.attr(child, "type").strip()
            weight = doc.number(child, "weight", 0.0)
            influences.append(FdpInfluence(fap0 + 1, kind, weight))
    return FdpPoint(name, index, affects, tuple(indices), tuple(influences), doc.line(el))


def read_fdp_file(path: str | PathLike[str]) -> XfaceFdp:
    """Read an Xface ``.fdp`` file on its own (no mesh needed).

    Parameters
    ----------
    path
        The ``.fdp`` XML file.

    Returns
    -------
    XfaceFdp
        FAPU distances (model units, as written), global translation and
        rotation, entities, and every ``<fdp>`` entry with its region and
        influences (FAP numbers 1-based).

    Raises
    ------
    ParseError
        Malformed XML, a root other than ``<xfdp>``, an unknown feature-point
        id, a missing or non-numeric attribute; the message names the file
        and the element's line.
    """
    path = Path(path)
    doc = _Doc(path)
    root = doc.root
    if root.tag != "xfdp":
        raise doc.error(root, "the root element <xfdp>", f"<{root.tag}>")
    version = None
    fapu: dict[str, float] = {}
    translation = (0.0, 0.0, 0.0)
    rotation = (0.0, 0.0, 0.0, 0.0)
    declared = None
    head = root.find("head")
    if head is not None:
        f = head.find("file")
        version = f.get("version") if f is not None else None
        mdl = head.find("model")
        if mdl is not None and mdl.get("fdpcount") is not None:
            declared = doc.integer(mdl, "fdpcount", "a point count")
        fe = head.find("fapu")
        if fe is not None:
            fapu = {k: doc.number(fe, k) for k in
                    sorted(fe.keys(), key=lambda k: (FAPU_NAMES + (k,)).index(k))}
        te = head.find("translation")
        if te is not None:
            translation = tuple(doc.number(te, k, 0.0) for k in ("x", "y", "z"))
        re_ = head.find("rotation")
        if re_ is not None:
            rotation = tuple(doc.number(re_, k, 0.0)
                             for k in ("axis_x", "axis_y", "axis_z", "axis_angle"))
    entities = []
    src = root.find("source")
    for ent in (src.findall("entity") if src is not None else []):
        meshes = tuple((doc.attr(m, "file"), m.get("format", "")) for m in ent.findall("mesh"))
        binds = []
        for b in ent.findall("bind"):
            pivot = None
            if any(b.get(k) is not None for k in ("pivotX", "pivotY", "pivotZ")):
                pivot = tuple(doc.number(b, k) for k in ("pivotX", "pivotY", "pivotZ"))
            binds.append(FdpBind(doc.attr(b, "item"), doc.attr(b, "submesh"), pivot))
        entities.append(FdpEntity(doc.attr(ent, "alias"), ent.get("category", ""), meshes,
                                  tuple(binds)))
    points = tuple(_read_point(doc, el) for el in root.findall("fdp"))
    return XfaceFdp(str(path), version, fapu, translation, rotation, tuple(entities), points,
                    declared)


def read_fdp(path: str | PathLike[str], model: FaceModel) -> dict[str, FeaturePoint]:
    """Read an Xface ``.fdp`` file as feature points bound to ``model``'s parts.

    Parameters
    ----------
    path
        The ``.fdp`` file.
    model
        The model whose parts the file's ``affects=`` names (VRML
        IndexedFaceSet DEF names, raw coordinate numbering).

    Returns
    -------
    dict
        Feature-point id -> bound :class:`~workbench.model.FeaturePoint`, in
        the standard's order. An id listed on several meshes is bound to its
        entry on the skin, else to its first entry.

    Raises
    ------
    ParseError
        As :func:`read_fdp_file`.
    FeaturePointError
        An entry names a part the model lacks, or a vertex (``index`` or a
        region index) out of range; the message gives file and line.
    """
    fdp = read_fdp_file(path)
    for p in fdp.points:
        where = f"{path}:{p.line}" if p.line is not None else str(path)
        if p.affects not in model.parts:
            raise FeaturePointError(
                f"{where}: feature point {p.id} affects part {p.affects!r}, which model "
                f"{model.name!r} does not have (parts: {', '.join(model.parts)})")
        n = model.parts[p.affects].n_vertices
        bad = [i for i in (p.index, *p.indices) if i >= n]
        if bad:
            raise FeaturePointError(
                f"{where}: feature point {p.id} refers to vertex {bad[0]} of part "
                f"{p.affects!r}, which has {n} vertices")
    skin = model.skin.name
    chosen: dict[str, FdpPoint] = {}
    for p in fdp.points:
        if p.id not in chosen or (p.affects == skin and chosen[p.id].affects != skin):
            chosen[p.id] = p
    out = {}
    for fp_id in sorted(chosen, key=fp_sort_key):
        p = chosen[fp_id]
        out[fp_id] = FeaturePoint(fp_id, p.affects, p.index,
                                  model.parts[p.affects].vertices[p.index])
    return out


# -- writing -----------------------------------------------------------------


def _q(v) -> str:
    s = repr(float(v)) if isinstance(v, float) else str(v)
    return '"' + escape(s, {'"': "&quot;"}) + '"'


def write_fdp_file(fdp: XfaceFdp, path: str | PathLike[str]) -> None:
    """Write an :class:`XfaceFdp` as Xface ``.fdp`` XML, atomically and deterministically.

    Floats are written with :func:`repr` (exact round trip through
    :func:`read_fdp_file`); ``fap`` attributes are written 0-based as Xface
    expects; ``fdpcount`` is the number of entries written.
    """
    out = [
        '<?xml version="1.0" encoding="UTF-8" standalone="yes" ?>',
        "<!--MPEG-4 FDP specification file (Xface xfdp) written by mpeg4-face-workbench-->",
        "<xfdp>",
        "    <head>",
    ]
    if fdp.version is not None:
        out.append(f"        <file version={_q(fdp.version)} />")
    out.append(f"        <model fdpcount={_q(len(fdp.points))} />")
    if fdp.fapu:
        out.append("        <fapu " + " ".join(f"{k}={_q(float(v))}" for k, v in fdp.fapu.items())
                   + " />")
    x, y, z = (float(v) for v in fdp.translation)
    out.append(f"        <translation x={_q(x)} y={_q(y)} z={_q(z)} />")
    ax, ay, az, ang = (float(v) for v in fdp.rotation)
    out.append(f"        <rotation axis_x={_q(ax)} axis_y={_q(ay)} axis_z={_q(az)} "
               f"axis_angle={_q(ang)} />")
    out += ["    </head>", "    <source>"]
    for e in fdp.entities:
        out.append(f"        <entity alias={_q(e.alias)} category={_q(e.category)}>")
        out += [f"            <mesh file={_q(f)} format={_q(fmt)} />" for f, fmt in e.meshes]
        for b in e.binds:
            piv = "" if b.pivot is None else " " + " ".join(
                f"pivot{a}={_q(float(v))}" for a, v in zip("XYZ", b.pivot, strict=True))
            out.append(f"            <bind item={_q(b.item)} submesh={_q(b.submesh)}{piv} />")
        out.append("        </entity>")
    out.append("    </source>")
    for p in fdp.points:
        out.append(f"    <fdp name={_q(p.id)} index={_q(p.index)} affects={_q(p.affects)}>")
        out.append("        <indices>" + " ".join(str(int(i)) for i in p.indices) + " </indices>")
        out += [f"        <influence weight={_q(float(inf.weight))} fap={_q(inf.fap - 1)} "
                f"type={_q(inf.type)} />" for inf in p.influences]
        out.append("    </fdp>")
    out.append("</xfdp>")
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")


def write_fdp(model: FaceModel, path: str | PathLike[str], template: XfaceFdp | None = None,
              ) -> None:
    """Write a model's bound feature points as an Xface ``.fdp`` file.

    Parameters
    ----------
    model
        The model; each bound feature point becomes ``<fdp name index
        affects>`` (free points, such as 7.1 inside the head, have no vertex
        and cannot be expressed in this format, so they are left out).
    path
        Destination ``.fdp``.
    template
        An :class:`XfaceFdp` (usually read with the model) whose header,
        entities, regions and influences are kept: an entry with the same id
        and part gets its region and influences; the template's entries of
        the same id on other parts (secondary meshes) are kept when that part
        exists and their indices fit. It must index the same vertex
        numbering as ``model`` (regions are copied, not remapped). Without it
        the header has no FAPU and each region is the point's own vertex.
    """
    template = template or XfaceFdp()
    by_key = {(p.id, p.affects): p for p in template.points}
    points: list[FdpPoint] = []
    for fp in model.feature_points.values():
        if not fp.bound:
            continue
        t = by_key.get((fp.id, fp.part))
        points.append(FdpPoint(fp.id, int(fp.vertex), fp.part,
                               t.indices if t is not None else (int(fp.vertex),),
                               t.influences if t is not None else ()))
    written = {(p.id, p.affects) for p in points}
    bound_ids = {p.id for p in points}
    for p in template.points:
        part = model.parts.get(p.affects)
        if (p.id in bound_ids and (p.id, p.affects) not in written and part is not None
                and max((p.index, *p.indices)) < part.n_vertices):
            points.append(dataclasses.replace(p, line=None))
            written.add((p.id, p.affects))
    rec = dataclasses.replace(template, points=tuple(points), source="")
    write_fdp_file(rec, path)
