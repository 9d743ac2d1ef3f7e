"""The study's metrics on hand-built meshes whose answers are worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from grids import grid

from workbench.study import metrics

# Two triangles hinged on the edge (0, 1), flat in the xy-plane.
HINGE_V = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0]])
HINGE_F = np.array([[0, 1, 2], [1, 0, 3]])


def test_hinge_geometry_areas_and_interior_edge():
    g = metrics.SkinGeometry.of(HINGE_V, HINGE_F)
    assert g.area == pytest.approx(1.0)
    assert g.vertex_area.sum() == pytest.approx(1.0)
    assert g.hinges.tolist() == [[0, 1]]
    assert len(g.edges) == 5


def test_folding_the_hinge_changes_the_dihedral_angle_by_the_fold():
    g = metrics.SkinGeometry.of(HINGE_V, HINGE_F)
    theta = 0.3
    P = HINGE_V.copy()
    P[2] = [0.5, math.cos(theta), math.sin(theta)]  # tip 2 lifted by theta about the x axis
    s = metrics.smoothness(g, HINGE_V, P)
    assert s["max_dihedral_change"] == pytest.approx(theta, abs=1e-12)
    assert s["flipped_triangles"] == 0
    assert s["max_edge_strain"] == pytest.approx(0.0, abs=1e-12)  # a rigid fold


def test_flip_and_strain():
    g = metrics.SkinGeometry.of(HINGE_V, HINGE_F)
    P = HINGE_V.copy()
    P[2] = [0.5, -0.5, 0]  # through the hinge: triangle 0 turns over
    s = metrics.smoothness(g, HINGE_V, P)
    assert s["flipped_triangles"] == 1
    # edge (0, 2) from sqrt(1.25) to sqrt(0.5)
    assert s["max_edge_strain"] == pytest.approx(1 - math.sqrt(0.5 / 1.25), abs=1e-12)
    assert s["max_dihedral_change"] == pytest.approx(math.pi, abs=1e-9)


def test_region_fraction_of_a_grid_corner():
    V, F = grid(3, 3)  # 2 x 2 unit quads, 8 triangles of area 1/2
    g = metrics.SkinGeometry.of(V, F)
    field = np.zeros_like(V)
    field[4] = [0, 0, 1.0]  # the centre vertex: six triangles meet there, a third each
    moving = metrics.moved(field, 1.0)
    assert moving.sum() == 1
    assert metrics.region_fraction(g, moving) == pytest.approx(6 * 0.5 / 3 / 4.0)


def test_fap_motion_and_feature_point_error():
    assert metrics.fap_motion((0, -1, 0), 200.0) == 200.0
    assert metrics.fap_motion((0.6, 0.8, 0), -50.0) == pytest.approx(50.0)


def test_dependence_of_equal_and_shifted_fields():
    n = 10
    a = np.zeros((n, 3))
    a[:4, 1] = 1.0
    same = metrics.dependence({"x": a, "y": a.copy()}, 1.0)
    assert same == {"x": 0.0, "y": 0.0}
    b = a.copy()
    b[:4, 1] = 0.5  # half the motion on the same 4 vertices
    d = metrics.dependence({"x": a, "y": b}, 1.0)
    assert d["x"] == pytest.approx(0.5) and d["y"] == pytest.approx(0.5)
    # three fields: each against the mean of the other two; uncovered vertices (NaN) skipped
    c = a.copy()
    c[:4, 1] = 0.0
    c[0] = np.nan
    d3 = metrics.dependence({"x": a, "y": b, "z": c}, 2.0)
    # x vs mean(b, c): vertex 0 mean is b's 0.5, vertices 1-3 mean 0.25 -> diffs 0.5, .75 x3
    assert d3["x"] == pytest.approx(math.sqrt((0.25 + 3 * 0.5625) / 4) / 2)
    assert math.isnan(metrics.dependence({"x": a}, 1.0)["x"])
    # a fixed domain: vertices 0-7, the four that differ by 0.5 and four still ones
    dom = np.arange(n) < 8
    d = metrics.dependence({"x": a, "y": b}, 1.0, dom)
    assert d["x"] == pytest.approx(math.sqrt(4 * 0.25 / 8))
    ref = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    assert metrics.comparison_domain(ref, ref[0], 1.0).tolist() == [True, True, False]


def test_carried_field_rotates_and_masks():
    ref = np.array([[0.0, 0, 0], [10, 0, 0]])
    cal = np.array([[0.0, 0, 0.01], [3, 0, 0]])
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # 90 degrees about z
    c = metrics.carry_over(cal, ref, R, reference_es0=1.0)
    assert c.covered.tolist() == [True, False]
    f = metrics.carried_field(np.array([[2.0, 0, 0], [1, 1, 1]]), 2.0, c)
    assert f[0].tolist() == pytest.approx([0.0, 1.0, 0.0])
    assert np.isnan(f[1]).all()
