"""The rig: one sparse operator that turns feature-point displacements into a posed face.

A FAP moves its feature point (:mod:`workbench.animation.motion`); the feature point moves
the skin vertices of its *influence region* (the edge-depth region, the natural-neighbour
region and its topological cell, intersected), each by its Sibson coordinate times a
smooth border factor. For the skin::

    V_posed = V + W @ D        W: (n_skin, K) sparse, D: (K, 3) displacements

then the rigid part transforms and the head rotation. Everything in ``W`` is derived from
the model; nothing per model is drawn by hand. :func:`build_rig` runs the method's steps
(:mod:`workbench.animation.influence`, one function each, documented there; the reasoning
and the pictures are in ``docs/animation.md``): sites and cage, edge-depth region,
natural-neighbour region, cell rule, border factors, masked-site exclusion, weights; then
the other parts: the tongue's own small Sibson operator, the rigid eyeballs and teeth, and
the pupils. Built rigs are kept on disk by model content (:mod:`workbench.animation.rigcache`).

Default depth and margin are distances in FAPU, so that they scale with the face: depth =
1.0 ES0 (the cell and the natural-neighbour region bound a region long before; the depth
limits isolated points such as the ears), margin = 0.1 MW0 (below the MW0/8 that keeps the
lips apart).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numba as nb
import numpy as np
import scipy.sparse as sp

from workbench.animation import influence as steps
from workbench.animation.brows import brow_corrections
from workbench.animation.fap import FapFrame
from workbench.animation.foldguard import guard_pose
from workbench.animation.followers import carry_followers
from workbench.animation.influence import (  # noqa: F401 - the method's constants, also here
    COMPETITORS,
    EXCLUDE_KEEP,
    EXCLUDE_MIN,
    EXCLUDE_SHARE,
    JUNCTIONS,
    RENORMALISE_FLOOR,
    ROW_TOLERANCE,
    TWIN_OFFSET,
    smoothstep,
)
from workbench.animation.lids import correct_lids
from workbench.animation.motion import Kinematics, Motion, kinematics, motion
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates
from workbench.model import FaceModel, FeaturePoint
from workbench.prepare.openings import with_eye_corners

__all__ = ["DEFAULT_DEPTH", "DEFAULT_MARGIN", "Rig", "build_rig", "moving_points", "smoothstep"]

#: Default edge depth: (FAPU, multiple of its base distance) -> 1.0 ES0.
DEFAULT_DEPTH = ("ES", 1.0)
#: Default border margin: 0.1 MW0.
DEFAULT_MARGIN = ("MW", 0.1)
#: A FAPU base distance over the skin's bounding-box diagonal on the generic faces (ES0
#: 62.2 / 376.6 mm on generic-a, MW0 46.8): stands in for a default when the model's own
#: FAPU cannot be measured (Greta's FDP file has no pupils, so no ES0).
FAPU_PER_SIZE = {"ES": 0.165, "MW": 0.124}
#: Neutral pupil diameter and iris diameter as fractions of IRISD0.
PUPIL_FRACTION = 1.0 / 3.0
IRIS_FRACTION = 1.0


_EYE4 = np.eye(4)


@nb.njit(cache=True, error_model="numpy")
def _deform(indptr, indices, data, V, D, M, out):  # pragma: no cover - compiled
    """``out[i] = M[:3, :3] @ (V[i] + sum_k W[i, k] D[k]) + M[:3, 3]`` (W in CSC form).

    The per-frame cost of the rig, in two passes: the rigid transform of every
    vertex, then, column by column, ``W[:, k]`` times the transformed displacement
    ``M[:3, :3] @ D[k]`` added to the rows it reaches. Columns whose displacement is
    zero are skipped without reading their weights, so a frame pays only for the
    feature points it moves (a quarter to a half of the weights skipped in
    playback); the rows of one column are sorted, so the scattered writes stay local.
    No temporaries.
    """
    for i in range(V.shape[0]):
        x, y, z = V[i, 0], V[i, 1], V[i, 2]
        out[i, 0] = M[0, 0] * x + M[0, 1] * y + M[0, 2] * z + M[0, 3]
        out[i, 1] = M[1, 0] * x + M[1, 1] * y + M[1, 2] * z + M[1, 3]
        out[i, 2] = M[2, 0] * x + M[2, 1] * y + M[2, 2] * z + M[2, 3]
    for k in range(D.shape[0]):
        dx, dy, dz = D[k, 0], D[k, 1], D[k, 2]
        if dx == 0.0 and dy == 0.0 and dz == 0.0:
            continue
        ex = M[0, 0] * dx + M[0, 1] * dy + M[0, 2] * dz
        ey = M[1, 0] * dx + M[1, 1] * dy + M[1, 2] * dz
        ez = M[2, 0] * dx + M[2, 1] * dy + M[2, 2] * dz
        for p in range(indptr[k], indptr[k + 1]):
            i = indices[p]
            w = data[p]
            out[i, 0] += w * ex
            out[i, 1] += w * ey
            out[i, 2] += w * ez


@nb.njit(cache=True, error_model="numpy")
def _transform(V, M, out):  # pragma: no cover - compiled
    """``out[i] = M[:3, :3] @ V[i] + M[:3, 3]``: a rigid part in one pass (no temporaries;
    the numpy expression costs a few microseconds of overhead per part and frame)."""
    for i in range(V.shape[0]):
        x, y, z = V[i, 0], V[i, 1], V[i, 2]
        out[i, 0] = M[0, 0] * x + M[0, 1] * y + M[0, 2] * z + M[0, 3]
        out[i, 1] = M[1, 0] * x + M[1, 1] * y + M[1, 2] * z + M[1, 3]
        out[i, 2] = M[2, 0] * x + M[2, 1] * y + M[2, 2] * z + M[2, 3]


@dataclass(frozen=True, eq=False)
class Rig:
    """A model prepared for animation (built by :func:`build_rig`).

    Attributes
    ----------
    model
        The neutral face.
    kinematics
        Its FAP arithmetic (:func:`workbench.animation.motion.kinematics`).
    W
        (n_skin, K) CSR operator, column = feature point in ``kinematics.fp_ids``
        order: ``V_skin + W @ D`` is the deformed skin before rigid transforms.
    depth, margin
        The distances used, model units.
    metric
        ``"length"`` (path length along edges, model units) or ``"hops"``.
    extents
        Feature point -> (depth, margin) of its region in the metric's units
        (model units, or hops), for the skin points that move; the margin may be
        smaller than :attr:`margin` near a slit corner.
    tongue
        (part name, (n_tongue, K) CSR operator) or ``None``.
    row_error
        Largest deviation of a feature-point row from its unit row before it was
        enforced (rounding of the Sibson coordinates).
    notes
        Remarks from the build (points sharing a vertex, FAPs the model lacks...).
    sites
        (M, 3) the Sibson sites of the skin operator, model units: one per skin
        vertex carrying feature points, the free points, then the enclosing cage.
    cache_key
        The rig's key in :mod:`workbench.animation.rigcache` (``None``: not built by
        :func:`build_rig`); what is derived from the rig once (the lid and brow weight
        corrections) is kept on disk under it too.
    untangle
        The default of :meth:`pose`'s ``untangle``: repair the triangles a pose turns
        over (:mod:`workbench.animation.foldguard`). ``dataclasses.replace(rig,
        untangle=False)`` gives a rig whose poses are the method's own.
    """

    model: FaceModel
    kinematics: Kinematics
    W: sp.csr_matrix
    depth: float
    margin: float
    metric: str
    extents: Mapping[str, tuple[float, float]]
    tongue: tuple[str, sp.csr_matrix] | None
    row_error: float
    notes: tuple[str, ...] = ()
    sites: np.ndarray | None = None
    cache_key: str | None = None
    untangle: bool = True
    _pupils: Mapping[str, tuple[np.ndarray, np.ndarray, float]] = field(
        repr=False, default_factory=dict)
    # Column-major copies of the operators for the compiled pose (see _deform).
    _columns: Mapping[str, sp.csc_matrix] = field(repr=False, init=False)

    def __post_init__(self) -> None:
        cols = {self.model.skin.name: sp.csc_matrix(self.W)}
        if self.tongue is not None:
            cols[self.tongue[0]] = sp.csc_matrix(self.tongue[1])
        for C in cols.values():
            C.sort_indices()
        object.__setattr__(self, "_columns", MappingProxyType(cols))

    # -- queries -------------------------------------------------------------
    def weights(self, fp_id: str) -> np.ndarray:
        """(n_skin,) weight of a feature point on every skin vertex (0 outside its region)."""
        j = self.kinematics.index(fp_id)
        return np.asarray(self.W[:, [j]].toarray()).ravel()

    def region(self, fp_id: str) -> np.ndarray:
        """(n_skin,) bool influence region of a feature point (where its weight is > 0)."""
        return self.weights(fp_id) > 0

    def motion(self, values: FapFrame | np.ndarray | Mapping[int | str, float]) -> Motion:
        """The :class:`~workbench.animation.motion.Motion` of FAP values on this model."""
        return motion(self.kinematics, values)

    # -- posing --------------------------------------------------------------
    def pose(self, x: FapFrame | Motion | np.ndarray | Mapping[int | str, float],
             head: bool = True, untangle: bool | None = None) -> dict[str, np.ndarray]:
        """Vertex positions of every part for one frame.

        Parameters
        ----------
        x
            A :class:`~workbench.animation.motion.Motion`, or anything
            :func:`workbench.animation.motion.motion`
            takes (a FapFrame, a (69,) value array, a ``{FAP: value}`` mapping).
            For a stream pass held frames (:func:`workbench.animation.fap.iter_held`).
        head
            Apply the head rotation (FAPs 48-50). ``False`` returns positions in
            the head frame, for a renderer that applies ``Motion.head`` as the
            actor's transform instead of touching every vertex.
        untangle
            Repair the skin and tongue triangles the frame turns over, feature points
            pinned (:func:`workbench.animation.foldguard.guard_pose`); ``None``: the
            rig's :attr:`untangle`. ``False`` gives the method's raw displacement.

        Returns
        -------
        dict
            Part name -> (n, 3) float64 positions in model units. Parts that do not
            move are returned as their (read-only) neutral arrays.
        """
        m = x if isinstance(x, Motion) else motion(self.kinematics, x)
        D = m.displacement
        moving = bool(D.any())
        H = m.head if head and (m.head != _EYE4).any() else None
        skin = self.model.skin.name
        tongue = self.tongue[0] if self.tongue is not None else None
        out: dict[str, np.ndarray] = {}
        turned: dict[str, np.ndarray] = {}  # the rigid transform each part got
        for name, part in self.model.parts.items():
            V = part.vertices
            T = m.transforms.get(name)
            if H is not None:
                T = H if T is None else H @ T
            if T is not None:
                turned[name] = T
            W = self.W if name == skin else self.tongue[1] if name == tongue else None
            if moving and W is not None and name not in m.pupil_dilation:
                # Deformation and rigid transform in one compiled kernel.
                C = self._columns[name]
                res = np.empty_like(V)
                _deform(C.indptr, C.indices, C.data, V, D, _EYE4 if T is None else T, res)
                out[name] = res
                continue
            if moving and W is not None:
                V = V + W @ D
            if name in m.pupil_dilation and name in self._pupils:
                V = _dilate(V, *self._pupils[name], m.pupil_dilation[name])
            if T is not None:  # one compiled pass for part transform and head
                res = np.empty_like(V)
                _transform(V, T, res)
                V = res
            out[name] = V
        if not moving:
            return out
        # lids shut without folding (their weights' correction: workbench.animation.lids)
        out = correct_lids(self, out, D, H)
        # inner brows squeeze and lower without folding (workbench.animation.brows)
        out = correct_lids(self, out, D, H, brow_corrections(self))
        if self.untangle if untangle is None else untangle:
            # what still folds in this frame is repaired locally (workbench.animation.foldguard)
            out = guard_pose(self, out, turned)[0]
        # parts resting on the skin (eyelashes) are carried along by it
        return carry_followers(self.model, out, H)

    def deformed_model(self, x: FapFrame | Motion | np.ndarray | Mapping[int | str, float]
                       ) -> FaceModel:
        """The posed face as a new :class:`~workbench.model.FaceModel`.

        Bound feature points follow their vertices; free points (7.1) and part
        pivots are moved by the part transform and the head rotation.
        """
        m = x if isinstance(x, Motion) else motion(self.kinematics, x)
        posed = self.pose(m)

        def place(p: np.ndarray, part: str | None) -> np.ndarray:
            q = np.asarray(p, dtype=np.float64)
            T = m.transforms.get(part) if part is not None else None
            if T is not None:
                q = T[:3, :3] @ q + T[:3, 3]
            return m.head[:3, :3] @ q + m.head[:3, 3]

        parts = [p.with_vertices(posed[n], pivot=place(p.pivot, n))
                 for n, p in self.model.parts.items()]
        fps = [fp if fp.bound else FeaturePoint(fp.id, None, None, place(fp.position, None),
                                                fp.flags)
               for fp in self.model.feature_points.values()]
        return self.model.replace(
            parts=parts, feature_points=fps,
            provenance=self.model.provenance.with_note("posed by workbench.animation.rig"))


def _dilate(V: np.ndarray, pivot: np.ndarray, gaze: np.ndarray, irisd0: float,
            change: float) -> np.ndarray:
    """Grow the pupil by ``change`` (diameter, model units) on an eyeball's front cap.

    Angles from the gaze axis are remapped piecewise linearly: [0, a0] -> [0, a1]
    (the pupil) and [a0, ai] -> [a1, ai] (the iris), where a0, a1, ai are the
    angles of the neutral pupil, the new pupil and the iris edge; each vertex keeps
    its distance to the eyeball centre.
    """
    r = V - pivot
    dist = np.linalg.norm(r, axis=1)
    along = r @ gaze
    cosang = np.divide(along, dist, out=np.ones_like(dist), where=dist > 0)
    ang = np.arccos(np.clip(cosang, -1.0, 1.0))
    radius = float(np.median(dist[along > 0])) if (along > 0).any() else float(dist.max())
    r0 = 0.5 * PUPIL_FRACTION * irisd0
    ri = 0.5 * IRIS_FRACTION * irisd0
    if radius <= ri:
        raise WorkbenchError("pupil dilation: the eyeball is smaller than its iris (IRISD0)")
    r1 = float(np.clip(r0 + 0.5 * change, 0.0, 0.95 * ri))
    a0, a1, ai = (float(np.arcsin(x / radius)) for x in (r0, r1, ri))
    inner = (ang > 0) & (ang <= a0) & (along > 0)
    ring = (ang > a0) & (ang < ai) & (along > 0)
    new = ang.copy()
    new[inner] = ang[inner] * (a1 / a0)
    new[ring] = a1 + (ang[ring] - a0) * (ai - a1) / (ai - a0)
    sel = inner | ring
    if not sel.any():
        return V
    perp = r[sel] - along[sel, None] * gaze
    perp /= np.linalg.norm(perp, axis=1)[:, None]
    out = np.array(V, dtype=np.float64)
    out[sel] = pivot + dist[sel, None] * (np.cos(new[sel])[:, None] * gaze
                                          + np.sin(new[sel])[:, None] * perp)
    return out


def _distance(model: FaceModel, kin: Kinematics, spec: tuple[str, float] | float | None,
              default: tuple[str, float], what: str, notes: list[str]) -> float:
    """A distance in model units from a number, a (FAPU, factor) pair or the default.

    When the default's FAPU cannot be measured on the model, it is estimated from the
    face size (:data:`FAPU_PER_SIZE`) and ``notes`` says so; a FAPU asked for
    explicitly must be measurable.
    """
    given = spec is not None
    spec = default if spec is None else spec
    if isinstance(spec, tuple):
        name, factor = spec
        try:
            value = float(factor) * kin.fapu.base(name)
        except FeaturePointError as exc:
            if given or name not in FAPU_PER_SIZE:
                raise FeaturePointError(
                    f"model {model.name!r}: the {what} is {factor} {name}0, but {exc}; "
                    f"pass {what}= in model units") from None
            value = float(factor) * FAPU_PER_SIZE[name] * model.size
            notes.append(f"{name}0 cannot be measured on this model: the {what} "
                         f"({factor} {name}0) is taken as {value:.4g} model units, "
                         f"{FAPU_PER_SIZE[name]} of the face size as on the generic faces")
    else:
        value = float(spec)
    if not (np.isfinite(value) and value > 0):
        raise WorkbenchError(f"{what} must be a positive distance, got {spec!r}")
    return value


def build_rig(
    model: FaceModel,
    depth: float | tuple[str, float] | None = None,
    margin: float | tuple[str, float] | None = None,
    cage_margin: float = 0.25,
    border: str = "smooth",
    metric: str = "length",
    copy_lips: bool = True,
) -> Rig:
    """Precompute the animation operator of a model.

    Parameters
    ----------
    model
        The neutral face: a skin part, feature points (bound to skin vertices
        for the points that move), optional eyeball / teeth / tongue parts.
    depth
        Edge depth of the influence regions: a distance in model units, a
        ``(FAPU name, factor)`` pair, or ``None`` for :data:`DEFAULT_DEPTH`
        (1.0 ES0). With ``metric="hops"`` converted to hops per feature point
        with the local mean edge length.
    margin
        Width of the smooth border band (and the growth of each point's
        topological cell), the same kinds of value; ``None`` for
        :data:`DEFAULT_MARGIN` (0.1 MW0).
    cage_margin
        Margin of the enclosing cage (fraction of the bounding-box diagonal).
    border
        ``"smooth"`` (the border rule) or ``"cut"``: Sibson weights cut off at the
        region border without the smooth factors, for comparison only (the skin
        then jumps at the border).
    metric
        How far a vertex is from a feature point over the surface: ``"length"``,
        the shortest path along mesh edges in model units
        (:func:`workbench.geometry.regions.edge_distance`), or ``"hops"``, Noh et al.'s
        edge depth (:func:`workbench.geometry.regions.edge_depth`) with each distance
        converted to hops by the local mean edge length.
    copy_lips
        Complete the inner/outer lip FAP pairs before moving anything
        (:func:`workbench.animation.motion.complete_lip_pairs`).

    Returns
    -------
    Rig
        Taken from the rig cache when the same model was rigged with the same options
        by the same code before (:mod:`workbench.animation.rigcache`).

    Raises
    ------
    FeaturePointError
        An explicitly given (FAPU, factor) distance needs a FAPU the model's points do
        not give (a default falls back to the face size, see :data:`FAPU_PER_SIZE`).
    WorkbenchError
        Sibson coordinates fail (coincident sites...) or a feature-point row is
        far from its unit row.
    """
    from workbench.animation import rigcache

    if border not in ("smooth", "cut"):
        raise WorkbenchError(f"border must be 'smooth' or 'cut', got {border!r}")
    if metric not in ("length", "hops"):
        raise WorkbenchError(f"metric must be 'length' or 'hops', got {metric!r}")
    if not model.feature_points:
        raise FeaturePointError(
            f"{model.provenance.source or model.name}: model {model.name!r} has no feature "
            "points: FAPs act through them, so there is "
            "nothing to rig (give a feature-point file, e.g. NAME.fp.json or an Xface .fdp)")
    model = with_eye_corners(model)  # lids need their corners (issue 14: song has none)
    kin = kinematics(model, copy_lips=copy_lips)
    notes: list[str] = []
    depth_mu = _distance(model, kin, depth, DEFAULT_DEPTH, "depth", notes)
    margin_mu = _distance(model, kin, margin, DEFAULT_MARGIN, "margin", notes)
    moves = moving_points(kin)
    key = rigcache.rig_key(model, kin, moves, depth=depth_mu, margin=margin_mu,
                           cage_margin=cage_margin, border=border, metric=metric)
    built = rigcache.load(key, (model.skin.n_vertices, len(kin.fp_ids)))
    if built is None:
        built = _skin_and_tongue(model, kin, moves, depth_mu, margin_mu, cage_margin, border,
                                 metric, notes)
        rigcache.store(key, built)
    pupils: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    if kin.fapu.IRISD0 is not None:
        for eye in kin.eyeballs.values():
            for name in eye.parts:
                pupils[name] = (eye.pivot, eye.gaze, float(kin.fapu.IRISD0))
    return Rig(model=model, kinematics=kin, W=built.W, depth=depth_mu, margin=margin_mu,
               metric=metric, extents=MappingProxyType(dict(built.extents)),
               tongue=built.tongue, row_error=built.row_error,
               notes=(*built.notes, *(f"FAP {f}: {why}" for f, why in kin.unsupported.items())),
               sites=built.sites, cache_key=key, _pupils=MappingProxyType(pupils))


def moving_points(kin: Kinematics) -> np.ndarray:
    """(K,) bool per feature point: a translation FAP or the tongue roll moves it."""
    moves = np.abs(kin.basis).sum(axis=(0, 2)) > 0
    if kin.tongue_axis is not None:
        for k in ("6.3", "6.4"):
            if k in kin.fp_ids:
                moves[kin.index(k)] = True
    return moves


@dataclass(frozen=True)
class Operators:
    """What a rig build computes from the model (and what the rig cache keeps).

    Attributes
    ----------
    W
        (n_skin, K) CSR skin operator.
    tongue
        (part name, (n_tongue, K) CSR operator) or ``None``.
    sites
        (M, 3) Sibson sites of the skin, model units.
    extents
        Feature point -> (depth, margin) of its region, in the metric's units.
    row_error
        Largest deviation of a feature-point row from its unit row before enforcement.
    notes
        Remarks from the build.
    """

    W: sp.csr_matrix
    tongue: tuple[str, sp.csr_matrix] | None
    sites: np.ndarray
    extents: Mapping[str, tuple[float, float]]
    row_error: float
    notes: tuple[str, ...]


def _skin_and_tongue(model: FaceModel, kin: Kinematics, moves: np.ndarray, depth: float,
                     margin: float, cage_margin: float, border: str, metric: str,
                     notes: list[str]) -> Operators:
    """The method's steps (:mod:`workbench.animation.influence`), in order."""
    skin = model.skin
    V, F = skin.vertices, skin.faces
    K = len(kin.fp_ids)
    sites = steps.skin_sites(model, kin, cage_margin, notes)
    S = steps.natural_neighbours(sites, V)
    extents: dict[str, tuple[float, float]] = {}
    coords, weights = S.data, np.zeros(S.nnz)
    if sites.k and not moves.any():
        notes.append("no skin feature point is moved by any FAP this model supports "
                     "(its FAPU may be unmeasurable): the skin stays still")
    if sites.k and moves.any():
        dist = steps.surface_distances(V, F, sites.vertex, depth, margin, metric, model.size,
                                       steps.distance_rows(sites, kin, moves))
        cells = steps.cell_rule(dist, sites, kin, moves)
        for s, owners in enumerate(sites.owners):
            for c in owners:
                if moves[c]:
                    extents[kin.fp_ids[c]] = (float(cells.spans[s, 0]), float(cells.spans[s, 1]))
        factors = steps.border_factors(S, dist, cells, border)
        coords, done = steps.exclude_masked_sites(S, factors, cells.moves, sites.positions, V)
        weights = steps.masked_weights(S, coords, done, factors, sites.k, cells.moves)
    W, row_error = steps.skin_operator(S, coords, weights, sites, moves, K, model.name)
    return Operators(W=W, tongue=_tongue_operator(model, kin, cage_margin), sites=sites.positions,
                     extents=extents, row_error=row_error, notes=tuple(notes))


