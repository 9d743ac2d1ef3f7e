"""Calibration (DFFD with Sibson coordinates) against analytic oracles.

Tolerances: feature points on target within 1e-9 of the face size (the
issue's requirement); analytic fields (similarity, affine) reproduced within
1e-9 of the face size (floating point through a Delaunay of ~60 sites).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic import blob_model

from workbench.errors import FeaturePointError, WorkbenchError
from workbench.geometry.cage import enclosing_cage
from workbench.model import FeaturePoint
from workbench.prepare.calibrate import calibrate, interpolate_displacements, targets_from_model

TOL = 1e-9


def test_identity_targets_change_nothing():
    m = blob_model()
    out, rep = calibrate(m, targets_from_model(m))
    for name, p in m.parts.items():
        np.testing.assert_allclose(out.part(name).vertices, p.vertices, atol=TOL * m.size)
    assert rep.max_relative_residual < TOL
    assert rep.flipped_faces == 0


def test_similarity_targets_move_every_part_by_that_similarity():
    m = blob_model(1)
    R = Rotation.from_euler("xyz", [10, -20, 5], degrees=True).as_matrix()
    s, t = 1.3, np.array([5.0, -7.0, 11.0])
    T = {k: s * R @ p + t for k, p in m.positions().items()}
    out, rep = calibrate(m, T)
    for name, p in m.parts.items():
        np.testing.assert_allclose(out.part(name).vertices, s * p.vertices @ R.T + t,
                                   atol=TOL * m.size * s)
    assert rep.similarity.scale == pytest.approx(s)


@pytest.mark.parametrize("method", ["sibson", "rbf-thin-plate"])
def test_interpolation_reproduces_affine_fields(method):
    """Linear precision: sites moved by an affine map move every query by it."""
    rng = np.random.default_rng(3)
    sites = rng.normal(size=(30, 3)) * 40
    cage = enclosing_cage(sites)
    allsites = np.vstack([sites, cage])
    A = np.eye(3) + rng.normal(scale=0.1, size=(3, 3))
    b = rng.normal(size=3)
    disp = allsites @ A.T + b - allsites
    Q = rng.normal(size=(200, 3)) * 30
    got = interpolate_displacements(allsites, disp, Q, method)
    np.testing.assert_allclose(got, Q @ A.T + b - Q, atol=1e-8 * 40)


def test_random_targets_land_exactly_and_keep_mesh_valid():
    m = blob_model(2)
    rng = np.random.default_rng(7)
    T = {k: p + rng.normal(scale=2.0, size=3) for k, p in m.positions().items()}
    out, rep = calibrate(m, T)
    for fp_id, r in rep.residuals.items():
        assert r <= TOL * m.size, fp_id
        np.testing.assert_allclose(out.position(fp_id), T[fp_id], atol=TOL * m.size)
    assert rep.flipped_faces == 0
    assert rep.degenerate_faces == 0
    assert rep.self_intersections == 0
    # the free point 7.1 goes to its target; the pupil (on a rigid eyeball) too
    np.testing.assert_allclose(out.position("7.1"), T["7.1"], atol=1e-12)
    np.testing.assert_allclose(out.position("3.5"), T["3.5"], atol=TOL * m.size)
    d = rep.as_dict()
    assert {e["id"] for e in d["feature_points"]} == set(rep.residuals)


def test_eyeball_stays_rigid():
    m = blob_model(4)
    rng = np.random.default_rng(1)
    T = {k: p + rng.normal(scale=2.0, size=3) for k, p in m.positions().items()}
    out, _ = calibrate(m, T)
    a, b = m.part("eye_l").vertices, out.part("eye_l").vertices
    da = np.linalg.norm(a[:, None] - a[None], axis=-1)
    db = np.linalg.norm(b[:, None] - b[None], axis=-1)
    ratio = db[da > 0] / da[da > 0]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)  # a similarity: uniform scale


def test_coincident_points_are_merged_and_reported():
    m = blob_model(5)
    ids = [i for i, fp in m.feature_points.items() if fp.part == "skin"][:2]
    fps = dict(m.feature_points)
    fps[ids[1]] = FeaturePoint(ids[1], "skin", m.feature_point(ids[0]).vertex)
    m2 = m.with_feature_points(fps)
    T = targets_from_model(m2)
    T[ids[1]] = T[ids[1]] + np.array([2.0, 0, 0])
    out, rep = calibrate(m2, T)
    key = "+".join(sorted(ids, key=lambda i: list(m2.feature_points).index(i)))
    assert rep.merged_sites[key] == pytest.approx(1.0)
    np.testing.assert_allclose(out.position(ids[0]), T[ids[0]] + [1.0, 0, 0], atol=1e-9)


def test_errors():
    m = blob_model()
    with pytest.raises(FeaturePointError, match="at least 4"):
        calibrate(m, {"2.1": np.zeros(3)})
    T = targets_from_model(m)
    T[next(iter(T))] = np.array([np.nan, 0, 0])
    with pytest.raises(FeaturePointError, match="not finite"):
        calibrate(m, T)
    with pytest.raises(WorkbenchError, match="unknown method"):
        calibrate(m, targets_from_model(m), method="magic")


def test_rbf_method_also_lands_on_targets():
    m = blob_model(6)
    rng = np.random.default_rng(2)
    T = {k: p + rng.normal(scale=1.0, size=3) for k, p in m.positions().items()}
    out, rep = calibrate(m, T, method="rbf-thin-plate")
    assert rep.max_relative_residual < 1e-6  # RBF interpolates through its sites
    assert rep.method == "rbf-thin-plate"


def test_surface_distance_to_the_target():
    """Calibrating to a similarity copy of itself: the skin lands on the copy's skin
    (distance ~0); to the original instead, the distance is the copy's offset."""
    m = blob_model(8)
    s, t = 1.2, np.array([3.0, 0.0, 0.0])
    T = {k: s * p + t for k, p in m.positions().items()}
    target = (s * m.skin.vertices + t, m.skin.faces)
    _, rep = calibrate(m, T, target_surface=target)
    assert rep.surface_distance["max"] < 1e-6 * m.size
    assert rep.surface_distance_from_target["max"] < 1e-6 * m.size
    # Against half of the copy (a "mask"), only the distance from the target stays ~0.
    V, F = target
    front = F[V[F].mean(axis=1)[:, 2] > 0]
    _, rep = calibrate(m, T, target_surface=(V, front))
    assert rep.surface_distance_from_target["max"] < 1e-6 * m.size
    assert rep.surface_distance["max"] > 0.1 * m.size
    _, rep = calibrate(m, targets_from_model(m), target_surface=target)
    assert rep.surface_distance["mean"] > 1.0


