"""Clean-up of imported face models: the mesh repairs a model needs before calibration.

:func:`clean` runs a fixed pipeline of MeshLab filters (through pymeshlab) on
every part of a :class:`~workbench.model.FaceModel` and returns the cleaned
model with a :class:`CleanupReport` that says, per part and per step, what
changed.

Pipeline, in order (each step sees the result of the previous one):

``merge_vertices``
    Merge vertices at the same position (``merge_tol=None``) or at most
    ``merge_tol`` model units apart; faces that collapse in the merge go with
    it. Two vertices on the same *opening* (a boundary loop that touches a lip
    or eyelid feature point) are never merged, so a closed mouth modelled as a
    slit with coincident lip vertices is not zipped shut. This step is done
    in numpy rather than with MeshLab's merge filters, which cannot be told
    which vertices to leave apart.
``duplicate_faces``
    Remove faces on the same three vertices as an earlier face, in either
    orientation; the first one stays (done in numpy: MeshLab's filter keeps
    an arbitrary copy, which can be the reversed one and break the
    orientation).
``null_faces``
    Remove faces of zero area: MeshLab's exact test, then
    :func:`workbench.geometry.topology.degenerate_faces` at the mesh's scale.
``non_manifold_edges``
    Remove faces (the smallest first) until no edge has more than two faces.
    MeshLab's other method, splitting vertices, blows meshes up; it is never
    used.
``non_manifold_vertices``
    Split each vertex whose faces form several fans into one copy per fan
    (the copies keep the position). MeshLab's filter can leave a vertex with
    several fans after one pass, so it runs until
    :func:`workbench.geometry.topology.non_manifold_vertices` finds none.
``small_components``
    Only with ``min_component_fraction``: drop the vertex-connected pieces
    with fewer vertices than that fraction of the part (never the largest).
``unreferenced_vertices``
    Remove vertices no face uses (also those orphaned by the steps above).
``close_holes``
    Only with ``close_holes=True``, and last, because MeshLab refuses to fill
    holes while a non-manifold edge remains: fill the boundary loops of at
    most ``max_hole_edges`` edges, except any loop that touches a lip or
    eyelid feature point (:data:`OPENING_FEATURE_POINTS`), so that the mouth
    and the eyes stay open. A filling larger than half the area of the piece
    it closes is undone: that loop is the rim of a loose patch, not a hole.

Keeping feature points bound
----------------------------
The original index of every vertex and face travels through pymeshlab as
its per-vertex and per-face quality (float64, exact for any index; the
numpy steps carry the same index arrays), and the
positions of the result are taken from the input arrays through those
indices, never from MeshLab's copy. A vertex merged into another is found
through the corners of the faces that survive (a face keeps its corner
order), so the vertex map ``old -> new`` is exact, not a position match. A
feature point whose vertex was removed is re-bound to the nearest surviving
vertex of its part and flagged ``"rebound"``; so is one whose vertex was
merged into a vertex at another position (``merge_tol``). Free feature
points are untouched.

A part that needs nothing is returned as the same object, and a model in
which no part changed is returned as is: clean models pass bit-identical.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import ModelError, WorkbenchError
from workbench.geometry import topology
from workbench.model import FaceModel, FeaturePoint, Part
from workbench.mpeg4 import FEATURE_POINT_IDS

__all__ = [
    "OPENING_FEATURE_POINTS",
    "STEPS",
    "CleanupReport",
    "PartCleanup",
    "ReboundPoint",
    "StepReport",
    "clean",
]

#: Feature points on the lips (2.x, 8.x) and the eyelids (3.1-3.4, 3.7-3.14):
#: a boundary loop that touches one of them is an opening of the face and is
#: never closed.
OPENING_FEATURE_POINTS: frozenset[str] = frozenset(
    i
    for i in FEATURE_POINT_IDS
    if i.startswith(("2.", "8."))
    or (i.startswith("3.") and int(i.split(".")[1]) not in (5, 6))
)

#: Names of the pipeline steps, in the order they run.
STEPS: tuple[str, ...] = (
    "merge_vertices",
    "duplicate_faces",
    "null_faces",
    "non_manifold_edges",
    "non_manifold_vertices",
    "small_components",
    "unreferenced_vertices",
    "close_holes",
)


# -- report ------------------------------------------------------------------
@dataclass(frozen=True)
class StepReport:
    """What one pipeline step changed in one part.

    Attributes
    ----------
    step
        One of :data:`STEPS`.
    vertices_before, vertices_after, faces_before, faces_after
        Sizes of the part around the step.
    vertices_removed
        Vertices gone: merged into another (``merge_vertices``) or deleted.
    vertices_added
        Copies made by splitting non-manifold vertices.
    faces_removed, faces_added
        Faces deleted, faces created (``close_holes``).
    holes_closed
        Boundary loops filled (``close_holes``).
    holes_protected
        Loops small enough to fill that were left open because they touch a
        lip or eyelid feature point (``close_holes``).
    """

    step: str
    vertices_before: int
    vertices_after: int
    faces_before: int
    faces_after: int
    vertices_removed: int = 0
    vertices_added: int = 0
    faces_removed: int = 0
    faces_added: int = 0
    holes_closed: int = 0
    holes_protected: int = 0

    @property
    def changed(self) -> bool:
        """Whether the step altered the mesh."""
        return bool(
            self.vertices_removed or self.vertices_added or self.faces_removed
            or self.faces_added
        )

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ReboundPoint:
    """A feature point moved to another vertex by the clean-up.

    Attributes
    ----------
    id
        Feature-point id.
    part
        Part it is bound to.
    old_vertex, new_vertex
        Vertex index before (in the input part) and after (in the cleaned part).
    distance
        How far the point moved, model units.
    """

    id: str
    part: str
    old_vertex: int
    new_vertex: int
    distance: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False)
class PartCleanup:
    """The clean-up of one part.

    Attributes
    ----------
    part
        Part name.
    steps
        One :class:`StepReport` per step that ran, in order.
    before, after
        :func:`workbench.geometry.topology.measure` of the part before and after.
    vertex_map
        (n_before,) int64: new index of every input vertex, ``-1`` for the
        removed ones. A split vertex maps to its copy with most faces.
    removed_faces
        (k, 3, 3) corner positions of the input faces that were removed,
        model units (for highlighting).
    repaired_vertices
        (r, 3) positions of the vertices merged into others or split, model
        units.
    """

    part: str
    steps: tuple[StepReport, ...]
    before: topology.TopologyReport
    after: topology.TopologyReport
    vertex_map: np.ndarray
    removed_faces: np.ndarray
    repaired_vertices: np.ndarray

    @property
    def changed(self) -> bool:
        return any(s.changed for s in self.steps)

    def step(self, name: str) -> StepReport:
        """The report of step ``name`` (a step that did not run reports no change)."""
        for s in self.steps:
            if s.step == name:
                return s
        if name not in STEPS:
            raise WorkbenchError(f"unknown clean-up step {name!r} (one of {', '.join(STEPS)})")
        n, m = self.after.n_vertices, self.after.n_faces
        return StepReport(name, n, n, m, m)

    def as_dict(self) -> dict:
        """JSON-ready dict; the vertex map is summarised, not listed."""
        vm = self.vertex_map
        return {
            "part": self.part,
            "changed": self.changed,
            "steps": [s.as_dict() for s in self.steps],
            "before": self.before.as_dict(),
            "after": self.after.as_dict(),
            "vertex_map": {
                "vertices_before": int(len(vm)),
                "vertices_removed": int((vm < 0).sum()),
                "vertices_renumbered": int(((vm >= 0) & (vm != np.arange(len(vm)))).sum()),
            },
            "removed_faces": self.removed_faces.tolist(),
            "repaired_vertices": self.repaired_vertices.tolist(),
        }


@dataclass(frozen=True, eq=False)
class CleanupReport:
    """What :func:`clean` did to a model.

    Attributes
    ----------
    parts
        One :class:`PartCleanup` per part, in model order.
    rebound
        Feature points moved to another vertex.
    merge_tol, close_holes, max_hole_edges, min_component_fraction
        The options of the run.
    """

    parts: tuple[PartCleanup, ...]
    rebound: tuple[ReboundPoint, ...]
    merge_tol: float | None
    close_holes: bool
    max_hole_edges: int
    min_component_fraction: float | None

    @property
    def changed(self) -> bool:
        """Whether any part changed."""
        return any(p.changed for p in self.parts)

    def part(self, name: str) -> PartCleanup:
        for p in self.parts:
            if p.part == name:
                return p
        raise ModelError(
            f"the clean-up report has no part {name!r} (parts: "
            f"{', '.join(p.part for p in self.parts)})"
        )

    def as_dict(self) -> dict:
        """JSON-serialisable dict."""
        return {
            "changed": self.changed,
            "options": {
                "merge_tol": self.merge_tol,
                "close_holes": self.close_holes,
                "max_hole_edges": self.max_hole_edges,
                "min_component_fraction": self.min_component_fraction,
            },
            "parts": [p.as_dict() for p in self.parts],
            "rebound": [r.as_dict() for r in self.rebound],
        }

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`as_dict` as JSON, atomically."""
        with atomic_write(path) as fh:
            json.dump(self.as_dict(), fh, indent=2)
            fh.write("\n")


