"""MPEG-4 facial animation workbench.

The most used entry points are importable from the top level; they are
loaded on first use so that ``import workbench`` stays cheap::

    >>> import workbench
    >>> model = workbench.load_model("song.WRL")          # doctest: +SKIP
    >>> W = workbench.sibson_coordinates(sites, queries)  # doctest: +SKIP
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "FaceModel": "workbench.model",
    "Part": "workbench.model",
    "FeaturePoint": "workbench.model",
    "WorkbenchError": "workbench.errors",
    "ParseError": "workbench.errors",
    "load_model": "workbench.io",
    "save_model": "workbench.io",
    "resolve_model": "workbench.datasets",
    "list_datasets": "workbench.datasets",
    "sibson_coordinates": "workbench.geometry.sibson",
    "calibrate": "workbench.prepare.calibrate",
    "clean": "workbench.prepare.cleanup",
    "read_fap": "workbench.animation.fapfile",
    "write_fap": "workbench.animation.fapfile",
    "say": "workbench.speech.say",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
