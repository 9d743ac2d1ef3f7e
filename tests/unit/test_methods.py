"""The method registry and every built-in method on a small synthetic face.

Oracles: the workbench method is today's rig itself; every method moves each skin feature
point by exactly its FAP (the rows of feature-point vertices); rigid parts move as today's rig
moves them; raised cosine and geodesic falloffs against their closed forms on a flat grid
(geodesic distance there is the Euclidean one).
"""

from __future__ import annotations

import numpy as np
import pytest
from grids import grid
from slit_face import slit_face

from workbench import methods
from workbench.animation.rig import build_rig
from workbench.errors import WorkbenchError
from workbench.methods.geodesic import SurfaceDistance, raised_cosine
from workbench.methods.raised_cosine import falloff

BUILT_IN = {"direct", "geodesic", "paper", "raised-cosine", "rbf", "workbench"}
RIGGED = ("paper", "raised-cosine", "rbf", "geodesic")
FAPS = (4, 5, 12, 19, 31, 53)
#: Parts every method leaves to today's rig (other parts may follow the skin).
RIGID = ("eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower", "tongue")


@pytest.fixture(scope="module")
def face():
    return slit_face(8.0, name="methods")


def test_registry_lists_the_built_in_methods_without_importing_them():
    assert BUILT_IN <= set(methods.discover())
    rows = {m["name"]: m for m in methods.describe()}
    assert all(rows[n]["error"] is None and rows[n]["description"] for n in BUILT_IN)
    assert [p["name"] for p in rows["paper"]["parameters"]] == ["depth"]


def test_unknown_method_and_bad_parameters_are_named(face):
    with pytest.raises(methods.MethodLoadError, match="no deformation method named 'nope'"):
        methods.build(face, "nope")
    with pytest.raises(WorkbenchError, match="unknown parameter 'radius'"):
        methods.build(face, "paper", radius=1)
    with pytest.raises(WorkbenchError, match="parameter depth"):
        methods.build(face, "paper", depth="deep")
    with pytest.raises(methods.MethodNotApplicable, match="no per-vertex FAP units"):
        methods.build(face, "direct")


def test_workbench_method_is_todays_rig(face):
    rig = methods.build(face, "workbench")
    ref = build_rig(face)
    assert (rig.W != ref.W).nnz == 0
    assert rig.kinematics.fp_ids == ref.kinematics.fp_ids


@pytest.mark.parametrize("name", RIGGED)
def test_each_method_moves_each_feature_point_by_exactly_its_fap(face, name):
    rig = methods.build(face, name)
    kin = rig.kinematics
    skin = face.skin
    for fap in FAPS:
        if fap not in kin.supported:
            continue
        m = rig.motion({fap: 300.0})
        posed = rig.pose(m, head=False)
        for k, fp in face.feature_points.items():
            if fp.bound and fp.part == skin.name:
                want = skin.vertices[fp.vertex] + m.displacement[kin.index(k)]
                err = np.linalg.norm(posed[skin.name][fp.vertex] - want) / kin.unit[fap]
                assert err <= 1e-9, (name, fap, k, err)


@pytest.mark.parametrize("name", RIGGED)
def test_rigid_parts_move_as_todays_rig_moves_them(face, name):
    rig, ref = methods.build(face, name), build_rig(face)
    values = {"open_jaw": 400.0, "yaw_l_eyeball": 20000.0}
    a, b = rig.pose(values), ref.pose(values)
    for part in face.parts.values():
        if part.role in RIGID:
            assert np.array_equal(a[part.name], b[part.name]), (name, part.name)


def test_raised_cosine_closed_form():
    d = np.array([0.0, 0.5, 1.0, 2.0, np.nan])
    assert raised_cosine(d, 2.0).tolist() == pytest.approx(
        [1.0, 0.5 * (1 + np.cos(np.pi / 4)), 0.5, 0.0, 0.0])
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0], [2, 0, 0]])
    region = np.array([0, 1, 2, 3])
    # Xface's spherical function: d_max = 2 (vertices 2 and 3 stay still)
    assert falloff(V, V[0], region, None) == pytest.approx([1.0, 0.5, 0.0, 0.0], abs=1e-9)
    # the wave-Y function measures along y only: vertices 1 and 3 are at 0
    assert falloff(V, V[0], region, 1) == pytest.approx([1.0, 1.0, 0.0, 1.0], abs=1e-9)


def test_heat_geodesic_distance_on_a_flat_grid_is_euclidean():
    V, F = grid(21, 21)
    V = np.vstack([V, [[50.0, 50.0, 0.0]]])  # an unused vertex must not break the solve
    sd = SurfaceDistance(V, F)
    assert sd.method == "heat"
    d = sd(220)  # the centre (10, 10)
    ref = np.linalg.norm(V[:-1] - V[220], axis=1)
    assert d[220] == pytest.approx(0.0, abs=1e-9)
    assert np.isinf(d[-1])
    far = ref > 3
    assert np.median(np.abs(d[:-1][far] - ref[far]) / ref[far]) < 0.03