#: Passes of MeshLab's vertex split at most (one pass can leave a vertex split short).
_MAX_SPLIT_PASSES = 8

#: A filling larger than this fraction of its piece's area caps a loose patch.
_MAX_FILL_FRACTION = 0.5


# -- pipeline state ----------------------------------------------------------
@dataclass(frozen=True)
class _State:
    """A part in the making: every current vertex and face by its identity.

    ``uid[u]`` identifies vertex ``u``: input vertices keep their input index,
    copies made by splitting get new numbers from ``n0`` on. ``src[uid]`` is
    the input vertex whose position a vertex has. ``fid[f]`` is the input
    face that face ``f`` is (``>= m0`` for faces the clean-up made).
    """

    uid: np.ndarray
    F: np.ndarray
    fid: np.ndarray
    src: np.ndarray

    @property
    def vid(self) -> np.ndarray:
        """Input vertex of each current vertex (where its position comes from)."""
        return self.src[self.uid]


def _pymeshlab():
    import pymeshlab  # imported on use: loading MeshLab's plugins takes a while

    return pymeshlab


def _meshset(V0: np.ndarray, s: _State, face_quality: np.ndarray | None = None):
    pml = _pymeshlab()
    fq = (s.fid + 1).astype(np.float64) if face_quality is None else face_quality
    mesh = pml.Mesh(
        vertex_matrix=np.ascontiguousarray(V0[s.vid]),
        face_matrix=np.ascontiguousarray(s.F, dtype=np.int32),
        v_scalar_array=(s.uid + 1).astype(np.float64),
        f_scalar_array=fq,
    )
    ms = pml.MeshSet()
    ms.add_mesh(mesh)
    return ms


