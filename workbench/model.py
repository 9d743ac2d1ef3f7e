"""The face model: named mesh parts plus MPEG-4 feature points bound to them.

A :class:`FaceModel` is immutable by convention: every operation (clean-up,
calibration, animation) returns a new model. Arrays are stored read-only so
that an accidental in-place edit fails loudly instead of corrupting a model
that other objects share.

Conventions
-----------
- Coordinates are in *model units* (``FaceModel.units`` says which, often
  ``"mm"``); +x is the face's left, +y up, +z out of the face (gaze).
- ``V`` is an (n, 3) float64 vertex array, ``F`` an (m, 3) int64 triangle array.
- Feature-point ids are strings ``"group.index"`` such as ``"2.1"``.
- A feature point is either *bound* to a vertex of a part (its position is that
  vertex's position, always) or *free* (it carries its own position, e.g. 7.1,
  the centre of head rotation, which lies inside the head).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from workbench.errors import FeaturePointError, ModelError

#: Roles a part can play. ``skin`` is the deformable face surface; the others
#: are rigid accessories moved by FAPs as a whole.
PART_ROLES: tuple[str, ...] = (
    "skin",
    "eyeball_l",
    "eyeball_r",
    "teeth_upper",
    "teeth_lower",
    "tongue",
    "glasses",
    "hair",
    "other",
)


#: Values of :attr:`Part.follows`: decide by role and geometry, follow the skin, stay rigid.
FOLLOWS: tuple[str | None, ...] = (None, "skin", "rigid")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


def _sphere_centre(V: np.ndarray, tol: float = 0.02) -> np.ndarray:
    """Centre of the least-squares sphere through ``V`` if they lie on one, else the centroid.

    Linear fit of ``|x|^2 = 2 c.x + k``; accepted when the RMS of ``|x - c| - r`` is
    at most ``tol * r``.
    """
    centroid = V.mean(axis=0)
    if len(V) < 10:
        return centroid
    X = V - centroid  # conditioning
    A = np.c_[2 * X, np.ones(len(X))]
    sol, *_ = np.linalg.lstsq(A, (X**2).sum(axis=1), rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if not np.isfinite(sol).all() or r2 <= 0:
        return centroid
    r = float(np.sqrt(r2))
    rms = float(np.sqrt(np.mean((np.linalg.norm(X - c, axis=1) - r) ** 2)))
    return centroid + c if rms <= tol * r else centroid


def fp_sort_key(fp_id: str) -> tuple[int, int]:
    """Sort key that orders feature-point ids the way the standard lists them.

    >>> sorted(["2.10", "2.2", "10.1"], key=fp_sort_key)
    ['2.2', '2.10', '10.1']
    """
    g, _, i = fp_id.partition(".")
    try:
        return int(g), int(i)
    except ValueError:
        return (10**6, 10**6)


@dataclass(frozen=True, eq=False)
class Part:
    """One named mesh of a face model.

    Parameters
    ----------
    name
        Unique name within the model (VRML DEF name, OBJ group...).
    vertices
        (n, 3) float64 positions in model units.
    faces
        (m, 3) int triangle indices into ``vertices``.
    role
        One of :data:`PART_ROLES`.
    pivot
        (3,) rotation centre in model units (eyeball centre, jaw hinge...).
        Defaults to the centroid of the vertices; for an eyeball, to the centre
        of the sphere its vertices lie on (least squares) when they do lie on
        one (distance residual under 2 % of the radius), since a modeller's
        eyeball is often only the visible cap, whose centroid sits well in
        front of the centre it must turn about.
    color
        Diffuse RGB in [0, 1], optional.
    vertex_colors
        (n, 3) RGB in [0, 1] per vertex, optional (iris and pupil of an eyeball).
    texcoords
        (m, 3, 2) texture coordinates (u, v in image units, [0, 1] across the
        image, v up) of every corner of every face, optional. Per corner, not
        per vertex: a seam gives one vertex several coordinates.
    texture
        Path of the image the texture coordinates index, optional. Kept as
        the file named it, resolved against the model file's folder by the
        reader; the image itself is read when rendering
        (:mod:`workbench.io.textures`).
    follows
        How a part that FAPs do not address moves: ``None`` (decide from the
        role and the geometry: a part of role ``other`` or ``hair`` that rests
        on the skin follows it), ``"skin"`` (always carried along by the skin
        under it) or ``"rigid"`` (moves with the head only).
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    role: str = "other"
    pivot: np.ndarray | None = None
    color: tuple[float, float, float] | None = None
    vertex_colors: np.ndarray | None = None
    texcoords: np.ndarray | None = None
    texture: str | None = None
    follows: str | None = None

    def __post_init__(self) -> None:
        V = np.asarray(self.vertices, dtype=np.float64)
        F = np.asarray(self.faces)
        if V.ndim != 2 or V.shape[1] != 3:
            raise ModelError(f"part {self.name!r}: vertices must be (n, 3), got {V.shape}")
        if F.size == 0:
            F = np.zeros((0, 3), dtype=np.int64)
        if F.ndim != 2 or F.shape[1] != 3:
            raise ModelError(f"part {self.name!r}: faces must be (m, 3) triangles, got {F.shape}")
        if not np.issubdtype(F.dtype, np.integer):
            raise ModelError(f"part {self.name!r}: face indices must be integers")
        F = F.astype(np.int64)
        if len(V) == 0:
            raise ModelError(f"part {self.name!r}: the mesh has no vertices")
        bad = ~np.isfinite(V).all(axis=1)
        if bad.any():
            raise ModelError(
                f"part {self.name!r}: vertex {int(np.flatnonzero(bad)[0])} has a non-finite "
                f"coordinate ({int(bad.sum())} such vertices)"
            )
        if F.size and (F.min() < 0 or F.max() >= len(V)):
            k = int(np.flatnonzero((F < 0).any(1) | (F >= len(V)).any(1))[0])
            raise ModelError(
                f"part {self.name!r}: face {k} refers to vertex {F[k].tolist()} "
                f"but the part has {len(V)} vertices"
            )
        if self.role not in PART_ROLES:
            raise ModelError(
                f"part {self.name!r}: unknown role {self.role!r} (one of {PART_ROLES})"
            )
        if self.pivot is not None:
            pivot = np.asarray(self.pivot, np.float64)
        elif self.role in ("eyeball_l", "eyeball_r"):
            pivot = _sphere_centre(V)
        else:
            pivot = V.mean(axis=0)
        if pivot.shape != (3,) or not np.isfinite(pivot).all():
            raise ModelError(f"part {self.name!r}: pivot must be 3 finite numbers")
        vc = self.vertex_colors
        if vc is not None:
            vc = np.asarray(vc, dtype=np.float64)
            if vc.shape != V.shape:
                raise ModelError(f"part {self.name!r}: vertex_colors must be {V.shape}")
            vc = _readonly(vc)
        tc = self.texcoords
        if tc is not None:
            tc = np.asarray(tc, dtype=np.float64)
            if tc.shape != (len(F), 3, 2):
                raise ModelError(
                    f"part {self.name!r}: texcoords must be {(len(F), 3, 2)} (one (u, v) per "
                    f"face corner), got {tc.shape}")
            if not np.isfinite(tc).all():
                raise ModelError(f"part {self.name!r}: texcoords must be finite")
            tc = _readonly(tc)
        if self.follows not in FOLLOWS:
            raise ModelError(
                f"part {self.name!r}: follows must be one of {FOLLOWS}, got {self.follows!r}")
        if self.texture is not None:
            object.__setattr__(self, "texture", str(self.texture))
        if self.color is not None:
            object.__setattr__(self, "color", tuple(float(c) for c in self.color))
        object.__setattr__(self, "vertices", _readonly(V))
        object.__setattr__(self, "faces", _readonly(F))
        object.__setattr__(self, "pivot", _readonly(pivot))
        object.__setattr__(self, "vertex_colors", vc)
        object.__setattr__(self, "texcoords", tc)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def textured(self) -> bool:
        """Whether the part has both texture coordinates and an image to map."""
        return self.texcoords is not None and self.texture is not None

    def with_vertices(self, vertices: np.ndarray, pivot: np.ndarray | None = None) -> Part:
        """Same part, same connectivity, new positions (and optionally a new pivot)."""
        return dataclasses.replace(
            self, vertices=vertices, pivot=self.pivot if pivot is None else pivot
        )


