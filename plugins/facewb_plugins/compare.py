"""Two models side by side under the same FAPs: displacement fields and per-point metrics."""

from __future__ import annotations

import numpy as np

from workbench.animation.fap import FIRST_LOW_LEVEL, FapFrame
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry import topology
from workbench.model import FaceModel, fp_sort_key
from workbench.mpeg4 import FAPU_DIVISOR
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import Label, Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import Session, accessory_meshes, fap_params, fap_request

#: Colour of the parts other than the skin (eyes, teeth, tongue): neutral.
ACCESSORY_COLOR = (0.95, 0.95, 0.95)
#: A feature point "moves" when it moves by more than this fraction of its FAPU.
MOVE_TOLERANCE = 1e-9
#: Feature points labelled in the picture at most (those that move most).
MAX_LABELS = 4
#: Normalising FAPU for angle FAPs and frames when ``fapu="auto"``.
FALLBACK_FAPU = "ES"
DISTANCE_FAPUS = ("ES", "ENS", "MNS", "MW", "IRISD")


def region_area_fraction(vertices: np.ndarray, faces: np.ndarray, region: np.ndarray) -> float:
    """Area of a vertex region relative to the whole mesh.

    Parameters
    ----------
    vertices
        (n, 3) positions, model units.
    faces
        (m, 3) triangles.
    region
        (n,) bool: the vertices of the region.

    Returns
    -------
    float
        Sum of the areas of the faces whose three vertices are all in the
        region, divided by the total area of the mesh (dimensionless, 0..1).
    """
    areas = topology.face_areas(vertices, faces)
    inside = np.asarray(region, bool)[faces].all(axis=1)
    return float(areas[inside].sum() / areas.sum())


def align_to(model: FaceModel, reference: FaceModel) -> tuple[float, np.ndarray]:
    """Similarity that puts ``model`` in ``reference``'s frame for display.

    Returns ``(s, t)`` with ``x -> s * x + t`` mapping the centre of ``model``'s
    bounding box onto ``reference``'s and scaling its diagonal to
    ``reference``'s, so that one (linked) camera frames both.
    """
    (lo, hi), (rlo, rhi) = model.bounds, reference.bounds
    s = reference.size / model.size
    return s, 0.5 * (rlo + rhi) - s * 0.5 * (lo + hi)


def describe_frame(frame: FapFrame) -> str:
    """``"frame 12: viseme, 3 FAPs"``: what a frame sets, for titles."""
    n = int(np.count_nonzero(frame.mask[FIRST_LOW_LEVEL:]))
    parts = [k for k, v in (("viseme", frame.viseme), ("expression", frame.expression)) if v]
    if n or not parts:
        parts.append(f"{n} FAP{'s' if n != 1 else ''}")
    return f"frame {frame.number}: {', '.join(parts)}"


