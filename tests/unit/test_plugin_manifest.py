"""Plugin manifests: plugin metadata read without importing the plugins.

Oracles: ``sys.modules`` of a fresh interpreter (nothing of a plugin with a
manifest entry is imported by ``facewb plugins --json``), the plugin classes
themselves (each manifest entry must say what its class says), and a plugin
module that raises on import (listing it through a manifest must not run it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import fakedist
import pytest

from workbench.view.plugin import (
    _LOADED,
    PluginInfo,
    catalogue,
    discover,
    load_plugin,
    manifest_entry,
    read_manifests,
)

LIST_AND_REPORT = textwrap.dedent(
    """
    import json, sys
    sys.argv = ["facewb", "plugins", "--json"]
    from workbench.cli import main
    try:
        main()
    except SystemExit as exc:
        assert not exc.code, exc.code
    mods = sorted(m for m in sys.modules if m.startswith("facewb_plugins"))
    print(json.dumps({"modules": mods, "pyvista": "pyvista" in sys.modules}), file=sys.stderr)
    """
)


def test_listing_plugins_imports_no_plugin_with_a_manifest():
    run = subprocess.run([sys.executable, "-c", LIST_AND_REPORT], capture_output=True,
                         text=True, env=dict(os.environ, COLUMNS="200"), timeout=120)
    assert run.returncode == 0, run.stderr
    listed = {d["name"]: d for d in json.loads(run.stdout)}
    report = json.loads(run.stderr.strip().splitlines()[-1])
    infos, errors = read_manifests()
    assert not errors
    built_in = {"influence-regions", "sibson-weights", "fap-displacement",
                "geodesic-regions", "cleanup-report", "compare-models"}
    assert built_in <= set(infos)
    for name, info in infos.items():
        module = listed[name]["target"].partition(":")[0]
        assert module not in report["modules"], f"{name}: listing imported {module}"
        assert listed[name]["title"] == info.title and listed[name]["error"] is None
        assert listed[name]["parameters"] == [p.as_dict() for p in info.parameters]
    # plugins without a manifest entry are imported to be listed (the fallback)
    imported = {m for m in report["modules"] if m != "facewb_plugins"}
    fallback = {listed[n]["target"].partition(":")[0] for n in listed if n not in infos}
    assert imported <= fallback
    if not fallback:
        assert not report["pyvista"]  # nothing that renders was needed to list plugins


@pytest.mark.parametrize("name", sorted(read_manifests()[0]))
def test_manifest_entry_agrees_with_its_class(name):
    info = read_manifests()[0][name]
    assert name in discover(), f"the manifest describes {name}, which no entry point declares"
    plugin = load_plugin(name)
    expected = json.dumps(manifest_entry(plugin), indent=2)
    assert info == PluginInfo.of(plugin), f"manifest entry of {name} is stale; it should be\n" \
        f"{expected}"


@pytest.fixture
def fake_distribution(tmp_path, monkeypatch):
    """A distribution with a manifest for one plugin, whose module must never be imported
    to list it, and one plugin without a manifest entry."""
    manifest = {"plugins": [{
        "name": "fake-lazy", "title": "Lazy", "description": "listed, never imported",
        "parameters": [{"name": "mode", "kind": "choice", "default": "a",
                        "choices": ["a", "b"]}]}]}
    fakedist.install(tmp_path, monkeypatch, "fakewb_lazy", {
        "lazy.py": "raise RuntimeError('imported to be listed')\n",
        "plain.py": """
            from workbench.view.plugin import Param

            class Plain:
                name = "fake-plain"
                title = "Plain"
                description = "a plugin without a manifest entry"
                parameters = (Param("depth", "int", 2, "hops", minimum=1),)

                def compute(self, session, depth=2):
                    raise NotImplementedError
            """,
        "manifest.json": json.dumps(manifest),
        "broken.json": "{ not json",
    }, """
        [facewb.plugins]
        fake-lazy = fakewb_lazy.lazy:Lazy
        fake-plain = fakewb_lazy.plain:Plain

        [facewb.manifests]
        fakewb_lazy = fakewb_lazy:manifest.json
        fakewb_broken = fakewb_lazy:broken.json
        """)
    yield
    _LOADED.clear()
    fakedist.uninstall("fakewb_lazy")


def test_catalogue_reads_manifests_and_falls_back_to_importing(fake_distribution):
    infos, errors = read_manifests()
    assert any("fakewb_broken" in e and "broken.json" in e for e in errors)
    items = {e.name: (info, err) for e, info, err in catalogue()}
    lazy, err = items["fake-lazy"]
    assert err is None and lazy.title == "Lazy"
    assert lazy.parameters[0].choices == ("a", "b")
    assert "fakewb_lazy.lazy" not in sys.modules  # listed from the manifest only
    plain, err = items["fake-plain"]  # no manifest entry: imported, as before
    assert err is None and plain.parameters[0].default == 2
    assert "fakewb_lazy.plain" in sys.modules
    assert items["sibson-weights"][0] is not None  # the others are unaffected
