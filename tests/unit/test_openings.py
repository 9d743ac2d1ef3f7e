"""Eye corners derived from the eye openings (issue 14.3)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.datasets import resolve_model
from workbench.prepare.openings import EYES, eye_openings, with_eye_corners

CORNERS = ("3.7", "3.8", "3.11", "3.12")


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_removed_corners_come_back_where_the_model_had_them(name):
    """Oracle: our generic faces place the corners at the ends of the eye holes."""
    m = resolve_model(name)
    bare = m.with_feature_points({k: v for k, v in m.feature_points.items()
                                  if k not in CORNERS})
    back = with_eye_corners(bare)
    for k in CORNERS:
        fp = back.feature_points[k]
        assert (fp.part, fp.vertex) == (m.feature_points[k].part, m.feature_points[k].vertex), k
        assert "derived" in fp.flags
    assert "eye corners" in back.provenance.notes[-1]
    assert with_eye_corners(m) is m  # nothing missing: the model as it is


def test_openings_split_into_lids_holding_their_lid_points():
    m = resolve_model("generic-a")
    ops = eye_openings(m)
    assert set(ops) == {"left", "right"}
    V = m.skin.vertices
    for eye, op in ops.items():
        up, low, outer, inner = EYES[eye]
        # the arcs and the two ends make up the loop, each vertex once
        assert sorted([*op.upper, *op.lower, op.outer, op.inner]) == sorted(op.loop)
        assert m.feature_points[up].vertex in op.upper
        assert m.feature_points[low].vertex in op.lower
        assert V[op.upper, 1].mean() > V[op.lower, 1].mean()
        assert abs(V[op.outer, 0]) > abs(V[op.inner, 0])


def test_a_model_without_eye_holes_is_left_alone():
    m = resolve_model("generic-a")
    skin = m.skin
    # close the holes: a fan from each loop's centroid
    from workbench.geometry.topology import boundary_loops

    V, F = skin.vertices, skin.faces
    extra_v, extra_f = [], []
    for lp in boundary_loops(F):
        c = len(V) + len(extra_v)
        extra_v.append(V[lp].mean(axis=0))
        extra_f += [[lp[i], lp[i - 1], c] for i in range(len(lp))]
    closed = skin.__class__(skin.name, np.vstack([V, extra_v]), np.vstack([F, extra_f]),
                            role="skin")
    bare = m.with_part(closed).with_feature_points(
        {k: v for k, v in m.feature_points.items() if k not in CORNERS})
    assert eye_openings(bare) == {}
    assert with_eye_corners(bare) is bare