def test_coincident_targets_are_separated_by_the_model_offset():
    m = blob_model(9)
    ids = [i for i, fp in m.feature_points.items() if fp.part == "skin"][:2]
    T = targets_from_model(m)
    spot = T[ids[0]].copy()
    T[ids[1]] = spot  # two targets on one spot
    _, squashed = calibrate(m, T, target_policy="keep")
    assert squashed.residuals[ids[1]] < 1e-9 * m.size  # honoured when asked to keep
    out, rep = calibrate(m, T)
    key = f"{ids[0]}+{ids[1]}"
    sim = rep.similarity  # the offset is kept as the global similarity maps it
    offset = sim.scale * (m.position(ids[1]) - m.position(ids[0])) @ np.asarray(sim.rotation).T
    assert rep.target_repairs.separated[key] == pytest.approx(np.linalg.norm(offset))
    np.testing.assert_allclose(out.position(ids[1]) - out.position(ids[0]), offset,
                               atol=1e-9 * m.size)
    # Half each way about the given spot: the pair's midpoint is the spot.
    np.testing.assert_allclose((out.position(ids[0]) + out.position(ids[1])) / 2, spot,
                               atol=1e-9 * m.size)
    assert rep.max_relative_residual_honoured < 1e-9


def test_unknown_target_policy():
    m = blob_model()
    with pytest.raises(WorkbenchError, match="unknown target policy"):
        calibrate(m, targets_from_model(m), target_policy="guess")


@pytest.fixture(scope="module")
def generic_a():
    from workbench.datasets import resolve_model

    return resolve_model("generic-a")


def test_generic_a_to_generic_b(generic_a):
    """The issue's case: every point on target, no fold, nothing repaired."""
    from workbench.datasets import resolve_model
    from workbench.io.targets import targets_of_model

    source = targets_of_model(resolve_model("generic-b"))
    out, rep = calibrate(generic_a, source.points, target_surface=source.surface)
    assert rep.max_relative_residual < 1e-9
    assert rep.flipped_faces == 0 and rep.self_intersections == 0
    fixes = rep.target_repairs
    assert fixes.separated == {} and fixes.dropped == {}
    assert rep.untangle.flipped_before == 0
    assert rep.surface_distance["mean"] < 0.01 * rep.face_size


def test_generic_a_to_song(generic_a, third_party):
    """song.fdp is inconsistent (two lip-corner pairs on one vertex each, 2.1 above 2.10):
    the repair policy separates the pairs, drops 2.1 (the point the other targets
    contradict most) and untangles what folds remain; every other point is on target."""
    from workbench.io.targets import read_targets

    source = read_targets(third_party("crystal_ttvs", "song.fdp"))
    T = source.points
    assert source.model is not None and source.description.endswith("on song.WRL")
    out, rep = calibrate(generic_a, T)
    fixes = rep.target_repairs
    assert set(fixes.separated) == {"2.4+8.3", "2.5+8.4"}
    assert list(fixes.dropped) == ["2.1"]
    assert fixes.leave_one_out["2.1"] > 2 * fixes.leave_one_out["2.10"]
    assert rep.flipped_faces == 0
    assert rep.max_relative_residual_honoured < 1e-9
    for a, b in (("2.4", "8.3"), ("2.5", "8.4")):  # the pair straddles the given spot
        np.testing.assert_allclose((out.position(a) + out.position(b)) / 2, T[a], atol=1e-9)
    # Honouring the targets as given folds the lips and the chin, as the report says.
    _, kept = calibrate(generic_a, T, target_policy="keep", untangle=False)
    assert kept.flipped_faces > 10
    assert kept.order_inversions == (
        "2.10 is above 2.1 on the model but below it in the targets",)
    # the JSON report keeps its keys (outside tools read them)
    d = kept.as_dict()
    assert d["order_inversions"] == list(kept.order_inversions)
    assert d["target_repairs"]["policy"] == "keep" and "surface_distance" not in d
    assert d["untangle"] is None and d["self_intersections"] == kept.self_intersections


def test_result_name_and_units():
    """A result in the targets' scale must not claim the generic model's units."""
    m = blob_model(3).replace(units="mm")
    same = targets_from_model(m)
    out, _ = calibrate(m, same)
    assert (out.name, out.units) == ("blob-calibrated", "mm")
    half = {k: 0.5 * p for k, p in same.items()}
    out, _ = calibrate(m, half, name="person")
    assert (out.name, out.units) == ("person", "unknown")
    out, _ = calibrate(m, half, units="cm")
    assert out.units == "cm"
