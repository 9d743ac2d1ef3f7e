"""The compare-methods plugin: its difference field against the two rigs' own poses."""

from __future__ import annotations

import numpy as np
import pytest
from slit_face import slit_face

from workbench import methods
from workbench.mpeg4 import FAPU_DIVISOR
from workbench.view.plugin import PluginParamError, load_plugin, run_plugin
from workbench.view.session import Session


@pytest.fixture(scope="module")
def session():
    return Session.of(slit_face(8.0, name="plugin"))


def test_difference_field_is_the_two_poses_difference(session):
    layer = run_plugin(load_plugin("compare-methods"), session, method_a="rbf",
                       method_b="paper", fap=4, value=200.0)
    assert layer.n_viewports == 3
    model = session.model
    posed = [methods.build(model, m).pose({4: 200.0})[model.skin.name] for m in ("rbf", "paper")]
    unit = methods.build(model, "paper").kinematics.fapu.unit("MNS") * FAPU_DIVISOR
    want = np.linalg.norm(posed[0] - posed[1], axis=1) / unit
    diff = next(m for m in layer.meshes if m.scalars == "difference")
    assert np.allclose(diff.dataset.point_data["difference"], want, atol=1e-12)
    assert layer.table[-1]["field"] == "difference" and layer.table[-1]["max (MNS0)"] > 0


def test_a_method_against_itself_differs_nowhere(session):
    layer = run_plugin(load_plugin("compare-methods"), session, method_a="workbench",
                       method_b="workbench", fap=12, value=150.0)
    diff = next(m for m in layer.meshes if m.scalars == "difference")
    assert not diff.dataset.point_data["difference"].any()


def test_bad_method_names_the_parameter(session):
    with pytest.raises(PluginParamError, match="parameter method_b"):
        run_plugin(load_plugin("compare-methods"), session, method_b="nope")
    with pytest.raises(PluginParamError, match="parameter method_a: direct cannot rig"):
        run_plugin(load_plugin("compare-methods"), session, method_a="direct")
