"""Every deformation method on the real third-party models: each feature point moves by
exactly its FAP (<= 1e-9 FAPU) for every single-point FAP the model can show, and the rigid
parts (eyeballs, teeth, tongue) move as today's rig moves them. (generic-a/b are covered by
the study's own check, whose report gives the largest error per method;
tests/unit/test_methods.py covers a synthetic face.)
"""

from __future__ import annotations

import numpy as np
import pytest
from sharedpaths import shared_path

from workbench import methods
from workbench.io import load_model
from workbench.study.job import MODELS, single_point_faps

pytestmark = pytest.mark.shared

REAL = ("song", "greta", "candide3", "mediapipe", "surrey")
METHODS = ("paper", "workbench", "raised-cosine", "rbf", "geodesic", "direct")
#: Parts every method leaves to today's rig (other parts may follow the skin).
RIGID = ("eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower", "tongue")


@pytest.fixture(params=REAL)
def model(request):
    return load_model(shared_path("data", "third_party", *MODELS[request.param].split("/")))


def test_every_method_moves_every_feature_point_by_exactly_its_fap(model):
    skin = model.skin
    base = methods.build(model, "workbench")
    faps = single_point_faps(model, base.kinematics)
    assert faps
    ran = []
    for name in METHODS:
        try:
            rig = methods.build(model, name)
        except methods.MethodNotApplicable:
            assert name == "direct" and model.provenance.format != "candide-wfm"
            continue
        ran.append(name)
        kin = rig.kinematics
        worst = 0.0
        for fap in faps:
            m = rig.motion({fap: 200.0})
            posed = rig.pose(m, head=False)[skin.name]
            for k, fp in model.feature_points.items():
                if fp.bound and fp.part == skin.name:
                    want = skin.vertices[fp.vertex] + m.displacement[kin.index(k)]
                    worst = max(worst, float(np.linalg.norm(posed[fp.vertex] - want))
                                / kin.unit[fap])
        assert worst <= 1e-9, (model.name, name, worst)
        jaw = base.pose({"open_jaw": 300.0})
        for part, V in rig.pose({"open_jaw": 300.0}).items():
            if model.parts[part].role in RIGID:
                assert np.array_equal(V, jaw[part]), (name, part)
    assert ran == [m for m in METHODS if m != "direct"] + (
        ["direct"] if model.provenance.format == "candide-wfm" else [])
