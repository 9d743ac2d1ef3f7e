"""Calibration: deform a generic face so its feature points land on targets (DFFD).

This is the model adaptation of the paper, after Dirichlet free-form
deformation (Moccozet & Magnenat-Thalmann 1997): the displacements of the
feature points are interpolated to every skin vertex with 3D Sibson
(natural-neighbour) coordinates,

.. math:: x' = S(x) + \\sum_i \\lambda_i(S(x))\\,(t_i - S(p_i)),

where :math:`p_i` are the model's feature points, :math:`t_i` their targets
and :math:`S` a global similarity (the least-squares fit of the targets to the
feature points, Umeyama). The sites are the aligned feature points plus an
enclosing cage of control points (:mod:`workbench.geometry.cage`) that keep every
vertex inside the convex hull; the cage has zero displacement after the
similarity ("similarity" rule, default) or before it ("fixed" rule: no global
alignment, the cage stays where it is).

Because Sibson coordinates have the Lagrange property, a skin vertex that *is*
a feature point lands exactly on its target.

Rigid accessories are placed afterwards (:func:`place_accessories`): each
eyeball is scaled by the change of its eye opening and translated so that its
pupil lands on the target pupil; teeth and tongue follow the similarity that
best maps the mouth's feature points.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry.cage import Similarity, enclosing_cage, fit_similarity
from workbench.geometry.sibson import sibson_coordinates
from workbench.geometry.untangle import UntangleReport
from workbench.io.targets import targets_from_model as targets_from_model  # re-exported
from workbench.model import FaceModel, Part
from workbench.prepare.targets import TargetRepairs, repair_targets

METHODS = ("sibson", "rbf-thin-plate", "rbf-gaussian")
CAGE_RULES = ("similarity", "fixed")

#: Skin feature points that anchor each accessory role (besides the part's own points).
ACCESSORY_ANCHORS: dict[str, tuple[str, ...]] = {
    "eyeball_l": ("3.7", "3.11", "3.1", "3.3"),
    "eyeball_r": ("3.8", "3.12", "3.2", "3.4"),
    "teeth_upper": ("2.2", "2.4", "2.5", "8.1", "8.3", "8.4", "9.15"),
    "teeth_lower": ("2.3", "2.4", "2.5", "8.2", "8.3", "8.4", "2.1"),
    "tongue": ("2.2", "2.3", "2.4", "2.5", "8.3", "8.4"),
    "glasses": ("3.7", "3.8", "3.11", "3.12", "9.7", "9.6"),
}

#: Which pupil belongs to which eyeball role; the eye-opening width used for scaling.
_EYES = {"eyeball_l": ("3.5", "3.7", "3.11"), "eyeball_r": ("3.6", "3.8", "3.12")}


@dataclass(frozen=True)
class CalibrationReport:
    """What calibration did and how well: residuals per feature point, FAPU, validity.

    Attributes
    ----------
    method, cage_rule
        As given to :func:`calibrate`.
    n_sites, n_cage
        Delaunay sites from feature points (coincident points merged) and cage points.
    similarity
        The global similarity fitted first (identity for ``cage_rule="fixed"``).
    residuals, accessory_residuals
        Distance from each targeted feature point to its target, model units of
        the result: skin points, and points on the other parts.
    unused_targets, untargeted
        Target ids the model lacks; model points without a target.
    fapu_before, fapu_after
        The FAPU base distances (model units; ``None``: not measurable).
    flipped_faces, degenerate_faces
        Skin triangles turned over against the generic model, and made degenerate.
    face_size
        Bounding-box diagonal of the result, model units.
    target_repairs
        What the target policy changed (:class:`workbench.prepare.targets.TargetRepairs`).
    merged_sites
        ``{"2.4+8.3": spread}``: coincident points merged into one site, and how far
        apart their targets were (model units).
    flipped_near
        Skin feature point -> number of flipped triangles nearest to it.
    untangle
        What the untangling did, ``None`` when it was switched off.
    max_relative_residual_honoured
        Largest skin residual over the targets used as given, relative to the face size.
    self_intersections
        Skin triangles newly intersecting another (not counting the generic model's own).
    surface_distance, surface_distance_from_target
        Sampled one-sided Hausdorff distances (``max``, ``mean``, ``rms``..., model
        units) to and from the target's skin; ``None`` without a target surface.
    """

    method: str
    cage_rule: str
    n_sites: int
    n_cage: int
    similarity: Similarity
    residuals: Mapping[str, float]
    accessory_residuals: Mapping[str, float]
    unused_targets: tuple[str, ...]
    untargeted: tuple[str, ...]
    fapu_before: Mapping[str, float | None]
    fapu_after: Mapping[str, float | None]
    flipped_faces: int
    degenerate_faces: int
    face_size: float
    target_repairs: TargetRepairs
    merged_sites: Mapping[str, float]
    flipped_near: Mapping[str, int]
    untangle: UntangleReport | None
    max_relative_residual_honoured: float
    self_intersections: int
    surface_distance: Mapping[str, float] | None = None
    surface_distance_from_target: Mapping[str, float] | None = None

    @property
    def max_relative_residual(self) -> float:
        """Largest skin feature-point residual divided by the face size."""
        if not self.residuals:
            return 0.0
        return max(self.residuals.values()) / self.face_size

    @property
    def order_inversions(self) -> tuple[str, ...]:
        """The targets' order inversions found (repaired or not), as sentences."""
        return self.target_repairs.inversions

    def summary(self) -> str:
        """One line: how many points, the residual on the targets used as given, the folds."""
        return (f"{len(self.residuals)} skin points, max residual "
                f"{self.max_relative_residual_honoured:.2e} of the face size (on the targets "
                f"used as given), {self.flipped_faces} flipped, {self.degenerate_faces} new "
                f"degenerate and {self.self_intersections} newly self-intersecting triangles")

    def messages(self) -> list[tuple[str, bool]]:
        """What a user should read after :meth:`summary`, in order, as ``(text, warning)``:
        surface distances, merged points, repaired targets, order inversions, untangling,
        where it folds."""
        out: list[tuple[str, bool]] = []
        sd, back = self.surface_distance, self.surface_distance_from_target
        if sd is not None and back is not None:
            out.append((f"surface distance to the target skin: mean {sd['mean']:.4g}, "
                        f"max {sd['max']:.4g}; from it: mean {back['mean']:.4g}, "
                        f"max {back['max']:.4g} model units", False))
        for k, v in self.merged_sites.items():
            if v > 1e-9 * self.face_size:
                out.append((f"coincident points {k} merged; their targets differ by up to "
                            f"{v:.4g}", True))
        fixes = self.target_repairs
        for k, v in fixes.separated.items():
            out.append((f"targets of {k} coincide; moved apart by the model's offset {v:.4g}",
                        True))
        for k, why in fixes.dropped.items():
            out.append((f"target of {k} dropped: {why}", True))
        if not fixes.dropped:
            out += [(f"targets out of the standard's order: {inv}", True)
                    for inv in self.order_inversions]
        u = self.untangle
        if u is not None and u.moved:
            out.append((f"untangled {u.flipped_before} flipped triangles ({u.moved} vertices "
                        f"moved, at most {u.max_change:.3g}; {u.flipped_after} left)", False))
        if self.flipped_faces:
            near = ", ".join(f"{k} ({v})" for k, v in self.flipped_near.items())
            out.append((f"flipped triangles near: {near}; check the order of those targets",
                        True))
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "cage_rule": self.cage_rule,
            "n_sites": self.n_sites,
            "n_cage": self.n_cage,
            "similarity": {
                "scale": float(self.similarity.scale),
                "rotation": np.asarray(self.similarity.rotation).tolist(),
                "translation": np.asarray(self.similarity.translation).tolist(),
            },
            "residual": dict(self.residuals),
            "feature_points": [
                {"id": k, "residual": v, "relative": v / self.face_size}
                for k, v in self.residuals.items()
            ],
            "accessory_residual": dict(self.accessory_residuals),
            "max_relative_residual": self.max_relative_residual,
            "unused_targets": list(self.unused_targets),
            "untargeted": list(self.untargeted),
            "fapu_before": dict(self.fapu_before),
            "fapu_after": dict(self.fapu_after),
            "flipped_faces": self.flipped_faces,
            "degenerate_faces": self.degenerate_faces,
            "face_size": self.face_size,
            "merged_sites": dict(self.merged_sites),
            "flipped_near": dict(self.flipped_near),
            "target_repairs": self.target_repairs.as_dict(),
            "order_inversions": list(self.order_inversions),
            "untangle": None if self.untangle is None else self.untangle.as_dict(),
            "max_relative_residual_honoured": self.max_relative_residual_honoured,
            "self_intersections": self.self_intersections,
            **({} if self.surface_distance is None else {
                "surface_distance": dict(self.surface_distance),
                "surface_distance_from_target": dict(self.surface_distance_from_target or {}),
            }),
        }


