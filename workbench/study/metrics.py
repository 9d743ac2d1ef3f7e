"""What the study measures of one posed face: pure functions over numpy arrays.

For one (method, model, FAP) the rig poses the skin (``V`` neutral, ``P`` posed, model units)
and the FAP asks its feature point to move by ``m`` FAPU (the FAP value times the length of
its direction, :func:`fap_motion`). Then

- **feature-point error** (FAPU): the largest distance between a skin feature point's posed
  position and neutral + asked displacement, over all skin points (every method must give 0);
- **region fraction**: the skin area around the vertices that move by more than
  :data:`MOVED` of the feature-point motion, over the whole skin's area (a third of each
  triangle's area to each corner);
- **smoothness**: flipped triangles (normal turned over), the largest change of a dihedral
  angle (radians) over the interior edges, the largest edge strain ``|l / l0 - 1|``;
- **leakage** (fraction of the feature-point motion): the largest motion of a vertex on the
  other side of the mouth or eye opening, for FAPs of a lip or eyelid contour (the bands of
  :func:`contour_bands`); NaN for other FAPs;
- **cross-model dependence**: see :func:`carry_over` and :func:`dependence`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from workbench.geometry import regions, topology
from workbench.model import FaceModel

#: A vertex counts as moved when it moves by more than this fraction of the FP motion.
MOVED = 1e-3
#: The feature points on each side of the mouth and eye openings, per opening (corners, where
#: the two sides meet, are on neither).
CONTOURS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "mouth": (("2.2", "2.6", "2.7", "8.1", "8.5", "8.6"),
              ("2.3", "2.8", "2.9", "8.2", "8.7", "8.8")),
    "left eye": (("3.1",), ("3.3",)),
    "right eye": (("3.2",), ("3.4",)),
}
#: Half-width of a contour band, fraction of the opening's width (MW0 for the mouth, the eye
#: corner distance for an eye): the lip or lid vertices a contour point owns.
BAND = 0.25
#: A reference vertex is covered by a calibrated model when one of its vertices lies within
#: this fraction of the reference's ES0.
COVER = 0.08
#: Fields of a FAP are compared over the reference vertices within this many ES0 of its
#: feature point on the reference (:func:`comparison_domain`).
DOMAIN = 1.0
#: Without such a domain (``.fap`` frames), where either of two fields moves by more than
#: this fraction of the FP motion their difference counts.
SUPPORT = 1e-2


@dataclass(frozen=True)
class SkinGeometry:
    """What the metrics need of a neutral skin, computed once per model."""

    faces: np.ndarray        # (m, 3)
    edges: np.ndarray        # (e, 2) unique edges
    edge_length: np.ndarray  # (e,) neutral lengths, model units
    hinges: np.ndarray       # (h, 2) face pairs sharing an interior manifold edge
    vertex_area: np.ndarray  # (n,) a third of the incident triangles' area
    area: float              # total skin area, model units squared

    @classmethod
    def of(cls, V: np.ndarray, F: np.ndarray) -> SkinGeometry:
        """Geometry of the neutral skin ``V`` (n, 3), ``F`` (m, 3)."""
        F = np.asarray(F, dtype=np.int64)
        E = topology.edges(F)
        A = topology.face_areas(V, F)
        va = np.zeros(len(V))
        np.add.at(va, F.ravel(), np.repeat(A / 3.0, 3))
        # Face pairs across each edge used by exactly two faces.
        key = np.sort(np.stack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1), axis=2)
        _, inv, cnt = np.unique(key.reshape(-1, 2), axis=0, return_inverse=True,
                                return_counts=True)
        face = np.repeat(np.arange(len(F)), 3)[np.argsort(inv.ravel(), kind="stable")]
        start = np.r_[0, np.cumsum(cnt)[:-1]][cnt == 2]
        hinges = np.stack([face[start], face[start + 1]], axis=1)
        L = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
        return cls(F, E, L, hinges, va, float(A.sum()))


def fap_motion(direction: Sequence[float], value: float) -> float:
    """Feature-point motion asked by a translation FAP, FAPU (``|value| * |direction|``)."""
    return float(abs(value) * np.linalg.norm(direction))


def feature_point_error(model: FaceModel, posed: np.ndarray, asked: Mapping[str, np.ndarray],
                        unit: float) -> float:
    """Largest distance of a skin feature point from neutral + asked displacement, FAPU.

    Parameters
    ----------
    model
        The neutral face.
    posed
        (n, 3) posed skin, model units.
    asked
        Feature point id -> asked displacement (3,), model units (the motion's).
    unit
        Model units per FAPU of the FAP.
    """
    skin = model.skin
    worst = 0.0
    for k, fp in model.feature_points.items():
        if fp.bound and fp.part == skin.name and k in asked:
            err = np.linalg.norm(posed[fp.vertex] - (skin.vertices[fp.vertex] + asked[k]))
            worst = max(worst, float(err))
    return worst / unit


def moved(field: np.ndarray, motion: float) -> np.ndarray:
    """(n,) bool: vertices whose displacement (n, 3) exceeds :data:`MOVED` of ``motion``."""
    return np.linalg.norm(field, axis=1) > MOVED * motion


def region_fraction(geom: SkinGeometry, moving: np.ndarray) -> float:
    """Share of the skin area around the moving vertices (0..1)."""
    return float(geom.vertex_area[moving].sum() / geom.area) if geom.area > 0 else 0.0


def _normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    T = V[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def smoothness(geom: SkinGeometry, V: np.ndarray, P: np.ndarray) -> dict[str, float]:
    """Flipped triangles, largest dihedral-angle change (radians), largest edge strain.

    Parameters
    ----------
    geom
        :class:`SkinGeometry` of the neutral skin ``V``.
    V, P
        (n, 3) neutral and posed skin, model units.
    """
    flipped = len(topology.flipped_faces_against(V, P, geom.faces))
    dihedral = 0.0
    if len(geom.hinges):
        a, b = geom.hinges[:, 0], geom.hinges[:, 1]
        n0, n1 = _normals(V, geom.faces), _normals(P, geom.faces)
        ang0 = np.arccos(np.clip((n0[a] * n0[b]).sum(axis=1), -1.0, 1.0))
        ang1 = np.arccos(np.clip((n1[a] * n1[b]).sum(axis=1), -1.0, 1.0))
        dihedral = float(np.abs(ang1 - ang0).max())
    L1 = np.linalg.norm(P[geom.edges[:, 0]] - P[geom.edges[:, 1]], axis=1)
    ok = geom.edge_length > 0
    strain = float(np.abs(L1[ok] / geom.edge_length[ok] - 1.0).max()) if ok.any() else 0.0
    return {"flipped_triangles": flipped, "max_dihedral_change": dihedral,
            "max_edge_strain": strain}


def contour_bands(model: FaceModel) -> dict[str, np.ndarray]:
    """Skin vertices of each side of the mouth and eye openings, by contour point.

    A vertex belongs to the band of contour point c when c is its nearest contour point of
    that opening over the surface (shortest path along edges, so the way from one lip to the
    other goes round the mouth corner) and lies within :data:`BAND` of the opening's width of
    it. Returns ``{fp id: vertex indices}`` for the points the model has (both sides of an
    opening needed).
    """
    skin = model.skin
    V, F = skin.vertices, skin.faces
    out: dict[str, np.ndarray] = {}
    for opening, (upper, lower) in CONTOURS.items():
        ids = [k for k in (*upper, *lower) if k in model.feature_points
               and model.feature_points[k].part == skin.name]
        if not any(k in upper for k in ids) or not any(k in lower for k in ids):
            continue
        width = _opening_width(model, opening)
        if width is None:
            continue
        seeds = np.array([model.feature_points[k].vertex for k in ids])
        d = regions.edge_distance(V, F, seeds, BAND * width)
        nearest = np.argmin(d, axis=0)
        near = np.isfinite(d.min(axis=0))
        for r, k in enumerate(ids):
            out[k] = np.flatnonzero(near & (nearest == r))
    return out


def _opening_width(model: FaceModel, opening: str) -> float | None:
    corners = {"mouth": ("8.4", "8.3"), "left eye": ("3.7", "3.11"),
               "right eye": ("3.8", "3.12")}[opening]
    if not all(k in model.feature_points for k in corners):
        return None
    w = float(np.linalg.norm(model.position(corners[0]) - model.position(corners[1])))
    return w if w > 0 else None


def leakage(fp_id: str, field: np.ndarray, bands: Mapping[str, np.ndarray], motion: float,
            unit: float) -> float:
    """Largest motion across the opening from a contour FAP, fraction of the FP motion.

    Parameters
    ----------
    fp_id
        The FAP's feature point.
    field
        (n, 3) skin displacement, model units.
    bands
        :func:`contour_bands` of the model.
    motion
        The FAP's feature-point motion, FAPU; ``unit`` model units per FAPU.

    Returns
    -------
    float
        NaN when ``fp_id`` is on no contour (or the model lacks the other side).
    """
    for upper, lower in CONTOURS.values():
        side = upper if fp_id in upper else lower if fp_id in lower else None
        if side is None:
            continue
        other = lower if side is upper else upper
        verts = [bands[k] for k in other if k in bands]
        if not verts or fp_id not in bands:
            return float("nan")
        v = np.concatenate(verts)
        if not len(v) or motion <= 0:
            return 0.0
        return float(np.linalg.norm(field[v], axis=1).max() / unit / motion)
    return float("nan")


# -- cross-model dependence ------------------------------------------------------------


@dataclass(frozen=True)
class CarryOver:
    """How a model's skin field reaches the reference face after calibration.

    Attributes
    ----------
    source
        (n_ref,) index of the calibrated model's vertex nearest to each reference vertex.
    covered
        (n_ref,) bool: that vertex lies within :data:`COVER` ES0 of the reference vertex
        (a face mask covers only the front of a whole head).
    rotation
        (3, 3) rotation of the calibration's global similarity: a displacement of the model
        turns with it.
    """

    source: np.ndarray
    covered: np.ndarray
    rotation: np.ndarray


def carry_over(calibrated_skin: np.ndarray, reference_skin: np.ndarray, rotation: np.ndarray,
               reference_es0: float) -> CarryOver:
    """The nearest-vertex map from the reference skin to a model calibrated onto it.

    Parameters
    ----------
    calibrated_skin
        (n, 3) the model's skin after :func:`workbench.prepare.calibrate.calibrate` onto the
        reference's feature points, reference units.
    reference_skin
        (n_ref, 3) the reference's skin.
    rotation
        The calibration similarity's rotation.
    reference_es0
        ES0 of the reference, its units.
    """
    d, idx = cKDTree(calibrated_skin).query(reference_skin)
    return CarryOver(idx.astype(np.int64), d <= COVER * reference_es0, np.asarray(rotation))


def carried_field(field: np.ndarray, unit: float, carry: CarryOver) -> np.ndarray:
    """(n_ref, 3) a model's displacement field in its own FAPU on the reference face
    (NaN where not covered)."""
    out = (field[carry.source] / unit) @ carry.rotation.T
    out[~carry.covered] = np.nan
    return out


def dependence(fields: Mapping[str, np.ndarray], motion: float,
               domain: np.ndarray | None = None) -> dict[str, float]:
    """Each model's field against the mean of the others', RMS over a domain / motion.

    Parameters
    ----------
    fields
        Model name -> :func:`carried_field` (n_ref, 3), FAPU, NaN where not covered.
    motion
        The FAP's feature-point motion, FAPU.
    domain
        (n_ref,) bool: the reference vertices compared (:func:`comparison_domain`, the same
        for every method, so that a method moving more skin is not rewarded with a larger,
        quieter domain). ``None``: where either field moves by more than :data:`SUPPORT` of
        the motion.

    Returns
    -------
    dict
        Model name -> RMS of ``|f_model - mean(f_others)|`` over the domain's vertices both
        cover, divided by ``motion``. NaN for a model with no other model to compare with, or
        nothing to compare.
    """
    names = list(fields)
    out: dict[str, float] = {}
    if motion <= 0:
        return dict.fromkeys(names, float("nan"))
    stack = np.stack([fields[k] for k in names])  # (M, n_ref, 3)
    valid = np.isfinite(stack).all(axis=2)
    for i, k in enumerate(names):
        others = [j for j in range(len(names)) if j != i]
        if not others:
            out[k] = float("nan")
            continue
        cnt = valid[others].sum(axis=0)
        mean = np.where(valid[others][..., None], stack[others], 0.0).sum(axis=0)
        mean = mean / np.maximum(cnt, 1)[:, None]
        both = valid[i] & (cnt > 0)
        mine = np.where(valid[i][:, None], stack[i], 0.0)
        if domain is not None:
            support = both & domain
        else:
            support = both & ((np.linalg.norm(mine, axis=1) > SUPPORT * motion)
                              | (np.linalg.norm(mean, axis=1) > SUPPORT * motion))
        if not support.any():
            out[k] = float("nan")
            continue
        diff = np.linalg.norm(mine[support] - mean[support], axis=1)
        out[k] = float(np.sqrt(np.mean(diff ** 2)) / motion)
    return out


def comparison_domain(reference_skin: np.ndarray, centre: np.ndarray, radius: float
                      ) -> np.ndarray:
    """(n_ref,) bool: reference skin vertices within ``radius`` (its units) of ``centre``."""
    return np.linalg.norm(reference_skin - centre, axis=1) <= radius