def _read_back(ms, s: _State, part: str, step: str, next_fid: int) -> _State:
    mesh = ms.current_mesh()
    vq = mesh.vertex_scalar_array()
    uid = np.rint(vq).astype(np.int64) - 1
    if len(uid) and (uid.min() < 0 or uid.max() >= len(s.src) or not np.array_equal(uid + 1, vq)):
        raise ModelError(f"part {part!r}: clean-up step {step} made a vertex of unknown origin")
    F = mesh.face_matrix().astype(np.int64).reshape(-1, 3)
    # a vertex split by MeshLab leaves copies with its quality: the copy with
    # most faces (the main surface; the lowest index on a tie) keeps the
    # identity, and the feature points with it; the others become new vertices
    n_faces = np.bincount(F.reshape(-1), minlength=len(uid))
    order = np.lexsort((np.arange(len(uid)), -n_faces, uid))
    keeper = order[np.r_[True, np.diff(uid[order]) != 0]]
    # ...and takes the group's first slot, so the surface keeps its indices
    _, slot = np.unique(uid, return_index=True)
    swap = keeper != slot
    if swap.any():
        perm = np.arange(len(uid))
        perm[keeper[swap]], perm[slot[swap]] = slot[swap], keeper[swap]
        F = perm[F]  # perm is its own inverse
        uid = uid[perm]
        keeper = slot
    copy = np.ones(len(uid), bool)
    copy[keeper] = False
    src = np.concatenate([s.src, s.src[uid[copy]]])
    uid[copy] = len(s.src) + np.arange(int(copy.sum()))
    fid = np.rint(mesh.face_scalar_array()).astype(np.int64) - 1
    new = fid < 0
    fid[new] = next_fid + np.arange(int(new.sum()))
    return _State(uid, F, fid, src)


