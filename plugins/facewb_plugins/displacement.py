"""Displacement field of one FAP value (or the session's frame) on the rigged face."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench import mpeg4
from workbench.animation.motion import Kinematics
from workbench.mpeg4 import Fap
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import Label, Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import (
    Session,
    accessory_meshes,
    fap_params,
    fap_request,
    outward_normals,
    unit_name,
)

#: Default arrow spacing as a fraction of the face size (bounding-box diagonal).
ARROW_SPACING = 0.035
#: Default length of the longest arrow as a fraction of the face size: true-length arrows
#: of a few millimetres would be dots on a whole head.
ARROW_LENGTH = 0.05
#: Arrows start this far (fraction of the face size) off the posed surface, along its
#: normal: an arrow along a surface that moves tangentially would be half buried in it.
ARROW_LIFT = 0.006
#: A vertex "moves" when it moves by more than this fraction of the face size.
MOVE_TOLERANCE = 1e-9


def thin_points(points: np.ndarray, values: np.ndarray, spacing: float) -> np.ndarray:
    """At most one point per cube of side ``spacing``: the one with the largest value.

    Parameters
    ----------
    points
        (n, 3) positions, model units.
    values
        (n,) priority of each point (ties: the lower index).
    spacing
        Cube side, model units (> 0).

    Returns
    -------
    numpy.ndarray
        Sorted indices of the kept points (deterministic).
    """
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(np.asarray(points) / spacing).astype(np.int64)
    order = np.lexsort((np.arange(len(points)), -np.asarray(values), keys[:, 2], keys[:, 1],
                        keys[:, 0]))
    k = keys[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = (k[1:] != k[:-1]).any(axis=1)
    return np.sort(order[first])


class FapDisplacement:
    """How far, and which way, every skin vertex moves for one FAP value.

    The picture is the posed face coloured by the length of each skin
    vertex's displacement (model units, colour bar), with arrows at the moved
    vertices along their displacement, lifted a little off the surface
    (``arrow_scale`` 1 is true length; by default they are lengthened so that
    the longest is 5% of the face size, as millimetre arrows on a whole head
    would be dots; one arrow per cube of side ``spacing``, the largest
    displacement in each). The feature point the FAP drives is marked (blue
    dot at its posed position) and labelled
    ``FAP 3 open_jaw = 512 FAPU -> 7.37 mm``.
    The table has a row per moved feature point: its displacement in model
    units and in FAPU.

    Why it matters: it shows the reach and fall-off of a FAP on this model —
    whether the chin moves as a whole for ``open_jaw``, whether an upper-lip
    FAP leaks into the lower lip, how large a value must be to be visible —
    and it checks the arithmetic: the driven point moves by exactly
    ``value x FAPU`` along the FAP's direction.

    With ``use_session_frame=true`` the session's current FAP frame is shown
    instead of ``fap = value`` (several FAPs, visemes and expressions).
    Displacements include the rigid parts (jaw, eyeballs, head rotation);
    the colour field is the skin's.
    """

    name = "fap-displacement"
    title = "FAP displacement"
    description = (
        "Displacement of the skin for one FAP value (or the session's frame): magnitude in "
        "model units, arrows at the moved vertices, the driven feature point labelled."
    )
    #: docs/make_gallery.py: open_jaw at 1 MNS0 (1024 FAPU), where the open mouth shows
    gallery = {"model": "generic-b", "params": {"value": 1024.0}, "view": "front"}
    parameters = (
        *fap_params(),
        Param("spacing", "float", None,
              f"arrow spacing, model units (default: {ARROW_SPACING:.1%} of the face size)",
              minimum=0.0),
        Param("arrow_scale", "float", None,
              "arrow length per unit of displacement (1: true length; default: the longest "
              f"arrow is {ARROW_LENGTH:.0%} of the face size, never shorter than true length)",
              minimum=0.0),
        Param("cmap", "cmap", "Reds", "colour map of the displacement magnitude"),
    )

    def compute(self, session: Session, fap: int | str = 3, value: float = 512.0,
                use_session_frame: bool = False, spacing: float | None = None,
                arrow_scale: float | None = None, cmap: str = "Reds") -> Layer:
        """The displacement layer (see the class docstring)."""
        model = session.model
        rig = session.rig()
        kin = rig.kinematics
        x, f, what = fap_request(session, fap, value, use_session_frame)
        motion = rig.motion(x)
        if spacing is None:
            spacing = ARROW_SPACING * model.size
        spacing = float(spacing)
        if not (np.isfinite(spacing) and spacing > 0):
            raise PluginParamError(f"parameter spacing: must be a positive distance, got {spacing}")

        posed_model = rig.deformed_model(motion)
        skin = model.skin
        V = skin.vertices
        P = posed_model.part(skin.name).vertices
        D = P - V
        mag = np.linalg.norm(D, axis=1)
        top = float(mag.max())
        units = unit_name(model)
        tol = MOVE_TOLERANCE * model.size
        if arrow_scale is None:
            arrow_scale = max(1.0, ARROW_LENGTH * model.size / top) if top > tol else 1.0
        arrow_scale = float(arrow_scale)
        if not (np.isfinite(arrow_scale) and arrow_scale > 0):
            raise PluginParamError(f"parameter arrow_scale: must be positive, got {arrow_scale}")

        mesh = part_to_polydata(skin, P)
        mesh.point_data["displacement"] = D
        mesh.point_data["magnitude"] = mag
        field = LayerMesh(mesh, scalars="magnitude", cmap=cmap,
                          clim=(0.0, top if top > tol else 1.0),
                          scalar_bar_title=f"displacement ({unit_name(model, short=True)})")
        others = accessory_meshes(model, {p.name: p.vertices for p in posed_model.parts.values()},
                                  textures=session.textures)

        moved = np.flatnonzero(mag > tol)
        keep = moved[thin_points(P[moved], mag[moved], spacing)]
        arrows = None
        if len(keep):
            normals = outward_normals(mesh)
            tails = pv.PolyData(P[keep] + ARROW_LIFT * model.size * normals[keep])
            tails.point_data["displacement"] = D[keep]
            tails.point_data["skin vertex"] = keep
            arrows = LayerMesh(tails, vectors="displacement", arrow_scale=arrow_scale,
                               style="points", point_size=2.0, color=(0.1, 0.1, 0.1),
                               show_scalar_bar=False)

        # Feature points: neutral and posed positions, a row for each that moves.
        ids = list(model.feature_points)
        before = np.array([model.position(i) for i in ids]).reshape(-1, 3)
        after = np.array([posed_model.position(i) for i in ids]).reshape(-1, 3)
        fp_d = after - before
        fp_mag = np.linalg.norm(fp_d, axis=1)
        table = []
        for r in np.flatnonzero(fp_mag > tol):
            fapu_name = self._fapu_of(kin, motion.values, ids[r], f)
            size = kin.fapu.unit(fapu_name) if fapu_name is not None else None
            table.append({
                "fp": ids[r],
                "dx": float(fp_d[r, 0]), "dy": float(fp_d[r, 1]), "dz": float(fp_d[r, 2]),
                f"displacement ({units})": float(fp_mag[r]),
                "FAPU": fapu_name or "-",
                "displacement (FAPU)": float(fp_mag[r] / size) if size else float("nan"),
            })

        meshes = [field, *([arrows] if arrows is not None else []), *others]
        labels = []
        scale_text = "true length" if arrow_scale == 1.0 else f"drawn x{arrow_scale:.3g}"
        notes = [f"{what}: {len(moved)} of {len(V)} skin vertices move, the largest by "
                 f"{top:.3g} {units}; {len(keep)} arrows (one per {spacing:.3g} {units} "
                 f"cube), {scale_text}"]
        if motion.ignored:
            notes.append("ignored (the model cannot show them): FAP "
                         + ", ".join(str(n) for n in motion.ignored))
        # The driven point: the FAP's own, else the point that moves most.
        if f is not None and f.fp in model.feature_points:
            driven: int | None = ids.index(f.fp)
        else:
            driven = int(np.argmax(fp_mag)) if len(ids) and fp_mag.max() > tol else None
        if driven is not None:
            mark = pv.PolyData(after[driven][None])
            meshes.insert(1, LayerMesh(mark, style="points", point_size=16.0,
                                       color=(0.1, 0.35, 0.9), show_scalar_bar=False))
            text = (f"{what} -> {fp_mag[driven]:.3g} {units}" if f is not None
                    else f"{what}: {ids[driven]} moves {fp_mag[driven]:.3g} {units}")
            # Beyond the arrow tip, so that the text box does not hide the marker.
            ahead = fp_d[driven] / fp_mag[driven] if fp_mag[driven] > tol else np.zeros(3)
            labels.append(Label((after[driven] + ARROW_LENGTH * model.size * ahead)[None],
                                [text]))
        return Layer(f"Displacement: {what}", meshes, labels, table=table, notes=notes)

    @staticmethod
    def _fapu_of(kin: Kinematics, values: np.ndarray, fp_id: str, f: Fap | None) -> str | None:
        """The distance FAPU a feature point's displacement is expressed in.

        One FAP: its unit when it is a distance unit. A frame: the unit of the
        translation FAP that moves the point the most. ``None`` when the point
        moves only by rotations (head, eyeballs) or rigidly with no distance FAP.
        """
        if f is not None:
            return None if f.is_rotation or f.units == "na" else f.units
        k = kin.index(fp_id)
        contribution = np.abs(values) * np.linalg.norm(kin.basis[:, k, :], axis=1)
        if not (contribution > 0).any():
            return None
        g = mpeg4.fap(int(np.argmax(contribution)))
        return None if g.is_rotation or g.units == "na" else g.units
