"""The third-party plugin example of docs/plugins.md installs, is discovered and runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic import blob_model

from workbench.view.plugin import _LOADED, available, discover, load_plugin
from workbench.view.session import Session

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "example_plugin"


@pytest.fixture
def installed_example(tmp_path, monkeypatch):
    # A real pip install (no network: no build isolation, no dependencies) into a
    # private folder that is then put on sys.path, as site-packages would be.
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--no-build-isolation", "--target", str(target), str(EXAMPLE)],
        check=True, capture_output=True, text=True, timeout=300,
    )
    monkeypatch.syspath_prepend(str(target))
    yield
    _LOADED.pop("curvature", None)
    sys.modules.pop("facewb_curvature", None)


def test_example_plugin_is_discovered_and_computes(installed_example):
    entry = discover()["curvature"]
    assert entry.distribution == "facewb-curvature"
    plugin = load_plugin("curvature")
    assert plugin.title == "Skin curvature"
    layer = plugin.compute(Session.of(blob_model()), kind="mean", clip=0.05, cmap="coolwarm")
    values = layer.meshes[0].dataset.point_data["mean curvature"]
    # Oracle: the skin is an ellipsoid with semi-axes 70/100/60 mm: its mean curvature lies
    # between 1/100 and 1/60 per mm (up to mesh discretisation).
    assert 0.6 / 100 < float(np.median(values)) < 1.4 / 60
    names = {e.name for e, p, _ in available() if p is not None}
    assert {"curvature", "sibson-weights"} <= names
