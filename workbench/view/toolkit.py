"""The plugin toolkit: the small helpers every analysis plugin needs, in one place.

A plugin (:mod:`workbench.view.plugin`) reads a
:class:`~workbench.view.session.Session` and returns a layer. Most plugins
then need the same few things: the model's unit for labels, the feature point
asked for (or the selected one) and its skin vertex, the parts other than the
skin drawn in neutral colours so the field on the skin stands out, what a
FAP-driven plugin animates (:func:`fap_request`), the rig's Sibson site of a
feature point and its raw Sibson coordinate field, a distance in hops, and
outward normals. They live here so that plugins import them instead of
copying them; the built-in plugins in ``facewb_plugins`` use nothing else.

Everything here reads public data only (``Rig.sites``, ``Rig.kinematics``,
the model's feature points); nothing reaches into the rig's internals.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from workbench.errors import WorkbenchError
from workbench.geometry import regions
from workbench.geometry.sibson import sibson_coordinates
from workbench.model import FaceModel
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import (
    SESSION_FRAME_PARAM,
    LayerMesh,
    Param,
    PluginParamError,
    fap_request,
)
from workbench.view.session import Session
from workbench.view.textures import part_texture, textured_polydata

if TYPE_CHECKING:  # pragma: no cover
    import pyvista as pv

    from workbench.animation.rig import Rig

__all__ = [
    "NEUTRAL_COLORS",
    "NEUTRAL_GREY",
    "Session",
    "accessory_meshes",
    "fap_list",
    "fap_params",
    "fap_request",
    "feature_point_arg",
    "local_hops",
    "outward_normals",
    "polylines",
    "rig_sibson",
    "sibson_field",
    "site_index",
    "skin_vertex",
    "unit_name",
]

#: Colours of the parts other than the skin in plugin pictures, by role: the eyes and
#: teeth in their own whites, every other part in :data:`NEUTRAL_GREY`.
NEUTRAL_COLORS: Mapping[str, tuple[float, float, float]] = {
    "eyeball_l": (0.97, 0.97, 0.95), "eyeball_r": (0.97, 0.97, 0.95),
    "teeth_upper": (0.96, 0.94, 0.86), "teeth_lower": (0.96, 0.94, 0.86),
}
NEUTRAL_GREY = (0.78, 0.78, 0.78)


def unit_name(model: FaceModel, short: bool = False) -> str:
    """The model's length unit for labels.

    ``"model units"`` when the model does not say (``"units"`` with ``short``,
    for a colour-bar title).
    """
    if model.units not in ("", "unknown"):
        return model.units
    return "units" if short else "model units"


def feature_point_arg(session: Session, fp: str | None) -> str:
    """The feature point a plugin was given, else the session's selected one.

    Raises
    ------
    PluginParamError
        Neither is set.
    """
    fp = session.selected_fp if fp is None else fp
    if fp is None:
        raise PluginParamError("parameter fp: no feature point given and none selected")
    return str(fp)


def skin_vertex(model: FaceModel, fp: str) -> int:
    """Index of the skin vertex a feature point is bound to.

    Raises
    ------
    PluginParamError
        The model has no such point, or it is a free point or on another part
        (it has no influence region on the skin: it moves rigidly or not at all).
    """
    if fp not in model.feature_points:
        raise PluginParamError(f"parameter fp: model {model.name!r} has no feature point {fp}")
    p = model.feature_points[fp]
    if not p.bound or p.part != model.skin.name:
        where = "a free point" if not p.bound else f"on part {p.part!r}"
        raise PluginParamError(
            f"parameter fp: feature point {fp} is {where}, not on the skin: it has no "
            f"influence region (it moves rigidly or not at all)")
    return int(p.vertex)


def accessory_meshes(
    model: FaceModel,
    vertices: Mapping[str, np.ndarray] | None = None,
    color: tuple[float, float, float] | None = None,
    textures: bool = False,
) -> list[LayerMesh]:
    """The parts other than the skin, plain, so that the face reads as a face.

    Parameters
    ----------
    model
        The model.
    vertices
        Positions by part name (a pose, model units); default: the neutral face.
    color
        ``None``: :data:`NEUTRAL_COLORS` by role, :data:`NEUTRAL_GREY` otherwise.
        A colour: each part's own colour if it has one, else this.
    textures
        Draw a part's texture image (when it has one that can be read) instead of the
        colour; plugins pass their session's :attr:`Session.textures`.
    """
    out = []
    for p in model.parts.values():
        if p.role == "skin":
            continue
        if color is None:
            c = NEUTRAL_COLORS.get(p.role, NEUTRAL_GREY)
        else:
            c = p.color if p.color is not None else color
        V = None if vertices is None else vertices[p.name]
        image = part_texture(p) if textures else None
        if image is not None:
            out.append(LayerMesh(textured_polydata(p, V), texture=image, show_scalar_bar=False))
        else:
            out.append(LayerMesh(part_to_polydata(p, V), color=c, show_scalar_bar=False))
    return out


def fap_list(text: str, limit: int, param: str = "faps") -> list[int]:
    """A plugin parameter naming low-level FAPs, ``"3,4,open_jaw"`` -> FAP numbers.

    Repeats are dropped; FAPs 1 and 2 (viseme, expression) and more than ``limit`` FAPs are
    refused with a :class:`~workbench.view.plugin.PluginParamError` naming ``param``.
    """
    from workbench import mpeg4

    out: list[int] = []
    for key in (k.strip() for k in str(text).split(",") if k.strip()):
        try:
            f = mpeg4.fap(int(key) if key.isdigit() else key)
        except WorkbenchError as exc:
            raise PluginParamError(f"parameter {param}: {exc}") from None
        if f.number < 3:
            raise PluginParamError(f"parameter {param}: FAP {f.number} is high-level")
        if f.number not in out:
            out.append(f.number)
    if not 1 <= len(out) <= limit:
        raise PluginParamError(f"parameter {param}: give 1 to {limit} FAPs, got {len(out)}")
    return out


def polylines(points: list[np.ndarray]) -> pv.PolyData:
    """One polyline per (k, 3) array of points, all in a single dataset (for charts)."""
    import pyvista as pv

    pts = np.concatenate(points) if points else np.zeros((0, 3))
    cells: list[int] = []
    start = 0
    for p in points:
        cells += [len(p), *range(start, start + len(p))]
        start += len(p)
    return pv.PolyData(pts, lines=np.array(cells, dtype=np.int64))


def fap_params(fap: int = 3, value: float = 512.0) -> tuple[Param, Param, Param]:
    """The parameters of a plugin driven by one FAP of its own or the session's frame:
    ``fap``, ``value`` (FAPU; AU for the angle FAPs) and ``use_session_frame``, the
    arguments of :func:`fap_request`. Give ``compute`` the same defaults."""
    from workbench import mpeg4

    return (
        Param("fap", "fap", fap, f"FAP number or name (default {fap}, {mpeg4.fap(fap).name})"),
        Param("value", "float", value, "FAP value in FAPU (AU = 1e-5 rad for the angle FAPs)",
              minimum=-1e6, maximum=1e6),
        Param(SESSION_FRAME_PARAM, "bool", False,
              "show the session's current FAP frame instead of fap = value"),
    )


def local_hops(V: np.ndarray, F: np.ndarray, v: int, distance: float) -> int:
    """A distance (model units) in hops at vertex ``v``, at least one.

    The rig's conversion for ``metric="hops"``: ``distance`` over the mean edge
    length of the vertices within ``distance`` of ``v``
    (:func:`workbench.geometry.regions.local_edge_length`).
    """
    ell = regions.local_edge_length(V, F, [v], distance)[0]
    return max(1, round(distance / ell))


def site_index(rig: Rig, fp: str) -> int:
    """Column of a skin feature point's site in ``rig.sites``.

    The rig's sites are one per skin vertex carrying feature points, in
    ascending vertex order, then the free points and the cage
    (:class:`workbench.animation.rig.Rig`); the site is checked to lie at
    the point's vertex (within a hundredth of an edge: points on coincident
    vertices get sites set a little apart).

    Raises
    ------
    PluginParamError
        The point is not on the skin.
    WorkbenchError
        The rig has no sites, or none at the point's vertex.
    """
    model = rig.model
    v = skin_vertex(model, fp)
    if rig.sites is None:
        raise WorkbenchError(f"model {model.name!r}: the rig has no Sibson sites")
    skin = model.skin.name
    carrying = sorted({int(p.vertex) for p in model.feature_points.values()
                       if p.bound and p.part == skin})
    j = carrying.index(v)
    V = model.skin.vertices
    if np.linalg.norm(rig.sites[j] - V[v]) > 1e-2 * regions.mean_edge_length(V, model.skin.faces):
        raise WorkbenchError(f"feature point {fp}: no rig site at its skin vertex {v}")
    return j


_SIBSON: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def rig_sibson(rig: Rig) -> sp.csc_matrix:
    """(n_skin, M) raw Sibson coordinates of the skin vertices on ``rig.sites``.

    The coordinates before the rig's region rules and border taper: the
    natural-neighbour weights of the 3D Voronoi diagram of all the sites
    (skin feature points, free points, cage). Computed once per rig.
    """
    S = _SIBSON.get(rig)
    if S is None:
        if rig.sites is None:
            raise WorkbenchError(f"model {rig.model.name!r}: the rig has no Sibson sites")
        S = sp.csc_matrix(sibson_coordinates(rig.sites, rig.model.skin.vertices))
        _SIBSON[rig] = S
    return S


def sibson_field(rig: Rig, fp: str) -> np.ndarray:
    """(n_skin,) raw Sibson coordinate of a skin feature point's site on every skin vertex
    (dimensionless, 0..1; see :func:`rig_sibson`)."""
    j = site_index(rig, fp)
    return np.asarray(rig_sibson(rig)[:, [j]].toarray()).ravel()


def outward_normals(mesh: pv.PolyData) -> np.ndarray:
    """(n, 3) unit vertex normals of a surface, flipped if needed to point away from its centre.

    Used to lift arrows and lines off a surface towards the viewer of a face.
    """
    N = np.asarray(mesh.compute_normals(cell_normals=False, point_normals=True,
                                        split_vertices=False, auto_orient_normals=False,
                                        consistent_normals=False).point_data["Normals"])
    P = np.asarray(mesh.points)
    if float(np.einsum("ij,ij->", N, P - P.mean(axis=0))) < 0:
        N = -N
    return N