def _apply(part: str, step: str, V0: np.ndarray, s: _State, m0: int,
           run: Callable[[object], None]) -> _State:
    """Run one MeshLab filter on state ``s``; a MeshLab failure names the part and step."""
    pml = _pymeshlab()
    ms = _meshset(V0, s)
    try:
        run(ms)
    except pml.PyMeshLabException as exc:
        raise ModelError(f"part {part!r}: clean-up step {step} failed in MeshLab: {exc}") from exc
    return _read_back(ms, s, part, step, _next_fid(s, m0))


def _next_fid(s: _State, m0: int) -> int:
    return max(m0, int(s.fid.max()) + 1 if len(s.fid) else 0)


def _keep_faces(s: _State, keep: np.ndarray) -> _State:
    return _State(s.uid, s.F[keep], s.fid[keep], s.src)


def _keep_vertices(s: _State, keep: np.ndarray) -> _State:
    """Drop vertices (and the faces that use them), renumbering the rest."""
    new_index = np.cumsum(keep) - 1
    face_ok = keep[s.F].all(axis=1)
    return _State(s.uid[keep], new_index[s.F[face_ok]], s.fid[face_ok], s.src)


def _n_missing(a: np.ndarray, b: np.ndarray) -> int:
    """How many of the distinct non-negative ids ``a`` are not in ``b``."""
    size = max(int(a.max(initial=-1)), int(b.max(initial=-1))) + 1
    in_a = np.zeros(size, bool)
    in_b = np.zeros(size, bool)
    in_a[a] = True
    in_b[b] = True
    return int((in_a & ~in_b).sum())


def _step_report(step: str, a: _State, b: _State, **extra: int) -> StepReport:
    return StepReport(
        step=step,
        vertices_before=len(a.uid),
        vertices_after=len(b.uid),
        faces_before=len(a.F),
        faces_after=len(b.F),
        vertices_removed=_n_missing(a.uid, b.uid),
        vertices_added=_n_missing(b.uid, a.uid),
        faces_removed=_n_missing(a.fid, b.fid),
        faces_added=_n_missing(b.fid, a.fid),
        **extra,
    )


def _vertex_map(s: _State, F0: np.ndarray, n0: int) -> np.ndarray:
    """``old -> new`` for the input vertices of a state, ``-1`` for removed ones.

    A split vertex maps to the copy that kept its identity (the one with most
    faces); a vertex merged into another maps to what the corners of its
    surviving faces now point at.
    """
    vmap = np.full(n0, -1, np.int64)
    own = s.uid < n0
    vmap[s.uid[own]] = np.flatnonzero(own)
    orig = s.fid < len(F0)
    if orig.any():
        old = F0[s.fid[orig]].reshape(-1)
        new = s.F[orig].reshape(-1)
        via = np.full(n0, np.iinfo(np.int64).max, np.int64)
        np.minimum.at(via, old, new)
        fill = (vmap < 0) & (via != np.iinfo(np.int64).max)
        vmap[fill] = via[fill]
    return vmap


def _nearest(V: np.ndarray, p: np.ndarray) -> tuple[int, float]:
    d = np.linalg.norm(V - p, axis=1)
    k = int(np.argmin(d))
    return k, float(d[k])


# -- the steps ---------------------------------------------------------------
def _loops_near(F: np.ndarray, n: int, loops: list[np.ndarray]) -> list[np.ndarray]:
    """For each loop, its vertices plus those of the faces at it (sorted)."""
    out = []
    for lp in loops:
        on = np.zeros(n, bool)
        on[lp] = True
        out.append(np.union1d(lp, F[on[F].any(axis=1)].reshape(-1)))
    return out


