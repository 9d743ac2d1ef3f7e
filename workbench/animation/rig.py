"""The rig: one sparse operator that turns feature-point displacements into a posed face.

Method (``docs/animation.md`` has the pictures and the reasoning)
---------------------------------------------------------------
A FAP moves its feature point (:mod:`workbench.animation.motion`); the feature point moves
the skin vertices of its *influence region*, each by its Sibson coordinate times
a smooth border factor. For the skin::

    V_posed = V + W @ D        W: (n_skin, K) sparse, D: (K, 3) displacements

then the rigid part transforms and the head rotation. Everything in ``W`` is
derived from the model; nothing per model is drawn by hand.

Sites and Sibson coordinates
    The sites are the skin-bound feature points, the free feature points (7.1:
    fixed relative to the head, a sound anchor) and an enclosing cage
    (:func:`workbench.geometry.cage.enclosing_cage`) so that every skin vertex is inside
    their hull. Points bound to other parts (pupils, teeth, tongue) are left
    out: they move rigidly with their parts, so as fixed skin anchors they would
    hold the lips back when the jaw opens. ``S = sibson_coordinates(sites, V)``.
Influence region of feature point j (bound to vertex v_j)
    the intersection of
    1. the edge-depth region (Noh et al.): ``h_j(v) < depth_j`` hops from v_j;
    2. the natural-neighbour region: ``S[v, j] > 0``;
    3. the topological cell of j grown by the margin:
       ``beyond_j(v) = (h_j(v) - h_c(v)) / 2 < margin_j``, where ``h_c`` is the
       distance to the nearest *competitor* other than j: the slit corners
       (:data:`JUNCTIONS`) and the eyelid margins 3.1-3.4
       (:data:`COMPETITORS`). ``beyond_j`` is how far v lies past the bisector
       between j and that competitor. Across a slit the walk from j has to go
       round the corner, where the corner point (2.4, 3.7, ...) is nearer: a
       lower-lip vertex next to the mouth corner lies ``h(2.6, 2.4) / 2`` beyond
       the bisector of the upper-lip point 2.6, about MW0/8, more than the default
       margin, so upper-lip FAPs never reach the lower lip and vice versa (topology
       decides, not distance). The margin is also capped at half the distance from
       j to the nearest corner point, so that on a coarse mesh the rounding cannot
       carry a region round the corner. Other feature points, moving or not, do
       not bound cells: on open skin the Sibson coordinates already interpolate
       smoothly between neighbours, and a cell border between two of them cut a
       weight still near 0.5 over one margin (the crease lines across the cheeks
       of Crystal TTVS "emotions" frame 4, the folds under raised brows). The
       eyelid margins compete so that a raised brow or cheek leaves the lid edge
       to the lid FAPs.
Border rule
    ``W[v, j] = S[v, j] * psi((depth_j - h_j) / margin)
    * psi((margin_j - beyond_j) / (margin_j + inner_j))``, with ``psi`` the C1
    smoothstep ``3x^2 - 2x^3`` clamped to [0, 1]. Sibson coordinates already go
    to zero with a continuous derivative at the natural-neighbour border; the
    two factors bring the weight to zero with a continuous derivative at the
    other two borders instead of cutting it. The cell taper starts ``inner_j =
    min(margin, h_c(v_j) / 2)`` before the bisector, inside j's own cell, so it
    stays at least ``margin`` wide even where a corner caps ``margin_j`` and the
    factor is exactly 1 at the feature point itself (``beyond_j(v_j) = -h_c(v_j)
    / 2``). Measured in the tests: the weight changes across the border by less
    than 0.2 of the displacement and below the steepest step inside the region,
    against twice that for a plain cut.
Sites masked out leave the diagram
    Where a vertex loses a share E of its Sibson weight to masked sites (the
    lower red lip lies in the 3-D Voronoi cell of the upper-lip point 2.6, 0.3
    mm above 2.8), its coordinates are recomputed without the masked sites and
    blended in by ``psi((E - 0.1) / 0.3)`` (:data:`EXCLUDE_SHARE`,
    :func:`_exclude_masked`). A site leaves a vertex's diagram with the
    probability ``1 - f``, ``f`` its border factor there (the mean over a uniform
    threshold), so the coordinates change continuously where a factor reaches
    zero; a cut at ``f = 0`` folded the skin beside the mouth corners. Renormalising
    what was left instead (5-20 % of the weight on the lower lip of generic-b)
    folded the lip between its contours.
Renormalisation
    The weights of each vertex are divided by the sum of the masked weights
    of all sites (moving points masked, fixed points, free points and cage
    unmasked): the share of a site masked out by topology (the upper lip, seen
    from the lower lip) goes to the sites that may act there, so a lip between
    two of its points follows them as a whole instead of sagging between them.
    The divisor is at least :data:`RENORMALISE_FLOOR` (0.5): where most of the
    Sibson weight belonged to masked points (beyond their cells), dividing by
    nearly nothing would turn the smooth fall of a small weight into a step.
    The weight a vertex gives to fixed sites stays with them, so the skin
    stays where no FAP pulls it.
Default depth and margin
    Given as distances in FAPU so that they scale with the face: depth = 1.0 ES0
    (in practice the cell and the natural-neighbour region bound a region long
    before; the depth limits isolated points such as the ears), margin = 0.1 MW0
    (below the MW0/8 that keeps the lips apart; see above). With ``metric="hops"``
    each is converted to hops for each feature point with the *local* mean edge
    length (of the skin vertices within ``depth`` of the point), so a coarse and a
    fine mesh of the same face get regions of the same size. At least one hop each.
Feature-point rows
    A skin vertex carrying feature points has the Sibson unit row (the Lagrange
    property) and factor 1, so it moves by exactly its displacement; the rig
    checks this and then sets those rows exactly. Several feature points bound
    to one vertex share it and the vertex moves by the mean of their
    displacements (song.fdp binds the inner and the outer lip corner, 2.4 and
    8.3, 2.5 and 8.4, to one vertex each): there each point moves by value x
    FAPU only when the points' motions agree, as they do once the lip pairs
    are completed; otherwise by the mean. :attr:`Rig.notes` says so.
Other parts
    The tongue deforms with its own small operator: Sibson coordinates of its
    vertices with respect to its feature points (6.1-6.4) plus a cage around
    the tongue. Eyeballs, teeth and the other parts are rigid (their 4x4
    transforms come from the motion); pupil dilation remaps the eyeball's front
    cap radially about the gaze axis (the neutral pupil is IRISD0/3 across, the
    iris IRISD0) keeping each vertex's distance to the eyeball centre.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numba as nb
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from workbench.animation.fap import FapFrame
from workbench.animation.followers import carry_followers
from workbench.prepare.openings import with_eye_corners
from workbench.animation.motion import Kinematics, Motion, kinematics, motion
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry import regions
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates
from workbench.model import FaceModel, FeaturePoint

__all__ = ["DEFAULT_DEPTH", "DEFAULT_MARGIN", "Rig", "build_rig", "smoothstep"]

#: Default edge depth: (FAPU, multiple of its base distance) -> 1.0 ES0.
DEFAULT_DEPTH = ("ES", 1.0)
#: Default border margin: 0.1 MW0.
DEFAULT_MARGIN = ("MW", 0.1)
#: A FAPU base distance over the skin's bounding-box diagonal on the generic faces (ES0
#: 62.2 / 376.6 mm on generic-a, MW0 46.8): stands in for a default when the model's own
#: FAPU cannot be measured (Greta's FDP file has no pupils, so no ES0).
FAPU_PER_SIZE = {"ES": 0.165, "MW": 0.124}
#: Feature points where the contours on the two sides of a slit meet: the lip corners
#: (inner and outer) and the eye corners.
JUNCTIONS = frozenset({"2.4", "2.5", "8.3", "8.4", "3.7", "3.8", "3.11", "3.12"})
#: Feature points that bound the topological cells of the others (``docs/animation.md``):
#: the slit corners and the eyelid margins (3.1-3.4: the brow and the cheek must not
#: lift a lid edge the lid FAPs hold).
COMPETITORS = JUNCTIONS | frozenset({"3.1", "3.2", "3.3", "3.4"})
#: Masked-away Sibson share over which a vertex's coordinates pass from the full diagram
#: to the diagram without the masked sites (:func:`_exclude_masked`).
EXCLUDE_SHARE = (0.1, 0.4)
#: Smallest Sibson coordinate of a masked site for it to leave a vertex's diagram.
EXCLUDE_MIN = 0.02
#: Share of the full diagram's coordinates every vertex keeps (see :func:`_exclude_masked`).
EXCLUDE_KEEP = 0.05
#: Smallest divisor of the renormalisation (see the module docstring).
RENORMALISE_FLOOR = 0.5
#: A feature-point row may deviate from the unit row by this much before enforcement
#: is refused (larger means the Sibson coordinates are wrong, not rounded).
ROW_TOLERANCE = 1e-6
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


def smoothstep(x: np.ndarray) -> np.ndarray:
    """C1 step ``3x^2 - 2x^3`` on [0, 1], 0 below, 1 above."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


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
             head: bool = True) -> dict[str, np.ndarray]:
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
        for name, part in self.model.parts.items():
            V = part.vertices
            T = m.transforms.get(name)
            if H is not None:
                T = H if T is None else H @ T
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
        # parts resting on the skin (eyelashes) are carried along by it
        return carry_followers(self.model, out, H) if moving else out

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


