"""Target consistency (workbench.prepare.targets) against analytic cases.

Leave-one-out oracle: Sibson interpolation reproduces affine fields exactly
(linear precision), so under an affine map of the targets every point's
leave-one-out error is 0 (to 1e-9 of the spread); a point moved off the map by
``d`` has error ``|d|`` exactly, since the others still predict the map.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.geometry.cage import enclosing_cage
from workbench.prepare.targets import (
    coincident_targets,
    describe_inversion,
    leave_one_out_errors,
    order_inversions,
    repair_targets,
)


def _cloud(n=30, seed=0):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-50, 50, size=(n, 3))
    return P, enclosing_cage(P, margin=0.25)


def _affine(P):
    A = np.array([[1.1, 0.1, 0.0], [-0.05, 0.9, 0.2], [0.0, 0.1, 1.05]])
    return P @ A.T + [3.0, -2.0, 1.0]


def test_order_inversions_are_found():
    model = {"2.10": np.array([0.0, -40.0, 10.0]), "2.1": np.array([0.0, -45.0, 8.0]),
             "2.2": np.array([0.0, -10.0, 12.0])}
    good = {k: v * 1.1 for k, v in model.items()}
    bad = dict(good, **{"2.1": np.array([0.0, -40.0, 8.0]), "2.10": np.array([0.0, -43.0, 10.0])})
    assert order_inversions(model, good) == []
    assert order_inversions(model, bad) == [("2.10", "2.1")]
    assert describe_inversion(("2.10", "2.1")) == (
        "2.10 is above 2.1 on the model but below it in the targets")


def test_coincident_targets():
    P = np.array([[0.0, 0, 0], [1, 0, 0], [5, 5, 5], [5, 5, 5]])
    T = np.array([[2.0, 0, 0], [2, 0, 0], [7, 7, 7], [7, 7, 7]])
    # rows 2, 3 coincide on the model too: merged sites, not a target conflict
    assert coincident_targets(["a", "b", "c", "d"], P, T, 1e-9) == [(0, 1)]
    with pytest.raises(WorkbenchError, match="must both be"):
        coincident_targets(["a"], P, T, 1e-9)


def test_leave_one_out_is_zero_on_affine_targets_and_the_offset_on_an_outlier():
    P, cage = _cloud()
    # The cage rides along with the affine map (as sites, not fixed), so the
    # targets are one affine field; test interior points.
    sites = np.vstack([P, cage])
    targets = _affine(sites)
    which = list(np.argsort(np.linalg.norm(P, axis=1))[:5])
    errs = leave_one_out_errors(sites, targets, np.zeros((0, 3)), which)
    np.testing.assert_allclose(errs, 0.0, atol=1e-9 * 100)
    d = np.array([0.0, 4.0, -3.0])
    targets[which[0]] += d
    errs = leave_one_out_errors(sites, targets, np.zeros((0, 3)), which[:1])
    assert errs[0] == pytest.approx(np.linalg.norm(d), rel=1e-9)


def _midline(spacing=10.0):
    ids = ["8.1", "2.2", "2.3", "8.2", "2.10", "2.1", "4.1", "4.2", "3.5", "3.6"]
    P = np.array([[0, 0, 50], [0, -8, 48], [0, -9, 48], [0, -16, 46], [0, -30, 44],
                  [0, -40, 38], [20, 30, 45], [-20, 30, 45], [25, 20, 40], [-25, 20, 40.0]])
    return ids, P


def test_repair_drops_the_point_the_others_contradict():
    ids, P = _midline()
    T = P * 1.0
    T[ids.index("2.1")] = [0, -26, 44]  # 2.1 placed above the chin boss 2.10
    model = dict(zip(ids, P, strict=True))
    cage = enclosing_cage(np.vstack([P, T]), margin=0.25)
    kept, T2, rep = repair_targets(ids, P, T, model, cage, 1e-9)
    assert list(rep.dropped) == ["2.1"] and "2.10" in kept and "2.1" not in kept
    assert rep.leave_one_out["2.1"] > rep.leave_one_out["2.10"]
    np.testing.assert_array_equal(T2, np.delete(T, ids.index("2.1"), axis=0))
    assert rep.inversions == ("2.10 is above 2.1 on the model but below it in the targets",)
    # "keep" reports the same inversion and changes nothing.
    kept, T3, rep = repair_targets(ids, P, T, model, cage, 1e-9, policy="keep")
    assert kept == ids and rep.dropped == {} and len(rep.inversions) == 1
    np.testing.assert_array_equal(T3, T)


def test_repair_separates_coincident_targets_about_the_spot():
    ids, P = _midline()
    T = P * 1.0
    T[ids.index("2.3")] = T[ids.index("2.2")]
    model = dict(zip(ids, P, strict=True))
    cage = enclosing_cage(np.vstack([P, T]), margin=0.25)
    kept, T2, rep = repair_targets(ids, P, T, model, cage, 1e-9)
    a, b = ids.index("2.2"), ids.index("2.3")
    assert rep.separated == {"2.2+2.3": pytest.approx(1.0)}
    np.testing.assert_allclose(T2[b] - T2[a], P[b] - P[a])
    np.testing.assert_allclose((T2[a] + T2[b]) / 2, T[a])
    with pytest.raises(WorkbenchError, match="unknown target policy"):
        repair_targets(ids, P, T, model, cage, 1e-9, policy="nope")
