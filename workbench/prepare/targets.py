"""Target consistency: find calibration targets that would fold the face, and repair them.

A set of target feature points can be impossible to reach without folding the
skin, whatever the interpolant: two points the model keeps apart aimed at one
spot (song.fdp puts the inner and the outer lip corner, 2.4 and 8.3, on one
vertex while a generic face has a lip between them), or two midline points in
the reverse of the standard's vertical order (song.fdp's 2.1, "bottom of the
chin", lies above its 2.10, the chin boss). This module finds both and, under
the ``"repair"`` policy, changes the fewest targets that remove them:

- **coincident targets** are moved apart by the model's own offset between the
  two points (after the global similarity), each by half of it, about the
  given spot; each misses its given target by half the offset;
- **order inversions**: of the two points, the one whose target disagrees more
  with the others is dropped (left to the interpolant). "Disagrees" is the
  leave-one-out error: the distance between its given target and what Sibson
  interpolation of the other targets' displacements predicts for it.

Everything here works on arrays of aligned positions (model units of the
targets); :func:`workbench.prepare.calibrate.calibrate` calls it and reports what it
did (``target_repairs``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from workbench.errors import WorkbenchError
from workbench.geometry.sibson import sibson_coordinates

POLICIES = ("repair", "keep")

#: Midline feature points from top to bottom, as the standard defines them: targets that
#: reverse this order fold the skin between the two points.
VERTICAL_ORDER = ("11.1", "9.3", "9.15", "8.1", "2.2", "2.3", "8.2", "2.10", "2.1")


def order_inversions(model_points: Mapping[str, np.ndarray],
                     targets: Mapping[str, np.ndarray]) -> list[tuple[str, str]]:
    """Consecutive midline points whose targets reverse the model's vertical order.

    Parameters
    ----------
    model_points, targets
        Positions by feature-point id (y is up; any units, compared within each).

    Returns
    -------
    ``(upper, lower)`` pairs of :data:`VERTICAL_ORDER` (consecutive among the
    points present in both) where ``upper`` is above ``lower`` on the model
    but below it in the targets.
    """
    chain = [i for i in VERTICAL_ORDER if i in model_points and i in targets]
    return [
        (a, b) for a, b in zip(chain, chain[1:], strict=False)
        if model_points[a][1] > model_points[b][1] and targets[a][1] < targets[b][1]
    ]


def describe_inversion(pair: tuple[str, str]) -> str:
    """``"2.10 is above 2.1 on the model but below it in the targets"``."""
    return f"{pair[0]} is above {pair[1]} on the model but below it in the targets"


def coincident_targets(ids: Sequence[str], points: np.ndarray, targets: np.ndarray,
                       tol: float) -> list[tuple[int, int]]:
    """Index pairs ``(a, b)``, ``a < b``, whose targets coincide while the points do not.

    Parameters
    ----------
    ids
        Feature-point ids of the rows.
    points, targets
        (n, 3) aligned model positions and their targets, same units.
    tol
        Distance at or below which two positions count as one (same units).
    """
    P = np.asarray(points, np.float64)
    T = np.asarray(targets, np.float64)
    if P.shape != T.shape or P.shape != (len(ids), 3):
        raise WorkbenchError(f"points {P.shape} and targets {T.shape} must both be "
                             f"({len(ids)}, 3)")
    dT = np.linalg.norm(T[:, None] - T[None], axis=2)
    dP = np.linalg.norm(P[:, None] - P[None], axis=2)
    a, b = np.nonzero(np.triu((dT <= tol) & (dP > tol), k=1))
    return list(zip(a.tolist(), b.tolist(), strict=True))


def leave_one_out_errors(points: np.ndarray, targets: np.ndarray, fixed: np.ndarray,
                         which: Sequence[int]) -> np.ndarray:
    """How far each chosen target lies from what the *other* targets predict for it.

    Parameters
    ----------
    points, targets
        (n, 3) aligned model positions and targets (model units).
    fixed
        (c, 3) control points with zero displacement that enclose everything
        (the calibration cage).
    which
        Rows to test.

    Returns
    -------
    (len(which),) distances, model units: ``|p_k + Σ_j λ_j(p_k) d_j - t_k|``
    with the Sibson coordinates ``λ`` of ``p_k`` among all sites but ``k``.
    """
    P = np.asarray(points, np.float64)
    D = np.asarray(targets, np.float64) - P
    C = np.asarray(fixed, np.float64)
    out = np.empty(len(which))
    for n, k in enumerate(which):
        keep = np.arange(len(P)) != k
        # Sites on the tested point's spot (a merged partner) would answer for it.
        keep &= np.linalg.norm(P - P[k], axis=1) > 1e-12 * max(1.0, float(np.ptp(P)))
        sites = np.vstack([P[keep], C])
        lam = sibson_coordinates(sites, P[k][None])
        pred = P[k] + lam @ np.vstack([D[keep], np.zeros_like(C)])
        out[n] = float(np.linalg.norm(pred[0] - P[k] - D[k]))
    return out


@dataclass(frozen=True)
class TargetRepairs:
    """What :func:`repair_targets` found and changed.

    Attributes
    ----------
    separated
        ``{"2.4+8.3": offset}``: coincident targets moved apart by the model's
        offset (model units of the targets).
    dropped
        ``{"2.1": reason}``: targets left out (the point is interpolated).
    inversions
        The order inversions found (:func:`describe_inversion` texts), repaired or not.
    leave_one_out
        ``{"2.1": error}`` for the points of each inversion (model units).
    pairs_moved
        Ids of the points whose coincident targets were moved apart.
    """

    policy: str
    separated: Mapping[str, float] = field(default_factory=dict)
    dropped: Mapping[str, str] = field(default_factory=dict)
    inversions: tuple[str, ...] = ()
    leave_one_out: Mapping[str, float] = field(default_factory=dict)
    pairs_moved: tuple[str, ...] = ()

    @property
    def changed(self) -> frozenset[str]:
        """Ids whose targets were not used as given (dropped, or moved apart)."""
        return frozenset(self.dropped) | frozenset(self.pairs_moved)

    def as_dict(self) -> dict:
        return {"policy": self.policy, "separated": dict(self.separated),
                "dropped": dict(self.dropped), "inversions": list(self.inversions),
                "leave_one_out": dict(self.leave_one_out)}


def repair_targets(
    ids: Sequence[str],
    points: np.ndarray,
    targets: np.ndarray,
    model_points: Mapping[str, np.ndarray],
    fixed: np.ndarray,
    tol: float,
    policy: str = "repair",
) -> tuple[list[str], np.ndarray, TargetRepairs]:
    """Make targets reachable without a fold (policy ``"repair"``) or only check them.

    Parameters
    ----------
    ids
        Feature-point ids of the rows of ``points`` / ``targets``.
    points, targets
        (n, 3) aligned model positions and targets, model units of the targets.
    model_points
        The model's own positions by id (for the vertical order; y up).
    fixed
        (c, 3) zero-displacement control points enclosing everything (the cage).
    tol
        Distance at or below which two positions coincide.
    policy
        ``"repair"``: separate coincident targets, drop the worse point of each
        order inversion; ``"keep"``: change nothing, only report.

    Returns
    -------
    (ids kept, their targets, :class:`TargetRepairs`)
    """
    if policy not in POLICIES:
        raise WorkbenchError(f"unknown target policy {policy!r} (one of {', '.join(POLICIES)})")
    ids = list(ids)
    P = np.asarray(points, np.float64)
    T = np.array(targets, np.float64)
    by_id = dict(zip(ids, T, strict=True))
    pairs = order_inversions(model_points, by_id)
    loo: dict[str, float] = {}
    if pairs:
        tested = sorted({ids.index(i) for pair in pairs for i in pair})
        errs = leave_one_out_errors(P, T, fixed, tested)
        loo = {ids[k]: float(e) for k, e in zip(tested, errs, strict=True)}
    texts = tuple(describe_inversion(p) for p in pairs)
    if policy == "keep":
        return ids, T, TargetRepairs(policy, inversions=texts, leave_one_out=loo)

    separated: dict[str, float] = {}
    moved: list[str] = []
    for a, b in coincident_targets(ids, P, T, tol):
        # About the given spot, half each way: neither point is favoured.
        off = P[b] - P[a]
        T[a] = T[a] - off / 2
        T[b] = T[b] + off / 2
        separated[f"{ids[a]}+{ids[b]}"] = float(np.linalg.norm(off))
        moved += [ids[a], ids[b]]
    dropped: dict[str, str] = {}
    for upper, lower in pairs:
        if upper in dropped or lower in dropped:
            continue
        worse, other = (upper, lower) if loo[upper] >= loo[lower] else (lower, upper)
        dropped[worse] = (
            f"out of the standard's vertical order with {other}; its target is "
            f"{loo[worse]:.3g} from what the other targets predict ({other}: {loo[other]:.3g})"
        )
    keep = [k for k, i in enumerate(ids) if i not in dropped]
    reps = TargetRepairs(policy, separated, dropped, texts, loo, tuple(moved))
    return [ids[k] for k in keep], T[keep], reps
