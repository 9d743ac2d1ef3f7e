"""Entry-point discovery: lazy, and a broken plugin never breaks the others."""

from __future__ import annotations

import sys

import fakedist
import pytest

from workbench.view.plugin import _LOADED, PluginLoadError, available, discover, load_plugin


@pytest.fixture
def fake_distribution(tmp_path, monkeypatch):
    """Installs (on sys.path) a distribution declaring one good and one broken plugin."""
    fakedist.install(tmp_path, monkeypatch, "fakewb_ext", {
        "good.py": """
            class Good:
                name = "fake-good"
                title = "Good"
                description = "a plugin that works"
                parameters = ()

                def compute(self, session):
                    raise NotImplementedError
            """,
        "nocontract.py": "class Half:\n    name = 'half'\n",
        "bad.py": "raise RuntimeError('this plugin is broken on purpose')\n",
    }, """
        [facewb.plugins]
        fake-good = fakewb_ext.good:Good
        fake-bad = fakewb_ext.bad:Bad
        fake-half = fakewb_ext.nocontract:Half
        """)
    yield
    _LOADED.clear()
    fakedist.uninstall("fakewb_ext")


def test_discover_does_not_import(fake_distribution):
    entries = discover()
    assert {"fake-good", "fake-bad"} <= set(entries)
    assert entries["fake-bad"].target == "fakewb_ext.bad:Bad"
    assert entries["fake-good"].distribution == "fakewb-ext"
    assert "fakewb_ext.bad" not in sys.modules  # listing imported nothing


def test_broken_plugin_is_reported_by_name(fake_distribution):
    with pytest.raises(PluginLoadError, match=r"fake-bad.*broken on purpose"):
        load_plugin("fake-bad")
    assert load_plugin("fake-good").name == "fake-good"  # the others still load


def test_plugin_without_the_contract_is_refused(fake_distribution):
    with pytest.raises(PluginLoadError, match=r"fake-half.*contract.*title"):
        load_plugin("fake-half")


def test_available_reports_every_plugin_with_its_status(fake_distribution):
    status = {e.name: (p is not None, err) for e, p, err in available()}
    assert status["fake-good"] == (True, None)
    assert status["fake-bad"][0] is False and "broken on purpose" in status["fake-bad"][1]
    assert status["sibson-weights"][0] is True  # the built-ins load beside broken ones


def test_unknown_plugin_names_the_known_ones(fake_distribution):
    with pytest.raises(PluginLoadError, match="fake-good"):
        load_plugin("no-such-plugin")