def _openings(F: np.ndarray, n: int, protected: np.ndarray) -> list[np.ndarray]:
    """Boundary loops that touch a protected vertex (on the loop or a face at it)."""
    loops = topology.boundary_loops(F)
    near = _loops_near(F, n, loops)
    return [lp for lp, nb in zip(loops, near, strict=True) if np.isin(protected, nb).any()]


def _merge_vertices(V0: np.ndarray, s: _State, tol: float | None,
                    openings: list[np.ndarray]) -> _State:
    """Merge coincident (or ``tol``-close) vertices, never two of one opening.

    Greedy in index order, like MeshLab: the first vertex of a cluster
    absorbs the later ones within reach that are still unmerged.
    """
    from scipy.spatial import cKDTree

    P = V0[s.vid]
    n = len(P)
    if tol is None or tol == 0:
        _, inv, counts = np.unique(P, axis=0, return_inverse=True, return_counts=True)
        inv = inv.reshape(-1)
        dup = np.flatnonzero(counts[inv] > 1)
        order = dup[np.lexsort((dup, inv[dup]))]
        groups = np.split(order, np.flatnonzero(np.diff(inv[order])) + 1) if len(order) else []
        pairs = [(int(a), int(b)) for g in groups for i, a in enumerate(g) for b in g[i + 1:]]
    else:
        pairs = [tuple(map(int, p)) for p in cKDTree(P).query_pairs(tol, output_type="ndarray")]
    if not pairs:
        return s
    where: dict[int, set[int]] = {}
    for k, lp in enumerate(openings):
        for v in lp:
            where.setdefault(int(v), set()).add(k)
    nbrs: dict[int, list[int]] = {}
    for a, b in pairs:
        a, b = min(a, b), max(a, b)
        if where.get(a, set()) & where.get(b, set()):
            continue  # both on one opening: the lips (or eyelids) stay apart
        nbrs.setdefault(a, []).append(b)
    # nbrs[i] holds later vertices only, so an unmerged i has absorbed nothing yet
    rep = np.arange(n)
    for i in sorted(nbrs):
        if rep[i] != i:
            continue
        for j in sorted(nbrs[i]):
            if rep[j] == j:
                rep[j] = i
    keep = rep == np.arange(n)
    if keep.all():
        return s
    new_index = np.cumsum(keep) - 1
    F = new_index[rep[s.F]]
    ok = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])
    ok |= (s.F[:, 0] == s.F[:, 1]) | (s.F[:, 1] == s.F[:, 2]) | (s.F[:, 0] == s.F[:, 2])
    return _State(s.uid[keep], F[ok], s.fid[ok], s.src)


def _texcoords(part: Part, s: _State) -> np.ndarray | None:
    """Texture coordinates of the faces of ``s``: a surviving face keeps its corners'.

    A face the clean-up made (a hole filling) takes, at each corner, the
    coordinates its vertex has at a corner of an input face.
    """
    tc = part.texcoords
    if tc is None:
        return None
    m0 = len(part.faces)
    old = s.fid < m0
    out = np.zeros((len(s.F), 3, 2))
    out[old] = tc[s.fid[old]]
    if (~old).any():
        per_vertex = np.zeros((len(part.vertices), 2))
        per_vertex[part.faces.reshape(-1)] = tc.reshape(-1, 2)
        out[~old] = per_vertex[s.vid[s.F[~old]]]
    return out


def _small_components(s: _State, fraction: float) -> _State:
    labels = topology.connected_components(s.F, len(s.uid))
    if labels.max(initial=-1) < 1:
        return s
    sizes = np.bincount(labels[labels >= 0])
    small = sizes < fraction * int((labels >= 0).sum())
    small[int(np.argmax(sizes))] = False  # the main surface always stays
    drop = np.zeros(len(s.uid), bool)
    drop[labels >= 0] = small[labels[labels >= 0]]
    return _keep_vertices(s, ~drop)


