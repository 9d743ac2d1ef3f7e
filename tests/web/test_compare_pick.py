"""Picking in the second viewport of a comparison layer (compare-models), without a browser.

Oracle: the pixel where the second viewport shows a feature point of the second
model, computed from the plugin's own display alignment (``align_to``) through
VTK's world-to-display transform of that viewport's renderer; a click there
must select that point, as a click in the first viewport selects the primary
model's.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.app.workspace import Workspace
from workbench.view.render import facing_feature_points


@pytest.fixture(scope="module")
def ws():
    w = Workspace("generic-a", size=(640, 320))
    w.set_second_model("generic-b")
    # value 0: both faces neutral, so the shown points are the aligned neutral ones
    w.set_plugin("compare-models", {"value": 0.0})
    w.draw()
    yield w
    w.close()


def _pixel(renderer, point):
    import vtk

    coord = vtk.vtkCoordinate()
    coord.SetCoordinateSystemToWorld()
    coord.SetValue(*point)
    return coord.GetComputedDoubleDisplayValue(renderer)


def _well_separated(model, ids, fraction=0.04):
    P = {i: model.position(i) for i in model.feature_points}
    out = []
    for i in ids:
        d = min(np.linalg.norm(P[i] - P[j]) for j in P if j != i)
        if d > fraction * model.size:
            out.append(i)
    return out


def test_click_in_the_second_viewport_selects_the_second_models_point(ws):
    from facewb_plugins.compare import align_to

    a, b = ws.session.models[:2]
    assert ws.layer.n_viewports == 2
    s, t = align_to(b, a)
    renderer = ws.plotter.renderers[1]
    eye = np.array(renderer.GetActiveCamera().GetPosition())
    ids = _well_separated(b, facing_feature_points(b, (eye - t) / s))
    assert len(ids) >= 5
    for fp in ids:
        x, y = _pixel(renderer, s * b.position(fp) + t)
        x0, y0, w, h = renderer.GetViewport()
        assert x >= x0 * 640  # the pixel is in the right-hand viewport
        assert ws.pick(x, y) == fp, fp
        assert ws.session.selected_fp == fp


def test_first_viewport_still_picks_the_primary_model(ws):
    a = ws.model
    x, y = _pixel(ws.plotter.renderers[0], a.position("9.3"))
    assert x < 320
    assert ws.pick(x, y) == "9.3"
    # the background of the second viewport: nothing there
    assert ws.pick(630, 5) is None
