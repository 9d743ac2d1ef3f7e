"""Level of detail: a coarser twin of a big mesh, drawn in its place for interactive pictures.

A slider move or a played frame is sent to the web page as a half-size picture,
the full-size one following once the changes rest (:mod:`workbench.app.scene`).
At half size a 30 k-triangle face covers about a pixel a triangle, and on the CPU
(Mesa llvmpipe) the triangles cost as much as the pixels: so those pictures draw
a twin of the mesh with fewer triangles, as ParaView draws a decimated geometry
while the camera moves. Every picture at rest is drawn from the full mesh.

The twin is the same surface on a subset of the mesh's own points, so each
frame it takes the posed positions and normals of those points (no second
pose, and the normals are those of the full mesh): a decimation that only
removes vertices (``vtkDecimatePro`` without splitting), with the mesh's
boundaries, texture seams and its colour edges (painted brows, lip borders:
triangles whose corners differ in colour) kept at full resolution.

:func:`coarse_triangles` is the decimation over arrays; :func:`add_coarse_twins`
adds the twins of a plotter's big meshes, and :meth:`CoarseView.drawn_coarse`
shows them instead of the meshes for one render.
"""

from __future__ import annotations

import contextlib
import weakref
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np
import pyvista as pv
from vtkmodules.util.numpy_support import vtk_to_numpy

#: A mesh with more triangles than this gets a twin of about this many.
LOD_TRIANGLES = 10_000
#: At most this fraction of the decimated triangles is removed (a flat region keeps some).
MAX_REDUCTION = 0.9
#: Two corners of a triangle whose colours differ by more than this (0-1, any channel)
#: make it a colour edge, kept at full resolution.
COLOUR_STEP = 0.04


def colour_edges(triangles: np.ndarray, colours: np.ndarray,
                 step: float = COLOUR_STEP) -> np.ndarray:
    """Which triangles touch a point whose colour differs from a neighbour's by more than
    ``step`` (colours in 0-1, (n, 3)): the painted detail a decimation would smear.

    Returns
    -------
    numpy.ndarray
        (m,) bool, one per triangle.
    """
    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    c = np.asarray(colours, np.float64)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    jump = np.abs(c[edges[:, 0]] - c[edges[:, 1]]).max(axis=1) > step
    marked = np.zeros(len(c), bool)
    marked[edges[jump].ravel()] = True
    return marked[t].any(axis=1)


def coarse_triangles(points: np.ndarray, triangles: np.ndarray, keep: np.ndarray | None = None,
                     budget: int = LOD_TRIANGLES) -> np.ndarray | None:
    """Triangles of a coarser version of a mesh, on a subset of its points.

    Parameters
    ----------
    points
        (n, 3) positions (model units).
    triangles
        (m, 3) indices into ``points``.
    keep
        (m,) bool: triangles kept as they are (e.g. :func:`colour_edges`); their corners,
        like the mesh's boundary points, are never removed.
    budget
        About how many triangles the result has (at most :data:`MAX_REDUCTION` of the
        others removed).

    Returns
    -------
    numpy.ndarray or None
        (k, 3) indices into ``points`` (the same points: none moves), ``None`` when the
        mesh has no more than ``budget`` triangles.
    """
    from vtkmodules.vtkFiltersCore import vtkDecimatePro

    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    if len(t) <= budget:
        return None
    keep = np.zeros(len(t), bool) if keep is None else np.asarray(keep, bool)
    rest = t[~keep]
    if len(rest) == 0:
        return None
    reduction = min(MAX_REDUCTION, 1.0 - max(0, budget - int(keep.sum())) / len(rest))
    mesh = pv.PolyData(np.asarray(points, np.float64),
                       np.hstack([np.full((len(rest), 1), 3), rest]).ravel())
    mesh.point_data["index"] = np.arange(len(points), dtype=np.int64)
    decimate = vtkDecimatePro()
    decimate.SetInputData(mesh)
    decimate.SetTargetReduction(reduction)
    decimate.PreserveTopologyOn()  # no holes, no joined sheets
    decimate.SplittingOff()  # no new points: every point is one of the mesh's
    decimate.BoundaryVertexDeletionOff()  # boundaries (and the kept triangles' rim) stay
    decimate.Update()
    out = pv.wrap(decimate.GetOutput())
    index = np.asarray(out.point_data["index"])
    decimated = index[out.faces.reshape(-1, 4)[:, 1:]] if out.n_cells else np.zeros((0, 3), int)
    return np.concatenate([t[keep], decimated])


#: Decimations by part (weakly: they go with the model), and by the mesh drawn for it (a
#: textured part's mesh is split at its seams).
_DECIMATED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def part_coarse_triangles(part, mesh: pv.PolyData, rest_points: np.ndarray,
                          budget: int = LOD_TRIANGLES) -> np.ndarray | None:
    """:func:`coarse_triangles` of the mesh drawn for ``part`` at its rest points, colour
    edges kept; cached per part and mesh size (the rest shape decides, not a pose)."""
    cache = _DECIMATED.setdefault(part, {})
    key = (mesh.n_points, mesh.n_cells, budget)
    if key not in cache:
        triangles = mesh.faces.reshape(-1, 4)[:, 1:]
        keep = (colour_edges(triangles, np.asarray(mesh.point_data["rgb"]) / 255.0)
                if "rgb" in mesh.point_data and len(triangles) > budget else None)
        cache[key] = coarse_triangles(rest_points, triangles, keep, budget)
    return cache[key]