def _close_holes(
    part: str, V0: np.ndarray, s: _State, m0: int, max_edges: int, protected: np.ndarray
) -> tuple[_State, int, int]:
    """Fill the small, unprotected boundary loops of ``s``.

    Returns the new state, the number of loops filled and the number of
    small loops left open because they touch a protected vertex.
    """
    loops = topology.boundary_loops(s.F)
    n = len(s.uid)
    # a loop touches a protected vertex when one lies on it or on a face at it
    near = _loops_near(s.F, n, loops)
    is_prot = np.array([np.isin(protected, nb).any() for nb in near], bool)
    small = np.array([len(lp) <= max_edges for lp in loops], bool)
    targets = [lp for lp, sm, pr in zip(loops, small, is_prot, strict=True) if sm and not pr]
    n_protected = int((small & is_prot).sum())
    if not targets:
        return s, 0, n_protected

    def loop_edges(lp: np.ndarray) -> set[tuple[int, int]]:
        nxt = np.roll(lp, -1)
        return {(int(min(a, b)), int(max(a, b))) for a, b in zip(lp, nxt, strict=True)}

    target_edges = set().union(*(loop_edges(lp) for lp in targets))
    # MeshLab fills a hole when one of its border faces is selected: select the
    # faces at the target loops and none at a loop that must stay open
    on_target = np.zeros(n, bool)
    on_target[np.concatenate(targets)] = True
    keep_open = np.zeros(n, bool)
    for lp, sm, pr in zip(loops, small, is_prot, strict=True):
        if not (sm and not pr):
            keep_open[lp] = True
    select = on_target[s.F].any(axis=1) & ~keep_open[s.F].any(axis=1)

    pml = _pymeshlab()
    ms = _meshset(V0, s, face_quality=select.astype(np.float64))
    try:
        ms.compute_selection_by_condition_per_face(condselect="fq > 0.5")
        ms.meshing_close_holes(
            maxholesize=max_edges + 1,  # MeshLab fills holes strictly smaller than this
            selected=True,
            newfaceselected=False,
            selfintersection=True,
            refinehole=False,
        )
    except pml.PyMeshLabException as exc:
        raise ModelError(
            f"part {part!r}: clean-up step close_holes failed in MeshLab: {exc}"
        ) from exc
    mesh = ms.current_mesh()
    Fout = mesh.face_matrix().astype(np.int64).reshape(-1, 3)
    vq = np.rint(mesh.vertex_scalar_array()).astype(np.int64) - 1
    # filling adds faces after the old ones and touches neither vertices nor old faces
    if not (np.array_equal(vq, s.uid) and np.array_equal(Fout[: len(s.F)], s.F)):
        raise ModelError(f"part {part!r}: MeshLab's hole filling changed the existing mesh")
    new = Fout[len(s.F):]
    if len(new) == 0:
        return s, 0, n_protected
    # keep a filling patch only when its whole rim lies on target loops and it
    # is small beside the piece it closes (else it caps a loose patch)
    P = V0[s.vid]
    piece = topology.connected_components(s.F, n)
    piece_area = np.bincount(piece[s.F[:, 0]], weights=topology.face_areas(P, s.F))
    patch = topology.face_components(new)
    new_area = topology.face_areas(P, new)
    keep = np.zeros(len(new), bool)
    for p in range(int(patch.max()) + 1):
        mine = patch == p
        rim = topology.boundary_edges(new[mine])
        rim_set = {(int(min(a, b)), int(max(a, b))) for a, b in rim}
        small = new_area[mine].sum() <= _MAX_FILL_FRACTION * piece_area[piece[new[mine][0, 0]]]
        if rim_set <= target_edges and small:
            keep[mine] = True
    new = new[keep]
    F = np.concatenate([s.F, new])
    start = _next_fid(s, m0)
    fid = np.concatenate([s.fid, start + np.arange(len(new))])
    out = _State(s.uid, F, fid, s.src)
    E, counts = topology.edge_face_counts(F)
    interior = {(int(a), int(b)) for (a, b), c in zip(E, counts, strict=True) if c >= 2}
    closed = sum(loop_edges(lp) <= interior for lp in targets)
    return out, int(closed), n_protected


