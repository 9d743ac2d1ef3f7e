"""Smooth-shading normals of a moving triangle mesh, recomputed each frame.

A posed face is drawn with one normal per vertex: the normalised sum of the unit
normals of the triangles around it (what :meth:`pyvista.PolyData.compute_normals`
gives with ``split_vertices=False``: VTK's ``vtkPolyDataNormals`` without splitting).
One compiled pass over the triangles adds each triangle's unit normal to its three
corners: a few per cent of the time of ``vtkPolyDataNormals``, which rebuilds its
cell links and walks them on every frame (8 of the 37 ms of an animation frame of
generic-b), or of the same sums in numpy (its gathers alone take 2 ms).

:func:`set_point_normals` stores them on a drawn mesh; whatever moves the mesh calls it
again (:func:`workbench.view.textures.set_part_points` does). Not a VTK filter between
the mesh and its mapper: a Python filter's pipeline passes cost half a millisecond per
part and frame, more than the normals of the small parts themselves.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkPolyData

__all__ = ["mesh_normals", "set_point_normals", "vertex_normals"]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _vertex_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Each vertex's normalised sum of its triangles' unit normals (VTK's triangle
    normal: the cross product of the edges from the second corner, normalised; a
    degenerate triangle adds nothing, a vertex with nothing added keeps zero)."""
    sums = np.zeros((points.shape[0], 3))
    for k in range(triangles.shape[0]):
        i, j, m = triangles[k, 0], triangles[k, 1], triangles[k, 2]
        ax = points[m, 0] - points[j, 0]
        ay = points[m, 1] - points[j, 1]
        az = points[m, 2] - points[j, 2]
        bx = points[i, 0] - points[j, 0]
        by = points[i, 1] - points[j, 1]
        bz = points[i, 2] - points[j, 2]
        nx = ay * bz - az * by
        ny = az * bx - ax * bz
        nz = ax * by - ay * bx
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length == 0.0:
            continue
        for v in (i, j, m):
            sums[v, 0] += nx / length
            sums[v, 1] += ny / length
            sums[v, 2] += nz / length
    normals = np.zeros((points.shape[0], 3), dtype=np.float32)
    for v in range(points.shape[0]):
        length = np.sqrt(sums[v, 0] ** 2 + sums[v, 1] ** 2 + sums[v, 2] ** 2)
        if length > 0.0:
            for c in range(3):
                normals[v, c] = sums[v, c] / length
    return normals


def vertex_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit vertex normals: each the normalised sum of its triangles' unit normals.

    Parameters
    ----------
    points
        (n, 3) vertex positions (model units).
    triangles
        (m, 3) vertex indices, wound consistently (the normals follow the winding).

    Returns
    -------
    (n, 3) float32 unit normals (zero for a vertex of no or only degenerate triangles,
    as VTK leaves them).
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    t = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(t) and (t.min() < 0 or t.max() >= len(p)):
        raise ValueError(f"triangle corner outside the {len(p)} points")
    return _vertex_normals(p, t)


def mesh_normals(mesh: vtkPolyData, points: np.ndarray | None = None) -> np.ndarray:
    """:func:`vertex_normals` of an all-triangle ``mesh`` at ``points`` (default its own).

    Only reads ``mesh``, so the normals of the next frame can be computed in another
    thread while the current one is drawn.

    Raises
    ------
    ValueError
        When ``mesh`` has cells other than triangles (the workbench makes none).
    """
    polys = mesh.GetPolys()
    n_cells = polys.GetNumberOfCells()
    connectivity = vtk_to_numpy(polys.GetConnectivityArray())
    if mesh.GetNumberOfCells() != n_cells or len(connectivity) != 3 * n_cells:
        raise ValueError("smooth-shading normals are computed for triangle meshes only")
    if points is None:
        points = vtk_to_numpy(mesh.GetPoints().GetData()) if mesh.GetNumberOfPoints() else (
            np.zeros((0, 3)))
    return vertex_normals(points, connectivity.reshape(-1, 3))


def set_point_normals(mesh: vtkPolyData, normals: np.ndarray | None = None) -> None:
    """Give ``mesh`` its active point normals ("Normals", float32): ``normals`` ((n, 3)),
    or :func:`mesh_normals` of its current points; call it again after moving them.

    Raises
    ------
    ValueError
        When ``mesh`` has cells other than triangles (the workbench makes none).
    """
    if normals is None:
        normals = mesh_normals(mesh)
    array = numpy_to_vtk(np.ascontiguousarray(normals, dtype=np.float32), deep=1)
    array.SetName("Normals")
    mesh.GetPointData().SetNormals(array)
