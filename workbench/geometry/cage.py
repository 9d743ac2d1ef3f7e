"""Enclosing control points (the "cage") for Dirichlet free-form deformation.

Sibson coordinates are only defined inside the convex hull of the sites, and
feature points lie nearly on the face surface, so most mesh vertices are outside
their hull. DFFD (Moccozet & Magnenat-Thalmann 1997) adds control points around
the model: :func:`enclosing_cage` places them on an expanded bounding box, and
:func:`move_cage` says where they go when the feature points move (calibration).

All positions are in model units.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

from workbench.errors import WorkbenchError

#: Irrational step of the additive recurrence that spreads the cage's radial
#: offsets (the golden-ratio conjugate: consecutive values are far apart, and no
#: two are equal).
_STEP = 0.6180339887498949
_PHASE = 0.5 * (np.sqrt(2.0) - 1.0)

CageRule = Literal["fixed", "similarity", "affine"]


def _points(a: np.ndarray, what: str) -> np.ndarray:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise WorkbenchError(f"{what}: expected an (n, 3) array, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise WorkbenchError(f"{what}: contains non-finite coordinates")
    return p


def enclosing_cage(
    points: np.ndarray, margin: float = 0.25, *, divisions: int = 2, jitter: float = 0.1
) -> np.ndarray:
    """Control points whose convex hull holds every point with a clear margin.

    The cage points lie on the bounding box of ``points`` grown by
    ``margin * diagonal`` on every side, on a ``divisions x divisions`` lattice on
    each face (``divisions=1``: the 8 corners; ``2``: corners, edge midpoints and
    face centres, 26 points), each then pushed away from the box centre by its own
    factor in ``[1, 1 + jitter)``.

    The push breaks the ties a perfect box would create (its 8 corners are
    co-spherical, its lattice points co-planar and co-circular, which make flat
    Delaunay tetrahedra): the factors come from an additive recurrence with an
    irrational step, so they are all different, and being radial and >= 1 they
    keep every cage point outside the grown box. The hull of the pushed corners
    contains the grown box, so every input point is at least
    ``margin * diagonal`` inside the cage's hull.

    Parameters
    ----------
    points
        (n, 3) positions in model units that must end up strictly inside (mesh
        vertices and feature points), n >= 1, not all coincident.
    margin
        Growth of the bounding box on each side, as a fraction of its diagonal
        (> 0).
    divisions
        Lattice intervals per box edge (>= 1).
    jitter
        Largest extra radial push, as a fraction of the distance to the centre
        (0 <= jitter < 1; 0 gives the exact, degenerate, lattice).

    Returns
    -------
    numpy.ndarray
        (K, 3) float64 cage points, K = (divisions + 1)^3 - (divisions - 1)^3.

    Raises
    ------
    WorkbenchError
        Bad shapes, non-finite values, coincident points or parameters out of range.
    """
    p = _points(points, "points")
    if len(p) == 0:
        raise WorkbenchError("points: need at least one point to enclose")
    if not margin > 0:
        raise WorkbenchError(f"margin: must be > 0, got {margin}")
    if int(divisions) != divisions or divisions < 1:
        raise WorkbenchError(f"divisions: must be an integer >= 1, got {divisions}")
    if not 0 <= jitter < 1:
        raise WorkbenchError(f"jitter: must be in [0, 1), got {jitter}")
    lo, hi = p.min(axis=0), p.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    if diag == 0.0:
        raise WorkbenchError("points: all points coincide; a cage needs an extent")
    lo, hi = lo - margin * diag, hi + margin * diag
    t = np.linspace(0.0, 1.0, int(divisions) + 1)
    u = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
    u = u[((u == 0.0) | (u == 1.0)).any(axis=1)]  # the box surface only
    box = lo + u * (hi - lo)
    centre = 0.5 * (lo + hi)
    k = np.arange(len(box))
    push = 1.0 + jitter * np.mod(_PHASE + k * _STEP, 1.0)
    return centre + (box - centre) * push[:, None]


class Similarity(NamedTuple):
    """``y = scale * rotation @ x + translation`` (model units)."""

    scale: float
    rotation: np.ndarray  # (3, 3) proper rotation, det = +1
    translation: np.ndarray  # (3,)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map (n, 3) points; returns a new (n, 3) array."""
        p = np.asarray(points, dtype=np.float64)
        return self.scale * p @ self.rotation.T + self.translation


