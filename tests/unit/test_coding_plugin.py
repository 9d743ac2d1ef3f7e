"""The coding-error plugin: decoded trajectories within half a step, the worst frame shown."""

from __future__ import annotations

from workbench.datasets import resolve_model
from workbench.view.plugin import load_plugin, run_plugin
from workbench.view.session import Session


def test_coding_error_layer():
    plugin = load_plugin("coding-error")
    layer = run_plugin(plugin, Session.of(resolve_model("generic-a")), quant=16)
    assert layer.n_viewports == 2
    assert layer.table
    for row in layer.table:  # every FAP within half its step (QP x 16)
        assert row["max error (FAPU)"] <= row["step (FAPU)"] / 2
    assert any(row["max error (FAPU)"] > 0 for row in layer.table)
    skin = [m for m in layer.meshes if m.viewport == 1 and m.scalars == "error"]
    assert len(skin) == 1 and skin[0].dataset.point_data["error"].max() > 0
    assert "kbit/s" in layer.notes[0]
