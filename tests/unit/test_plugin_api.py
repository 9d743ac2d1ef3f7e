"""Plugin parameters, parameter resolution, the session and the Python front end."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import blob_model

from workbench.api import Workbench
from workbench.errors import WorkbenchError
from workbench.view.plugin import Layer, LayerMesh, Param, PluginParamError, resolve_params
from workbench.view.session import Session


def test_param_parse_and_validate():
    assert Param("depth", "int", 4, minimum=1, maximum=50).parse("7") == 7
    assert Param("r", "float", 1.0).parse("2.5") == 2.5
    assert Param("on", "bool", False).parse("yes") is True
    assert Param("fp", "fp", None).parse("2.10") == "2.10"
    assert Param("fap", "fap", 3).parse("open_jaw") == 3
    assert Param("fap", "fap", 3).parse("19") == 19
    assert Param("m", "choice", "a", choices=("a", "b")).parse("b") == "b"
    assert Param("c", "cmap", "viridis").parse("plasma") == "plasma"
    bad = [
        (Param("depth", "int", 4, minimum=1, maximum=50), "99", "outside"),
        (Param("depth", "int", 4), "four", "not a valid int"),
        (Param("fp", "fp", None), "2.99", "not a feature point"),
        (Param("m", "choice", "a", choices=("a", "b")), "c", "not one of a, b"),
        (Param("c", "cmap", "viridis"), "nocmap", "unknown colour map"),
        (Param("on", "bool", False), "maybe", "not a valid bool"),
    ]
    for p, text, msg in bad:
        with pytest.raises(PluginParamError, match=msg) as exc:
            p.parse(text)
        assert p.name in str(exc.value)
    with pytest.raises(PluginParamError, match="parameter fap.*no_such_fap"):
        Param("fap", "fap", 3).parse("no_such_fap")
    with pytest.raises(PluginParamError, match="not true or false"):
        Param("on", "bool", False).validate("yes")
    with pytest.raises(WorkbenchError, match="unknown kind"):
        Param("x", "colour", None)


class Echo:
    name = "echo"
    title = "Echo"
    description = "returns its parameters"
    parameters = (Param("fp", "fp", None), Param("depth", "int", 3, minimum=1))

    def compute(self, session, fp, depth):
        return Layer(f"{fp}/{depth}", [])


def test_resolve_params_defaults_selection_and_unknowns():
    s = Session.of(blob_model(), fp="3.5")
    assert resolve_params(Echo(), {}, s) == {"fp": "3.5", "depth": 3}
    assert resolve_params(Echo(), {"fp": "2.1", "depth": 9}, s) == {"fp": "2.1", "depth": 9}
    with pytest.raises(PluginParamError, match=r"unknown parameter\(s\) colour"):
        resolve_params(Echo(), {"colour": 1}, s)
    with pytest.raises(PluginParamError, match="depth"):
        resolve_params(Echo(), {"depth": 0}, s)


def test_session_is_read_only_and_keeps_rigs():
    m = blob_model()
    s = Session.of(m)
    with pytest.raises(AttributeError):
        s.selected_fp = "2.1"
    assert s.model is m
    neutral = s.pose()
    assert all(np.array_equal(neutral[n], p.vertices) for n, p in m.parts.items())
    with pytest.raises(WorkbenchError):
        Session(())


def test_a_cached_rig_belongs_to_its_model_not_to_a_reused_id():
    """Rigs are cached by id(model); an id can be reused once a model is collected,
    so an entry left by another model under the same id must not be returned."""
    m = blob_model()
    s = Session.of(m, depth=30.0, margin=6.0)
    key = (id(m), tuple(sorted(s.rig_options.items())))
    stale = object()
    s._rigs[key] = (blob_model(1), stale)  # what a collected model with m's id left behind
    rig = s.rig()
    assert rig is not stale and rig is s.rig()
    assert s.replace(frame=None).rig() is rig  # kept across replace for the same model


def test_workbench_layer_image_and_show(tmp_path):
    wb = Workbench(blob_model(), fp="3.5", depth=30.0, margin=6.0)  # blob has no FAPU
    layer = wb.layer("sibson-weights")
    assert layer.title == "Rig weight of 3.5"
    assert isinstance(layer.meshes[0], LayerMesh)
    img = wb.image("sibson-weights", size=(200, 150))
    assert img.shape == (150, 200, 3) and img.dtype == np.uint8
    pl = wb.show("sibson-weights", size=(200, 150), off_screen=True)
    try:
        assert pl.window_size == [200, 150]
    finally:
        pl.close()
    out = wb.save("sibson-weights", tmp_path / "w.png", size=(200, 150))
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert "sibson-weights" in wb.plugins()
