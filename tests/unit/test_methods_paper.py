"""The ``paper`` method against the rule worked out by brute force on a small synthetic face.

Oracles, independent of the method's code path: hop counts from a plain breadth-first walk
over the triangle edges (no scipy graph), natural-neighbour membership and raw Sibson
coordinates from the explicit Voronoi-cell volumes of
:func:`workbench.geometry.sibson.sibson_coordinates_bruteforce` (the reference of
``tests/unit/test_sibson_oracle.py``; no Delaunay tetrahedralisation).
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import bfs_hops
from slit_face import slit_face

from workbench import methods
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates_bruteforce
from workbench.methods.base import feature_sites
from workbench.methods.paper import CAGE_MARGIN

DEPTH = 2
POINTS = ("2.2", "5.1")  # upper lip middle (beside the slit), a cheek point


@pytest.fixture(scope="module")
def face():
    return slit_face(8.0, name="paper-oracle")



def test_paper_is_hop_region_cap_natural_neighbours_with_raw_sibson_weights(face):
    rig = methods.build(face, "paper", depth=DEPTH)
    face = rig.model  # the rig's model (it may derive feature points)
    V, F = face.skin.vertices, face.skin.faces
    kin = rig.kinematics
    sites, owners = feature_sites(face, kin.fp_ids)
    all_sites = np.vstack([sites, enclosing_cage(np.vstack([V, sites]), margin=CAGE_MARGIN)])
    cut = {}
    for fp_id in POINTS:
        j = kin.index(fp_id)
        s = next(i for i, o in enumerate(owners) if j in o)
        assert owners[s] == [j]
        v_j = face.feature_point(fp_id).vertex
        hops = bfs_hops(F, len(V), v_j)
        near = np.flatnonzero(hops <= DEPTH)
        assert 5 < len(near) < 40  # a real region, small enough to brute-force
        want = np.zeros(len(V))
        for v in near:
            want[v] = sibson_coordinates_bruteforce(all_sites, V[v])[s]
        # Feature-point rows are unit rows (the Lagrange property of the raw coordinates):
        # another feature point's own vertex inside the region keeps only its own weight.
        for v in near:
            if v != v_j and any(fp.bound and fp.part == face.skin.name and fp.vertex == v
                                for fp in face.feature_points.values()):
                assert want[v] < 1e-9
                want[v] = 0.0
        got = rig.weights(fp_id)
        cut[fp_id] = int((want[near] == 0).sum())
        assert np.abs(got - want).max() <= 1e-9
        assert not got[hops > DEPTH].any()
        assert got[v_j] == 1.0
    # The intersection matters: beside the slit, half of the hop region of 2.2 lies outside
    # its natural-neighbour region.
    assert cut["2.2"] >= 3


def test_paper_depth_zero_moves_only_the_feature_point_vertices(face):
    rig = methods.build(face, "paper", depth=0)
    moving = np.flatnonzero(np.abs(rig.W).sum(axis=1).A.ravel() > 0)
    fp_vertices = {fp.vertex for fp in face.feature_points.values()
                   if fp.bound and fp.part == face.skin.name}
    assert set(moving.tolist()) <= fp_vertices