# -- public entry ------------------------------------------------------------
def _check_options(merge_tol, max_hole_edges, min_component_fraction) -> None:
    if merge_tol is not None and not (np.isfinite(merge_tol) and merge_tol >= 0):
        raise WorkbenchError(f"merge_tol must be a finite distance >= 0, got {merge_tol!r}")
    if int(max_hole_edges) != max_hole_edges or max_hole_edges < 3:
        raise WorkbenchError(f"max_hole_edges must be an integer >= 3, got {max_hole_edges!r}")
    if min_component_fraction is not None and not 0 < min_component_fraction < 1:
        raise WorkbenchError(
            f"min_component_fraction must lie in (0, 1), got {min_component_fraction!r}"
        )


def _clean_part(
    part: Part,
    protected_vertices: np.ndarray,
    merge_tol: float | None,
    close_holes: bool,
    max_hole_edges: int,
    min_component_fraction: float | None,
) -> tuple[_State, list[StepReport]]:
    V0, F0 = part.vertices, part.faces
    m0 = len(F0)
    s = _State(np.arange(len(V0)), F0.copy(), np.arange(m0), np.arange(len(V0)))
    reports: list[StepReport] = []
    name = part.name

    def record(step: str, new: _State, **extra: int) -> _State:
        reports.append(_step_report(step, s, new, **extra))
        if len(new.uid) == 0 or len(new.F) == 0:
            raise ModelError(f"part {name!r}: clean-up step {step} left no mesh")
        return new

    openings = _openings(F0, len(V0), protected_vertices)
    s = record("merge_vertices", _merge_vertices(V0, s, merge_tol, openings))
    keep = np.ones(len(s.F), bool)
    keep[topology.duplicate_faces(s.F)] = False
    s = record("duplicate_faces", _keep_faces(s, keep))
    t = _apply(name, "null_faces", V0, s, m0, lambda ms: ms.meshing_remove_null_faces())
    flat = topology.degenerate_faces(V0[t.vid], t.F)
    keep = np.ones(len(t.F), bool)
    keep[flat] = False
    s = record("null_faces", _keep_faces(t, keep))
    s = record("non_manifold_edges", _apply(
        name, "non_manifold_edges", V0, s, m0,
        lambda ms: ms.meshing_repair_non_manifold_edges(method="Remove Faces")))
    t = s
    for _ in range(_MAX_SPLIT_PASSES):
        if len(topology.non_manifold_vertices(t.F)) == 0:
            break
        t = _apply(name, "non_manifold_vertices", V0, t, m0,
                   lambda ms: ms.meshing_repair_non_manifold_vertices(vertdispratio=0.0))
    s = record("non_manifold_vertices", t)
    if min_component_fraction is not None:
        s = record("small_components", _small_components(s, min_component_fraction))
    s = record("unreferenced_vertices", _apply(
        name, "unreferenced_vertices", V0, s, m0,
        lambda ms: ms.meshing_remove_unreferenced_vertices()))
    if close_holes:
        vmap = _vertex_map(s, F0, len(V0))
        prot = np.array(
            [vmap[v] if vmap[v] >= 0 else _nearest(V0[s.vid], V0[v])[0]
             for v in protected_vertices],
            np.int64,
        )
        t, n_closed, n_prot = _close_holes(name, V0, s, m0, int(max_hole_edges), prot)
        s = record("close_holes", t, holes_closed=n_closed, holes_protected=n_prot)
    return s, reports