def _exclude_masked(S: sp.csc_matrix, masked_rows: list[np.ndarray], masked: list[np.ndarray],
                    site_moves: np.ndarray, sites: np.ndarray, V: np.ndarray
                    ) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Sibson coordinates where the sites that may not act are left out of the diagram.

    Where most of a vertex's Sibson weight belongs to moving sites masked out by
    topology (the lower lip lies in the 3-D Voronoi cell of the upper-lip point
    0.3 mm above it), renormalising the rest cannot rebuild a sound interpolation.
    For such a vertex the coordinates are recomputed with the masked sites left
    out of the diagram, and blended in by the masked-away share ``E``: ``(1 - a) S
    + a S'``, ``a = (1 - EXCLUDE_KEEP) psi((E - EXCLUDE_SHARE[0]) /
    (EXCLUDE_SHARE[1] - EXCLUDE_SHARE[0]))``, so nothing changes where little is
    masked and the change is continuous in ``E``. ``S'`` is kept only where ``S >
    0`` and ``a < 1``: the natural-neighbour region (``S > 0``) stays that of the
    full diagram.

    Which sites leave follows their border factor ``f_s`` (the masked weight over
    the Sibson weight, 0 outside the site's region) continuously: a site of the pool
    (a moving site masked to zero where it holds at least :data:`EXCLUDE_MIN`) is in
    the diagram of a vertex when ``f_s >= t``, and ``S'`` is the mean over a
    threshold ``t`` uniform in [0, 1] — one diagram per interval between the
    distinct factors of the vertex, weighted by the interval's length. A site with
    ``f_s = 0`` always leaves, one with ``f_s = 1`` always stays, and ``S'`` is
    continuous in every factor. A pool site's share of ``S'`` is final (its factor
    acted as the probability of being in the diagram; multiplying by ``f_s`` again
    would steepen its fall); the other sites' share, like ``S``, gets its border
    factor afterwards. Leaving only the sites masked to zero (the first version)
    made ``S'`` jump where a factor reached zero: beside the mouth corner of
    generic-b the cheek point 5.1 stayed in one vertex's diagram with a factor of
    0.002 and took 0.4 of its weight there (masked away afterwards), left the
    neighbour's diagram and gave 0.49 to the corner 8.3 instead — the corner's
    weight fell from 0.86 to 0.25 over one edge, and raising the corner flipped 21
    triangles (``docs/animation.md``).
    Parameters
    ----------
    S
        (n, M) CSC Sibson coordinates of the skin vertices on ``sites``.
    masked_rows, masked
        Per feature-point site (the first ``len(masked)`` columns): the rows it
        keeps and its masked weights there.
    site_moves
        (len(masked),) bool, the sites that move (only those are masked).
    sites, V
        (M, 3) sites and (n, 3) skin vertices, model units.

    Returns
    -------
    blended : scipy.sparse.csc_matrix
        (n, M) ``(1 - a) S + a S'`` without the pool sites' share of ``S'``: the
        coordinates the border factors still apply to, non-zero only where ``S`` is.
    done : scipy.sparse.csc_matrix
        (n, M) ``a S'`` of the pool sites: masked weights already, added to the
        masked ``blended`` (rows of ``blended + done`` sum to 1 minus the share of
        ``S'`` that fell outside ``S > 0``; the renormalisation follows).
    """
    n = S.shape[0]
    S = sp.csc_matrix(S)
    S.sort_indices()
    lost = np.zeros(n)
    pool_set: set[int] = set()
    factors: dict[int, np.ndarray] = {}
    for s in np.flatnonzero(site_moves):
        col = S[:, [int(s)]]
        lost[col.indices] += col.data
        np.subtract.at(lost, masked_rows[s], masked[s])
        f = np.zeros(n)
        if len(masked_rows[s]):
            sib = col.data[np.searchsorted(col.indices, masked_rows[s])]
            f[masked_rows[s]] = np.minimum(masked[s] / sib, 1.0)
        factors[int(s)] = f
        # Only sites holding a real share somewhere leave diagrams: a site with a
        # sliver of weight changes little, and each distinct set costs a Sibson pass.
        big = col.indices[col.data >= EXCLUDE_MIN]
        if (f[big] == 0).any():
            pool_set.add(int(s))
    lo, hi = EXCLUDE_SHARE
    # At most 1 - EXCLUDE_KEEP: every natural neighbour of the full diagram keeps some
    # weight, so the natural-neighbour region stays the full diagram's.
    a = (1.0 - EXCLUDE_KEEP) * smoothstep((lost - lo) / (hi - lo))
    rows = np.flatnonzero(a > 0)
    if not rows.size or not pool_set:
        return S, sp.csc_matrix(S.shape)
    pool = np.array(sorted(pool_set))
    Fp = np.stack([factors[int(s)][rows] for s in pool], axis=1)  # (rows, pool)
    # Removing a site that is not a natural neighbour of a vertex leaves its Sibson
    # coordinates unchanged, so a vertex drops every pool site it does not keep (f = 0
    # there): vertices share few distinct sets, and each set costs one Sibson pass.
    groups: dict[tuple[int, ...], tuple[list[int], list[float]]] = {}
    for i, r in enumerate(rows):
        f = Fp[i]
        cuts = np.unique(np.concatenate([[0.0], f[(f > 0) & (f < 1)], [1.0]]))
        for t0, t1 in zip(cuts[:-1], cuts[1:], strict=True):
            # Threshold t in (t0, t1): the sites with f <= t0 leave.
            key = tuple(pool[f <= t0].tolist())
            members, share = groups.setdefault(key, ([], []))
            members.append(int(r))
            share.append(float(t1 - t0))
    S = sp.csr_matrix(S)
    out_rows, out_cols, out_data = [], [], []
    for gone, (members, share) in groups.items():
        keep = np.setdiff1d(np.arange(len(sites)), gone)
        Sg = sibson_coordinates(sites[keep], V[members]).tocoo()
        r, c = np.asarray(members)[Sg.row], keep[Sg.col]
        # The natural-neighbour region stays that of the full diagram (a site that
        # only becomes a neighbour once others are removed gains no weight).
        inside = np.asarray(S[r, c]).ravel() > 0
        w = np.asarray(share)[Sg.row]
        out_rows.append(r[inside])
        out_cols.append(c[inside])
        out_data.append((a[r] * w * Sg.data)[inside])
    r, c, d = (np.concatenate(x) for x in (out_rows, out_cols, out_data))
    # The pool sites' share of S' is masked already (a site is in the diagram with
    # the probability f_s); the other sites' share gets its border factor as S does.
    pooled = np.isin(c, pool)
    scale = np.ones(n)
    scale[rows] = 1.0 - a[rows]
    blended = sp.diags(scale) @ S + sp.csr_matrix(
        (d[~pooled], (r[~pooled], c[~pooled])), shape=S.shape)
    blended.eliminate_zeros()
    done = sp.csc_matrix((d[pooled], (r[pooled], c[pooled])), shape=S.shape)
    done.sum_duplicates()
    return sp.csc_matrix(blended), done


#: How far (in units of the vertex's mean edge length) a feature-point site is moved off a
#: coincident twin vertex, into the vertex's own side: enough for Qhull, nothing to see.
TWIN_OFFSET = 1e-3


def _apart(V: np.ndarray, F: np.ndarray, site_vertex: np.ndarray, tol: float
           ) -> tuple[np.ndarray, list[list[int]]]:
    """Site positions of ``site_vertex``, with coincident vertices (the two lips of a closed
    slit, as CANDIDE-3 has them) moved apart towards their own one-ring's centroid.

    Returns the (k, 3) positions and the groups of coincident site vertices.
    """
    P = V[site_vertex].copy()
    if len(P) < 2:
        return P, []
    close = cKDTree(P).query_pairs(tol, output_type="ndarray")
    if not len(close):
        return P, []
    A = regions.vertex_adjacency(F, len(V))
    pairs = sp.coo_matrix((np.ones(len(close)), (close[:, 0], close[:, 1])),
                          shape=(len(P), len(P)))
    _, label = connected_components(pairs, directed=False)
    sizes = np.bincount(label)
    twins = [np.flatnonzero(label == c) for c in np.flatnonzero(sizes > 1)]
    for g in twins:
        for k in g:
            v = int(site_vertex[k])
            ring = A[v].indices
            if not len(ring):
                continue
            towards = V[ring].mean(axis=0) - V[v]
            length = float(np.linalg.norm(towards))
            if length > 0:
                edge = float(np.linalg.norm(V[ring] - V[v], axis=1).mean())
                P[k] = V[v] + TWIN_OFFSET * edge * towards / length
    return P, [[int(site_vertex[k]) for k in g] for g in twins]


def _sibson_with_cage(sites: np.ndarray, queries: np.ndarray, cage_margin: float
                      ) -> tuple[np.ndarray, sp.csr_matrix]:
    cage = enclosing_cage(np.vstack([queries, sites]), margin=cage_margin)
    all_sites = np.vstack([sites, cage])
    return all_sites, sibson_coordinates(all_sites, queries)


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

    Raises
    ------
    FeaturePointError
        An explicitly given (FAPU, factor) distance needs a FAPU the model's points do
        not give (a default falls back to the face size, see :data:`FAPU_PER_SIZE`).
    WorkbenchError
        Sibson coordinates fail (coincident sites...) or a feature-point row is
        far from its unit row.
    """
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
    skin = model.skin
    V, F = skin.vertices, skin.faces
    n, K = len(V), len(kin.fp_ids)

    # Skin-bound feature points, grouped by vertex (one site per vertex).
    on_skin = [(i, fp) for i, fp in enumerate(model.feature_points.values())
               if fp.bound and fp.part == skin.name]
    by_vertex: dict[int, list[int]] = {}
    for i, fp in on_skin:
        by_vertex.setdefault(int(fp.vertex), []).append(i)
    for v, cols in by_vertex.items():
        if len(cols) > 1:
            ids = ", ".join(kin.fp_ids[c] for c in cols)
            notes.append(f"feature points {ids} share skin vertex {v}: it moves by their mean")
    site_vertex = np.array(sorted(by_vertex), dtype=np.int64)
    diag = model.size
    site_pos, twins = _apart(V, F, site_vertex, 1e-9 * diag)
    if twins:
        ids = "; ".join(", ".join(kin.fp_ids[c] for v in g for c in by_vertex[int(v)])
                        for g in twins)
        notes.append(f"feature points on coincident vertices (a closed slit: {ids}): their "
                     f"Delaunay sites are set {TWIN_OFFSET:g} of an edge apart, each into "
                     "its own side")
    sites = [site_pos]
    for fp in model.feature_points.values():
        if not fp.bound:
            near = np.linalg.norm(V[site_vertex] - fp.position, axis=1) if len(site_vertex) else []
            if len(near) and np.min(near) < 1e-9 * diag:
                continue  # coincides with a skin point: already a site
            sites.append(fp.position[None])
    all_sites, S = _sibson_with_cage(np.vstack(sites), V, cage_margin)
    S = sp.csc_matrix(S)

    # Which feature points move at all (translation FAPs or the tongue roll).
    moves = np.abs(kin.basis).sum(axis=(0, 2)) > 0
    if kin.tongue_axis is not None:
        for k in ("6.3", "6.4"):
            if k in kin.fp_ids:
                moves[kin.index(k)] = True
    extents: dict[str, tuple[float, float]] = {}
    n_fp_sites = len(site_vertex)
    # Masked Sibson weights S[v, s] * phi_s(v) of every skin feature-point site; the
    # other sites (free points, cage) keep their Sibson weight (phi = 1).
    masked = [np.zeros(0)] * n_fp_sites
    masked_rows = [np.zeros(0, dtype=np.int64)] * n_fp_sites
    if n_fp_sites and not moves.any():
        notes.append("no skin feature point is moved by any FAP this model supports "
                     "(its FAPU may be unmeasurable): the skin stays still")
    if n_fp_sites and moves.any():
        if metric == "hops":
            # Hop counts; each distance converted with the local mean edge length.
            A = regions.vertex_adjacency(F, n)
            edge = regions.vertex_edge_length(V, F)
            tree = cKDTree(V)
            local = []
            for v in site_vertex:
                e = edge[tree.query_ball_point(V[v], depth_mu)]
                ell = float(e[e > 0].mean()) if (e > 0).any() else float(edge[edge > 0].mean())
                local.append((max(1, round(depth_mu / ell)), max(1, round(margin_mu / ell))))
            limit = max(d for d, _ in local)
            h = regions.edge_depth(None, n, site_vertex, limit, adjacency=A)
            step = 1.0  # the smallest margin: one hop
        else:
            local = [(depth_mu, margin_mu)] * n_fp_sites
            h = regions.edge_distance(V, F, site_vertex, depth_mu)
            edge = regions.vertex_edge_length(V, F)
            step = 1e-6 * model.size  # a margin must stay positive
        is_junction = np.array([any(kin.fp_ids[c] in JUNCTIONS for c in by_vertex[v])
                                for v in site_vertex])
        junctions = site_vertex[is_junction]
        site_moves = np.array([any(moves[c] for c in by_vertex[v]) for v in site_vertex])
        # The competitors that bound a cell: the slit corners and the eyelid margins
        # (see the module docstring). The other points, moving or not, interpolate
        # through their Sibson weights: a cell border between two of them cut a
        # weight still near 0.5 over one margin (creases, folds).
        competing = np.array([any(kin.fp_ids[c] in COMPETITORS for c in by_vertex[v])
                              for v in site_vertex])
        comp_rows = np.flatnonzero(competing)

        def rival(s: int, cols: np.ndarray) -> np.ndarray:
            """Distance to the nearest competitor of site s other than s itself."""
            others = comp_rows[comp_rows != s]
            if not others.size:
                return np.full(len(cols), np.inf)
            return h[np.ix_(others, cols)].min(axis=0)

        spans = []
        for s, v in enumerate(site_vertex):
            d_j, m_j = local[s]
            inner = m_j
            # Never reach past a corner where the two sides of a slit meet: cap the
            # margin at half the distance to the nearest such corner point.
            if junctions.size and not is_junction[s]:
                c = int(np.argmin(h[s, junctions]))
                nearest = float(h[s, junctions[c]])
                if np.isfinite(nearest):
                    # A path may pass beside the corner vertex rather than through it:
                    # one edge (at the corner) of slack for the length metric.
                    half = (nearest // 2 if metric == "hops"
                            else 0.5 * nearest - float(edge[junctions[c]]))
                    m_j = max(step, min(m_j, half))
            # The taper starts `inner` before the bisector (inside j's own cell), so it
            # is m_j + inner wide however close the corner; at most half-way back to j,
            # which keeps the factor 1 at the feature point itself.
            near = float(rival(s, np.array([int(v)]))[0])
            if np.isfinite(near):
                inner = min(inner, 0.5 * near)
            spans.append((d_j, m_j, inner, local[s][1]))
            for c in by_vertex[int(v)]:
                if moves[c]:
                    extents[kin.fp_ids[c]] = (float(d_j), float(m_j))

        def factor(s: int, rows: np.ndarray) -> np.ndarray:
            """Border factor of moving site s at skin vertices ``rows`` (0 outside)."""
            d_j, m_j, inner, band = spans[s]
            hj = h[s, rows]
            with np.errstate(invalid="ignore"):  # inf - inf beyond the depth limit
                beyond = 0.5 * (hj - rival(s, rows))
            keep = (hj < d_j) & (beyond < m_j)
            out = np.zeros(len(rows))
            if border == "cut" or m_j <= 0:
                out[keep] = 1.0
            else:
                out[keep] = smoothstep((d_j - hj[keep]) / band) * smoothstep(
                    (m_j - beyond[keep]) / (m_j + inner))
            return out

        def mask(S: sp.csc_matrix, done: sp.csc_matrix | None = None) -> None:
            for s in range(n_fp_sites):
                col = S[:, [s]]
                idx, sib = col.indices, col.data
                if not site_moves[s]:
                    # A fixed point only anchors: it keeps its plain Sibson weight.
                    masked_rows[s], masked[s] = idx, sib
                    continue
                w = sib * factor(s, idx)
                if done is not None:  # weights the exclusion has masked already
                    extra = done[:, [s]]
                    w = w + np.asarray(extra[idx].toarray()).ravel() if extra.nnz else w
                keep = w > 0
                masked_rows[s], masked[s] = idx[keep], w[keep]

        mask(S)
        S, done = _exclude_masked(S, masked_rows, masked, site_moves, all_sites, V)
        mask(S, done)
    # Renormalise over the admissible sites: the share of a site masked out by
    # topology (the upper lip, seen from the lower lip) goes to the sites that may
    # act there, so a lip between two of its points follows them as a whole.
    total = np.asarray(S[:, n_fp_sites:].sum(axis=1)).ravel()
    for rows_, w in zip(masked_rows, masked, strict=True):
        np.add.at(total, rows_, w)
    # Bounded: where most of the Sibson weight was masked away, a full
    # renormalisation would divide by nearly nothing and turn the smooth fall of a
    # small weight into a step (0/0); at most a factor 1 / RENORMALISE_FLOOR.
    denom = np.maximum(total, RENORMALISE_FLOOR)
    cols_rows, cols_idx, cols_data = [], [], []
    for s, v in enumerate(site_vertex):
        owners = by_vertex[int(v)]
        for c in owners:
            if moves[c] and len(masked_rows[s]):
                r = masked_rows[s]
                cols_rows.append(r)
                cols_idx.append(np.full(len(r), c))
                cols_data.append(masked[s] / denom[r] / len(owners))
    W = sp.csr_matrix(
        (np.concatenate(cols_data) if cols_data else np.zeros(0),
         (np.concatenate(cols_rows) if cols_rows else np.zeros(0, int),
          np.concatenate(cols_idx) if cols_idx else np.zeros(0, int))),
        shape=(n, K))

    # Feature-point rows: the unit row (shared equally by the points on one vertex).
    W = W.tolil()
    row_error = 0.0
    twin_vertices = {int(v) for g in twins for v in g}
    for v, cols in by_vertex.items():
        want = np.zeros(K)
        for c in cols:
            if moves[c]:
                want[c] = 1.0 / len(cols)
        got = W[v].toarray().ravel()
        if v not in twin_vertices:  # a twin's site is beside it, not on it
            row_error = max(row_error, float(np.abs(got - want).max()))
        W[v] = want
    if row_error > ROW_TOLERANCE:
        raise WorkbenchError(
            f"model {model.name!r}: a feature-point row is {row_error:.3g} away from its unit "
            f"row (Sibson coordinates at a site must be a unit vector)")
    W = sp.csr_matrix(W)
    W.eliminate_zeros()
    W.sort_indices()

    tongue = _tongue_operator(model, kin, cage_margin)
    pupils: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    if kin.fapu.IRISD0 is not None:
        for eye in kin.eyeballs.values():
            for name in eye.parts:
                pupils[name] = (eye.pivot, eye.gaze, float(kin.fapu.IRISD0))
    for f, why in kin.unsupported.items():
        notes.append(f"FAP {f}: {why}")
    return Rig(model=model, kinematics=kin, W=W, depth=depth_mu, margin=margin_mu,
               metric=metric, extents=MappingProxyType(extents), tongue=tongue, row_error=row_error,
               notes=tuple(notes), sites=all_sites, _pupils=MappingProxyType(pupils))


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
    S = _sibson_with_cage(part.vertices[verts], part.vertices, cage_margin)[1].tocoo()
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