def interpolate_displacements(
    sites: np.ndarray,
    displacements: np.ndarray,
    queries: np.ndarray,
    method: str = "sibson",
) -> np.ndarray:
    """Scattered-data interpolation of site displacements at query points.

    Parameters
    ----------
    sites
        (M, 3) model units; must enclose the queries for ``"sibson"``.
    displacements
        (M, 3) model units.
    queries
        (N, 3) model units.
    method
        ``"sibson"`` (natural-neighbour coordinates, exact, local),
        ``"rbf-thin-plate"`` or ``"rbf-gaussian"`` (global radial basis
        functions with a linear polynomial, as Noh et al. use; through
        :class:`scipy.interpolate.RBFInterpolator`).

    Returns
    -------
    (N, 3) displacements in model units.
    """
    if method == "sibson":
        return sibson_coordinates(sites, queries) @ displacements
    if method in ("rbf-thin-plate", "rbf-gaussian"):
        from scipy.interpolate import RBFInterpolator

        if method == "rbf-thin-plate":
            rbf = RBFInterpolator(sites, displacements, kernel="thin_plate_spline")
        else:
            # Gaussian width: the median nearest-neighbour spacing of the sites.
            from scipy.spatial import cKDTree

            d, _ = cKDTree(sites).query(sites, k=2)
            eps = 1.0 / max(float(np.median(d[:, 1])), 1e-12)
            rbf = RBFInterpolator(sites, displacements, kernel="gaussian", epsilon=eps)
        return rbf(queries)
    raise WorkbenchError(f"unknown interpolation method {method!r} (one of {', '.join(METHODS)})")