def clean(
    model: FaceModel,
    *,
    merge_tol: float | None = None,
    close_holes: bool = False,
    max_hole_edges: int = 30,
    min_component_fraction: float | None = None,
) -> tuple[FaceModel, CleanupReport]:
    """Repair the meshes of a model, keeping its feature points bound.

    Parameters
    ----------
    model
        The model; every part with faces is cleaned (a part without faces is
        a point set and is left as it is).
    merge_tol
        ``None``: merge only vertices at exactly the same position. A
        distance in model units: merge vertices at most that far apart.
    close_holes
        Fill small holes (off by default: a face's mouth and eyes are holes).
        Loops touching a lip or eyelid feature point are never filled.
    max_hole_edges
        Largest hole to fill, in boundary edges.
    min_component_fraction
        Drop the disconnected pieces of a part with fewer vertices than this
        fraction of the part's vertices (``None``: keep all pieces).

    Returns
    -------
    FaceModel
        The cleaned model (``model`` itself when nothing changed).
    CleanupReport
        What changed, per part and per step.

    Raises
    ------
    ModelError
        When a step would leave a part empty or MeshLab fails on a part.
    WorkbenchError
        For an option out of range.
    """
    _check_options(merge_tol, max_hole_edges, min_component_fraction)
    parts: dict[str, Part] = {}
    part_reports: list[PartCleanup] = []
    rebound: list[ReboundPoint] = []
    points: dict[str, FeaturePoint] = dict(model.feature_points)

    for part in model.parts.values():
        before = topology.measure(part.vertices, part.faces)
        if part.n_faces == 0:
            parts[part.name] = part
            part_reports.append(PartCleanup(
                part.name, (), before, before, np.arange(part.n_vertices),
                np.zeros((0, 3, 3)), np.zeros((0, 3))))
            continue
        bound = [fp for fp in model.feature_points.values() if fp.bound and fp.part == part.name]
        protected = np.array(
            [fp.vertex for fp in bound if fp.id in OPENING_FEATURE_POINTS], np.int64)
        try:
            s, steps = _clean_part(part, protected, merge_tol, close_holes, max_hole_edges,
                                   min_component_fraction)
        except ModelError as exc:  # name the input, not only the part
            raise ModelError(f"{model.provenance.source or model.name}: {exc}") from None
        V0, F0 = part.vertices, part.faces
        unchanged = np.array_equal(s.uid, np.arange(len(V0))) and np.array_equal(s.F, F0)
        if unchanged:
            new_part = part
        else:
            vc = None if part.vertex_colors is None else part.vertex_colors[s.vid]
            new_part = dataclasses.replace(part, vertices=V0[s.vid], faces=s.F, vertex_colors=vc,
                                           texcoords=_texcoords(part, s))
        parts[part.name] = new_part
        vmap = _vertex_map(s, F0, len(V0))

        removed = np.setdiff1d(np.arange(len(F0)), s.fid)
        merged = np.flatnonzero(~np.isin(np.arange(len(V0)), s.uid) & (vmap >= 0))
        split = np.unique(s.src[s.uid[s.uid >= len(V0)]])
        repaired = V0[np.union1d(merged, split)]
        part_reports.append(PartCleanup(
            part=part.name,
            steps=tuple(steps),
            before=before,
            after=before if unchanged else topology.measure(new_part.vertices, new_part.faces),
            vertex_map=vmap,
            removed_faces=V0[F0[removed]].reshape(-1, 3, 3),
            repaired_vertices=repaired.reshape(-1, 3),
        ))
        if unchanged:
            continue
        for fp in bound:
            old = int(fp.vertex)
            new = int(vmap[old])
            if new >= 0:
                dist = float(np.linalg.norm(new_part.vertices[new] - V0[old]))
            else:
                new, dist = _nearest(new_part.vertices, V0[old])
            flags = fp.flags
            if vmap[old] < 0 or dist > 0:
                flags = flags if "rebound" in flags else (*flags, "rebound")
                rebound.append(ReboundPoint(fp.id, part.name, old, new, dist))
            points[fp.id] = dataclasses.replace(fp, vertex=new, flags=flags)

    report = CleanupReport(
        parts=tuple(part_reports),
        rebound=tuple(rebound),
        merge_tol=None if merge_tol is None else float(merge_tol),
        close_holes=bool(close_holes),
        max_hole_edges=int(max_hole_edges),
        min_component_fraction=(
            None if min_component_fraction is None else float(min_component_fraction)),
    )
    if not report.changed:
        return model, report
    summary = "; ".join(
        f"{p.part}: {p.before.n_vertices}->{p.after.n_vertices} vertices, "
        f"{p.before.n_faces}->{p.after.n_faces} faces"
        for p in part_reports
        if p.changed
    )
    cleaned = model.replace(
        parts=parts,
        feature_points=points,
        provenance=model.provenance.with_note(f"cleaned ({summary})"),
    )
    return cleaned, report
