"""A plugin's layer drawn again into the window that shows one (``render.redraw_layer``),
as the web page plays a file under a plugin: the picture is the one a fresh plotter of the
new layer gives (the oracle: ``render.layer_plotter``, pixel for pixel, with the same
camera), and the workspace keeps its window only while model and layout stay.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from workbench.app.workspace import Workspace
from workbench.view import render
from workbench.view.plugin import Label, Layer, LayerMesh


def _layer(k: float, title: str) -> Layer:
    sphere = pv.Sphere(theta_resolution=24, phi_resolution=16)
    sphere.point_data["value"] = np.sin(k * np.asarray(sphere.points)[:, 0])
    return Layer(title, [LayerMesh(sphere, scalars="value", cmap="magma", clim=(-1.0, 1.0),
                                   scalar_bar_title="value")],
                 labels=[Label([[0.0, 0.0, 0.5]], [f"k={k:g}"])])


def _picture(pl: pv.Plotter) -> np.ndarray:
    pl.render_window.SetMultiSamples(0)
    pl.render_window.Render()
    return render.window_pixels(pl.render_window)


def test_redrawn_layer_is_the_fresh_plotters_picture():
    def plotter(layer):
        pl = render.make_plotter((240, 200), shape=(1, 1))
        render.add_layer(pl, layer)
        pl.camera_position = [(0.0, 0.0, 3.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
        return pl

    kept, fresh = plotter(_layer(2.0, "first")), None
    try:
        first = _picture(kept)
        render.redraw_layer(kept, _layer(5.0, "second"))
        fresh = plotter(_layer(5.0, "second"))
        again = _picture(kept)
        assert (again != first).any()  # the new layer is drawn, not the old one
        np.testing.assert_array_equal(again, _picture(fresh))
    finally:
        kept.close()
        if fresh is not None:
            fresh.close()


def test_the_workspace_keeps_a_layers_window_while_model_and_layout_stay():
    ws = Workspace("generic-a", size=(240, 200))
    try:
        ws.set_plugin("sibson-weights")
        assert ws.draw() is True  # from the posed model: a new plotter
        window = ws.plotter.render_window
        ws.set_faps({3: 300.0})
        assert ws.draw() is False and ws.plotter.render_window is window
        ws.set_plugin("influence-regions")  # another plugin, one viewport: kept
        assert ws.draw() is False and ws.plotter.render_window is window
        ws.set_plugin(None)
        assert ws.draw() is True  # the posed model: its own plotter
    finally:
        ws.close()