def _tongue_operator(model: FaceModel, kin: Kinematics, cage_margin: float
                     ) -> tuple[str, sp.csr_matrix] | None:
    """Sibson operator of the tongue part on its own feature points, or None."""
    tongues = model.parts_with_role("tongue")
    if not tongues:
        return None
    part = max(tongues, key=lambda p: p.n_vertices)
    fps = [(kin.index(fp.id), fp) for fp in model.feature_points.values()
           if fp.bound and fp.part == part.name]
    if not fps:
        return None
    by_vertex: dict[int, list[int]] = {}
    for c, fp in fps:
        by_vertex.setdefault(int(fp.vertex), []).append(c)
    verts = np.array(sorted(by_vertex), dtype=np.int64)
    V = part.vertices
    cage = enclosing_cage(np.vstack([V, V[verts]]), margin=cage_margin)
    S = sibson_coordinates(np.vstack([V[verts], cage]), V).tocoo()
    keep = S.col < len(verts)
    rows, cols, data = [], [], []
    for r, s, w in zip(S.row[keep], S.col[keep], S.data[keep], strict=True):
        owners = by_vertex[int(verts[s])]
        for c in owners:
            rows.append(r)
            cols.append(c)
            data.append(w / len(owners))
    T = sp.csr_matrix((data, (rows, cols)), shape=(part.n_vertices, len(kin.fp_ids)))
    return part.name, T
