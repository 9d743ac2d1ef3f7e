"""Render docs/gallery/<plugin>.png for every plugin the workbench finds.

Run from the repository: ``.venv/bin/python docs/make_gallery.py [PLUGIN ...]`` (no names:
every plugin). Each plugin that :func:`workbench.view.plugin.available` lists is rendered at
800x600 through :meth:`workbench.api.Workbench.save`, with its default parameters on
generic-b in the front view, unless the plugin class declares an optional attribute::

    gallery = {
        "model": "generic-b",            # a dataset name or mesh path, or a sequence of them
                                         # (the primary model first: comparison plugins)
        "params": {"fp": "5.1"},         # parameters other than the defaults
        "view": "three-quarter",         # front | side | three-quarter
        "fp": "2.2",                     # the session's selected feature point
        "faps": {"open_jaw": 512},       # the session's FAP frame, FAPU
    }

(every key optional). Adding a plugin needs no change here. A plugin that does not load,
declares a bad ``gallery`` or fails to render is reported, the others are still drawn, and
the script exits with status 1.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from workbench.api import Workbench
from workbench.datasets import resolve_model
from workbench.errors import WorkbenchError
from workbench.view.plugin import available
from workbench.view.render import VIEWS

HERE = Path(__file__).resolve().parent
OUT = HERE / "gallery"
SIZE = (800, 600)
DEFAULTS: dict[str, Any] = {"model": "generic-b", "params": {}, "view": "front",
                            "fp": "2.2", "faps": None}


def gallery_spec(plugin: Any) -> dict[str, Any]:
    """A plugin's gallery settings: its ``gallery`` attribute over :data:`DEFAULTS`.

    Raises
    ------
    WorkbenchError
        ``gallery`` is not a mapping, has unknown keys, or names an unknown view.
    """
    given = getattr(plugin, "gallery", None) or {}
    if not isinstance(given, Mapping):
        raise WorkbenchError(f"gallery must be a dict, got {type(given).__name__}")
    unknown = sorted(set(given) - set(DEFAULTS))
    if unknown:
        raise WorkbenchError(f"gallery: unknown key(s) {', '.join(unknown)} "
                             f"(known: {', '.join(DEFAULTS)})")
    spec = {**DEFAULTS, **given}
    if spec["view"] not in VIEWS:
        raise WorkbenchError(f"gallery: unknown view {spec['view']!r} (one of {', '.join(VIEWS)})")
    models = spec["model"]
    spec["model"] = (models,) if isinstance(models, str | Path) else tuple(models)
    if not spec["model"]:
        raise WorkbenchError("gallery: 'model' names no model")
    return spec


def main(argv: Sequence[str]) -> int:
    wanted = set(argv)
    found = available()
    unknown = wanted - {entry.name for entry, _, _ in found}
    if unknown:
        print(f"no such plugin(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    models: dict[str, Any] = {}  # each model loaded once
    failed = []
    for entry, plugin, error in found:
        if wanted and entry.name not in wanted:
            continue
        if plugin is None:
            print(f"{entry.name}: not loaded: {error}", file=sys.stderr)
            failed.append(entry.name)
            continue
        try:
            spec = gallery_spec(plugin)
            for name in spec["model"]:
                if str(name) not in models:
                    models[str(name)] = resolve_model(name)
            wb = Workbench(*(models[str(n)] for n in spec["model"]), fp=spec["fp"],
                           faps=spec["faps"])
            path = wb.save(entry.name, OUT / f"{entry.name}.png", SIZE, spec["view"],
                           **spec["params"])
        except Exception as exc:  # one broken plugin must not stop the gallery
            print(f"{entry.name}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            failed.append(entry.name)
            continue
        print(f"wrote {path.relative_to(HERE.parent)} ({', '.join(map(str, spec['model']))}, "
              f"{spec['view']}, {spec['params'] or 'defaults'})")
    if failed:
        print(f"{len(failed)} plugin(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