@dataclass(frozen=True)
class FeaturePoint:
    """An MPEG-4 feature point of a model.

    Parameters
    ----------
    id
        ``"group.index"``, e.g. ``"3.5"``.
    part
        Name of the part the point is bound to, or ``None`` for a free point.
    vertex
        Vertex index in that part, or ``None`` for a free point.
    position
        (3,) model units. For bound points it is filled in from the vertex by
        :class:`FaceModel` (any value given is replaced); free points need it.
    flags
        Remarks that travel with the point: ``"rebound"`` (clean-up moved it to
        the nearest surviving vertex), ``"derived"`` (computed from a location
        constraint), ``"snapped"`` (the file gave a position off the vertex).
    """

    id: str
    part: str | None = None
    vertex: int | None = None
    position: np.ndarray | None = None
    flags: tuple[str, ...] = ()

    @property
    def bound(self) -> bool:
        return self.vertex is not None


@dataclass(frozen=True)
class Provenance:
    """Where a model came from: source path (or generator name), format, notes."""

    source: str = ""
    format: str = ""
    notes: tuple[str, ...] = ()

    def with_note(self, note: str) -> Provenance:
        return dataclasses.replace(self, notes=(*self.notes, note))


@dataclass(frozen=True, eq=False)
class FaceModel:
    """A face: parts (one of them the skin), feature points, units, provenance.

    Parameters
    ----------
    parts
        The meshes, in order; names must be unique. Exactly one part should
        have role ``"skin"``; when none has, the part with most vertices is
        taken as the skin (imported single-mesh models).
    feature_points
        Mapping or iterable of :class:`FeaturePoint`.
    name
        Short model name (``"generic-a"``, ``"song"``).
    units
        Model units: ``"mm"``, ``"cm"``, ``"m"`` or ``"unknown"``.
    provenance
        :class:`Provenance`.
    declared_fapu
        FAPU base distances (``ES0``, ``IRISD0``, ``ENS0``, ``MNS0``, ``MW0``,
        model units) that the source file declares, e.g. an Xface ``.fdp``
        header; :meth:`fapu` uses them only where the feature points cannot
        measure a distance.

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.]])
    >>> m = FaceModel([Part("face", V, [[0, 1, 2]], role="skin")],
    ...               [FeaturePoint("9.3", "face", 1)])
    >>> m.position("9.3")
    array([1., 0., 0.])
    """

    parts: Mapping[str, Part] | Iterable[Part]
    feature_points: Mapping[str, FeaturePoint] | Iterable[FeaturePoint] = field(
        default_factory=dict
    )
    name: str = "model"
    units: str = "unknown"
    provenance: Provenance = field(default_factory=Provenance)
    declared_fapu: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "declared_fapu", MappingProxyType(dict(self.declared_fapu)))
        parts = list(self.parts.values() if isinstance(self.parts, Mapping) else self.parts)
        if not parts:
            raise ModelError(f"model {self.name!r} has no parts")
        by_name: dict[str, Part] = {}
        for p in parts:
            if not isinstance(p, Part):
                raise ModelError(f"model {self.name!r}: {p!r} is not a Part")
            if p.name in by_name:
                raise ModelError(f"model {self.name!r}: two parts are named {p.name!r}")
            by_name[p.name] = p
        skins = [p for p in parts if p.role == "skin"]
        if len(skins) > 1:
            raise ModelError(
                f"model {self.name!r}: more than one skin part ({', '.join(p.name for p in skins)})"
            )
        if not skins:
            big = max(parts, key=lambda p: p.n_vertices)
            by_name[big.name] = dataclasses.replace(big, role="skin")
        object.__setattr__(self, "parts", MappingProxyType(by_name))

        fps = self.feature_points
        items = list(fps.values() if isinstance(fps, Mapping) else fps)
        resolved: dict[str, FeaturePoint] = {}
        for fp in items:
            resolved[fp.id] = self._resolve(fp, by_name)
        ordered = {k: resolved[k] for k in sorted(resolved, key=fp_sort_key)}
        object.__setattr__(self, "feature_points", MappingProxyType(ordered))

    def _resolve(self, fp: FeaturePoint, parts: Mapping[str, Part]) -> FeaturePoint:
        from workbench.mpeg4 import is_feature_point_id

        if not is_feature_point_id(fp.id):
            raise FeaturePointError(
                f"model {self.name!r}: {fp.id!r} is not an MPEG-4 feature point id"
            )
        if fp.vertex is None:
            if fp.position is None:
                raise FeaturePointError(
                    f"model {self.name!r}: feature point {fp.id} has neither vertex nor position"
                )
            pos = np.asarray(fp.position, dtype=np.float64)
            if pos.shape != (3,) or not np.isfinite(pos).all():
                raise FeaturePointError(
                    f"model {self.name!r}: feature point {fp.id} position must be 3 finite numbers"
                )
            return dataclasses.replace(fp, position=_readonly(pos))
        if fp.part not in parts:
            raise FeaturePointError(
                f"model {self.name!r}: feature point {fp.id} is bound to part {fp.part!r}, "
                f"which the model does not have (parts: {', '.join(parts)})"
            )
        part = parts[fp.part]
        v = int(fp.vertex)
        if not 0 <= v < part.n_vertices:
            raise FeaturePointError(
                f"model {self.name!r}: feature point {fp.id} is bound to vertex {v} of part "
                f"{fp.part!r}, which has {part.n_vertices} vertices"
            )
        return dataclasses.replace(fp, vertex=v, position=part.vertices[v])

    # -- parts -------------------------------------------------------------
    @property
    def skin(self) -> Part:
        """The deformable skin part."""
        return next(p for p in self.parts.values() if p.role == "skin")

    def part(self, name: str) -> Part:
        try:
            return self.parts[name]
        except KeyError:
            raise ModelError(
                f"model {self.name!r} has no part {name!r} (parts: {', '.join(self.parts)})"
            ) from None

    def parts_with_role(self, role: str) -> list[Part]:
        return [p for p in self.parts.values() if p.role == role]

    # -- feature points ----------------------------------------------------
    def feature_point(self, fp_id: str) -> FeaturePoint:
        try:
            return self.feature_points[fp_id]
        except KeyError:
            raise FeaturePointError(
                f"model {self.name!r} does not define feature point {fp_id}"
            ) from None

    def position(self, fp_id: str) -> np.ndarray:
        """(3,) position of a feature point in model units."""
        return self.feature_point(fp_id).position

    def positions(self, ids: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """Feature-point positions by id (all defined points when ``ids`` is None)."""
        ids = self.feature_points.keys() if ids is None else ids
        return {i: self.position(i) for i in ids}

    # -- geometry ----------------------------------------------------------
    @functools.cached_property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) corners of the skin's bounding box, model units.

        Only vertices that faces use count: some formats carry stray points
        (Greta's .vtx starts with a bounding cube no triangle uses).
        """
        skin = self.skin
        V = skin.vertices[np.unique(skin.faces)] if skin.n_faces else skin.vertices
        return V.min(axis=0), V.max(axis=0)

    @property
    def size(self) -> float:
        """Diagonal of the skin's bounding box, model units: the face's scale for tolerances."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))

    def fapu(self):
        """The model's FAPUs (:class:`workbench.mpeg4.Fapu`), measured on its feature points.

        A distance the feature points cannot give (e.g. 9.15 is missing) is
        taken from :attr:`declared_fapu` when the source file declared it; the
        Fapu's notes say which.
        """
        from workbench.mpeg4 import Fapu, measure_fapu

        measured = measure_fapu(self.positions())
        values = measured.base_distances()
        filled = {k: float(v) for k, v in self.declared_fapu.items() if values.get(k) is None}
        if not filled:
            return measured
        values.update(filled)
        return Fapu(
            **values,
            missing={k: v for k, v in measured.missing.items() if values.get(k + "0") is None},
            problems={k: v for k, v in measured.problems.items() if values.get(k + "0") is None},
            notes=(
                *measured.notes,
                *(f"{k} = {v:g} as the model's FAPU header declares" for k, v in filled.items()),
            ),
        )

    # -- new models --------------------------------------------------------
    def replace(self, **changes) -> FaceModel:
        """A copy with some fields changed (``parts``, ``feature_points``, ``name``...)."""
        return dataclasses.replace(self, **changes)

    def with_part(self, part: Part) -> FaceModel:
        """A copy where the part of the same name is replaced by ``part``."""
        self.part(part.name)
        parts = dict(self.parts)
        parts[part.name] = part
        return self.replace(parts=parts)

    def with_feature_points(self, points: Mapping[str, FeaturePoint] | Iterable[FeaturePoint]):
        """A copy with the feature points replaced by ``points``."""
        return self.replace(feature_points=points)
