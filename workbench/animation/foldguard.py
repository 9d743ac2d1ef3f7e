"""The fold guard: triangles a pose turned over are repaired locally, every frame.

The rig's displacement is a weighted sum of feature-point displacements; nothing in it
stops a triangle from turning over when a frame moves nearby points far, in opposite
directions, or past each other (the worst frames of the real files, ``docs/animation.md``,
section 5). The lid and brow corrections (:mod:`workbench.animation.lids`,
:mod:`workbench.animation.brows`) remove the folds of one point's travel once per rig; the
guard catches what is left in a frame, after them:

1. **Detect** (every frame): one cross product per triangle that the rig can move (a
   vertex with a weight), its sign against the neutral normal turned by the part's rigid
   transform (a compiled pass, :func:`_flipped`). No flipped triangle, nothing else is
   done and the pose is returned as it was (bit for bit).
2. **Repair** (only the frames that fold): the vertices within :data:`RINGS` rings of
   the flipped triangles, except those carrying feature points, move until every triangle
   among them keeps at least :data:`KEEP` of its neutral orientation: projections onto
   one violated triangle's constraint after the other (Kaczmarz sweeps, :func:`_project`).
   ``n . n0`` is bilinear in a triangle's corners, so each projection is a short step
   along its gradient and the sweeps end near the pose, moving only what folds: on the
   generic-b worst frames 36-254 vertices by 0.7-6.3 mm. A harmonic or biharmonic fill of
   the displacement over the same patches (mean-value weights) was tried first: it
   changed 100-1 200 vertices by up to 10 mm and still left 4-48 triangles flipped beside
   the pinned points, whose fans such a fill turns into spikes. The pinned vertices keep
   their displacement, so every FAP still moves its feature point by exactly its value;
   vertices outside the patch keep their posed positions bit for bit. When triangles stay
   flipped the patch is widened (:data:`RINGS` in turn); folds that pinned points force (a
   point moved past another one) can remain, and the report says so.

The guard changes the method's output: :meth:`workbench.animation.rig.Rig.pose` applies it
by default (pictures, videos), ``untangle=False`` (``facewb pose|animate|show
--no-untangle``) gives the rig's own displacement, and ``facewb pose --report`` says per
part how many triangles it repaired. The study of deformation methods measures the raw
methods.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp

from workbench.geometry.regions import vertex_adjacency

__all__ = ["KEEP", "RINGS", "SWEEPS", "GuardReport", "PartGuard", "guard_pose",
           "part_guard"]

#: Rings of free vertices around the flipped triangles, tried in turn while some stay
#: flipped (a wider patch spreads a large compression over more of the skin).
RINGS = (4, 8, 16)
#: Fraction of its neutral ``|n0|^2`` a triangle's normal keeps along ``n0`` after the
#: repair (0 would leave slivers lying flat).
KEEP = 0.1
#: Kaczmarz sweeps at most per patch.
SWEEPS = 2000
#: A violated triangle is projected onto ``AIM * KEEP`` rather than onto the bound itself,
#: so that its neighbours' next steps do not undo it at once (on the generic-b worst frames
#: 5 times fewer sweeps than 1.0, about as many vertices moved, by at most 0.6 mm more).
AIM = 1.1

_EYE3 = np.eye(3)


@dataclass(frozen=True)
class GuardReport:
    """What the guard did to one part in one frame.

    Attributes
    ----------
    flipped_before, flipped_after
        Triangles turned over against the neutral (turned by the part's rigid transform)
        before and after the repair.
    moved
        Vertices whose position the repair changed.
    max_change
        Largest change of a vertex position, model units.
    rounds
        Patches solved (0: nothing was flipped).
    """

    flipped_before: int
    flipped_after: int
    moved: int
    max_change: float
    rounds: int

    @property
    def converged(self) -> bool:
        """No triangle is left flipped."""
        return self.flipped_after == 0


@nb.njit(cache=True, error_model="numpy")
def _flipped(F, n0, P, R, out):  # pragma: no cover - compiled
    """Write the indices of the triangles ``F`` whose normal under ``P`` points against
    ``R @ n0`` into ``out``; return how many. Zero-area triangles are not flipped (as in
    :func:`workbench.geometry.topology.flipped_faces_against`)."""
    c = 0
    # P turned back by R^T instead of every n0 turned by R: (R^T n) . n0 = n . (R n0)
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    for t in range(F.shape[0]):
        a, b, d = F[t, 0], F[t, 1], F[t, 2]
        ax, ay, az = P[a, 0], P[a, 1], P[a, 2]
        ux, uy, uz = P[b, 0] - ax, P[b, 1] - ay, P[b, 2] - az
        vx, vy, vz = P[d, 0] - ax, P[d, 1] - ay, P[d, 2] - az
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        s = ((r00 * nx + r10 * ny + r20 * nz) * n0[t, 0]
             + (r01 * nx + r11 * ny + r21 * nz) * n0[t, 1]
             + (r02 * nx + r12 * ny + r22 * nz) * n0[t, 2])
        if s < 0.0:
            out[c] = t
            c += 1
    return c


@nb.njit(cache=True, error_model="numpy")
def _project(F, n0, P, free, keep, aim, iterations):  # pragma: no cover - compiled
    """Move the ``free`` vertices of the triangles ``F`` (local indices into ``P``, changed
    in place) until every ``n . n0 >= keep |n0|^2``: each violated triangle in turn is
    projected onto the linearised ``n . n0 = aim |n0|^2`` (Kaczmarz; ``n . n0`` is bilinear
    in a triangle's corners, its gradient at corner ``b`` is ``(c - a) x n0``), sweeps
    until none is violated or ``iterations`` of them. Returns the triangles still violated
    after the last sweep."""
    bad = 0
    g = np.zeros((3, 3))
    for _ in range(iterations):
        bad = 0
        for t in range(F.shape[0]):
            a, b, c = F[t, 0], F[t, 1], F[t, 2]
            m0, m1, m2 = n0[t, 0], n0[t, 1], n0[t, 2]
            u0, u1, u2 = P[b, 0] - P[a, 0], P[b, 1] - P[a, 1], P[b, 2] - P[a, 2]
            v0, v1, v2 = P[c, 0] - P[a, 0], P[c, 1] - P[a, 1], P[c, 2] - P[a, 2]
            s = m0 * (u1 * v2 - u2 * v1) + m1 * (u2 * v0 - u0 * v2) + m2 * (u0 * v1 - u1 * v0)
            n2 = m0 * m0 + m1 * m1 + m2 * m2
            if s >= keep * n2:
                continue
            target = aim * n2
            bad += 1
            g[1, 0], g[1, 1], g[1, 2] = v1 * m2 - v2 * m1, v2 * m0 - v0 * m2, v0 * m1 - v1 * m0
            g[2, 0], g[2, 1], g[2, 2] = m1 * u2 - m2 * u1, m2 * u0 - m0 * u2, m0 * u1 - m1 * u0
            for k in range(3):
                g[0, k] = -(g[1, k] + g[2, k])
            den = 0.0
            for j, i in ((0, a), (1, b), (2, c)):
                if free[i]:
                    den += g[j, 0] * g[j, 0] + g[j, 1] * g[j, 1] + g[j, 2] * g[j, 2]
            if den <= 0.0:
                continue
            lam = (target - s) / den
            for j, i in ((0, a), (1, b), (2, c)):
                if free[i]:
                    for k in range(3):
                        P[i, k] += lam * g[j, k]
        if bad == 0:
            break
    return bad


@dataclass(frozen=True, eq=False)
class PartGuard:
    """What the guard needs of one deforming part, made once per rig.

    Attributes
    ----------
    part
        The part's name.
    faces
        (t, 3) the triangles the rig can move (a vertex with a weight).
    normals
        (t, 3) their neutral normals (not normalised), model units squared.
    pinned
        (n,) bool: the vertices carrying feature points.
    """

    part: str
    faces: np.ndarray
    normals: np.ndarray
    pinned: np.ndarray
    _vertices: np.ndarray
    _all_faces: np.ndarray
    _all_normals: np.ndarray
    _ops: dict

    @classmethod
    def of(cls, name: str, V: np.ndarray, F: np.ndarray, pinned: np.ndarray,
           moving: np.ndarray | None = None) -> PartGuard:
        """The guard of a mesh.

        Parameters
        ----------
        name
            The part's name.
        V, F
            (n, 3) neutral positions (model units) and (m, 3) int triangles.
        pinned
            (n,) bool: vertices the repair must not move (feature points).
        moving
            (n,) bool: vertices a pose can move (default all); only triangles with one
            of them are checked every frame.
        """
        V = np.ascontiguousarray(V, dtype=np.float64)
        F = np.ascontiguousarray(F, dtype=np.int64)
        n0 = np.ascontiguousarray(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]))
        moved = np.ones(len(F), bool) if moving is None else np.asarray(moving, bool)[F].any(1)
        return cls(name, np.ascontiguousarray(F[moved]), np.ascontiguousarray(n0[moved]),
                   np.asarray(pinned, bool).copy(), V, F, n0, {})

    def flipped(self, P: np.ndarray, R: np.ndarray | None = None, every: bool = False
                ) -> np.ndarray:
        """Indices into :attr:`faces` (``every``: into the part's faces) of the triangles
        flipped under positions ``P`` ((n, 3), model units) against the neutral turned by
        ``R`` ((3, 3), default none)."""
        F, N = (self._all_faces, self._all_normals) if every else (self.faces, self.normals)
        out = np.empty(len(F), np.int64)
        k = _flipped(F, N, np.ascontiguousarray(P, dtype=np.float64),
                     _EYE3 if R is None else np.ascontiguousarray(R, dtype=np.float64), out)
        return out[:k]

    def adjacency(self) -> sp.csr_matrix:
        """The part's vertex adjacency, made at the first repair."""
        if "A" not in self._ops:
            self._ops["A"] = vertex_adjacency(self._all_faces, len(self._vertices))
        return self._ops["A"]

    def repair(self, P: np.ndarray, M: np.ndarray | None = None,
               rings: tuple[int, ...] = RINGS, keep: float = KEEP
               ) -> tuple[np.ndarray, GuardReport]:
        """Positions ``P`` with their folds repaired (see the module's docstring).

        Parameters
        ----------
        P
            (n, 3) posed positions of the part, model units.
        M
            (4, 4) the rigid transform the pose applied to the part (head rotation, jaw):
            orientations are compared with the neutral turned by it; ``None`` for none.
        rings, keep
            See :data:`RINGS`, :data:`KEEP`.

        Returns
        -------
        (positions, GuardReport)
            ``P`` itself when nothing is flipped, else a new array (equal to ``P`` when no
            patch removed a flipped triangle).
        """
        R = np.eye(3) if M is None else np.asarray(M, np.float64)[:3, :3]
        if not len(self.flipped(P, R)):
            return P, GuardReport(0, 0, 0, 0.0, 0)
        # from here on every triangle counts: a repair may move a vertex the rig does not
        F = self._all_faces
        flips = self.flipped(P, R, every=True)
        A = self.adjacency()
        seed = np.zeros(len(P), bool)
        seed[F[flips].ravel()] = True
        best, left, rounds = np.array(P, dtype=np.float64), flips, 0
        for k in rings:
            rounds += 1
            free = seed.copy()
            for _ in range(k):
                free |= (A @ free.astype(np.float64)) > 0
            free &= ~self.pinned
            tri = F[free[F].any(axis=1)]  # every triangle a free vertex belongs to
            verts = np.unique(tri)
            local = np.full(len(P), -1, np.int64)
            local[verts] = np.arange(len(verts))
            V = self._vertices
            n0 = np.cross(V[tri[:, 1]] - V[tri[:, 0]], V[tri[:, 2]] - V[tri[:, 0]]) @ R.T
            Q = np.ascontiguousarray(best[verts])
            _project(np.ascontiguousarray(local[tri]), np.ascontiguousarray(n0), Q,
                     free[verts], keep, AIM * keep, SWEEPS)
            trial = best.copy()
            trial[verts] = Q
            now = self.flipped(trial, R, every=True)
            if len(now) < len(left):
                best, left = trial, now
            if not len(left):
                break
            seed[F[left].ravel()] = True
        change = np.linalg.norm(best - P, axis=1)
        return best, GuardReport(len(flips), len(left), int((change > 0).sum()),
                                 float(change.max(initial=0.0)), rounds)


_GUARDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def part_guard(rig, name: str) -> PartGuard | None:
    """The :class:`PartGuard` of part ``name`` of ``rig`` (the skin or the tongue), made
    once per rig; ``None`` for a part the rig does not deform."""
    guards = _GUARDS.setdefault(rig, {})
    if name not in guards:
        guards[name] = _make_guard(rig, name)
    return guards[name]


def _make_guard(rig, name: str) -> PartGuard | None:
    model = rig.model
    if name == model.skin.name:
        W = rig.W
    elif rig.tongue is not None and name == rig.tongue[0]:
        W = rig.tongue[1]
    else:
        return None
    part = model.parts[name]
    pinned = np.zeros(part.n_vertices, bool)
    for fp in model.feature_points.values():
        if fp.bound and fp.part == name:
            pinned[fp.vertex] = True
    reached = np.asarray(sp.csr_matrix(W).getnnz(axis=1)) > 0  # a vertex with a weight
    return PartGuard.of(name, part.vertices, part.faces, pinned, reached)


def guard_pose(rig, posed: dict[str, np.ndarray], transforms: dict[str, np.ndarray]
               ) -> tuple[dict[str, np.ndarray], dict[str, GuardReport]]:
    """``posed`` with the folds of the skin and the tongue repaired.

    Parameters
    ----------
    rig
        The :class:`~workbench.animation.rig.Rig` that posed the face.
    posed
        Part name -> posed positions (``Rig.pose`` before the parts that follow the skin
        are carried along), model units.
    transforms
        Part name -> (4, 4) rigid transform the pose applied to it after its deformation
        (jaw, head rotation); a part not listed was not turned.

    Returns
    -------
    (posed, reports)
        ``posed`` itself when nothing is flipped, else a new mapping with new arrays for
        the repaired parts; part name -> :class:`GuardReport` of every part that folded.
    """
    out, reports = posed, {}
    names = [rig.model.skin.name] + ([rig.tongue[0]] if rig.tongue is not None else [])
    for name in names:
        if name not in posed or posed[name] is rig.model.parts[name].vertices:
            continue  # the part did not move
        g = part_guard(rig, name)
        if g is None:
            continue
        fixed, rep = g.repair(posed[name], transforms.get(name))
        if rep.rounds:
            if out is posed:
                out = dict(posed)
            out[name] = fixed
            reports[name] = rep
    return out, reports