@dataclass
class Twin:
    """A mesh drawn by ``actor`` and its coarser twin drawn by ``coarse_actor``, whose
    points are the mesh's points ``kept``."""

    mesh: pv.PolyData
    actor: object
    coarse: pv.PolyData
    coarse_actor: object
    kept: np.ndarray
    synced: tuple[int, int] = (-1, -1)  # the mesh's points' and normals' times, last copied

    def sync(self) -> None:
        """Give the twin the mesh's current positions and normals (of its points)."""
        points, normals = self.mesh.GetPoints(), self.mesh.GetPointData().GetNormals()
        times = (points.GetMTime(), normals.GetMTime() if normals is not None else 0)
        if times == self.synced:
            return
        own = self.coarse.GetPoints()
        vtk_to_numpy(own.GetData())[:] = vtk_to_numpy(points.GetData())[self.kept]
        own.Modified()
        own_normals = self.coarse.GetPointData().GetNormals()
        if normals is not None and own_normals is not None:
            vtk_to_numpy(own_normals)[:] = vtk_to_numpy(normals)[self.kept]
            own_normals.Modified()
        self.synced = times


def twin_mesh(mesh: pv.PolyData, triangles: np.ndarray) -> tuple[pv.PolyData, np.ndarray]:
    """The mesh of ``triangles`` (indices into ``mesh``'s points) on the points they use,
    with ``mesh``'s point arrays (colours, texture coordinates, normals); and those points'
    indices in ``mesh``."""
    kept, local = np.unique(np.asarray(triangles, np.int64).ravel(), return_inverse=True)
    tris = local.reshape(-1, 3)
    coarse = pv.PolyData(np.array(mesh.points[kept], np.float64),
                         np.hstack([np.full((len(tris), 1), 3), tris]).ravel())
    for name in mesh.point_data.keys():
        coarse.point_data[name] = np.array(mesh.point_data[name][kept])
    if mesh.point_data.active_scalars_name is not None:
        coarse.point_data.active_scalars_name = mesh.point_data.active_scalars_name
    if mesh.GetPointData().GetNormals() is not None:
        coarse.point_data.active_normals_name = mesh.GetPointData().GetNormals().GetName()
    if mesh.GetPointData().GetTCoords() is not None:
        coarse.GetPointData().SetActiveTCoords(mesh.GetPointData().GetTCoords().GetName())
    return coarse, kept


def twin_actor(actor, coarse: pv.PolyData):
    """An actor drawing ``coarse`` as ``actor`` draws its mesh (the same mapper settings,
    properties, texture and shader replacements), hidden."""
    from vtkmodules.vtkRenderingCore import vtkActor

    mapper = type(actor.GetMapper())()
    mapper.ShallowCopy(actor.GetMapper())
    mapper.SetInputData(coarse)
    twin = vtkActor()
    twin.ShallowCopy(actor)  # property, backface property, texture, placement
    twin.SetMapper(mapper)
    twin.SetShaderProperty(actor.GetShaderProperty())  # e.g. the mouth cavity
    twin.SetVisibility(False)
    twin.PickableOff()
    return twin


class CoarseView:
    """The coarse twins of a plotter's meshes (:func:`add_coarse_twins`)."""

    def __init__(self, twins: list[Twin]) -> None:
        self.twins = twins

    @contextlib.contextmanager
    def drawn_coarse(self, on: bool = True) -> Iterator[None]:
        """Within the block, the twins are drawn instead of their meshes (``on``; else
        nothing changes)."""
        if not on or not self.twins:
            yield
            return
        for twin in self.twins:
            twin.sync()
            twin.actor.SetVisibility(False)
            twin.coarse_actor.SetVisibility(True)
        try:
            yield
        finally:
            for twin in self.twins:
                twin.coarse_actor.SetVisibility(False)
                twin.actor.SetVisibility(True)


def add_coarse_twins(pl: pv.Plotter, meshes: Mapping[str, pv.PolyData],
                     triangles: Mapping[str, np.ndarray | None]) -> CoarseView:
    """Add to ``pl`` a hidden coarse twin of each mesh given coarse ``triangles`` (indices
    into its points; ``None``: none), drawn instead of it by :meth:`CoarseView.drawn_coarse`.

    Each mesh must be drawn by an actor of ``pl``'s current renderer whose mapper takes it
    as input (as :func:`workbench.view.render.add_model` draws them).
    """
    actors = {id(a.GetMapper().GetInput()): a for a in pl.renderer.GetActors()
              if a.GetMapper() is not None}
    twins = []
    for name, mesh in meshes.items():
        tris = triangles.get(name)
        actor = actors.get(id(mesh))
        if tris is None or actor is None:
            continue
        coarse, kept = twin_mesh(mesh, tris)
        twin = twin_actor(actor, coarse)
        pl.renderer.AddActor(twin)
        twins.append(Twin(mesh, actor, coarse, twin, kept))
    return CoarseView(twins)
