"""Texture images on parts: images read with Pillow, meshes split at texture seams.

A :class:`~workbench.model.Part` keeps one (u, v) per triangle corner (a vertex on a seam
has several). VTK wants one per point, so a textured part is drawn as a mesh with one
point per distinct (vertex, u, v) pair; ``field_data["vertex_index"]`` maps each point to
its vertex, and :func:`set_part_points` updates such a mesh from the part's vertex
positions (a pose). Images are read once per file (any format Pillow reads: TGA, PNG,
JPEG...); one that cannot be read is a :class:`UserWarning` naming it, and the part is
drawn in its colour.

TGA rows: a TGA header says whether its rows run from the bottom or the top, and Pillow
honours it. The face tools whose heads we read (Crystal TTVS, Xface) do not: they take
the rows as stored, top row first, and their models' texture coordinates are made for
that (read Pillow's way, song's ``front.tga`` shows the lips above the eyes and lands the
lips on the forehead). :data:`TGA_ROWS_AS_STORED` follows those tools.
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np
import pyvista as pv

from workbench.model import Part
from workbench.view.normals import set_point_normals

__all__ = ["VERTEX_INDEX", "texture_image", "textured_polydata", "part_points", "set_part_points",
           "part_texture"]

#: ``field_data`` key of a split mesh: the part vertex of each point.
VERTEX_INDEX = "vertex_index"
#: Take a bottom-up TGA's rows as stored, top row first, as the face tools do.
TGA_ROWS_AS_STORED = True


@functools.lru_cache(maxsize=32)
def _read_image(path: str) -> np.ndarray | None:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            bottom_up = im.format == "TGA" and im.info.get("orientation", 1) == -1
            im = im.convert("RGBA" if im.mode in ("RGBA", "LA", "P") else "RGB")
            a = np.asarray(im, dtype=np.uint8).copy()
        if bottom_up and TGA_ROWS_AS_STORED:
            a = np.ascontiguousarray(a[::-1])
    except (OSError, UnidentifiedImageError) as exc:
        warnings.warn(f"{path}: cannot read the texture image ({exc}); drawn untextured",
                      UserWarning, stacklevel=3)
        return None
    a.setflags(write=False)
    return a


def texture_image(path: str | Path) -> np.ndarray | None:
    """(h, w, 3 or 4) uint8 pixels of an image, top row first; ``None`` if unreadable."""
    return _read_image(str(Path(path)))


def part_texture(part: Part) -> pv.Texture | None:
    """The part's image as a VTK texture (rows flipped: VTK's v runs up), or ``None``."""
    if not part.textured:
        return None
    img = texture_image(part.texture)
    if img is None:
        return None
    return pv.Texture(np.ascontiguousarray(img))


def textured_polydata(part: Part, vertices: np.ndarray | None = None) -> pv.PolyData:
    """The part split at its texture seams, with texture coordinates.

    Parameters
    ----------
    part
        A part with ``texcoords``.
    vertices
        Optional (n, 3) positions of the part's vertices (a pose), model units.

    Returns
    -------
    pyvista.PolyData
        One point per distinct (vertex, u, v); ``active_texture_coordinates`` set and
        ``field_data[VERTEX_INDEX]`` the vertex of each point.
    """
    V = part.vertices if vertices is None else np.asarray(vertices, np.float64)
    F = part.faces
    corners = np.c_[F.reshape(-1, 1).astype(np.float64), part.texcoords.reshape(-1, 2)]
    uniq, inv = np.unique(corners, axis=0, return_inverse=True)
    vid = uniq[:, 0].astype(np.int64)
    tris = inv.reshape(-1, 3)
    cells = np.hstack([np.full((len(tris), 1), 3, np.int64), tris]).ravel()
    mesh = pv.PolyData(np.array(V[vid], np.float64), cells)
    mesh.active_texture_coordinates = np.ascontiguousarray(uniq[:, 1:])
    mesh.field_data[VERTEX_INDEX] = vid
    if part.vertex_colors is not None:
        mesh.point_data["rgb"] = (np.asarray(part.vertex_colors)[vid] * 255).round().astype(
            np.uint8)
    return mesh


def part_points(mesh: pv.PolyData, vertices: np.ndarray) -> np.ndarray:
    """The positions of ``mesh``'s points for a part's vertex positions (a textured part's
    mesh is split at its seams: several points per vertex)."""
    if VERTEX_INDEX in mesh.field_data:
        return np.asarray(vertices)[np.asarray(mesh.field_data[VERTEX_INDEX])]
    return np.asarray(vertices)


def set_part_points(mesh: pv.PolyData, vertices: np.ndarray) -> None:
    """Move a part's mesh to new vertex positions, split (textured) or not; a mesh drawn
    smooth (with point normals) gets its normals recomputed for them."""
    mesh.points = part_points(mesh, vertices)
    if mesh.GetPointData().GetNormals() is not None:
        set_point_normals(mesh)
