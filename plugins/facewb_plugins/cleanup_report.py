"""What the mesh clean-up changes on a model, and the boundary loops it leaves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv

from workbench import mpeg4
from workbench.errors import WorkbenchError
from workbench.geometry import topology
from workbench.model import FaceModel
from workbench.prepare.cleanup import OPENING_FEATURE_POINTS, STEPS, clean
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import Label, Layer, LayerMesh, Param
from workbench.view.toolkit import Session, accessory_meshes

#: Integer codes of a categorical field: 0 is the skin, 1..MAX_CODE the highlighted elements
#: (the renderer has ten category colours).
MAX_CODE = 9
#: Tube radius of the loops and size of the markers, as fractions of the model size.
TUBE_RADIUS = 0.004
#: Marker sizes in pixels: removed faces largest, so that a repaired vertex of the same face
#: shows inside its marker.
MARKER_SIZE = {"removed face": 18.0, "repaired vertex": 11.0, "re-bound point": 14.0}
#: Colour of the parts other than the skin (eyes, teeth): neutral, so the highlights stand out.
ACCESSORY_COLOR = (0.95, 0.95, 0.95)

#: Element kinds of the changes, in legend order.
CHANGE_KINDS = ("removed face", "repaired vertex", "re-bound point")


@dataclass(frozen=True)
class SkinLoop:
    """One boundary loop of the cleaned skin.

    Attributes
    ----------
    kind
        ``"mouth"``, ``"left eye"``, ``"right eye"`` (the loop touches a lip or
        eyelid feature point: clean-up never fills it), ``"border"`` (longer
        than ``max_hole_edges``), ``"hole"`` (short enough for ``close_holes``)
        or ``"filled hole"`` (the rim of a hole ``close_holes`` filled).
    vertices
        Vertex indices in the cleaned skin, in loop order.
    closed
        Whether the last vertex joins the first.
    """

    kind: str
    vertices: np.ndarray
    closed: bool = True

    @property
    def label(self) -> str:
        return f"{self.kind} ({len(self.vertices) - (not self.closed)} edges)"


def loop_kind(loop: np.ndarray, faces: np.ndarray, fp_at: dict[int, list[str]],
              max_hole_edges: int) -> str:
    """Name a boundary loop by the opening feature points at it, else by its length.

    Parameters
    ----------
    loop
        Vertex indices of the loop.
    faces
        (m, 3) faces of the part (to find the vertices of the faces at the loop).
    fp_at
        Vertex index -> ids of the feature points bound to it.
    max_hole_edges
        A loop of at most this many edges is a ``"hole"``, a longer one a ``"border"``.

    Returns
    -------
    str
        As :attr:`SkinLoop.kind`; a loop "touches" a feature point when the point's
        vertex lies on it or on a face at it, the rule :func:`workbench.prepare.cleanup.clean`
        uses to leave openings open.
    """
    on = np.zeros(int(max(faces.max(initial=-1), loop.max(initial=-1))) + 1, bool)
    on[loop] = True
    near = np.union1d(loop, faces[on[faces].any(axis=1)].reshape(-1))
    ids = [i for v in near for i in fp_at.get(int(v), ()) if i in OPENING_FEATURE_POINTS]
    if any(i.startswith(("2.", "8.")) for i in ids):
        return "mouth"
    sides = [mpeg4.feature_point(i).side for i in ids if i.startswith("3.")]
    if sides:
        return "left eye" if sides.count("L") >= sides.count("R") else "right eye"
    return "hole" if len(loop) <= max_hole_edges else "border"


_KIND_ORDER = {"mouth": 0, "left eye": 1, "right eye": 2, "filled hole": 3, "border": 4, "hole": 5}


def skin_loops(model: FaceModel, max_hole_edges: int,
               filled_faces: np.ndarray | None = None) -> list[SkinLoop]:
    """The boundary loops of a model's skin, named, openings first, then longest first.

    Parameters
    ----------
    model
        The (cleaned) model.
    max_hole_edges
        See :func:`loop_kind`.
    filled_faces
        (k, 3) faces of the skin that hole filling added; their rims are
        returned as ``"filled hole"`` loops.
    """
    skin = model.skin
    F = skin.faces
    fp_at: dict[int, list[str]] = {}
    for fp in model.feature_points.values():
        if fp.bound and fp.part == skin.name:
            fp_at.setdefault(int(fp.vertex), []).append(fp.id)
    # undirected: where the orientation flips a loop can run against its faces
    bnd = {(int(min(a, b)), int(max(a, b))) for a, b in topology.boundary_edges(F)}
    loops = []
    for lp in topology.boundary_loops(F):
        a, b = int(lp[-1]), int(lp[0])
        closed = len(lp) > 2 and (min(a, b), max(a, b)) in bnd
        loops.append(SkinLoop(loop_kind(lp, F, fp_at, max_hole_edges), lp, closed))
    if filled_faces is not None and len(filled_faces):
        loops += [SkinLoop("filled hole", lp) for lp in topology.boundary_loops(filled_faces)]
    loops.sort(key=lambda s: (_KIND_ORDER[s.kind], -len(s.vertices), int(s.vertices.min())))
    return loops


def _tube(points: np.ndarray, closed: bool, radius: float) -> pv.PolyData:
    P = np.asarray(points, dtype=np.float64)
    ids = np.arange(len(P))
    if closed:
        ids = np.append(ids, 0)
    line = pv.PolyData(P, lines=np.concatenate([[len(ids)], ids]))
    return line.tube(radius=radius, n_sides=10, capping=not closed)


def _tagged(mesh: pv.PolyData, code: int, element: str) -> pv.PolyData:
    mesh.point_data["element"] = np.full(mesh.n_points, code, dtype=np.int64)
    mesh.field_data["element"] = np.array([element])
    return mesh


def _filled_faces(model: FaceModel, closed: FaceModel, max_hole_edges: int) -> np.ndarray:
    """Skin faces that hole filling added: those of ``closed`` not in the unfilled clean-up."""
    opened, _ = clean(model, close_holes=False, max_hole_edges=max_hole_edges)
    a, b = opened.skin, closed.skin
    if not np.array_equal(a.vertices, b.vertices):
        # hole filling adds faces only, so both runs share the vertices; anything
        # else means the clean-up changed behaviour and the comparison is void
        raise WorkbenchError(f"cleanup-report: on model {model.name!r} hole filling changed "
                             f"the vertices of part {a.name!r}; cannot tell the filled faces")
    old = {tuple(sorted(f)) for f in a.faces.tolist()}
    return np.array([f for f in b.faces.tolist() if tuple(sorted(f)) not in old],
                    dtype=np.int64).reshape(-1, 3)


class CleanupReport:
    """Where :func:`workbench.prepare.cleanup.clean` changes a model, drawn on the cleaned model.

    The picture shows the cleaned skin in light grey with the other parts in
    white, and on it, in one colour per element (legend on the right):

    * each boundary loop of the skin as a tube, named by what it is: the
      mouth and eye openings (loops touching a lip or eyelid feature point,
      which the clean-up never closes), the border of the mesh, holes short
      enough for ``close_holes`` (at most ``max_hole_edges`` edges) and, with
      ``close_holes``, the holes that were filled (rim and filling);
    * the faces the clean-up removed (duplicates, null faces, fins on
      non-manifold edges), with a marker at each;
    * the vertices it repaired: merged into a coincident vertex or split
      where several fans met;
    * the feature points it re-bound, because their vertex went, labelled.

    It matters because every later stage trusts the mesh: a duplicate face
    or a fin breaks the edge-depth regions, a hole next to a feature point
    changes its Sibson neighbourhood, and a re-bound point moves a FAPU. On
    a clean model nothing is highlighted but the loops, and the title says
    "nothing to fix". The table gives the counts per step (summed over the
    parts); the notes the part sizes before and after.
    """

    name = "cleanup-report"
    title = "Clean-up report"
    description = (
        "What the mesh clean-up removes, merges, splits and re-binds, drawn on the cleaned "
        "model with its boundary loops (mouth, eyes, border, holes) and per-step counts."
    )
    parameters = (
        Param("close_holes", "bool", False,
              "also fill holes of at most max_hole_edges edges (mouth and eyes stay open)"),
        Param("max_hole_edges", "int", 30,
              "largest hole to fill, in boundary edges; longer loops are borders",
              minimum=3, maximum=100000),
        Param("show", "choice", "both",
              "'loops': boundary loops; 'changes': removed faces, repaired vertices and "
              "re-bound points; 'both'", choices=("loops", "changes", "both")),
    )

    def compute(self, session: Session, close_holes: bool = False, max_hole_edges: int = 30,
                show: str = "both") -> Layer:
        """The clean-up layer of ``session.model`` (see the class docstring).

        Every highlighted dataset carries its element name in the field data
        ``"element"`` and the category code in the point array ``"element"``;
        loop tubes also carry their cleaned-skin vertex indices (``"vertices"``).
        """
        model = session.model
        cleaned, report = clean(model, close_holes=close_holes, max_hole_edges=max_hole_edges)
        filled = None
        if close_holes and report.part(model.skin.name).step("close_holes").faces_added:
            filled = _filled_faces(model, cleaned, max_hole_edges)
        loops = skin_loops(cleaned, max_hole_edges, filled) if show != "changes" else []

        removed = np.concatenate([p.removed_faces for p in report.parts]).reshape(-1, 3, 3)
        repaired = np.concatenate([p.repaired_vertices for p in report.parts]).reshape(-1, 3)
        rebound = list(report.rebound)
        changes: list[tuple[str, int]] = []
        if show != "loops":
            changes = [(k, n) for k, n in zip(CHANGE_KINDS, (len(removed), len(repaired),
                                                             len(rebound)), strict=True) if n]

        # The changes take the first (strongest) colours; then one code per loop while
        # the ten colours last, the remaining loops sharing the last code.
        categories: dict[int, str] = {0: "skin"}
        change_code = {}
        for k, n in changes:
            change_code[k] = len(categories)
            categories[len(categories)] = f"{k} ({n})"
        first = len(categories)
        room = MAX_CODE + 1 - first
        n_own = len(loops) if len(loops) <= room else room - 1
        loop_codes = []
        for i, lp in enumerate(loops):
            code = first + min(i, n_own)
            loop_codes.append(code)
            categories[code] = lp.label if i < n_own else f"{len(loops) - n_own} more loops"

        def lm(mesh: pv.PolyData, **kw) -> LayerMesh:
            return LayerMesh(mesh, scalars="element", categories=categories,
                             show_scalar_bar=False, scalar_bar_title="clean-up", **kw)

        skin = _tagged(part_to_polydata(cleaned.skin), 0, "skin")
        meshes = [lm(skin)]
        meshes[0].show_scalar_bar = True
        meshes += accessory_meshes(cleaned, color=ACCESSORY_COLOR, textures=session.textures)
        radius = TUBE_RADIUS * model.size
        V = cleaned.skin.vertices
        for lp, code in zip(loops, loop_codes, strict=True):
            tube = _tagged(_tube(V[lp.vertices], lp.closed, radius), code, lp.label)
            tube.field_data["vertices"] = lp.vertices  # cleaned-skin indices, for front ends
            meshes.append(lm(tube))
        if filled is not None and len(filled) and loops:
            patch = pv.PolyData(V.copy(), np.hstack([np.full((len(filled), 1), 3), filled]))
            code = next(c for lp, c in zip(loops, loop_codes, strict=True)
                        if lp.kind == "filled hole")
            meshes.append(lm(_tagged(patch.clean(), code, "filled faces")))

        labels: list[Label] = []
        if "removed face" in change_code:
            c = change_code["removed face"]
            cells = np.hstack([np.full((len(removed), 1), 3),
                               np.arange(3 * len(removed)).reshape(-1, 3)])
            tris = pv.PolyData(removed.reshape(-1, 3).copy(), cells.ravel())
            meshes.append(lm(_tagged(tris, c, "removed faces"), smooth_shading=False))
            centres = pv.PolyData(removed.mean(axis=1))
            meshes.append(lm(_tagged(centres, c, "removed face centres"), style="points",
                             point_size=MARKER_SIZE["removed face"]))
        if "repaired vertex" in change_code:
            pts = pv.PolyData(repaired.copy())
            meshes.append(lm(_tagged(pts, change_code["repaired vertex"], "repaired vertices"),
                             style="points", point_size=MARKER_SIZE["repaired vertex"]))
        if "re-bound point" in change_code:
            P = np.array([cleaned.position(r.id) for r in rebound])
            pts = pv.PolyData(P.copy())
            meshes.append(lm(_tagged(pts, change_code["re-bound point"], "re-bound points"),
                             style="points", point_size=MARKER_SIZE["re-bound point"]))
            labels.append(Label(P, [f"{r.id} re-bound" for r in rebound]))

        table = []
        for step in STEPS:
            reps = [(p.part, s) for p in report.parts for s in p.steps if s.step == step]
            if not reps:
                continue
            row = {"step": step}
            for key, attr in (("vertices removed", "vertices_removed"),
                              ("vertices added", "vertices_added"),
                              ("faces removed", "faces_removed"), ("faces added", "faces_added"),
                              ("holes closed", "holes_closed"),
                              ("holes left open", "holes_protected")):
                row[key] = int(sum(getattr(s, attr) for _, s in reps))
            row["parts"] = ", ".join(name for name, s in reps if s.changed) or "-"
            table.append(row)

        notes = []
        if not report.changed:
            notes.append("nothing to fix: the clean-up changes no part")
        for p in report.parts:
            if p.changed:
                notes.append(f"{p.part}: {p.before.n_vertices} -> {p.after.n_vertices} vertices, "
                             f"{p.before.n_faces} -> {p.after.n_faces} faces")
        for r in rebound:
            notes.append(f"feature point {r.id} re-bound from vertex {r.old_vertex} to "
                         f"{r.new_vertex} of {r.part} ({r.distance:.3g} model units away)")
        if loops:
            notes.append("skin boundary loops: " + ", ".join(lp.label for lp in loops))
        open_parts = [f"{p.part} ({p.after.n_boundary_loops})" for p in report.parts
                      if p.part != model.skin.name and p.after.n_boundary_loops]
        if open_parts:
            notes.append("other parts with boundary loops: " + ", ".join(open_parts))

        if report.changed:
            words = (("face removed", "faces removed"), ("vertex repaired", "vertices repaired"),
                     ("point re-bound", "points re-bound"))
            counts = [f"{n} {one if n == 1 else many}" for (one, many), n in
                      zip(words, (len(removed), len(repaired), len(rebound)), strict=True) if n]
            if close_holes:
                n = sum(p.step("close_holes").holes_closed for p in report.parts)
                counts.append(f"{n} hole{'s' if n != 1 else ''} filled")
            title = f"Clean-up of {model.name}: " + ", ".join(counts)
        else:
            title = f"Clean-up of {model.name}: nothing to fix"
        return Layer(title, meshes, labels, table=table, notes=notes)