def _merge_coincident(
    ids: list[str], P: np.ndarray, T: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Merge feature points that sit on the same spot (real models put 2.4 and 8.3 on
    one vertex): one Delaunay site each, aimed at the mean of their targets.

    Returns the sites, their targets and, for every merged group, the spread of
    its targets (model units) keyed ``"2.4+8.3"``, so the report can say what
    could not be honoured.
    """
    groups: list[list[int]] = []
    for k in range(len(ids)):
        g = next((g for g in groups if np.linalg.norm(P[g[0]] - P[k]) <= tol), None)
        if g is None:
            groups.append([k])
        else:
            g.append(k)
    sites = np.array([P[g[0]] for g in groups])
    tgts = np.array([T[g].mean(axis=0) for g in groups])
    merged = {
        "+".join(ids[k] for k in g): float(np.linalg.norm(T[g] - T[g].mean(axis=0), axis=1).max())
        for g in groups
        if len(g) > 1
    }
    return sites, tgts, merged


def calibrate(
    model: FaceModel,
    targets: Mapping[str, np.ndarray],
    method: str = "sibson",
    cage_rule: str = "similarity",
    cage_margin: float = 0.25,
    target_surface: tuple[np.ndarray, np.ndarray] | None = None,
    target_policy: str = "repair",
    untangle: bool = True,
    name: str | None = None,
    units: str | None = None,
) -> tuple[FaceModel, CalibrationReport]:
    """Deform ``model`` so that its feature points move to ``targets``.

    Parameters
    ----------
    model
        The generic model.
    targets
        Target positions (model units of the target) by feature-point id.
        Targets for points the model lacks are ignored (listed in the report).
    method
        One of :data:`METHODS`.
    cage_rule
        ``"similarity"`` (default): fit a global similarity first, the cage
        rides along with it; ``"fixed"``: no global fit, cage fixed.
    cage_margin
        Cage distance outside the bounding box, relative to its diagonal.
    target_policy
        What to do with targets that no deformation reaches without a fold
        (:mod:`workbench.prepare.targets`): ``"repair"`` (default) moves coincident
        targets of distinct points apart by the model's own offset (half each
        way) and drops the worse point of each midline order inversion (the
        one farther from what the other targets predict); ``"keep"`` honours
        every target as given. The report lists what was changed
        (``target_repairs``); points not on their given targets show it in
        their residuals.
    untangle
        Replace the displacement around triangles that still turn over by a
        biharmonic patch that keeps the feature points
        (:func:`workbench.geometry.untangle.untangle`); the report says how many
        vertices moved (``untangle``).
    name
        Name of the result (default ``"<model>-calibrated"``).
    units
        Units of the result, i.e. of the targets (``"mm"``...). Default: the
        model's when the global similarity keeps the scale (within 0.1 %),
        else ``"unknown"`` — a result in another model's scale must not claim
        the generic model's millimetres.
    target_surface
        ``(V, F)`` of the target's skin, when there is one: the report then
        gives the surface distance from the calibrated skin to it and from it to
        the calibrated skin (``surface_distance``, ``surface_distance_from_target``:
        sampled one-sided Hausdorff, :func:`workbench.geometry.meshlab.hausdorff_distance`).

    Returns
    -------
    (calibrated model, report)
    """
    if method not in METHODS:
        raise WorkbenchError(f"unknown method {method!r} (one of {', '.join(METHODS)})")
    if cage_rule not in CAGE_RULES:
        raise WorkbenchError(f"unknown cage rule {cage_rule!r} (one of {', '.join(CAGE_RULES)})")
    ids = [i for i in model.feature_points if i in targets]
    if len(ids) < 4:
        raise FeaturePointError(
            f"calibration needs at least 4 feature points shared by model and targets, got "
            f"{len(ids)} ({', '.join(ids) or 'none'})"
        )
    T = np.array([np.asarray(targets[i], dtype=np.float64) for i in ids])
    bad = ~np.isfinite(T).all(axis=1)
    if bad.any():
        raise FeaturePointError(f"target for feature point {ids[int(np.flatnonzero(bad)[0])]} "
                                "is not finite")
    P0 = np.array([model.position(i) for i in ids])

    if cage_rule == "similarity":
        sim = fit_similarity(P0, T)
    else:
        sim = Similarity(1.0, np.eye(3), np.zeros(3))
    P = sim.apply(P0)
    skin = model.skin
    Vs = sim.apply(skin.vertices)

    # Free points (e.g. 7.1, inside the head) go to their target, or move with the field.
    free = [fp for fp in model.feature_points.values() if not fp.bound]
    Q = sim.apply(np.array([fp.position for fp in free])) if free else np.zeros((0, 3))
    everything = np.vstack([Vs, P, T, Q])
    cage = enclosing_cage(everything, margin=cage_margin)
    tol = 1e-9 * model.size
    used, T, repairs = repair_targets(ids, P, T, model.positions(), cage, tol, target_policy)
    P = P[[ids.index(i) for i in used]]
    sites, site_targets, merged = _merge_coincident(used, P, T, tol=tol)
    disp = site_targets - sites
    all_sites = np.vstack([sites, cage])
    all_disp = np.vstack([disp, np.zeros_like(cage)])
    Vnew = Vs + interpolate_displacements(all_sites, all_disp, Vs, method)
    untangled = None
    if untangle:
        from workbench.geometry.untangle import untangle as untangle_folds

        pinned = np.zeros(len(Vs), bool)
        # Only the points that have a target: a dropped or untargeted point may move.
        pinned[[model.feature_point(i).vertex for i in used
                if model.feature_point(i).part == skin.name]] = True
        Vnew, untangled = untangle_folds(Vs, Vnew, skin.faces, pinned,
                                         orientation=skin.vertices)

    new_parts = dict(model.parts)
    new_parts[skin.name] = skin.with_vertices(Vnew, pivot=sim.apply(skin.pivot[None])[0])
    fps = dict(model.feature_points)
    if free:
        moved = Q + interpolate_displacements(all_sites, all_disp, Q, method)
        for fp, q in zip(free, moved, strict=True):
            pos = np.asarray(targets[fp.id], dtype=np.float64) if fp.id in targets else q
            fps[fp.id] = dataclasses.replace(fp, position=pos)
    staged = model.replace(parts=new_parts, feature_points=fps)
    placed = place_accessories(model, staged, targets, sim)

    from workbench.geometry.topology import degenerate_faces, flipped_faces_against

    residuals = {}
    acc_res = {}
    for i in ids:
        fp = placed.feature_point(i)
        r = float(np.linalg.norm(placed.position(i) - np.asarray(targets[i], dtype=np.float64)))
        if fp.part is None or placed.part(fp.part).role == "skin":
            residuals[i] = r
        else:
            acc_res[i] = r
    flipped = _face_ids(flipped_faces_against(skin.vertices, Vnew, skin.faces))
    # Say where it folds: a flipped triangle usually means two targets are in another
    # order than the model's points (e.g. a chin point above the chin boss).
    flipped_near: dict[str, int] = {}
    if len(flipped):
        from scipy.spatial import cKDTree

        skin_ids = [i for i in ids if model.feature_point(i).part == skin.name]
        if skin_ids:
            tree = cKDTree(np.array([model.position(i) for i in skin_ids]))
            _, near = tree.query(skin.vertices[skin.faces[flipped]].mean(axis=1))
            for k in near:
                flipped_near[skin_ids[k]] = flipped_near.get(skin_ids[k], 0) + 1
    # Count only what calibration made degenerate, not what the model already had.
    degen = np.setdiff1d(
        _face_ids(degenerate_faces(Vnew, skin.faces)),
        _face_ids(degenerate_faces(skin.vertices, skin.faces)),
    )
    from workbench.geometry.meshlab import hausdorff_distance, self_intersecting_faces

    honoured = [r for i, r in residuals.items() if i not in repairs.changed]
    # Only what calibration made: intersections the generic model already had are not news.
    new_intersections = int(np.setdiff1d(
        self_intersecting_faces(Vnew, skin.faces),
        self_intersecting_faces(skin.vertices, skin.faces)).size)
    to_target = from_target = None
    if target_surface is not None:
        to_target = hausdorff_distance(Vnew, skin.faces, *target_surface)
        # The other way too: against a face-mask target the back of a whole generic head
        # dominates the first, while this one says how well the target is covered.
        from_target = hausdorff_distance(*target_surface, Vnew, skin.faces)
    report = CalibrationReport(
        method=method,
        cage_rule=cage_rule,
        n_sites=len(sites),
        n_cage=len(cage),
        similarity=sim,
        residuals=residuals,
        accessory_residuals=acc_res,
        unused_targets=tuple(sorted(set(targets) - set(model.feature_points))),
        untargeted=tuple(i for i in model.feature_points if i not in targets),
        fapu_before=model.fapu().base_distances(),
        fapu_after=placed.fapu().base_distances(),
        flipped_faces=len(flipped),
        degenerate_faces=len(degen),
        face_size=float(placed.size),
        target_repairs=repairs,
        merged_sites=merged,
        flipped_near=flipped_near,
        untangle=untangled,
        max_relative_residual_honoured=max(honoured, default=0.0) / float(placed.size),
        self_intersections=new_intersections,
        surface_distance=to_target,
        surface_distance_from_target=from_target,
    )
    note = f"calibrated ({method}, cage {cage_rule}) to {len(ids)} target feature points"
    if units is None:
        units = model.units if abs(float(sim.scale) - 1.0) <= 1e-3 else "unknown"
    return placed.replace(name=name or f"{model.name}-calibrated", units=units,
                          provenance=placed.provenance.with_note(note)), report


def _face_ids(sel: np.ndarray) -> np.ndarray:
    sel = np.asarray(sel)
    return np.flatnonzero(sel) if sel.dtype == bool else sel


def _apply_to_part(part: Part, f) -> Part:
    return part.with_vertices(f(part.vertices), pivot=f(part.pivot[None])[0])


def place_accessories(
    before: FaceModel,
    after: FaceModel,
    targets: Mapping[str, np.ndarray],
    sim: Similarity,
) -> FaceModel:
    """Move the rigid parts of ``after`` to fit its calibrated skin.

    Eyeballs: uniform scale about the eyeball centre by the ratio of the eye
    opening widths (outer to inner corner, after/before), then a translation
    that puts the pupil on its target (or, without a pupil target, moves the
    centre with the mean motion of the eye's corner and lid points).
    Other parts: the similarity that best maps their anchor feature points
    (:data:`ACCESSORY_ANCHORS` plus the part's own targeted points) from the
    globally aligned model to the calibrated one; the global similarity
    alone when fewer than three anchors exist.
    """
    parts = dict(after.parts)
    for name, part in before.parts.items():
        if part.role == "skin":
            continue
        aligned = _apply_to_part(part, sim.apply)
        if part.role in _EYES:
            pupil, outer, inner = _EYES[part.role]
            scale = 1.0
            if all(i in before.feature_points for i in (outer, inner)):
                w0 = np.linalg.norm(sim.apply(before.position(outer)[None])[0]
                                    - sim.apply(before.position(inner)[None])[0])
                w1 = np.linalg.norm(after.position(outer) - after.position(inner))
                scale = float(w1 / w0) if w0 > 0 else 1.0
            c = aligned.pivot
            scaled = aligned.with_vertices(c + scale * (aligned.vertices - c), pivot=c)
            fp = before.feature_points.get(pupil)
            if fp is not None and fp.part == name and pupil in targets:
                now = scaled.vertices[fp.vertex]
                shift = np.asarray(targets[pupil], dtype=np.float64) - now
            else:
                anchors = [i for i in ACCESSORY_ANCHORS[part.role] if i in before.feature_points]
                shift = (np.mean([after.position(i) for i in anchors], axis=0)
                         - np.mean([sim.apply(before.position(i)[None])[0] for i in anchors],
                                   axis=0)) if anchors else np.zeros(3)
            parts[name] = _apply_to_part(scaled, lambda X, d=shift: X + d)
            continue
        anchors = [i for i in ACCESSORY_ANCHORS.get(part.role, ()) if i in before.feature_points]
        own = [i for i, fp in before.feature_points.items() if fp.part == name and i in targets]
        src = [sim.apply(before.position(i)[None])[0] for i in anchors]
        dst = [after.position(i) for i in anchors]
        src += [aligned.vertices[before.feature_point(i).vertex] for i in own]
        dst += [np.asarray(targets[i], dtype=np.float64) for i in own]
        if len(src) >= 3:
            local = fit_similarity(np.array(src), np.array(dst))
            parts[name] = _apply_to_part(aligned, local.apply)
        else:
            parts[name] = aligned
    return after.replace(parts=parts)