class CompareModels:
    """The same FAPs on two models, side by side, measured in each model's FAPU.

    The picture has two viewports with linked cameras: the first model on the
    left, the second on the right, each posed by its own rig with the same FAP
    value (or the session's frame) and coloured by how far each skin vertex
    moved — FAPU-normalised by default (the displacement divided by the
    model's base distance of the normalising FAPU, e.g. MNS0 = 1024 MNS units,
    which keeps the colour-bar numbers short), so that the colours compare
    faces of different size, or in model units. Both fields share one colour range (the bar on
    the right). The feature points that move most are labelled with their
    motion in FAPU. The second model is drawn moved and scaled so that its
    bounding box matches the first's (one camera frames both); every number
    is computed on each model in its own units.

    The table has a row per feature point that moves on either model: its
    motion in FAPU on each model (length of the displacement of its posed
    position), the length of the difference of the two normalised motion
    vectors, and the area of its influence region relative to the area of
    the skin on each model (faces with all three vertices in the region; the
    region is where the rig's weight is > 0; empty for points not on the skin).

    Why it matters: MPEG-4 FAPs are defined in FAPU so that one stream drives
    any face. A low-level FAP must move its feature point by the same number
    of FAPU on every model (difference 0), while the region it drags along
    depends on the mesh and the rig: the table shows whether two faces will
    look alike under the same stream, and where they will not.
    """

    name = "compare-models"
    title = "Compare two models"
    description = (
        "The same FAP (or the session's frame) on the session's first two models side by side: "
        "displacement in FAPU on both, and per feature point its FAPU motion on each model and "
        "influence-region area relative to the skin."
    )
    parameters = (
        *fap_params(),
        Param("units", "choice", "fapu",
              "displacement field in 'fapu' (base distances of the normalising FAPU: 1 = one "
              "MNS0 = 1024 MNS) or 'model' units", choices=("fapu", "model")),
        Param("fapu", "choice", "auto",
              "normalising FAPU; 'auto': the FAP's own distance unit (ES for angle FAPs and "
              "frames)", choices=("auto", *DISTANCE_FAPUS)),
        Param("cmap", "cmap", "Reds", "colour map of the displacement magnitude"),
    )
    #: docs/make_gallery.py: the gallery picture needs two models
    gallery = {"model": ("generic-a", "generic-b"), "params": {}, "view": "front"}

    def compute(self, session: Session, fap: int | str = 3, value: float = 512.0,
                use_session_frame: bool = False, units: str = "fapu", fapu: str = "auto",
                cmap: str = "Reds") -> Layer:
        """The comparison layer (see the class docstring)."""
        if len(session.models) < 2:
            raise WorkbenchError(
                f"compare-models needs a session with two models; it has one "
                f"({session.model.name!r}): load a second model to compare with, e.g. "
                f"Workbench('generic-a', 'generic-b')")
        models = session.models[:2]
        rigs = [session.rig(0), session.rig(1)]
        x, f, what = fap_request(session, fap, value, use_session_frame, models=(0, 1))
        if f is None:
            what = describe_frame(session.frame)
        else:
            what = f"{f.name} = {float(value):g} {'AU' if f.is_rotation else f.units}"
        if fapu == "auto":
            fapu = f.units if f is not None and f.units in DISTANCE_FAPUS else FALLBACK_FAPU
        unit = []
        for m, r in zip(models, rigs, strict=True):
            try:
                unit.append(r.kinematics.fapu.unit(fapu))
            except FeaturePointError as exc:
                raise PluginParamError(
                    f"parameter fapu: {fapu} is not measurable on model {m.name!r}: {exc}"
                ) from None

        motions = [r.motion(x) for r in rigs]
        posed = [r.deformed_model(mo) for r, mo in zip(rigs, motions, strict=True)]

        # per-vertex displacement of each skin: in base distances of the normalising
        # FAPU (1 = one MNS0 = 1024 MNS; short numbers for the colour bar) or model units
        fields = []
        for m, p, u in zip(models, posed, unit, strict=True):
            d = np.linalg.norm(p.skin.vertices - m.skin.vertices, axis=1)
            fields.append(d / (u * FAPU_DIVISOR) if units == "fapu" else d)
        top = max(float(fd.max()) for fd in fields)
        clim = (0.0, top if top > 0 else 1.0)
        if units == "fapu":
            bar = f"d / {fapu}0"
        else:
            bar = f"d ({models[0].units})" if models[0].units != "unknown" else "d"

        # per-feature-point motion in FAPU, and the region share of the skin
        rows = []
        ids = sorted(set(models[0].feature_points) | set(models[1].feature_points),
                     key=fp_sort_key)
        norm_motion: list[dict[str, np.ndarray]] = [{}, {}]
        for k, (m, p, u) in enumerate(zip(models, posed, unit, strict=True)):
            for i in m.feature_points:
                norm_motion[k][i] = (p.position(i) - m.position(i)) / u
        for i in ids:
            mv = [norm_motion[k].get(i) for k in (0, 1)]
            size = [None if v is None else float(np.linalg.norm(v)) for v in mv]
            if not any(s is not None and s > MOVE_TOLERANCE for s in size):
                continue
            share = []
            for m, r in zip(models, rigs, strict=True):
                fp = m.feature_points.get(i)
                if fp is None or fp.part != m.skin.name:
                    share.append(None)
                else:
                    share.append(region_area_fraction(m.skin.vertices, m.skin.faces,
                                                      r.region(i)))
            diff = None if None in size else float(np.linalg.norm(mv[0] - mv[1]))
            rows.append({
                "fp": i,
                f"motion A ({fapu})": size[0],
                f"motion B ({fapu})": size[1],
                f"difference ({fapu})": diff,
                "region A / skin": share[0],
                "region B / skin": share[1],
            })

        # the picture
        meshes: list[LayerMesh] = []
        labels: list[Label] = []
        # labels on the skin points only: the tongue and teeth are behind the lips
        on_skin = [r for r in rows if r["region A / skin"] is not None
                   or r["region B / skin"] is not None]
        shown = sorted(on_skin, key=lambda r: -max(r[f"motion A ({fapu})"] or 0.0,
                                                    r[f"motion B ({fapu})"] or 0.0))[:MAX_LABELS]
        for k, (m, p, fd) in enumerate(zip(models, posed, fields, strict=True)):
            s, t = (1.0, np.zeros(3)) if k == 0 else align_to(m, models[0])
            skin = part_to_polydata(m.skin, s * p.skin.vertices + t)
            skin.point_data["displacement"] = fd
            meshes.append(LayerMesh(skin, scalars="displacement", cmap=cmap, clim=clim,
                                    show_scalar_bar=k == 1, scalar_bar_title=bar, viewport=k))
            for lm in accessory_meshes(m, {q.name: s * q.vertices + t for q in p.parts.values()},
                                       color=ACCESSORY_COLOR, textures=session.textures):
                lm.viewport = k
                meshes.append(lm)
            col = f"motion {'AB'[k]} ({fapu})"
            here = [r for r in shown if r[col] is not None]
            if here:
                P = np.array([s * p.position(r["fp"]) + t for r in here])
                labels.append(Label(P, [f"{r['fp']}: {r[col]:.4g} {fapu}" for r in here],
                                    viewport=k))

        notes = [f"A = {models[0].name}, B = {models[1].name}; both posed with {what}",
                 f"normalising FAPU {fapu}: {unit[0]:.6g} ({models[0].name}), "
                 f"{unit[1]:.6g} ({models[1].name}) model units",
                 f"largest displacement {top:.4g} "
                 f"{fapu + '0' if units == 'fapu' else 'model units'} (shared colour range)"]
        if len(session.models) > 2:
            notes.append(f"the session has {len(session.models)} models; the first two are "
                         f"compared")
        for m, mo in zip(models, motions, strict=True):
            if mo.ignored:
                notes.append(f"{m.name}: FAPs {', '.join(map(str, mo.ignored))} ignored "
                             f"(the model cannot show them)")
        if f is not None and f.fp is not None:
            r = next((r for r in rows if r["fp"] == f.fp), None)
            if r is not None and r[f"difference ({fapu})"] is not None:
                notes.append(f"driven point {f.fp}: {r[f'motion A ({fapu})']:.6g} and "
                             f"{r[f'motion B ({fapu})']:.6g} {fapu}, difference "
                             f"{r[f'difference ({fapu})']:.3g}")
        titles = [f"{m.name}: {what}" for m in models]
        return Layer(f"{models[0].name} vs {models[1].name}: {what}", meshes, labels,
                     n_viewports=2, titles=titles, table=rows, notes=notes)