def _pair(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s, d = _points(src, "src"), _points(dst, "dst")
    if s.shape != d.shape:
        raise WorkbenchError(f"src and dst: shapes differ ({s.shape} vs {d.shape})")
    return s, d


def fit_similarity(src: np.ndarray, dst: np.ndarray) -> Similarity:
    """Least-squares similarity ``dst ~ s R src + t`` (Umeyama 1991).

    Parameters
    ----------
    src, dst
        (n, 3) corresponding points in model units, n >= 3, ``src`` not collinear.

    Returns
    -------
    Similarity
        Minimises ``sum |dst_i - (s R src_i + t)|^2`` over scales ``s > 0``,
        proper rotations ``R`` and translations ``t`` (a reflection is never
        returned, even when it would fit better).

    Raises
    ------
    WorkbenchError
        Shape mismatch, fewer than 3 points, or collinear ``src`` (the rotation
        about that line would be arbitrary).
    """
    s, d = _pair(src, dst)
    if len(s) < 3:
        raise WorkbenchError(f"fit_similarity: need at least 3 point pairs, got {len(s)}")
    ms, md = s.mean(axis=0), d.mean(axis=0)
    xs, xd = s - ms, d - md
    sv = np.linalg.svd(xs, compute_uv=False)
    if sv[1] <= 1e-12 * sv[0]:
        raise WorkbenchError("fit_similarity: the source points are collinear")
    cov = xd.T @ xs / len(s)
    U, D, Vt = np.linalg.svd(cov)
    flip = np.ones(3)
    flip[2] = np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0
    R = (U * flip) @ Vt
    var = float((xs * xs).sum() / len(s))
    scale = float((D * flip).sum() / var)
    return Similarity(scale, R, md - scale * R @ ms)


def fit_affine(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares affine map ``dst ~ A src + t``.

    Parameters
    ----------
    src, dst
        (n, 3) corresponding points in model units, n >= 4, ``src`` not coplanar.

    Returns
    -------
    (A, t)
        (3, 3) matrix and (3,) translation.

    Raises
    ------
    WorkbenchError
        Shape mismatch, fewer than 4 points, or coplanar ``src``.
    """
    s, d = _pair(src, dst)
    if len(s) < 4:
        raise WorkbenchError(f"fit_affine: need at least 4 point pairs, got {len(s)}")
    ms, md = s.mean(axis=0), d.mean(axis=0)
    xs = s - ms
    sv = np.linalg.svd(xs, compute_uv=False)
    if sv[2] <= 1e-9 * sv[0]:
        raise WorkbenchError("fit_affine: the source points are coplanar")
    At, *_ = np.linalg.lstsq(xs, d - md, rcond=None)
    A = At.T
    return A, md - A @ ms


def move_cage(
    cage: np.ndarray, src: np.ndarray, dst: np.ndarray, rule: CageRule = "fixed"
) -> np.ndarray:
    """Where the cage goes when the feature points move from ``src`` to ``dst``.

    Parameters
    ----------
    cage
        (K, 3) cage points in model units (from :func:`enclosing_cage`).
    src, dst
        (n, 3) feature-point positions before and after (calibration targets).
    rule
        ``"fixed"``: the cage stays (the deformation is local, fading to zero at
        the cage); ``"similarity"``: the cage follows the best similarity of the
        feature-point displacements (a target of another size or pose moves the
        whole head rigidly and only the residual is interpolated); ``"affine"``:
        the best affine map (also absorbs anisotropic scale, e.g. a narrower face).

    Returns
    -------
    numpy.ndarray
        (K, 3) new cage points (a new array; ``cage`` is not modified).

    Raises
    ------
    WorkbenchError
        Unknown rule, or the fit is impossible (see :func:`fit_similarity`,
        :func:`fit_affine`).
    """
    c = _points(cage, "cage")
    if rule == "fixed":
        _pair(src, dst)
        return c.copy()
    if rule == "similarity":
        return fit_similarity(src, dst).apply(c)
    if rule == "affine":
        A, t = fit_affine(src, dst)
        return c @ A.T + t
    raise WorkbenchError(f"rule: expected 'fixed', 'similarity' or 'affine', got {rule!r}")
