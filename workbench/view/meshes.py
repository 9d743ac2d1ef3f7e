"""Thin adapters from workbench arrays to PyVista datasets (no rendering here)."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.model import FaceModel, Part


def part_to_polydata(part: Part, vertices: np.ndarray | None = None) -> pv.PolyData:
    """A part as a triangle :class:`pyvista.PolyData` (optionally with other positions).

    Vertex order is kept, so point arrays can be attached by vertex index.
    """
    V = part.vertices if vertices is None else np.asarray(vertices, dtype=np.float64)
    F = part.faces
    cells = np.hstack([np.full((len(F), 1), 3, dtype=np.int64), F]).ravel()
    mesh = pv.PolyData(np.array(V, dtype=np.float64), cells)
    if part.vertex_colors is not None:
        mesh.point_data["rgb"] = (np.asarray(part.vertex_colors) * 255).round().astype(np.uint8)
    return mesh


def skin_mesh(model: FaceModel, vertices: np.ndarray | None = None) -> pv.PolyData:
    """The model's skin as PolyData, vertex order kept (optionally at other positions)."""
    return part_to_polydata(model.skin, vertices)
