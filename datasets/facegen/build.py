"""Assembling a generated head: skin mesh, accessories, feature points, colours.

:func:`make_model` is the entry point: variant name -> :class:`~workbench.model.FaceModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from facewb_datasets.facegen import accessories as acc
from facewb_datasets.facegen.colours import hairline_seam, skin_colours
from facewb_datasets.facegen.head import domain_to_direction, skin_points
from facewb_datasets.facegen.landmarks import place
from facewb_datasets.facegen.openings import Band, eye_bands, mouth_band, neck_loop
from facewb_datasets.facegen.triangulate import blue_samples, fill, rows_samples, spacing
from facewb_datasets.facegen.variants import VARIANTS, Variant
from scipy.spatial import cKDTree

from workbench.errors import ModelError
from workbench.model import FaceModel, FeaturePoint, Part, Provenance

#: Where the head's free feature point 7.1 (top of the spine, centre of head
#: rotation) is: the origin of the generated models' coordinates.
HEAD_CENTRE = (0.0, 0.0, 0.0)
#: Gap (mm) between the neutral tongue tip 6.1 and the back of the lower incisal edge: the
#: tip touches the teeth without the two meshes meeting.
TONGUE_CLEARANCE = 0.1


@dataclass
class Skin:
    """The triangulated skin with what the tests and the feature points need.

    Attributes
    ----------
    V, F
        Vertices (mm) and outward-facing triangles.
    W
        (n, 2) domain point of each vertex.
    labels
        Feature-point id -> vertex index.
    mouth, eye_l, eye_r
        Vertex indices of each opening's boundary loop, in loop order.
    lip_side
        Per vertex: +1 upper lip's inner contour, -1 lower lip's, 0 otherwise.
    neck
        Vertex indices of the neck cut, in loop order.
    lip_ring, lip_red_ring
        Per vertex: mouth-band ring index (-1 outside the band), and the ring
        of the outer lip contour; used for the colours.
    """

    V: np.ndarray
    F: np.ndarray
    W: np.ndarray
    labels: dict[str, int]
    mouth: np.ndarray
    eye_l: np.ndarray
    eye_r: np.ndarray
    lip_side: np.ndarray
    neck: np.ndarray
    lip_ring: np.ndarray
    lip_red_ring: int


def _band_ring_index(b: Band) -> np.ndarray:
    r = np.empty(len(b.w), dtype=np.int64)
    for k, ring in enumerate(b.rings):
        r[ring] = k
    return r


def make_skin(v: Variant) -> Skin:
    """Triangulate the skin of variant ``v`` (see :mod:`.triangulate`)."""
    shape, me = v.shape, v.meshing
    mouth = mouth_band(shape, v.mouth, me.mouth_per_lip, me.mouth_rings, z=100.0)
    zetas = np.asarray(me.eye_zetas)
    eyes = eye_bands(shape, shape.eye, me.eye_per_lid, zetas, crease=0.35)
    bands = [mouth, *eyes]
    band_pts = {}
    offset = 0
    band_labels = {}
    for b in bands:
        P = skin_points(shape, b.w)
        for fid, i in b.labels.items():
            band_pts[fid] = P[i]
            band_labels[fid] = offset + i
        offset += len(b.w)
    n_band = offset
    neck = neck_loop(shape, me.neck_points, *v.neck_cut)
    fp_w = place(v, band_pts)
    fp_ids = list(fp_w)
    FW = np.array([fp_w[i] for i in fp_ids])
    fp_pos = {**band_pts, **dict(zip(fp_ids, skin_points(shape, FW), strict=True))}
    seam = hairline_seam(shape, me.sampling, fp_pos, np.array(list(fp_pos.values())))
    # fixed points of the fill: the bands' outer rings, the neck cut, feature
    # points, the hairline seam
    outer = [b.w[b.rings[-1]] for b in bands]
    fixed = np.concatenate([*outer, neck, FW, seam])
    fp_first = sum(len(o) for o in outer) + len(neck)
    n_out = [len(o) for o in outer]
    # the polar angle of the lowest point of the neck cut bounds the sampling
    nd = np.linalg.norm(neck, axis=1)
    rho_max = float(2 * np.arctan(nd.max() / 2)) + 0.05
    d_fixed = domain_to_direction(fixed)
    h_fixed = spacing(me.sampling, d_fixed)
    if me.sampling.kind == "rows":
        S = rows_samples(shape, me.sampling, rho_max)
        # rows points too close to a fixed vertex would make slivers; none near
        # the hairline seam either, so that its colour edge runs along its edges
        Pf = skin_points(shape, fixed)
        Ps = skin_points(shape, S)
        dist, j = cKDTree(Pf).query(Ps)
        reach = np.where(j >= len(fixed) - len(seam), 0.8, 0.55)
        S = S[dist > reach * h_fixed[j]]
    elif me.sampling.kind == "blue":
        S = blue_samples(shape, me.sampling, fixed, h_fixed * 0.9, rho_max)
    else:
        raise ModelError(f"facegen: unknown sampling {me.sampling.kind!r}")
    Wf = np.concatenate([fixed, S])
    starts = np.cumsum([0, *n_out])
    loops = [np.arange(starts[k], starts[k + 1]) for k in range(len(outer))]
    neck_idx = np.arange(starts[-1], starts[-1] + len(neck))
    kept, Ff = fill([*loops, neck_idx], loops, neck_idx, Wf, n_fixed=len(fixed))
    # global numbering: band vertices, then the fill's own points
    glob = -np.ones(len(Wf), dtype=np.int64)
    band_off = np.cumsum([0] + [len(b.w) for b in bands])
    for k, b in enumerate(bands):
        glob[loops[k]] = band_off[k] + b.rings[-1]
    own = np.setdiff1d(kept, np.concatenate(loops))
    glob[own] = n_band + np.arange(len(own))
    W = np.concatenate([*(b.w for b in bands), Wf[own]])
    F = np.concatenate([*(band_off[k] + b.faces for k, b in enumerate(bands)), glob[Ff]])
    if (F < 0).any():
        raise ModelError("facegen: a triangle uses a dropped vertex")
    # consistent orientation: counter-clockwise in the domain ...
    a, b_, c_ = W[F[:, 0]], W[F[:, 1]], W[F[:, 2]]
    area = (b_[:, 0] - a[:, 0]) * (c_[:, 1] - a[:, 1]) - (b_[:, 1] - a[:, 1]) * (c_[:, 0] - a[:, 0])
    if (np.abs(area) < 1e-14).any():
        raise ModelError("facegen: degenerate triangle in the parameter domain")
    F = np.where((area > 0)[:, None], F, F[:, ::-1])
    # ... which is clockwise seen from outside (u is x, v is z, seen from above)
    F = F[:, ::-1].copy()
    V = skin_points(shape, W)
    labels = dict(band_labels)
    for k, fid in enumerate(fp_ids):
        labels[fid] = int(glob[fp_first + k])
    lip_side = np.zeros(len(W), dtype=np.int64)
    lip_side[mouth.rings[0]] = mouth.side[mouth.rings[0]]
    lip_ring = -np.ones(len(W), dtype=np.int64)
    lip_ring[: len(mouth.w)] = _band_ring_index(mouth)
    k_red = max(2, int(round(me.mouth_rings * 0.55)))
    neck_glob = glob[neck_idx]
    return Skin(V=V, F=F, W=W, labels=labels, mouth=mouth.rings[0],
                eye_l=band_off[1] + eyes[0].rings[0], eye_r=band_off[2] + eyes[1].rings[0],
                lip_side=lip_side, neck=neck_glob, lip_ring=lip_ring, lip_red_ring=k_red)


def make_model(name: str) -> FaceModel:
    """Generate the model ``name`` (``"generic-a"`` or ``"generic-b"``).

    Returns
    -------
    FaceModel
        See :func:`make_head`.

    Raises
    ------
    ModelError
        For an unknown name.
    """
    return make_head(name)[0]


def make_head(name: str) -> tuple[FaceModel, Skin]:
    """Generate the model ``name`` and keep the skin's construction data.

    Returns
    -------
    FaceModel
        Parts ``skin`` (role skin), ``eyeball_l``/``eyeball_r``,
        ``teeth_upper``/``teeth_lower``, ``tongue``; every MPEG-4 feature point
        of groups 2-11 that the head has (all but 11.5, the top of the hair,
        since the head has no hair volume) bound to vertices, 7.1 free at the
        origin. Millimetres.
    Skin
        The skin as built (:class:`Skin`: domain points, opening loops, which
        inner-lip vertex is on which lip), for the tests and the colours.

    Raises
    ------
    ModelError
        For an unknown name.
    """
    if name not in VARIANTS:
        raise ModelError(f"facegen: unknown model {name!r} (known: {', '.join(VARIANTS)})")
    v = VARIANTS[name]
    me = v.meshing
    skin = make_skin(v)
    fps = {fid: FeaturePoint(fid, "skin", i) for fid, i in skin.labels.items()}
    pos = {fid: skin.V[i] for fid, i in skin.labels.items()}
    rgb = skin_colours(v, skin.V, skin.W, skin.lip_ring, skin.lip_red_ring, pos)
    parts = [Part("skin", skin.V, skin.F, role="skin", vertex_colors=rgb)]
    eye = v.shape.eye
    pupil = 0.5 * (pos["3.1"][1] - pos["3.3"][1]) / 3.0
    for side, sx, fid in (("l", 1.0, "3.5"), ("r", -1.0, "3.6")):
        centre = np.array([sx * eye.centre[0], eye.centre[1], eye.centre[2]])
        V, F, rgb = acc.eyeball(centre, eye.radius, eye.iris_radius, pupil, v.colours.iris,
                                *me.eyeball)
        parts.append(Part(f"eyeball_{side}", V, F, role=f"eyeball_{side}", pivot=centre,
                          vertex_colors=rgb))
        fps[fid] = FeaturePoint(fid, f"eyeball_{side}", 0)
    # teeth: closed edge to edge just behind the lips, upper arch slightly in front
    y_edge, z_front = v.teeth
    upper_front = np.array([0.0, y_edge, z_front])
    Vu, Fu, mu = acc.teeth_arch(upper_front, 24.0 * v.proportions.width, 34.0, 9.5, 0.15,
                                6.5, 1.4, me.teeth_along)
    lower_front = np.array([0.0, y_edge, z_front - 1.8])
    Vl, Fl, ml = acc.teeth_arch(lower_front, 22.5 * v.proportions.width, 33.0, -0.15, -9.0,
                                1.3, 6.0, me.teeth_along)
    Fu, Fl = acc.oriented_outward(Vu, Fu), acc.oriented_outward(Vl, Fl)
    parts.append(Part("teeth_upper", Vu, Fu, role="teeth_upper", color=(0.96, 0.94, 0.86),
                      pivot=np.array([0.0, y_edge, z_front - 20.0])))
    parts.append(Part("teeth_lower", Vl, Fl, role="teeth_lower", color=(0.96, 0.94, 0.86),
                      pivot=np.array([0.0, y_edge - 25.0, z_front - 60.0])))
    fps["9.8"] = FeaturePoint("9.8", "teeth_upper", mu["top"])
    fps["9.10"] = FeaturePoint("9.10", "teeth_upper", mu["bottom"])
    fps["9.11"] = FeaturePoint("9.11", "teeth_lower", ml["top"])
    fps["9.9"] = FeaturePoint("9.9", "teeth_lower", ml["bottom"])
    # tongue: the neutral face's tip touches the boundary between the upper and lower teeth
    # (ISO/IEC 14496-2 C.1.1): on the midline at the height of the bite (midway between the
    # cutting edges, y_edge) and TONGUE_CLEARANCE behind the back of the lower incisal edge
    # (vertex 5 of the arch's section), which is as close to 9.11 as the tooth's thickness
    # lets it be; narrow enough to stay inside the arch
    tip = np.array([0.0, y_edge, Vl[ml["top"] + 5][2] - TONGUE_CLEARANCE])
    half_length = 30.0
    Vt, Ft, mt = acc.tongue(tip, 13.0 * v.proportions.width, 6.0, half_length, *me.tongue)
    parts.append(Part("tongue", Vt, acc.oriented_outward(Vt, Ft), role="tongue",
                      color=(0.78, 0.4, 0.42), pivot=tip - np.array([0.0, 0.0, half_length])))
    for fid, i in mt.items():
        fps[fid] = FeaturePoint(fid, "tongue", i)
    fps["7.1"] = FeaturePoint("7.1", position=np.array(HEAD_CENTRE))
    notes = (
        f"generated by facewb_datasets.facegen ({v.description})",
        "11.5 (top of the hair) is not defined: the head has no hair volume",
    )
    model = FaceModel(parts, list(fps.values()), name=name, units="mm",
                      provenance=Provenance(source=f"facewb_datasets.facegen:{name}",
                                            format="generated", notes=notes))
    return model, skin


__all__ = ["HEAD_CENTRE", "TONGUE_CLEARANCE", "Skin", "make_head", "make_model", "make_skin"]
